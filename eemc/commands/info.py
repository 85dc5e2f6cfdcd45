"""``info FILE [--json]``: frames, duration, frame rate, loop, root speed, skeleton of a motion."""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

HELP = "describe a motion (DeepMimic JSON or BVH): frames, duration, fps, loop, speed, skeleton"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="motion file: DeepMimic .json/.txt or .bvh")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def bvh_source(path: str | os.PathLike) -> dict:
    """The source skeleton of a BVH file, before retargeting.

    ``{"format": "bvh", "num_joints": int, "joints": [str] (file order),
    "frames": int, "fps": float}``.
    """
    from eemc.bvh import read_bvh

    bvh = read_bvh(path)
    return {"format": "bvh", "num_joints": len(bvh.joint_names), "joints": list(bvh.joint_names),
            "frames": int(bvh.motion.shape[0]),
            "fps": 1.0 / bvh.frame_time if bvh.frame_time > 0 else None}


def describe(path: str | os.PathLike) -> dict:
    """The ``info --json`` object of a motion file (units in the key names)."""
    from eemc import humanoid as hum
    from eemc.loading import BVH_SUFFIXES, load_any_motion

    motion = load_any_motion(path)
    is_bvh = Path(path).suffix.lower() in BVH_SUFFIXES
    source = bvh_source(path) if is_bvh else None
    return {
        "file": str(path),
        "format": "bvh" if is_bvh else "deepmimic",
        "frames": motion.num_frames,
        "duration_s": motion.duration,
        "fps": motion.fps,
        "loop": "wrap" if motion.loop else "none",
        "root_speed_m_s": motion.root_speed(),
        "skeleton": "humanoid3d",
        "num_joints": len(hum.MOTION_JOINTS),
        "joints": list(hum.MOTION_JOINTS),
        "converted": is_bvh,
        "source": source,
    }


def format_text(info: dict) -> str:
    """Human-readable lines of a :func:`describe` object."""
    skeleton = f"humanoid3d ({info['num_joints']} joints)"
    if info["converted"]:
        source = info["source"]
        skeleton += (f", converted from a BVH skeleton of {source['num_joints']} joints: "
                     + ", ".join(source["joints"]))
    rows = [
        ("file", info["file"]),
        ("format", "BVH (retargeted on load)" if info["format"] == "bvh" else "DeepMimic motion"),
        ("frames", str(info["frames"])),
        ("duration", f"{info['duration_s']:.3f} s"),
        ("fps", f"{info['fps']:.2f}"),
        ("loop", info["loop"]),
        ("root speed", f"{info['root_speed_m_s']:.3f} m/s"),
        ("skeleton", skeleton),
    ]
    if info["converted"]:
        source = info["source"]
        rate = f" at {source['fps']:.2f} fps" if source["fps"] else ""
        rows.insert(3, ("source frames", f"{source['frames']}{rate}"))
    return "\n".join(f"{name:<14}{value}" for name, value in rows)


def run(args: argparse.Namespace) -> int:
    info = describe(args.file)
    print(json.dumps(info, indent=2) if args.json else format_text(info))
    return 0

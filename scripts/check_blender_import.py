"""Check that Blender's own BVH importer reads an exported BVH as our reader does.

Needs Blender's Python module, which the project does not depend on; use a
throwaway environment outside the repository:

    python3.11 -m venv /tmp/bpyenv && /tmp/bpyenv/bin/pip install "bpy==4.2.*"
    python -m eemc export data/motions/bandai_walk_neutral.json -o /tmp/walk.bvh
    /tmp/bpyenv/bin/python scripts/check_blender_import.py /tmp/walk.bvh [--units m|cm]

Imports the file with Blender's default axes (Forward -Z, Up Y) and prints the
bone count, the action's frame range and the largest difference between
Blender's bone heads and the joint positions of eemc.bvh's FK (metres).
Exits 1 if the frame count differs or a joint is more than 1 mm off.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from eemc.bvh import read_bvh  # noqa: E402  (numpy only: runs in the bpy environment)

UNITS_PER_METRE = {"m": 1.0, "cm": 100.0}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bvh", type=Path)
    parser.add_argument("--units", choices=sorted(UNITS_PER_METRE), default="m",
                        help="units of the file (Blender is told to scale them to metres)")
    args = parser.parse_args(argv)
    import bpy
    import addon_utils  # Blender's module, importable once bpy is loaded

    bvh = read_bvh(args.bvh)
    expected, _ = bvh.global_transforms()
    expected = expected / UNITS_PER_METRE[args.units]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_anim_bvh")
    bpy.ops.import_anim.bvh(filepath=str(args.bvh), global_scale=1.0 / UNITS_PER_METRE[args.units],
                            update_scene_fps=True)
    armature = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    first, last = (int(f) for f in armature.animation_data.action.frame_range)
    worst = 0.0
    for k, frame in enumerate(range(first, last + 1)):
        bpy.context.scene.frame_set(frame)
        for j, name in enumerate(bvh.joint_names):
            head = armature.matrix_world @ armature.pose.bones[name].head
            # Blender is Z up: (x, y, z) in Blender is (x, -z, y) in the file.
            worst = max(worst, float(np.abs(np.array([head.x, head.z, -head.y]) - expected[k, j]).max()))
    num_frames = last - first + 1
    print(f"{args.bvh}: {len(armature.data.bones)} bones, {num_frames} frames in Blender "
          f"({bvh.num_frames} in the file), worst joint difference {worst * 1000:.4f} mm")
    return 0 if num_frames == bvh.num_frames and worst < 1e-3 else 1


if __name__ == "__main__":
    sys.exit(main())

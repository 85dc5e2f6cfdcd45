"""``play IN [--headless] [--seconds S]``: play a motion kinematically, or a policy run file.

IN is a DeepMimic motion or a BVH file (retargeted on load).  A JSON file
with an ``"env_name"`` key is a policy run file instead and is handed to
:func:`eemc.sim.policy_run.play_run_file` with the same arguments.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from eemc.errors import InputError

HELP = "play a motion (DeepMimic or BVH) or a policy run file, in a window or headless"

RECORD_SUFFIXES = (".json", ".txt")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="IN",
                        help="DeepMimic motion (.json/.txt), BVH (.bvh) or policy run file (.json)")
    parser.add_argument("--headless", action="store_true",
                        help="no window: run the playback loop as fast as possible and report")
    parser.add_argument("--seconds", type=float, default=None,
                        help="playback time (default: until the window closes; one pass headless)")
    parser.add_argument("--compare", metavar="OTHER",
                        help="a reference motion shown in orange beside the main (green) character")
    parser.add_argument("--seed", type=int, default=0,
                        help="random seed of a policy run (kinematic playback is deterministic)")
    parser.add_argument("--record", metavar="OUT.json",
                        help="write the played motion as a DeepMimic motion file")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON summary object on stdout")


def is_policy_run_file(path: str) -> bool:
    """Whether ``path`` is a JSON object with an ``"env_name"`` key (a policy run file)."""
    if Path(path).suffix.lower() != ".json" or not Path(path).is_file():
        return False
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False  # the motion loader reports what is wrong with it
    return isinstance(data, dict) and "env_name" in data


def run(args: argparse.Namespace) -> int:
    if is_policy_run_file(args.input):
        from eemc.sim.policy_run import play_run_file

        return play_run_file(args)
    from eemc.loading import load_any_motion
    from eemc.motion import save_motion
    from eemc.sim.playback import announce_viewer, play

    if args.record and Path(args.record).suffix.lower() not in RECORD_SUFFIXES:
        raise InputError("a recording is a DeepMimic motion file: use a .json or .txt suffix",
                         args.record)
    motion = load_any_motion(args.input)
    reference = load_any_motion(args.compare) if args.compare else None
    result = play(motion, gui=not args.headless, seconds=args.seconds, reference=reference,
                  record=bool(args.record), on_start=None if args.headless else announce_viewer)
    if args.record:
        save_motion(result.recording, args.record)
    summary = result.summary
    if args.json:
        print(json.dumps({"file": args.input, "kind": "motion", **summary.to_dict(),
                          "record": args.record}, indent=2))
    else:
        state = "ended" if summary.ended else f"{summary.cycles} cycles"
        print(f"played {args.input} ({summary.mode}): {summary.seconds:.2f} s, {state}, "
              f"{summary.ticks} ticks, {summary.distance_m:.2f} m at "
              f"{summary.mean_speed_m_s:.2f} m/s, {summary.ticks_per_second:.0f} ticks/s")
    return 0

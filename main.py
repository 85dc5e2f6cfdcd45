"""EEMC's entry point: open the PyBullet viewer playing a motion in real time.

    python main.py [--mocap FILE] [--headless] [--seconds S]

A thin argument parser over :func:`eemc.sim.playback.play`; the Tk control
window of the full application (thesis §5.7.2) will be started from here too.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

DEFAULT_MOCAP = Path(__file__).resolve().parent / "data" / "motions" / "bandai_walk_neutral.json"
EXIT_BAD_INPUT = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="EEMC, the Emotionally Expressive Motion Controller: play a motion "
                    "in the PyBullet viewer.")
    parser.add_argument("--mocap", default=str(DEFAULT_MOCAP), metavar="FILE",
                        help="DeepMimic motion (.json/.txt) or BVH file "
                             "(default: data/motions/bandai_walk_neutral.json)")
    parser.add_argument("--headless", action="store_true",
                        help="no window: run the playback loop and print a summary")
    parser.add_argument("--seconds", type=float, default=None,
                        help="stop after this playback time (default: when the window closes; "
                             "one pass headless)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from eemc.errors import InputError
    from eemc.loading import load_any_motion
    from eemc.sim.playback import NO_DISPLAY_MESSAGE, announce_viewer, display_available, play

    try:
        if not args.headless and not display_available():
            raise InputError(NO_DISPLAY_MESSAGE)
        motion = load_any_motion(args.mocap)
        summary = play(motion, gui=not args.headless, seconds=args.seconds,
                       on_start=None if args.headless else announce_viewer).summary
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    state = "ended" if summary.ended else f"{summary.cycles} cycles"
    print(f"played {args.mocap} ({summary.mode}): {summary.seconds:.2f} s, {state}, "
          f"{summary.ticks_per_second:.0f} ticks/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

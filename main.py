"""EEMC, the application: a character walking in the PyBullet display, the emotion it reads
and sliders to change it (thesis §4.4.2, §5.7.2, Table 6.1).

    python main.py [--mocap FILE] [--ms ae|direct|style] [--record_lma FILE] [--record_mocap FILE]
                   [--show_reference] [--headless] [--seconds S]

A thin argument parser: every input is checked here, before any window opens
(one ``error:`` line and exit code 2 for bad input), then :mod:`gui.app` runs
the windows, or :func:`eemc.app.headless.run_headless` the same engine without them.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

DEFAULT_MOCAP = Path(__file__).resolve().parent / "data" / "motions" / "bandai_walk_neutral.json"
EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="EEMC, the Emotionally Expressive Motion Controller: watch a character's "
                    "emotion being read and change it in real time.")
    parser.add_argument("--mocap", default=str(DEFAULT_MOCAP), metavar="FILE",
                        help="the baseline: a DeepMimic motion (.json/.txt), a BVH file (.bvh, "
                             "converted on load) or a policy run file (.json, thesis Listing "
                             "5.4; physics mode) (default: data/motions/bandai_walk_neutral.json)")
    parser.add_argument("--ms", choices=("ae", "direct", "style"), default="style",
                        help="motion synthesis method: the learned style layers (style, default: "
                             "it measures better, docs/synthesis_results.md) or the thesis's "
                             "rules driven by the AutoEncoder (ae) or Direct PAD -> LMA generator")
    parser.add_argument("--record_lma", "--record-lma", metavar="FILE", default=None,
                        help="write the session's LMA feature sets here (Listing 5.1 JSON) on exit")
    parser.add_argument("--record_mocap", "--record-mocap", metavar="FILE", default=None,
                        help="write the displayed main character's motion here (DeepMimic "
                             ".json/.txt) on exit")
    parser.add_argument("--show_reference", "--show-reference", action="store_true",
                        help="also show the orange reference character: the unedited baseline "
                             "(in physics mode the kinematic motion the policy imitates)")
    parser.add_argument("--headless", action="store_true",
                        help="no windows: play, classify and print a summary")
    parser.add_argument("--seconds", type=float, default=None,
                        help="stop after this much playback (default: when a window closes; one "
                             "pass headless)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from eemc.errors import InputError
    from eemc.files import check_output
    from eemc.app.config import LiveConfig
    from eemc.app.sources import load_source

    try:
        if args.seconds is not None and not args.seconds >= 0:
            raise InputError(f"--seconds must be 0 or more, got {args.seconds}")
        if args.record_lma:
            check_output(args.record_lma, "--record_lma", (".json",), (args.mocap,))
        if args.record_mocap:
            check_output(args.record_mocap, "--record_mocap", (".json", ".txt"), (args.mocap,))
        source = load_source(args.mocap)
        if not args.headless:
            from eemc.sim.playback import NO_DISPLAY_MESSAGE, display_available

            if not display_available():
                raise InputError(NO_DISPLAY_MESSAGE)
        config = LiveConfig(method=args.ms, show_reference=args.show_reference,
                            record_lma=args.record_lma, record_mocap=args.record_mocap)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        if args.headless:
            return _headless(args, source, config)
        return _windows(args, source, config)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        return 130


def _headless(args, source, config) -> int:
    from eemc.app.headless import run_headless

    summary = run_headless(source, config, seconds=args.seconds)
    state = "ended" if summary.ended else f"{summary.cycles} cycles"
    print(f"played {args.mocap} (headless): {summary.playback_seconds:.2f} s, {state}, "
          f"{summary.mode}, models loaded in {summary.load_seconds:.1f} s")
    _print_readings(summary.latest, summary.final)
    return 0


def _windows(args, source, config) -> int:
    from eemc.sim import scene
    from eemc.sim.playback import announce_viewer
    from gui.app import Application

    # PyBullet's GUI thread printf()s while it runs and when it shuts down: keep it
    # off stdout, which carries the summary.
    with scene.native_stdout_silenced():
        app = Application(source, config, seconds=args.seconds, on_playing=announce_viewer)
        summary = app.run()
    state = "ended" if summary.ended else f"{summary.cycles} cycles"
    print(f"played {args.mocap} (gui): {summary.playback_seconds:.2f} s, {state}, "
          f"closed by the {summary.closed_by}")
    _print_readings(app.last_messages.get("latest"), app.last_messages.get("final"))
    return EXIT_FAILED if summary.error else 0


def _print_readings(latest, final) -> None:
    for name, reading in (("latest batch", latest), ("whole animation", final)):
        if reading is not None:
            # rounded first, so that -0.001 prints as +0.00 like +0.001 does
            pad = " ".join(f"{axis} {round(float(value), 2) + 0.0:+.2f}"
                           for axis, value in zip("PAD", reading.pad))
            print(f"emotion ({name}): {reading.emotion} [{reading.colour}], {pad}")
    sys.stdout.flush()


if __name__ == "__main__":
    sys.exit(main())

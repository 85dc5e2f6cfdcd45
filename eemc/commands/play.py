"""``play IN [--headless] [--seconds S]``: play a motion kinematically, or a policy run file.

IN is a DeepMimic motion or a BVH file (retargeted on load).  A JSON file
with an ``"env_name"`` key is a policy run file instead and is handed to
:func:`eemc.sim.policy_run.play_run_file` with the same arguments.

``play RUN.json --emotion NAME [--intensity X] [--method ae|direct]`` plays
the policy character performing one of the ten preset emotions, physically
simulated: per-frame synthesis edits the PD targets
(:mod:`eemc.sim.policy_emotion`), the intensity is lowered (the episode
rewound) instead of letting the character fall, and the classifier reads the
recorded motion.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from eemc.errors import InputError
from eemc.commands import add_overwrite_input, guarded_inputs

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
    add_overwrite_input(parser)
    parser.add_argument("--emotion", metavar="NAME",
                        help="policy runs: perform this preset emotion (Neutral, Tired, Exhausted, "
                             "Angry, Happy, Sad, Proud, Confident, Afraid, Active; any case)")
    parser.add_argument("--intensity", metavar="X",
                        help="with --emotion: the edit's intensity in [0, 1] (default 1; lowered "
                             "automatically if the character would fall)")
    parser.add_argument("--method", metavar="ae|direct|style",
                        help="with --emotion: the synthesis method, ae (default), direct or style")
    parser.add_argument("--keep-clock", action="store_true",
                        help="with --emotion: keep a DeepMimic policy's own phase clock instead "
                             "of running it at the edit's tempo")


def is_policy_run_file(path: str) -> bool:
    """Whether ``path`` is a JSON object with an ``"env_name"`` key (a policy run file)."""
    if Path(path).suffix.lower() != ".json" or not Path(path).is_file():
        return False
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False  # the motion loader reports what is wrong with it
    return isinstance(data, dict) and "env_name" in data


def check_emotion_arguments(args: argparse.Namespace) -> None:
    """Validate ``--emotion``, ``--intensity`` and ``--method`` in place (intensity -> float).

    Raises:
        InputError: an unknown emotion, an intensity outside [0, 1] or not a number, an
            unknown method, or --intensity / --method without --emotion.
    """
    emotion = getattr(args, "emotion", None)
    intensity = getattr(args, "intensity", None)
    method = getattr(args, "method", None)
    if emotion is None:
        if intensity is not None or method is not None:
            raise InputError("--intensity and --method need --emotion NAME")
        return
    from eemc.emotions import preset_emotion

    args.emotion = preset_emotion(emotion)[0]
    if intensity is not None:
        try:
            value = float(intensity)
        except ValueError:
            raise InputError(f"--intensity must be a number in [0, 1], not {intensity!r}") from None
        if not 0.0 <= value <= 1.0:  # also refuses nan
            raise InputError(f"--intensity must be in [0, 1], not {intensity}")
        args.intensity = value
    if method is not None and method not in ("ae", "direct", "style"):
        raise InputError(f"--method must be ae, direct or style, not {method!r}")


def run(args: argparse.Namespace) -> int:
    check_emotion_arguments(args)
    if is_policy_run_file(args.input):
        from eemc.sim.policy_run import play_run_file

        return play_run_file(args)
    if getattr(args, "emotion", None) is not None:
        raise InputError("--emotion applies to policy run files; edit a motion with "
                         "`python -m eemc synthesize`", args.input)
    from eemc.loading import load_any_motion
    from eemc.motion import save_motion
    from eemc.sim.playback import announce_viewer, play

    if args.record and Path(args.record).suffix.lower() not in RECORD_SUFFIXES:
        raise InputError("a recording is a DeepMimic motion file: use a .json or .txt suffix",
                         args.record)
    if args.record:
        from eemc.files import check_output

        check_output(args.record, "--record", (), guarded_inputs(args, args.input, args.compare))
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

"""``play IN [--headless] [--seconds S]``: play a motion kinematically, or a policy run file.

IN is a DeepMimic motion or a BVH file (retargeted on load).  A JSON file
with an ``"env_name"`` key is a policy run file instead and is handed to
:func:`play_run_file` with the same arguments.

``play RUN.json --emotion NAME [--intensity X] [--method ae|direct]`` plays
the policy character performing one of the ten preset emotions, physically
simulated.  Where the run file lists a policy trained on that emotion's walk
(``emotion_policies``, :mod:`eemc.sim.policy_run`) and neither an intensity below 1,
a method nor ``--pd-edit`` asks for an edit, that policy is played; otherwise
per-frame synthesis edits the PD targets (:mod:`eemc.sim.policy_emotion`), the
intensity is lowered (the episode rewound) instead of letting the character fall.
Either way the classifier reads the recorded motion.
"""
from __future__ import annotations

import argparse
import json
import sys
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
    parser.add_argument("--pd-edit", action="store_true",
                        help="with --emotion: edit this policy's PD targets even where the run "
                             "file lists a policy trained on that emotion (emotion_policies)")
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


def check_record(args: argparse.Namespace, *inputs) -> None:
    """Refuse a ``--record`` destination before the work: not a DeepMimic motion file
    (.json/.txt), one of ``inputs`` (unless ``--overwrite-input``), or not writable."""
    record = getattr(args, "record", None)
    if not record:
        return
    if Path(record).suffix.lower() not in RECORD_SUFFIXES:
        raise InputError("a recording is a DeepMimic motion file: use a .json or .txt suffix",
                         record)
    from eemc.files import check_output

    check_output(record, "--record", (), guarded_inputs(args, *inputs))


def run(args: argparse.Namespace) -> int:
    check_emotion_arguments(args)
    if is_policy_run_file(args.input):
        return play_run_file(args)
    if getattr(args, "emotion", None) is not None:
        raise InputError("--emotion applies to policy run files; edit a motion with "
                         "`python -m eemc synthesize`", args.input)
    from eemc.loading import load_any_motion
    from eemc.motion import save_motion
    from eemc.sim.playback import announce_viewer, play

    check_record(args, args.input, args.compare)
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


def play_run_file(args) -> int:
    """``python -m eemc play RUN.json``: :func:`eemc.sim.policy_run.play_policy`, then record
    and report.

    ``args`` has ``input`` (the run file), ``headless``, ``seconds``, ``seed``,
    ``record`` (a DeepMimic motion file to write: the simulated character at
    30 Hz) and ``json`` (print one JSON object on stdout); optionally ``emotion``
    (a preset name: :func:`eemc.sim.policy_run.play_policy_emotion`, then the
    classifier's reading of the recorded motion), ``intensity`` and ``method``.
    """
    from eemc.motion import save_motion
    from eemc.sim.policy_run import load_run_file, play_policy

    check_record(args, args.input)
    record = getattr(args, "record", None)
    seed = getattr(args, "seed", None)
    seed = 0 if seed is None else int(seed)
    emotion = getattr(args, "emotion", None)
    run = load_run_file(args.input)
    gui = not getattr(args, "headless", False)
    extra: dict = {}
    trained = None if emotion is None else _trained_policy(args, run, emotion)
    if emotion is None:
        result = play_policy(args.input, gui=gui, seconds=getattr(args, "seconds", None),
                             seed=seed)
    elif trained is not None:
        run = load_run_file(trained)
        result, extra = _play_trained(args, emotion, run, gui, seed)
    else:
        result, extra = _play_emotion(args, emotion, gui, seed)
    if record:
        save_motion(result.motion, record)
    summary = result.summary
    if getattr(args, "json", False):
        print(json.dumps({"file": str(args.input), "kind": "policy",
                          "policy": str(run.policy_path), "reference": str(run.motion_path),
                          "self_collision": run.self_collision, **summary.to_dict(),
                          "record": record, **extra}, indent=2))
    else:
        state = (f"fell after {summary.survived_seconds:.2f} s" if summary.fell
                 else f"walked {summary.survived_seconds:.2f} s without falling")
        print(f"played {args.input} (seed {seed}, start {summary.start_time:.3f} s, "
              f"{summary.mode}): {state}, {summary.distance_m:.2f} m at "
              f"{summary.root_speed_mps:.2f} m/s, joint error {summary.mean_joint_error_rad:.3f} "
              f"rad, root tilt {summary.root_tilt_deg:.1f} deg (reference "
              f"{summary.reference_root_tilt_deg:.1f}), {summary.real_time_factor:.1f}x real time")
        if extra:
            for line in _emotion_lines(extra):
                print(line)
    sys.stdout.flush()
    return 0


def _trained_policy(args, run, emotion: str) -> Path | None:
    """The run file of the policy trained on ``emotion`` that ``play`` uses instead of an
    edit, or None: none listed, or the command asks for an edit (an intensity below 1, a
    method, ``--pd-edit``)."""
    from eemc.emotions import preset_emotion

    path = run.emotion_policy(preset_emotion(emotion)[0])
    intensity = getattr(args, "intensity", None)
    if (path is None or getattr(args, "pd_edit", False) or getattr(args, "method", None)
            or (intensity is not None and float(intensity) < 1.0)):
        return None
    return path


def _reading(prediction) -> dict:
    """The classifier's reading of the recorded motion, as the report's ``predicted_*`` keys."""
    return {"predicted_pad": None if prediction is None else list(prediction.pad),
            "predicted_emotion": None if prediction is None else prediction.emotion,
            "predicted_sse": None if prediction is None else prediction.distance}


def _play_trained(args, emotion: str, run, gui: bool, seed: int):
    """``play RUN.json --emotion NAME`` with a policy trained on that emotion: its episode,
    unedited, and the report's emotion fields (as :func:`_play_emotion`'s)."""
    from eemc.emotions import preset_emotion
    from eemc.sim import policy_emotion as pe
    from eemc.sim.policy_run import play_policy

    from eemc.sim.policy_run import reference_intensity

    name, pad = preset_emotion(emotion)
    result = play_policy(run.path, gui=gui, seconds=getattr(args, "seconds", None), seed=seed)
    # the policy performs its reference as it is: the intensity that reference was edited at
    intensity = reference_intensity(run.motion_path)
    extra = {
        "emotion": name, "target_pad": list(pad), "method": "emotion policy",
        "emotion_policy": str(run.path), "requested_intensity": 1.0, "intensity": intensity,
        "intensity_reduced": False, "attempts": [], "follow_tempo": None,
        "baseline": f"the policy trained on the {name.lower()} walk ({run.path.name})",
        **_reading(pe.classify_recording(result.motion)),
    }
    return result, extra


def _play_emotion(args, emotion: str, gui: bool, seed: int):
    """``play RUN.json --emotion NAME``: the final attempt's EpisodeResult and the
    emotion fields of the report (``--json`` keys)."""
    from eemc.emotions import preset_emotion
    from eemc.sim import policy_emotion as pe
    from eemc.sim.policy_run import play_policy_emotion

    name, pad = preset_emotion(emotion)
    intensity = getattr(args, "intensity", None)
    method = getattr(args, "method", None) or "ae"

    def report_restart(attempt: pe.Attempt) -> None:
        if gui and attempt.failed:  # in a window the restart is visible: say why
            why = attempt.danger or "fell"
            print(f"intensity {attempt.intensity:.2f}: {why} after "
                  f"{attempt.survived_seconds:.2f} s, restarting at a lower intensity",
                  file=sys.stderr, flush=True)

    config = pe.EmotionPlayConfig(follow_tempo=not getattr(args, "keep_clock", False))
    episode = play_policy_emotion(args.input, pad, gui=gui, seconds=getattr(args, "seconds", None),
                                  seed=seed, method=method,
                                  intensity=1.0 if intensity is None else intensity,
                                  config=config, on_attempt=report_restart)
    prediction = pe.classify_recording(episode.result.motion)
    extra = {
        "emotion": name, "target_pad": list(episode.target_pad), "method": episode.method,
        "requested_intensity": episode.requested_intensity, "intensity": episode.intensity,
        "intensity_reduced": episode.intensity_reduced,
        "attempts": [attempt.to_dict() for attempt in episode.attempts],
        "follow_tempo": config.follow_tempo,
        "baseline": episode.baseline_source,
        **_reading(prediction),
    }
    return episode.result, extra


def _emotion_lines(extra: dict) -> list[str]:
    pad = " ".join(f"{axis} {value:+.2f}" for axis, value in zip("PAD", extra["target_pad"]))
    lines = [f"emotion {extra['emotion']} ({pad}, {extra['method']}, baseline: "
             f"{extra['baseline']})"]
    if extra["intensity_reduced"]:
        failed = ", ".join(f"{a['intensity']:.2f} ({a['danger'] or 'fell'} after "
                           f"{a['survived_seconds']:.2f} s)"
                           for a in extra["attempts"] if a["fell"] or a["danger"])
        lines.append(f"intensity reduced from {extra['requested_intensity']:.2f} to "
                     f"{extra['intensity']:.2f} to avoid a fall; tried {failed}")
    elif extra["method"] == "emotion policy" and extra["intensity"] < 1.0:
        lines.append(f"intensity {extra['intensity']:.2f}: the policy's reference is the edit at "
                     "that intensity")
    else:
        lines.append(f"intensity {extra['intensity']:.2f} (as requested)")
    if extra["predicted_pad"] is None:
        lines.append("classifier: the recorded motion is shorter than one LMA feature window")
    else:
        pad = " ".join(f"{axis} {value:+.2f}" for axis, value in zip("PAD", extra["predicted_pad"]))
        lines.append(f"classifier on the recorded motion: {pad} -> {extra['predicted_emotion']} "
                     f"(SSE {extra['predicted_sse']:.3f})")
    return lines

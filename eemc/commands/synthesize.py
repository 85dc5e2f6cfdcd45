"""``python -m eemc synthesize IN (--pad P A D | --emotion NAME) -o OUT``: perform a motion
with an emotion (thesis §4.3, §5.5-5.6).

Loads the baseline (DeepMimic JSON/.txt or BVH), edits it with
:class:`eemc.synthesis.synthesizer.Synthesizer`, writes the edited motion
(.json DeepMimic or .bvh: for a BVH input on another rig, on that rig,
:mod:`eemc.rig_export`), its record ``NAME.synthesis.json`` (target,
coefficients, timings, the :class:`SynthesisConfig`), and optionally a
side-by-side render (edited green, baseline orange).  The project's classifier
then reads the edited motion's emotion back.  Every input is checked before
anything is written.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from pathlib import Path
from eemc.commands import add_overwrite_input, guarded_inputs

HELP = "perform a motion with an emotion (PAD or a preset name): rules, coefficients, IK"


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from eemc.classifier import DEFAULT_MODEL_DIR
    from eemc.emotions import PRESET_NAMES
    from eemc.synthesis.config import METHODS, SynthesisConfig

    defaults = SynthesisConfig()
    parser.add_argument("input", metavar="IN", help="baseline motion: DeepMimic .json/.txt or .bvh")
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--pad", nargs=3, type=_float, metavar=("P", "A", "D"),
                        help="target Pleasure, Arousal, Dominance, each in [-1, 1]")
    target.add_argument("--emotion", metavar="NAME",
                        help=f"a preset emotion (any case): {', '.join(PRESET_NAMES)}")
    parser.add_argument("--method", choices=METHODS, default="style",
                        help="style (learned style layers, default: it measures better, "
                             "docs/synthesis_results.md), ae (the thesis's rules driven by the "
                             "autoencoder generator) or direct (the rules driven by the direct "
                             "generator)")
    parser.add_argument("--intensity", type=_float, default=1.0,
                        help="0 = the baseline, 1 = the full edit (default 1)")
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help="edited motion to write: .json (DeepMimic) or .bvh (for a BVH "
                             "input, on its own rig)")
    parser.add_argument("--render", metavar="OUT.gif",
                        help="also render edited (green) beside baseline (orange): .gif, .mp4 or .png")
    parser.add_argument("--json", action="store_true", help="print one JSON object with the results")
    parser.add_argument("--keyframe-step", type=int, default=defaults.keyframe_step,
                        help=f"frames between IK keyframes (default {defaults.keyframe_step})")
    parser.add_argument("--classifier", type=Path, default=DEFAULT_MODEL_DIR,
                        help="classifier model folder for predicted_pad (default: the shipped "
                             "models/classifier_softmax)")
    parser.add_argument("--generators", type=Path, default=None,
                        help="folder holding the generators' ae/ and direct/ model folders "
                             "(default models/generators_gait; models/generators holds the thesis's 25-feature ones)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--from-emotion", metavar="NAME",
                        help="the preset emotion the baseline already shows (default Neutral): "
                             "the style method takes its layer away first, the rules add the "
                             "generator's change from it to the target")
    source.add_argument("--from-pad", nargs=3, type=_float, metavar=("P", "A", "D"),
                        help="the PAD the baseline already shows (as --from-emotion)")
    add_overwrite_input(parser)
    parser.add_argument("--style-model", type=Path, default=None,
                        help="the style method's model folder (default models/style)")
    parser.add_argument("--humanoid-skeleton", action="store_true",
                        help="a .bvh output on the humanoid3d skeleton even when IN is a BVH on "
                             "another rig (default: on IN's own rig, as export --like writes it)")


def target_pad(args: argparse.Namespace) -> tuple[tuple[float, float, float], str | None]:
    """The target PAD and the preset's canonical name (None for --pad)."""
    from eemc.emotions import preset_emotion
    from eemc.errors import InputError

    if args.emotion is not None:
        name, pad = preset_emotion(args.emotion)
        return pad, name
    pad = tuple(float(v) for v in args.pad)
    if not all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in pad):
        raise InputError(f"--pad values must be numbers in [-1, 1], not {' '.join(map(str, args.pad))}")
    return pad, None


def baseline_pad(args: argparse.Namespace) -> tuple[float, float, float] | None:
    """What the baseline already shows (--from-emotion / --from-pad), None if not given."""
    from eemc.emotions import preset_emotion
    from eemc.errors import InputError

    if args.from_emotion is not None:
        return preset_emotion(args.from_emotion)[1]
    if args.from_pad is None:
        return None
    pad = tuple(float(v) for v in args.from_pad)
    if not all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in pad):
        raise InputError(f"--from-pad values must be numbers in [-1, 1], not "
                         f"{' '.join(map(str, args.from_pad))}")
    return pad


def run(args: argparse.Namespace) -> int:
    from eemc.classifier import classify_motion, load_pad_regressor
    from eemc.errors import InputError
    from eemc.loading import load_any_motion
    from eemc.render import RenderConfig, output_kind, render_motion
    from eemc.synthesis.edit_files import check_edit_output, record_extra, source_rig, write_edit
    from eemc.synthesis.config import SynthesisConfig, check_intensity
    from eemc.synthesis.lma_target import ModelGenerator
    from eemc.synthesis.synthesizer import Synthesizer

    # Check everything before anything is written.
    pad, emotion = target_pad(args)
    source_pad = baseline_pad(args)
    intensity = check_intensity(args.intensity)
    from eemc.files import atomic_path, check_output

    output = check_edit_output(args.output, args.input, guarded_inputs(args, args.input))
    if args.render:
        output_kind(args.render)
        check_output(args.render, "--render", (), (args.input, output))
    try:
        config = SynthesisConfig(keyframe_step=args.keyframe_step)
    except ValueError as exc:
        raise InputError(f"bad option: {exc}") from None
    motion = load_any_motion(args.input)
    rig = source_rig(args.input, output, args.humanoid_skeleton)
    regressor = load_pad_regressor(args.classifier)

    with Synthesizer(config, ModelGenerator(args.generators) if args.generators else None,
                     style_model=args.style_model) as synthesizer:
        synthesizer.warm_up(args.method)
        try:
            result = synthesizer.synthesize(motion, pad, args.method, intensity, source_pad)
        except InputError as exc:
            if exc.path is not None:
                raise
            raise InputError(str(exc), args.input) from None   # the motion's fault: name it

    classification = classify_motion(regressor, result.motion).final
    extra = record_extra(args.input, output, emotion, classification)
    predicted = extra["predicted_pad"]
    pad_error = float(math.dist(predicted, pad))
    rendered = None
    # All or nothing: every file goes to a temporary beside it, and all are renamed into
    # place only once the last one is written (a failed or interrupted render leaves the
    # earlier outputs as they were, and no temporary behind).
    with contextlib.ExitStack() as stack:
        record = write_edit(result, output, stack, source=args.input, rig=rig, extra=extra)
        if args.render:
            render_tmp = stack.enter_context(atomic_path(args.render))
            render_motion(result.motion, render_tmp, RenderConfig(), reference=motion)
            rendered = str(args.render)

    if args.json:
        print(json.dumps({
            "output": str(output), "record": str(record), "render": rendered,
            "input": str(args.input), "emotion": emotion, "target_pad": list(pad),
            "method": result.method, "intensity": result.intensity,
            "coefficients": result.coefficients.to_dict(),
            "synthesis_seconds": result.synthesis_seconds, "timings": result.timings,
            "predicted_pad": predicted, "predicted_emotion": classification.emotion,
            "pad_error": pad_error, "num_frames": result.motion.num_frames,
            "num_keyframes": int(result.keyframes.shape[0]),
            "tempo": result.applied_pace.tempo, "stride_scale": result.applied_pace.stride,
            "duration_seconds": result.motion.duration, "pace_note": result.pace_note,
            "style_note": result.style_note}), flush=True)
        return 0
    _print_summary(result, motion, output, record, emotion, pad, extra, pad_error, rendered)
    return 0


def _print_summary(result, motion, output, record, emotion, pad, extra: dict, pad_error: float,
                   rendered: str | None) -> None:
    """The text report of a synthesis (without ``--json``)."""
    coefficients = "  ".join(f"{k} {v:.3f}" for k, v in result.coefficients.to_dict().items())
    print(f"wrote {output} ({result.motion.num_frames} frames, {result.keyframes.shape[0]} "
          f"keyframes) and {record}")
    print(f"  target     {emotion or 'PAD'} ({', '.join(f'{v:+.2f}' for v in pad)}), "
          f"method {result.method}, intensity {result.intensity:g}")
    if result.method != "style":
        print(f"  coefficients {coefficients}")
    elif result.style_note:
        print(f"  style      {result.style_note}")
    pace = result.applied_pace
    print(f"  pace       tempo {pace.tempo:.2f}, stride {pace.stride:.2f}: {motion.duration:.2f} s -> "
          f"{result.motion.duration:.2f} s" + (f" ({result.pace_note})" if result.pace_note else ""))
    print(f"  edit took {result.synthesis_seconds * 1000:.0f} ms")
    print(f"  classifier {', '.join(f'{v:+.2f}' for v in extra['predicted_pad'])} -> "
          f"{extra['predicted_emotion']} (PAD error {pad_error:.2f})")
    if rendered:
        print(f"  rendered   {rendered}")
    sys.stdout.flush()

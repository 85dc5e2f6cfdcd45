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

MOTION_OUTPUTS = (".json", ".txt", ".bvh")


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
                             "models/classifier)")
    parser.add_argument("--generators", type=Path, default=None,
                        help="folder holding the generators' ae/ and direct/ model folders "
                             "(default models/generators)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--from-emotion", metavar="NAME",
                        help="style method: the preset emotion the baseline already shows "
                             "(its layer is taken away first; default Neutral)")
    source.add_argument("--from-pad", nargs=3, type=_float, metavar=("P", "A", "D"),
                        help="style method: the PAD the baseline already shows")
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


def _source_rig(source: str, output: Path, humanoid: bool):
    """The input's own BVH when the edit goes back onto its rig (a .bvh output of a BVH
    input that is not humanoid3d-shaped, without ``--humanoid-skeleton``), else None."""
    if humanoid or output.suffix.lower() != ".bvh" or Path(source).suffix.lower() != ".bvh":
        return None
    from eemc.bvh import read_bvh
    from eemc.export import is_humanoid_bvh

    bvh = read_bvh(source)
    return None if is_humanoid_bvh(bvh) else bvh


def run(args: argparse.Namespace) -> int:
    from eemc.classifier import classify_motion, load_pad_regressor
    from eemc.errors import InputError
    from eemc.loading import load_any_motion
    from eemc.render import output_kind
    from eemc.synthesis.config import SynthesisConfig, check_intensity
    from eemc.synthesis.lma_target import ModelGenerator
    from eemc.synthesis.synthesizer import Synthesizer, synthesis_record_path

    # Check everything before anything is written.
    pad, emotion = target_pad(args)
    source_pad = baseline_pad(args)
    intensity = check_intensity(args.intensity)
    output = Path(args.output)
    if output.suffix.lower() not in MOTION_OUTPUTS:
        raise InputError(f"unknown output type {output.suffix or '(none)'}; expected .json "
                         "(DeepMimic) or .bvh", output)
    from eemc.files import check_output

    check_output(output, "the output", (), guarded_inputs(args, args.input))
    check_output(synthesis_record_path(output), "the record", (), (args.input,))
    if args.render:
        output_kind(args.render)
        check_output(args.render, "--render", (), (args.input, output))
    try:
        config = SynthesisConfig(keyframe_step=args.keyframe_step)
    except ValueError as exc:
        raise InputError(f"bad option: {exc}") from None
    motion = load_any_motion(args.input)
    source_rig = _source_rig(args.input, output, args.humanoid_skeleton)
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
    predicted = [float(v) for v in classification.pad]
    pad_error = float(math.dist(predicted, pad))
    record = synthesis_record_path(output)
    rendered = _write_outputs(args, result, motion, output, record, source_rig, extra={
        "input": str(args.input), "output": str(output), "emotion": emotion,
        "predicted_pad": predicted, "predicted_emotion": classification.emotion})
    _print_result(args, result, motion, output, record, rendered, emotion, pad, predicted,
                  classification.emotion, pad_error)
    return 0


def _write_outputs(args: argparse.Namespace, result, motion, output: Path, record: Path,
                   source_rig, extra: dict) -> str | None:
    """Write the edited motion (as the source rig's BVH, humanoid BVH or DeepMimic JSON),
    its record (with ``extra``) and the ``--render`` video; return the render's path or None."""
    from eemc.files import atomic_path
    from eemc.render import RenderConfig, render_motion
    from eemc.synthesis.synthesizer import save_synthesis_record

    rendered = None
    # All or nothing: every file goes to a temporary beside it, and all are renamed into
    # place only once the last one is written (a failed or interrupted render leaves the
    # earlier outputs as they were, and no temporary behind).
    with contextlib.ExitStack() as stack:
        motion_tmp = stack.enter_context(atomic_path(output))
        record_tmp = stack.enter_context(atomic_path(record))
        if source_rig is not None:
            from eemc.bvh import write_bvh
            from eemc.rig_export import export_like

            write_bvh(export_like(result.motion, source_rig, args.input).bvh, motion_tmp)
        elif output.suffix.lower() == ".bvh":
            from eemc.export import export_motion_bvh

            export_motion_bvh(result.motion, motion_tmp)
        else:
            from eemc.motion import save_motion

            save_motion(result.motion, motion_tmp)
        save_synthesis_record(result, record_tmp, extra=extra)
        if args.render:
            render_tmp = stack.enter_context(atomic_path(args.render))
            render_motion(result.motion, render_tmp, RenderConfig(), reference=motion)
            rendered = str(args.render)
    return rendered


def _print_result(args: argparse.Namespace, result, motion, output: Path, record: Path,
                  rendered: str | None, emotion: str | None, pad, predicted: list[float],
                  predicted_emotion: str, pad_error: float) -> None:
    """What ``run`` prints: one JSON object with ``--json``, else a few lines of text."""
    if args.json:
        print(json.dumps({
            "output": str(output), "record": str(record), "render": rendered,
            "input": str(args.input), "emotion": emotion, "target_pad": list(pad),
            "method": result.method, "intensity": result.intensity,
            "coefficients": result.coefficients.to_dict(),
            "synthesis_seconds": result.synthesis_seconds, "timings": result.timings,
            "predicted_pad": predicted, "predicted_emotion": predicted_emotion,
            "pad_error": pad_error, "num_frames": result.motion.num_frames,
            "num_keyframes": int(result.keyframes.shape[0]),
            "tempo": result.applied_pace.tempo, "stride_scale": result.applied_pace.stride,
            "duration_seconds": result.motion.duration, "pace_note": result.pace_note,
            "style_note": result.style_note}), flush=True)
        return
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
    print(f"  classifier {', '.join(f'{v:+.2f}' for v in predicted)} -> {predicted_emotion} "
          f"(PAD error {pad_error:.2f})")
    if rendered:
        print(f"  rendered   {rendered}")
    sys.stdout.flush()

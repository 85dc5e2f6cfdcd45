"""Emotion references for the physics characters: the walk's gait cycle edited to each emotion.

    python scripts/emotion_references.py [--method style] [--emotions Sad Tired ...]
                                         [--intensity 1] [--min-tempo K] [--min-stride S]
                                         [--baseline CLIP] [--out data/motions/emotions]
                                         [--train-args data/train_args] [--args-out DIR]

For each of the six emotions of the thesis's user test, the spacetime walk's reference
(``humanoid3d_walk.txt``, the cycle ``data/train_args/walk.json`` imitates) is edited by the
synthesizer at ``--intensity`` (default 1; each row of the manifest says which), its
tempo and stride no lower than ``--min-tempo`` and ``--min-stride`` where they are given
(the style method's pace bounds raised: the posture keeps its full intensity while the
walk keeps more of its speed, which PD tracking of a policy warm-started on the walk
follows), and written
as a looping DeepMimic motion,
``OUT/humanoid3d_walk_<emotion>.txt``, on its own clock (the edit's tempo and stride), with a
training-arguments file ``walk_<emotion>.json`` beside the walk's: the walk's settings, the
same spacetime bounds (``data/bounds/default.txt``) and allowed contacts (the feet,
``data/contacts/humanoid3d_walk.txt``), and the new reference (``env_args.motion``).
``--baseline CLIP`` edits another looping walk instead (e.g. a converted Bandai walk, where
the DeepMimic walk's edit does not read as the emotion); its edit is turned to travel along
+X from the origin with its lowest sole on the floor (``spacetime.references``), as the
walk's reference does, since the warm-started policy observes the root's world orientation.
``OUT/manifest.json`` records, per reference, the command, baseline and style model that made it, the
classifier's reading and its tempo and stride; emotions not asked for keep their rows and
files (a shipped policy was trained on them).  An emotion policy is then trained warm from the shipped walk::

    python scripts/train.py data/train_args/walk_sad.json --id walk_sad --init models/policies/walk

The style layers are learned from the Bandai clips, so the references carry their
CC BY-NC 4.0 notice (``OUT/ATTRIBUTION.md``).
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from eemc import emotions  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.files import atomic_write, shown_path  # noqa: E402

DEFAULT_OUT = REPO / "data" / "motions" / "emotions"
"""Where the shipped references live (their policies' training arguments in data/train_args)."""

ATTRIBUTION = """# Emotion references: attribution and licence

Every `humanoid3d_walk_<emotion>.txt` here is a walk edited by EEMC's synthesizer
(`scripts/emotion_references.py`; `manifest.json` names the command and the baseline of
each): DeepMimic's `humanoid3d_walk.txt` (shipped with pybullet), or where the row's
`baseline` says so, a Bandai walk converted by EEMC.  The style layers that make the edit are learned from the
**Bandai-Namco-Research-Motiondataset** by Bandai Namco Research Inc.
(github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset), licensed
**CC BY-NC 4.0** (https://creativecommons.org/licenses/by-nc/4.0/): non-commercial use, with
attribution.  These derived files carry the same licence.
"""


def reference_name(emotion: str) -> str:
    """``humanoid3d_walk_<emotion>.txt``, lower case."""
    return f"humanoid3d_walk_{emotion.lower()}.txt"


def train_arguments(walk_arguments: dict, motion: Path) -> dict:
    """The walk's training arguments with ``motion`` as the reference (repository-relative
    where it is inside the repository)."""
    arguments = json.loads(json.dumps(walk_arguments))
    arguments["env_args"]["motion"] = shown_path(motion, REPO)
    return arguments


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="style", choices=("style", "ae", "direct"),
                        help="synthesis method (default style: its edits read as the emotion)")
    parser.add_argument("--emotions", nargs="+", default=list(emotions.USER_TEST_EMOTIONS),
                        help="emotion names (default the six of the user test)")
    parser.add_argument("--intensity", type=float, default=1.0,
                        help="intensity of the edit, in [0, 1] (default 1): a lower one for an "
                             "emotion whose full edit moves faster than PD tracking follows")
    parser.add_argument("--min-tempo", type=float, default=None,
                        help="lowest tempo the edit may take (style method; default its own "
                             "bound): a slow emotion's posture at full intensity, at more pace")
    parser.add_argument("--min-stride", type=float, default=None,
                        help="lowest stride scale the edit may take (style method; default its "
                             "own bound)")
    parser.add_argument("--baseline", type=Path, default=None,
                        help="a looping walk to edit instead of the walk's reference (its edit "
                             "is turned along +X from the origin, soles on the floor)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--train-args", type=Path, default=REPO / "data" / "train_args",
                        help="folder of the training-arguments files (the walk's is read there)")
    parser.add_argument("--args-out", type=Path, default=None,
                        help="where the references' training-arguments files are written "
                             "(default: --train-args when --out is data/motions/emotions, "
                             "else --out)")
    args = parser.parse_args(argv)
    if args.args_out is None:
        args.args_out = (args.train_args if args.out.resolve() == DEFAULT_OUT.resolve()
                         else args.out)
    command = ("python scripts/emotion_references.py "
               + shlex.join(argv if argv is not None else sys.argv[1:])).strip()
    try:
        return _write_references(args, command)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _write_references(args, command: str) -> int:
    from eemc.classifier import classify_motion, load_pad_regressor
    from eemc.motion import load_motion, save_motion
    from eemc.synthesis.synthesizer import Synthesizer
    from spacetime.env import motion_file_for
    from spacetime.references import placed_reference, reference_config

    from eemc.synthesis.config import check_intensity

    names = [emotions.preset_emotion(e)[0] for e in args.emotions]
    check_intensity(args.intensity)
    config = reference_config(args.min_tempo, args.min_stride, args.method)
    walk_args_path = args.train_args / "walk.json"
    try:
        walk_arguments = json.loads(walk_args_path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the walk's training arguments ({exc})", walk_args_path) from None
    source = (args.baseline if args.baseline is not None
              else motion_file_for(walk_arguments.get("env_args", {}).get("task", "walk")))
    baseline = load_motion(source)
    if not baseline.loop:
        raise InputError("a reference baseline must be a looping clip (\"Loop\": \"wrap\")", source)
    baseline_name = (shown_path(args.baseline, REPO) if args.baseline is not None
                     else f"pybullet_data/data/motions/{source.name}")
    regressor = load_pad_regressor()
    manifest_path = args.out / "manifest.json"
    try:   # the emotions not asked for keep their rows (a shipped policy was trained on them)
        rows = json.loads(manifest_path.read_text())["references"]
    except (OSError, ValueError, KeyError):
        rows = {}
    for row in rows.values():      # rows written before the options: intensity 1, the walk
        row.setdefault("intensity", 1.0)
        row.setdefault("baseline", "pybullet_data/data/motions/humanoid3d_walk.txt")
    with Synthesizer(config=config) as synthesizer:
        style_created = (synthesizer.style_model.manifest.get("created_utc")
                         if args.method == "style" else None)
        for emotion in names:
            result = synthesizer.synthesize(baseline, emotions.PRESETS[emotion], args.method,
                                            args.intensity)
            path = args.out / reference_name(emotion)
            edited = result.motion if args.baseline is None else placed_reference(result.motion)
            save_motion(edited, path)
            reading = classify_motion(regressor, edited).final
            arguments_path = args.args_out / f"walk_{emotion.lower()}.json"
            with atomic_write(arguments_path) as handle:
                json.dump(train_arguments(walk_arguments, path), handle, indent=2)
                handle.write("\n")
            rows[emotion] = {
                "file": path.name, "train_args": arguments_path.name,
                "target_pad": list(emotions.PRESETS[emotion]),
                "classifier_pad": [round(float(v), 4) for v in reading.pad],
                "classifier_emotion": reading.emotion,
                "tempo": round(float(result.applied_pace.tempo), 4),
                "stride_scale": round(float(result.applied_pace.stride), 4),
                "cycle_seconds": round(float(edited.duration), 4),
                "baseline": baseline_name,
                "command": command, "method": args.method, "intensity": args.intensity,
                "tempo_bounds": list(config.style.tempo_bounds),
                "stride_bounds": list(config.style.stride_bounds),
                "style_model_created_utc": style_created,
            }
            print(f"{emotion:9s} tempo {result.applied_pace.tempo:.2f} stride {result.applied_pace.stride:.2f} "
                  f"cycle {result.motion.duration:.2f} s, read as {reading.emotion} -> {path}")
    manifest = {"command": "python scripts/emotion_references.py (each reference's own "
                           "command and baseline are in its row)", "method": args.method,
                "classifier": str(regressor.manifest.get("kind", "")),
                "bounds": walk_arguments["env_args"].get("bound"),
                "contacts": walk_arguments["env_args"].get("contact"),
                "licence": "CC BY-NC 4.0 (ATTRIBUTION.md)", "references": rows}
    with atomic_write(manifest_path) as handle:
        json.dump(manifest, handle, indent=2)
        handle.write("\n")
    with atomic_write(args.out / "ATTRIBUTION.md") as handle:
        handle.write(ATTRIBUTION)
    return 0


if __name__ == "__main__":
    sys.exit(main())

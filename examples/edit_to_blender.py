"""Edit a clip to an emotion and export it as BVH for Blender (thesis §4.3).

    python examples/edit_to_blender.py data/motions/bandai_walk_neutral.json Sad -o sad.bvh
    python examples/edit_to_blender.py walk.bvh Happy --method direct --intensity 0.7 -o happy.bvh

The baseline (DeepMimic .json/.txt or BVH) is performed with the emotion by the
kinematic synthesizer; the result is written as a humanoid3d BVH in metres
(Blender: File > Import > Motion Capture (.bvh), scale 1, forward -Z, up Y).
The classifier then reads the edited clip back, to show how well the edit took.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

# Run from a checkout without installing EEMC (as scripts/ do).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.classifier import classify_motion, load_pad_regressor  # noqa: E402
from eemc.emotions import PRESETS  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.export import export_motion_bvh  # noqa: E402
from eemc.loading import load_any_motion  # noqa: E402
from eemc.synthesis.synthesizer import Synthesizer  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", help="motion to edit: DeepMimic .json/.txt or .bvh")
    parser.add_argument("emotion", help=f"one of {', '.join(PRESETS)}")
    parser.add_argument("-o", "--output", required=True, help="BVH file to write")
    parser.add_argument("--method", choices=("ae", "direct"), default="ae",
                        help="PAD -> LMA generator (default ae, the autoencoder)")
    parser.add_argument("--intensity", type=float, default=1.0, help="0 = baseline ... 1 = full edit")
    args = parser.parse_args(argv)
    names = {name.lower(): name for name in PRESETS}
    emotion = names.get(args.emotion.lower())
    try:
        if emotion is None:
            raise InputError(f"unknown emotion {args.emotion!r}; expected one of {', '.join(PRESETS)}")
        baseline = load_any_motion(args.baseline)
        with Synthesizer() as synthesizer:
            result = synthesizer.synthesize(baseline, PRESETS[emotion], args.method, args.intensity)
        export_motion_bvh(result.motion, args.output)
        read_back = classify_motion(load_pad_regressor(), result.motion).final
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    c = result.coefficients.to_dict()
    print(f"edited {args.baseline} to {emotion} ({args.method}, intensity {args.intensity}) "
          f"in {result.synthesis_seconds:.2f} s; coefficients {c}")
    print(f"wrote {args.output}; the classifier reads it as {read_back.emotion} "
          f"PAD ({read_back.pad[0]:+.2f}, {read_back.pad[1]:+.2f}, {read_back.pad[2]:+.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

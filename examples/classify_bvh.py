"""Classify the emotion of a BVH file (thesis §4.2): LMA features -> PAD -> nearest emotion.

    python examples/classify_bvh.py walk.bvh
    python examples/classify_bvh.py tests/fixtures/bandai/dataset-1_walk_sad_001.bvh

A Bandai BVH is retargeted to humanoid3d on load (a humanoid3d BVH exported by
EEMC, or a DeepMimic .json/.txt motion, loads as is).  Prints the PAD
prediction, the closest of the ten preset emotions and how the prediction
moved batch by batch (thesis Algorithm 4.2).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

# Run from a checkout without installing EEMC (as scripts/ do).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.classifier import DEFAULT_MODEL_DIR, classify_motion, load_pad_regressor  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.loading import load_any_motion  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("motion", help="a .bvh file (or a DeepMimic .json/.txt motion)")
    parser.add_argument("--model", default=DEFAULT_MODEL_DIR, help="classifier model folder")
    args = parser.parse_args(argv)
    try:
        motion = load_any_motion(args.motion)
        regressor = load_pad_regressor(args.model)
        result = classify_motion(regressor, motion)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    final = result.final
    print(f"{args.motion}: {motion.num_frames} frames, {motion.duration:.2f} s, "
          f"{final.num_feature_sets} LMA feature sets")
    print(f"PAD = ({final.pad[0]:+.2f}, {final.pad[1]:+.2f}, {final.pad[2]:+.2f})")
    print(f"closest emotion: {final.emotion} (squared error {final.distance:.3f}, {final.colour})")
    for batch in result.batches:
        print(f"  batch {batch.index}: {batch.emotion:<10} "
              f"({batch.pad[0]:+.2f}, {batch.pad[1]:+.2f}, {batch.pad[2]:+.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

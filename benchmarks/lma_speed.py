"""Cost of LMA feature extraction per frame (target: well under 1 ms per frame).

    python benchmarks/lma_speed.py [--frames 30000]

Streams pybullet_data's humanoid3d walk (looped) through :class:`eemc.lma.LMAExtractor`
one frame at a time, as the live system does, and times every push; then times the
batch :func:`eemc.lma.extract_lma_feature_sets` over the same frames.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from eemc import lma  # noqa: E402
from eemc.motion import load_motion  # noqa: E402


def walk_frames(num_frames: int):
    import pybullet_data

    walk = load_motion(Path(pybullet_data.getDataPath()) / "data" / "motions"
                       / "humanoid3d_walk.txt")
    # Repeat the cycle (its last frame is the first one again), moving each copy forward.
    cycle = walk.num_frames - 1
    positions, orientations = walk.link_frames
    shift = positions[-1, 0] - positions[0, 0]
    shift[1] = 0.0
    index = np.arange(num_frames)
    positions = positions[index % cycle] + (index // cycle)[:, None, None] * shift
    orientations = orientations[index % cycle]
    durations = np.full(num_frames, walk.frame_durations[0])
    return positions, orientations, durations


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30000)
    parser.add_argument("--pool-rate", type=float, default=-1.0)
    args = parser.parse_args(argv)
    config = lma.LMAConfig(pool_rate=args.pool_rate)
    positions, orientations, durations = walk_frames(args.frames)

    extractor = lma.LMAExtractor(config)
    costs = np.empty(args.frames)
    clock = time.perf_counter
    for i in range(args.frames):
        start = clock()
        extractor.push(positions[i], orientations[i], durations[i])
        costs[i] = clock() - start
    window = extractor.window_frames
    ends = costs[window - 1::window]

    start = clock()
    batch = lma.extract_from_link_frames(positions, orientations, durations, config)
    batch_seconds = clock() - start

    us = 1e6
    print(f"frames: {args.frames}, window: {window} frames, feature sets: {len(extractor.records)}")
    print(f"streaming push, mean per frame:     {costs.mean() * us:8.1f} us")
    print(f"streaming push, median per frame:   {np.median(costs) * us:8.1f} us")
    print(f"streaming push, window-end frames:  {np.median(ends) * us:8.1f} us median, "
          f"{np.percentile(ends, 99) * us:.1f} us p99, {ends.max() * us:.1f} us max")
    print(f"batch (extract_from_link_frames):   {batch_seconds / args.frames * us:8.1f} us per frame "
          f"({len(batch.frame_counters)} feature sets)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

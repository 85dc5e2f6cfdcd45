"""Latency of emotionally expressive motion synthesis on a 10 s walk.

    python benchmarks/synthesis_latency.py [--emotion Sad] [--method style ae direct] [--repeats 9]
                                           [--motion data/motions/bandai_walk_neutral.json]

The baseline is the bundled neutral Bandai walk (a looping 2.1 s clip) played
for 10 s at 30 fps: 301 frames, 61 keyframes at the default step of 5.

- **Kinematic batch mode**: seconds from the request (a target emotion) to
  the fully edited clip: PAD -> LMA generation, Eq. 4.1 coefficients by Powell,
  the six rules on every keyframe, PyBullet IK of all keyframes, interpolation
  and the foot lock.  ``warm`` requests reuse the analysed baseline (its LMA
  feature sets and heading frames, recorded once per baseline, thesis §5.5);
  ``cold`` ones analyse it as part of the request, the rules' response (its probe edits,
  remembered per process by the clip's content) included.  Start-up (PyBullet, model
  loading) is excluded, as the thesis's timings exclude it.
- **Per-frame mode**: milliseconds per frame of
  :meth:`FrameSynthesizer.edit` over the 301 frames, ``--frame-passes`` times in one
  stream (each pass's median printed beside the overall one; rules, one IK solve,
  neck tilt, intensity blend, foot lock), then again with every IK solve
  starting from the pose itself instead of the last frame's solution (the
  warm start's gain, measured in the same run).

Wall-clock and process CPU time are both printed: on a shared machine the wall
time includes other jobs' time on the cores.  Targets: thesis < 3 s, Aristidou
et al. about 12 s; ours <= 0.3 s median for the batch, <= 5 ms per frame.

Uses the shipped PAD -> LMA generator (``eemc.generators``); with
``--stub-generator`` (or when it is not installed) the generator is replaced
by the baseline's mean features scaled by 0.8, which costs nothing and makes
the same IK work.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.emotions import PRESETS  # noqa: E402
from eemc.lma import extract_lma_features  # noqa: E402
from eemc.motion import Motion, load_motion  # noqa: E402
from eemc.synthesis import batch_edit, lma_target  # noqa: E402
from eemc.synthesis import synthesizer as synth  # noqa: E402
from eemc.synthesis.config import METHODS  # noqa: E402
from eemc.synthesis.frame_synthesizer import FrameSynthesizer  # noqa: E402
from eemc.synthesis.ik import IKSolver  # noqa: E402
from eemc.synthesis.lma_target import ModelGenerator  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_MOTION = REPO / "data" / "motions" / "bandai_walk_neutral.json"


def ten_second_clip(motion: Motion, seconds: float = 10.0, fps: float = 30.0) -> Motion:
    """A looping motion played for ``seconds`` at ``fps`` (root displaced each cycle)."""
    return motion.sample(np.arange(int(round(seconds * fps)) + 1) / fps)


def pick_generator(motion: Motion, stub: bool, folder: Path | None = None):
    if not stub:
        try:
            import eemc.generators  # noqa: F401

            generator = ModelGenerator(folder) if folder else lma_target.default_generator
            return generator, f"eemc.generators ({folder or 'models/generators_gait'})"
        except ImportError:
            pass
    mean = extract_lma_features(motion).mean(axis=0)
    return (lambda pad, method: mean * 0.8), "stub (baseline mean x 0.8)"


def timed(function):
    wall, cpu = time.perf_counter(), time.process_time()
    value = function()
    return value, time.perf_counter() - wall, time.process_time() - cpu


class ColdIKSolver(IKSolver):
    """The IK solver without the per-frame warm start: every solve starts from the pose
    itself, for up to ``max_iterations`` steps (what per-frame mode did before)."""

    def solve(self, pose, targets, start=None, place_feet=True):
        return super().solve(pose, targets, place_feet=place_feet)


def time_method(clip: Motion, generator, generator_name: str, pad, method: str, args) -> None:
    """Print the batch and per-frame timings of one method."""
    print(f"baseline: {args.motion.name} played for {clip.duration:.1f} s ({clip.num_frames} frames), "
          f"target {args.emotion} {pad}, method {method}, generator {generator_name}")

    with synth.Synthesizer(generator=generator) as synthesizer:
        synthesizer.warm_up(method)
        cold_wall, cold_cpu, warm_wall, warm_cpu, stages = [], [], [], [], []
        for _ in range(args.repeats):
            synthesizer._baseline = None           # analyse the baseline inside the request,
            batch_edit.forget_responses()          # the rules' response too
            result, wall, cpu = timed(lambda: synthesizer.synthesize(clip, pad, method))
            cold_wall.append(wall)
            cold_cpu.append(cpu)
            result, wall, cpu = timed(lambda: synthesizer.synthesize(clip, pad, method))
            warm_wall.append(wall)
            warm_cpu.append(cpu)
            stages.append(result.timings)
        keys = result.keyframes.shape[0]
    median = statistics.median
    print(f"kinematic batch mode, {keys} keyframes, median of {args.repeats}:")
    print(f"  request -> edited clip, warm baseline: {median(warm_wall):.3f} s wall "
          f"({median(warm_cpu):.3f} s CPU)")
    print(f"  request -> edited clip, cold baseline: {median(cold_wall):.3f} s wall "
          f"({median(cold_cpu):.3f} s CPU)")
    names = [name for name in stages[0] if name != "total"]
    print("  stages (warm, median ms): " + ", ".join(
        f"{name} {1000 * median(s[name] for s in stages):.1f}" for name in names))

    poses = [clip.slice(frame, frame + 1) for frame in range(clip.num_frames)]
    period = clip.duration + float(clip.frame_durations[0])
    for label, solver in (("", None), (", IK from each pose itself (no warm start)", ColdIKSolver())):
        with FrameSynthesizer(clip, generator=generator, solver=solver) as frames:
            frames.set_target(pad, method, now=-10.0)   # fade finished before frame 0
            passes = []                                 # (wall ms, cpu ms) per frame, per pass
            for number in range(args.frame_passes):     # the stream goes on, pass after pass
                wall_ms, cpu_ms = [], []
                for pose, now in zip(poses, clip.frame_times + number * period):
                    _, wall, cpu = timed(lambda: frames.edit(pose, float(now)))
                    wall_ms.append(1000 * wall)
                    cpu_ms.append(1000 * cpu)
                passes.append((wall_ms, cpu_ms))
        if solver is not None:
            solver.close()
        walls = [median(wall) for wall, _ in passes]
        wall_ms = [ms for wall, _ in passes for ms in wall]
        cpu_ms = [ms for _, cpu in passes for ms in cpu]
        print(f"per-frame mode{label}, {args.frame_passes} x {clip.num_frames} frames: median "
              f"{median(wall_ms):.2f} ms wall ({median(cpu_ms):.2f} ms CPU), 95th percentile "
              f"{np.percentile(wall_ms, 95):.2f} ms wall; medians of the passes "
              + ", ".join(f"{ms:.2f}" for ms in walls) + " ms")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--motion", type=Path, default=DEFAULT_MOTION)
    parser.add_argument("--emotion", default="Sad", choices=sorted(PRESETS))
    parser.add_argument("--method", nargs="+", default=list(METHODS), choices=METHODS,
                        help="methods to time, one after the other (default: every method)")
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--frame-passes", type=int, default=3,
                        help="passes of per-frame mode over the clip, one stream (default 3): "
                             "each pass's median is printed, as this shared machine's speed "
                             "changes from one to the next")
    parser.add_argument("--stub-generator", action="store_true")
    parser.add_argument("--generators", type=Path, default=None,
                        help="folder with the generators' ae/ and direct/ (default models/generators_gait)")
    args = parser.parse_args()

    clip = ten_second_clip(load_motion(args.motion))
    generator, generator_name = pick_generator(clip, args.stub_generator, args.generators)
    pad = PRESETS[args.emotion]
    for method in args.method:
        time_method(clip, generator, generator_name, pad, method, args)
    print("targets: batch <= 0.3 s median (thesis < 3 s, Aristidou et al. ~12 s); "
          "per-frame <= 5 ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

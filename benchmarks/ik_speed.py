"""Speed and accuracy of the IK solver (eemc.synthesis.ik) on a 10 s walk.

    python benchmarks/ik_speed.py [--keyframe-step 5] [--repeats 5] [--iterations 20]

The walk is pybullet_data's humanoid3d_walk.txt looped to 10 s at 30 fps
(300 frames); keyframes are every ``--keyframe-step``-th frame (60 by default).
Two sets of targets, both with the pelvis lowered 4 cm (so the legs bend to
keep the planted feet where they were):

- ``reachable``: chest, neck, hands and elbows where FK puts them in a copy of
  the walk whose upper-body joints were turned by random angles (about
  0.15 rad): a pose reaching every target exists, so the errors measure the
  solver.
- ``rule-like``: the kind of edit the synthesis rules ask for (thesis
  Table 5.4): chest 2 cm forward and 1 cm down, hands 8 cm towards the
  pelvis, elbows 4 cm away from it.  These are not all reachable at once
  (bones do not stretch), so their errors include what no pose could reach.

Printed: median milliseconds per keyframe for ``solve_motion`` (batch mode) and
per call of ``solve`` on one-frame poses (per-frame mode), and the target errors.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc import humanoid as hum  # noqa: E402
from eemc import rotations as rot  # noqa: E402
from eemc.motion import Motion, load_motion  # noqa: E402
from eemc.synthesis import ik  # noqa: E402

PELVIS_DROP = np.array([0.0, -0.04, 0.0])
"""Pelvis displacement of both scenarios, metres."""


def walk_clip(seconds: float = 10.0) -> Motion:
    """pybullet_data's walk cycle repeated to ``seconds`` seconds."""
    import pybullet_data

    cycle = load_motion(Path(pybullet_data.getDataPath()) / "data" / "motions" / "humanoid3d_walk.txt")
    num_cycles = int(np.ceil(seconds / cycle.duration))
    shift = cycle.root_positions[-1] - cycle.root_positions[0]
    shift[1] = 0.0
    # The last frame of the cycle repeats the first: drop it from every copy.
    repeat = lambda array: np.concatenate([array[:-1]] * num_cycles)  # noqa: E731
    clip = Motion(repeat(cycle.frame_durations),
                  np.concatenate([cycle.root_positions[:-1] + k * shift for k in range(num_cycles)]),
                  repeat(cycle.root_rotations), repeat(cycle.joint_quaternions),
                  repeat(cycle.hinge_angles))
    return clip.slice(0, int(round(seconds * cycle.fps)))


def _points(motion: Motion, frames: np.ndarray) -> dict[str, np.ndarray]:
    points = ik.target_points(motion)[frames]
    return {name: points[:, i] for i, name in enumerate(ik.TARGET_NAMES)}


def reachable_targets(motion: Motion, frames: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    """Targets from FK of ``motion`` with the pelvis lowered and the upper body turned at random."""
    rng = np.random.default_rng(seed)
    quats = np.array(motion.joint_quaternions)
    for joint in ("chest", "neck", "left_shoulder", "right_shoulder"):
        i = hum.SPHERICAL_INDEX[joint]
        turn = rot.from_exp_map(rng.normal(0.0, 0.15, (motion.num_frames, 3)))
        quats[:, i] = rot.multiply(quats[:, i], turn)
    hinges = np.array(motion.hinge_angles)
    for joint in ("left_elbow", "right_elbow"):
        i = hum.HINGE_INDEX[joint]
        hinges[:, i] = np.clip(hinges[:, i] + rng.normal(0.0, 0.15, motion.num_frames), 0.0, 3.14)
    moved = motion.replace(root_positions=motion.root_positions + PELVIS_DROP,
                           joint_quaternions=quats, hinge_angles=hinges)
    points = _points(moved, frames)
    return {name: points[name] for name in
            ("pelvis", "chest", "neck", "left_hand", "right_hand", "left_elbow", "right_elbow")}


def rule_like_targets(motion: Motion, frames: np.ndarray) -> dict[str, np.ndarray]:
    """Edits of the kind thesis Table 5.4 makes, relative to the lowered pelvis."""
    points = _points(motion, frames)
    forward = rot.rotate(motion.root_rotations[frames], rot.FORWARD)

    def towards_pelvis(point: np.ndarray, metres: float) -> np.ndarray:
        direction = points["pelvis"] - point
        return point + metres * direction / np.linalg.norm(direction, axis=-1, keepdims=True)

    return {
        "pelvis": points["pelvis"] + PELVIS_DROP,
        "chest": points["chest"] + PELVIS_DROP + 0.02 * forward + [0.0, -0.01, 0.0],
        "left_hand": towards_pelvis(points["left_hand"], 0.08) + PELVIS_DROP,
        "right_hand": towards_pelvis(points["right_hand"], 0.08) + PELVIS_DROP,
        "left_elbow": towards_pelvis(points["left_elbow"], -0.04) + PELVIS_DROP,
        "right_elbow": towards_pelvis(points["right_elbow"], -0.04) + PELVIS_DROP,
    }


def target_errors(result: Motion, frames: np.ndarray, targets: dict) -> dict[str, np.ndarray]:
    """Distance, metres, from each target to where the result put its point, per keyframe."""
    points = _points(result, frames)
    return {name: np.linalg.norm(points[name] - value, axis=-1) for name, value in targets.items()}


def feet_drift(baseline: Motion, result: Motion, frames: np.ndarray) -> float:
    """Largest move, metres, of a planted ankle between baseline and result."""
    positions, orientations = baseline.link_frames
    worst = 0.0
    for ankle in ik.FEET.values():
        link = hum.LINK_INDEX[ankle]
        planted = ik.lowest_sole_heights(positions[frames, link], orientations[frames, link]) <= 0.02
        moved = np.linalg.norm(result.link_positions[frames, link] - positions[frames, link], axis=-1)
        worst = max(worst, float(moved[planted].max(initial=0.0)))
    return worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keyframe-step", type=int, default=5, help="frames between keyframes")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs; the median is printed")
    parser.add_argument("--iterations", type=int, default=ik.IKConfig.max_iterations,
                        help="IKConfig.max_iterations")
    parser.add_argument("--damping", type=float, default=ik.IKConfig.active_damping,
                        help="IKConfig.active_damping")
    args = parser.parse_args(argv)
    config = ik.IKConfig(max_iterations=args.iterations, active_damping=args.damping)

    clip = walk_clip()
    frames = np.arange(0, clip.num_frames, args.keyframe_step)
    print(f"clip: {clip.num_frames} frames, {clip.duration:.2f} s; {frames.shape[0]} keyframes; "
          f"max_iterations={config.max_iterations}, active_damping={config.active_damping}")
    with ik.IKSolver(config) as solver:
        for scenario, targets in (("reachable", reachable_targets(clip, frames)),
                                  ("rule-like", rule_like_targets(clip, frames))):
            solver.solve_motion(clip, targets, frames)  # warm-up
            seconds, cpu_seconds = [], []
            for _ in range(args.repeats):
                start, cpu_start = time.perf_counter(), time.process_time()
                result = solver.solve_motion(clip, targets, frames)
                seconds.append(time.perf_counter() - start)
                cpu_seconds.append(time.process_time() - cpu_start)
            total, cpu_total = statistics.median(seconds), statistics.median(cpu_seconds)
            print(f"\n[{scenario}] batch (solve_motion): {1e3 * total / frames.shape[0]:.2f} ms per "
                  f"keyframe, {1e3 * total:.1f} ms for all {frames.shape[0]} keyframes "
                  f"(CPU time {1e3 * cpu_total / frames.shape[0]:.2f} ms per keyframe)")
            for name, errors in target_errors(result, frames, targets).items():
                print(f"  {name:12s} error mm: median {1e3 * np.median(errors):6.2f}  "
                      f"p95 {1e3 * np.percentile(errors, 95):6.2f}  max {1e3 * errors.max():6.2f}")
            print(f"  planted ankles moved at most {1e3 * feet_drift(clip, result, frames):.3f} mm")

            per_frame, per_frame_cpu = [], []
            for k, frame in enumerate(frames):
                pose = clip.slice(frame, frame + 1)
                frame_targets = {name: value[k] for name, value in targets.items()}
                start, cpu_start = time.perf_counter(), time.process_time()
                solver.solve(pose, frame_targets)
                per_frame.append(time.perf_counter() - start)
                per_frame_cpu.append(time.process_time() - cpu_start)
            print(f"  per-frame mode (solve): median {1e3 * statistics.median(per_frame):.2f} ms, "
                  f"max {1e3 * max(per_frame):.2f} ms per frame "
                  f"(CPU time median {1e3 * statistics.median(per_frame_cpu):.2f} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

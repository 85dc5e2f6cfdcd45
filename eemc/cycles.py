"""Cut a seamless loop of whole gait cycles out of a walk or run.

A looping DeepMimic motion (``"Loop": "wrap"``) restarts at its first frame
shifted by the root's horizontal displacement over the loop
(:meth:`eemc.motion.Motion.sample`), so its last frame must be its first pose
moved forward.  :func:`find_loop` picks the frames ``start < stop`` whose poses
*and* velocities match best (same pose and same phase: a whole number of gait
cycles apart); :func:`make_loop` cuts ``[start, stop]`` and spreads the small
remaining difference between the two end poses linearly over the loop, so the
wrap has no pop.

Pose features (:func:`pose_features`) are link positions relative to the
root, in the root's heading frame (metres), the same for their velocities
(metres per second, weighted by :attr:`LoopConfig.velocity_weight` seconds),
and the root height.  They ignore where the character is and which way it
faces, so a straight walk matches itself one cycle later.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eemc import rotations as rot
from eemc.errors import InputError
from eemc.motion import Motion


@dataclass(frozen=True)
class LoopConfig:
    """How :func:`find_loop` chooses a loop."""

    min_duration: float = 0.5
    """Shortest loop, seconds (a gait cycle of a fast run is about 0.7 s)."""
    max_duration: float | None = None
    """Longest loop, seconds (None: the whole clip)."""
    velocity_weight: float = 0.1
    """Seconds multiplying velocities in the pose distance (0.1: 1 m/s weighs like 10 cm)."""


@dataclass(frozen=True)
class LoopCut:
    """A loop from frame ``start`` to frame ``stop`` (inclusive; stop's pose matches start's)."""

    start: int
    stop: int
    cost: float
    """Root-mean-square difference of the pose features at the two ends (metres)."""


def pose_features(motion: Motion, velocity_weight: float = 0.1) -> np.ndarray:
    """(F, D) heading-invariant pose and velocity features of every frame (see module docs)."""
    positions = motion.link_positions
    heading = motion.headings
    local = rot.to_heading_frame(positions, motion.root_positions, heading)  # keeps heights
    dt = np.maximum(np.gradient(motion.frame_times), 1e-9) if motion.num_frames > 1 else np.ones(1)
    velocities = np.gradient(local, axis=0) / dt[:, None, None] if motion.num_frames > 1 \
        else np.zeros_like(local)
    num_frames = motion.num_frames
    return np.concatenate([local.reshape(num_frames, -1),
                           velocity_weight * velocities.reshape(num_frames, -1)], axis=1)


def find_loop(motion: Motion, config: LoopConfig = LoopConfig()) -> LoopCut:
    """The best-matching pair of frames at least ``config.min_duration`` apart.

    Raises:
        InputError: if the motion is shorter than ``config.min_duration``.
    """
    features = pose_features(motion, config.velocity_weight)
    times = motion.frame_times
    gaps = times[None, :] - times[:, None]
    allowed = gaps >= config.min_duration - 1e-9
    if config.max_duration is not None:
        allowed &= gaps <= config.max_duration + 1e-9
    if not np.any(allowed):
        raise InputError(f"the motion lasts {motion.duration:.2f} s, too short for a loop of at "
                         f"least {config.min_duration:.2f} s")
    squared = np.sum(features ** 2, axis=1)
    distances = squared[:, None] + squared[None, :] - 2.0 * features @ features.T
    cost = np.sqrt(np.maximum(distances, 0.0) / features.shape[1])
    cost = np.where(allowed, cost, np.inf)
    start, stop = np.unravel_index(int(np.argmin(cost)), cost.shape)
    return LoopCut(int(start), int(stop), float(cost[start, stop]))


def make_loop(motion: Motion, cut: LoopCut) -> Motion:
    """Frames ``cut.start..cut.stop`` as a seamless ``loop=True`` motion.

    Frame k of n gets the fraction k/n of the correction that turns the last
    pose into the first one: joint and root rotations are pre-multiplied by a
    slerped correction, hinge angles and root height shifted linearly.  The
    horizontal root path is kept, so the per-cycle displacement is the clip's.
    """
    clip = motion.slice(cut.start, cut.stop + 1)
    num = clip.num_frames - 1
    fraction = np.arange(clip.num_frames) / max(num, 1)

    def corrected(q: np.ndarray, frac: np.ndarray) -> np.ndarray:
        # q: (F, ..., 4); the correction takes the last frame onto the first.
        correction = rot.multiply(q[0], rot.conjugate(q[-1]))
        partial = rot.slerp(np.broadcast_to(rot.IDENTITY_Q, q.shape),
                            np.broadcast_to(correction, q.shape), frac)
        return rot.normalize(rot.multiply(partial, q))

    joint_frac = np.broadcast_to(fraction[:, None], clip.joint_quaternions.shape[:2])
    root_positions = np.array(clip.root_positions)
    root_positions[:, 1] += fraction * (root_positions[0, 1] - root_positions[-1, 1])
    hinge = clip.hinge_angles + fraction[:, None] * (clip.hinge_angles[0] - clip.hinge_angles[-1])
    durations = np.array(clip.frame_durations)
    durations[-1] = 0.0
    return clip.replace(
        frame_durations=durations,
        root_positions=root_positions,
        root_rotations=corrected(clip.root_rotations, fraction),
        joint_quaternions=corrected(clip.joint_quaternions, joint_frac),
        hinge_angles=hinge,
        loop=True,
    )


def loop_motion(motion: Motion, config: LoopConfig = LoopConfig()) -> tuple[Motion, LoopCut]:
    """The best seamless loop of ``motion`` (see :func:`find_loop`, :func:`make_loop`)."""
    cut = find_loop(motion, config)
    return make_loop(motion, cut), cut

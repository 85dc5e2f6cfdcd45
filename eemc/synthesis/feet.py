"""Feet kept where they belong in every frame: analytic two-bone leg IK and contacts.

The PyBullet solver (:mod:`eemc.synthesis.ik`) edits keyframes only; frames
in between get interpolated edit offsets (thesis §4.3.2), which move the feet
by millimetres to centimetres.  :func:`lock_feet` puts each ankle exactly on
its target in every frame with the closed-form solution of the hip-knee
chain (the humanoid3d's thigh and shin are collinear when the knee is
straight, so the knee angle follows from the hip-ankle distance by the law of
cosines), turning the hip by the smallest rotation that aims the leg, and
sets the ankle so the foot keeps a given world orientation.  It is vectorised
over frames: a 300-frame clip takes about a millisecond.

Conventions as in :mod:`eemc.rotations`: metres, radians, quaternions (x, y, z, w), Y up.
"""
from __future__ import annotations

import math

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.motion import Motion
from eemc.synthesis.ik import lowest_sole_heights
from eemc.synthesis.rule_pose import multiply, rotate, rotation_between

SIDES = ("left", "right")
ANKLE_LINKS = np.array([hum.LINK_INDEX[f"{side}_ankle"] for side in SIDES])
"""Link indices of the left and right ankle (the feet)."""
HIP_LINKS = np.array([hum.LINK_INDEX[f"{side}_hip"] for side in SIDES])
"""Link indices of the left and right hip."""


def foot_frames(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Ankle link positions (F, 2, 3) metres and orientations (F, 2, 4), left then right."""
    positions, orientations = motion.link_frames
    return positions[:, ANKLE_LINKS], orientations[:, ANKLE_LINKS]


def planted_feet(motion: Motion, contact_height: float = 0.02) -> np.ndarray:
    """(F, 2) bool: the lowest corner of each foot's box is at most ``contact_height``
    metres above the floor (the IK solver's definition of a planted foot)."""
    positions, orientations = foot_frames(motion)
    return lowest_sole_heights(positions, orientations) <= contact_height


def lock_feet(motion: Motion, ankle_targets: np.ndarray, foot_orientations: np.ndarray,
              max_extension: float = 0.9999) -> Motion:
    """``motion`` with each leg re-solved so its ankle is at ``ankle_targets``.

    Args:
        motion: the pose sequence; the root and every joint but the hips, knees
            and ankles are kept.
        ankle_targets: (F, 2, 3) world positions, metres, of the left and right ankle.
        foot_orientations: (F, 2, 4) world orientations the feet should keep.
        max_extension: the leg is never straighter than this fraction of its length;
            a target further away is approached along the same line.
    """
    quats, hinges = lock_leg_joints(motion.root_positions, motion.root_rotations,
                                    motion.joint_quaternions, motion.hinge_angles,
                                    ankle_targets, foot_orientations, max_extension)
    return motion.replace(joint_quaternions=quats, hinge_angles=hinges)


def lock_leg_joints(root_positions: np.ndarray, root_rotations: np.ndarray,
                    joint_quaternions: np.ndarray, hinge_angles: np.ndarray,
                    ankle_targets: np.ndarray, foot_orientations: np.ndarray,
                    max_extension: float = 0.9999) -> tuple[np.ndarray, np.ndarray]:
    """:func:`lock_feet` on a pose's arrays (root (F, 3), (F, 4); joints (F, 8, 4), hinges
    (F, 4)); returns the new joint quaternions and hinge angles."""
    quats = np.array(joint_quaternions, dtype=float)
    hinges = np.array(hinge_angles, dtype=float)
    if quats.shape[0] == 1:
        _lock_one_frame(np.asarray(root_positions, dtype=float)[0],
                        np.asarray(root_rotations, dtype=float)[0], quats[0], hinges[0],
                        np.asarray(ankle_targets, dtype=float)[0],
                        np.asarray(foot_orientations, dtype=float)[0], max_extension)
        return rot.normalize(quats), hinges
    roots, turns = np.asarray(root_positions)[:, None], np.asarray(root_rotations)[:, None]
    # Both legs at once: arrays (F, 2, ...), left then right.
    hip = roots + rotate(turns, _HIP_OFFSETS)
    distance = np.linalg.norm(ankle_targets - hip, axis=-1)
    # Knee angle from the hip-target distance (law of cosines); knees bend negatively.
    distance = np.clip(distance, abs(_THIGH - _SHIN) + 1e-6, max_extension * (_THIGH + _SHIN))
    cos_knee = (distance ** 2 - _THIGH ** 2 - _SHIN ** 2) / (2.0 * _THIGH * _SHIN)
    knee = -np.arccos(np.clip(cos_knee, -1.0, 1.0))
    # Aim the leg: the smallest hip turn taking the new ankle onto the target line.
    hip_world = multiply(turns, quats[:, _HIPS])
    knee_rotation = rot.from_axis_angle(hum.HINGE_AXIS, knee)
    ankle = hip + rotate(hip_world, _THIGH_OFFSETS + rotate(knee_rotation, _SHIN_OFFSETS))
    hip_world = multiply(rotation_between(ankle - hip, ankle_targets - hip), hip_world)
    quats[:, _HIPS] = multiply(rot.conjugate(turns), hip_world)
    hinges[:, _KNEES] = knee
    shin_world = multiply(hip_world, knee_rotation)
    quats[:, _ANKLES] = multiply(rot.conjugate(shin_world), foot_orientations)
    return rot.normalize(quats), hinges


def _lock_one_frame(root: np.ndarray, turn: np.ndarray, quats: np.ndarray, hinges: np.ndarray,
                    targets: np.ndarray, feet: np.ndarray, max_extension: float) -> None:
    """:func:`lock_leg_joints` of one frame in plain floats, writing the legs' joints into
    ``quats`` (8, 4) and ``hinges`` (4,) (per-frame synthesis runs it every displayed frame;
    numpy's cost per call would dominate).  The same formulas, leg by leg."""
    turn_t = tuple(turn.tolist())
    turn_inverse = (-turn_t[0], -turn_t[1], -turn_t[2], turn_t[3])
    root_t = root.tolist()
    low, high = abs(_THIGH - _SHIN) + 1e-6, max_extension * (_THIGH + _SHIN)
    for leg in range(2):
        hx, hy, hz = rot.rotate_floats(turn_t, _HIP_FLOATS[leg])
        hip = (root_t[0] + hx, root_t[1] + hy, root_t[2] + hz)
        target = targets[leg].tolist()
        wanted = (target[0] - hip[0], target[1] - hip[1], target[2] - hip[2])
        distance = min(max(math.sqrt(wanted[0] ** 2 + wanted[1] ** 2 + wanted[2] ** 2), low), high)
        cos_knee = (distance * distance - _THIGH ** 2 - _SHIN ** 2) / (2.0 * _THIGH * _SHIN)
        knee = -math.acos(min(max(cos_knee, -1.0), 1.0))
        knee_rotation = (0.0, 0.0, math.sin(0.5 * knee), math.cos(0.5 * knee))
        hip_world = rot.multiply_floats(turn_t, tuple(quats[_HIPS[leg]].tolist()))
        sx, sy, sz = rot.rotate_floats(knee_rotation, _SHIN_FLOATS[leg])
        tx, ty, tz = _THIGH_FLOATS[leg]
        leg_now = rot.rotate_floats(hip_world, (tx + sx, ty + sy, tz + sz))
        hip_world = rot.multiply_floats(_rotation_between_floats(leg_now, wanted), hip_world)
        quats[_HIPS[leg]] = rot.multiply_floats(turn_inverse, hip_world)
        hinges[_KNEES[leg]] = knee
        sx, sy, sz, sw = rot.multiply_floats(hip_world, knee_rotation)
        quats[_ANKLES[leg]] = rot.multiply_floats((-sx, -sy, -sz, sw), tuple(feet[leg].tolist()))


def _rotation_between_floats(a, b) -> tuple[float, float, float, float]:
    """:func:`eemc.synthesis.rule_pose.rotation_between` of two vectors (3 floats each)."""
    na = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    nb = math.sqrt(b[0] ** 2 + b[1] ** 2 + b[2] ** 2)
    ax, ay, az = a[0] / na, a[1] / na, a[2] / na
    bx, by, bz = b[0] / nb, b[1] / nb, b[2] / nb
    q = (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx, 1.0 + ax * bx + ay * by + az * bz)
    if q[3] < 1e-9:          # opposite directions: a half turn about an axis perpendicular to a
        hx, hy, hz = (1.0, 0.0, 0.0) if abs(ax) < 0.9 else (0.0, 1.0, 0.0)
        q = (ay * hz - az * hy, az * hx - ax * hz, ax * hy - ay * hx, 0.0)
    norm = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    sign = -1.0 if q[3] < 0.0 else 1.0
    return (sign * q[0] / norm, sign * q[1] / norm, sign * q[2] / norm, sign * q[3] / norm)


def _leg_geometry():
    skel = hum.skeleton()
    offsets = lambda joint: np.array([skel.offsets[hum.LINK_INDEX[f"{side}_{joint}"]]
                                      for side in SIDES])
    thigh, shin = offsets("knee"), offsets("ankle")
    lengths = np.linalg.norm(thigh, axis=-1), np.linalg.norm(shin, axis=-1)
    if not (np.allclose(lengths[0], lengths[0][0]) and np.allclose(lengths[1], lengths[1][0])):
        raise ValueError("the humanoid's legs differ in length")
    return offsets("hip"), thigh, shin, float(lengths[0][0]), float(lengths[1][0])


_HIP_OFFSETS, _THIGH_OFFSETS, _SHIN_OFFSETS, _THIGH, _SHIN = _leg_geometry()
_HIP_FLOATS, _THIGH_FLOATS, _SHIN_FLOATS = (tuple(tuple(float(v) for v in leg) for leg in offsets)
                                            for offsets in (_HIP_OFFSETS, _THIGH_OFFSETS,
                                                            _SHIN_OFFSETS))
_HIPS = np.array([hum.SPHERICAL_INDEX[f"{side}_hip"] for side in SIDES])
_ANKLES = np.array([hum.SPHERICAL_INDEX[f"{side}_ankle"] for side in SIDES])
_KNEES = np.array([hum.HINGE_INDEX[f"{side}_knee"] for side in SIDES])


# ------------------------------------------------------------- stances and swings
MERGED_GAP_FRAMES = 2
"""A foot off the ground for at most this many frames between two stances has not taken a
step (the contact test flickers as the foot rolls): the two stances count as one."""


def stance_runs(stance: np.ndarray, merge_gap: int = MERGED_GAP_FRAMES) -> list[tuple[int, int]]:
    """[start, stop) of every run of True in ``stance`` (F,), runs at most ``merge_gap``
    frames apart merged."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(stance, dtype=int), [0]])))
    runs: list[tuple[int, int]] = []
    for start, stop in zip(edges[0::2].tolist(), edges[1::2].tolist()):
        if runs and start - runs[-1][1] <= merge_gap:
            runs[-1] = (runs[-1][0], stop)
        else:
            runs.append((start, stop))
    return runs


def bridge_swings(values: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """``values`` (F, 2, ...) kept on each foot's stance frames (``stance`` (F, 2) bool) and
    carried across every swing from the last stance frame's value to the next stance's
    first along a smoothstep; held before the first and after the last stance.  A foot
    with no stance keeps its values."""
    out = np.array(values, dtype=float)
    for foot in range(out.shape[1]):
        runs = stance_runs(stance[:, foot])
        if not runs:
            continue
        out[:runs[0][0], foot] = out[runs[0][0], foot]
        out[runs[-1][1]:, foot] = out[runs[-1][1] - 1, foot]
        for (_, stop), (start, _) in zip(runs[:-1], runs[1:]):
            before, after = out[stop - 1, foot], out[start, foot]
            weight = rot.smoothstep((np.arange(stop, start) - (stop - 1)) / (start - (stop - 1)))
            out[stop:start, foot] = before + (after - before) * weight.reshape((-1,) + (1,) * before.ndim)
    return out


def held_per_stance(wanted: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """(F, 2, 3) offsets constant while a foot is in stance and moving only while it swings:
    each stance (a run of ``stance`` (F, 2) frames of one foot) takes the ``wanted`` offset
    (F, 2, 3) of its middle frame (:func:`bridge_swings` between)."""
    held = np.array(wanted, dtype=float)
    for foot in range(held.shape[1]):
        for start, stop in stance_runs(stance[:, foot]):
            held[start:stop, foot] = held[(start + stop - 1) // 2, foot]
    return bridge_swings(held, stance)


STILL_SPEED = 0.5
"""m/s: the fastest an ankle in contact moves over the ground and still counts as planted
(a rolling heel or toe moves up to about 0.4 m/s in the bundled walks; a swinging foot that
grazes the floor moves at 1-4 m/s)."""


def still_feet(foot_positions: np.ndarray, contact: np.ndarray, durations: np.ndarray,
               max_speed: float = STILL_SPEED) -> np.ndarray:
    """(F, 2) bool: the foot is in ``contact`` (F, 2) and its ankle (``foot_positions``
    (F, 2, 3) metres) moves over the ground slower than ``max_speed`` m/s to and from
    this frame (``durations`` (F,) seconds)."""
    contact = np.asarray(contact, dtype=bool)
    if contact.shape[0] < 2:
        return contact.copy()
    step = np.linalg.norm(np.diff(np.asarray(foot_positions)[..., [0, 2]], axis=0), axis=-1)
    slow = step <= max_speed * np.maximum(np.asarray(durations, dtype=float)[:-1, None], 1e-9)
    before = np.concatenate([slow[:1], slow])
    after = np.concatenate([slow, slow[-1:]])
    return contact & before & after


def pin_stances(targets: np.ndarray, reference: np.ndarray, still: np.ndarray,
                contact: np.ndarray) -> np.ndarray:
    """Ground targets (F, 2, 2) with every stance pinned.

    A stance is a run of ``contact`` (F, 2) frames that holds ``still`` (F, 2) frames.
    Through its still frames the foot moves exactly as its ``reference`` (F, 2, 2) did
    (the baseline's heel or toe roll, millimetres), from where ``targets`` put it at the
    middle still frame; the correction this makes is interpolated through the stance's
    other frames (a heel landing or a toe pushing off moves as the targets say, shifted)
    and carried across the swings, where the foot is in the air (:func:`bridge_swings`)."""
    targets = np.asarray(targets, dtype=float)
    reference = np.asarray(reference, dtype=float)
    correction = np.zeros_like(targets)
    held = np.zeros(still.shape, dtype=bool)
    for foot in range(targets.shape[1]):
        for start, stop in stance_runs(contact[:, foot], merge_gap=0):
            frames = start + np.flatnonzero(still[start:stop, foot])
            if frames.size == 0:
                continue
            middle = frames[(frames.size - 1) // 2]
            pinned = targets[middle, foot] + reference[frames, foot] - reference[middle, foot]
            inside = np.arange(start, stop)
            for axis in range(correction.shape[-1]):
                correction[start:stop, foot, axis] = np.interp(
                    inside, frames, pinned[:, axis] - targets[frames, foot, axis])
            held[start:stop, foot] = True
    return targets + bridge_swings(correction, held)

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

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.motion import Motion
from eemc.synthesis.ik import lowest_sole_heights
from eemc.synthesis.rules import rotation_between

SIDES = ("left", "right")
_ANKLE_LINKS = np.array([hum.LINK_INDEX[f"{side}_ankle"] for side in SIDES])


def foot_frames(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Ankle link positions (F, 2, 3) metres and orientations (F, 2, 4), left then right."""
    positions, orientations = motion.link_frames
    return positions[:, _ANKLE_LINKS], orientations[:, _ANKLE_LINKS]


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
    skel = hum.skeleton()
    quats = np.array(motion.joint_quaternions)
    hinges = np.array(motion.hinge_angles)
    root_positions, root_rotations = motion.root_positions, motion.root_rotations
    for side_index, side in enumerate(SIDES):
        hip_i, ankle_i = hum.SPHERICAL_INDEX[f"{side}_hip"], hum.SPHERICAL_INDEX[f"{side}_ankle"]
        knee_i = hum.HINGE_INDEX[f"{side}_knee"]
        thigh = skel.offsets[hum.LINK_INDEX[f"{side}_knee"]]
        shin = skel.offsets[hum.LINK_INDEX[f"{side}_ankle"]]
        upper, lower = np.linalg.norm(thigh), np.linalg.norm(shin)
        hip = root_positions + rot.rotate(root_rotations, skel.offsets[hum.LINK_INDEX[f"{side}_hip"]])
        target = ankle_targets[:, side_index]
        # Knee angle from the hip-target distance (law of cosines); knees bend negatively.
        distance = np.linalg.norm(target - hip, axis=-1)
        distance = np.clip(distance, abs(upper - lower) + 1e-6, max_extension * (upper + lower))
        cos_knee = (distance ** 2 - upper ** 2 - lower ** 2) / (2.0 * upper * lower)
        knee = -np.arccos(np.clip(cos_knee, -1.0, 1.0))
        # Aim the leg: the smallest hip turn taking the new ankle onto the target line.
        hip_world = rot.multiply(root_rotations, quats[:, hip_i])
        knee_rotation = rot.from_axis_angle(hum.HINGE_AXIS, knee)
        ankle = hip + rot.rotate(hip_world, thigh + rot.rotate(knee_rotation, shin))
        turn = rotation_between(ankle - hip, target - hip)
        hip_world = rot.multiply(turn, hip_world)
        quats[:, hip_i] = rot.multiply(rot.conjugate(root_rotations), hip_world)
        hinges[:, knee_i] = knee
        shin_world = rot.multiply(hip_world, knee_rotation)
        quats[:, ankle_i] = rot.multiply(rot.conjugate(shin_world), foot_orientations[:, side_index])
    return motion.replace(joint_quaternions=rot.normalize(quats), hinge_angles=hinges)

"""humanoid3d Motion <-> BVH with a humanoid3d-shaped skeleton (``python -m eemc export``).

The exported skeleton has one joint per humanoid3d link, named and nested as
in :data:`eemc.humanoid.LINK_NAMES`, with the URDF's joint offsets (scale
0.25).  Conventions of the file:

- Units: **metres** by default (``units="cm"`` writes centimetres); angles in degrees.
- Axes: the simulation's world frame, **Y up**; in the rest pose (all channels
  zero) the character stands facing **+X** with its right side towards **+Z**.
  Blender's BVH importer (default Forward -Z, Up Y) turns Y up into its Z up.
- ``root`` has six channels ``Xposition Yposition Zposition Zrotation Xrotation
  Yrotation`` (a zero OFFSET, so the position channels are the root position);
  every other joint has the three rotation channels, ``R = Rz @ Rx @ Ry``.
  Knees and elbows rotate about Z only; the wrists (fixed in humanoid3d) stay 0.
- End Sites: the head centre above the neck, the toe of each foot box, the hand.
- Frame time: the motion's (constant) frame duration; a motion with uneven
  frame durations is resampled to its median frame rate first.  BVH has no
  loop flag: a looping motion is written as one pass.

:func:`humanoid_bvh_to_motion` reads such a file back into a Motion.
"""
from __future__ import annotations

import os

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.bvh import Bvh, quaternions_to_euler_degrees, write_bvh
from eemc.errors import InputError
from eemc.motion import Motion

UNITS_PER_METRE = {"m": 1.0, "cm": 100.0}
ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
EULER_ORDER = "ZXY"

HEAD_CENTRE = np.array([0.0, 0.175, 0.0])
"""Neck link's head sphere centre, metres (humanoid.urdf: 0.7 x scale 0.25)."""
HAND_END = np.array([0.0, -0.04, 0.0])
"""Bottom of the wrist link's hand sphere, metres (radius 0.16 x scale 0.25)."""

OFFSET_TOLERANCE = 1e-3
"""Largest difference, metres, accepted between a file's offsets and humanoid3d's."""


def _end_sites() -> tuple[list[int], np.ndarray]:
    centre, size = hum.collision_box("right_ankle")
    toe = centre + np.array([0.5 * size[0], -0.5 * size[1], 0.0])
    sites = {"neck": HEAD_CENTRE, "right_ankle": toe, "left_ankle": toe,
             "right_wrist": HAND_END, "left_wrist": HAND_END}
    return [hum.LINK_INDEX[n] for n in sites], np.array(list(sites.values()))


def motion_to_bvh(motion: Motion, units: str = "m") -> Bvh:
    """A humanoid3d-shaped :class:`~eemc.bvh.Bvh` of ``motion`` (``units`` "m" or "cm")."""
    if units not in UNITS_PER_METRE:
        raise ValueError(f"units must be one of {sorted(UNITS_PER_METRE)}, not {units!r}")
    scale = UNITS_PER_METRE[units]
    durations = motion.frame_durations[:-1]
    if motion.num_frames > 1 and np.ptp(durations) > 1e-6 * np.median(durations):
        motion = motion.resample(motion.fps)
        durations = motion.frame_durations[:-1]
    frame_time = float(np.median(durations)) if motion.num_frames > 1 else 1.0 / 30.0
    skel = hum.skeleton()
    local = hum.local_rotations(motion.joint_quaternions, motion.hinge_angles)
    local[:, hum.LINK_INDEX["root"]] = motion.root_rotations
    columns = [motion.root_positions * scale]
    for link, name in enumerate(hum.LINK_NAMES):
        if name in hum.HINGE_INDEX:
            angle = np.degrees(motion.hinge_angles[:, hum.HINGE_INDEX[name]])
            zeros = np.zeros_like(angle)
            columns.append(np.stack([angle, zeros, zeros], axis=-1))
        else:
            columns.append(quaternions_to_euler_degrees(local[:, link], EULER_ORDER))
    channels = tuple(ROOT_CHANNELS if p < 0 else JOINT_CHANNELS for p in skel.parents)
    site_parents, site_offsets = _end_sites()
    return Bvh(
        joint_names=hum.LINK_NAMES,
        parents=skel.parents,
        offsets=skel.offsets * scale,
        channels=channels,
        end_site_parents=np.array(site_parents),
        end_site_offsets=site_offsets * scale,
        frame_time=frame_time,
        motion=np.concatenate(columns, axis=1),
    )


def export_motion_bvh(motion: Motion, path: str | os.PathLike, units: str = "m") -> None:
    """Write ``motion`` as a humanoid3d-shaped BVH file, atomically."""
    write_bvh(motion_to_bvh(motion, units), path)


# ---------------------------------------------------------------- reading back
def is_humanoid_bvh(bvh: Bvh) -> bool:
    """Whether ``bvh`` has the humanoid3d skeleton (joint names and nesting) we export."""
    if set(bvh.joint_names) != set(hum.LINK_NAMES):
        return False
    skel = hum.skeleton()
    for joint, parent in zip(bvh.joint_names, bvh.parents):
        expected = skel.parents[hum.LINK_INDEX[joint]]
        if (parent < 0) != (expected < 0):
            return False
        if parent >= 0 and bvh.joint_names[parent] != hum.LINK_NAMES[expected]:
            return False
    return True


def humanoid_bvh_to_motion(bvh: Bvh, source: str | os.PathLike = "<bvh>") -> Motion:
    """The Motion of a humanoid3d-shaped BVH (the inverse of :func:`motion_to_bvh`).

    Units are recognised from the root-to-chest offset (metres or centimetres).
    Knee and elbow angles are the part of their rotation about Z (their hinge
    axis); anything else in those channels, and any wrist rotation, is dropped.

    Raises:
        InputError: naming ``source``, if the skeleton is not humanoid3d's or its
            proportions differ from humanoid3d's.
    """
    if not is_humanoid_bvh(bvh):
        raise InputError("not a humanoid3d-skeleton BVH", source)
    skel = hum.skeleton()
    order = [bvh.joint_index(name) for name in hum.LINK_NAMES]
    offsets = bvh.offsets[order]
    chest = hum.LINK_INDEX["chest"]
    scale = np.linalg.norm(offsets[chest]) / np.linalg.norm(skel.offsets[chest])
    scale = min(UNITS_PER_METRE.values(), key=lambda units: abs(units - scale))
    if np.abs(offsets / scale - skel.offsets).max() > OFFSET_TOLERANCE:
        raise InputError("the skeleton's joint offsets differ from humanoid3d's", source)
    translations, rotations = bvh.local_transforms()
    translations, rotations = translations[:, order] / scale, rotations[:, order]
    spherical = np.stack([rotations[:, hum.LINK_INDEX[n]] for n in hum.SPHERICAL_JOINTS], axis=1)
    hinge_q = np.stack([rotations[:, hum.LINK_INDEX[n]] for n in hum.HINGE_JOINTS], axis=1)
    hinges = 2.0 * np.arctan2(hinge_q[..., 2], hinge_q[..., 3])
    hinges = (hinges + np.pi) % (2.0 * np.pi) - np.pi
    durations = np.full(bvh.num_frames, bvh.frame_time)
    durations[-1] = 0.0
    try:
        return Motion(durations, translations[:, 0], rot.normalize(rotations[:, 0]),
                      spherical, hinges)
    except ValueError as exc:
        raise InputError(f"not a valid humanoid3d motion: {exc}", source) from None

"""An edited motion written back onto the user's own rig (``export --like SOURCE.bvh``).

A user's clip (CMU, Mixamo, Rigify, Bandai, ...) is converted onto humanoid3d
(:mod:`eemc.retarget`), edited there, and wanted back on the user's skeleton, so
the edit opens in Blender or a game engine on the rig it came from.  Retargeting
the humanoid pose onto the rig from scratch would lose everything the humanoid
does not have (fingers, twist bones, a three-joint spine, clavicles).  So the
*change* is carried over instead:

1. The source is converted again, exactly as ``convert`` converts it: the
   baseline the edit was made from.
2. Each edited frame is paired with the source at the same gait phase: its time
   times the edit's tempo (baseline duration / edited duration; the source's
   channels are interpolated there, quaternion slerp for rotations).
3. Every humanoid link's world-rotation change, edited against baseline,
   ``delta = R_edit @ R_base^-1``, turns the source joints that link drives
   (:data:`DRIVERS`: the thigh joint by the hip link, the spine joints by the
   chest, the hand by the wrist, ...): their world rotation becomes
   ``delta @ R_source``.  Joints no link drives (fingers, twist bones, CMU's
   ``LHipJoint``) keep their own local rotations and so move with their parents.
4. The root joint's translation changes by the humanoid root's change, turned
   back into the file's axes and scaled back into the file's units and body size
   (the converter scaled the actor by the leg-length ratio).
5. Rotations are written in each joint's own channel order; other position
   channels keep the source's values.

An unedited conversion therefore exports as the source itself (resampled to the
edit's frames), and converting an exported edit again gives the edit back to
within the converter's own error (``tests/test_rig_export.py``).  A joint with
fewer than three rotation channels cannot take an arbitrary turn: it keeps the
source's values and is named in the result's note.

Conventions as in :mod:`eemc.bvh` (file units, degrees, (x, y, z, w)
quaternions) and :mod:`eemc.rotations` (humanoid world: metres, Y up).
"""
from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc import skeletons
from eemc.bvh import POSITION_CHANNELS, ROTATION_CHANNELS, Bvh, quaternions_to_euler_degrees
from eemc.errors import InputError
from eemc.motion import Motion

DRIVERS: dict[str, str] = {
    "Hips": "root", "Spine": "chest", "Chest": "chest", "Neck": "neck", "Head": "neck",
    **{f"{role}_{s}": link if link == "chest" else f"{side}_{link}"
       for s, side in (("L", "left"), ("R", "right"))
       for role, link in (("Shoulder", "chest"), ("UpperArm", "shoulder"), ("LowerArm", "elbow"),
                          ("Hand", "wrist"), ("UpperLeg", "hip"), ("LowerLeg", "knee"),
                          ("Foot", "ankle"), ("Toes", "ankle"))}}
"""Which humanoid3d link's change turns the source joint playing each role (a clavicle
moves with the chest)."""

TEMPO_RANGE = (0.3, 3.0)
"""Edited-to-source speed ratios accepted: outside it the motion is not an edit of the source."""


class RigExport(NamedTuple):
    """What :func:`export_like` made: the file's content and what it could not carry over."""

    bvh: Bvh
    tempo: float
    """Source duration / edited duration (the clock the edit runs on)."""
    fixed_joints: tuple[str, ...]
    """Joints with fewer than three rotation channels, written as in the source."""


def _driven_joints(index: dict[str, int], num_joints: int) -> dict[int, str]:
    """Source joint index -> humanoid link driving it; a joint playing two roles (a stand-in)
    takes the later, more distal role's link."""
    driven: dict[int, str] = {}
    for role in skeletons.ROLES:
        joint = index.get(role)
        if joint is not None and joint < num_joints:
            driven[joint] = DRIVERS[role]
    return driven


def sample_channels(bvh: Bvh, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The source's local translations (T, J, 3), file units, and rotations (T, J, 4) at
    ``times`` (T,) seconds, interpolated between frames (lerp, slerp) and clamped to the clip."""
    translations, rotations = bvh.local_transforms()
    last = bvh.num_frames - 1
    position = np.clip(np.asarray(times, dtype=float) / bvh.frame_time, 0.0, last)
    low = np.minimum(np.floor(position).astype(int), max(last - 1, 0))
    high = np.minimum(low + 1, last)
    frac = (position - low)[:, None]
    moved = (1.0 - frac)[..., None] * translations[low] + frac[..., None] * translations[high]
    turned = rot.slerp(rotations[low], rotations[high], np.broadcast_to(frac, rotations[low].shape[:2]))
    return moved, rot.normalize(turned)


def export_like(edited: Motion, source: Bvh, source_name: str | os.PathLike = "<bvh>",
                skeleton_map: "skeletons.SkeletonMap | None" = None) -> RigExport:
    """``edited`` (a humanoid3d motion made from ``source``) on ``source``'s own skeleton.

    Raises:
        InputError: naming ``source_name``, when no skeleton map fits the source, or when
            the edit's duration is not that of an edit of the source (:data:`TEMPO_RANGE`).
    """
    from eemc.retarget import bandai_pose, leg_length_ratio, pose_to_motion

    pose = bandai_pose(source, source_name, skeleton_map)
    baseline = pose_to_motion(pose, source.frame_time, source_name)   # what was edited
    tempo = baseline.duration / edited.duration if edited.duration > 0 else 1.0
    if not TEMPO_RANGE[0] <= tempo <= TEMPO_RANGE[1]:
        raise InputError(f"the motion lasts {edited.duration:.2f} s against the source's "
                         f"{baseline.duration:.2f} s: not an edit of this source", source_name)
    times = np.minimum(edited.frame_times * tempo, baseline.duration)
    base = baseline.sample(times) if baseline.num_frames > 1 else baseline
    translations, locals_ = sample_channels(source, times)
    turn = skeletons.Z_UP_TO_Y_UP if pose.up_axis == "z" else rot.IDENTITY_Q
    # world-rotation changes per humanoid link, in the file's axes: T^-1 (R_e R_b^-1) T
    change = rot.multiply(edited.link_frames[1], rot.conjugate(base.link_frames[1]))
    change = rot.multiply(rot.conjugate(turn), rot.multiply(change, turn))
    driven = _driven_joints(pose.index, source.num_joints)
    before = np.empty_like(locals_)     # the source's world rotations at those times
    world = np.empty_like(locals_)      # and the exported ones
    for joint, parent in enumerate(source.parents):
        local = locals_[:, joint]
        before[:, joint] = local if parent < 0 else rot.multiply(before[:, parent], local)
        link = driven.get(joint)
        if link is not None:            # turned as its humanoid link turned
            world[:, joint] = rot.multiply(change[:, hum.LINK_INDEX[link]], before[:, joint])
        else:                           # carried by its parent
            world[:, joint] = local if parent < 0 else rot.multiply(world[:, parent], local)
    new_locals = np.array(world)
    children = source.parents >= 0
    new_locals[:, children] = rot.multiply(rot.conjugate(world[:, source.parents[children]]),
                                           world[:, children])
    root = int(np.flatnonzero(source.parents < 0)[0])
    scale = leg_length_ratio(pose) * pose.units_to_metres     # file units -> humanoid metres
    moved = rot.rotate(rot.conjugate(turn), edited.root_positions - base.root_positions) / scale
    translations[:, root] += moved
    motion, fixed = _channels(source, translations, rot.normalize(new_locals))
    frame_time = float(np.median(edited.frame_durations[:-1])) if edited.num_frames > 1 \
        else source.frame_time
    out = Bvh(source.joint_names, source.parents, source.offsets, source.channels,
              source.end_site_parents, source.end_site_offsets, frame_time, motion)
    return RigExport(out, float(tempo), fixed)


def _channels(source: Bvh, translations: np.ndarray, rotations: np.ndarray
              ) -> tuple[np.ndarray, tuple[str, ...]]:
    """The (T, C) motion block of local ``translations`` and ``rotations``, each joint's
    rotation in its own channel order; joints without three rotation channels keep the
    source's (sampled) values and are returned by name."""
    num_frames = translations.shape[0]
    motion = np.zeros((num_frames, sum(len(c) for c in source.channels)))
    fixed = []
    sampled = None
    for joint, names in enumerate(source.channels):
        columns = source.channel_columns(joint)
        for axis, name in enumerate(POSITION_CHANNELS):
            if name in columns:
                motion[:, columns[name]] = translations[:, joint, axis]
        order = "".join(name[0] for name in names if name in ROTATION_CHANNELS)
        if not order:
            continue
        if len(order) == 3 and len(set(order)) == 3:
            angles = quaternions_to_euler_degrees(rotations[:, joint], order)
            for k, name in enumerate(n for n in names if n in ROTATION_CHANNELS):
                motion[:, columns[name]] = angles[:, k]
            continue
        fixed.append(source.joint_names[joint])
        if sampled is None:
            sampled = _sampled_motion(source, num_frames)
        for name in names:
            if name in ROTATION_CHANNELS:
                motion[:, columns[name]] = sampled[:, columns[name]]
    return motion, tuple(fixed)


def _sampled_motion(source: Bvh, num_frames: int) -> np.ndarray:
    """The source's raw channel values stretched linearly onto ``num_frames`` frames."""
    position = np.linspace(0.0, source.num_frames - 1, num_frames)
    columns = np.arange(source.motion.shape[1])
    return np.stack([np.interp(position, np.arange(source.num_frames), source.motion[:, c])
                     for c in columns], axis=1)

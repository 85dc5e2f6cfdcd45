"""Bandai BVH -> humanoid3d retargeting: the "BVH To Deepmimic" converter (thesis §5.7.1).

Why not copy local rotations, as the thesis's adaptation of Bvh2Deepmimic did:
the Bandai rig's joint axes have nothing in common with humanoid3d's (the
spine's bones lie along the Bandai joints' +X, the pelvis's left side along its
-Y, the spine's left along +Z), so a copied rotation turns the wrong bone.  We
retarget through **world-space bone directions** instead, vectorised over frames:

1. FK of the Bandai skeleton gives world joint positions (converted to metres)
   and orientations (:func:`bandai_pose`).
2. Every humanoid3d link gets a target world frame from two Bandai world
   directions (:func:`frame_from_axes`): a *primary* bone direction, from joint
   positions, that the humanoid bone follows exactly, and a *secondary*
   direction that fixes the twist about it: the hip line (pelvis), the
   shoulder line (chest), the lateral axis of a Bandai joint (head, foot), or
   the plane of a bent limb (thighs, upper arms).
3. Knees and elbows are hinges about their link's +Z.  The thigh / upper-arm
   frame is chosen so that +Z is the limb's bend axis, and the hinge angle is
   the angle between the two bones measured about it (knees flex negative,
   elbows positive, as in DeepMimic).  When a limb is nearly straight its
   bend plane is undefined, so the twist comes from the Bandai joint's own
   lateral axis, blended smoothly with the bend plane as the limb bends.
4. Local joint rotations are ``parent_world^-1 @ child_world``.
5. The root follows the actor's hip centre scaled by the leg-length ratio
   (humanoid hip-to-ankle / Bandai hip-to-ankle), so speeds scale with the body
   and a 1.1 m/s walk stays 1.1 m/s x ratio; frame times are copied unchanged.
   The whole clip is then shifted vertically so that its lowest ankle sits at
   the height humanoid3d's ankle has with the foot flat on the floor.

Frames: the BVH world frame is kept (Y up; Bandai clips are centimetres and
become metres).  Every humanoid3d link frame has +X forward, +Y up and +Z to
the character's right in the rest pose, so the pelvis frame's +Z is the
actor's right hip minus left hip: left stays left, and the character faces
where the actor faces.

Bandai joint axes used (identical in every clip of both Bandai datasets):
the limb joints (UpperArm, UpperLeg, Foot) have +Y towards the actor's left
(their flexion axis); the Head has +X up and +Z towards the actor's left.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc import skeletons
from eemc.bvh import Bvh, read_bvh
from eemc.errors import InputError
from eemc.motion import Motion

BANDAI_UNITS_TO_METRES = 0.01
"""The Bandai clips are in centimetres."""

BANDAI_JOINTS: tuple[str, ...] = skeletons.ROLES
"""The roles the retargeting reads, named after the Bandai joints that play them in the
training data; another rig's joints play them through a skeleton map
(:mod:`eemc.skeletons`)."""

HUMANOID_FPS = 30.0
"""Frames per second a converted clip is resampled to when its BVH has another rate
(DeepMimic's humanoid3d reference motions and the Bandai clips are 30 fps)."""

X_AXIS, Y_AXIS, Z_AXIS = np.eye(3)


@dataclass(frozen=True)
class RetargetConfig:
    """Parameters of the retargeting (defaults measured on the Bandai data)."""

    straight_limb_degrees: float = 10.0
    """Below this bend a limb's twist comes only from the Bandai joint's lateral axis."""
    bent_limb_degrees: float = 25.0
    """Above this bend a limb's twist comes only from the plane of its two bones."""
    foot_pitch_at_flat_degrees: float = 39.6
    """Angle below the horizontal of Bandai's Foot->Toes bone when the sole is flat
    (ankle joint 11.74 cm, toe joint 4.25 cm above the floor in stance, both datasets)."""
    head_centre_above_head_joint: float = 0.10
    """Metres from Bandai's Head joint (top of the neck) to the head's centre, along
    the Head's up axis; the humanoid's neck link points at that centre."""


class BandaiPose(NamedTuple):
    """World pose of a source clip by role (:data:`BANDAI_JOINTS`): positions (F, J, 3)
    metres, Y up; orientations (F, J, 4); ``index`` role -> joint column.

    ``joint_axes``: the rig's joint axes are the Bandai rig's, so twist is read from them
    (module docs); otherwise every direction comes from joint positions: a limb's and
    the head's right from the hip or shoulder line, a foot's from its toes and up."""

    positions: np.ndarray
    orientations: np.ndarray
    index: dict[str, int]
    joint_axes: bool = True
    up_axis: str = "y"
    """The file's up axis ("y" or "z"; a Z-up clip was turned by :data:`skeletons.Z_UP_TO_Y_UP`)."""
    units_to_metres: float = 1.0
    """Metres per file unit (positions are in metres)."""

    def position(self, joint: str) -> np.ndarray:
        """(F, 3) world position of the joint playing role ``joint``, metres."""
        return self.positions[:, self.index[joint]]

    def axis(self, joint: str, local_axis: np.ndarray) -> np.ndarray:
        """(F, 3) world direction of ``joint``'s local axis ``local_axis`` (3,)."""
        return rot.rotate(self.orientations[:, self.index[joint]], local_axis)

    def hip_centre(self) -> np.ndarray:
        """(F, 3) midpoint of the two hip joints, metres."""
        return 0.5 * (self.position("UpperLeg_L") + self.position("UpperLeg_R"))

    def _line(self, role: str) -> np.ndarray:
        return unit(self.position(f"{role}_R") - self.position(f"{role}_L"))

    def head_up(self) -> np.ndarray:
        """(F, 3) the head's up direction."""
        if self.joint_axes:
            return self.axis("Head", X_AXIS)
        if self.index["Neck"] == self.index["Head"]:     # no neck joint: the chest stands in
            return unit(self.position("Head") - self.position("Chest"))
        return unit(self.position("Head") - self.position("Neck"))

    def head_right(self) -> np.ndarray:
        """(F, 3) a direction to the head's right (the shoulder line without joint axes)."""
        return -self.axis("Head", Z_AXIS) if self.joint_axes else self._line("UpperArm")

    def limb_right(self, upper: str) -> np.ndarray:
        """(F, 3) the lateral axis, to the actor's right, of the limb starting at ``upper``."""
        if self.joint_axes:
            return -self.axis(upper, Y_AXIS)
        return self._line("UpperLeg" if upper.startswith("UpperLeg") else "UpperArm")

    def foot_right(self, side: str) -> np.ndarray:
        """(F, 3) the foot's right (``side`` "L" or "R")."""
        if self.joint_axes:
            return -self.axis(f"Foot_{side}", Y_AXIS)
        toes = self.position(f"Toes_{side}") - self.position(f"Foot_{side}")
        right = np.cross(toes, Y_AXIS)
        small = np.linalg.norm(right, axis=-1) < 1e-9          # toes straight down or up
        return np.where(small[:, None], self._line("UpperLeg"), unit(np.where(
            small[:, None], 1.0, right)))

    def head_centre(self, config: RetargetConfig) -> np.ndarray:
        """(F, 3) estimated centre of the head, metres (see RetargetConfig)."""
        return self.position("Head") + config.head_centre_above_head_joint * self.head_up()


# --------------------------------------------------------------- helpers
def unit(vectors: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) scaled to unit length (zero vectors stay zero)."""
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.maximum(norm, 1e-12)


def frame_from_axes(primary: np.ndarray, primary_axis: int,
                    secondary: np.ndarray, secondary_axis: int) -> np.ndarray:
    """Rotation matrices (..., 3, 3) whose local axis ``primary_axis`` points along ``primary``.

    ``primary``, ``secondary``: (..., 3) world directions (any length).  The
    local axis ``secondary_axis`` points along the part of ``secondary``
    perpendicular to ``primary``; the third axis completes a right-handed frame.
    """
    first = unit(primary)
    second = unit(secondary - np.sum(secondary * first, axis=-1, keepdims=True) * first)
    third_axis = 3 - primary_axis - secondary_axis
    cyclic = (secondary_axis - primary_axis) % 3 == 1
    third = np.cross(first, second) if cyclic else np.cross(second, first)
    columns = [None, None, None]
    columns[primary_axis], columns[secondary_axis], columns[third_axis] = first, second, third
    return np.stack(columns, axis=-1)


def rotate_about(vectors: np.ndarray, axes: np.ndarray, angle: float) -> np.ndarray:
    """Vectors (..., 3) rotated by ``angle`` radians about unit ``axes`` (..., 3) (Rodrigues)."""
    cos, sin = np.cos(angle), np.sin(angle)
    along = np.sum(axes * vectors, axis=-1, keepdims=True) * axes
    return vectors * cos + np.cross(axes, vectors) * sin + along * (1.0 - cos)


# --------------------------------------------------------------- skeleton
def bandai_pose(bvh: Bvh, source: str | os.PathLike = "<bvh>",
                skeleton_map: "skeletons.SkeletonMap | None" = None) -> BandaiPose:
    """World positions (metres, Y up) and orientations of a BVH's joints by role.

    ``skeleton_map``: which joints play which role (None: the first built-in map that
    fits, :func:`eemc.skeletons.choose_map`).  Units and up axis come from the map or,
    where it leaves them open, from the clip (:func:`eemc.skeletons.detect_units`,
    :func:`eemc.skeletons.detect_up_axis`).

    Raises:
        InputError: naming ``source``, when no map fits or the given one misses joints.
    """
    owners = [bvh.joint_names[j] for j in bvh.end_site_parents]
    if skeleton_map is None:
        skeleton_map, roles = skeletons.choose_map(bvh.joint_names, source, owners)
    else:
        roles = skeletons.resolve_map(skeleton_map, bvh.joint_names, source, owners)
    positions, orientations = bvh.global_transforms()
    columns = {name: i for i, name in enumerate(bvh.joint_names)}
    index = {role: columns[joint] for role, joint in roles.items() if joint != skeletons.END_SITE}
    ends = [role for role, joint in roles.items() if joint == skeletons.END_SITE]
    if ends:        # toes from the foot's End Site: extra columns after the joints
        feet = [index[skeletons.END_SITE_ROLES[role]] for role in ends]
        sites = [int(np.flatnonzero(bvh.end_site_parents == foot)[0]) for foot in feet]
        tips = positions[:, feet] + rot.rotate(orientations[:, feet], bvh.end_site_offsets[sites])
        index.update({role: positions.shape[1] + k for k, role in enumerate(ends)})
        positions = np.concatenate([positions, tips], axis=1)
        orientations = np.concatenate([orientations, orientations[:, feet]], axis=1)
    pose = BandaiPose(positions, orientations, index, skeleton_map.joint_axes)
    up = skeleton_map.up_axis or skeletons.detect_up_axis(pose.hip_centre()[0],
                                                          pose.position("Head")[0])
    if up == "z":
        turn = skeletons.Z_UP_TO_Y_UP
        positions = rot.rotate(turn, positions)
        orientations = rot.normalize(rot.multiply(turn, orientations))
    units = skeleton_map.units_to_metres
    if units is None:
        try:
            units = skeletons.detect_units(_leg_length(pose))[1]
        except ValueError as exc:
            raise InputError(f"cannot convert this clip: {exc}", source) from None
    return BandaiPose(positions * units, orientations, index, skeleton_map.joint_axes, up, units)


def humanoid_leg_length() -> float:
    """Hip-to-ankle length of humanoid3d's leg, metres (thigh + shin)."""
    skel = hum.skeleton()
    return skel.bone_length("right_knee") + skel.bone_length("right_ankle")


def bandai_leg_length(pose: BandaiPose) -> float:
    """Mean hip-to-ankle length, metres, of both Bandai legs over the clip."""
    return _leg_length(pose)


def _leg_length(pose: BandaiPose) -> float:
    """Mean hip-to-ankle length of both legs over the clip, in the pose's units."""
    lengths = [
        np.linalg.norm(pose.position(f"LowerLeg_{s}") - pose.position(f"UpperLeg_{s}"), axis=-1)
        + np.linalg.norm(pose.position(f"Foot_{s}") - pose.position(f"LowerLeg_{s}"), axis=-1)
        for s in ("L", "R")
    ]
    return float(np.mean(lengths))


def leg_length_ratio(pose: BandaiPose) -> float:
    """humanoid3d leg length / Bandai leg length (about 1.04 for the Bandai actors)."""
    return humanoid_leg_length() / bandai_leg_length(pose)


def flat_foot_ankle_height() -> float:
    """Height, metres, of humanoid3d's ankle joint when its foot box lies flat on y = 0."""
    centre, size = hum.collision_box("right_ankle")
    return float(0.5 * size[1] - centre[1])


# --------------------------------------------------------------- solving
class _Limb(NamedTuple):
    """World frame (F, 3, 3) of an upper limb link and its hinge angle (F,), radians."""

    frame: np.ndarray
    hinge: np.ndarray


def _solve_limb(pose: BandaiPose, upper: str, lower: str, end: str, flexion_sign: float,
                config: RetargetConfig) -> _Limb:
    """Thigh or upper-arm frame with the hinge axis (+Z) across the limb's bend.

    The humanoid bone runs along the link's -Y.  A hinge angle θ about +Z turns
    the lower bone to (sin θ, -cos θ, 0) in this frame: knees (θ < 0) bend it to
    -X (backwards), elbows (θ > 0) to +X; ``flexion_sign`` is -1 for knees, +1
    for elbows.
    """
    upper_bone = unit(pose.position(lower) - pose.position(upper))
    lower_bone = unit(pose.position(end) - pose.position(lower))
    # the limb's lateral axis pointing to the actor's right (-(Bandai +Y) on the Bandai rig)
    lateral = pose.limb_right(upper)
    lateral = unit(lateral - np.sum(lateral * upper_bone, -1, keepdims=True) * upper_bone)
    bend_axis = flexion_sign * unit(np.cross(upper_bone, lower_bone))
    bend = np.degrees(np.arccos(np.clip(np.sum(upper_bone * lower_bone, -1), -1.0, 1.0)))
    weight = rot.smoothstep((bend - config.straight_limb_degrees)
                         / (config.bent_limb_degrees - config.straight_limb_degrees))
    # A limb bent against its joint (hyperextension) keeps the joint's own axis.
    weight = np.where(np.sum(bend_axis * lateral, -1) > 0.0, weight, 0.0)[:, None]
    frame = frame_from_axes(-upper_bone, 1, weight * bend_axis + (1.0 - weight) * lateral, 2)
    along_x = np.einsum("fi,fi->f", lower_bone, frame[:, :, 0])
    along_minus_y = -np.einsum("fi,fi->f", lower_bone, frame[:, :, 1])
    hinge = np.arctan2(along_x, along_minus_y)
    hinge = np.clip(hinge, -np.pi, 0.0) if flexion_sign < 0 else np.clip(hinge, 0.0, np.pi)
    return _Limb(frame, hinge)


def _chest_up(pelvis_up: np.ndarray, to_neck: np.ndarray) -> np.ndarray:
    """(F, 3) chest bone direction putting humanoid3d's neck joint on the actor's neck direction.

    humanoid3d's neck joint is ``a * pelvis_up + b * chest_up`` from the root
    (a, b = its two spine bone lengths); we solve for the unit ``chest_up``
    making that sum parallel to ``to_neck`` (root to the actor's Neck joint).
    """
    skel = hum.skeleton()
    a, b = skel.bone_length("chest"), skel.bone_length("neck")
    direction = unit(to_neck)
    cos = np.sum(direction * pelvis_up, -1, keepdims=True)
    # |t d - a u| = b  ->  t^2 - 2 a cos t + a^2 - b^2 = 0, largest root.
    t = a * cos + np.sqrt(np.maximum(a * a * cos * cos - a * a + b * b, 0.0))
    return unit(t * direction - a * pelvis_up)


def _hinge_matrix(angle: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotation about +Z by ``angle`` (F,) radians."""
    cos, sin = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([np.stack([cos, -sin, zero], -1), np.stack([sin, cos, zero], -1),
                     np.stack([zero, zero, one], -1)], -2)


def retarget_pose(pose: BandaiPose, frame_time: float,
                  config: RetargetConfig = RetargetConfig()) -> Motion:
    """humanoid3d Motion (frame duration ``frame_time`` seconds) of a Bandai world pose."""
    hip_centre = pose.hip_centre()
    right = pose.position("UpperLeg_R") - pose.position("UpperLeg_L")
    root = frame_from_axes(pose.position("Spine") - hip_centre, 1, right, 2)
    chest_up = _chest_up(root[:, :, 1], pose.position("Neck") - hip_centre)
    chest = frame_from_axes(chest_up, 1, pose.position("Shoulder_R") - pose.position("Shoulder_L"), 2)
    neck = frame_from_axes(pose.head_centre(config) - pose.position("Neck"), 1,
                           pose.head_right(), 2)
    world = {"chest": chest, "neck": neck}
    hinges = {}
    for side, bandai in (("right", "R"), ("left", "L")):
        thigh = _solve_limb(pose, f"UpperLeg_{bandai}", f"LowerLeg_{bandai}", f"Foot_{bandai}",
                            -1.0, config)
        arm = _solve_limb(pose, f"UpperArm_{bandai}", f"LowerArm_{bandai}", f"Hand_{bandai}",
                          +1.0, config)
        foot_right = pose.foot_right(bandai)
        toes = unit(pose.position(f"Toes_{bandai}") - pose.position(f"Foot_{bandai}"))
        forward = rotate_about(toes, unit(foot_right), np.radians(config.foot_pitch_at_flat_degrees))
        world[f"{side}_hip"] = thigh.frame
        world[f"{side}_shoulder"] = arm.frame
        world[f"{side}_knee"] = thigh.frame @ _hinge_matrix(thigh.hinge)
        world[f"{side}_ankle"] = frame_from_axes(forward, 0, foot_right, 2)
        hinges[f"{side}_knee"], hinges[f"{side}_elbow"] = thigh.hinge, arm.hinge
    parent_of = {"chest": root, "neck": chest, "right_hip": root, "left_hip": root,
                 "right_shoulder": chest, "left_shoulder": chest,
                 "right_ankle": world["right_knee"], "left_ankle": world["left_knee"]}
    local = np.stack([
        rot.from_matrix(np.swapaxes(parent_of[joint], -1, -2) @ world[joint])
        for joint in hum.SPHERICAL_JOINTS], axis=1)
    ratio = leg_length_ratio(pose)
    num_frames = hip_centre.shape[0]
    durations = np.full(num_frames, float(frame_time))
    durations[-1] = 0.0
    motion = Motion(
        frame_durations=durations,
        root_positions=hip_centre * ratio,
        root_rotations=rot.from_matrix(root),
        joint_quaternions=local,
        hinge_angles=np.stack([hinges[joint] for joint in hum.HINGE_JOINTS], axis=1),
    )
    return place_on_ground(motion)


def place_on_ground(motion: Motion) -> Motion:
    """Shift a motion vertically so its lowest ankle is at the flat-foot ankle height."""
    ankles = [hum.LINK_INDEX["right_ankle"], hum.LINK_INDEX["left_ankle"]]
    lowest = float(motion.link_positions[:, ankles, 1].min())
    shifted = np.array(motion.root_positions)
    shifted[:, 1] += flat_foot_ankle_height() - lowest
    return motion.replace(root_positions=shifted)


def bvh_to_motion(bvh: Bvh, source: str | os.PathLike = "<bvh>",
                  config: RetargetConfig = RetargetConfig(),
                  skeleton_map: "skeletons.SkeletonMap | None" = None) -> Motion:
    """Retarget a parsed BVH onto humanoid3d (see the module docstring): its joints read
    through ``skeleton_map`` (None: the first built-in map that fits), a clip at another
    frame rate resampled to about :data:`HUMANOID_FPS` (exactly the same duration).

    Raises:
        InputError: naming ``source``, for a skeleton no map fits or a clip that
            yields no valid motion.
    """
    return pose_to_motion(bandai_pose(bvh, source, skeleton_map), bvh.frame_time, source, config)


def pose_to_motion(pose: BandaiPose, frame_time: float, source: str | os.PathLike = "<bvh>",
                   config: RetargetConfig = RetargetConfig()) -> Motion:
    """:func:`bvh_to_motion` of a clip's already computed world pose (``frame_time`` seconds
    a frame)."""
    try:
        motion = retarget_pose(pose, frame_time, config)
    except ValueError as exc:
        raise InputError(f"cannot convert this clip: {exc}", source) from None
    if motion.num_frames > 1 and abs(frame_time * HUMANOID_FPS - 1.0) > 1e-3:
        # as near 30 fps as keeps the clip's duration exactly
        count = int(round(motion.duration * HUMANOID_FPS)) + 1
        motion = motion.sample(np.linspace(0.0, motion.duration, count))
    return motion


def bvh_file_to_motion(path: str | os.PathLike,
                       skeleton_map: "skeletons.SkeletonMap | None" = None) -> Motion:
    """Read a BVH file and retarget it onto humanoid3d (:func:`bvh_to_motion`).

    A BVH with the humanoid3d skeleton (what ``python -m eemc export`` writes)
    is read back directly instead (:func:`eemc.export.humanoid_bvh_to_motion`).

    Raises:
        InputError: naming the file, for a missing, malformed or unmappable BVH.
    """
    from eemc.export import humanoid_bvh_to_motion, is_humanoid_bvh

    bvh = read_bvh(path)
    if skeleton_map is None and is_humanoid_bvh(bvh):
        return humanoid_bvh_to_motion(bvh, path)
    return bvh_to_motion(bvh, path, skeleton_map=skeleton_map)

"""The DeepMimic ``humanoid3d`` character: joints, link offsets, limits and numpy FK.

The character is pybullet_data's ``humanoid/humanoid.urdf`` loaded at
``globalScaling=0.25`` (thesis §5.7.1, Listing 5.2).  Its geometry is read from
that URDF file, never copied by hand, so the FK here and PyBullet always agree.

Conventions (see :mod:`eemc.rotations`): metres, radians, Y up, quaternions
(x, y, z, w).  The character faces +X, its right side is +Z.

Links, in PyBullet link-index order (``URDF_MAINTAIN_LINK_ORDER``)::

    0 root   1 chest   2 neck
    3 right_hip  4 right_knee  5 right_ankle  6 right_shoulder  7 right_elbow  8 right_wrist
    9 left_hip  10 left_knee  11 left_ankle  12 left_shoulder  13 left_elbow  14 left_wrist

Link ``i`` is the child of joint ``i``; the URDF base link (``base``, index -1)
coincides with ``root`` (joint 0 is fixed with zero offset).

Joints that move, in DeepMimic motion-file order (Listing 5.2)::

    chest(S) neck(S) right_hip(S) right_knee(H) right_ankle(S) right_shoulder(S)
    right_elbow(H) left_hip(S) left_knee(H) left_ankle(S) left_shoulder(S) left_elbow(H)

S = spherical (a quaternion), H = hinge about the link's local +Z (an angle).
Knees bend with negative angles (limits [-3.14, 0]), elbows with positive
angles ([0, 3.14]).
"""
from __future__ import annotations

import copy
import functools
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from eemc import rotations as rot

SCALE = 0.25
"""``globalScaling`` the character is always loaded with."""

URDF_RELATIVE_PATH = os.path.join("humanoid", "humanoid.urdf")

LINK_NAMES: tuple[str, ...] = (
    "root", "chest", "neck",
    "right_hip", "right_knee", "right_ankle", "right_shoulder", "right_elbow", "right_wrist",
    "left_hip", "left_knee", "left_ankle", "left_shoulder", "left_elbow", "left_wrist",
)
LINK_INDEX = {name: i for i, name in enumerate(LINK_NAMES)}
NUM_LINKS = len(LINK_NAMES)

MOTION_JOINTS: tuple[str, ...] = (
    "chest", "neck", "right_hip", "right_knee", "right_ankle", "right_shoulder", "right_elbow",
    "left_hip", "left_knee", "left_ankle", "left_shoulder", "left_elbow",
)
"""Joints stored in a motion, in DeepMimic file order."""

HINGE_JOINTS: tuple[str, ...] = ("right_knee", "right_elbow", "left_knee", "left_elbow")
SPHERICAL_JOINTS: tuple[str, ...] = tuple(j for j in MOTION_JOINTS if j not in HINGE_JOINTS)
SPHERICAL_INDEX = {name: i for i, name in enumerate(SPHERICAL_JOINTS)}
HINGE_INDEX = {name: i for i, name in enumerate(HINGE_JOINTS)}
_SPHERICAL_LINKS = np.array([LINK_INDEX[name] for name in SPHERICAL_JOINTS])
_HINGE_LINKS = np.array([LINK_INDEX[name] for name in HINGE_JOINTS])
NUM_SPHERICAL = len(SPHERICAL_JOINTS)
NUM_HINGE = len(HINGE_JOINTS)

FRAME_WIDTH = 1 + 3 + 4 + 4 * NUM_SPHERICAL + NUM_HINGE
"""Numbers per frame in a DeepMimic motion file: duration, root pos, root rot, joints (44)."""

HINGE_AXIS = np.array([0.0, 0.0, 1.0])


def urdf_path() -> str:
    """Absolute path of pybullet_data's humanoid.urdf."""
    import pybullet_data

    return os.path.join(pybullet_data.getDataPath(), URDF_RELATIVE_PATH)


@dataclass(frozen=True)
class Skeleton:
    """Geometry of the scaled humanoid3d, read from its URDF.

    Attributes:
        parents: (NUM_LINKS,) parent link index, -1 for root.
        offsets: (NUM_LINKS, 3) joint origin in the parent link frame, metres.
        joint_types: per link, "fixed", "spherical" or "revolute".
        lower_limits, upper_limits: (NUM_LINKS,) hinge limits in radians (nan if none).
        masses: (NUM_LINKS,) kg, as in the URDF (masses do not scale with globalScaling).
    """

    parents: np.ndarray
    offsets: np.ndarray
    joint_types: tuple[str, ...]
    lower_limits: np.ndarray
    upper_limits: np.ndarray
    masses: np.ndarray

    def bone_length(self, link: str) -> float:
        """Distance, metres, from ``link``'s parent joint to the joint of ``link``."""
        return float(np.linalg.norm(self.offsets[LINK_INDEX[link]]))


def urdf_root() -> ET.Element:
    """A fresh copy of the parsed humanoid.urdf (callers may edit it)."""
    return copy.deepcopy(_urdf_root())


@functools.cache
def _urdf_root() -> ET.Element:
    """The parsed humanoid.urdf, read once; never handed out (see :func:`urdf_root`)."""
    with open(urdf_path(), "rb") as handle:
        # The shipped file ends with a NUL byte, which XML parsers reject.
        return ET.fromstring(handle.read().rstrip(b"\x00\r\n"))


@functools.cache
def skeleton() -> Skeleton:
    """The humanoid3d skeleton at scale 0.25, parsed once from the URDF."""
    root = _urdf_root()
    joints = {j.get("name"): j for j in root.findall("joint")}
    masses_by_link = {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in root.findall("link")
    }
    parents, offsets, types, lower, upper = [], [], [], [], []
    for name in LINK_NAMES:
        joint = joints[name]
        parent = joint.find("parent").get("link")
        parents.append(-1 if parent == "base" else LINK_INDEX[parent])
        xyz = [float(v) for v in joint.find("origin").get("xyz").split()]
        offsets.append(np.array(xyz) * SCALE)
        types.append(joint.get("type"))
        limit = joint.find("limit")
        lower.append(float(limit.get("lower")) if limit is not None else np.nan)
        upper.append(float(limit.get("upper")) if limit is not None else np.nan)
        if joint.get("type") == "revolute":
            axis = [float(v) for v in joint.find("axis").get("xyz").split()]
            if not np.allclose(axis, HINGE_AXIS):
                raise ValueError(f"{urdf_path()}: hinge {name} has axis {axis}, expected +Z")
    return Skeleton(
        parents=np.array(parents),
        offsets=np.array(offsets),
        joint_types=tuple(types),
        lower_limits=np.array(lower),
        upper_limits=np.array(upper),
        masses=np.array([masses_by_link[n] for n in LINK_NAMES]),
    )


@functools.cache
def collision_box(link: str) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3,) in the link frame and full size (3,), metres, of ``link``'s box collision shape.

    Only the feet (``right_ankle``, ``left_ankle``) are boxes in humanoid3d;
    read from the URDF at :data:`SCALE` like :func:`skeleton`.
    """
    root = _urdf_root()
    for element in root.findall("link"):
        if element.get("name") == link:
            box = element.find("collision/geometry/box")
            if box is None:
                break
            centre = [float(v) for v in element.find("collision/origin").get("xyz").split()]
            size = [float(v) for v in box.get("size").split()]
            return np.array(centre) * SCALE, np.array(size) * SCALE
    raise ValueError(f"{urdf_path()}: link {link!r} has no box collision shape")


def local_rotations(joint_quaternions: np.ndarray, hinge_angles: np.ndarray) -> np.ndarray:
    """Per-link local rotations (F, NUM_LINKS, 4) from a motion's joint values.

    Args:
        joint_quaternions: (F, NUM_SPHERICAL, 4) spherical joints, SPHERICAL_JOINTS order.
        hinge_angles: (F, NUM_HINGE) radians, HINGE_JOINTS order.
    Returns:
        (F, NUM_LINKS, 4) quaternions; identity for fixed joints (root's own
        rotation is applied separately by :func:`forward_kinematics`).
    """
    num_frames = joint_quaternions.shape[0]
    local = np.tile(rot.IDENTITY_Q, (num_frames, NUM_LINKS, 1))
    local[:, _SPHERICAL_LINKS] = joint_quaternions
    local[:, _HINGE_LINKS] = rot.from_axis_angle(HINGE_AXIS, np.asarray(hinge_angles))
    return local


def forward_kinematics(
    root_positions: np.ndarray,
    root_rotations: np.ndarray,
    joint_quaternions: np.ndarray,
    hinge_angles: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World positions and orientations of every link frame.

    Args:
        root_positions: (F, 3) metres.
        root_rotations: (F, 4) quaternions.
        joint_quaternions: (F, NUM_SPHERICAL, 4).
        hinge_angles: (F, NUM_HINGE) radians.
    Returns:
        positions (F, NUM_LINKS, 3) metres and orientations (F, NUM_LINKS, 4) of
        the link frames (PyBullet's ``worldLinkFramePosition``/``Orientation``).
    """
    if np.shape(root_positions)[0] == 1:
        return _forward_kinematics_one(root_positions, root_rotations, joint_quaternions,
                                       hinge_angles)
    skel = skeleton()
    local = local_rotations(np.asarray(joint_quaternions), np.asarray(hinge_angles))
    num_frames = local.shape[0]
    positions = np.empty((num_frames, NUM_LINKS, 3))
    orientations = np.empty((num_frames, NUM_LINKS, 4))
    positions[:, 0] = root_positions
    orientations[:, 0] = root_rotations
    for links, parents in tree_levels():     # one tree level at a time: 4 steps, not 14
        above = orientations[:, parents]
        positions[:, links] = positions[:, parents] + rot.rotate(above, skel.offsets[links])
        orientations[:, links] = rot.multiply(above, local[:, links])
    return positions, orientations


def _forward_kinematics_one(root_positions, root_rotations, joint_quaternions, hinge_angles
                            ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`forward_kinematics` of one frame in plain floats: per-frame synthesis calls it
    every displayed frame, where numpy's cost per call (not per element) would dominate.
    The same rotations (tests compare the two paths)."""
    links = _chain_table()
    quats = np.asarray(joint_quaternions, dtype=float).reshape(-1, 4).tolist()
    hinges = np.asarray(hinge_angles, dtype=float).reshape(-1).tolist()
    positions = [tuple(np.asarray(root_positions, dtype=float).reshape(3).tolist())]
    orientations = [tuple(np.asarray(root_rotations, dtype=float).reshape(4).tolist())]
    for parent, offset, kind, index in links:
        px, py, pz = positions[parent]
        above = orientations[parent]
        ox, oy, oz = rot.rotate_floats(above, offset)
        positions.append((px + ox, py + oy, pz + oz))
        if kind == 0:
            orientations.append(above)
        elif kind == 1:
            orientations.append(rot.multiply_floats(above, quats[index]))
        else:
            half = 0.5 * hinges[index]
            orientations.append(rot.multiply_floats(above, (0.0, 0.0, math.sin(half),
                                                            math.cos(half))))
    return np.array(positions)[None], np.array(orientations)[None]


@functools.cache
def _chain_table() -> tuple[tuple[int, tuple[float, float, float], int, int], ...]:
    """Per link below the root, in index order (parents first): (parent, offset (3 floats),
    kind (0 fixed, 1 spherical, 2 hinge about +Z), index in the motion's quaternions or
    hinges)."""
    skel = skeleton()
    tree_levels()                       # checks that parents come first
    table = []
    for link in range(1, NUM_LINKS):
        name = LINK_NAMES[link]
        kind, index = ((1, SPHERICAL_INDEX[name]) if name in SPHERICAL_INDEX else
                       (2, HINGE_INDEX[name]) if name in HINGE_INDEX else (0, -1))
        table.append((int(skel.parents[link]), tuple(float(v) for v in skel.offsets[link]),
                      kind, index))
    return tuple(table)


@functools.cache
def tree_levels() -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """The links below the root grouped by depth, top down: (links, their parents) per
    level (a link's parent is always on the level above)."""
    parents = skeleton().parents
    if parents[0] >= 0 or np.any(parents[1:] >= np.arange(1, NUM_LINKS)):
        raise ValueError("the skeleton's links must come after their parents, root first")
    depth = np.zeros(NUM_LINKS, dtype=int)
    for link in range(1, NUM_LINKS):
        depth[link] = depth[parents[link]] + 1
    return tuple((np.flatnonzero(depth == level), parents[depth == level])
                 for level in range(1, depth.max() + 1))


@functools.cache
def link_mass_centres() -> np.ndarray:
    """(NUM_LINKS, 3) centre of mass of each link in its own link frame, metres.

    The URDF ``<inertial><origin>`` of each link times :data:`SCALE`; PyBullet's
    ``getLinkState(...)[0]`` (linkWorldPosition) is the link frame moved by this
    offset.  Read-only.
    """
    root = _urdf_root()
    origins = {
        link.get("name"): [float(v) for v in link.find("inertial/origin").get("xyz").split()]
        for link in root.findall("link")
    }
    centres = np.array([origins[name] for name in LINK_NAMES]) * SCALE
    centres.setflags(write=False)
    return centres


def joint_values_from_link_orientations(orientations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Invert the rotation part of :func:`forward_kinematics`.

    Args:
        orientations: (F, NUM_LINKS, 4) world orientations of the link frames.
    Returns:
        joint_quaternions (F, NUM_SPHERICAL, 4) and hinge_angles (F, NUM_HINGE)
        radians, such that FK of them (with the root's orientation
        ``orientations[:, 0]``) gives back ``orientations``.  A hinge's local
        rotation is assumed to be about its +Z axis; any other part is dropped.
    """
    orientations = np.asarray(orientations, dtype=float)
    skel = skeleton()
    parents = np.maximum(skel.parents, 0)
    local = rot.multiply(rot.conjugate(orientations[:, parents]), orientations)
    joint_quaternions = np.stack(
        [local[:, LINK_INDEX[name]] for name in SPHERICAL_JOINTS], axis=1)
    hinge_local = np.stack([local[:, LINK_INDEX[name]] for name in HINGE_JOINTS], axis=1)
    hinge_angles = 2.0 * np.arctan2(hinge_local[..., 2], hinge_local[..., 3])
    # Keep hinge angles in (-pi, pi]: q and -q are the same rotation.
    hinge_angles = (hinge_angles + np.pi) % (2.0 * np.pi) - np.pi
    return rot.normalize(joint_quaternions), hinge_angles

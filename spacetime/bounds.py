"""Spacetime bounds and allowed-contact files, and the state difference they bound (thesis §3.2).

Bounds file (Spacetime Bounds' format, ``data/bounds/*.txt``)
-------------------------------------------------------------
Plain text, one row per key phase, rows evenly spaced over the phase [0, 1]
including both ends (two identical rows = the same bound all along; one row
is accepted and means the same).  Each row has :data:`NUM_CHANNELS` = 22
non-negative numbers, the largest allowed difference between the simulated
character and the reference at that phase; between rows the bound is
interpolated linearly::

    0-2    centre of mass |x|, |y|, |z| difference, metres (world frame)
    3      root orientation difference, radians
    4-17   local rotation difference of each joint after the root, radians,
           in humanoid.LINK_NAMES order (chest, neck, right_hip, right_knee,
           right_ankle, right_shoulder, right_elbow, right_wrist, left_hip, ...);
           the wrists are fixed joints, so their channels never bind
    18-21  end-effector position difference, metres: right_ankle, right_wrist,
           left_ankle, left_wrist

A training episode ends as soon as any channel exceeds its bound.

Options (Spacetime Bounds' ``env_args``, thesis Table 5.5)
    ``rel_root_pos``: compare only the height of the centre of mass (x, z ignored);
    ``rel_root_ori``: compare root orientations in each character's own heading
    frame (heading differences ignored);
    ``rel_endeffector``: compare end effectors relative to each character's root
    projected on the ground, in its heading frame (otherwise in the world frame).

Contact file (``data/contacts/*.txt``)
--------------------------------------
Whitespace-separated PyBullet link indices (humanoid.LINK_NAMES order) that may
touch the ground in test mode; any other link touching it ends the episode.
``humanoid3d_walk.txt`` allows the feet: ``5 11`` (right_ankle, left_ankle).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.files import atomic_write

END_EFFECTORS: tuple[str, ...] = ("right_ankle", "right_wrist", "left_ankle", "left_wrist")
END_EFFECTOR_LINKS = np.array([hum.LINK_INDEX[name] for name in END_EFFECTORS])

CHANNELS: tuple[str, ...] = (
    ("com_x", "com_y", "com_z", "root")
    + tuple(name for name in hum.LINK_NAMES[1:])
    + tuple(f"{name}_position" for name in END_EFFECTORS))
"""Names of the 22 bound channels, in file-column order."""
NUM_CHANNELS = len(CHANNELS)

_HINGE_LINKS = {hum.LINK_INDEX[name]: i for name, i in hum.HINGE_INDEX.items()}
_SPHERICAL_LINKS = np.array([hum.LINK_INDEX[name] for name in hum.SPHERICAL_JOINTS])


# --------------------------------------------------------------------- files
@dataclass(frozen=True, eq=False)
class SpacetimeBounds:
    """Bounds over phase: ``rows`` (R, 22), row r at phase r / (R - 1)."""

    rows: np.ndarray

    def __post_init__(self) -> None:
        rows = np.array(self.rows, dtype=float, ndmin=2)
        if rows.ndim != 2 or rows.shape[1] != NUM_CHANNELS:
            raise ValueError(f"bounds rows have shape {rows.shape}, expected (R, {NUM_CHANNELS})")
        if not np.all(np.isfinite(rows)) or np.any(rows < 0):
            raise ValueError("bounds must be finite and non-negative")
        if rows.shape[0] == 1:
            rows = np.repeat(rows, 2, axis=0)
        rows.setflags(write=False)
        object.__setattr__(self, "rows", rows)

    def at(self, phase: float) -> np.ndarray:
        """(22,) bound at ``phase`` (wrapped into [0, 1)), linearly interpolated between rows."""
        divisions = self.rows.shape[0] - 1
        position = (float(phase) % 1.0) * divisions
        index = min(int(position), divisions - 1)
        frac = position - index
        return (1.0 - frac) * self.rows[index] + frac * self.rows[index + 1]


def load_bounds(path: str | os.PathLike) -> SpacetimeBounds:
    """Read a bounds file (format in the module docstring)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError("bounds file not found", path) from None
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            values = [float(v) for v in line.split()]
        except ValueError:
            raise InputError(f"line {number} has a value that is not a number", path) from None
        if len(values) != NUM_CHANNELS:
            raise InputError(f"line {number} has {len(values)} values, expected {NUM_CHANNELS} "
                             "(CoM x y z, root, 14 joints, 4 end effectors)", path)
        rows.append(values)
    if not rows:
        raise InputError("bounds file has no rows", path)
    try:
        return SpacetimeBounds(np.array(rows))
    except ValueError as exc:
        raise InputError(str(exc), path) from None


def save_bounds(bounds: SpacetimeBounds, path: str | os.PathLike) -> None:
    """Write a bounds file atomically."""
    with atomic_write(path) as handle:
        for row in bounds.rows:
            handle.write(" ".join(f"{v:.2f}" for v in row) + "\n")


def load_contacts(path: str | os.PathLike) -> frozenset[int]:
    """Read an allowed-contact file: the link indices that may touch the ground."""
    path = Path(path)
    try:
        tokens = path.read_text().split()
    except FileNotFoundError:
        raise InputError("contact file not found", path) from None
    try:
        links = frozenset(int(token) for token in tokens)
    except ValueError:
        raise InputError("contact file must hold whitespace-separated link indices", path) from None
    if not links or min(links) < -1 or max(links) >= hum.NUM_LINKS:
        raise InputError(f"contact file must list link indices in [-1, {hum.NUM_LINKS - 1}]", path)
    return links


# ------------------------------------------------------------- differences
@dataclass(frozen=True, eq=False)
class BoundedPose:
    """What the bounds compare, for one character at one instant (world frame).

    Attributes:
        root_position: (3,) metres, the root frame.
        root_rotation: (4,) quaternion of the root.
        joint_quaternions: (8, 4) local rotations, ``humanoid.SPHERICAL_JOINTS`` order.
        hinge_angles: (4,) radians, ``humanoid.HINGE_JOINTS`` order.
        com: (3,) metres, whole-body centre of mass.
        end_effectors: (4, 3) metres, link-frame positions of :data:`END_EFFECTORS`.
    """

    root_position: np.ndarray
    root_rotation: np.ndarray
    joint_quaternions: np.ndarray
    hinge_angles: np.ndarray
    com: np.ndarray
    end_effectors: np.ndarray


def centre_of_mass(com_positions: np.ndarray) -> np.ndarray:
    """Whole-body centre of mass (..., 3) from link centres of mass (..., 15, 3), URDF masses."""
    masses = hum.skeleton().masses
    return np.tensordot(masses / masses.sum(), com_positions, axes=([0], [-2]))


def reference_pose(frame_positions: np.ndarray, frame_rotations: np.ndarray,
                   joint_quaternions: np.ndarray, hinge_angles: np.ndarray) -> BoundedPose:
    """A :class:`BoundedPose` from FK output of one frame: link frames (15, 3) and (15, 4)."""
    coms = frame_positions + rot.rotate(frame_rotations, hum.link_mass_centres())
    return BoundedPose(frame_positions[0], frame_rotations[0], joint_quaternions, hinge_angles,
                       centre_of_mass(coms), frame_positions[END_EFFECTOR_LINKS])


def heading_of(q: np.ndarray) -> float:
    """Heading angle, radians, of one quaternion (4,): ``rotations.heading_angle`` without array overhead."""
    x, y, z, w = (float(v) for v in q)
    forward_x = 1.0 - 2.0 * (y * y + z * z)
    forward_z = 2.0 * (x * z - y * w)
    return math.atan2(-forward_z, forward_x)


def _yaw(angle: float) -> np.ndarray:
    """Unit quaternion (4,) of a rotation by ``angle`` radians about +Y."""
    return np.array([0.0, math.sin(0.5 * angle), 0.0, math.cos(0.5 * angle)])


def _heading_local(points: np.ndarray, root_position: np.ndarray, root_rotation: np.ndarray) -> np.ndarray:
    """Points (N, 3) relative to the root's ground projection, in its heading frame."""
    origin = np.array([root_position[0], 0.0, root_position[2]])
    heading = heading_of(root_rotation)
    c, s = math.cos(heading), math.sin(heading)
    # rotation by -heading about +Y (rotations.from_axis_angle(UP, -heading)) as a matrix
    to_heading = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    return (points - origin) @ to_heading.T


def state_difference(sim: BoundedPose, ref: BoundedPose, rel_root_pos: bool,
                     rel_root_ori: bool, rel_endeffector: bool) -> np.ndarray:
    """(22,) non-negative differences between two poses, channel order of :data:`CHANNELS`."""
    diff = np.zeros(NUM_CHANNELS)
    diff[0:3] = np.abs(sim.com - ref.com)
    if rel_root_pos:
        diff[0] = diff[2] = 0.0
    if rel_root_ori:
        sim_local = rot.multiply(_yaw(-heading_of(sim.root_rotation)), sim.root_rotation)
        ref_local = rot.multiply(_yaw(-heading_of(ref.root_rotation)), ref.root_rotation)
        diff[3] = _unit_angle(sim_local, ref_local)
    else:
        diff[3] = _unit_angle(sim.root_rotation, ref.root_rotation)
    joint_angles = np.zeros(hum.NUM_LINKS)
    joint_angles[_SPHERICAL_LINKS] = _unit_angle(sim.joint_quaternions, ref.joint_quaternions)
    for link, i in _HINGE_LINKS.items():
        joint_angles[link] = abs(sim.hinge_angles[i] - ref.hinge_angles[i])
    diff[4:4 + hum.NUM_LINKS - 1] = joint_angles[1:]
    if rel_endeffector:
        sim_ee = _heading_local(sim.end_effectors, sim.root_position, sim.root_rotation)
        ref_ee = _heading_local(ref.end_effectors, ref.root_position, ref.root_rotation)
    else:
        sim_ee, ref_ee = sim.end_effectors, ref.end_effectors
    diff[4 + hum.NUM_LINKS - 1:] = np.linalg.norm(sim_ee - ref_ee, axis=-1)
    return diff


def _unit_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (...) between unit quaternions (..., 4) (``rotations.angle_between`` without renormalising)."""
    dot = np.abs(np.sum(a * b, axis=-1))
    return 2.0 * np.arccos(np.minimum(dot, 1.0))


def violated_channels(difference: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """Indices of the channels whose difference exceeds the bound."""
    return np.flatnonzero(np.asarray(difference) > np.asarray(bound))

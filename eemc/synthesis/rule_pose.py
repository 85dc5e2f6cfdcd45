"""What the rules of motion synthesis read of a pose (thesis §4.3.2, §5.5): the body
points in the character's heading frame, the elbows' hinges, and the per-clip numbers
some rules scale about; with the rotation kernels the rules use.

Glossary
--------
- *heading frame* (:mod:`eemc.rotations`): origin under the pelvis, +x the
  character's forward direction on the ground, +y up (y is the height above
  the floor), +z the character's right side.  All rules work in it, never on
  world axes, so a walk facing another way is edited the same way.  The
  heading used is smoothed over about a gait cycle (:func:`eemc.rotations.smoothed_headings`)
  so that the pelvis's yaw wobble during a stride does not swing the frame.
- K poses (keyframes) as a :class:`RulePose`: the :data:`RULE_POINTS` (K, P, 3)
  metres in their heading frames, with the elbows' hinge axes and angles
  (:func:`rule_pose` makes one from link frames).

The rules themselves are :mod:`eemc.synthesis.rules`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot

# ----------------------------------------------------------------- points
RULE_POINTS: tuple[str, ...] = (
    "pelvis", "chest", "chest_joint", "neck_joint", "neck",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_hand", "right_hand",
    "left_hip", "right_hip", "left_foot", "right_foot",
)
"""Points the rules read, named as in :mod:`eemc.lma` (``chest`` and ``neck`` are the
centres of the chest link and of the head; ``chest_joint`` and ``neck_joint`` the
joints those links turn about; hands = wrists, feet = ankles)."""
POINT = {name: i for i, name in enumerate(RULE_POINTS)}
SIDES = ("left", "right")

_LINK_OF = {"pelvis": "root", "chest": "chest", "chest_joint": "chest", "neck_joint": "neck",
            "neck": "neck", "left_hand": "left_wrist", "right_hand": "right_wrist",
            "left_foot": "left_ankle", "right_foot": "right_ankle"}
_POINT_LINKS = np.array([hum.LINK_INDEX[_LINK_OF.get(name, name)] for name in RULE_POINTS])
_CENTRES = np.array([POINT["chest"], POINT["neck"]])


def rule_points(link_positions: np.ndarray, link_orientations: np.ndarray) -> np.ndarray:
    """World positions (F, P, 3), metres, of :data:`RULE_POINTS` from link frames (F, 15, 3/4)."""
    points = np.array(link_positions[:, _POINT_LINKS], dtype=float)
    links = _POINT_LINKS[_CENTRES]
    points[:, _CENTRES] += rotate(link_orientations[:, links], hum.link_mass_centres()[links])
    return points


# ------------------------------------------------------------------ helpers
cross = rot.cross
rotate = rot.rotate
multiply = rot.multiply
to_heading_frame = rot.to_heading_frame
from_heading_frame = rot.from_heading_frame
"""The shared kernels of :mod:`eemc.rotations`, under the names this module's users import."""


def link_frames(motion) -> tuple[np.ndarray, np.ndarray]:
    """A motion's link frames (:attr:`eemc.motion.Motion.link_frames`, its cached FK) with
    canonical orientations: link positions (F, 15, 3) metres and orientations (F, 15, 4) with
    w >= 0 (a quaternion and its negative are the same turn)."""
    positions, orientations = motion.link_frames
    return positions, rot.normalize(orientations)


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest-arc quaternions (..., 4) turning the directions of a (..., 3) into those of b."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    dot = np.sum(a * b, axis=-1, keepdims=True)
    q = np.concatenate([cross(a, b), 1.0 + dot], axis=-1)
    # Opposite directions: a half turn about any axis perpendicular to a.
    opposite = q[..., 3] < 1e-9
    if np.any(opposite):
        helper = np.where(np.abs(a[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        axis = cross(a, helper)
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        q = np.where(opposite[..., None], np.concatenate([axis, np.zeros_like(dot)], -1), q)
    return rot.normalize(q)


def partial_rotation_between(a: np.ndarray, b: np.ndarray, fraction: float) -> np.ndarray:
    """Quaternions (..., 4) turning the directions of a (..., 3) ``fraction`` (in [0, 1]) of
    the shortest arc towards those of b: ``slerp(identity, rotation_between(a, b), fraction)``
    in a third of the numpy calls (the axis a x b, the angle from its sine and cosine)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    axis = cross(a, b)
    sine = np.linalg.norm(axis, axis=-1, keepdims=True)
    if (sine < 1e-9).any():          # (anti)parallel somewhere: no axis of its own
        identity = np.broadcast_to(rot.IDENTITY_Q, a.shape[:-1] + (4,))
        return rot.slerp(identity, rotation_between(a, b), np.full(a.shape[:-1], fraction))
    half = (0.5 * fraction) * np.arctan2(sine, np.sum(a * b, axis=-1, keepdims=True))
    return np.concatenate([axis * (np.sin(half) / sine), np.cos(half)], axis=-1)


def rotate_about(quaternion: np.ndarray, pivot: np.ndarray, points: np.ndarray) -> np.ndarray:
    """points (K, N, 3) turned by quaternions (K, 4) about pivots (K, 3)."""
    return pivot[:, None] + rotate(quaternion[:, None], points - pivot[:, None])


def turn_about(points: np.ndarray, pivot: np.ndarray, axis: np.ndarray,
               angle: np.ndarray) -> np.ndarray:
    """points (..., 3) turned by ``angle`` (...) radians about unit ``axis`` (..., 3) through
    ``pivot``."""
    return pivot + rotate(rot.from_axis_angle(axis, angle), points - pivot)


def turn_about_axis(points: np.ndarray, pivot, axis: int, angle) -> np.ndarray:
    """points (..., 3) turned by ``angle`` (...) radians about the coordinate axis ``axis``
    (0: x, 1: y, 2: z) through ``pivot`` (..., 3): :func:`turn_about` for an axis of the
    frame, in a few numpy calls (:func:`eemc.rotations.rotate_about_axis`)."""
    return rot.rotate_about_axis(np.asarray(points, dtype=float) - pivot, axis, angle) + pivot


def swing_angles(hands: np.ndarray, shoulders: np.ndarray) -> np.ndarray:
    """Forward swing angles (...), radians, of the shoulder-to-hand lines (..., 3), heading
    frame: 0 hanging straight down, > 0 with the hand in front of the shoulder."""
    offset = hands - shoulders
    return np.arctan2(offset[..., 0], -offset[..., 1])


# ------------------------------------------------------------------ poses
class RulePose(NamedTuple):
    """What the rules read of K poses, in their heading frames."""

    points: np.ndarray
    """(K, P, 3) :data:`RULE_POINTS`, metres."""
    elbow_axes: np.ndarray
    """(K, 2, 3) unit hinge axes of the left and right elbow."""
    elbow_angles: np.ndarray
    """(K, 2) hinge angles of the left and right elbow, radians."""

    def point(self, name: str) -> np.ndarray:
        """(K, 3) the point ``name`` of :data:`RULE_POINTS`."""
        return self.points[:, POINT[name]]

    def pair(self, name: str) -> np.ndarray:
        """(K, 2, 3) the left and right ``name`` ("hand" for the hands, ...)."""
        return self.points[:, _PAIRS[name]]


_PAIRS = {name[len("left_"):]: [POINT[name], POINT["right_" + name[len("left_"):]]]
          for name in RULE_POINTS if name.startswith("left_")}
"""{"hand": [left hand's, right hand's index in RULE_POINTS], ...} (:meth:`RulePose.pair`)."""


class BodyStats(NamedTuple):
    """Per-clip numbers of the baseline that some rules scale about."""

    foot_separation: float
    """Mean sideways distance between the ankles, metres (g5)."""
    swing_centres: np.ndarray
    """(2,) mean swing angle of the left and right arm, radians (g3, :func:`swing_angles`)."""


_ELBOW_LINKS = np.array([hum.LINK_INDEX[f"{side}_elbow"] for side in SIDES])
_ELBOW_HINGES = np.array([hum.HINGE_INDEX[f"{side}_elbow"] for side in SIDES])


def rule_pose(link_positions: np.ndarray, link_orientations: np.ndarray,
              hinge_angles: np.ndarray, origins: np.ndarray, headings: np.ndarray) -> RulePose:
    """:class:`RulePose` of F poses from their link frames (F, 15, 3/4), hinge angles (F, 4),
    heading-frame origins (F, 3) (the root positions) and heading angles (F,)."""
    points = to_heading_frame(rule_points(link_positions, link_orientations), origins, headings)
    axes = rotate(link_orientations[:, _ELBOW_LINKS], hum.HINGE_AXIS)
    axes = rot.rotate_about_axis(axes, 1, -np.asarray(headings, dtype=float)[:, None])
    return RulePose(points, axes, np.asarray(hinge_angles)[:, _ELBOW_HINGES])


def body_stats(pose: RulePose) -> BodyStats:
    """:class:`BodyStats` of a whole baseline clip."""
    p = pose.points
    separation = float(np.mean(p[:, POINT["right_foot"], 2] - p[:, POINT["left_foot"], 2]))
    hands = p[:, [POINT["left_hand"], POINT["right_hand"]]]
    shoulders = p[:, [POINT["left_shoulder"], POINT["right_shoulder"]]]
    return BodyStats(separation, swing_angles(hands, shoulders).mean(axis=0))

"""Where the humanoid3d's limbs pass through its own body, from its collision shapes.

An edit that swings the arms harder or narrows the stance can put a hand through the
head or one knee through the other.  PyBullet would push such a pose apart (a
simulated character with self-collision cannot follow it); on screen it shows as a
limb inside the body.  This module measures it without a physics engine, in numpy,
from the URDF's own collision shapes (read once, at :data:`eemc.humanoid.SCALE`):

- each shape is a **capsule**: a segment (two points in its link's frame) and a radius.
  The pelvis, chest, head and hands are spheres (segments of zero length), the upper
  and lower limbs capsules along their link's -Y.  The foot boxes are left out (the
  feet meet the ground, not the body, in locomotion).
- **pairs** (:data:`PAIRS`): each arm's upper arm, forearm and hand against the pelvis,
  chest and head (not the upper arm against the chest it hangs from), against the other
  arm's three, and the forearm and hand against both thighs; the thigh and shin of one
  leg against those of the other.  Links next to each other in the tree are never
  paired: their shapes overlap at the joint by design.
- a pair's **depth**: the sum of the radii minus the distance between the two segments,
  metres, where positive (0: apart or touching).

Baselines already touch themselves (a hand brushing the thigh), so an edit is judged by
its **new** penetration (:func:`new_penetration`): per pair and frame, how much deeper
than the baseline at the same frame, the largest over both.
"""
from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot


class Capsule(NamedTuple):
    """A collision shape: the segment ``start``-``end`` (3,) in link ``link``'s frame, metres,
    and its ``radius``, metres."""

    link: int
    start: np.ndarray
    end: np.ndarray
    radius: float


def _rpy_matrix(rpy: list[float]) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw as a rotation matrix (3, 3): Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@functools.cache
def capsules() -> dict[str, Capsule]:
    """The sphere and capsule collision shapes of the humanoid, by link name (feet left out)."""
    shapes = {}
    for element in hum.urdf_root().findall("link"):
        name, collision = element.get("name"), element.find("collision")
        if name not in hum.LINK_INDEX or collision is None:
            continue
        origin = collision.find("origin")
        centre = np.array([float(v) for v in origin.get("xyz").split()]) * hum.SCALE
        sphere, capsule = collision.find("geometry/sphere"), collision.find("geometry/capsule")
        if sphere is not None:
            radius, half = float(sphere.get("radius")), np.zeros(3)
        elif capsule is not None:
            # a URDF capsule lies along its own Z, ``length`` between the centres of its caps
            axis = _rpy_matrix([float(v) for v in origin.get("rpy").split()])[:, 2]
            radius = float(capsule.get("radius"))
            half = 0.5 * float(capsule.get("length")) * hum.SCALE * axis
        else:
            continue
        shapes[name] = Capsule(hum.LINK_INDEX[name], centre - half, centre + half,
                               radius * hum.SCALE)
    return shapes


def _pairs() -> tuple[tuple[str, str], ...]:
    pairs = []
    trunk = ("root", "chest", "neck")
    for side, other in (("right", "left"), ("left", "right")):
        arm = (f"{side}_shoulder", f"{side}_elbow", f"{side}_wrist")
        pairs += [(limb, part) for limb in arm for part in trunk
                  if (limb, part) != (f"{side}_shoulder", "chest")]
        pairs += [(limb, thigh) for limb in arm[1:] for thigh in ("right_hip", "left_hip")]
        if side == "right":
            pairs += [(limb, f"{other}_{part}") for limb in arm
                      for part in ("shoulder", "elbow", "wrist")]
    pairs += [(right, left) for right in ("right_hip", "right_knee")
              for left in ("left_hip", "left_knee")]
    return tuple(pairs)


PAIRS: tuple[tuple[str, str], ...] = _pairs()
"""The link pairs whose shapes are checked against each other (module docstring)."""


def closest_points(p1, q1, p2, q2) -> tuple[np.ndarray, np.ndarray]:
    """The closest points (..., 3), (..., 3) of the segments p1-q1 and p2-q2 (..., 3),
    zero-length segments allowed.

    Minimise |p1 + s d1 - p2 - t d2| over s, t in [0, 1] by alternating exact steps: the
    lines' closest point s (clamped), the best t for it (clamped), the best s for that t
    (clamped).  Each step can only shorten the distance, and the last two reach the
    constrained minimum (the textbook case analysis, without its branches).  A zero-length
    segment has d = 0, so its dot products vanish and the divisions by the guarded lengths
    give its parameter 0 without a special case."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    tiny = 1e-12
    s = np.clip((b * f - c * e) / np.maximum(a * e - b * b, tiny), 0.0, 1.0)
    t = np.clip((b * s + f) / np.maximum(e, tiny), 0.0, 1.0)
    s = np.clip((b * t - c) / np.maximum(a, tiny), 0.0, 1.0)
    return p1 + s[..., None] * d1, p2 + t[..., None] * d2


@functools.cache
def _shape_table() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(links (S,), segment ends in their link frames (S, 2, 3), radii (S,), and for
    :data:`PAIRS` each pair's two shape indices (P,), (P,) and summed radii (P,))."""
    shapes = capsules()
    names = sorted(shapes, key=lambda name: shapes[name].link)
    index = {name: i for i, name in enumerate(names)}
    links = np.array([shapes[name].link for name in names])
    ends = np.array([[shapes[name].start, shapes[name].end] for name in names])
    radii = np.array([shapes[name].radius for name in names])
    first = np.array([index[a] for a, _ in PAIRS])
    second = np.array([index[b] for _, b in PAIRS])
    return links, ends, radii, first, second, radii[first] + radii[second]


class Contacts(NamedTuple):
    """Every pair of :data:`PAIRS` in F poses: ``depths`` (F, P) metres of overlap, negative
    where the shapes are apart (by that much), and the closest points ``first``, ``second``
    (F, P, 3) on the axes of the pair's first and second shapes, world frame."""

    depths: np.ndarray
    first: np.ndarray
    second: np.ndarray


def contacts(positions: np.ndarray, orientations: np.ndarray) -> Contacts:
    """The :class:`Contacts` of the link frames of :func:`eemc.humanoid.forward_kinematics`:
    positions (F, 15, 3), orientations (F, 15, 4)."""
    links, ends, _, first, second, radii = _shape_table()
    shape = (positions.shape[0], links.size, 2)
    turn = np.broadcast_to(orientations[:, links, None], shape + (4,))
    world = positions[:, links, None] + rot.rotate(turn, np.broadcast_to(ends, shape + (3,)))
    a, b = world[:, first], world[:, second]
    on_first, on_second = closest_points(a[:, :, 0], a[:, :, 1], b[:, :, 0], b[:, :, 1])
    return Contacts(radii - np.linalg.norm(on_first - on_second, axis=-1), on_first, on_second)


def penetration_depths(positions: np.ndarray, orientations: np.ndarray) -> np.ndarray:
    """(F, P) metres each pair of :data:`PAIRS` overlaps (0 where apart), from the link frames
    of :func:`eemc.humanoid.forward_kinematics`: positions (F, 15, 3), orientations (F, 15, 4)."""
    return np.maximum(contacts(positions, orientations).depths, 0.0)


def motion_depths(motion) -> np.ndarray:
    """(F, P) :func:`penetration_depths` of every frame of ``motion`` (a
    :class:`~eemc.motion.Motion`, or anything with its root positions and rotations, joint
    quaternions and hinge angles)."""
    positions, orientations = hum.forward_kinematics(
        motion.root_positions, motion.root_rotations, motion.joint_quaternions, motion.hinge_angles)
    return penetration_depths(positions, orientations)


def new_penetration(baseline, edited) -> tuple[float, str | None]:
    """The deepest new self-penetration of ``edited`` (metres) and its pair ("a/b", or None
    when there is none), against ``baseline`` *at the same frames* (the same number of frames:
    align a re-timed edit first, :func:`eemc.synthesis.evaluation.aligned_baseline`)."""
    if baseline.num_frames != edited.num_frames:
        raise ValueError(f"baseline has {baseline.num_frames} frames, the edit {edited.num_frames}")
    extra = np.maximum(motion_depths(edited) - motion_depths(baseline), 0.0)
    if not extra.size or extra.max() <= 0.0:
        return 0.0, None
    pair = PAIRS[int(np.argmax(extra.max(axis=0)))]
    return float(extra.max()), f"{pair[0]}/{pair[1]}"

"""The six heuristic rules g1-g6 of motion synthesis (thesis §4.3.2, §5.5, Tables 4.2 and 5.4).

Each rule takes body points of a pose and a coefficient (fitted by
:mod:`eemc.synthesis.coefficients`) and says where one core joint should go.
A coefficient compares the LMA features the rule affects: above 1 the target
emotion wants those features larger than the baseline has them, below 1
smaller, and 1 changes nothing.  Every rule is written so that c > 1 makes its
features larger (see "Where we differ from Table 5.4" in ``docs/synthesis.md``).

Glossary
--------
- *heading frame* (:mod:`eemc.rotations`): origin under the pelvis, +x the
  character's forward direction on the ground, +y up (y is the height above
  the floor), +z the character's right side.  All rules work in it, never on
  world axes, so a walk facing another way is edited the same way.  The
  heading used is smoothed over about a gait cycle (:func:`smoothed_headings`)
  so that the pelvis's yaw wobble during a stride does not swing the frame.
- K poses (keyframes) as a :class:`RulePose`: the :data:`RULE_POINTS` (K, P, 3)
  metres in their heading frames, with the elbows' hinge axes and angles
  (:func:`rule_pose` makes one from link frames).
- ``c1`` ... ``c6``: the thesis's coefficient names; ``c3.1`` and ``c3.2`` are
  the hands' two coefficients.  In Python they are the fields of
  :class:`~eemc.synthesis.rule_coefficients.RuleCoefficients` (``c3_1``, ``c3_2``).

The coefficients, the LMA features each is fitted on and the rules' gains are
:mod:`eemc.synthesis.rule_coefficients`.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.synthesis.rule_coefficients import RuleCoefficients, RuleConfig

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


def windowed_mean(values: np.ndarray, times: np.ndarray, window: float, loop: bool,
                  shift: np.ndarray | None = None) -> np.ndarray:
    """(F, ...) centred moving mean of ``values`` (F, ...) over ``window`` seconds.

    A looping clip continues periodically (its last frame is the next cycle's first),
    each cycle moved by ``shift`` (..., the loop's displacement for positions; None for
    periodic quantities); other clips average the frames they have.
    """
    values = np.asarray(values, dtype=float)
    times = np.asarray(times, dtype=float)
    flat = values.reshape(values.shape[0], -1)
    half = 0.5 * window
    if loop and values.shape[0] > 2:
        period = times[-1] - times[0]
        base, base_times = flat[:-1], times[:-1]
        copies = int(math.ceil(half / max(period, 1e-9))) + 1
        cycles = np.arange(-copies, copies + 1)
        step = np.zeros(flat.shape[1]) if shift is None else np.broadcast_to(
            shift, values.shape[1:]).reshape(-1)
        all_values = np.concatenate([base + n * step for n in cycles])
        all_times = np.concatenate([base_times + n * period for n in cycles])
    else:
        all_values, all_times = flat, times
    cumulative = np.concatenate([np.zeros((1, flat.shape[1])), np.cumsum(all_values, axis=0)])
    lo = np.searchsorted(all_times, times - half, side="left")
    hi = np.searchsorted(all_times, times + half, side="right")
    mean = (cumulative[hi] - cumulative[lo]) / np.maximum(hi - lo, 1)[:, None]
    return mean.reshape(values.shape)


def smoothed_headings(root_rotations: np.ndarray, frame_times: np.ndarray, window_seconds: float,
                      loop: bool = False) -> np.ndarray:
    """Heading angles (F,), radians, averaged over ``window_seconds`` centred on each frame.

    The root's heading (:func:`eemc.rotations.heading_angle`) wobbles by up to
    ten degrees each way within a stride; the mean of its unit direction over
    about one gait cycle is the direction the character travels towards.  A
    looping motion wraps around its ends; others use the frames they have
    (:func:`windowed_mean`).
    """
    headings = rot.heading_angle(root_rotations)
    if window_seconds <= 0 or headings.shape[0] < 2:
        return headings
    directions = np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    mean = windowed_mean(directions, frame_times, window_seconds, loop)
    degenerate = np.linalg.norm(mean, axis=-1) < 1e-9
    mean = np.where(degenerate[:, None], directions, mean)
    return np.arctan2(mean[:, 1], mean[:, 0])


# ------------------------------------------------------------------ helpers
cross = rot.cross
rotate = rot.rotate
multiply = rot.multiply
to_heading_frame = rot.to_heading_frame
from_heading_frame = rot.from_heading_frame
"""The shared kernels of :mod:`eemc.rotations`, under the names this module's users import."""


def forward_kinematics(root_positions: np.ndarray, root_rotations: np.ndarray,
                       joint_quaternions: np.ndarray, hinge_angles: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`eemc.humanoid.forward_kinematics` with canonical orientations: link
    positions (F, 15, 3) metres and orientations (F, 15, 4) with w >= 0 (a quaternion and
    its negative are the same turn)."""
    positions, orientations = hum.forward_kinematics(root_positions, root_rotations,
                                                     joint_quaternions, hinge_angles)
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


def _rotate_about(quaternion: np.ndarray, pivot: np.ndarray, points: np.ndarray) -> np.ndarray:
    """points (K, N, 3) turned by quaternions (K, 4) about pivots (K, 3)."""
    return pivot[:, None] + rotate(quaternion[:, None], points - pivot[:, None])


# -------------------------------------------------------------- the rules
def g1_hip_height(pelvis: np.ndarray, c1: float, config: RuleConfig = RuleConfig()) -> np.ndarray:
    """g1: the pelvis (K, 3) raised by (c1 - 1) * gain metres (Table 5.4)."""
    target = np.array(pelvis, dtype=float)
    target[:, 1] += (c1 - 1.0) * config.hip_height_gain
    return target


def g2_chest_rotation(chest: np.ndarray, chest_joint: np.ndarray, pelvis: np.ndarray, c2: float,
                      config: RuleConfig = RuleConfig()) -> np.ndarray:
    """g2: quaternions (K, 4), heading frame, that turn the chest about its joint.

    c2 < 1 slumps the chest forward and down: as Table 5.4, its centre is aimed
    (1 - c2) * 0.1 m forward and down (it cannot leave its sphere about the chest
    joint, so the chest turns to point there; the head and arms turn with it).

    c2 > 1 straightens the back: the chest turns (c2 - 1) * ``chest_straighten_gain``
    of the way (at most all of it) towards its rest direction over the pelvis (the
    pelvis's own up axis, pelvis -> chest joint).  Table 5.4 moves the centre
    2.5 cm back and up instead, which bends an upright spine backwards and so
    shortens the chest-pelvis distance (f9) that c2 > 1 asks to lengthen.
    """
    chest_axis = chest - chest_joint
    if c2 <= 1.0:
        shift = (1.0 - c2) * config.chest_slump_gain
        wanted = chest_axis + np.array([shift, -shift, 0.0])
        return rotation_between(chest_axis, wanted)
    straight = rotation_between(chest_axis, chest_joint - pelvis)
    fraction = min((c2 - 1.0) * config.chest_straighten_gain, 1.0)
    identity = np.broadcast_to(rot.IDENTITY_Q, straight.shape)
    return rot.slerp(identity, straight, np.full(straight.shape[:-1], fraction))


def _turn(points: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """points (..., 3) turned by ``angle`` (...) radians about unit ``axis`` (..., 3) through ``pivot``."""
    return pivot + rotate(rot.from_axis_angle(axis, angle), points - pivot)


def swing_angles(hands: np.ndarray, shoulders: np.ndarray) -> np.ndarray:
    """Forward swing angles (...), radians, of the shoulder-to-hand lines (..., 3), heading
    frame: 0 hanging straight down, > 0 with the hand in front of the shoulder."""
    offset = hands - shoulders
    return np.arctan2(offset[..., 0], -offset[..., 1])


def g3_swing(swing: np.ndarray, swing_centres: np.ndarray, c3_1: float) -> np.ndarray:
    """g3 (c3.1): angles (K, 2), radians, to turn each arm forward about the sideways axis
    through its shoulder, so that its swing about its mean angle ``swing_centres`` (2,) is
    c3.1 times the baseline's: a wider arm swing (hands further in front of and behind
    the body, faster) or a smaller one."""
    return (swing - swing_centres) * (c3_1 - 1.0)


class ArmAngles(NamedTuple):
    """The arms' clip-wide edits of g4 and g3 (c3.2), radians (:func:`calibrate_arms`)."""

    abduction: float
    """g4: each whole arm turned outwards (< 0 inwards) about the forward axis through its
    shoulder, the left and right arm mirrored."""
    flexion: float
    """g3 (c3.2): added to both elbows' hinge angles (> 0 bends them), within the hinge's
    range in each frame."""


ABDUCTION_GRID = np.linspace(-0.5, 1.2, 69)
"""Abductions tried by :func:`calibrate_arms`, radians (steps of 0.025 rad, 0 included)."""
FLEXION_GRID = np.linspace(-1.5, 2.5, 81)
"""Elbow flexions tried by :func:`calibrate_arms`, radians (steps of 0.05 rad, 0 included)."""
_OUTWARD = np.array([1.0, -1.0])
"""Sign of an outward abduction about +x for the left and right arm."""


def _solve_on_grid(grid: np.ndarray, values: np.ndarray, target: float) -> float:
    """The grid value whose ``values`` entry is closest to ``target``, refined linearly on
    a neighbouring segment the target lies in; an exact hit returns the grid value."""
    best = int(np.argmin(np.abs(values - target)))
    if values[best] == target:
        return float(grid[best])
    for lo in (best - 1, best):
        hi = lo + 1
        if 0 <= lo and hi < len(grid) and (values[lo] - target) * (values[hi] - target) <= 0:
            fraction = (target - values[lo]) / (values[hi] - values[lo])
            return float(grid[lo] + fraction * (grid[hi] - grid[lo]))
    return float(grid[best])


def _flexed_hands(hands, elbows, axes, angles, flexion):
    """Hands (..., K, 2, 3) with ``flexion`` (...) radians added to the elbow angles (K, 2),
    clipped per frame to the hinge's range [0, pi - 0.2] (or the baseline's angle)."""
    flexion = np.asarray(flexion, dtype=float)
    low, high = np.minimum(angles, 0.0), np.maximum(angles, math.pi - 0.2)
    change = np.clip(angles + flexion[..., None, None], low, high) - angles
    return _turn(hands, elbows, np.broadcast_to(axes, hands.shape), change)


def _abducted(points, shoulders, abduction):
    """points (..., K, 2, 3) of each arm turned ``abduction`` (...) radians outwards."""
    angle = np.asarray(abduction, dtype=float)[..., None, None] * _OUTWARD
    shape = np.broadcast_shapes(points.shape[:-1], shoulders.shape[:-1], angle.shape)
    forward = np.broadcast_to([1.0, 0.0, 0.0], shape + (3,))
    return _turn(points, shoulders, forward, np.broadcast_to(angle, shape))


def calibrate_arms(pose: "RulePose", coefficients: RuleCoefficients,
                   stats: "BodyStats") -> ArmAngles:
    """The clip-wide arm angles that make g4 and g3 (c3.2) meet their coefficients.

    - g4: the abduction that makes the mean elbow-pelvis distance over the K poses
      (f7, f8) c4 times the baseline's.
    - g3 (c3.2): after g4 and g3's swing, the elbow flexion that makes the mean
      hand-chest distance (f5, f6) c3.2 times the baseline's.

    Table 5.4 moves elbows and hands by (c - 1) * 0.5 m along their lines to the
    pelvis or the chest; a point target for each joint made the IK twist the
    upper arm by up to 60 degrees between neighbouring keyframes, and the line
    to the chest points up and *back* for a hand swung behind the body, which a
    hinge can only follow by straightening.  One turn of the whole arm and one
    bend of the elbow for the whole clip, sized by a search over
    :data:`ABDUCTION_GRID` and :data:`FLEXION_GRID`, keep the bones' lengths, the
    motion smooth, and make the distances follow the coefficients (as far as
    the grids reach).
    """
    c = coefficients
    p = {name: pose.points[:, i] for name, i in POINT.items()}
    pair = lambda name: np.stack([p[f"left_{name}"], p[f"right_{name}"]], axis=1)
    pelvis, chest = p["pelvis"][:, None], p["chest"][:, None]
    shoulders, elbows, hands = pair("shoulder"), pair("elbow"), pair("hand")

    base_elbow = np.linalg.norm(elbows - pelvis, axis=-1).mean()
    tried = _abducted(elbows[None], shoulders[None], ABDUCTION_GRID)
    distances = np.linalg.norm(tried - pelvis[None], axis=-1).mean(axis=(1, 2))
    abduction = _solve_on_grid(ABDUCTION_GRID, distances, c.c4 * base_elbow)

    elbows2, hands2, axes = _arms_after_turns(shoulders, elbows, hands, pose.elbow_axes, stats,
                                              c.c3_1, abduction)
    base_hand = np.linalg.norm(hands - chest, axis=-1).mean()
    flexed = _flexed_hands(hands2[None], elbows2[None], axes, pose.elbow_angles, FLEXION_GRID)
    distances = np.linalg.norm(flexed - chest[None], axis=-1).mean(axis=(1, 2))
    flexion = _solve_on_grid(FLEXION_GRID, distances, c.c3_2 * base_hand)
    return ArmAngles(abduction, flexion)


def _arms_after_turns(shoulders, elbows, hands, axes, stats, c3_1, abduction):
    """Elbows, hands and elbow axes (K, 2, 3) after g4's abduction and g3's swing."""
    elbows, hands = (_abducted(x, shoulders, abduction) for x in (elbows, hands))
    forward = np.broadcast_to([1.0, 0.0, 0.0], shoulders.shape)
    axes = rotate(rot.from_axis_angle(forward, np.broadcast_to(abduction * _OUTWARD,
                                                               shoulders.shape[:-1])), axes)
    swing = g3_swing(swing_angles(hands, shoulders), stats.swing_centres, c3_1)
    sideways = np.broadcast_to([0.0, 0.0, 1.0], shoulders.shape)
    elbows, hands = (_turn(x, shoulders, sideways, swing) for x in (elbows, hands))
    return elbows, hands, rotate(rot.from_axis_angle(sideways, swing), axes)


def g5_feet_offsets(c5: float, foot_separation: float,
                    config: RuleConfig = RuleConfig()) -> np.ndarray:
    """g5: sideways offsets (2, 3), heading frame, of the left and right foot, metres.

    Each foot moves (c5 - 1) * gain metres away from the other (Table 5.4 moves
    them along the line between the feet), but the feet's mean distance
    ``foot_separation`` (metres, ankle to ankle, sideways) never drops below
    ``min_foot_separation``.  The offset is the same in every frame, so a
    planted foot lands beside its old footprint and stays there: no sliding.
    The forward stride is left alone: with the root path, the timing and the
    footprints all kept, a longer stride is not possible.
    """
    shift = (c5 - 1.0) * config.feet_gain
    shift = max(shift, 0.5 * (min(config.min_foot_separation, foot_separation) - foot_separation))
    return np.array([[0.0, 0.0, -shift], [0.0, 0.0, shift]])


class NeckEdit(NamedTuple):
    """What g6 does to the neck joint, applied to its quaternion after the IK."""

    tilt: float
    """Radians about the heading frame's sideways axis through the neck joint, <= 0:
    the head bows forward."""
    straighten: float
    """Fraction in [0, 1] of the way from the neck's rotation (relative to the chest) to
    its rest rotation: the head comes upright over the chest."""


def g6_neck(c6: float, config: RuleConfig = RuleConfig()) -> NeckEdit:
    """g6: c6 < 1 bows the head forward by (1 - c6) * ``neck_tilt_gain`` radians (Table 5.4's
    1.5 rad per unit); c6 > 1 brings it upright over the chest, (c6 - 1) *
    ``neck_straighten_gain`` of the way.

    Table 5.4 adds (c6 - 1) * 1.5 to the neck's Euler "y" angle, which in our
    Z-Y'-X'' angles is the head's twist (turning it left and right); the tilt its
    text describes is about the sideways axis.  Tilting the head back for c6 > 1
    would shorten the neck-chest distance (f10) and lower the head (f11, f13),
    the opposite of what c6 > 1 asks, as for the chest (g2).
    """
    if c6 <= 1.0:
        return NeckEdit(tilt=(c6 - 1.0) * config.neck_tilt_gain, straighten=0.0)
    return NeckEdit(tilt=0.0, straighten=min((c6 - 1.0) * config.neck_straighten_gain, 1.0))


def max_pelvis_raise(hips: np.ndarray, feet: np.ndarray, baseline_feet: np.ndarray,
                     leg_length: float, extension: float) -> np.ndarray:
    """Largest upward move (...) metres of hips (..., 3) that keeps each within
    ``extension * leg_length`` of its foot target ``feet`` (..., 3); negative when the
    pelvis must come down for the leg to reach.  A leg the baseline already stretched
    further (to ``baseline_feet``, retargeted clips do) may stay that long."""
    reach = np.maximum(extension * leg_length, np.linalg.norm(hips - baseline_feet, axis=-1))
    offset = hips - feet
    horizontal = offset[..., 0] ** 2 + offset[..., 2] ** 2
    return np.sqrt(np.maximum(reach ** 2 - horizontal, 0.0)) - offset[..., 1]


# --------------------------------------------------------------- all rules
class RulePose(NamedTuple):
    """What the rules read of K poses, in their heading frames."""

    points: np.ndarray
    """(K, P, 3) :data:`RULE_POINTS`, metres."""
    elbow_axes: np.ndarray
    """(K, 2, 3) unit hinge axes of the left and right elbow."""
    elbow_angles: np.ndarray
    """(K, 2) hinge angles of the left and right elbow, radians."""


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
    axes = rotate(rot.from_axis_angle(rot.UP, -np.asarray(headings))[:, None], axes)
    return RulePose(points, axes, np.asarray(hinge_angles)[:, _ELBOW_HINGES])


def body_stats(pose: RulePose) -> BodyStats:
    """:class:`BodyStats` of a whole baseline clip."""
    p = pose.points
    separation = float(np.mean(p[:, POINT["right_foot"], 2] - p[:, POINT["left_foot"], 2]))
    hands = p[:, [POINT["left_hand"], POINT["right_hand"]]]
    shoulders = p[:, [POINT["left_shoulder"], POINT["right_shoulder"]]]
    return BodyStats(separation, swing_angles(hands, shoulders).mean(axis=0))


class RuleTargets(NamedTuple):
    """What the rules ask for, for K poses, in their heading frames."""

    pelvis: np.ndarray
    """(K, 3) metres."""
    chest: np.ndarray
    """(K, 3) centre of the chest link."""
    elbows: np.ndarray
    """(K, 2, 3) left, right."""
    hands: np.ndarray
    """(K, 2, 3) left, right."""
    feet: np.ndarray
    """(K, 2, 3) left, right ankles."""
    neck: NeckEdit
    """g6's edit of the neck joint, applied after the IK."""
    arms: ArmAngles
    """The clip-wide arm angles used (g4, g3)."""


def leg_length() -> float:
    """Hip to ankle with a straight knee, metres, of the humanoid3d."""
    skel = hum.skeleton()
    return skel.bone_length("left_knee") + skel.bone_length("left_ankle")


def apply_rules(pose: RulePose, coefficients: RuleCoefficients, planted: np.ndarray,
                stats: BodyStats, config: RuleConfig = RuleConfig(),
                arms: ArmAngles | None = None) -> RuleTargets:
    """Run g1-g6 on K poses and combine their edits into one consistent set of targets.

    Args:
        pose: the K baseline poses, heading frames.
        coefficients: the fitted coefficients.
        planted: (K, 2) bool, left and right foot on the floor in the baseline.
        stats: per-clip numbers of the baseline (:func:`body_stats`).
        arms: the clip-wide arm angles; by default :func:`calibrate_arms` on these
            poses (per-frame synthesis passes the ones calibrated on its recorded clip).
    Returns:
        The targets.  The arms are edited as rigid turns about the shoulder (g4
        outwards or inwards, then g3's swing) and a turn of the forearm about the
        elbow hinge (g3's flexion), so hands and elbows keep their bone lengths
        and one pose meets all arm targets exactly.  The chest turn (g2) then
        carries the arms, and the pelvis move (g1, only as high as planted feet
        still reach the floor -- lower, if a wider stance needs it) carries
        everything above the legs.
    """
    c = coefficients
    if arms is None:
        arms = calibrate_arms(pose, coefficients, stats)
    p = {name: pose.points[:, i] for name, i in POINT.items()}
    pair = lambda name: np.stack([p[f"left_{name}"], p[f"right_{name}"]], axis=1)
    pelvis, chest, chest_joint = p["pelvis"], p["chest"], p["chest_joint"]
    shoulders, elbows, hands = pair("shoulder"), pair("elbow"), pair("hand")
    hips, feet = pair("hip"), pair("foot")

    # g4 and g3: arm turns about the shoulders, then the elbows' bend.
    elbows, hands, axes = _arms_after_turns(shoulders, elbows, hands, pose.elbow_axes, stats,
                                            c.c3_1, arms.abduction)
    hands = _flexed_hands(hands, elbows, axes, pose.elbow_angles, arms.flexion)

    # g2: the chest turn carries the chest centre and the arms.
    turn = g2_chest_rotation(chest, chest_joint, pelvis, c.c2, config)
    new_chest = _rotate_about(turn, chest_joint, chest[:, None])[:, 0]
    elbows = _rotate_about(turn, chest_joint, elbows)
    hands = _rotate_about(turn, chest_joint, hands)

    # g5 feet, then g1 the pelvis, as high as planted feet allow; it carries the body.
    new_feet = feet + g5_feet_offsets(c.c5, stats.foot_separation, config)[None]
    new_pelvis = g1_hip_height(pelvis, c.c1, config)
    rise = new_pelvis[:, 1] - pelvis[:, 1]
    limit = max_pelvis_raise(hips, new_feet, feet, leg_length(), config.max_leg_extension)
    # Negative when a widened stance (g5) puts a planted foot out of reach: the pelvis
    # then comes down as far as needed.
    limit = np.where(planted, limit, np.inf).min(axis=1)
    rise = np.minimum(rise, limit)
    new_pelvis[:, 1] = pelvis[:, 1] + rise
    lift = np.stack([np.zeros_like(rise), rise, np.zeros_like(rise)], axis=-1)
    return RuleTargets(pelvis=new_pelvis, chest=new_chest + lift, elbows=elbows + lift[:, None],
                       hands=hands + lift[:, None], feet=new_feet,
                       neck=g6_neck(c.c6, config), arms=arms)

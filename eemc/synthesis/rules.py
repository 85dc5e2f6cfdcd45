"""The heuristic rules g1-g6 of motion synthesis (thesis §4.3.2, §5.5, Tables 4.2 and 5.4)
and :data:`RULES`, their table: the one place a rule is added.

Each rule takes body points of a pose and a coefficient (fitted by
:mod:`eemc.synthesis.coefficients`) and says where one core joint should go.
A coefficient compares the LMA features the rule affects: above 1 the target
emotion wants those features larger than the baseline has them, below 1
smaller, and 1 changes nothing.  Every rule is written so that c > 1 makes its
features larger (see "Where we differ from Table 5.4" in ``docs/synthesis.md``).

:data:`RULES` gives each rule's coefficients with the LMA features each is fitted on,
its gains, the IK targets it adds and the functions that apply it; everything else is
derived from it (:mod:`eemc.synthesis.rule_set`): :class:`RuleCoefficients`,
:class:`RuleConfig`, :data:`COEFFICIENT_NAMES`, :data:`RULE_FEATURES`, the IK targets,
and the edit itself (``RULES.apply``).  What the rules read of a pose is
:mod:`eemc.synthesis.rule_pose`.

Glossary: heading frame and K poses as in :mod:`eemc.synthesis.rule_pose`; ``c1`` ...
``c6`` the thesis's coefficient names, ``c3.1`` and ``c3.2`` the hands' two
coefficients (the fields ``c3_1``, ``c3_2`` of :class:`RuleCoefficients`).
"""
from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.synthesis.ik import EFFECTORS
from eemc.synthesis.pose_offsets import PoseArrays
from eemc.synthesis.rule_pose import (BodyStats, RulePose, partial_rotation_between, rotate_about,
                                      rotation_between, swing_angles, turn_about, turn_about_axis)
from eemc.synthesis.rule_set import Coefficient, Gain, Rule, RuleSet, RuleStep


# -------------------------------------------------------------- the rules
def g1_hip_height(pelvis: np.ndarray, c1: float, config: RuleConfig) -> np.ndarray:
    """g1: the pelvis (K, 3) raised by (c1 - 1) * gain metres (Table 5.4)."""
    target = np.array(pelvis, dtype=float)
    target[:, 1] += (c1 - 1.0) * config.hip_height_gain
    return target


def g2_chest_rotation(chest: np.ndarray, chest_joint: np.ndarray, pelvis: np.ndarray, c2: float,
                      config: RuleConfig) -> np.ndarray:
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
    fraction = min((c2 - 1.0) * config.chest_straighten_gain, 1.0)
    return partial_rotation_between(chest_axis, chest_joint - pelvis, fraction)


def g3_swing(swing: np.ndarray, swing_centres: np.ndarray, c3_1: float) -> np.ndarray:
    """g3 (c3.1): angles (K, 2), radians, to turn each arm forward about the sideways axis
    through its shoulder, so that its swing about its mean angle ``swing_centres`` (2,) is
    c3.1 times the baseline's: a wider arm swing (hands further in front of and behind
    the body, faster) or a smaller one."""
    return (swing - swing_centres) * (c3_1 - 1.0)


ARM_CARRIAGE_GAIN = 0.5
"""c3.3: radians both arms turn forward (about the sideways axis through the shoulder) per
unit of (c3.3 - 1): the hands carried further in front of the body, or behind it."""


def g3_carriage(c3_3: float) -> float:
    """c3.3: the angle, radians, both arms' swing centre turns forward (< 0 back)."""
    return (c3_3 - 1.0) * ARM_CARRIAGE_GAIN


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
    return turn_about(hands, elbows, np.broadcast_to(axes, hands.shape), change)


def _abducted(points, shoulders, abduction):
    """points (..., K, 2, 3) of each arm turned ``abduction`` (...) radians outwards (about
    the forward axis through its shoulder)."""
    angle = np.asarray(abduction, dtype=float)[..., None, None] * _OUTWARD
    return turn_about_axis(points, shoulders, 0, angle)


def calibrate_arms(pose: RulePose, coefficients: RuleCoefficients,
                   stats: BodyStats) -> ArmAngles:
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
    pelvis, chest = pose.point("pelvis")[:, None], pose.point("chest")[:, None]
    shoulders, elbows, hands = pose.pair("shoulder"), pose.pair("elbow"), pose.pair("hand")

    base_elbow = np.linalg.norm(elbows - pelvis, axis=-1).mean()
    tried = _abducted(elbows[None], shoulders[None], ABDUCTION_GRID)
    distances = np.linalg.norm(tried - pelvis[None], axis=-1).mean(axis=(1, 2))
    abduction = _solve_on_grid(ABDUCTION_GRID, distances, c.c4 * base_elbow)

    elbows2, hands2, axes = _arms_after_turns(shoulders, elbows, hands, pose.elbow_axes, stats,
                                              c.c3_1, abduction, g3_carriage(c.c3_3))
    base_hand = np.linalg.norm(hands - chest, axis=-1).mean()
    flexed = _flexed_hands(hands2[None], elbows2[None], axes, pose.elbow_angles, FLEXION_GRID)
    distances = np.linalg.norm(flexed - chest[None], axis=-1).mean(axis=(1, 2))
    flexion = _solve_on_grid(FLEXION_GRID, distances, c.c3_2 * base_hand)
    return ArmAngles(abduction, flexion)


def _arms_after_turns(shoulders, elbows, hands, axes, stats, c3_1, abduction, carriage=0.0):
    """Elbows, hands and elbow axes (K, 2, 3) after g4's abduction and g3's swing about a
    centre turned ``carriage`` radians forward (c3.3)."""
    # elbows and hands as one (K, 2, 2, 3) array (elbows, hands; left, right): one call a turn
    joints = _abducted(np.stack([elbows, hands], axis=-3), shoulders[..., None, :, :], abduction)
    axes = rot.rotate_about_axis(axes, 0, abduction * _OUTWARD)
    swing = g3_swing(swing_angles(joints[..., 1, :, :], shoulders), stats.swing_centres, c3_1)
    swing = swing + carriage
    joints = turn_about_axis(joints, shoulders[..., None, :, :], 2, swing[..., None, :])
    return joints[..., 0, :, :], joints[..., 1, :, :], rot.rotate_about_axis(axes, 2, swing)



def g5_feet_offsets(c5: float, foot_separation: float, config: RuleConfig) -> np.ndarray:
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


def g6_neck(c6: float, config: RuleConfig) -> NeckEdit:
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


@functools.cache
def leg_length() -> float:
    """Hip to ankle with a straight knee, metres, of the humanoid3d."""
    skel = hum.skeleton()
    return skel.bone_length("left_knee") + skel.bone_length("left_ankle")


def edit_neck(pose: PoseArrays, headings: np.ndarray, neck: NeckEdit) -> PoseArrays:
    """g6 on solved poses: bow the head about each frame's sideways (heading z) axis through
    the neck joint, or bring it part of the way upright over the chest."""
    index = hum.SPHERICAL_INDEX["neck"]
    quats = np.array(pose.joint_quaternions)
    if neck.tilt != 0.0:
        chest = hum.SPHERICAL_INDEX["chest"]
        sideways = rot.rotate_about_axis(np.array([0.0, 0.0, 1.0]), 1, headings)
        tilt = rot.from_axis_angle(sideways, np.full(headings.shape, neck.tilt))
        chest_world = rot.multiply(pose.root_rotations, quats[:, chest])
        # neck' = chest^-1 * tilt * chest * neck: the tilt applied in the world.
        quats[:, index] = rot.multiply(rot.conjugate(chest_world),
                                       rot.multiply(tilt, rot.multiply(chest_world,
                                                                       quats[:, index])))
    elif neck.straighten > 0.0:
        identity = np.broadcast_to(rot.IDENTITY_Q, quats[:, index].shape)
        quats[:, index] = rot.slerp(quats[:, index], identity,
                                    np.full(headings.shape, neck.straighten))
    else:
        return pose
    return pose._replace(joint_quaternions=rot.normalize(quats))


# ------------------------------------------------------ the rules as steps
@functools.cache
def _on_chest(names: tuple[str, ...]) -> bool:
    """Whether every effector of a target group is on the chest link or beyond it (the
    head, the arms): what a chest turn and a pelvis raise carry."""
    parents = hum.skeleton().parents
    chest = hum.LINK_INDEX["chest"]

    def reaches_chest(link: int) -> bool:
        while link >= 0 and link != chest:
            link = parents[link]
        return link == chest

    return all(reaches_chest(hum.LINK_INDEX[EFFECTORS[name].link]) for name in names)


def _upper_body(step: RuleStep) -> list[str]:
    """The target groups on the chest (its centre, the head, the arms)."""
    return [group for group, names in step.groups.items() if _on_chest(names)]


def _raise_pelvis(step: RuleStep) -> dict[str, np.ndarray]:
    """g1: the pelvis, as high as planted feet (at their targets: g5 comes first) still
    reach the floor -- lower, if a wider stance needs it; it carries the upper body."""
    pose, config = step.pose, step.config
    pelvis = pose.point("pelvis")
    new_pelvis = g1_hip_height(pelvis, step.coefficients.c1, config)
    rise = new_pelvis[:, 1] - pelvis[:, 1]
    limit = max_pelvis_raise(pose.pair("hip"), step.targets["feet"], pose.pair("foot"),
                             leg_length(), config.max_leg_extension)
    # Negative when a widened stance (g5) puts a planted foot out of reach: the pelvis
    # then comes down as far as needed.
    limit = np.where(step.planted, limit, np.inf).min(axis=1)
    rise = np.minimum(rise, limit)
    new_pelvis[:, 1] = pelvis[:, 1] + rise
    lift = np.zeros((rise.shape[0], 1, 3))
    lift[:, 0, 1] = rise
    moved = {group: step.targets[group] + lift for group in _upper_body(step)}
    moved["pelvis"] = new_pelvis[:, None]
    return moved


def _turn_chest(step: RuleStep) -> dict[str, np.ndarray]:
    """g2: the chest turned about its joint; the turn carries the head and the arms."""
    pose = step.pose
    chest_joint = pose.point("chest_joint")
    turn = g2_chest_rotation(pose.point("chest"), chest_joint, pose.point("pelvis"),
                             step.coefficients.c2, step.config)
    groups = _upper_body(step)
    # every group's points in one (K, N, 3) array: one turn
    turned = rotate_about(turn, chest_joint, np.concatenate([step.targets[g] for g in groups], 1))
    ends = np.cumsum([step.targets[g].shape[1] for g in groups])
    return dict(zip(groups, np.split(turned, ends[:-1], axis=1)))


def _move_arms(step: RuleStep) -> dict[str, np.ndarray]:
    """g4 and g3: each arm turned as a rigid whole about its shoulder (g4 outwards or
    inwards, then g3's swing) and the forearm about the elbow hinge (g3's flexion), so
    hands and elbows keep their bone lengths and one pose meets all arm targets."""
    arms = step.calibration
    elbows, hands, axes = _arms_after_turns(step.pose.pair("shoulder"), step.targets["elbows"],
                                            step.targets["hands"], step.pose.elbow_axes,
                                            step.stats, step.coefficients.c3_1, arms.abduction,
                                            g3_carriage(step.coefficients.c3_3))
    hands = _flexed_hands(hands, elbows, axes, step.pose.elbow_angles, arms.flexion)
    return {"elbows": elbows, "hands": hands}


def _feet_apart(coefficients: RuleCoefficients, stats: BodyStats,
                config: RuleConfig) -> np.ndarray:
    """g5's (2, 3) sideways offsets of the feet, held in every frame."""
    return g5_feet_offsets(coefficients.c5, stats.foot_separation, config)


def _move_feet(step: RuleStep) -> dict[str, np.ndarray]:
    """g5 at the keyframes: the feet's targets moved by :func:`_feet_apart`."""
    return {"feet": step.targets["feet"] + _feet_apart(step.coefficients, step.stats,
                                                       step.config)[None]}


def _bow_neck(pose: PoseArrays, headings: np.ndarray, coefficients: RuleCoefficients,
              config: RuleConfig) -> PoseArrays:
    """g6 after the IK (:func:`edit_neck`)."""
    return edit_neck(pose, headings, g6_neck(coefficients.c6, config))


def _bounce(coefficients: RuleCoefficients, config: RuleConfig) -> float:
    """c7: the factor on the pelvis's rise and fall (:attr:`RuleSet.bounce_scale`)."""
    return max(1.0 + config.bounce_gain * (coefficients.c7 - 1.0), 0.0)


def _chest_twist(pose: PoseArrays) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """A copy of the pose's joint quaternions (K, J, 4), the chest's index, its rotation
    (K, 4; w >= 0) and the angle (K,) of its twist about its own long axis (the local up
    axis; radians in (-pi, pi]): chest = swing * twist(angle)."""
    index = hum.SPHERICAL_INDEX["chest"]
    quats = np.array(pose.joint_quaternions)
    chest = quats[:, index] * np.where(quats[:, index, 3:] < 0.0, -1.0, 1.0)
    return quats, index, chest, 2.0 * np.arctan2(chest[:, 1], chest[:, 3])


def twist_chest(pose: PoseArrays, factor: float) -> PoseArrays:
    """c8 on every frame: the chest's turn about its own long axis (the twist part, about the
    local up axis, of the chest joint's rotation) multiplied by ``factor``
    (>= 0; 1 leaves the pose as it is, 0 keeps the shoulders square with the hips).  The head
    and the arms turn with the chest; the legs are not touched."""
    if factor == 1.0:
        return pose
    quats, index, chest, angle = _chest_twist(pose)
    # chest = swing * twist(angle), the twist turning the chest about its own long axis before
    # the swing leans it (so a slumped chest turns about its spine and the head stays over it);
    # swing * twist(factor * angle) is the chest turned (factor - 1) * angle more about that axis.
    quats[:, index] = rot.normalize(
        rot.multiply(chest, rot.from_axis_angle(rot.UP, (factor - 1.0) * angle)))
    return pose._replace(joint_quaternions=quats)


def _twist(pose: PoseArrays, coefficients: RuleCoefficients, config: RuleConfig,
           intensity: float) -> PoseArrays:
    """c8 on every frame (:func:`twist_chest`), its factor moved from 1 by ``intensity``."""
    factor = max(1.0 + config.twist_gain * (coefficients.c8 - 1.0), 0.0)
    return twist_chest(pose, 1.0 + (factor - 1.0) * intensity)


def sway_chest(pose: PoseArrays, factor: float) -> PoseArrays:
    """c9 on every frame: the chest's sideways bend (the roll, about its own forward axis, of
    the chest joint's rotation once its twist about the long axis is taken off) multiplied by
    ``factor`` (>= 0; 1 leaves the pose as it is, 0 holds the chest upright over the pelvis
    sideways).  Its forward lean and its twist are kept; the head and arms go with it."""
    if factor == 1.0:
        return pose
    quats, index, chest, angle = _chest_twist(pose)
    # chest = swing * twist: the twist about the local up axis, the swing about an axis
    # across it (its exponential map has no up part); the swing's forward part is the roll.
    twist = rot.from_axis_angle(rot.UP, angle)
    swing = rot.to_exp_map(rot.multiply(chest, rot.conjugate(twist)))
    swing[:, 0] *= factor
    quats[:, index] = rot.normalize(rot.multiply(rot.from_exp_map(swing), twist))
    return pose._replace(joint_quaternions=quats)


def _sway(pose: PoseArrays, coefficients: RuleCoefficients, config: RuleConfig,
          intensity: float) -> PoseArrays:
    """c9 on every frame (:func:`sway_chest`), its factor moved from 1 by ``intensity``."""
    factor = max(1.0 + config.sway_gain * (coefficients.c9 - 1.0), 0.0)
    return sway_chest(pose, 1.0 + (factor - 1.0) * intensity)


# ----------------------------------------------------------------- the table
# Feature subsets: Table 5.4's, whose f-numbers follow Table 4.1 (Table 4.2 of the thesis
# numbers the same features from 0, one lower), plus the hand speeds and accelerations
# for c3.1: scaling the hands' forward and sideways offsets scales the arm swing, and with
# it the hands' speed and acceleration relative to the body.
RULES = RuleSet((
    Rule("pelvis", "g1", (
        Coefficient("c1", ("average_chest_pelvis_distance", "average_total_body_volume",
                           "average_lower_body_volume", "triangle_area_between_feet_and_root"),
                    "g1, hip height (Table 5.4: f9, f11, f12, f15)."),),
         gains=(Gain("hip_height_gain", 0.08,
                     "g1: metres the pelvis rises per unit of (c1 - 1) (Table 5.4: 0.08)."),),
         targets={"pelvis": ("pelvis",)}, move=_raise_pelvis),
    Rule("chest", "g2", (
        Coefficient("c2", ("average_chest_pelvis_distance", "average_total_body_volume",
                           "average_upper_body_volume"),
                    "g2, chest: above 1 straighter and higher, below 1 slumped forward "
                    "(f9, f11, f13)."),),
         gains=(Gain("chest_straighten_gain", 2.0,
                     "g2, c2 > 1: fraction of the way to a straight back per unit of (c2 - 1) "
                     "(Table 5.4 moves the chest centre 0.025 m back and up per unit instead; "
                     "see g2_chest_rotation)."),
                Gain("chest_slump_gain", 0.1, "g2, c2 < 1: metres the chest centre moves "
                     "forward and down per unit (Table 5.4: 0.1).")),
         targets={"chest": ("chest",)}, move=_turn_chest),
    Rule("arms", "g3, g4", (
        Coefficient("c3.1", ("max_hand_distance", "average_l_hand_hip_distance",
                             "average_r_hand_hip_distance", "average_total_body_volume",
                             "average_upper_body_volume", "triangle_area_between_hands_and_neck",
                             "l_hand_speed", "r_hand_speed", "l_hand_acceleration_magnitude",
                             "r_hand_acceleration_magnitude"),
                    "g3, hands' forward and sideways distance from the pelvis (arm swing, "
                    "arms out; f1, f2, f3, f11, f13, f14 and the hands' speeds and "
                    "accelerations)."),
        Coefficient("c3.2", ("max_hand_distance", "average_l_hand_chest_distance",
                             "average_r_hand_chest_distance", "average_total_body_volume",
                             "average_upper_body_volume", "triangle_area_between_hands_and_neck"),
                    "g3, hands' distance from the chest (below 1 raises them towards it; "
                    "f1, f5, f6, f11, f13, f14)."),
        Coefficient("c3.3", ("max_hand_distance", "average_l_hand_hip_distance",
                             "average_r_hand_hip_distance", "triangle_area_between_hands_and_neck"),
                    "g3, where the arms swing: above 1 the hands carried further in front of "
                    "the body, below 1 behind it (ours; f1, f2, f3, f14, the gait set's "
                    "hands forward)."),
        Coefficient("c4", ("average_l_elbow_hip_distance", "average_r_elbow_hip_distance",
                           "average_total_body_volume", "average_upper_body_volume"),
                    "g4, elbows' distance from the pelvis (f7, f8, f11, f13).")),
         targets={"elbows": ("left_elbow", "right_elbow"), "hands": ("left_hand", "right_hand")},
         move=_move_arms, calibrate=calibrate_arms, neutral=ArmAngles(0.0, 0.0)),
    Rule("feet", "g5", (
        Coefficient("c5", ("max_stride_length", "average_total_body_volume",
                           "average_lower_body_volume", "triangle_area_between_feet_and_root"),
                    "g5, sideways distance between the feet (f4, f11, f12, f15)."),),
         gains=(Gain("feet_gain", 0.2, "g5: metres each foot moves sideways, away from the "
                     "other, per unit (Table 5.4: 0.2)."),
                Gain("min_foot_separation", 0.06, "g5: the feet's mean sideways distance "
                     "(ankle to ankle) never drops below this, metres, so that narrowing the "
                     "gait never crosses the feet.")),
         targets={"feet": ("left_foot", "right_foot")}, move=_move_feet, feet=_feet_apart),
    Rule("neck", "g6", (
        Coefficient("c6", ("average_neck_chest_distance", "average_total_body_volume",
                           "average_upper_body_volume"),
                    "g6, neck tilt: below 1 the head bows forward, above 1 it comes upright "
                    "(f10, f11, f13)."),),
         gains=(Gain("neck_tilt_gain", 1.5, "g6, c6 < 1: radians the head bows forward per "
                     "unit of (1 - c6) (Table 5.4: 1.5)."),
                Gain("neck_straighten_gain", 2.0, "g6, c6 > 1: fraction of the way to an "
                     "upright head per unit of (c6 - 1).")),
         after_ik=_bow_neck),
    Rule("bounce", "(ours)", (
        Coefficient("c7", ("neck_speed", "neck_acceleration_magnitude",
                           "average_lower_body_volume", "triangle_area_between_feet_and_root"),
                    "the pelvis's rise and fall over each step about its gait-cycle mean: "
                    "above 1 a springier gait, below 1 a flatter one (not in the thesis; the "
                    "neck's speed and acceleration carry it among the 25, the gait set's "
                    "bounce directly)."),),
         gains=(Gain("bounce_gain", 1.0, "the pelvis's rise and fall is scaled by "
                     "1 + gain (c7 - 1); planted feet still reach the floor (the pelvis rises "
                     "no further than they allow)."),),
         bounce=_bounce),
    Rule("twist", "(ours)", (
        Coefficient("c8", ("max_hand_distance", "average_upper_body_volume"),
                    "the chest's turn about its own long axis (the shoulders' "
                    "counter-rotation against the hips over each stride): above 1 more, below 1 "
                    "less, the shoulders squarer (not in the thesis; among the 25 the hands' "
                    "spread and the upper body's box carry it, the gait set's shoulder width "
                    "directly)."),),
         gains=(Gain("twist_gain", 2.0, "the chest's turn about its own long axis is "
                     "multiplied by 1 + gain (c8 - 1), at least 0, in every frame."),),
         every_frame=_twist),
    Rule("sway", "(ours)", (
        Coefficient("c9", ("neck_speed", "neck_acceleration_magnitude"),
                    "the chest's sideways bend over the pelvis (the trunk's sway from side to "
                    "side over each stride): above 1 more, below 1 less (not in the thesis; "
                    "among the 25 the neck's speed and acceleration carry it, the gait set's "
                    "trunk sway directly)."),),
         gains=(Gain("sway_gain", 1.0, "the chest's sideways bend is multiplied by "
                     "1 + gain (c9 - 1), at least 0, in every frame."),),
         every_frame=_sway),
), shared_gains=(
    Gain("max_leg_extension", 0.995, "g1 and the foot lock: the pelvis rises only as far as "
         "every planted foot's hip stays within this fraction of the leg length from the foot "
         "(as eemc.synthesis.ik.IKConfig).", at_most=1.0),
), module=__name__)
"""The rules, from the body's root outwards (applied last row first, each carried by those
above it: :mod:`eemc.synthesis.rule_set`).  Adding a rule is adding a row here."""

RuleCoefficients = RULES.Coefficients
"""One coefficient per rule (dimensionless; 1.0 = leave the joint as it is): c1, c2, c3_1,
c3_2, c3_3 (the arm carriage, ours), c4, c5, c6, c7 (the bounce, ours), c8 (the chest's
twist, ours) and c9 (the chest's sway, ours)."""
RuleConfig = RULES.Config
"""How far each rule moves its joint per unit of (c - 1), and the limits it respects."""
COEFFICIENT_NAMES: tuple[str, ...] = RULES.coefficient_names
"""Thesis names of the rule coefficients, in rule order."""
RULE_FEATURES: dict[str, tuple[str, ...]] = RULES.features
"""Coefficient -> the LMA features (names) its Eq. 4.1 objective is summed over."""

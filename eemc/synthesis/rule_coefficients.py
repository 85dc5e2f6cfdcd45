"""What the six rules g1-g6 take (thesis §4.3.2, Tables 4.2 and 5.4): one coefficient per
rule (:class:`RuleCoefficients`, fitted by :mod:`eemc.synthesis.coefficients`), the
LMA features each is fitted on (:data:`RULE_FEATURES`), and the gains and limits that
turn a coefficient into a move (:class:`RuleConfig`).  The rules are
:mod:`eemc.synthesis.rules`.

``c1`` ... ``c6``: the thesis's coefficient names; ``c3.1`` and ``c3.2`` are the hands'
two coefficients.  In Python they are the fields of :class:`RuleCoefficients`
(``c3_1``, ``c3_2``).

Feature subsets
---------------
:data:`RULE_FEATURES` names, for each coefficient, the LMA features (by their
:data:`eemc.lma.FEATURE_NAMES`) that Eq. 4.1 fits it on.  They are Table 5.4's
subsets, whose f-numbers follow Table 4.1 (Table 4.2 of the thesis numbers the
same features from 0, one lower), plus the hand speeds and accelerations for
``c3.1``: scaling the hands' forward and sideways offsets scales the arm swing,
and with it the hands' speed and acceleration relative to the body.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


COEFFICIENT_NAMES: tuple[str, ...] = ("c1", "c2", "c3.1", "c3.2", "c4", "c5", "c6")
"""Thesis names of the rule coefficients, in rule order."""

RULE_FEATURES: dict[str, tuple[str, ...]] = {
    # g1, hip height: Table 5.4 c1 = f9, f11, f12, f15.
    "c1": ("average_chest_pelvis_distance", "average_total_body_volume",
           "average_lower_body_volume", "triangle_area_between_feet_and_root"),
    # g2, chest: c2 = f9, f11, f13.
    "c2": ("average_chest_pelvis_distance", "average_total_body_volume",
           "average_upper_body_volume"),
    # g3, hands away from / towards the body: c3.1 = f1, f2, f3, f11, f13, f14,
    # plus the hand speeds and accelerations the arm-swing amplitude changes.
    "c3.1": ("max_hand_distance", "average_l_hand_hip_distance", "average_r_hand_hip_distance",
             "average_total_body_volume", "average_upper_body_volume",
             "triangle_area_between_hands_and_neck", "l_hand_speed", "r_hand_speed",
             "l_hand_acceleration_magnitude", "r_hand_acceleration_magnitude"),
    # g3, hands raised towards / lowered from the chest: c3.2 = f1, f5, f6, f11, f13, f14.
    "c3.2": ("max_hand_distance", "average_l_hand_chest_distance",
             "average_r_hand_chest_distance", "average_total_body_volume",
             "average_upper_body_volume", "triangle_area_between_hands_and_neck"),
    # g4, elbows: c4 = f7, f8, f11, f13.
    "c4": ("average_l_elbow_hip_distance", "average_r_elbow_hip_distance",
           "average_total_body_volume", "average_upper_body_volume"),
    # g5, feet: c5 = f4, f11, f12, f15.
    "c5": ("max_stride_length", "average_total_body_volume", "average_lower_body_volume",
           "triangle_area_between_feet_and_root"),
    # g6, neck tilt: c6 = f10, f11, f13.
    "c6": ("average_neck_chest_distance", "average_total_body_volume",
           "average_upper_body_volume"),
}
"""Coefficient -> the LMA features (names) its Eq. 4.1 objective is summed over."""


@dataclass(frozen=True)
class RuleCoefficients:
    """One coefficient per rule (dimensionless; 1.0 = leave the joint as it is)."""

    c1: float = 1.0
    """g1, hip height."""
    c2: float = 1.0
    """g2, chest: above 1 straighter and higher, below 1 slumped forward."""
    c3_1: float = 1.0
    """g3, hands' forward and sideways distance from the pelvis (arm swing, arms out)."""
    c3_2: float = 1.0
    """g3, hands' distance from the chest (below 1 raises them towards it)."""
    c4: float = 1.0
    """g4, elbows' distance from the pelvis."""
    c5: float = 1.0
    """g5, sideways distance between the feet."""
    c6: float = 1.0
    """g6, neck tilt: below 1 the head bows forward, above 1 it comes upright."""

    def __post_init__(self) -> None:
        for value in self.as_array():
            if not math.isfinite(value):
                raise ValueError(f"rule coefficients must be finite, not {self}")

    def as_array(self) -> np.ndarray:
        """(7,) in :data:`COEFFICIENT_NAMES` order."""
        return np.array([getattr(self, f.name) for f in dataclasses.fields(self)], dtype=float)

    @classmethod
    def from_array(cls, values) -> "RuleCoefficients":
        values = np.asarray(values, dtype=float).reshape(-1)
        if values.shape != (len(COEFFICIENT_NAMES),):
            raise ValueError(f"expected {len(COEFFICIENT_NAMES)} coefficients, got {values.shape}")
        return cls(*(float(v) for v in values))

    def to_dict(self) -> dict[str, float]:
        """{thesis name: value}, e.g. {"c1": 0.93, ..., "c3.1": 1.1, ...}."""
        return dict(zip(COEFFICIENT_NAMES, (float(v) for v in self.as_array())))

    @classmethod
    def from_dict(cls, data) -> "RuleCoefficients":
        unknown = set(data) - set(COEFFICIENT_NAMES)
        if unknown:
            raise ValueError(f"unknown coefficients {sorted(unknown)}")
        return cls.from_array([float(data.get(name, 1.0)) for name in COEFFICIENT_NAMES])

    def lerp(self, other: "RuleCoefficients", fraction: float) -> "RuleCoefficients":
        """The coefficients ``fraction`` (0..1) of the way from ``self`` to ``other``."""
        return RuleCoefficients.from_array(
            self.as_array() + (other.as_array() - self.as_array()) * float(fraction))


# --------------------------------------------------------------- rule gains
@dataclass(frozen=True)
class RuleConfig:
    """How far each rule moves its joint per unit of (c - 1), and the limits it respects."""

    hip_height_gain: float = 0.08
    """g1: metres the pelvis rises per unit of (c1 - 1) (Table 5.4: 0.08)."""
    chest_straighten_gain: float = 2.0
    """g2, c2 > 1: fraction of the way to a straight back per unit of (c2 - 1) (Table 5.4
    moves the chest centre 0.025 m back and up per unit instead; see :func:`g2_chest_rotation`)."""
    chest_slump_gain: float = 0.1
    """g2, c2 < 1: metres the chest centre moves forward and down per unit (Table 5.4: 0.1)."""
    feet_gain: float = 0.2
    """g5: metres each foot moves sideways, away from the other, per unit (Table 5.4: 0.2)."""
    min_foot_separation: float = 0.06
    """g5: the feet's mean sideways distance (ankle to ankle) never drops below this,
    metres, so that narrowing the gait never crosses the feet."""
    neck_tilt_gain: float = 1.5
    """g6, c6 < 1: radians the head bows forward per unit of (1 - c6) (Table 5.4: 1.5)."""
    neck_straighten_gain: float = 2.0
    """g6, c6 > 1: fraction of the way to an upright head per unit of (c6 - 1)."""
    max_leg_extension: float = 0.995
    """g1: the pelvis rises only as far as every planted foot's hip stays within this
    fraction of the leg length from the foot (as :class:`eemc.synthesis.ik.IKConfig`)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"RuleConfig.{f.name} must be a finite number >= 0, not {value}")
        if not 0.0 < self.max_leg_extension <= 1.0:
            raise ValueError("RuleConfig.max_leg_extension must be in (0, 1]")

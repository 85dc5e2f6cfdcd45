"""What a rule of motion synthesis is, and what a table of rules gives the rest of
synthesis (thesis §4.3.2, §5.5, Tables 4.2 and 5.4).

A :class:`Rule` is one row of a table (the shipped one is
:data:`eemc.synthesis.rules.RULES`): its coefficients, each with the LMA features
Eq. 4.1 fits it on (:class:`Coefficient`), the gains and limits that turn a coefficient
into a move (:class:`Gain`), the IK targets it adds, and the functions that apply it.
A :class:`RuleSet` derives from its rows all that the rest of synthesis reads, so that
a rule is added by adding its row and nothing else:

- the coefficient names in order (:attr:`RuleSet.coefficient_names`), the features of
  each (:attr:`RuleSet.features`) and their indices (:attr:`RuleSet.feature_subsets`,
  what :mod:`eemc.synthesis.coefficients` fits);
- the coefficients' frozen dataclass (:attr:`RuleSet.Coefficients`, one field per
  coefficient, 1.0 = no change) and the gains' (:attr:`RuleSet.Config`, one field per
  gain, saved in ``SynthesisConfig.rules``); each knows its rule set (``.rule_set``);
- the IK targets (:attr:`RuleSet.target_groups`) and the edit of K poses
  (:meth:`RuleSet.apply`), with what comes around it: clip-wide calibrations, the feet's
  sideways offsets that the foot lock holds in every frame, the pelvis's bounce it scales
  in every frame (:meth:`RuleSet.bounce_scale`), and edits of the solved pose.

How the rows combine
--------------------
The table lists the rules from the body's root outwards (g1 the pelvis, g2 the chest,
then the limbs): a rule's edit is carried by the rules above it in the table (a raised
pelvis carries the turned chest, the turned chest the swung arms).  So :meth:`RuleSet.apply`
runs them from the last row to the first: each rule reads the targets as the rules below
it left them and returns the groups it changes.  Targets come in *groups* of IK effectors
moved together as one (K, n, 3) array (the two hands, ...): a group is declared by one
rule (the one that owns those points) and starts at the baseline's points.  Edits of the
solved pose (:attr:`Rule.after_ik`) run in the same order after the IK.

Glossary: K poses (keyframes), heading frames as in :mod:`eemc.synthesis.rule_pose`;
``c1`` ... ``c6`` the thesis's coefficient names (``c3.1`` is the field ``c3_1``).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np

from eemc.lma import FEATURE_INDEX
from eemc.synthesis.ik import EFFECTORS
from eemc.synthesis.rule_pose import POINT, BodyStats, RulePose, from_heading_frame


# --------------------------------------------------------------- one row
class Coefficient(NamedTuple):
    """One rule coefficient (dimensionless; 1.0 leaves the pose as it is)."""

    name: str
    """The thesis's name ("c3.1"); its dataclass field is :attr:`field` ("c3_1")."""
    features: tuple[str, ...]
    """The LMA features (:data:`eemc.lma.FEATURE_NAMES`) Eq. 4.1 fits it on."""
    doc: str
    """What a coefficient above or below 1 does."""

    @property
    def field(self) -> str:
        return self.name.replace(".", "_")


class Gain(NamedTuple):
    """How far a rule moves per unit of (c - 1), or a limit it respects: a field of the
    rule set's :attr:`RuleSet.Config`, a finite number >= 0."""

    name: str
    default: float
    doc: str
    at_most: float | None = None
    """If given, the value must also be in (0, at_most]."""


class RuleStep(NamedTuple):
    """What a rule's :attr:`Rule.move` reads: K baseline poses and the targets so far."""

    pose: RulePose
    """The K baseline poses, heading frames (:meth:`RulePose.point`, :meth:`RulePose.pair`)."""
    coefficients: Any
    """The rule set's :attr:`RuleSet.Coefficients`."""
    config: Any
    """The rule set's :attr:`RuleSet.Config`."""
    stats: BodyStats
    planted: np.ndarray
    """(K, 2) bool, left and right foot on the floor in the baseline."""
    calibration: Any
    """This rule's clip-wide values (:attr:`Rule.calibrate`), or None."""
    targets: Mapping[str, np.ndarray]
    """{group: (K, n, 3) heading-frame targets} as the rules applied before left them."""
    groups: Mapping[str, tuple[str, ...]]
    """{group: its n effector names (:data:`eemc.synthesis.ik.EFFECTORS`)}."""


@dataclass(frozen=True, eq=False)
class Rule:
    """One rule: a row of a rule table (module docs)."""

    name: str
    """Short name ("pelvis"): the key of its calibration."""
    thesis: str
    """Where the thesis has it ("g1"; "g3, g4" where one row holds two)."""
    coefficients: tuple[Coefficient, ...]
    gains: tuple[Gain, ...] = ()
    targets: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """The target groups it adds: {group: effector names}, each name an IK effector
    (:data:`eemc.synthesis.ik.EFFECTORS`) and a rule point
    (:data:`eemc.synthesis.rule_pose.RULE_POINTS`)."""
    move: Callable[[RuleStep], Mapping[str, np.ndarray]] | None = None
    """The edit of K poses before the IK: {group: new (K, n, 3) targets} for the groups it
    changes (of any rule)."""
    calibrate: Callable[[RulePose, Any, BodyStats], tuple] | None = None
    """Clip-wide values sized on the K poses of a whole clip for some coefficients:
    ``calibrate(pose, coefficients, stats)``, a NamedTuple of floats (cross-fades
    interpolate it field by field); the per-frame synthesizer sizes it on its recorded
    clip's keyframes.  Given to :attr:`move` as :attr:`RuleStep.calibration`."""
    neutral: tuple | None = None
    """The calibration that changes nothing (where a cross-fade from no edit starts)."""
    feet: Callable[[Any, BodyStats, Any], np.ndarray] | None = None
    """``feet(coefficients, stats, config)``: (2, 3) heading-frame offsets of the left and
    right foot, metres, held in every frame by the foot lock (a planted foot moves only
    while it is lifted); :attr:`move` puts the keyframes' foot targets there itself."""
    after_ik: Callable[[Any, np.ndarray, Any, Any], Any] | None = None
    """``after_ik(pose, headings, coefficients, config)``: an edit of the solved poses
    (a :class:`~eemc.synthesis.pose_offsets.PoseArrays` and their (K,) heading angles)."""
    bounce: Callable[[Any, Any], float] | None = None
    """``bounce(coefficients, config)``: the factor (>= 0, 1 = unchanged) on the pelvis's
    rise and fall about its gait-cycle mean, applied to every frame by the foot lock
    (:func:`eemc.synthesis.baseline.finish_feet`): an oscillation at the step rate, which
    keyframes a few frames apart cannot carry."""
    every_frame: Callable[[Any, Any, Any, float], Any] | None = None
    """``every_frame(pose, coefficients, config, intensity)``: an edit of every frame of the
    finished pose (a :class:`~eemc.synthesis.pose_offsets.PoseArrays`, after the keyframes'
    offsets and before the foot lock), scaled by ``intensity`` (0..1) itself: what changes
    within a gait cycle faster than keyframes a few frames apart follow."""


class RuleTargets(NamedTuple):
    """What the rules ask for, for K poses, in their heading frames."""

    groups: dict[str, np.ndarray]
    """{group: (K, n, 3) metres}, in the rule set's :attr:`RuleSet.target_groups` order."""
    names: Mapping[str, tuple[str, ...]]
    """{group: its effector names}."""
    calibration: dict[str, tuple]
    """{rule name: the clip-wide values used}."""

    def point(self, name: str) -> np.ndarray:
        """(K, 3) the target of the effector ``name``."""
        for group, names in self.names.items():
            if name in names:
                return self.groups[group][:, names.index(name)]
        raise KeyError(f"no rule targets {name!r}")

    def ik_targets(self, origins: np.ndarray, headings: np.ndarray) -> dict[str, np.ndarray]:
        """IK targets {effector: (K, 3) world metres}, for heading frames at ``origins``
        (K, 3) with ``headings`` (K,) radians."""
        local = np.concatenate(list(self.groups.values()), axis=1)
        world = from_heading_frame(local, origins, headings)
        names = [name for group in self.groups for name in self.names[group]]
        return dict(zip(names, np.moveaxis(world, 1, 0)))


# ----------------------------------------------------- derived dataclasses
class RuleCoefficientsBase:
    """What every rule set's :attr:`RuleSet.Coefficients` can do (its fields are the
    coefficients, in the table's order)."""

    rule_set: ClassVar["RuleSet"]

    def __post_init__(self) -> None:
        for value in self.as_array():
            if not math.isfinite(value):
                raise ValueError(f"rule coefficients must be finite, not {self}")

    def as_array(self) -> np.ndarray:
        """(C,) in :attr:`RuleSet.coefficient_names` order."""
        return np.array([getattr(self, f.name) for f in dataclasses.fields(self)], dtype=float)

    @classmethod
    def from_array(cls, values):
        values = np.asarray(values, dtype=float).reshape(-1)
        count = len(cls.rule_set.coefficient_names)
        if values.shape != (count,):
            raise ValueError(f"expected {count} coefficients, got {values.shape}")
        return cls(*(float(v) for v in values))

    def to_dict(self) -> dict[str, float]:
        """{thesis name: value}, e.g. {"c1": 0.93, ..., "c3.1": 1.1, ...}."""
        return dict(zip(self.rule_set.coefficient_names, (float(v) for v in self.as_array())))

    @classmethod
    def from_dict(cls, data):
        names = cls.rule_set.coefficient_names
        unknown = set(data) - set(names)
        if unknown:
            raise ValueError(f"unknown coefficients {sorted(unknown)}")
        return cls.from_array([float(data.get(name, 1.0)) for name in names])

    def lerp(self, other, fraction: float):
        """The coefficients ``fraction`` (0..1) of the way from ``self`` to ``other``."""
        return type(self).from_array(
            self.as_array() + (other.as_array() - self.as_array()) * float(fraction))


class RuleConfigBase:
    """What every rule set's :attr:`RuleSet.Config` checks (its fields are the gains)."""

    rule_set: ClassVar["RuleSet"]

    def __post_init__(self) -> None:
        kind = type(self).__name__
        gains = self.rule_set.gains
        for gain in gains:
            value = getattr(self, gain.name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{kind}.{gain.name} must be a finite number >= 0, not {value}")
        for gain in gains:
            if gain.at_most is not None and not 0.0 < getattr(self, gain.name) <= gain.at_most:
                raise ValueError(f"{kind}.{gain.name} must be in (0, {gain.at_most:g}]")


def _derived_dataclass(name: str, base: type, fields: list[tuple[str, float, str]],
                       rule_set: "RuleSet", module: str, summary: str) -> type:
    """A frozen dataclass ``name`` with float ``fields`` (name, default, doc), in ``module``."""
    lines = [summary, ""] + [f"- ``{field_name}`` (default {default!r}): {doc}"
                             for field_name, default, doc in fields]
    cls = dataclasses.make_dataclass(
        name, [(field_name, float, dataclasses.field(default=default, metadata={"doc": doc}))
               for field_name, default, doc in fields],
        bases=(base,), frozen=True, namespace={"rule_set": rule_set, "__doc__": "\n".join(lines)})
    cls.__module__ = module
    return cls


# --------------------------------------------------------------- the table
class RuleSet:
    """A table of rules and everything derived from it (module docs).

    ``shared_gains`` are limits that belong to no one rule (they come after the rules'
    own gains in :attr:`Config`); ``names`` the class names of :attr:`Coefficients` and
    :attr:`Config`, made in ``module``.
    """

    def __init__(self, rules: tuple[Rule, ...], shared_gains: tuple[Gain, ...] = (),
                 module: str = __name__,
                 names: tuple[str, str] = ("RuleCoefficients", "RuleConfig")):
        self.rules: tuple[Rule, ...] = tuple(rules)
        coefficients = [c for rule in self.rules for c in rule.coefficients]
        self.shared_gains: tuple[Gain, ...] = tuple(shared_gains)
        self.gains: tuple[Gain, ...] = tuple(g for rule in self.rules for g in rule.gains)
        """Every gain: the rules' own in the table's order, then the shared ones."""
        self.gains += self.shared_gains
        self.coefficient_names: tuple[str, ...] = tuple(c.name for c in coefficients)
        """Thesis names of the coefficients, in the table's order."""
        self.features: dict[str, tuple[str, ...]] = {c.name: c.features for c in coefficients}
        """Coefficient -> the LMA features (names) its Eq. 4.1 objective is summed over."""
        self.target_groups: dict[str, tuple[str, ...]] = {
            group: tuple(names) for rule in self.rules for group, names in rule.targets.items()}
        """{group: effector names}: every IK target the rules set, in the table's order."""
        self._check(coefficients)
        self.feature_subsets: tuple[np.ndarray, ...] = tuple(
            np.array([FEATURE_INDEX[name] for name in c.features]) for c in coefficients)
        """Per coefficient, the indices of its features in the 25."""
        self.Coefficients = _derived_dataclass(
            names[0], RuleCoefficientsBase, [(c.field, 1.0, c.doc) for c in coefficients], self,
            module, "One coefficient per rule (dimensionless; 1.0 = leave the joint as it is).")
        self.Config = _derived_dataclass(
            names[1], RuleConfigBase, [(g.name, g.default, g.doc) for g in self.gains], self,
            module, "How far each rule moves its joint per unit of (c - 1), and the limits "
                    "it respects.")

    def _check(self, coefficients: list[Coefficient]) -> None:
        for kind, values in (("rule", [r.name for r in self.rules]),
                             ("coefficient", [c.field for c in coefficients]),
                             ("gain", [g.name for g in self.gains]),
                             ("target group", [g for r in self.rules for g in r.targets])):
            repeated = sorted({value for value in values if values.count(value) > 1})
            if repeated:
                raise ValueError(f"{kind} names given twice: {', '.join(repeated)}")
        for c in coefficients:
            unknown = [name for name in c.features if name not in FEATURE_INDEX]
            if unknown or not c.features:
                raise ValueError(f"coefficient {c.name} needs LMA features; unknown: {unknown}")
        for group, names in self.target_groups.items():
            unknown = [name for name in names if name not in EFFECTORS or name not in POINT]
            if unknown or not names:
                raise ValueError(f"target group {group!r}: {unknown} are not IK effectors "
                                 "and rule points")

    # ------------------------------------------------------------ calibration
    def calibrate(self, pose: RulePose, coefficients, stats: BodyStats) -> dict[str, tuple]:
        """{rule name: its clip-wide values for ``coefficients``} sized on ``pose``."""
        return {rule.name: rule.calibrate(pose, coefficients, stats)
                for rule in self.rules if rule.calibrate is not None}

    def neutral_calibration(self) -> dict[str, tuple]:
        """{rule name: the calibration that changes nothing}."""
        return {rule.name: rule.neutral for rule in self.rules if rule.calibrate is not None}

    # ---------------------------------------------------------------- the edit
    def apply(self, pose: RulePose, coefficients, planted: np.ndarray, stats: BodyStats,
              config=None, calibration: Mapping[str, tuple] | None = None) -> RuleTargets:
        """Run every rule on K poses (last row first) and return the targets they ask for.

        Args:
            pose: the K baseline poses, heading frames.
            coefficients: the fitted :attr:`Coefficients`.
            planted: (K, 2) bool, left and right foot on the floor in the baseline.
            stats: per-clip numbers of the baseline (:func:`rule_pose.body_stats`).
            config: a :attr:`Config`; its defaults when None.
            calibration: the clip-wide values; by default :meth:`calibrate` on these poses
                (per-frame synthesis passes the ones sized on its recorded clip).
        """
        if type(coefficients) is not self.Coefficients:
            raise TypeError(f"coefficients of another rule set: {coefficients!r}")
        config = self.Config() if config is None else config
        if calibration is None:
            calibration = self.calibrate(pose, coefficients, stats)
        targets = {group: pose.points[:, [POINT[name] for name in names]]
                   for group, names in self.target_groups.items()}
        for rule in reversed(self.rules):
            if rule.move is None:
                continue
            step = RuleStep(pose, coefficients, config, stats, planted,
                            calibration.get(rule.name), dict(targets), self.target_groups)
            for group, value in rule.move(step).items():
                if group not in targets or np.shape(value) != targets[group].shape:
                    raise ValueError(f"rule {rule.name} returned {group!r} with shape "
                                     f"{np.shape(value)}; expected one of its set's groups "
                                     "with the shape it has")
                targets[group] = value
        return RuleTargets(targets, self.target_groups, dict(calibration))

    def after_ik(self, pose, headings: np.ndarray, coefficients, config):
        """The solved poses (a :class:`~eemc.synthesis.pose_offsets.PoseArrays`) with the
        rules' edits after the IK (last row first)."""
        for rule in reversed(self.rules):
            if rule.after_ik is not None:
                pose = rule.after_ik(pose, headings, coefficients, config)
        return pose

    def bounce_scale(self, coefficients, config, intensity: float = 1.0) -> float:
        """The factor on the pelvis's rise and fall about its cycle mean (the product of the
        rules' :attr:`Rule.bounce`, 1 when none), moved from 1 by ``intensity``."""
        scale = 1.0
        for rule in self.rules:
            if rule.bounce is not None:
                scale *= max(float(rule.bounce(coefficients, config)), 0.0)
        return 1.0 + (scale - 1.0) * float(intensity)

    def every_frame(self, pose, coefficients, config, intensity: float = 1.0):
        """``pose`` (a :class:`~eemc.synthesis.pose_offsets.PoseArrays` of every frame) with
        the rules' :attr:`Rule.every_frame` edits at ``intensity`` (last row first)."""
        for rule in reversed(self.rules):
            if rule.every_frame is not None:
                pose = rule.every_frame(pose, coefficients, config, float(intensity))
        return pose

    def foot_offsets(self, coefficients, stats: BodyStats, config) -> np.ndarray:
        """(2, 3) heading-frame sideways offsets of the left and right foot, metres, that
        the rules ask for in every frame (the sum of their :attr:`Rule.feet`)."""
        offsets = None
        for rule in reversed(self.rules):
            if rule.feet is not None:
                offset = rule.feet(coefficients, stats, config)
                offsets = offset if offsets is None else offsets + offset
        return np.zeros((2, 3)) if offsets is None else offsets

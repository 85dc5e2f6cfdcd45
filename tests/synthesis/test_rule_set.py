"""The rule table (eemc.synthesis.rules.RULES, eemc.synthesis.rule_set): everything a rule
needs comes from its row.  A rule written here, in the test alone, goes through the
coefficient fit, the edit of K poses, the IK targets, the saved settings and the whole
synthesizer with nothing else changed.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from eemc.lma import FEATURE_INDEX, LMAConfig, NUM_FEATURES, extract_lma_features
from eemc.motion import load_motion
from eemc.synthesis import coefficients as coef
from eemc.synthesis.baseline import analyse_baseline
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.ik import IKSolver
from eemc.synthesis.pace import PaceConfig
from eemc import rotations as rot
from eemc.synthesis.rule_pose import (POINT, RulePose, partial_rotation_between,
                                      rotation_between, rule_points, to_heading_frame)
from eemc.synthesis.rule_set import Coefficient, Gain, Rule, RuleSet, RuleStep
from eemc.synthesis.rules import RULES, RuleCoefficients, RuleConfig
from eemc.synthesis.response import ResponseConfig
from eemc.synthesis.synthesizer import Synthesizer

WALK = (Path(__file__).resolve().parents[1] / "fixtures" / "bandai" / "converted"
        / "dataset-1_walk_normal_001.json")
HAND_SPEEDS = ("l_hand_speed", "r_hand_speed")


# ------------------------------------------------------------ a rule of the test's own
def _reach(step: RuleStep) -> dict[str, np.ndarray]:
    """The dummy rule: both wrists (c10 - 1) * gain metres further forward (heading +x)."""
    forward = (step.coefficients.c10 - 1.0) * step.config.reach_gain
    return {"hands": step.targets["hands"] + np.array([forward, 0.0, 0.0])}


REACH = Rule("reach", "test", (Coefficient("c10", HAND_SPEEDS, "wrists forward"),),
             gains=(Gain("reach_gain", 0.1, "metres per unit of (c10 - 1)"),), move=_reach)
WITH_REACH = RuleSet(RULES.rules + (REACH,), RULES.shared_gains, module=__name__)
"""The shipped table with the dummy rule as its last row (applied first: the arms, the
chest and the pelvis carry what it did to the hands)."""


@pytest.fixture(scope="module")
def walk():
    return load_motion(WALK).slice(0, 61)


@pytest.fixture(scope="module")
def keyframes(walk):
    analysed = analyse_baseline(walk)
    keys = np.arange(0, walk.num_frames, 5)
    return RulePose(*(values[keys] for values in analysed.pose)), analysed.planted[keys], analysed.stats


def test_the_shipped_table_derives_what_the_rules_were():
    assert RULES.coefficient_names == ("c1", "c2", "c3.1", "c3.2", "c3.3", "c4", "c5", "c6", "c7",
                                     "c8", "c9")
    assert [f.name for f in dataclasses.fields(RuleCoefficients)] == [
        "c1", "c2", "c3_1", "c3_2", "c3_3", "c4", "c5", "c6", "c7", "c8", "c9"]
    assert [f.name for f in dataclasses.fields(RuleConfig)] == [
        "hip_height_gain", "chest_straighten_gain", "chest_slump_gain", "feet_gain",
        "min_foot_separation", "neck_tilt_gain", "neck_straighten_gain", "bounce_gain",
        "twist_gain", "sway_gain", "max_leg_extension"]
    names = [name for group in RULES.target_groups.values() for name in group]
    assert names == ["pelvis", "chest", "left_elbow", "right_elbow", "left_hand", "right_hand",
                     "left_foot", "right_foot"]
    with pytest.raises(ValueError, match="max_leg_extension must be in"):
        RuleConfig(max_leg_extension=1.5)


def test_a_new_row_gives_its_coefficient_feature_subset_and_gain():
    assert WITH_REACH.coefficient_names == RULES.coefficient_names + ("c10",)
    assert WITH_REACH.features["c10"] == HAND_SPEEDS
    coefficients = WITH_REACH.Coefficients(c10=1.2)
    assert coefficients.to_dict()["c10"] == 1.2 and coefficients.c1 == 1.0
    assert WITH_REACH.Coefficients.from_dict(coefficients.to_dict()) == coefficients
    assert coefficients.lerp(WITH_REACH.Coefficients(), 0.5).c10 == pytest.approx(1.1)
    config = WITH_REACH.Config()
    assert config.reach_gain == 0.1 and config.rule_set is WITH_REACH
    assert dataclasses.asdict(config)["reach_gain"] == 0.1
    with pytest.raises(ValueError, match="reach_gain must be a finite number >= 0"):
        WITH_REACH.Config(reach_gain=-1.0)
    with pytest.raises(ValueError, match="given twice"):
        RuleSet(WITH_REACH.rules + (REACH,))
    with pytest.raises(ValueError, match="needs LMA features"):
        RuleSet((Rule("bad", "test", (Coefficient("c9", ("no_such_feature",), ""),)),))


def test_the_fit_finds_the_new_coefficient_and_leaves_the_others():
    rng = np.random.default_rng(7)
    baseline = rng.uniform(0.5, 1.5, (8, NUM_FEATURES))
    generated = baseline.mean(axis=0)
    for name in HAND_SPEEDS:
        generated[FEATURE_INDEX[name]] *= 1.3
    fitted = coef.fit_coefficients(generated, baseline, rules=WITH_REACH)
    assert type(fitted) is WITH_REACH.Coefficients
    assert fitted.c10 == pytest.approx(1.3, abs=1e-5)     # its features alone, all 1.3 times
    closed = coef.closed_form_coefficients(generated, baseline, rules=WITH_REACH)
    np.testing.assert_allclose(fitted.as_array(), closed.as_array(), atol=1e-5)
    shipped = coef.fit_coefficients(generated, baseline)
    np.testing.assert_allclose(fitted.as_array()[:-1], shipped.as_array(), atol=1e-5)


def test_the_new_rule_moves_the_wrists_and_the_others_carry_it(keyframes):
    pose, planted, stats = keyframes
    neutral = WITH_REACH.apply(pose, WITH_REACH.Coefficients(), planted, stats)
    shipped = RULES.apply(pose, RuleCoefficients(), planted, stats)
    for group, values in shipped.groups.items():       # c10 = 1 changes nothing
        np.testing.assert_array_equal(neutral.groups[group], values)
    reach = WITH_REACH.apply(pose, WITH_REACH.Coefficients(c10=1.5), planted, stats)
    moved = reach.groups["hands"] - neutral.groups["hands"]
    np.testing.assert_allclose(moved, np.broadcast_to([0.05, 0.0, 0.0], moved.shape), atol=1e-6)
    np.testing.assert_array_equal(reach.groups["elbows"], neutral.groups["elbows"])
    # The pelvis raise (g1) carries the moved wrists up with the rest of the upper body.
    lifted = WITH_REACH.apply(pose, WITH_REACH.Coefficients(c1=1.2, c10=1.5), planted, stats)
    rise = lifted.point("pelvis")[:, 1] - reach.point("pelvis")[:, 1]
    np.testing.assert_allclose(lifted.groups["hands"][..., 1] - reach.groups["hands"][..., 1],
                               np.repeat(rise[:, None], 2, axis=1), atol=1e-12)
    origins, headings = np.zeros((len(planted), 3)), np.zeros(len(planted))
    assert list(reach.ik_targets(origins, headings)) == list(shipped.ik_targets(origins, headings))


class HandSpeedGenerator:
    """Features of the baseline's mean with both hands 1.3 times as fast."""

    def __init__(self, motion):
        self.features = extract_lma_features(motion).mean(axis=0)
        for name in HAND_SPEEDS:
            self.features[FEATURE_INDEX[name]] *= 1.3

    def __call__(self, pad, method):
        return self.features

    def lma_config(self, method):
        return LMAConfig()


def test_the_synthesizer_runs_a_table_it_is_given(walk):
    """SynthesisConfig.rules names its table: the new rule is fitted (by Eq. 4.1, whose
    answer is known: 1.3), applied and saved."""
    posture = SynthesisConfig(pace=PaceConfig(enabled=False), response=ResponseConfig(fit="eq_4_1"))
    with IKSolver() as solver:
        results = [Synthesizer(config, generator=HandSpeedGenerator(walk), solver=solver)
                   .synthesize(walk, (0.0, 0.5, 0.0))
                   for config in (posture, dataclasses.replace(posture, rules=WITH_REACH.Config()))]
    shipped, reach = results
    assert reach.coefficients.c10 == pytest.approx(1.3, abs=1e-5)
    record = reach.to_json()
    assert record["coefficients"]["c10"] == pytest.approx(1.3, abs=1e-5)
    assert record["config"]["rules"]["reach_gain"] == 0.1
    np.testing.assert_allclose(reach.coefficients.as_array()[:-1],
                               shipped.coefficients.as_array(), atol=1e-6)

    def hands_forward(motion):
        positions, orientations = motion.link_frames
        headings = analyse_baseline(walk).headings
        local = to_heading_frame(rule_points(positions, orientations), walk.root_positions,
                                 headings)
        return local[:, [POINT["left_hand"], POINT["right_hand"]], 0].mean()

    # 0.3 * 0.1 m further forward at the keyframes, most of it in between.
    assert 0.02 < hands_forward(reach.motion) - hands_forward(shipped.motion) < 0.04


def test_a_part_of_the_shortest_arc_is_the_slerp_from_no_turn():
    # Known answer: a third of the quarter turn from +x to +y is 30 degrees about +z.
    turn = partial_rotation_between(np.array([[2.0, 0.0, 0.0]]), np.array([[0.0, 3.0, 0.0]]), 1 / 3)
    assert np.allclose(turn, [[0.0, 0.0, np.sin(np.pi / 12), np.cos(np.pi / 12)]])
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    b[0] = a[0]                                  # parallel: no turn (the slerp's own path)
    expected = rot.slerp(np.broadcast_to(rot.IDENTITY_Q, (20, 4)), rotation_between(a, b),
                         np.full(20, 0.4))
    assert np.allclose(partial_rotation_between(a, b, 0.4), expected)
    assert np.allclose(partial_rotation_between(a, b, 1.0)[1:], rotation_between(a, b)[1:])

"""The closed-loop fit through the edit's measured response (eemc.synthesis.response).

The module's arithmetic is checked on a made-up edit whose features are a known
piecewise-linear function of the parameters; the synthesizer's use of it on the
bundled Bandai walk fixture.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eemc.emotions import pad_of
from eemc.lma import extract_lma_features
from eemc.motion import load_motion
from eemc.synthesis.batch_edit import mean_features
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.ik import IKSolver
from eemc.synthesis.response import (ResponseConfig, fit_response, identity_theta,
                                     measure_response, measured_objective, relative_target)
from eemc.synthesis.synthesizer import Synthesizer

WALK = (Path(__file__).resolve().parents[1] / "fixtures" / "bandai" / "converted"
        / "dataset-1_walk_normal_001.json")
UP = np.array([[1.0, 0.0, 2.0], [0.0, 3.0, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 0.0]])
"""(F=4, P=3) the made-up edit's slopes above the identity (pace off: three coefficients)."""
DOWN = np.array([[1.0, 0.0, 0.5], [0.0, 3.0, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 0.0]])
"""Below the identity: the third parameter moves its feature four times as slowly (a kink,
as g2's slump and straightening are two movements)."""
CURVED = np.array([0.0, 0.0, 0.0, 4.0])
"""Feature 3 grows with the square of the first parameter's change on either side (as a
bowed head's neck-chest distance goes with 1 - cos of the angle)."""
BASE = np.array([10.0, 5.0, 2.0, 1.0])


def kinked_edit(theta: np.ndarray) -> np.ndarray:
    delta = theta - 1.0
    return (BASE + UP @ np.maximum(delta, 0.0) + DOWN @ np.minimum(delta, 0.0)
            + CURVED * delta[0] ** 2)


def test_the_response_of_a_known_edit_is_measured_exactly():
    response = measure_response(kinked_edit, 3, with_pace=False)
    np.testing.assert_allclose(response.base, BASE)
    np.testing.assert_allclose(response.up, UP, atol=1e-12)
    np.testing.assert_allclose(response.down, DOWN, atol=1e-12)
    curvature = np.zeros((4, 3))
    curvature[3, 0] = 4.0
    np.testing.assert_allclose(response.up_curvature, curvature, atol=1e-9)
    np.testing.assert_allclose(response.down_curvature, curvature, atol=1e-9)
    np.testing.assert_array_equal(response.identity, [1.0, 1.0, 1.0])
    for theta in ([0.8, 1.3, 0.7], [0.4, 1.8, 1.6]):     # beyond the probes too: exact
        np.testing.assert_allclose(response.predict(np.array(theta)), kinked_edit(np.array(theta)),
                                   atol=1e-9)


CROSS = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [3.0, -1.0, 0.5, 2.0], [0.0, 0.0, 0.0, 0.0]])
"""(F=4, 4) the interaction of parameters 0 and 1 on feature 2, per quadrant of (d0, d1):
both up, 0 up and 1 down, 0 down and 1 up, both down (as the arm rules, solved together)."""


def interacting_edit(theta: np.ndarray) -> np.ndarray:
    delta = theta - 1.0
    quadrant = 2 * int(delta[0] < 0.0) + int(delta[1] < 0.0)
    return kinked_edit(theta) + CROSS[:, quadrant] * delta[0] * delta[1]


def test_an_interaction_of_two_parameters_is_measured_exactly_in_each_quadrant():
    response = measure_response(interacting_edit, 3, with_pace=False, interacting=(0, 1))
    np.testing.assert_array_equal(response.pairs, [[0, 1]])
    np.testing.assert_allclose(response.cross, CROSS, atol=1e-9)
    np.testing.assert_allclose(response.up, UP, atol=1e-9)         # the single probes as before
    for theta in ([1.3, 1.2, 0.9], [1.3, 0.7, 1.1], [0.6, 1.4, 1.0], [0.5, 0.8, 1.5]):
        np.testing.assert_allclose(response.predict(np.array(theta)), interacting_edit(np.array(theta)),
                                   atol=1e-9)
    alone = measure_response(interacting_edit, 3, with_pace=False)
    assert alone.cross is None
    assert abs(alone.predict(np.array([1.3, 1.2, 1.0]))[2] - interacting_edit(np.array([1.3, 1.2, 1.0]))[2]) > 0.1
    # 1 + 4P single probes, then 4 per pair
    calls = []
    measure_response(lambda theta: calls.append(1) or interacting_edit(theta), 3, False, interacting=(0, 1, 2))
    assert len(calls) == 1 + 4 * 3 + 4 * 3


def test_the_fit_uses_the_interaction():
    """A target only the interaction explains: feature 2 up by 3 d0 d1 with both up."""
    response = measure_response(interacting_edit, 3, with_pace=False, interacting=(0, 1))
    wanted = np.array([1.2, 1.3, 1.0])
    theta = fit_response(interacting_edit(wanted), response, np.ones(4), [0.4] * 3, [1.8] * 3,
                         ResponseConfig(ridge=0.0))
    np.testing.assert_allclose(response.predict(theta), interacting_edit(wanted), atol=1e-4)


def test_interacting_parameters_are_named_and_indexed_after_the_pace():
    from eemc.synthesis.batch_edit import interacting_indices
    from eemc.synthesis.rules import COEFFICIENT_NAMES

    settings = ResponseConfig(interacting=("c3.2", "tempo", "c8"))
    assert interacting_indices(settings, COEFFICIENT_NAMES, True) == [
        2 + COEFFICIENT_NAMES.index("c3.2"), 0, 2 + COEFFICIENT_NAMES.index("c8")]
    assert interacting_indices(settings, COEFFICIENT_NAMES, False) == [
        COEFFICIENT_NAMES.index("c3.2"), COEFFICIENT_NAMES.index("c8")]
    with pytest.raises(ValueError, match="c42"):
        interacting_indices(ResponseConfig(interacting=("c42",)), COEFFICIENT_NAMES, True)
    with pytest.raises(ValueError, match="twice"):
        ResponseConfig(interacting=("c4", "c4"))


def test_the_probes_step_each_parameter_one_and_two_steps_up_and_down():
    calls = []
    config = ResponseConfig(coefficient_step=0.2, pace_step=1.5)
    measure_response(lambda theta: calls.append(theta.copy()) or np.zeros(2), 2, True, config)
    assert len(calls) == 1 + 4 * 4
    np.testing.assert_array_equal(calls[0], identity_theta(2, True))
    moves = np.array(calls[1:]) - calls[0]
    assert np.all(np.count_nonzero(moves, axis=1) == 1)       # one parameter at a time
    steps = np.repeat([np.log(1.5)] * 2 + [0.2] * 2, 4) * np.tile([1, 2, -1, -2], 4)
    np.testing.assert_allclose(moves.sum(axis=1), steps)


def test_a_reachable_target_is_met_and_the_baseline_asks_for_nothing():
    response = measure_response(kinked_edit, 3, with_pace=False)
    scale = np.ones(4)
    wanted = np.array([0.75, 1.2, 0.6])
    exact = ResponseConfig(ridge=0.0)
    theta = fit_response(kinked_edit(wanted), response, scale, [0.4] * 3, [1.8] * 3, exact)
    np.testing.assert_allclose(theta, wanted, atol=1e-4)
    same = fit_response(BASE, response, scale, [0.4] * 3, [1.8] * 3)
    np.testing.assert_array_equal(same, [1.0, 1.0, 1.0])


def test_bounds_hold_and_parameters_the_features_do_not_see_stay_put():
    blind = lambda theta: kinked_edit(np.array([theta[0], theta[1], 1.0]))   # third: no effect
    response = measure_response(blind, 3, with_pace=False)
    # Feature 0 wants c1 = 6, beyond the bound; feature 3 asks for what c1 = 1.5 gives.
    target = BASE + np.array([5.0, 0.3, 0.0, 4.0 * 0.5 ** 2])
    theta = fit_response(target, response, np.ones(4), [0.5] * 3, [1.5] * 3)
    assert theta[0] == pytest.approx(1.5, abs=1e-3)
    assert theta[2] == pytest.approx(1.0)              # the ridge keeps it at the identity


def test_feature_errors_count_in_the_units_given():
    # Feature 0 and 1 disagree about c1 (one wants 1.5, one wants 0.5); the scale decides.
    edit = lambda theta: np.array([theta[0], theta[0]])
    response = measure_response(edit, 1, with_pace=False)
    target = np.array([1.5, 0.5])
    first = fit_response(target, response, np.array([1.0, 100.0]), [0.4], [1.6],
                         ResponseConfig(ridge=0.0))
    second = fit_response(target, response, np.array([100.0, 1.0]), [0.4], [1.6],
                          ResponseConfig(ridge=0.0))
    assert first[0] == pytest.approx(1.5, abs=1e-3) and second[0] == pytest.approx(0.5, abs=1e-3)


def test_the_fit_stays_within_the_probes():
    # The target asks for c1 = 3; the probes reach 1 + 2 * 0.3, and so does the fit.
    response = measure_response(lambda theta: np.array([theta[0]]), 1, with_pace=False)
    theta = fit_response(np.array([3.0]), response, np.ones(1), [0.1], [5.0])
    assert theta[0] == pytest.approx(1.6, abs=1e-3)


def test_the_fit_finds_the_far_side_of_a_parameter_whose_near_side_misleads():
    # One feature, one coefficient.  Below the identity the feature falls 10 per unit; above
    # it first falls fast (slope -20) and then comes back (curvature +100/3), bottoming out
    # at -3 (d = 0.3) and back to 0 at d = 0.6.  The averaged slope (-5) says "go up", to
    # the bound, and a line search from there finds the near side's dip; the target (-6) is
    # met only on the other side, at d = -0.6 (c = 0.4).
    def edit(theta):
        d = theta[0] - 1.0
        return np.array([10.0 * min(d, 0.0) - 20.0 * max(d, 0.0)
                         + 100.0 / 3.0 * max(d, 0.0) ** 2])

    response = measure_response(edit, 1, with_pace=False)
    theta = fit_response(np.array([-6.0]), response, np.ones(1), [0.4], [1.6],
                         ResponseConfig(ridge=0.0))
    assert theta[0] == pytest.approx(0.4, abs=1e-3)


def test_the_target_is_the_generators_change_added_to_the_baseline():
    np.testing.assert_allclose(relative_target([1.0, 2.0], [3.0, 1.0], [2.0, 2.0]), [2.0, 1.0])


@pytest.mark.parametrize("changes", [dict(fit="open"), dict(coefficient_step=0.0),
                                     dict(pace_step=1.0), dict(ridge=-1.0), dict(seconds=0.0),
                                     dict(coefficient_bounds=(1.2, 1.8)), dict(z_limit=0.0)])
def test_bad_settings_are_refused(changes):
    with pytest.raises(ValueError):
        ResponseConfig(**changes)


def test_the_settings_are_saved_with_the_synthesis_config():
    config = SynthesisConfig(response=ResponseConfig(ridge=0.2, coefficient_bounds=(0.6, 1.4)))
    assert SynthesisConfig.from_dict(config.to_dict()) == config


class ChangeGenerator:
    """Neutral: the walk's own mean features; any other PAD: 0.8 of them (slower, smaller)."""

    def __init__(self, motion):
        self.mean = extract_lma_features(motion).mean(axis=0)

    def __call__(self, pad, method):
        return self.mean if tuple(pad) == pad_of("Neutral") else 0.8 * self.mean

    def lma_config(self, method):
        from eemc.lma import LMAConfig

        return LMAConfig()


def test_the_edit_lands_closer_to_its_target_than_the_open_loop_fit():
    """Closed loop: the mean features of the edited walk are nearer the target (in relative
    units) than the baseline's were, and nearer than Eq. 4.1's edit gets."""
    walk = load_motion(WALK).slice(0, 61)
    generator = ChangeGenerator(walk)
    target = 0.8 * mean_features(walk, generator.lma_config("ae"))
    errors = {}
    with IKSolver() as solver:
        for fit in ("response", "eq_4_1"):
            config = SynthesisConfig(response=ResponseConfig(fit=fit))
            with Synthesizer(config, generator=generator, solver=solver) as synthesizer:
                result = synthesizer.synthesize(walk, (-0.6, -0.4, -0.3))
                if fit == "response":
                    assert synthesizer.baseline(walk).response is not None
            edited = mean_features(result.motion, result.lma_config)
            errors[fit] = np.linalg.norm((edited - target) / target)
    before = np.linalg.norm((mean_features(walk, generator.lma_config("ae")) - target) / target)
    assert errors["response"] < 0.8 * before
    assert errors["response"] < errors["eq_4_1"]


def test_a_feature_far_beyond_the_training_range_stops_pulling_when_saturated():
    # Both features follow c1; feature 0 sits ten standard deviations from the training
    # mean (centre -10), where its saturated error is flat, and wants c1 = 0.4; feature 1
    # wants c1 = 1.3.  Plain squared errors (z_limit None) split the difference (0.85).
    edit = lambda theta: np.array([theta[0], theta[0]])
    response = measure_response(edit, 1, with_pace=False)
    target, scale, centre = np.array([0.4, 1.3]), np.ones(2), np.array([-10.0, 0.0])
    plain = fit_response(target, response, scale, [0.3], [2.0],
                         ResponseConfig(ridge=0.0, z_limit=None), centre)
    saturated = fit_response(target, response, scale, [0.3], [2.0], ResponseConfig(ridge=0.0),
                             centre)                  # the default saturates at 4
    assert plain[0] == pytest.approx(0.85, abs=1e-3)
    assert saturated[0] > 1.25


def test_the_measured_objective_by_hand():
    """Plain errors: feature 1 two scale units off, one step of ridge on c1: 1 + 0.05.
    Saturated at 4 standard scores: a feature 100 deviations out counts as 4."""
    config = ResponseConfig(coefficient_step=0.3, ridge=0.05, z_limit=None)
    value = measured_objective(np.array([1.0]), np.array([1.3]), np.array([3.0]), np.array([2.0]),
                               False, config)
    assert value == pytest.approx(1.0 + 0.05)
    saturated = measured_objective(np.array([100.0]), np.array([1.0]), np.array([0.0]), np.ones(1),
                                   False, ResponseConfig(ridge=0.0), centre=np.zeros(1))
    assert saturated == pytest.approx(16.0)
    paced = measured_objective(np.zeros(1), np.array([np.log(1.25), 0.0, 1.0]), np.zeros(1), np.ones(1),
                               True, ResponseConfig(ridge=0.05))
    assert paced == pytest.approx(0.05)              # one pace step up, nothing else


def test_the_fit_minimises_the_measured_objective_of_its_own_model():
    """On features the response models exactly, the fit's answer is a minimum of the measured
    objective: no coordinate step inside the bounds does better."""
    response = measure_response(kinked_edit, 3, with_pace=False)
    scale, centre = np.array([1.0, 2.0, 0.5, 1.0]), np.array([9.0, 4.0, 2.5, 0.0])
    target = np.array([11.0, 1.0, 2.2, 1.5])
    config = ResponseConfig()
    theta = fit_response(target, response, scale, [0.4] * 3, [1.6] * 3, config, centre)
    best = measured_objective(kinked_edit(theta), theta, target, scale, False, config, centre)
    for i in range(3):
        for step in (-0.01, 0.01):
            moved = theta.copy()
            moved[i] = np.clip(moved[i] + step, 0.4, 1.6)
            assert best <= measured_objective(kinked_edit(moved), moved, target, scale, False, config,
                                              centre) + 1e-9


def test_a_response_is_measured_once_per_motion_and_settings(monkeypatch):
    """The probe edits run once for a motion's frames and settings, whichever object holds them."""
    from eemc.synthesis import batch_edit
    from eemc.synthesis.baseline import analyse_baseline

    calls = []
    real = batch_edit._measure
    monkeypatch.setattr(batch_edit, "_RESPONSES", {})
    monkeypatch.setattr(batch_edit, "_measure",
                        lambda *args: calls.append(args) or real(*args))
    walk = load_motion(WALK).slice(0, 40)
    config = SynthesisConfig()
    with IKSolver() as solver:
        first = batch_edit.with_response(analyse_baseline(walk, config, measure_pace=False),
                                         solver, config)
        copy = walk.replace(root_positions=np.array(walk.root_positions))    # same frames
        second = batch_edit.with_response(analyse_baseline(copy, config, measure_pace=False),
                                          solver, config)
        other = SynthesisConfig(response=ResponseConfig(ridge=0.2))
        batch_edit.with_response(analyse_baseline(walk, other, measure_pace=False), solver, other)
    assert len(calls) == 2 and second.response is first.response

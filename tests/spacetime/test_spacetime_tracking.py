"""The tracking term of the reward: links' tilt from the reference's, by hand."""
import math

import numpy as np
import pytest

from eemc import rotations as rot
from eemc.errors import InputError
from spacetime import tracking as stt
from spacetime.env import SpacetimeEnv


def test_reward_of_known_tilts():
    config = stt.TrackingConfig(weight=0.5, scale=20.0, links=("root", "chest"))
    upright = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    assert stt.tracking_reward(config, upright, upright) == pytest.approx(1.0)
    ten = math.radians(10.0)
    tilted = np.array([[math.sin(ten), math.cos(ten), 0.0], [0.0, 1.0, 0.0]])
    # one link 10 degrees off, the other exact: mean squared error ten**2 / 2
    assert stt.tracking_reward(config, tilted, upright) == pytest.approx(
        0.5 + 0.5 * math.exp(-20.0 * ten ** 2 / 2))
    # far off, the step still earns the survival share
    flat = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    assert stt.tracking_reward(config, flat, upright) == pytest.approx(
        0.5 + 0.5 * math.exp(-20.0 * (math.pi / 2) ** 2), abs=1e-9)


def test_height_term():
    config = stt.TrackingConfig(weight=0.5, scale=20.0, links=("root",), height_scale=400.0)
    upright = np.array([[0.0, 1.0, 0.0]])
    assert stt.tracking_reward(config, upright, upright, 0.05) == pytest.approx(
        0.5 + 0.5 * math.exp(-1.0))
    off = stt.TrackingConfig(weight=0.5, scale=20.0, links=("root",))
    assert stt.tracking_reward(off, upright, upright, 0.05) == pytest.approx(1.0)


def test_up_axes_of_a_rotation_about_x():
    q = rot.from_axis_angle(np.array([1.0, 0.0, 0.0]), math.radians(30.0))
    np.testing.assert_allclose(stt.up_axes(q), [0.0, math.cos(math.radians(30.0)),
                                                math.sin(math.radians(30.0))], atol=1e-12)


@pytest.mark.parametrize("value, message", [
    ({"weight": 0.0}, "weight"), ({"weight": 1.5}, "weight"), ({"scale": -1}, "scale"),
    ({"links": ["tail"]}, "links"), ({"height_scale": -1}, "height_scale"), ({"links": []}, "links"), ({"gain": 1}, "unknown keys"),
    ([0.5], "mapping")])
def test_bad_arguments_are_one_line_errors(value, message):
    with pytest.raises(InputError, match=message):
        stt.TrackingConfig.from_arguments(value)


def test_environment_reward_with_and_without_tracking():
    tracked = SpacetimeEnv(tracking={"weight": 0.5, "links": ["root", "chest", "neck"],
                                     "height_scale": 400.0})
    plain = SpacetimeEnv()
    try:
        for env in (tracked, plain):
            env.reset(seed=0, options={"phase": 0.3})
        # at reference state initialisation every link is where the reference's is
        links = tracked.character.link_states()
        errors = stt.tilt_errors(stt.up_axes(links.com_rotations), tracked.clip.link_up_axes(tracked.time))
        assert np.max(errors) < 1e-6
        _, plain_reward, terminated, _, _ = plain.step(np.zeros(28))
        assert not terminated and plain_reward == 1.0
        rewards = []
        for _ in range(5):
            _, reward, terminated, _, _ = tracked.step(np.zeros(28))
            assert not terminated
            rewards.append(reward)
        # with no feedback the character drifts from the reference: less than 1, more than 1 - w
        assert all(0.5 < r <= 1.0 for r in rewards)
        assert rewards[-1] < rewards[0]
    finally:
        tracked.close()
        plain.close()

"""A PAD-conditioned environment: references drawn per episode, the PAD in the observation."""
import numpy as np
import pytest

from eemc.emotions import PRESETS
from eemc.errors import InputError
from spacetime import conditioning as stc
from spacetime.env import OBS_SIZE, SpacetimeEnv

SAD = "data/motions/emotions/humanoid3d_walk_sad.txt"
TIRED = "data/motions/emotions/humanoid3d_walk_tired.txt"


def test_reference_entries_by_pad_or_emotion():
    entries = stc.reference_entries([{"motion": SAD, "emotion": "sad"},
                                     {"motion": TIRED, "pad": [0.1, -0.7, -0.2]}])
    assert [m for m, _ in entries] == [SAD, TIRED]
    np.testing.assert_array_equal(entries[0][1], PRESETS["Sad"])
    np.testing.assert_array_equal(entries[1][1], [0.1, -0.7, -0.2])


@pytest.mark.parametrize("references, message", [
    ([], "non-empty list"), ("walk", "non-empty list"), ([{"pad": [0, 0, 0]}], "with a motion"),
    ([{"motion": SAD}], "one of pad and emotion"),
    ([{"motion": SAD, "pad": [0, 0, 0], "emotion": "Sad"}], "one of pad and emotion"),
    ([{"motion": SAD, "pad": [0, 0, 1.5]}], r"in \[-1, 1\]"), ([{"motion": SAD, "pad": [0, 0]}], "three"),
    ([{"motion": SAD, "emotion": "gloomy"}], "unknown emotion"),
    ([{"motion": SAD, "emotion": "Sad", "weight": 2}], "unknown keys")])
def test_bad_references_are_one_line_errors(references, message):
    with pytest.raises(InputError, match=message):
        stc.reference_entries(references)


def test_grown_inputs_keep_the_outputs():
    from spacetime.networks import mlp_forward

    rng = np.random.default_rng(1)
    weights = [rng.normal(size=(4, 8)), rng.normal(size=8), rng.normal(size=(8, 2)), rng.normal(size=2)]
    grown = stc.grown_inputs(weights, 3)
    assert grown[0].shape == (7, 8)
    x = rng.normal(size=(6, 4))
    np.testing.assert_allclose(mlp_forward(grown, np.concatenate([x, rng.normal(size=(6, 3))], 1)),
                               mlp_forward(weights, x))


def test_each_episode_draws_a_reference_and_shows_its_pad():
    env = SpacetimeEnv(references=[{"motion": SAD, "emotion": "Sad"},
                                   {"motion": TIRED, "emotion": "Tired"}])
    try:
        assert env.observation_space.shape == (OBS_SIZE + 3,)
        obs, info = env.reset(seed=0, options={"reference": 1, "phase": 0.2})
        assert info["reference"] == 1 and env.motion_source.endswith("humanoid3d_walk_tired.txt")
        np.testing.assert_allclose(obs[-3:], PRESETS["Tired"], atol=1e-6)
        tired_duration = env.clip.duration
        obs, _, _, _, _ = env.step(np.zeros(28))
        np.testing.assert_allclose(obs[-3:], PRESETS["Tired"], atol=1e-6)
        obs, info = env.reset(options={"reference": 0})
        np.testing.assert_allclose(obs[-3:], PRESETS["Sad"], atol=1e-6)
        assert env.clip.duration != tired_duration
        drawn = {env.reset(seed=s)[1]["reference"] for s in range(12)}
        assert drawn == {0, 1}
        with pytest.raises(ValueError, match="reference 2"):
            env.reset(options={"reference": 2})
    finally:
        env.close()


def test_one_reference_with_its_pad_and_the_plain_observation():
    conditioned = SpacetimeEnv(motion=SAD, pad=list(PRESETS["Sad"]))
    plain = SpacetimeEnv(motion=SAD)
    try:
        a, _ = conditioned.reset(seed=0, options={"phase": 0.4})
        b, _ = plain.reset(seed=0, options={"phase": 0.4})
        assert a.shape == (OBS_SIZE + 3,) and b.shape == (OBS_SIZE,)
        np.testing.assert_array_equal(a[:OBS_SIZE], b)
        np.testing.assert_allclose(a[OBS_SIZE:], PRESETS["Sad"], atol=1e-6)
    finally:
        conditioned.close()
        plain.close()
    with pytest.raises(InputError, match="references replace motion and pad"):
        SpacetimeEnv(motion=SAD, references=[{"motion": SAD, "emotion": "Sad"}])

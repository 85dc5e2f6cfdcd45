"""The Spacetime Bounds environment: gymnasium API, RSI, FFC, bounds, contacts, time limits."""
import warnings

import numpy as np
import pytest

from eemc import rotations as rot
from eemc.errors import InputError
from spacetime import bounds as stb
from spacetime.env import (ACTION_SIZE, OBS_SIZE, SpacetimeEnv, action_to_targets,
                           simulated_bounded_pose)


@pytest.fixture(scope="module")
def env():
    environment = SpacetimeEnv()
    yield environment
    environment.close()


def test_passes_gymnasium_env_checker():
    from gymnasium.utils.env_checker import check_env

    environment = SpacetimeEnv()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # advice about unbounded/unnormalised boxes
        check_env(environment, skip_render_check=True)
    environment.close()


def test_spaces(env):
    assert env.observation_space.shape == (OBS_SIZE,) == (197,)
    assert env.action_space.shape == (ACTION_SIZE,) == (28,)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (197,)
    assert 0.0 <= info["start_phase"] < 1.0


def test_reset_phase_and_reference_state_initialisation(env):
    obs, _ = env.reset(options={"phase": 0.25, "mode": "train"})
    assert obs[0] == pytest.approx(0.25, abs=1e-6)
    assert obs[1] == pytest.approx(env.reference_pose().root_positions[0, 1], abs=2e-3)
    difference = stb.state_difference(simulated_bounded_pose(env.character.link_states()),
                                      env.clip.bounded_pose(env.time), False, False, True)
    assert difference.max() < 2e-3  # the simulated character starts in the reference pose


def test_zero_action_targets_the_reference_pose(env):
    env.reset(options={"phase": 0.5})
    quaternions, hinges = action_to_targets(np.zeros(ACTION_SIZE), env._feed_forward)
    reference = env.reference_pose()
    assert rot.angle_between(quaternions, reference.joint_quaternions[0]).max() < 0.02
    np.testing.assert_allclose(hinges, reference.hinge_angles[0], atol=0.02)
    # without the FFC the action is the whole target: zero is the T-pose-like rest pose
    quaternions, hinges = action_to_targets(np.zeros(ACTION_SIZE), None)
    np.testing.assert_allclose(quaternions, np.tile([0, 0, 0, 1.0], (8, 1)))


def test_binary_reward_and_bound_termination(env):
    env.reset(seed=1, options={"mode": "train"})
    rewards = []
    for _ in range(300):  # the FFC alone falls behind the reference within a second or two
        _, reward, terminated, truncated, info = env.step(np.zeros(ACTION_SIZE, np.float32))
        rewards.append(reward)
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert rewards[-1] == 0.0 and set(rewards[:-1]) <= {1.0}
    assert set(info["bound_violations"]) <= set(stb.CHANNELS)


def test_test_mode_ends_on_a_forbidden_contact(env):
    env.reset(seed=2, options={"mode": "test"})
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(np.zeros(ACTION_SIZE, np.float32))
        if terminated or truncated:
            break
    assert terminated and info["fell"] and "bound_violations" not in info
    env.set_mode("train")


def test_time_limit_truncates():
    environment = SpacetimeEnv(max_episode_seconds=0.2)
    environment.reset(seed=0, options={"phase": 0.1})
    steps = 0
    while True:
        _, reward, terminated, truncated, _ = environment.step(np.zeros(ACTION_SIZE, np.float32))
        steps += 1
        if terminated or truncated:
            break
    environment.close()
    assert truncated and not terminated and steps == 6 and reward == 1.0


def test_importance_sampling_weights_choose_the_segment(env):
    weights = np.zeros(10)
    weights[7] = 1.0
    env.set_start_phase_weights(weights)
    phases = [env.reset(options={"mode": "train"})[1]["start_phase"] for _ in range(5)]
    tests = [env.reset(options={"mode": "test"})[1]["start_phase"] for _ in range(10)]
    env.set_start_phase_weights(None)
    env.set_mode("train")
    assert all(0.7 <= p < 0.8 for p in phases)
    assert not all(0.7 <= p < 0.8 for p in tests)  # evaluation starts stay uniform


def test_heading_frame_observation_is_yaw_invariant():
    """Turning the whole scene about +Y changes only the world-frame root entries."""
    from eemc.sim import physics_character as pc

    environment = SpacetimeEnv(use_global_root_ori=False)
    obs, _ = environment.reset(options={"phase": 0.3})
    state = environment.simulated_pose()
    turn = rot.from_axis_angle(rot.UP, 1.1)
    turned = pc.PoseState(rot.rotate(turn, state.root_position), rot.multiply(turn, state.root_rotation),
                          state.joint_quaternions, state.hinge_angles,
                          rot.rotate(turn, state.root_linear_velocity),
                          rot.rotate(turn, state.root_angular_velocity),
                          state.joint_angular_velocities, state.hinge_velocities)
    environment.character.reset(turned)
    from spacetime.env import build_observation

    turned_obs = build_observation(obs[0], environment.character.link_states(), False)
    environment.close()
    np.testing.assert_allclose(turned_obs, obs, atol=1e-4)


@pytest.mark.parametrize("kwargs, message", [
    ({"model": "atlas"}, "humanoid3d"),
    ({"engine": "mujoco"}, "pybullet"),
    ({"heading_vec": [0, 0, 1]}, "faces"),
    ({"sim_hz": 250}, "multiple"),
    ({"task": "moonwalk"}, "humanoid3d_moonwalk"),
    ({"bound": "no/such/bounds.txt"}, "not found"),
])
def test_bad_arguments(kwargs, message):
    with pytest.raises(InputError, match=message):
        SpacetimeEnv(**kwargs)

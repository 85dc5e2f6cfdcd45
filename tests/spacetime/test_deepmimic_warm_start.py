"""A DeepMimic policy as the start of a PPO run of ours and back (spacetime.deepmimic_warm_start),
and the environment speaking DeepMimic's state and action (SpacetimeEnv(io="deepmimic"))."""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from eemc.errors import InputError
from eemc.sim import deepmimic_policy as dmp
from eemc.sim import policy_character as pchar
from eemc.sim import policy_run
from eemc.sim import scene
from spacetime import checkpoints
from spacetime import deepmimic_warm_start as dws
from spacetime.env import SpacetimeEnv
from spacetime.networks import RunningNormalizer, mlp_forward

REPOSITORY = Path(__file__).resolve().parents[2]
ARGUMENTS = REPOSITORY / "data" / "train_args" / "deepmimic_walk_tired.json"


def walk_checkpoint() -> Path:
    return policy_run.pybullet_data_path() / "data" / "policies" / "humanoid3d" / "humanoid3d_walk.ckpt"


def small_actor(rng, hidden=(5, 4)) -> dmp.DeepMimicActor:
    """A random actor of DeepMimic's layout with small hidden layers; some state deviations
    below our normaliser's 0.01 floor."""
    sizes = (dmp.STATE_SIZE, *hidden, dmp.ACTION_SIZE)
    state_std = rng.uniform(0.002, 2.0, dmp.STATE_SIZE)
    return dmp.DeepMimicActor(
        kernels=tuple(rng.normal(size=(a, b)) for a, b in zip(sizes[:-1], sizes[1:])),
        biases=tuple(rng.normal(size=b) for b in sizes[1:]),
        state_mean=rng.normal(size=dmp.STATE_SIZE), state_std=state_std,
        action_mean=rng.normal(size=dmp.ACTION_SIZE),
        action_std=rng.uniform(0.1, 1.5, dmp.ACTION_SIZE))


def states_near(actor: dmp.DeepMimicActor, rng, count=20) -> np.ndarray:
    states = actor.state_mean + actor.state_std * rng.normal(size=(count, dmp.STATE_SIZE))
    states[:, 0] = rng.random(count)
    return states


@pytest.mark.parametrize("deepmimic_statistics", [True, False])
def test_folded_actor_computes_the_deepmimic_actions(deepmimic_statistics):
    rng = np.random.default_rng(3)
    actor = small_actor(rng)
    if deepmimic_statistics:
        normalizer = dws.deepmimic_normalizer(actor, skip=(0,), max_count=1e6)
    else:  # any statistics of ours: the first layer takes up the difference
        normalizer = RunningNormalizer(dmp.STATE_SIZE, skip=(0,), clip=math.inf)
        normalizer.update(rng.normal(3.0, 2.0, size=(50, dmp.STATE_SIZE)))
    centre, scale = np.zeros(dmp.ACTION_SIZE), np.full(dmp.ACTION_SIZE, math.pi)
    weights = dws.fold_actor(actor, normalizer, centre, scale)
    states = states_near(actor, rng)
    ours = centre + scale * mlp_forward(weights, normalizer.normalize(states))
    np.testing.assert_allclose(ours, actor.act(states), rtol=1e-4, atol=2e-3)  # float32


def test_deepmimic_normaliser_is_frozen_and_skips_the_phase():
    rng = np.random.default_rng(4)
    actor = small_actor(rng)
    normalizer = dws.deepmimic_normalizer(actor, skip=(0,), max_count=1e6)
    wide = actor.state_std >= 0.02
    np.testing.assert_allclose(normalizer.std[1:][wide[1:]], actor.state_std[1:][wide[1:]])
    assert normalizer.std[0] == 1.0 and normalizer.offset[0] == 0.0
    before = normalizer.mean.copy()
    normalizer.update(rng.normal(size=(10, dmp.STATE_SIZE)))
    np.testing.assert_array_equal(normalizer.mean, before)


def test_folded_critic_computes_the_unnormalised_deepmimic_value():
    rng = np.random.default_rng(5)
    actor = small_actor(rng)
    critic = {"kernel_0": rng.normal(size=(dmp.STATE_SIZE, 6)), "bias_0": rng.normal(size=6),
              "kernel_1": rng.normal(size=(6, 3)), "bias_1": rng.normal(size=3),
              "kernel_2": rng.normal(size=(3, 1)), "bias_2": rng.normal(size=1),
              "value_mean": np.array([7.0]), "value_std": np.array([2.5])}
    normalizer = dws.deepmimic_normalizer(actor, skip=(0,), max_count=1e6)
    weights = dws.fold_critic(critic, actor, normalizer, value_centre=10.0, value_scale=10.0)
    states = states_near(actor, rng)
    hidden = (states - actor.state_mean) / actor.state_std
    for i in range(2):
        hidden = np.maximum(hidden @ critic[f"kernel_{i}"] + critic[f"bias_{i}"], 0.0)
    deepmimic = (hidden @ critic["kernel_2"] + critic["bias_2"])[:, 0] * 2.5 + 7.0
    ours = 10.0 + 10.0 * mlp_forward(weights, normalizer.normalize(states))[:, 0]
    np.testing.assert_allclose(ours, deepmimic, rtol=1e-4, atol=1e-3)


def test_environment_speaks_deepmimics_state_and_action():
    env = SpacetimeEnv(task="walk", self_collision=False, io="deepmimic", with_ffc=False)
    try:
        assert env.action_space.shape == (dmp.ACTION_SIZE,) and env.observation_space.shape == (197,)
        obs, _ = env.reset(options={"phase": 0.3})
        np.testing.assert_allclose(obs, dmp.build_state(0.3, env.character.link_states()), atol=1e-6)
        with pytest.raises(ValueError, match="36"):
            env.step(np.zeros(28))
    finally:
        env.close()
    with pytest.raises(InputError, match="with_ffc"):
        SpacetimeEnv(io="deepmimic")
    with pytest.raises(InputError, match="offset_from"):
        SpacetimeEnv(offset_from="walk")
    with pytest.raises(InputError, match="io must be"):
        SpacetimeEnv(io="other")


def test_offset_from_moves_the_targets_to_the_references_difference():
    """With offset_from, a DeepMimic action is decoded and moved by how the environment's
    reference differs from the task's at the step's phase."""
    sad = REPOSITORY / "data" / "motions" / "emotions" / "humanoid3d_walk_sad.txt"
    env = SpacetimeEnv(task="walk", motion=str(sad), self_collision=False, io="deepmimic",
                       with_ffc=False, offset_from="walk")
    try:
        env.reset(options={"phase": 0.4})
        applied = []
        action = np.random.default_rng(0).uniform(-1.0, 1.0, dmp.ACTION_SIZE)
        env.step(action, edit_targets=lambda q, h: applied.append((q, h)) or (q, h))
        joints, hinges = env.offset.apply(0.4, *dmp.decode_action(action))
        np.testing.assert_allclose(applied[0][0], joints, atol=1e-5)
        np.testing.assert_allclose(applied[0][1], hinges, atol=1e-5)
    finally:
        env.close()


@pytest.fixture(scope="module")
def warm_start(tmp_path_factory) -> Path:
    from spacetime import launch

    arguments = launch.read_arguments(ARGUMENTS)
    folder = tmp_path_factory.mktemp("warm") / "iter_000000"
    dws.write_warm_start(walk_checkpoint(), folder, launch.ppo_config(arguments),
                         {"env_name": arguments.env_name, "env_args": arguments.env_args})
    return folder


def test_the_warm_start_steps_as_deepmimics_own_character(warm_start, deepmimic_walk):
    """Our environment acting with the warm-start checkpoint and DeepMimic's character
    acting with the shipped policy, from the same start: the same walk (float32 rounding)."""
    actor = dmp.read_checkpoint(walk_checkpoint())
    snapshot = checkpoints.load_policy(warm_start)
    start = 0.807
    client = scene.connect(gui=False)
    env = SpacetimeEnv(task="walk", self_collision=False, io="deepmimic", with_ffc=False,
                       mode="test")
    try:
        ground = scene.load_ground(client)
        character = pchar.PolicyCharacter(client, ground, dmp.DeepMimicPolicy(actor, deepmimic_walk.duration),
                                          deepmimic_walk, self_collision=False)
        character.reset(start)
        obs, _ = env.reset(options={"phase": start / deepmimic_walk.duration})
        for _ in range(30):
            assert character.control_step()
            obs, _, terminated, _, _ = env.step(snapshot.act(obs)[0])
            assert not terminated
        np.testing.assert_allclose(env.character.link_states().com_positions,
                                   character.character.link_states().com_positions, atol=1e-5)
    finally:
        env.close()
        scene.import_pybullet().disconnect(client)


def test_export_gives_back_the_deepmimic_actor(warm_start, tmp_path):
    actor = dmp.read_checkpoint(walk_checkpoint())
    exported = dws.export_actor(warm_start)
    states = states_near(actor, np.random.default_rng(6))
    np.testing.assert_allclose(exported.act(states), actor.act(states), atol=1e-5)
    assert exported.layer_sizes == actor.layer_sizes


def test_export_refuses_what_a_deepmimic_actor_cannot_hold(warm_start, tmp_path):
    for change, message in ((lambda m: m["metadata"]["env_args"].pop("io"), "io"),):
        copy = tmp_path / "copy"
        shutil.copytree(warm_start, copy)
        manifest = json.loads((copy / "manifest.json").read_text())
        change(manifest)
        (copy / "manifest.json").write_text(json.dumps(manifest))
        with pytest.raises(InputError, match=message):
            dws.export_actor(copy)


def test_warm_start_refuses_other_hidden_layers(tmp_path):
    from spacetime.ppo import PPOConfig

    with pytest.raises(InputError, match="hidden layers"):
        dws.write_warm_start(walk_checkpoint(), tmp_path / "out", PPOConfig(hidden_sizes=(64, 32)), {})
    assert not (tmp_path / "out").exists()

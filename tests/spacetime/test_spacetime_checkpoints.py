"""Checkpoints: exact restore of the learner, resuming a run, and refusing bad checkpoints."""
import functools
import json
import shutil

import gymnasium
import numpy as np
import pytest

from eemc.errors import InputError
from spacetime import checkpoints
from spacetime.ppo import PPOConfig, PPOLearner
from spacetime.training import train

CONFIG = PPOConfig(seed=3, num_iterations=2, samples_per_iteration=256, envs_per_worker=2,
                   num_epochs=2, minibatch_size=64, hidden_sizes=(16, 16), eval_every=1,
                   checkpoint_every=1, keep_checkpoints=2, learn_action_noise=True,
                   normalizer_skip=(0,))
FACTORIES = [functools.partial(gymnasium.make, "Pendulum-v1")] * 2


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    train(CONFIG, FACTORIES, folder, num_workers=0, progress=False, learner_threads=1,
          metadata={"env_name": "Pendulum-v1"})
    return folder


def _fresh_learner():
    return PPOLearner(CONFIG, 3, 1, np.array([-2.0]), np.array([2.0]))


def test_layout(run_dir):
    folder = checkpoints.resolve(run_dir)
    assert folder.name == "iter_000002"
    assert {p.name for p in folder.iterdir()} == {"manifest.json", "actor.keras", "critic.keras",
                                                   "state.npz", "policy.npz"}
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["trainer"]["iteration"] == 2 and manifest["trainer"]["total_samples"] == 512
    assert manifest["metadata"] == {"env_name": "Pendulum-v1"}
    assert manifest["config"]["hidden_sizes"] == [16, 16]
    assert not list(run_dir.glob("checkpoints/.tmp-*"))


def test_restores_the_learner_exactly(run_dir):
    learner = _fresh_learner()
    state = checkpoints.load_into(run_dir, learner, CONFIG)
    again = _fresh_learner()
    checkpoints.load_into(run_dir / "checkpoints" / "iter_000002", again, CONFIG)
    for a, b in zip(learner.actor.get_weights() + learner.critic.get_weights(),
                    again.actor.get_weights() + again.critic.get_weights()):
        np.testing.assert_array_equal(a, b)
    saved = np.load(run_dir / "checkpoints" / "iter_000002" / "state.npz", allow_pickle=False)
    for i, variable in enumerate(learner.actor_optimizer.variables):
        np.testing.assert_array_equal(variable.numpy(), saved[f"actor_opt_{i:03d}"])
    assert int(learner.actor_optimizer.iterations.numpy()) > 0  # Adam's step count came back
    np.testing.assert_array_equal(learner.normalizer.mean, saved["normalizer_mean"])
    assert learner.normalizer.count == 512
    assert state.iteration == 2 and state.rng_state is not None


def test_resume_continues_the_run(run_dir, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    result = train(CONFIG, FACTORIES, copy, num_workers=0, progress=False, resume_from=copy,
                   num_iterations=3, learner_threads=1)
    assert result["iteration"] == 3 and result["total_samples"] == 768
    rows = (copy / "log.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3"]
    kept = sorted(p.name for p in (copy / "checkpoints").glob("iter_*"))
    assert kept == ["iter_000002", "iter_000003"]


def test_policy_snapshot_acts_like_the_learner(run_dir):
    learner = _fresh_learner()
    checkpoints.load_into(run_dir, learner, CONFIG)
    snapshot = checkpoints.load_policy(run_dir)
    obs = np.random.default_rng(0).standard_normal((4, 3))
    np.testing.assert_allclose(snapshot.act(obs), learner.action_means(obs), rtol=1e-5, atol=1e-6)


def test_acting_needs_no_tensorflow(run_dir):
    """Playing reads policy.npz only: TensorFlow and PyBullet's GUI crash in one process."""
    import subprocess
    import sys

    code = ("import sys; from spacetime.checkpoints import load_policy; "
            f"p = load_policy({str(run_dir)!r}); p.act([[1.0, 0.0, 0.0]]); "
            "print('tensorflow' in sys.modules, 'keras' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          cwd=str(checkpoints.Path(checkpoints.__file__).resolve().parents[1]))
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "False"]


def test_corrupted_payload_is_refused(run_dir, tmp_path):
    copy = tmp_path / "bad"
    shutil.copytree(checkpoints.resolve(run_dir), copy)
    with open(copy / "actor.keras", "ab") as handle:
        handle.write(b"\0")
    with pytest.raises(InputError, match="sha256"):
        checkpoints.load_policy(copy)


def test_missing_and_mismatched_checkpoints(run_dir, tmp_path):
    with pytest.raises(InputError, match="not found"):
        checkpoints.resolve(tmp_path / "nothing")
    with pytest.raises(InputError, match="no manifest"):
        checkpoints.resolve(tmp_path)
    other = PPOConfig(**{**CONFIG.to_json(), "hidden_sizes": (8,)})
    learner = PPOLearner(other, 3, 1, np.array([-2.0]), np.array([2.0]))
    with pytest.raises(InputError, match="hidden layers"):
        checkpoints.load_into(run_dir, learner, other)


def test_a_warm_start_grows_the_inputs_for_a_pad(run_dir):
    """An unconditioned checkpoint warm-starts a PAD-conditioned learner (3 more inputs):
    whatever the PAD, the grown policy and critic act as the checkpoint's did."""
    original = _fresh_learner()
    checkpoints.load_weights(run_dir, original, CONFIG)
    grown = PPOLearner(CONFIG, 6, 1, np.array([-2.0]), np.array([2.0]))
    checkpoints.load_weights(run_dir, grown, CONFIG, grow_inputs=True)
    obs = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    for pad in ([0.0, 0.0, 0.0], [-0.6, -0.4, -0.3], [0.8, 0.5, 0.15]):
        conditioned = np.concatenate([obs, np.tile(np.float32(pad), (5, 1))], axis=1)
        np.testing.assert_allclose(grown.action_means(conditioned), original.action_means(obs),
                                   atol=1e-6)
        np.testing.assert_allclose(grown.values(conditioned), original.values(obs), atol=1e-5)
    np.testing.assert_array_equal(grown.normalizer.mean[3:], 0.0)
    np.testing.assert_array_equal(grown.normalizer.var[3:], 1.0)
    # an exact resume never grows, nor a warm start by another difference than 3 inputs
    with pytest.raises(InputError, match="observations of 3"):
        checkpoints.load_into(run_dir, PPOLearner(CONFIG, 6, 1, np.array([-2.0]), np.array([2.0])),
                              CONFIG)
    with pytest.raises(InputError, match="observations of 3"):
        checkpoints.load_weights(run_dir, PPOLearner(CONFIG, 5, 1, np.array([-2.0]), np.array([2.0])),
                                 CONFIG, grow_inputs=True)

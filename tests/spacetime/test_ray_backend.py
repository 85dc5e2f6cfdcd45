"""The ray backend (spacetime.ray_workers, a local two-worker Ray): the same episodes and the
same training as the local subprocess workers, and scripts/train_many.py."""
import functools
import json
from pathlib import Path

import gymnasium
import numpy as np
import pytest

ray = pytest.importorskip("ray")

from spacetime import launch  # noqa: E402
from spacetime.backends import make_vector_env  # noqa: E402

from repo_scripts import load_script  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    from spacetime.ray_workers import ensure_ray

    ensure_ray()
    yield
    ray.shutdown()


def _episodes(backend: str) -> np.ndarray:
    factories = [functools.partial(gymnasium.make, "Pendulum-v1") for _ in range(4)]
    rng = np.random.default_rng(0)
    rows = []
    with make_vector_env(factories, 2, backend) as venv:
        assert venv.num_envs == 4 and venv.num_workers == 2
        rows.append(venv.reset(seeds=[1, 2, 3, 4]))
        for _ in range(220):              # past Pendulum's 200-step limit: auto-resets
            result = venv.step(rng.uniform(-2, 2, (4, 1)))
            rows += [result.observations, result.rewards[:, None], result.final_observations,
                     result.truncated[:, None].astype(float)]
    return np.concatenate([r.reshape(4, -1) for r in rows], axis=1)


def test_ray_workers_step_the_same_episodes_as_local_ones():
    local, on_ray = _episodes("local"), _episodes("ray")
    np.testing.assert_array_equal(local, on_ray)
    with pytest.raises(ValueError, match="backend must be one of"):
        make_vector_env([functools.partial(gymnasium.make, "Pendulum-v1")], 1, "spark")


TINY = {"env_name": "Pendulum-v1", "env_args": {},
        "model_args": {"noise": 0.3, "hidden_sizes": [8, 8]},
        "train_args": {"iter_num": 2, "samples_per_iteration": 64, "envs_per_worker": 1,
                       "num_epochs": 1, "minibatch_size": 32, "eval_every": 1, "seed": 3}}


def _weights(run_dir: Path):
    from spacetime import checkpoints

    checkpoint = checkpoints.open_checkpoint(checkpoints.resolve(run_dir))
    return checkpoint.load_keras("actor.keras").get_weights(), checkpoint.manifest


def test_training_on_ray_is_training_locally(tmp_path):
    args_file = tmp_path / "pendulum.json"
    args_file.write_text(json.dumps(TINY))
    for backend in ("local", "ray"):
        launch.run_training(args_file, run_id=backend, workers=2, out=tmp_path, progress=False,
                            backend=backend)
    local, local_manifest = _weights(tmp_path / "local")
    on_ray, ray_manifest = _weights(tmp_path / "ray")
    assert ray_manifest["metadata"]["backend"] == "ray"
    assert local_manifest["trainer"]["total_samples"] == ray_manifest["trainer"]["total_samples"] == 128
    for a, b in zip(local, on_ray):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)
    with pytest.raises(Exception, match="--address"):
        launch.run_training(args_file, run_id="x", workers=1, out=tmp_path, progress=False,
                            address="auto")


def test_train_many_runs_each_file_and_resumes(tmp_path, capsys):
    train_many = load_script("scripts/train_many.py")
    files = []
    for name in ("pendulum_a", "pendulum_b"):
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({**TINY, "train_args": {**TINY["train_args"], "iter_num": 1}}))
        files.append(str(path))
    out = tmp_path / "runs"
    assert train_many.main(files + ["--out", str(out)]) == 0
    first = capsys.readouterr().out
    assert "pendulum_a: from scratch" in first and "pendulum_b: stopped at iteration 1" in first
    assert train_many.main(files + ["--out", str(out), "--iters", "2"]) == 0
    again = capsys.readouterr().out
    assert f"pendulum_a: resuming {out / 'pendulum_a'}" in again
    assert "pendulum_a: stopped at iteration 2 after 128 samples" in again
    assert train_many.main([files[0], files[0], "--out", str(out)]) == 2
    assert "two arguments files are named 'pendulum_a'" in capsys.readouterr().err

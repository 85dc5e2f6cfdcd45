"""Rollout workers in subprocesses behave like the same environments stepped in-process."""
import functools

import gymnasium
import numpy as np
import pytest

from spacetime.workers import VectorEnv, WorkerError


def _factories(n):
    return [functools.partial(gymnasium.make, "Pendulum-v1") for _ in range(n)]


def _run(num_workers):
    with VectorEnv(_factories(3), num_workers) as vec:
        obs = [vec.reset(seeds=[1, 2, 3])]
        rng = np.random.default_rng(0)
        ends = 0
        for _ in range(205):  # past Pendulum's 200-step time limit: auto-reset happens
            result = vec.step(rng.uniform(-3, 3, size=(3, 1)))  # beyond ±2: clipped
            obs.append(result.observations)
            ends += int(result.truncated.sum())
            if result.truncated.any():
                assert np.isfinite(result.episode_returns[result.truncated]).all()
                assert (result.episode_lengths[result.truncated] == 200).all()
                assert np.abs(result.final_observations[result.truncated]).sum() > 0
        return np.stack(obs), ends


def test_subprocesses_match_in_process():
    local, ends_local = _run(0)
    remote, ends_remote = _run(2)
    np.testing.assert_allclose(local, remote)
    assert ends_local == ends_remote == 3


def _broken_env():
    raise RuntimeError("cannot build this environment")


def test_worker_failure_is_reported():
    with pytest.raises(WorkerError, match="cannot build this environment"):
        VectorEnv([_broken_env, _broken_env], num_workers=2)

"""Rollout workers: many gymnasium environments stepped in lock-step, in subprocesses.

:class:`VectorEnv` holds ``num_envs`` environments split over ``num_workers``
processes (``num_workers=0`` steps them in this process, for tests and
debugging).  The learner sends one batch of actions, every worker steps its
environments and answers with one batch of results, so the policy runs once
per control step for all environments together (batched inference, thesis
§5.7.3: "the number of environments that will be initialized and used to train
the policy in parallel").

Conventions
-----------
- Observations come back as float32 arrays (num_envs, obs_dim); rewards
  (num_envs,) float64; ``terminated``/``truncated`` (num_envs,) bool, with
  gymnasium's meaning (terminated: a terminal state, value 0 afterwards;
  truncated: cut by a time limit, the episode could have gone on).
- Environments reset themselves when an episode ends.  The observation
  returned for such an environment is the *first* of the next episode; the
  last observation of the finished one is in ``final_observations`` (needed
  to bootstrap truncated episodes).
- Actions are clipped to the action space's bounds before ``env.step``; the
  learner keeps the unclipped sample for its log-probabilities.
- Workers are started with the ``spawn`` method (a fresh interpreter): the
  learner process holds TensorFlow threads that must not be forked.  Each
  worker limits itself to one BLAS/OpenMP thread so N workers use N cores.

Environment factories must be picklable (module-level functions or
``functools.partial`` of them), e.g. ``partial(gymnasium.make, "Pendulum-v1")``.

This is the ``"local"`` backend of :func:`spacetime.backends.make_vector_env`; the
``"ray"`` one (:mod:`spacetime.ray_workers`) runs the same :class:`EnvGroup` on Ray actors.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

EnvFactory = Callable[[], Any]

THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                   "TF_NUM_INTRAOP_THREADS", "TF_NUM_INTEROP_THREADS")
"""Thread-count variables every worker sets to 1 (N workers use N cores)."""


@dataclass(frozen=True)
class StepResult:
    """One lock-step of all environments (shapes in the module docstring)."""

    observations: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_observations: np.ndarray
    """(num_envs, obs_dim): last observation of an episode that just ended; zeros elsewhere."""
    episode_returns: np.ndarray
    """(num_envs,) undiscounted return of an episode that just ended; NaN elsewhere."""
    episode_lengths: np.ndarray
    """(num_envs,) steps of an episode that just ended; 0 elsewhere."""


class EnvGroup:
    """Environments of one worker, stepped sequentially, with auto-reset and episode sums."""

    def __init__(self, factories: Sequence[EnvFactory]):
        self.envs = [factory() for factory in factories]
        self.returns = np.zeros(len(self.envs))
        self.lengths = np.zeros(len(self.envs), dtype=np.int64)
        self.reset_options: dict | None = None
        space = self.envs[0].action_space
        self.low = np.asarray(getattr(space, "low", -np.inf), dtype=np.float64)
        self.high = np.asarray(getattr(space, "high", np.inf), dtype=np.float64)

    def reset(self, seeds: Sequence[int | None], options: dict | None) -> np.ndarray:
        self.reset_options = options
        self.returns[:] = 0.0
        self.lengths[:] = 0
        return np.stack([np.asarray(env.reset(seed=seed, options=options)[0], dtype=np.float32)
                         for env, seed in zip(self.envs, seeds)])

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, ...]:
        num = len(self.envs)
        obs = [None] * num
        rewards = np.zeros(num)
        terminated = np.zeros(num, dtype=bool)
        truncated = np.zeros(num, dtype=bool)
        finals = [None] * num
        ep_returns = np.full(num, np.nan)
        ep_lengths = np.zeros(num, dtype=np.int64)
        clipped = np.clip(np.asarray(actions, dtype=np.float64), self.low, self.high)
        for i, env in enumerate(self.envs):
            ob, reward, term, trunc, _ = env.step(clipped[i].astype(np.float32))
            ob = np.asarray(ob, dtype=np.float32)
            rewards[i] = reward
            terminated[i] = term
            truncated[i] = trunc and not term
            self.returns[i] += reward
            self.lengths[i] += 1
            finals[i] = np.zeros_like(ob)
            if term or trunc:
                finals[i] = ob
                ep_returns[i] = self.returns[i]
                ep_lengths[i] = self.lengths[i]
                self.returns[i] = 0.0
                self.lengths[i] = 0
                ob = np.asarray(env.reset(options=self.reset_options)[0], dtype=np.float32)
            obs[i] = ob
        return (np.stack(obs), rewards, terminated, truncated, np.stack(finals),
                ep_returns, ep_lengths)

    def call(self, name: str, args: tuple, kwargs: dict) -> list:
        return [getattr(env.unwrapped, name)(*args, **kwargs) for env in self.envs]

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _worker_main(connection, factories: Sequence[EnvFactory]) -> None:
    """Subprocess loop: build the environments, then serve commands until "close"."""
    for name in THREAD_ENV_VARS:
        os.environ[name] = "1"
    group = None
    try:
        group = EnvGroup(factories)
        connection.send(("ok", None))
        while True:
            command, payload = connection.recv()
            if command == "step":
                connection.send(("ok", group.step(payload)))
            elif command == "reset":
                connection.send(("ok", group.reset(*payload)))
            elif command == "call":
                connection.send(("ok", group.call(*payload)))
            elif command == "close":
                connection.send(("ok", None))
                break
            else:
                raise ValueError(f"unknown worker command {command!r}")
    except (KeyboardInterrupt, EOFError, BrokenPipeError):
        pass
    except BaseException:  # report the worker's failure to the learner, then exit
        try:
            connection.send(("error", traceback.format_exc()))
        except (BrokenPipeError, OSError):
            pass
    finally:
        if group is not None:
            group.close()


class WorkerError(RuntimeError):
    """A rollout worker failed; the message carries the worker's traceback."""


class VectorEnv:
    """``num_envs`` environments over ``num_workers`` subprocesses (0: in this process).

    Environment ``i`` is built by ``factories[i]``.  Use as a context manager
    or call :meth:`close`.
    """

    def __init__(self, factories: Sequence[EnvFactory], num_workers: int):
        if not factories:
            raise ValueError("a VectorEnv needs at least one environment factory")
        self.num_envs = len(factories)
        self.num_workers = max(0, min(int(num_workers), self.num_envs))
        self._closed = False
        if self.num_workers == 0:
            self._local = EnvGroup(factories)
            self._slices = [slice(0, self.num_envs)]
            self._connections = []
            self._processes = []
            probe = self._local.envs[0]
        else:
            self._local = None
            bounds = np.linspace(0, self.num_envs, self.num_workers + 1).round().astype(int)
            self._slices = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
            context = mp.get_context("spawn")
            self._connections, self._processes = [], []
            for part in self._slices:
                parent, child = context.Pipe()
                process = context.Process(target=_worker_main, args=(child, list(factories[part])),
                                          daemon=True)
                process.start()
                child.close()
                self._connections.append(parent)
                self._processes.append(process)
            for connection in self._connections:
                self._receive(connection)
            probe = factories[0]()
        self.observation_space = probe.observation_space
        self.action_space = probe.action_space
        if self._local is None:
            probe.close()

    # ------------------------------------------------------------ plumbing
    def _receive(self, connection):
        try:
            status, payload = connection.recv()
        except EOFError:
            raise WorkerError("a rollout worker exited unexpectedly") from None
        if status == "error":
            raise WorkerError(f"a rollout worker failed:\n{payload}")
        return payload

    def _broadcast(self, command: str, payloads: Sequence[Any]) -> list:
        if self._local is not None:
            return [getattr(self._local, command)(*payloads[0])
                    if command != "step" else self._local.step(payloads[0])]
        for connection, payload in zip(self._connections, payloads):
            connection.send((command, payload))
        return [self._receive(connection) for connection in self._connections]

    # ------------------------------------------------------------- the API
    def reset(self, seeds: Sequence[int | None] | None = None,
              options: dict | None = None) -> np.ndarray:
        """Reset every environment; returns observations (num_envs, obs_dim).

        ``seeds`` (num_envs,) seeds each environment's RNG (None keeps it);
        ``options`` is passed to every ``env.reset`` and reused by auto-resets.
        """
        seeds = [None] * self.num_envs if seeds is None else list(seeds)
        if len(seeds) != self.num_envs:
            raise ValueError(f"got {len(seeds)} seeds for {self.num_envs} environments")
        parts = self._broadcast("reset", [(seeds[part], options) for part in self._slices])
        return np.concatenate(parts, axis=0)

    def step(self, actions: np.ndarray) -> StepResult:
        """Step every environment with actions (num_envs, act_dim)."""
        actions = np.asarray(actions)
        parts = self._broadcast("step", [actions[part] for part in self._slices])
        fields = [np.concatenate([p[k] for p in parts], axis=0) for k in range(7)]
        return StepResult(*fields)

    def call(self, name: str, *args, **kwargs) -> list:
        """Call ``env.unwrapped.<name>(*args, **kwargs)`` in every environment; results in order."""
        parts = self._broadcast("call", [(name, args, kwargs)] * len(self._slices))
        return [result for part in parts for result in part]

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._local is not None:
            self._local.close()
            return
        for connection in self._connections:
            try:
                connection.send(("close", None))
                connection.recv()
            except (BrokenPipeError, EOFError, OSError):
                pass
        for process in self._processes:
            process.join(timeout=10)
            if process.is_alive():
                process.terminate()

    def __enter__(self) -> "VectorEnv":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

"""Rollout workers on Ray actors: :class:`RayVectorEnv`, the ``"ray"`` backend of
:func:`spacetime.backends.make_vector_env`.

Each worker is a Ray actor holding one :class:`spacetime.workers.EnvGroup` (the same
environments, auto-reset and episode sums as a local subprocess worker), so for the same
factories, seeds and layout the episodes are those of :class:`spacetime.workers.VectorEnv`.
The actors need one CPU each.  Ray is an optional extra (``pip install -e .[ray]``):
importing this module without it raises an :class:`eemc.errors.InputError` that says so.

``address`` None starts (or joins) a Ray on this machine, ``ray.init()``; a cluster's
address (``"ray://head:10001"``, ``"auto"``) puts the workers there.  Environment
factories and their modules must be importable where the actors run.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from eemc import parallel
from eemc.errors import InputError
from spacetime.workers import THREAD_ENV_VARS, EnvFactory, EnvGroup, StepResult, WorkerError

try:
    import ray
except ImportError:  # pragma: no cover - the message is the point
    raise InputError("the ray backend needs Ray: pip install -e .[ray]") from None


def ensure_ray(address: str | None = None) -> None:
    """Start or join Ray once per process (quiet, no dashboard), its workers' numerical
    libraries on one thread each (:func:`eemc.parallel.ensure_ray`)."""
    parallel.ensure_ray(address, {name: "1" for name in THREAD_ENV_VARS})


@ray.remote(num_cpus=1)
class _RayEnvGroup:
    """One rollout worker: an :class:`EnvGroup` in a Ray actor."""

    def __init__(self, factories: Sequence[EnvFactory]):
        self.group = EnvGroup(factories)

    def reset(self, seeds, options):
        return self.group.reset(seeds, options)

    def step(self, actions):
        return self.group.step(actions)

    def call(self, name, args, kwargs):
        return self.group.call(name, args, kwargs)

    def close(self) -> None:
        self.group.close()


class RayVectorEnv:
    """``num_envs`` environments over ``num_workers`` Ray actors (at least one); the interface
    of :class:`spacetime.workers.VectorEnv`."""

    def __init__(self, factories: Sequence[EnvFactory], num_workers: int,
                 address: str | None = None):
        if not factories:
            raise ValueError("a VectorEnv needs at least one environment factory")
        ensure_ray(address)
        self.num_envs = len(factories)
        self.num_workers = max(1, min(int(num_workers), self.num_envs))
        bounds = np.linspace(0, self.num_envs, self.num_workers + 1).round().astype(int)
        self._slices = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
        self._actors = [_RayEnvGroup.remote(list(factories[part])) for part in self._slices]
        self._closed = False
        probe = factories[0]()
        self.observation_space = probe.observation_space
        self.action_space = probe.action_space
        probe.close()

    def _gather(self, calls) -> list:
        try:
            return ray.get(list(calls))
        except ray.exceptions.RayError as exc:
            raise WorkerError(f"a Ray rollout worker failed:\n{exc}") from None

    def reset(self, seeds: Sequence[int | None] | None = None,
              options: dict | None = None) -> np.ndarray:
        """As :meth:`spacetime.workers.VectorEnv.reset`."""
        seeds = [None] * self.num_envs if seeds is None else list(seeds)
        if len(seeds) != self.num_envs:
            raise ValueError(f"got {len(seeds)} seeds for {self.num_envs} environments")
        parts = self._gather(actor.reset.remote(seeds[part], options)
                             for actor, part in zip(self._actors, self._slices))
        return np.concatenate(parts, axis=0)

    def step(self, actions: np.ndarray) -> StepResult:
        """As :meth:`spacetime.workers.VectorEnv.step`."""
        actions = np.asarray(actions)
        parts = self._gather(actor.step.remote(actions[part])
                             for actor, part in zip(self._actors, self._slices))
        return StepResult(*[np.concatenate([p[k] for p in parts], axis=0) for k in range(7)])

    def call(self, name: str, *args: Any, **kwargs: Any) -> list:
        """As :meth:`spacetime.workers.VectorEnv.call`."""
        parts = self._gather(actor.call.remote(name, args, kwargs) for actor in self._actors)
        return [result for part in parts for result in part]

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            ray.get([actor.close.remote() for actor in self._actors])
        except ray.exceptions.RayError:
            pass
        for actor in self._actors:
            ray.kill(actor)

    def __enter__(self) -> "RayVectorEnv":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

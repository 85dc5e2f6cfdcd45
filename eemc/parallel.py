"""Worker processes: the one helper that maps a function over tasks in order, on local
processes or on Ray (:data:`BACKENDS`)."""
from __future__ import annotations

import concurrent.futures
import multiprocessing
from typing import Callable, Iterator, Sequence

from eemc.errors import InputError

BACKENDS: tuple[str, ...] = ("local", "ray")
"""Where :func:`process_map` runs its tasks: spawned local processes (the default), or Ray
tasks (``pip install -e .[ray]``; a local Ray by default, a cluster by address)."""


def process_map(function: Callable, tasks: Sequence, jobs: int, *, chunksize: int = 1,
                initializer: Callable | None = None, initargs: tuple = (),
                backend: str = "local", address: str | None = None) -> Iterator:
    """``function(task)`` for every task, in order, over ``jobs`` worker processes (in this
    process when ``jobs`` <= 1 or there is at most one task).

    Workers are spawned, not forked: the parent may hold threads (tqdm, a GUI,
    TensorFlow).  ``initializer(*initargs)`` runs once in each worker (or here) before
    its first task.  ``function`` and the tasks must be picklable.

    ``backend`` "ray": each task is a Ray task of one CPU (``jobs`` CPUs for a Ray started
    here; ``address`` joins a running one, e.g. a cluster's ``"ray://head:10001"``, whose
    CPUs decide); ``function``'s module must be importable where the tasks run.  The
    results are those of the local backend, in the same order.
    """
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {', '.join(BACKENDS)}, not {backend!r}")
    if backend == "ray":
        yield from _ray_map(function, tasks, jobs, initializer, initargs, address)
        return
    if jobs <= 1 or len(tasks) <= 1:
        if initializer is not None:
            initializer(*initargs)
        yield from map(function, tasks)
        return
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=context, initializer=initializer,
                                                initargs=initargs) as pool:
        yield from pool.map(function, tasks, chunksize=chunksize)


def ensure_ray(address: str | None = None, env_vars: dict[str, str] | None = None,
               num_cpus: int | None = None) -> bool:
    """Start or join Ray once per process (quiet, no dashboard); True when this call
    started it.  ``env_vars`` are set in every Ray worker.  InputError without Ray."""
    try:
        import ray
    except ImportError:
        raise InputError("the ray backend needs Ray: pip install -e .[ray]") from None
    if ray.is_initialized():
        return False
    ray.init(address=address, include_dashboard=False, log_to_driver=False,
             num_cpus=None if address is not None else num_cpus,
             runtime_env={"env_vars": dict(env_vars or {})})
    return True


_INITIALISED: set = set()
"""In a Ray worker process: the (initializer, initargs) that have run there."""


def _ray_task(function: Callable, task, initializer: Callable | None, initargs: tuple):
    if initializer is not None:
        key = (initializer.__module__, initializer.__qualname__, repr(initargs))
        if key not in _INITIALISED:
            initializer(*initargs)
            _INITIALISED.add(key)
    return function(task)


def _ray_map(function: Callable, tasks: Sequence, jobs: int, initializer, initargs,
             address: str | None) -> Iterator:
    started = ensure_ray(address, num_cpus=max(int(jobs), 1))
    import ray

    remote = ray.remote(num_cpus=1)(_ray_task)
    try:
        refs = [remote.remote(function, task, initializer, initargs) for task in tasks]
        for ref in refs:
            yield ray.get(ref)
    finally:
        if started:
            ray.shutdown()

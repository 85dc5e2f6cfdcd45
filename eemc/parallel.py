"""Worker processes: the one helper that maps a function over tasks in order."""
from __future__ import annotations

import concurrent.futures
import multiprocessing
from typing import Callable, Iterator, Sequence


def process_map(function: Callable, tasks: Sequence, jobs: int, *, chunksize: int = 1,
                initializer: Callable | None = None, initargs: tuple = ()) -> Iterator:
    """``function(task)`` for every task, in order, over ``jobs`` worker processes (in this
    process when ``jobs`` <= 1 or there is at most one task).

    Workers are spawned, not forked: the parent may hold threads (tqdm, a GUI,
    TensorFlow).  ``initializer(*initargs)`` runs once in each worker (or here) before
    its first task.  ``function`` and the tasks must be picklable.
    """
    if jobs <= 1 or len(tasks) <= 1:
        if initializer is not None:
            initializer(*initargs)
        yield from map(function, tasks)
        return
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=context, initializer=initializer,
                                                initargs=initargs) as pool:
        yield from pool.map(function, tasks, chunksize=chunksize)



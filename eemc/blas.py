"""numpy's BLAS threads: the one helper that keeps small matrix products on one thread."""
from __future__ import annotations

import contextlib


def single_threaded_blas() -> contextlib.AbstractContextManager:
    """A context in which numpy's BLAS uses one thread (a no-op without threadpoolctl).

    Small matrix products (a policy's actor in a control loop, a rollout's networks)
    are fastest on one thread: with OpenBLAS's default pool the actor's products took
    6-25 ms instead of 0.3 ms on two busy cores (the threads wait for each other), and
    BLAS threads spinning in a learner compete with the rollout workers for their
    cores.  Run control loops and rollouts inside this context.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")

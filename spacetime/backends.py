"""Where the rollout workers run: :func:`make_vector_env` picks the backend.

``"local"`` (the default) runs the workers as subprocesses of this machine
(:class:`spacetime.workers.VectorEnv`); ``"ray"`` runs each worker as a Ray actor
(:class:`spacetime.ray_workers.RayVectorEnv`, the optional ``ray`` extra), on this machine
(``ray.init()``) or on a cluster (``address``).  Both step the same worker code
(:class:`spacetime.workers.EnvGroup`) in the same layout, so the same seeds give the same
episodes.
"""
from __future__ import annotations

from typing import Sequence

from spacetime.workers import EnvFactory, VectorEnv

BACKENDS = ("local", "ray")
"""Where the rollout workers run: subprocesses here, or Ray actors."""


def make_vector_env(factories: Sequence[EnvFactory], num_workers: int, backend: str = "local",
                    address: str | None = None):
    """A :class:`VectorEnv` (``backend`` "local") or a
    :class:`spacetime.ray_workers.RayVectorEnv` ("ray", on the cluster at ``address``, or a
    local Ray started for it when None); the same interface."""
    if backend == "local":
        if address is not None:
            raise ValueError("an address is for the ray backend")
        return VectorEnv(factories, num_workers)
    if backend == "ray":
        from spacetime.ray_workers import RayVectorEnv

        return RayVectorEnv(factories, num_workers, address=address)
    raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, not {backend!r}")

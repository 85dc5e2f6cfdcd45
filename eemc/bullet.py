"""The PyBullet process: importing ``pybullet`` without its banner and keeping its C-level
printf off stdout.

The bottom layer (docs/architecture.md): the simulation (:mod:`eemc.sim`) and the
inverse kinematics (:mod:`eemc.synthesis.ik`) both start PyBullet instances, and
neither may import the other for it.  :mod:`eemc.sim.scene` re-exports both helpers.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import sys

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def native_stdout_silenced():
    """Send C-level stdout to /dev/null for the block.

    PyBullet prints its build time on import and URDF warnings on load with
    printf; they would corrupt machine-readable output such as ``--json``.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        _LIBC.fflush(None)  # C stdio buffers what it printed; drop it while fd 1 is /dev/null
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def import_pybullet():
    """The ``pybullet`` module, imported without its stdout banner."""
    if "pybullet" not in sys.modules:
        with native_stdout_silenced():
            import pybullet  # noqa: F401
    return sys.modules["pybullet"]

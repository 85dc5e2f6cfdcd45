"""Shared fixtures. Tests never read ../shared: real clips live under tests/fixtures/."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.fixture(scope="session")
def deepmimic_walk_path() -> Path:
    """pybullet_data's humanoid3d_walk.txt (ships with the pybullet wheel)."""
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "data" / "motions" / "humanoid3d_walk.txt"


@pytest.fixture(scope="session")
def deepmimic_walk(deepmimic_walk_path):
    from eemc.motion import load_motion

    return load_motion(deepmimic_walk_path)


@pytest.fixture(scope="module")
def xvfb_display():
    """A private Xvfb server for the module's tests; its display name (":N").

    See :func:`gui.unattended.start_xvfb` (1280x720, a random high display number).
    """
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    from gui.unattended import start_xvfb, stop_xvfb

    try:
        server, display = start_xvfb()
    except RuntimeError as exc:
        pytest.fail(str(exc))
    yield display
    stop_xvfb(server)

"""Shared fixtures. Tests never read ../shared: real clips live under tests/fixtures/."""
from __future__ import annotations

import os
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

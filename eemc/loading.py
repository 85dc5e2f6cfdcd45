"""Load any motion a user can hand us: DeepMimic motion JSON or BVH (converted on load)."""
from __future__ import annotations

import os
from pathlib import Path

from eemc.errors import InputError
from eemc.motion import Motion, load_motion

MOTION_SUFFIXES = (".json", ".txt")
BVH_SUFFIXES = (".bvh",)


def load_any_motion(path: str | os.PathLike) -> Motion:
    """A humanoid3d Motion from a DeepMimic file (.json/.txt) or a BVH file (retargeted).

    Raises:
        InputError: unknown file type, missing file, or invalid content.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.exists():
        raise InputError("file not found", path)
    if suffix in BVH_SUFFIXES:
        from eemc.retarget import bvh_file_to_motion

        return bvh_file_to_motion(path)
    if suffix in MOTION_SUFFIXES:
        return load_motion(path)
    raise InputError(f"unknown file type {suffix or '(none)'}; expected a DeepMimic motion "
                     "(.json, .txt) or a BVH file (.bvh)", path)

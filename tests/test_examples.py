"""Every script in examples/ runs, in a subprocess, on the small fixture inputs.

The edit and game-loop examples need the trained PAD -> LMA generators
(models/generators/).  Where they are not in the checkout, those examples run
with the shipped generator replaced by a stub (the baseline's mean features
scaled by the target's mean PAD), so the example code is still exercised;
with the models present they run for real."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures" / "bandai"
GENERATORS_PRESENT = (ROOT / "models" / "generators" / "ae").is_dir() and \
    (ROOT / "models" / "generators" / "direct").is_dir()

STUB = """
import runpy, sys
import numpy as np
import eemc.synthesis.lma_target as lma_target
from eemc.lma import LMAConfig, extract_lma_features
from eemc.motion import load_motion
mean = extract_lma_features(load_motion({baseline!r}), LMAConfig()).mean(axis=0)
lma_target.default_generator = lambda pad, method: mean * (1.0 + 0.15 * float(np.mean(pad)))
sys.argv = {argv!r}
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def run_example(name: str, *args: str, needs_generators: bool = False) -> subprocess.CompletedProcess:
    script = str(ROOT / "examples" / name)
    if needs_generators and not GENERATORS_PRESENT:
        code = STUB.format(baseline=str(ROOT / "data" / "motions" / "bandai_walk_neutral.json"),
                           argv=[script, *args])
        command = [sys.executable, "-c", code]
    else:
        command = [sys.executable, script, *args]
    # cwd elsewhere: the examples must find the package and data from their own location.
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=ROOT.parent,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin",
                                 "OMP_NUM_THREADS": "1"})
    assert result.returncode == 0, result.stderr[-3000:]
    return result


def test_classify_bvh():
    result = run_example("classify_bvh.py", str(FIXTURES / "dataset-1_walk_sad_001.bvh"))
    assert "closest emotion: Sad" in result.stdout


def test_classify_bvh_bad_file(tmp_path):
    (tmp_path / "x.bvh").write_text("not a bvh")
    result = subprocess.run([sys.executable, str(ROOT / "examples" / "classify_bvh.py"),
                             str(tmp_path / "x.bvh")], capture_output=True, text=True, timeout=300)
    assert result.returncode == 2 and result.stderr.startswith("error:")


def test_edit_to_blender(tmp_path):
    output = tmp_path / "sad.bvh"
    result = run_example("edit_to_blender.py", str(FIXTURES / "converted" / "dataset-1_walk_normal_001.json"),
                         "sad", "-o", str(output), needs_generators=True)
    assert "wrote" in result.stdout
    from eemc.bvh import read_bvh
    from eemc.export import humanoid_bvh_to_motion

    motion = humanoid_bvh_to_motion(read_bvh(output), output)
    from eemc.motion import load_motion

    baseline = load_motion(FIXTURES / "converted" / "dataset-1_walk_normal_001.json")
    # Sad is slower: the edit keeps its own tempo (more frames at the same rate).
    assert motion.num_frames > baseline.num_frames


def test_game_loop():
    result = run_example("game_loop.py", "--seconds", "1", "--fps", "20", needs_generators=True)
    assert "20 frames at 20 fps" in result.stdout and "Sad -> Happy" in result.stdout

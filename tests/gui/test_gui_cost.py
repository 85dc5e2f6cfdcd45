"""benchmarks/gui_cost.py: what the PyBullet GUI window costs by itself."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from repo_scripts import load_script

REPO = Path(__file__).resolve().parents[2]


def test_percentiles_of_known_values():
    line = load_script("benchmarks/gui_cost.py").percentiles([float(v) for v in range(100, 0, -1)])
    assert line == "median 50.5 ms, p90 91.0, p99 100.0, max 100.0"


def test_thread_ticks_name_this_thread():
    threads = load_script("benchmarks/gui_cost.py").thread_ticks()
    assert threads and all(ticks >= 0 for _, ticks in threads.values())


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Xvfb (apt-get install xvfb)")
def test_it_runs_in_its_own_xvfb():
    # a child process: one PyBullet GUI per process, and none in the test process
    done = subprocess.run([sys.executable, str(REPO / "benchmarks" / "gui_cost.py"), "--seconds", "0.5",
                           "--frames", "5"], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = [line for line in done.stdout.splitlines() if line.startswith("  ")]
    assert len(lines) == 3
    assert lines[0].startswith("  idle 0.5 s, cores used by the threads PyBullet started: ")
    assert lines[1].startswith("  5 frames at 30 Hz, 4 commands each: median ")

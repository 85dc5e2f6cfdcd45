"""``python main.py``: the viewer entry point, headless, without a display, and under Xvfb."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from eemc.sim.playback import VIEWER_HINT
from main import build_parser  # pyproject's pythonpath puts the repo root on sys.path

REPO = Path(__file__).resolve().parent.parent
MAIN = REPO / "main.py"

PLAY_ONLY_CLI = ("import sys, eemc.cli as cli; cli.VERBS = {'play': cli.VERBS['play']}; "
                 "sys.exit(cli.main(sys.argv[1:]))")


def run(args: list[str], env_changes: dict[str, str | None], timeout: float = 120):
    env = dict(os.environ)
    for key, value in env_changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return subprocess.run([sys.executable, *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_default_mocap_is_the_bundled_neutral_walk():
    args = build_parser().parse_args([])
    assert Path(args.mocap) == REPO / "data" / "motions" / "bandai_walk_neutral.json"
    assert not args.headless


def test_without_display_asks_for_headless(deepmimic_walk_path):
    result = run([str(MAIN), "--mocap", str(deepmimic_walk_path)], {"DISPLAY": None})
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith("error: ") and "--headless" in lines[-1] and "DISPLAY" in lines[-1]
    assert "Traceback" not in result.stderr


def test_headless_plays_and_summarises(deepmimic_walk_path):
    result = run([str(MAIN), "--mocap", str(deepmimic_walk_path), "--headless", "--seconds", "3"],
                 {"DISPLAY": None})
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"played {deepmimic_walk_path} (headless): 3.00 s, 2 cycles")


def test_headless_prints_the_same_readings_on_every_run():
    """The engine's clock is the tick schedule, not the wall clock, and every classifier
    batch is reported before the final prediction: same input, same printed result."""
    outputs = []
    for _ in range(3):
        result = run([str(MAIN), "--headless"], {"DISPLAY": None})
        assert result.returncode == 0, result.stderr
        outputs.append([line for line in result.stdout.splitlines() if line.startswith("emotion")])
    assert len(outputs[0]) == 2                       # the latest batch and the whole animation
    assert outputs[1] == outputs[0] and outputs[2] == outputs[0]
    assert "-0.00" not in "".join(outputs[0])


def test_missing_mocap_is_one_line_error(tmp_path):
    missing = tmp_path / "nope.json"
    result = run([str(MAIN), "--mocap", str(missing), "--headless"], {})
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == f"error: {missing}: file not found"


def test_gui_viewer_runs_under_xvfb(xvfb_display, deepmimic_walk_path):
    result = run([str(MAIN), "--mocap", str(deepmimic_walk_path), "--seconds", "3"],
                 {"DISPLAY": xvfb_display})
    assert result.returncode == 0, result.stderr[-2000:]
    # Real-time pacing: 3 s of a 1.27 s loop is two completed cycles.
    assert result.stdout.startswith(f"played {deepmimic_walk_path} (gui): 3.00 s, 2 cycles")


def test_gui_play_json_keeps_stdout_clean(xvfb_display, deepmimic_walk_path):
    result = run(["-c", PLAY_ONLY_CLI, "play", str(deepmimic_walk_path), "--seconds", "2",
                  "--json", "--compare", str(deepmimic_walk_path)], {"DISPLAY": xvfb_display})
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads(result.stdout)  # the GUI's printf noise must not reach stdout
    assert summary["mode"] == "gui"
    assert summary["seconds"] == pytest.approx(2.0)
    assert summary["ticks"] >= 2  # a loaded machine renders the window slowly


def test_closing_the_viewer_window_ends_playback_cleanly(xvfb_display, deepmimic_walk_path):
    if shutil.which("xdotool") is None:
        pytest.skip("xdotool is not installed (apt-get install xdotool)")
    env = {**os.environ, "DISPLAY": xvfb_display}
    viewer = subprocess.Popen([sys.executable, str(MAIN), "--mocap", str(deepmimic_walk_path)],
                              cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    watchdog = threading.Timer(180, viewer.kill)  # readline below must not block forever
    watchdog.start()
    try:
        # main.py prints its hint on stderr once the scene is loaded and playing.
        lines = []
        while not lines or lines[-1].strip() != VIEWER_HINT:
            line = viewer.stderr.readline()  # PyBullet's own chatter comes first
            assert line, "the viewer ended before playing: " + "".join(lines[-20:])
            lines.append(line)
        window = subprocess.run(["xdotool", "search", "--name", "Bullet Physics"], env=env,
                                capture_output=True, text=True, check=True).stdout.split()[0]
        time.sleep(1.0)  # let it play
        # PyBullet's viewer quits on Escape (Xvfb has no window manager to ask).
        subprocess.run(["xdotool", "key", "--window", window, "Escape"], env=env, check=True)
        out, err = viewer.communicate(timeout=60)
    finally:
        watchdog.cancel()
        if viewer.poll() is None:
            viewer.kill()
            viewer.wait()
    assert viewer.returncode == 0, err[-2000:]
    assert out.startswith(f"played {deepmimic_walk_path} (gui): ")

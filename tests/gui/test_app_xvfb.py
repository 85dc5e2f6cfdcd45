"""The application under Xvfb: both windows open, the widgets drive the engine, the motion
changes, and closing either window exits cleanly (thesis §4.4.2, §5.7.2); the controls of
issue 20 (PAD view, File menu actions, method selector, compare, reset, pause) do what
they say.

The widget scenario runs once, in a child process (``tests/gui/app_driver.py`` with the
steps of ``tests/gui/control_steps.py``): the app's own Tk main thread executes every
step, real X clicks and keys go through xdotool, and the child writes what it saw to a
JSON file that the tests here check.  Set ``EEMC_SAVE_SCREENSHOT=1`` to refresh
``docs/app_screenshot.png``.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from eemc.emotions import PRESETS
from eemc.sim.playback import VIEWER_HINT

REPO = Path(__file__).resolve().parents[2]
DRIVER = Path(__file__).resolve().parent / "app_driver.py"
MAIN = REPO / "main.py"
SCREENSHOT = REPO / "docs" / "app_screenshot.png"

pytestmark = pytest.mark.skipif(shutil.which("Xvfb") is None or shutil.which("xdotool") is None,
                                reason="needs Xvfb and xdotool (apt-get install xvfb xdotool)")


@pytest.fixture(scope="module")
def driven(xvfb_display, tmp_path_factory):
    """The driver's result (a dict) and its folder, from one run of the whole scenario."""
    folder = tmp_path_factory.mktemp("driver")
    result_path, shot = folder / "result.json", folder / "shot.png"
    env = {**os.environ, "DISPLAY": xvfb_display}
    child = subprocess.run([sys.executable, str(DRIVER), str(result_path), "--screenshot", str(shot)],
                           cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    result = json.loads(result_path.read_text())
    assert child.returncode == 0, (result.get("error"), child.stderr[-3000:])
    assert "Traceback" not in child.stderr
    return result, folder


def test_widgets_drive_the_running_app(driven):
    result, folder = driven
    shot = folder / "shot.png"

    # Fig. 4.8's loading notice, no control usable until the models are loaded; but the
    # motion file already plays (it does not wait for the models) ...
    loading = result["loading"]
    assert loading["label_shown"] and "Loading" in loading["label"]
    assert not loading["confirm_enabled"] and not loading["presets_enabled"]
    assert loading["slider_state"] == "disabled"
    assert loading["state_line"].startswith("Animation: first play")
    assert "Emotion prediction: waiting" in loading["state_line"]
    # ... and the first animated frame comes well before the models are ready
    assert result["first_moving_frame_seconds"] < result["startup_seconds"]
    # the notice is replaced, not removed: the control window keeps its size
    assert result["control_size_ready"] == result["control_size_loading"]
    # Both windows exist on the X server, side by side.
    assert result["windows"]["control"] and result["windows"]["display"]
    # The first play-through: predicting, Confirm disabled, main = reference (no edit yet).
    first = result["first_play"]
    assert "Emotion prediction: predicting" in first["state_line"] and first["presets_enabled"]
    if "Animation: first play" in first["state_line"]:
        assert not first["confirm_enabled"]
    else:   # the first play-through ended while the models loaded: it was classified then
        assert "Animation: looping" in first["state_line"]
    assert first["difference_m"] < 1e-6
    # Confirm becomes available once the baseline has looped (thesis §5.5).
    loop = result["after_loop"]
    assert loop["playback_seconds"] >= loop["duration"]
    assert "Animation: looping" in loop["state_line"]
    assert "Motion synthesis: standby" in loop["state_line"]
    # Sliders: a drag, a real X click on a preset, a preset's command.
    assert result["slider_after_set"] == [0.5, 0.0, 0.0]
    assert result["click_worked"]
    assert np.allclose(result["slider_after_click"], PRESETS["Happy"])
    assert np.allclose(result["slider_after_preset"], PRESETS["Sad"])
    # Confirm: synthesizing at once, then the edit reaches the main character only.
    assert "Motion synthesis: synthesizing" in result["state_after_confirm"]
    assert result["difference_before_edit_m"] < 1e-6
    assert np.allclose(result["applied_pad"], PRESETS["Sad"])
    edited = result["after_edit"]
    assert "Motion synthesis: standby" in edited["state_line"]
    assert edited["difference_m"] > 0.02
    assert edited["latest"] is not None and edited["final"] is not None and edited["final"]["final"]
    # Closing the control window (WM_DELETE_WINDOW) joined every thread.
    assert result["closed_by"] == "control" and result["app_error"] is None
    assert result["threads_after_close"] == ["MainThread"]

    from PIL import Image

    image = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert image.shape == (720, 1280, 3)
    display_part, control_part = image[:480, :640], image[:560, 650:1250]
    assert display_part.std() > 10 and control_part.std() > 10  # both windows drawn
    if os.environ.get("EEMC_SAVE_SCREENSHOT") == "1":
        shutil.copyfile(shot, SCREENSHOT)


def test_pad_view_shows_the_session_and_a_click_sets_the_sliders(driven):
    result, _ = driven
    shown = result["after_edit"]["pad_view"]
    assert np.allclose(shown["target"], PRESETS["Sad"])               # the edit's target
    assert np.allclose(shown["sliders"], PRESETS["Sad"])              # what Confirm asked
    assert np.allclose(shown["final"], result["after_edit"]["final"]["pad"])
    assert shown["trail"] and np.allclose(shown["trail"][-1], result["after_edit"]["latest"]["pad"])
    # a real click on the plane at (0.5, -0.5): Pleasure and Arousal from it, Dominance kept
    assert result["plane_click"]["worked"]
    assert np.allclose(result["plane_click"]["sliders"], [0.5, -0.5, PRESETS["Sad"][2]], atol=0.03)
    assert result["pad_view_redraw_ms"]                               # it was drawn


def test_method_selector_redoes_the_edit_and_shows_its_pace(driven):
    result, _ = driven
    switch = result["method_switch"]
    assert "Motion synthesis: synthesizing | Method: direct" in switch["state_after"]
    assert switch["applied_method"] == "direct"
    assert np.allclose(switch["applied_pad"], PRESETS["Sad"])         # the same edit, redone
    assert "direct: tempo x" in switch["edit_label"] and "stride x" in switch["edit_label"]
    assert "Motion synthesis: standby | Method: direct | Showing: edit" in switch["state_line"]


def test_compare_reference_and_reset(driven):
    result, _ = driven
    compare = result["compare"]
    assert compare["on"]["comparing"] and compare["on"]["shows_baseline"]
    assert "Showing: baseline (comparing)" in compare["on"]["state_line"]
    assert not compare["off"]["comparing"] and compare["off"]["shows_edit"]
    assert compare["off"]["state_line"].endswith("Showing: edit")
    reference = result["reference"]
    assert not reference["hidden"]["shown"] and not reference["hidden"]["pose"]
    assert reference["back"]["shown"]
    reset = result["reset"]
    assert reset["state_line"].endswith("Showing: baseline") and reset["shows_baseline"]
    assert not reset["applied"] and reset["target"] is None and "none" in reset["edit_label"]


def test_saved_edit_loads_and_matches_what_was_shown(driven):
    result, folder = driven
    assert "folder" in result["save_refused"] and "does not exist" in result["save_refused"]
    saved = result["saved"]
    json_check = saved["json"]
    assert json_check["frames"][0] == json_check["frames"][1]
    assert json_check["duration"][0] == pytest.approx(json_check["duration"][1], abs=1e-6)
    assert json_check["root_m"] < 1e-6 and json_check["hinge_rad"] < 1e-6
    record = saved["record"]                        # what ``synthesize`` writes beside it
    assert record["method"] == "direct" and np.allclose(record["target_pad"], PRESETS["Sad"])
    assert record["predicted_pad"] is not None and record["tempo"] > 0
    assert saved["bvh_frames"] == json_check["frames"][0] and saved["bvh_record"]
    assert (folder / "edited.synthesis.json").is_file() and not (folder / "missing").exists()


def test_pause_shortcut_and_opening_files(driven):
    result, _ = driven
    assert all(result["shortcuts"].values())
    pause = result["pause"]                         # a real space key
    assert pause["worked"] and pause["state_line"].startswith("Animation: paused")
    assert pause["held_seconds"] == 0.0
    assert pause["resumed_state"].startswith("Animation: looping")
    bad = result["open_bad"]                        # one line, the current motion plays on
    assert bad["same_engine"] and "broken.json" in bad["message"] and "JSON" in bad["message"]
    assert "\n" not in bad["message"] and bad["state_line"].startswith("Animation: looping")
    good = result["open_good"]                      # switched without restarting
    assert good["switched"] and good["ready"] and good["models_reused"] and good["old_closed"]
    assert good["title"].endswith("dataset-1_walk_sad_001.bvh")
    # its first play, or, where the machine was slow to get the new engine ready, that play
    # already through to the clip's end (a clip that does not loop then holds its last pose)
    assert (good["state_line"].startswith("Animation: first play")
            or (good["state_line"].startswith("Animation: finished")
                and good["played"] >= good["duration"] - 1e-6)), good["state_line"]
    assert result["screenshot_action"]["exists"]
    assert result["threads_after_close"] == ["MainThread"]


def _start_main(display: str, *args: str) -> subprocess.Popen:
    env = {**os.environ, "DISPLAY": display}
    return subprocess.Popen([sys.executable, str(MAIN), *args], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_hint(app: subprocess.Popen) -> None:
    lines = []
    while not lines or lines[-1].strip() != VIEWER_HINT:
        line = app.stderr.readline()
        assert line, "the app ended before playing: " + "".join(lines[-20:])
        lines.append(line)


def test_escape_in_the_display_window_exits_cleanly(xvfb_display):
    app = _start_main(xvfb_display, "--show_reference")
    watchdog = threading.Timer(300, app.kill)
    watchdog.start()
    try:
        _wait_for_hint(app)
        window = subprocess.run(["xdotool", "search", "--name", "Bullet Physics"],
                                env={**os.environ, "DISPLAY": xvfb_display}, capture_output=True,
                                text=True, check=True).stdout.split()[0]
        time.sleep(1.0)
        for _ in range(5):   # a key sent while a busy machine starves the display loop can be lost
            subprocess.run(["xdotool", "key", "--window", window, "Escape"],
                           env={**os.environ, "DISPLAY": xvfb_display}, check=True)
            try:
                app.wait(timeout=10)
                break
            except subprocess.TimeoutExpired:
                continue
        out, err = app.communicate(timeout=120)
    finally:
        watchdog.cancel()
        if app.poll() is None:
            app.kill()
            app.wait()
    assert app.returncode == 0, err[-3000:]
    assert "Traceback" not in err
    assert "closed by the display" in out.splitlines()[0]


@pytest.mark.parametrize("run_file", ["deepmimic_walk.json", "walk.json"],
                         ids=["deepmimic", "spacetime"])
def test_policy_character_plays_in_the_window(xvfb_display, run_file):
    """Physics mode: the DeepMimic and the Spacetime Bounds walk policies with their
    kinematic reference."""
    app = _start_main(xvfb_display, "--mocap", str(REPO / "data" / "policies" / run_file),
                      "--show_reference", "--seconds", "3")
    try:
        out, err = app.communicate(timeout=300)
    finally:
        if app.poll() is None:
            app.kill()
            app.wait()
    assert app.returncode == 0, err[-3000:]
    assert "Traceback" not in err
    assert out.startswith(f"played {REPO / 'data' / 'policies' / run_file} (gui): 3.00 s")
    assert "emotion (latest batch): " in out

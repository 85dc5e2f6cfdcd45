"""``python main.py``'s boot arguments (thesis Table 6.1): parsed as documented, and bad input
refused with one ``error:`` line and exit code 2 before any window opens.

Every refusal is checked with DISPLAY unset and without --headless: had main.py
tried to open a window first, it would have failed with the no-display message
instead of naming the bad input.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from main import DEFAULT_MOCAP, build_parser

REPO = Path(__file__).resolve().parent.parent
MAIN = REPO / "main.py"


def run_main(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {key: value for key, value in os.environ.items() if key != "DISPLAY"}
    return subprocess.run([sys.executable, str(MAIN), *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


def the_error(result: subprocess.CompletedProcess) -> str:
    """The one ``error:`` line of a refused run (and nothing that looks like a crash)."""
    assert result.returncode == 2, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, result.stderr
    assert result.stdout == ""
    return errors[0]


# --------------------------------------------------------------------- parsing
def test_defaults_follow_table_6_1():
    args = build_parser().parse_args([])
    assert Path(args.mocap) == DEFAULT_MOCAP
    assert args.ms == "style"    # Table 6.1 says ae; the style method measures better (docs/style.md)
    assert args.record_lma is None and args.record_mocap is None
    assert args.show_reference is False and args.headless is False


def test_show_reference_is_a_real_flag():
    assert build_parser().parse_args(["--show_reference"]).show_reference is True
    # The original's "--show_reference False" was truthy; here a value is refused.
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args(["--show_reference", "False"])
    assert exit_info.value.code == 2


def test_every_argument_parses(tmp_path):
    args = build_parser().parse_args([
        "--mocap", "walk.bvh", "--ms", "direct", "--record_lma", str(tmp_path / "f.json"),
        "--record_mocap", str(tmp_path / "m.json"), "--show_reference", "--headless"])
    assert (args.mocap, args.ms, args.show_reference, args.headless) == \
        ("walk.bvh", "direct", True, True)


def test_unknown_synthesis_method_is_refused():
    result = run_main("--ms", "vae")
    assert result.returncode == 2
    assert "invalid choice: 'vae'" in result.stderr


# ------------------------------------------------------------------ bad input
def test_missing_mocap(tmp_path):
    missing = tmp_path / "nope.json"
    assert the_error(run_main("--mocap", str(missing))) == f"error: {missing}: file not found"


def test_malformed_motion_json(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"Loop": "wrap", "Frames": [[0.0333, 1, 2]')
    line = the_error(run_main("--mocap", str(bad)))
    assert str(bad) in line


def test_malformed_bvh(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    line = the_error(run_main("--mocap", str(bad)))
    assert str(bad) in line


def test_unknown_file_type(tmp_path):
    other = tmp_path / "walk.fbx"
    other.write_text("binary")
    assert "unknown file type .fbx" in the_error(run_main("--mocap", str(other)))


def test_policy_file_with_missing_checkpoint(tmp_path):
    run_file = tmp_path / "run.json"
    run_file.write_text(json.dumps({
        "env_name": "deepmimic", "env_args": {"task": "walk", "model": "humanoid3d"},
        "policy_format": "deepmimic_tf_checkpoint", "ckpt": "missing/humanoid3d_walk.ckpt"}))
    line = the_error(run_main("--mocap", str(run_file)))
    assert str(run_file) in line and "missing/humanoid3d_walk.ckpt" in line
    assert "not found" in line


def test_record_lma_in_a_missing_folder(tmp_path):
    target = tmp_path / "no" / "such" / "features.json"
    line = the_error(run_main("--record_lma", str(target)))
    assert "--record_lma" in line and "does not exist" in line
    assert not (tmp_path / "no").exists()


def test_record_mocap_that_is_a_folder(tmp_path):
    folder = tmp_path / "out.json"
    folder.mkdir()
    line = the_error(run_main("--record_mocap", str(folder)))
    assert "--record_mocap" in line and "folder" in line


def test_record_mocap_needs_a_motion_suffix(tmp_path):
    line = the_error(run_main("--record_mocap", str(tmp_path / "walk.bvh")))
    assert ".json or .txt" in line


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root may write into a read-only folder")
def test_record_lma_in_a_read_only_folder(tmp_path):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        line = the_error(run_main("--record_lma", str(folder / "f.json")))
        assert "cannot write --record_lma" in line
    finally:
        folder.chmod(0o700)


def test_no_display_without_headless_asks_for_headless():
    line = the_error(run_main())
    assert "--headless" in line and "DISPLAY" in line


# ------------------------------------------------------------------ headless
def test_headless_run_records_features_and_motion(tmp_path):
    """A headless session plays, classifies and writes both recordings on exit."""
    from eemc.lma import load_records
    from eemc.motion import load_motion

    features, motion = tmp_path / "features.json", tmp_path / "shown.json"
    result = run_main("--headless", "--seconds", "2.5", "--record_lma", str(features),
                      "--record_mocap", str(motion), timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    first = result.stdout.splitlines()[0]
    assert first.startswith(f"played {DEFAULT_MOCAP} (headless): 2.50 s, 1 cycles, kinematic")
    assert "emotion (whole animation): " in result.stdout
    from eemc.classifier import lma_config_of, load_pad_regressor

    # The records are the classifier's feature sets, extracted with its training data's
    # LMA config: one per window of W frames; 2.5 s at 30 fps is about 75 frames.
    window = lma_config_of(load_pad_regressor()).window_frames(1 / 30)
    records = load_records(features)
    assert abs(len(records) - 75 // window) <= 1
    assert [r.frame_counter for r in records] == [window - 1 + window * i
                                                  for i in range(len(records))]
    shown = load_motion(motion)
    assert shown.duration == pytest.approx(2.5, abs=0.1)
    assert not shown.loop


def test_record_mocap_that_is_the_input_is_refused(tmp_path):
    import shutil

    source = tmp_path / "walk.json"
    shutil.copy(DEFAULT_MOCAP, source)
    before = source.read_bytes()
    line = the_error(run_main("--mocap", str(source), "--record_mocap", str(source), "--headless"))
    assert "--record_mocap" in line and "input" in line
    assert source.read_bytes() == before


def test_a_motion_too_short_to_edit_is_exit_2_headless(tmp_path):
    from eemc.motion import load_motion, save_motion

    short = tmp_path / "short.json"
    save_motion(load_motion(DEFAULT_MOCAP).slice(0, 2), short)
    line = the_error(run_main("--mocap", str(short), "--headless"))
    assert str(short) in line and "too short" in line

"""The independent emotion reader (eemc.pose_reader): its features, its stretches, its training."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from eemc import cli
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.motion import Motion, load_motion
from eemc import pose_reader as pr

REPO = Path(__file__).resolve().parents[1]
WALK = REPO / "data" / "motions" / "bandai_walk_neutral.json"
FIXTURES = Path(__file__).parent / "fixtures" / "bandai"
INDEX = {name: i for i, name in enumerate(pr.FEATURE_NAMES)}


def _turned_and_moved(motion: Motion, angle: float, shift) -> Motion:
    """The motion turned by ``angle`` radians about +Y around the origin, then moved by ``shift``."""
    turn = rot.from_axis_angle(rot.UP, np.array(angle))
    roots = rot.rotate(np.broadcast_to(turn, (motion.num_frames, 4)), motion.root_positions)
    return motion.replace(root_positions=roots + np.asarray(shift, dtype=float),
                          root_rotations=rot.multiply(np.broadcast_to(turn, (motion.num_frames, 4)),
                                                      motion.root_rotations))


def test_features_do_not_depend_on_where_the_character_is_or_which_way_it_faces():
    walk = load_motion(WALK)
    moved = _turned_and_moved(walk, 2.3, (3.0, 0.0, -2.0))
    np.testing.assert_allclose(pr.motion_features(moved), pr.motion_features(walk), atol=1e-6)


def test_mirroring_swaps_left_and_right_and_flips_the_lateral_means_only():
    features = np.arange(len(pr.FEATURE_NAMES), dtype=float) + 1.0
    mirrored = pr.mirrored(features)
    assert mirrored[INDEX["left_wrist_lateral_mean"]] == -features[INDEX["right_wrist_lateral_mean"]]
    assert mirrored[INDEX["left_wrist_lateral_std"]] == features[INDEX["right_wrist_lateral_std"]]
    assert mirrored[INDEX["right_ankle_up_mean"]] == features[INDEX["left_ankle_up_mean"]]
    assert mirrored[INDEX["chest_lateral_mean"]] == -features[INDEX["chest_lateral_mean"]]
    assert mirrored[INDEX["cadence"]] == features[INDEX["cadence"]]
    np.testing.assert_array_equal(pr.mirrored(mirrored), features)


def test_playing_a_walk_twice_as_fast_doubles_cadence_and_speed_and_keeps_the_step():
    walk = load_motion(WALK)
    fast = walk.replace(frame_durations=walk.frame_durations / 2.0)
    slow_features, fast_features = pr.motion_features(walk)[0], pr.motion_features(fast)[0]
    for name, ratio in (("cadence", 2.0), ("ground_speed", 2.0), ("step_length", 1.0)):
        assert fast_features[INDEX[name]] / slow_features[INDEX[name]] == pytest.approx(ratio, rel=0.04)
    # a walk's cadence: between 1.4 and 2.4 steps a second
    assert 1.4 < slow_features[INDEX["cadence"]] < 2.4


def test_a_motion_that_does_not_step_has_no_cadence_and_no_speed():
    walk = load_motion(WALK)
    still = walk.sample(np.zeros(1)).sample(np.arange(90) / 30.0)
    features = pr.motion_features(still)[0]
    for name in ("cadence", "ground_speed", "step_length", "right_wrist_speed"):
        assert features[INDEX[name]] == pytest.approx(0.0, abs=1e-9)


def test_stretches_of_short_looping_long_and_one_frame_motions():
    config = pr.ReaderConfig()
    walk = load_motion(WALK)                       # a 2.1 s loop: played on to one 2.5 s stretch
    (one,) = pr.stretches(walk, config)
    assert one.num_frames == 76 and one.duration == pytest.approx(2.5)
    long = walk.sample(np.arange(0.0, 9.0 + 1e-9, 1.0 / 30.0)).replace(loop=False)
    parts = pr.stretches(long, config)
    assert len(parts) == 6                          # starts 0, 1.25, ..., 6.25
    short = walk.slice(0, 40)                       # 1.3 s, not a loop: one stretch of itself
    assert [p.num_frames for p in pr.stretches(short, config)] == [40]
    with pytest.raises(InputError):
        pr.stretches(walk.slice(0, 1), config)


def test_the_shipped_reader_loads_with_its_config_and_reads_a_walk():
    reader = pr.load_reader()
    assert reader.config == pr.ReaderConfig(**{
        k: tuple(v) if isinstance(v, list) else v
        for k, v in reader.model.manifest["config"]["reader"].items()})
    reading = reader.read(load_motion(REPO / "data" / "motions" / "bandai_walk_sad.json"))
    assert set(reading.probabilities) == set(reader.model.emotions)
    assert sum(reading.probabilities.values()) == pytest.approx(1.0)
    assert reading.emotion == "Sad"
    assert reader.model.manifest["data"]["licence"] == "CC BY-NC 4.0"


def test_training_on_the_fixture_clips_is_deterministic_and_writes_a_loadable_reader(tmp_path):
    first = pr.train_reader(FIXTURES, tmp_path / "a", jobs=1, log=lambda message: None, command="test")
    pr.train_reader(FIXTURES, tmp_path / "b", jobs=1, log=lambda message: None, command="test")
    assert first["kind"] == pr.READER_KIND and first["extra"]["clips"] == 4
    assert (json.loads((tmp_path / "a" / "softmax.json").read_text())
            == json.loads((tmp_path / "b" / "softmax.json").read_text()))
    reader = pr.load_reader(tmp_path / "a")
    assert set(reader.model.emotions) == {"Neutral", "Angry", "Sad"}
    # the take-out folds hold out each content: the run fold is read by a model of the walks
    chosen = first["metrics"]["take_out"][first["metrics"]["chosen"]]
    assert chosen["clips"] == 1


def test_train_reader_cli_without_clips_is_one_error_line_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    out = tmp_path / "reader"
    assert cli.main(["train", "reader", "--data-dir", str(tmp_path / "empty"), "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "no labelled Bandai walk or run clips" in error
    assert not out.exists()


def test_a_folder_that_is_not_a_reader_is_refused(tmp_path):
    with pytest.raises(InputError):
        pr.load_reader(tmp_path / "missing")
    with pytest.raises(InputError):
        pr.load_reader(REPO / "models" / "classifier_softmax")


def test_the_read_script_prints_a_line_per_file_and_exits_2_on_a_missing_one(tmp_path, capsys):
    from repo_scripts import load_script

    script = load_script("scripts/read_independently.py")
    sad = REPO / "data" / "motions" / "bandai_walk_sad.json"
    assert script.main([str(sad)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith(f"{sad}: Sad (")
    assert script.main([str(tmp_path / "missing.json")]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "missing.json" in error

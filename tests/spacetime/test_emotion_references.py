"""scripts/emotion_references.py: the walk's cycle edited to an emotion, as a reference a
spacetime run trains on."""
import json
import shutil
from pathlib import Path

import numpy as np

from spacetime import launch

from repo_scripts import load_script

REPO = Path(__file__).resolve().parents[2]


def _script():
    return load_script("scripts/emotion_references.py")


def test_a_tired_reference_trains_like_the_walk(tmp_path):
    from eemc.motion import load_motion
    from spacetime.env import SpacetimeEnv, motion_file_for

    script = _script()
    shutil.copy(REPO / "data" / "train_args" / "walk.json", tmp_path / "walk.json")
    out = tmp_path / "emotions"
    assert script.main(["--emotions", "tired", "--out", str(out), "--train-args", str(tmp_path)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    row = manifest["references"]["Tired"]
    assert row["command"].startswith("python scripts/emotion_references.py --emotions tired")
    assert row["method"] == "style" and row["style_model_created_utc"]
    assert "CC BY-NC 4.0" in (out / "ATTRIBUTION.md").read_text()
    # another emotion later keeps this one's row and file (a policy may have been trained on it)
    tired_text = (out / row["file"]).read_text()
    assert script.main(["--emotions", "sad", "--out", str(out), "--train-args", str(tmp_path)]) == 0
    again = json.loads((out / "manifest.json").read_text())["references"]
    assert again["Tired"] == row and "Sad" in again
    assert (out / row["file"]).read_text() == tired_text

    walk = load_motion(motion_file_for("walk"))
    tired = load_motion(out / row["file"])
    assert tired.loop and walk.loop
    # Its own clock: the cycle lasts the walk's divided by the edit's tempo.
    np.testing.assert_allclose(tired.duration, walk.duration / row["tempo"], rtol=0.02)
    assert row["tempo"] != 1.0 and row["classifier_emotion"]

    # tried outside the shipped references' folder: the training arguments lie beside them
    assert not (tmp_path / row["train_args"]).exists()
    arguments = launch.read_arguments(out / row["train_args"])
    walk_arguments = launch.read_arguments(tmp_path / "walk.json")
    assert arguments.train_args == walk_arguments.train_args
    assert {k: v for k, v in arguments.env_args.items() if k != "motion"} == walk_arguments.env_args
    assert Path(arguments.env_args["motion"]) == out / row["file"]
    launch.check_environment(arguments)            # the environment builds on the new reference
    env = SpacetimeEnv(motion=arguments.env_args["motion"])
    try:
        assert env.motion_source == str(out / row["file"])
    finally:
        env.close()


def test_references_made_elsewhere_leave_the_shipped_training_arguments(tmp_path):
    """With --out elsewhere and the default --train-args, the walk's arguments are read from
    data/train_args but the reference's are written beside it, not over the shipped ones."""
    script = _script()
    shipped = {path.name: path.read_bytes() for path in (REPO / "data" / "train_args").iterdir()}
    out = tmp_path / "tried"
    assert script.main(["--emotions", "tired", "--out", str(out)]) == 0
    assert {path.name: path.read_bytes() for path in (REPO / "data" / "train_args").iterdir()} == shipped
    arguments = launch.read_arguments(out / "walk_tired.json")
    assert Path(arguments.env_args["motion"]) == out / "humanoid3d_walk_tired.txt"
    # --args-out names the folder outright
    assert script.main(["--emotions", "tired", "--out", str(out), "--args-out", str(tmp_path)]) == 0
    assert (tmp_path / "walk_tired.json").exists()


def test_bad_emotion_is_one_line_and_writes_nothing(tmp_path, capsys):
    script = _script()
    shutil.copy(REPO / "data" / "train_args" / "walk.json", tmp_path / "walk.json")
    assert script.main(["--emotions", "bogus", "--out", str(tmp_path / "e"),
                        "--train-args", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("error: unknown emotion 'bogus'") and error.count("\n") == 1
    assert not (tmp_path / "e").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["walk.json"]


def test_pace_floors_keep_the_posture_and_more_of_the_pace(tmp_path):
    """--min-tempo / --min-stride raise the style method's lowest tempo and stride (the
    Afraid reference's full posture at more of the walk's speed) and are recorded."""
    script = _script()
    shutil.copy(REPO / "data" / "train_args" / "walk.json", tmp_path / "walk.json")
    out = tmp_path / "emotions"
    common = ["--emotions", "afraid", "--out", str(out), "--train-args", str(tmp_path)]
    assert script.main(common) == 0
    free = json.loads((out / "manifest.json").read_text())["references"]["Afraid"]
    assert script.main(common + ["--min-tempo", "0.9", "--min-stride", "0.8"]) == 0
    floored = json.loads((out / "manifest.json").read_text())["references"]["Afraid"]
    # the free edit goes below both floors (Afraid's short, slow steps), the floored one not
    assert free["tempo"] < 0.9 and free["stride_scale"] < 0.8
    assert floored["tempo"] >= 0.9 - 1e-3 and floored["stride_scale"] >= 0.8 - 1e-3
    assert floored["tempo_bounds"][0] == 0.9 and floored["stride_bounds"][0] == 0.8
    assert floored["intensity"] == 1.0 and "--min-stride 0.8" in floored["command"]


def test_a_pace_floor_out_of_range_is_one_line(tmp_path, capsys):
    script = _script()
    shutil.copy(REPO / "data" / "train_args" / "walk.json", tmp_path / "walk.json")
    assert script.main(["--emotions", "afraid", "--min-stride", "1.2", "--out",
                        str(tmp_path / "e"), "--train-args", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("error: --min-stride must be in [0.45, 1]") and error.count("\n") == 1
    assert script.main(["--emotions", "afraid", "--method", "direct", "--min-tempo", "0.9",
                        "--out", str(tmp_path / "e"), "--train-args", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "apply to the style method, not direct" in error and error.count("\n") == 1
    assert not (tmp_path / "e").exists()


def test_another_baseline_is_edited_and_placed_like_the_walk(tmp_path, capsys):
    """--baseline edits another looping walk (a converted Bandai walk travelling along +Z,
    its soles under the floor) and writes it travelling along +X, soles on the floor."""
    from eemc.conversion_quality import lowest_sole_point
    from eemc.motion import load_motion
    from spacetime.references import travel_heading

    script = _script()
    shutil.copy(REPO / "data" / "train_args" / "walk.json", tmp_path / "walk.json")
    out = tmp_path / "emotions"
    baseline = REPO / "data" / "motions" / "bandai_walk_neutral.json"
    assert abs(travel_heading(load_motion(baseline))) > 1.0        # it does not travel along +X
    assert script.main(["--emotions", "happy", "--baseline", str(baseline), "--out", str(out),
                        "--train-args", str(tmp_path)]) == 0
    row = json.loads((out / "manifest.json").read_text())["references"]["Happy"]
    assert row["baseline"] == "data/motions/bandai_walk_neutral.json"
    happy = load_motion(out / row["file"])
    assert happy.loop and abs(travel_heading(happy)) < 1e-6
    assert abs(lowest_sole_point(happy)) < 1e-6
    np.testing.assert_allclose(happy.duration, load_motion(baseline).duration / row["tempo"], rtol=0.02)
    # a clip that does not loop is refused, in one line, and nothing is added
    clip = tmp_path / "once.json"
    clip.write_text(baseline.read_text().replace('"wrap"', '"none"'))
    assert script.main(["--emotions", "sad", "--baseline", str(clip), "--out", str(out),
                        "--train-args", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "must be a looping clip" in error and error.count("\n") == 1
    assert "Sad" not in json.loads((out / "manifest.json").read_text())["references"]

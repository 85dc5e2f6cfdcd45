"""``study make`` (eemc.study.clips): real video files at a tiny size, the key and
templates, shuffled names, the physics clips and the notes when clips are skipped.

The shipped PAD -> LMA generators are replaced by a stub (features of the baseline
scaled by the target's mean PAD), so these tests do not depend on trained models."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from eemc.cli import main
from eemc.errors import InputError
from eemc.study import clips as study_clips
from eemc.study.clips import StudyConfig, find_reference_clips, make_study
from eemc.study.sheets import CLIP_TYPES, load_answers, load_key

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "bandai"
REPO = Path(__file__).resolve().parents[2]
TINY = dict(seconds=1.0, width=48, height=32, fps=5)


@pytest.fixture(scope="module")
def stub_generator():
    from eemc.lma import extract_lma_features
    from eemc.motion import load_motion
    from eemc.synthesis.lma_target import generator_lma_config

    # A plain function is read with the shipped generators' LMA settings (their feature set).
    config = generator_lma_config(lambda pad, method: None, "ae")
    mean = extract_lma_features(load_motion(study_clips.DEFAULT_BASELINE), config).mean(axis=0)

    def generate(pad, method):
        return mean * (1.0 + 0.15 * float(np.mean(pad)) * (1.0 if method == "ae" else 0.5))
    return generate


def test_reference_clips_found_by_emotion():
    found = find_reference_clips(("Sad", "Angry", "Happy"), [FIXTURES])
    # The converted fixture is preferred over the BVH beside it; label sidecars are skipped.
    assert found["Sad"] == FIXTURES / "converted" / "dataset-1_walk_sad_001.json"
    assert found["Angry"] == FIXTURES / "converted" / "dataset-1_walk_angry_001.json"
    assert "Happy" not in found
    assert find_reference_clips(("Sad",), [FIXTURES / "converted"])["Sad"].suffix == ".json"


def test_make_writes_real_videos_key_and_templates(tmp_path, stub_generator):
    # the shipped walk's run file listing its Sad and Angry policies only (it lists all six)
    walk = json.loads((REPO / "data" / "policies" / "walk.json").read_text())
    walk["emotion_policies"] = {k: str(REPO / "data" / "policies" / v)
                                for k, v in walk["emotion_policies"].items() if k in ("Sad", "Angry")}
    (tmp_path / "walk.json").write_text(json.dumps(walk))
    config = StudyConfig(emotions=("sad", "Angry", "Happy"), emotion_policies=str(tmp_path / "walk.json"),
                         **TINY)
    result = make_study(tmp_path / "study", config, data_dir=FIXTURES, generator=stub_generator)
    key = load_key(result.key_path)
    assert key.emotions == ("Sad", "Angry", "Happy")
    types = [(info.clip_type, info.emotion) for info in key.clips.values()]
    # Reference for Sad and Angry (no Happy fixture); 5 generated clips per emotion; an
    # emotion policy of Sad and of Angry in that run file, none of Happy.
    assert sorted(t for t, e in types if t == "reference") == ["reference"] * 2
    for clip_type in ("kinematic_direct", "kinematic_ae", "kinematic_style", "physics_direct",
                      "physics_ae"):
        assert sorted(e for t, e in types if t == clip_type) == ["Angry", "Happy", "Sad"]
    assert sorted(e for t, e in types if t == "emotion_policy") == ["Angry", "Sad"]
    assert len(key.clips) == 19
    assert any("no reference mocap of Happy" in note for note in key.notes)
    assert any(note.startswith("no emotion policy of Happy in") for note in key.notes)
    # Neutral names: numbered 01..19, nothing about the clip in them, and shuffled.
    assert sorted(key.clips) == [f"clip_{i:02d}" for i in range(1, 20)]
    order = [key.clips[name].clip_type for name in sorted(key.clips)]
    assert order != sorted(order, key=list(CLIP_TYPES).index)
    import imageio.v3 as iio

    for name, info in key.clips.items():
        video = result.clips_dir / info.file
        frames = iio.imread(video)
        assert frames.shape[1:3] == (32, 48) and frames.shape[0] >= 3, (name, frames.shape)
    assert sorted(p.name for p in result.clips_dir.iterdir()) == sorted(
        info.file for info in key.clips.values())
    # Templates list every clip by file name and read back once filled in.
    for path in result.templates:
        rows = list(csv.DictReader(path.open()))
        assert [r["clip"] for r in rows] == [key.clips[n].file for n in sorted(key.clips)]
    text = result.templates[0].read_text().replace(",identification,,", ",identification,sad,")
    (tmp_path / "filled.csv").write_text(text.replace("\n,", "\nP1,"))
    assert len(load_answers(tmp_path / "filled.csv", key).answers) == 19
    recorded = json.loads((tmp_path / "study" / "study_config.json").read_text())
    assert recorded["seed"] == 0 and recorded["emotions"] == ["Sad", "Angry", "Happy"]
    with pytest.raises(InputError, match="already holds a study"):
        make_study(tmp_path / "study", config, data_dir=FIXTURES, generator=stub_generator)


def test_clips_differ_by_method_and_from_the_unedited_policy(tmp_path, stub_generator):
    from eemc.sim.policy_run import play_policy

    rendered = {}

    def fake_render(motion, output, config, reference=None):
        rendered[Path(output).stem] = motion
    result = make_study(tmp_path / "s", StudyConfig(emotions=("Sad",), **TINY),
                        data_dir=FIXTURES / "converted", generator=stub_generator,
                        render=fake_render)
    by_type = {info.clip_type: rendered[name] for name, info in result.key.clips.items()}
    unedited = play_policy(study_clips.DEFAULT_POLICY, gui=False, seconds=1.0, seed=0).motion
    assert by_type["physics_ae"].num_frames == unedited.num_frames == 31  # 1 s at 30 Hz + start
    for a, b in [("physics_ae", "physics_direct"), ("kinematic_ae", "kinematic_direct")]:
        qa, qb = by_type[a].joint_quaternions, by_type[b].joint_quaternions
        assert qa.shape != qb.shape or not np.allclose(qa, qb)   # edits keep their own tempo
    # The emotion is simulated: the recorded physics differs from the unedited policy's.
    assert not np.allclose(by_type["physics_ae"].joint_quaternions, unedited.joint_quaternions)
    assert any("PD targets edited" in info.source for info in result.key.clips.values())


def test_physics_skipped_with_a_reason(tmp_path, stub_generator, monkeypatch):
    fake = lambda motion, output, config, reference=None: None
    result = make_study(tmp_path / "a", StudyConfig(emotions=("Sad",), physics=False, **TINY),
                        data_dir=FIXTURES, generator=stub_generator, render=fake)
    assert result.key.clip_types == ("reference", "kinematic_direct", "kinematic_ae",
                                     "kinematic_style")
    assert any("physics clips skipped: turned off" in n for n in result.key.notes)
    monkeypatch.setattr(study_clips, "DEFAULT_POLICY", tmp_path / "none.json")
    result = make_study(tmp_path / "b", StudyConfig(emotions=("Sad",), **TINY),
                        data_dir=FIXTURES, generator=stub_generator, render=fake)
    assert any("physics clips skipped: no policy run file" in n for n in result.key.notes)
    with pytest.raises(InputError, match="policy run file not found"):
        make_study(tmp_path / "c", StudyConfig(emotions=("Sad",), **TINY), data_dir=FIXTURES,
                   policy=tmp_path / "none.json", generator=stub_generator, render=fake)


def test_an_emotion_with_an_emotion_policy_gets_its_clip(tmp_path, stub_generator):
    """walk.json lists a Tired policy: the Tired study gets that policy's unedited episode
    (what ``play walk.json --emotion tired`` plays); a named run file that is missing is an
    error."""
    from eemc.sim.policy_run import load_run_file, play_policy

    rendered = {}

    def fake_render(motion, output, config, reference=None):
        rendered[Path(output).stem] = motion
    result = make_study(tmp_path / "s", StudyConfig(emotions=("Tired",), physics=True, **TINY),
                        data_dir=FIXTURES / "converted", generator=stub_generator,
                        render=fake_render)
    names = [n for n, info in result.key.clips.items() if info.clip_type == "emotion_policy"]
    assert len(names) == 1 and "walk_tired.json" in result.key.clips[names[0]].source
    tired = load_run_file(study_clips.DEFAULT_EMOTION_POLICIES).emotion_policy("Tired")
    expected = play_policy(tired, gui=False, seconds=1.0, seed=0).motion
    np.testing.assert_array_equal(rendered[names[0]].joint_quaternions, expected.joint_quaternions)
    with pytest.raises(InputError, match="emotion-policy run file not found"):
        make_study(tmp_path / "t", StudyConfig(emotions=("Tired",), emotion_policies=str(
            tmp_path / "none.json"), **TINY), data_dir=FIXTURES, generator=stub_generator,
            render=fake_render)


def test_cli_rejects_bad_input(tmp_path, capsys):
    assert main(["study", "make", "--out", str(tmp_path / "x"), "--emotions", "Sad,Bored"]) == 2
    assert "unknown emotion 'Bored'" in capsys.readouterr().err
    assert main(["study", "make", "--out", str(tmp_path / "x"), "--data-dir",
                 str(tmp_path / "missing")]) == 2
    assert "reference data folder not found" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()

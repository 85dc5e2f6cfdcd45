"""benchmarks/emotion_policies.py: the emotion policies read by both judges."""
from pathlib import Path

import pytest

from eemc.errors import InputError

from repo_scripts import load_script

REPO = Path(__file__).resolve().parents[2]


def _report():
    return load_script("benchmarks/emotion_policies.py")


def _row(emotion, seed, classifier, reader, survived=20.0):
    return {"emotion": emotion, "seed": seed, "classifier_emotion": classifier,
            "reader_emotion": reader, "survived_seconds": survived}


def test_summary_counts_emotions_named_from_every_seed():
    rows = [_row("Sad", None, "Sad", "Sad"), _row("Sad", 0, "Sad", "Sad"), _row("Sad", 1, "Sad", "Tired"),
            _row("Afraid", 0, "Tired", "Afraid"), _row("Afraid", 1, "Tired", "Afraid", survived=12.0)]
    lines = _report().summary_lines(rows, 20.0)
    assert lines == ["classifier: 1 of 2 named from every seed (Sad)",
                     "independent reader: 1 of 2 named from every seed (Afraid)",
                     "walked 20 s from every seed: 1 of 2 (Sad)"]


def test_the_shipped_list_a_candidate_and_bad_entries():
    report = _report()
    walk = REPO / "data" / "policies" / "walk.json"
    listed = report.emotion_policies(walk, [], None)
    assert "Tired" in listed and listed["Tired"].name == "walk_tired.json"
    candidate = report.emotion_policies(walk, ["tired=/tmp/candidate.json"], ["TIRED"])
    assert candidate == {"Tired": Path("/tmp/candidate.json")}
    with pytest.raises(InputError, match="EMOTION=RUN_FILE"):
        report.emotion_policies(walk, ["tired"], None)
    with pytest.raises(InputError, match="unknown emotion"):
        report.emotion_policies(walk, ["gloomy=/tmp/x.json"], None)


def test_one_short_episode_is_played_and_read(tmp_path):
    report = _report()
    policies = report.emotion_policies(REPO / "data" / "policies" / "walk.json", [], ["tired"])
    rows = report.measure(policies, [0], 3.0, record=tmp_path)
    reference, played = rows
    assert reference["seed"] is None and reference["classifier_emotion"]
    assert played["seed"] == 0 and played["survived_seconds"] == pytest.approx(3.0, abs=0.05)
    assert played["reader_emotion"] and 0.0 < played["reader_probability"] <= 1.0
    assert (tmp_path / "tired_seed0.json").exists()

"""Study analysis (eemc.study.analysis) on synthetic answer sheets with a known effect and
with none, the Holm adjustment by hand, and the CLI's error path."""
from __future__ import annotations

import json

import numpy as np
import pytest

from eemc.cli import main
from eemc.study.analysis import analyze, analyze_files, holm
from eemc.study.sheets import (STUDY_EMOTIONS, Answer, AnswerSheet, ClipInfo,
                               StudyKey, default_answer_options, load_answers, load_key,
                               save_key, write_answers, write_templates)
from eemc.study.synthetic import synthetic_answers


THESIS_CLIP_TYPES = ("reference", "kinematic_direct", "kinematic_ae", "physics_direct",
                     "physics_ae")
"""The thesis's five clip types (Fig. 6.3); the kit has two more (CLIP_TYPES)."""


def make_key(clip_types=THESIS_CLIP_TYPES, emotions=STUDY_EMOTIONS) -> StudyKey:
    clips = {}
    for index, (clip_type, emotion) in enumerate(
            (t, e) for t in clip_types for e in emotions):
        name = f"clip_{index:02d}"
        clips[name] = ClipInfo(name, f"{name}.mp4", clip_type, emotion)
    return StudyKey(emotions=tuple(emotions), answer_options=default_answer_options(emotions),
                    clips=clips, seed=0)


def test_holm_by_hand():
    # sorted 0.01, 0.02, 0.04 -> 3*0.01, max(0.03, 2*0.02), max(0.04, 1*0.04)
    assert holm([0.04, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    adjusted = holm([float("nan"), 0.01])
    assert np.isnan(adjusted[0]) and adjusted[1] == pytest.approx(0.01)


def test_known_effect_is_found():
    key = make_key()
    # The reference and AutoEncoder clips convey the emotion; Direct ones look neutral.
    means = {"reference": 4.2, "kinematic_ae": 4.0, "physics_ae": 3.8,
             "kinematic_direct": 2.3, "physics_direct": 2.1}
    accuracy = {"reference": 0.7, "kinematic_ae": 0.65, "physics_ae": 0.6,
                "kinematic_direct": 1 / 7, "physics_direct": 1 / 7}
    answers = synthetic_answers(key, num_participants=40, agreement_mean=means,
                                identification_accuracy=accuracy, seed=3)
    result = analyze(key, AnswerSheet(tuple(answers), 0))
    assert len(result.friedman) == len(STUDY_EMOTIONS)
    for friedman in result.friedman:
        assert friedman.significant and friedman.p_holm < 0.05, friedman
        assert friedman.num_participants == 40 and friedman.df == 4
        # The best-rated clip type has the highest mean rank.
        assert max(friedman.mean_ranks, key=friedman.mean_ranks.get) in ("reference", "kinematic_ae")
    pairs = {(w.emotion, w.first, w.second): w for w in result.wilcoxon}
    for emotion in STUDY_EMOTIONS:
        assert pairs[(emotion, "reference", "kinematic_direct")].significant
        assert pairs[(emotion, "reference", "kinematic_direct")].median_difference < 0
    cells = {(c.clip_type, c.emotion): c for c in result.identification}
    assert all(cells[("reference", e)].significant for e in STUDY_EMOTIONS)
    # Direct clips are answered at chance: pooled over emotions, no better than 1/7.
    direct = [cells[("physics_direct", e)] for e in STUDY_EMOTIONS]
    assert sum(c.num_correct for c in direct) / sum(c.num_answers for c in direct) < 0.2
    assert not any(c.significant for c in direct)


def test_no_effect_finds_nothing():
    key = make_key()
    answers = synthetic_answers(key, num_participants=40, agreement_mean=3.0, seed=7)
    result = analyze(key, AnswerSheet(tuple(answers), 0))
    assert len(result.friedman) == len(STUDY_EMOTIONS)
    assert result.significant_findings == []
    assert result.wilcoxon == ()  # no significant Friedman test, no post hoc tests


def test_friedman_matches_scipy_on_one_emotion():
    from scipy import stats

    key = make_key(emotions=("Sad",), clip_types=("reference", "kinematic_ae", "kinematic_direct"))
    scores = {"P1": (5, 3, 1), "P2": (4, 4, 2), "P3": (5, 2, 2), "P4": (3, 3, 1)}
    names = {info.clip_type: name for name, info in key.clips.items()}
    answers = [Answer(p, names[t], "agreement", s)
               for p, row in scores.items() for t, s in zip(("reference", "kinematic_ae",
                                                             "kinematic_direct"), row)]
    result = analyze(key, AnswerSheet(tuple(answers), 0))
    expected = stats.friedmanchisquare(*np.array(list(scores.values())).T)
    assert result.friedman[0].statistic == pytest.approx(expected.statistic)
    assert result.friedman[0].p_value == pytest.approx(expected.pvalue)
    # Mean ranks by hand: ranks per row (ties averaged), then column means.
    assert result.friedman[0].mean_ranks["reference"] == pytest.approx((3 + 2.5 + 3 + 2.5) / 4)


def test_files_round_trip_and_report(tmp_path):
    key = make_key()
    save_key(key, tmp_path / "key.json")
    assert load_key(tmp_path / "key.json") == key
    means = {"reference": 4.3, "kinematic_ae": 4.0, "physics_ae": 3.9,
             "kinematic_direct": 2.2, "physics_direct": 2.0}
    write_answers(tmp_path / "answers.csv",
                  synthetic_answers(key, agreement_mean=means, identification_accuracy=0.6, seed=1))
    analysis = analyze_files(tmp_path / "answers.csv", tmp_path / "key.json", tmp_path / "out")
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Friedman test per emotion" in report and "Wilcoxon" in report
    for name in ["agreement_boxplots.png"] + [f"identification_{t}.png" for t in THESIS_CLIP_TYPES]:
        assert (tmp_path / "out" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in report
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert len(results["friedman"]) == 6 and analysis.significant_findings


def test_templates_are_valid_sheets(tmp_path):
    key = make_key()
    identification, agreement = write_templates(tmp_path, key)
    for path in (identification, agreement):
        text = path.read_text()
        assert text.splitlines()[0] == "participant,clip,task,answer,prompt"
        assert len(text.splitlines()) == 1 + len(key.clips)
    # A filled-in template reads back (clips named by file, answers in any case).
    filled = agreement.read_text().replace(",agreement,,", ",agreement,4,").replace("\n,", "\nP01,")
    (tmp_path / "filled.csv").write_text(filled)
    sheet = load_answers(tmp_path / "filled.csv", key)
    assert len(sheet.answers) == len(key.clips) and {a.value for a in sheet.answers} == {4}
    # An empty template: every row unanswered, so there is nothing to analyse.
    with pytest.raises(ValueError, match="no answers"):
        load_answers(identification, key)


@pytest.mark.parametrize("row, message", [
    ("P01,clip_00,identification,Bored", "not one of"),
    ("P01,clip_00,agreement,6", "whole number from 1 to 5"),
    ("P01,clip_00,agreement,2.5", "whole number"),
    ("P01,nope,agreement,3", "not in the key"),
    ("P01,clip_00,rating,3", "unknown task"),
])
def test_bad_answers_are_named(tmp_path, row, message):
    key = make_key()
    save_key(key, tmp_path / "key.json")
    (tmp_path / "a.csv").write_text(f"participant,clip,task,answer\n{row}\n")
    with pytest.raises(ValueError, match=message):
        load_answers(tmp_path / "a.csv", key)


def test_duplicate_answer_and_cli_exit_code(tmp_path, capsys):
    key = make_key()
    save_key(key, tmp_path / "key.json")
    (tmp_path / "a.csv").write_text("participant,clip,task,answer\n"
                                    "P01,clip_00,agreement,3\nP01,clip_00.mp4,agreement,4\n")
    code = main(["study", "analyze", str(tmp_path / "a.csv"), "--key", str(tmp_path / "key.json"),
                 "--out", str(tmp_path / "out")])
    assert code == 2
    err = capsys.readouterr().err
    assert "row 3" in err and "twice" in err
    assert not (tmp_path / "out").exists()


def test_cli_analyze(tmp_path, capsys):
    key = make_key()
    save_key(key, tmp_path / "key.json")
    write_answers(tmp_path / "answers.csv", synthetic_answers(key, num_participants=12, seed=2))
    code = main(["study", "analyze", str(tmp_path / "answers.csv"), "--key",
                 str(tmp_path / "key.json"), "--out", str(tmp_path / "out")])
    assert code == 0
    assert "significant result(s)" in capsys.readouterr().out
    assert (tmp_path / "out" / "report.md").exists()

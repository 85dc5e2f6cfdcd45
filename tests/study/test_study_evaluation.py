"""The evaluation report's identification stand-in on the fixture clips (eemc.study.evaluation)."""
from __future__ import annotations

from pathlib import Path

from eemc.study.evaluation import identification_section, reference_clips

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "bandai"


def test_reference_clips_from_fixtures():
    found = reference_clips(("Sad", "Angry", "Happy"), FIXTURES, per_emotion=3)
    assert [p.name for p in found["Sad"]] == ["dataset-1_walk_sad_001.bvh"]
    assert [p.name for p in found["Angry"]] == ["dataset-1_walk_angry_001.bvh"]
    assert found["Happy"] == []


def test_identification_standin_on_fixture_mocap(tmp_path):
    from eemc.classifier import load_pad_regressor

    section = identification_section(tmp_path, load_pad_regressor(), ("Sad", "Angry", "Happy"),
                                     FIXTURES, per_emotion=2, synthesis=None)
    table = "\n".join(section.lines)
    assert "| reference mocap | 1/1 |" in table  # the sad fixture reads as Sad
    assert (tmp_path / "identification_standin.png").read_bytes()[:4] == b"\x89PNG"
    assert any("Happy" in m for m in section.missing)
    assert any("generator models" in m for m in section.missing)


def test_app_section_reads_the_benchmark_files(tmp_path, monkeypatch):
    import json

    from eemc.study import evaluation

    figures = {"mode": "headless (DIRECT)", "generator": "shipped ae", "seconds": 60.0,
               "edit_every": 5.0, "frames": 1800, "frame_median_ms": 33.3, "frame_p99_ms": 34.0,
               "frames_over_50ms": 0, "startup_animation_s": 2.05, "edit_visible_median_s": 0.1,
               "edit_visible_max_s": 0.2}
    soak = {"seconds": 3600.0, "rss_first_mib": 228.0, "rss_last_mib": 230.5, "rss_max_mib": 231.0,
            "rss_slope_second_half_mib_per_hour": 1.25, "threads_min": 2, "threads_max": 3,
            "edits": 60, "failures": [], "frame_median_ms": 33.3, "frame_p99_ms": 40.0}
    monkeypatch.setattr(evaluation, "REPOSITORY", tmp_path)
    monkeypatch.setattr(evaluation, "APP_FIGURES", tmp_path / "app_frame_times.json")
    monkeypatch.setattr(evaluation, "APP_SOAK", tmp_path / "app_soak.json")
    section = evaluation.app_section()
    assert len(section.missing) == 2 and "app_frame_times.py" in section.missing[0]
    (tmp_path / "app_frame_times.json").write_text(json.dumps(figures))
    (tmp_path / "app_soak.json").write_text(json.dumps(soak))
    section = evaluation.app_section()
    text = "\n".join(section.lines)
    assert section.missing == []
    assert "| 33.3 ms | 34.0 ms | 0 of 1800 | 2.0 s | 0.10 / 0.20 s |" in text
    assert "60 min, resident memory 228.0 -> 230.5 MiB" in text and "+1.2 MiB/h" in text
    assert "60 edits, 0 failures" in text


def test_identification_standin_physics_row(tmp_path):
    from eemc.classifier import load_pad_regressor

    physics = {"Sad": (True, 1.0), "Angry": (False, 0.5)}
    section = identification_section(tmp_path, load_pad_regressor(), ("Sad", "Angry"), FIXTURES,
                                     per_emotion=1, synthesis=None, physics=physics)
    table = "\n".join(section.lines)
    assert "| edited, physics (AutoEncoder) | 1/1 (1) | 0/1 (0.5) |" in table
    assert "PD targets edited" in table


def test_the_policy_section_covers_the_shipped_emotion_policies():
    import json

    from eemc.study import evaluation

    for walk in ("walk.json", "deepmimic_walk.json"):
        listed = json.loads((evaluation.REPOSITORY / "data" / "policies" / walk).read_text())
        expected = sorted(f"data/policies/{name}" for name in listed["emotion_policies"].values())
        assert expected and sorted(evaluation._emotion_run_files(f"data/policies/{walk}")) == expected
    assert evaluation.SYNTHESIS_METHODS[0] == "style"

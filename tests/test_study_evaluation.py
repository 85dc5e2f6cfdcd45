"""The evaluation report's identification stand-in on the fixture clips (eemc.study.evaluation)."""
from __future__ import annotations

from pathlib import Path

from eemc.study.evaluation import identification_section, reference_clips

FIXTURES = Path(__file__).parent / "fixtures" / "bandai"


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

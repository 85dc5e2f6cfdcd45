"""benchmarks/conditioned_between.py: the conditioned policy between its references."""
import json
from pathlib import Path

import pytest

from eemc.errors import InputError

from repo_scripts import load_script

REPO = Path(__file__).resolve().parents[2]


def _report():
    return load_script("benchmarks/conditioned_between.py")


def test_pairs_are_two_different_presets():
    report = _report()
    assert report.parse_pair("sad, TIRED") == ("Sad", "Tired")
    for bad in ("Sad", "Sad,Sad", "Sad,Tired,Happy"):
        with pytest.raises(InputError):
            report.parse_pair(bad)
    with pytest.raises(InputError, match="unknown emotion"):
        report.parse_pair("Sad,Gloomy")


def test_a_reading_is_placed_on_its_pair():
    # Sad (-0.6, -0.4, -0.3) to Tired (0.1, -0.7, -0.2): the midpoint is halfway and on the
    # segment, an end at 0 or 1, a point beside the midpoint as far off as it is beside it.
    report = _report()
    assert report.placed_on_pair((-0.25, -0.55, -0.25), "Sad", "Tired") == pytest.approx((0.5, 0.0))
    assert report.placed_on_pair((0.1, -0.7, -0.2), "Sad", "Tired") == pytest.approx((1.0, 0.0))
    along, off = report.placed_on_pair((-0.25, -0.55, 0.75), "Sad", "Tired")
    assert along == pytest.approx(0.5 + 0.1 / 0.59) and 0.9 < off < 1.0


def test_the_shipped_list_names_one_conditioned_checkpoint():
    report = _report()
    checkpoint = report.conditioned_checkpoint(REPO / "data" / "policies" / "walk_pad.json")
    listed = json.loads((REPO / "data" / "policies" / "walk_pad_sad.json").read_text())
    assert checkpoint == REPO / listed["ckpt"]
    with pytest.raises(InputError, match="one PAD-conditioned checkpoint"):
        report.conditioned_checkpoint(REPO / "data" / "policies" / "walk.json")


def test_a_midpoint_reference_is_made_played_and_read(tmp_path, capsys):
    report = _report()
    assert report.main(["--pairs", "Sad,Tired", "--seeds", "0", "--seconds", "2",
                        "--out", str(tmp_path), "--json", str(tmp_path / "rows.json")]) == 0
    rows = json.loads((tmp_path / "rows.json").read_text())["rows"]
    reference, played = rows
    assert reference["seed"] is None and played["seed"] == 0
    assert played["survived_seconds"] == pytest.approx(2.0, abs=0.05)
    run_file = json.loads((tmp_path / "walk_pad_sad-tired.json").read_text())
    assert run_file["env_args"]["pad"] == pytest.approx([-0.25, -0.55, -0.25])
    assert (tmp_path / "humanoid3d_walk_sad_tired.txt").exists()
    assert "| Sad-Tired | 0 | 2.0 |" in capsys.readouterr().out
    assert report.main(["--pairs", "Sad", "--seconds", "2"]) == 2

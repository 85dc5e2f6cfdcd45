"""scripts/why_this_reading.py: the emotion softmax's reading taken apart by feature."""
from pathlib import Path

import numpy as np

from repo_scripts import load_script

REPO = Path(__file__).resolve().parents[1]
SAD = REPO / "data" / "motions" / "bandai_walk_sad.json"
NEUTRAL = REPO / "data" / "motions" / "bandai_walk_neutral.json"


def test_the_shares_add_up_to_the_difference_of_the_logits():
    from eemc.classifier import load_pad_regressor

    script = load_script("scripts/why_this_reading.py")
    model = load_pad_regressor(REPO / "models" / "classifier_softmax")
    scores = model.standardised(script.feature_sets(model, SAD)).mean(axis=0)
    shares, bias = script.pushes(model, scores, "Sad", "Neutral")
    logits = model.weights @ scores + model.biases
    sad, neutral = model.emotions.index("Sad"), model.emotions.index("Neutral")
    np.testing.assert_allclose(shares.sum() + bias, logits[sad] - logits[neutral], rtol=1e-12)


def test_two_walks_side_by_side(capsys):
    script = load_script("scripts/why_this_reading.py")
    assert script.main([str(SAD), str(NEUTRAL), "--versus", "Sad", "Neutral", "--top", "4"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("data/motions/bandai_walk_sad.json: ")
    assert "Sad" in out.splitlines()[0].split(";")[1]           # the sad walk's likeliest emotions
    rows = [line for line in out.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == 1 + 4                                   # the header and --top features
    assert out.count("logit Sad − logit Neutral") == 2


def test_an_unknown_emotion_is_one_line(capsys):
    script = load_script("scripts/why_this_reading.py")
    assert script.main([str(SAD), "--versus", "Sad", "Gloomy"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Gloomy" in err and err.count("\n") == 1

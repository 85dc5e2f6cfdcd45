"""eemc.classifier and its training (eemc.lma_dataset, eemc.classifier_fitting, eemc.classifier_training,
eemc.results.classifier_report): Algorithm 4.2, batching, clip-grouped training.

Training tests use a small synthetic dataset with the real table schema
(:data:`eemc.dataset.COLUMNS`): each emotion has its own feature means, each clip
a small offset of its own, each row noise, so a clip's rows resemble each other
more than they resemble other clips' (the leak a row split exploits).
"""
from __future__ import annotations

import dataclasses
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from eemc import cli, emotions
from eemc import classifier as clf
from eemc import classifier_fitting as fitting
from eemc import classifier_training as training
from eemc import lma_dataset
from eemc.errors import InputError
from eemc.results import classifier_report
from eemc.lma import FEATURE_NAMES, FEATURE_SETS, NUM_FEATURES, LMAConfig, LMARecord, save_records
from synthetic_lma import clip_rows, dataset_table, write_dataset

# ---------------------------------------------------------------------------
# Algorithm 4.2 on hand-made numbers
# ---------------------------------------------------------------------------

HAND_PREDICTIONS = np.array([
    # P: largest 0.6, 3 positive vs 1 negative -> agrees: 0.75 * 0.275 + 0.25 * 0.6 = 0.35625
    # A: largest -0.5, 3 positive vs 1 negative -> disagrees: mean 0.025
    # D: largest 0.5, 2 positive vs 2 negative -> no majority: mean 0.025
    [0.2, -0.5, 0.5],
    [0.4, 0.1, -0.2],
    [-0.1, 0.2, 0.1],
    [0.6, 0.3, -0.3],
])


def test_final_prediction_follows_algorithm_4_2():
    np.testing.assert_allclose(clf.final_pad_prediction(HAND_PREDICTIONS), [0.35625, 0.025, 0.025])


def test_final_prediction_negative_majority_and_single_value():
    # mean -0.3, largest -0.8 with 2 of 3 negative: 0.75 * -0.3 + 0.25 * -0.8 = -0.425
    predictions = np.array([[-0.8, 0.0, 0.4], [-0.2, 0.0, 0.4], [0.1, 0.0, 0.4]])
    np.testing.assert_allclose(clf.final_pad_prediction(predictions), [-0.425, 0.0, 0.4])
    np.testing.assert_allclose(clf.final_pad_prediction([[0.3, -0.2, 0.0]]), [0.3, -0.2, 0.0])


def test_running_accumulator_matches_the_batch_function():
    rng = np.random.default_rng(3)
    predictions = rng.uniform(-1, 1, size=(57, 3))
    accumulator = clf.PadAccumulator()
    for chunk in np.array_split(predictions, 6):
        accumulator.add(chunk)
    np.testing.assert_allclose(accumulator.final(), clf.final_pad_prediction(predictions))
    accumulator.reset()
    with pytest.raises(ValueError, match="no predictions"):
        accumulator.final()


# ---------------------------------------------------------------------------
# Runtime batching
# ---------------------------------------------------------------------------

class LinearRegressor:
    """Stand-in for PadRegressor (a :class:`PadModel`): PAD = the first three features / 10
    (hand-computable)."""

    num_features = NUM_FEATURES
    manifest: dict = {}

    def __init__(self, gate: threading.Event | None = None):
        self.gate = gate
        self.threads: set[str] = set()

    def predict(self, features):
        if self.gate is not None:
            self.gate.wait(5)
        self.threads.add(threading.current_thread().name)
        return np.asarray(features, dtype=float)[:, :3] / 10.0


def _feature_sets(num: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-5, 5, size=(num, NUM_FEATURES))


def test_batches_are_means_and_final_uses_every_prediction():
    feature_sets = _feature_sets(25)
    seen = []
    with clf.EmotionClassifier(LinearRegressor(), batch_size=10, on_batch=seen.append) as classifier:
        classifier.add_many(feature_sets)
        final = classifier.finish(timeout=10)
        batches = classifier.batches
    assert [batch.num_feature_sets for batch in batches] == [10, 10, 5]
    assert [batch.index for batch in batches] == [0, 1, 2]
    for batch, rows in zip(batches, (slice(0, 10), slice(10, 20), slice(20, 25))):
        np.testing.assert_allclose(batch.pad, feature_sets[rows, :3].mean(axis=0) / 10.0)
    np.testing.assert_allclose(final.pad, clf.final_pad_prediction(feature_sets[:, :3] / 10.0))
    assert final.num_feature_sets == 25
    assert final.emotion == emotions.closest_emotion(final.pad).name
    assert [batch.index for batch in seen] == [0, 1, 2]


class TanhModel:
    """A PAD model that is not XGBoost: PAD = tanh of the first three features."""

    num_features = NUM_FEATURES

    def __init__(self, manifest: dict):
        self.manifest = manifest

    def predict(self, features):
        return np.tanh(np.asarray(features, dtype=float)[:, :3])


def test_any_pad_model_works_through_classify_motion(deepmimic_walk):
    """The runtime needs only PadModel's members: a model of another kind, with LMA settings
    of its own in its manifest, classifies a motion without a change to the runtime."""
    from eemc.lma import extract_lma_features

    slow = LMAConfig(pool_rate=-2.0)   # a feature set every 15 frames instead of 5
    model = TanhModel({"extra": {"lma_config": slow.to_dict()}})
    assert isinstance(model, clf.PadModel) and isinstance(LinearRegressor(), clf.PadModel)
    assert not isinstance(object(), clf.PadModel)
    result = clf.classify_motion(model, deepmimic_walk)
    features = np.asarray(extract_lma_features(deepmimic_walk, slow), dtype=float)
    assert result.final.num_feature_sets == len(features) > 0
    np.testing.assert_allclose(result.final.pad, clf.final_pad_prediction(np.tanh(features[:, :3])))
    assert sum(batch.num_feature_sets for batch in result.batches) == len(features)
    # without LMA settings in the manifest the default extraction is used: three times as many sets
    default = clf.classify_motion(TanhModel({}), deepmimic_walk)
    assert default.final.num_feature_sets == len(extract_lma_features(deepmimic_walk, LMAConfig()))
    assert default.final.num_feature_sets > len(features)


def test_prediction_runs_on_a_worker_without_blocking_the_caller():
    gate = threading.Event()
    regressor = LinearRegressor(gate)
    with clf.EmotionClassifier(regressor, batch_size=10) as classifier:
        started = time.perf_counter()
        classifier.add_many(_feature_sets(20))  # two full batches, the worker is held at the gate
        assert time.perf_counter() - started < 1.0
        assert classifier.batches == ()
        assert not classifier.wait(timeout=0.05)
        gate.set()
        assert classifier.wait(timeout=10)
        assert len(classifier.batches) == 2
    assert regressor.threads == {"eemc-emotion-classifier"}


def test_many_threads_feeding_one_classifier():
    feature_sets = _feature_sets(200, seed=1)
    with clf.EmotionClassifier(LinearRegressor(), batch_size=10) as classifier:
        threads = [threading.Thread(target=classifier.add_many, args=(part,))
                   for part in np.array_split(feature_sets, 4)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        final = classifier.finish(timeout=10)
        assert [batch.index for batch in classifier.batches] == list(range(20))
    assert final.num_feature_sets == 200
    # the order of rows differs between threads; mean and largest value do not
    np.testing.assert_allclose(final.pad, clf.final_pad_prediction(feature_sets[:, :3] / 10.0))


def test_history_is_bounded_and_reset_drops_the_old_motion():
    gate = threading.Event()
    with clf.EmotionClassifier(LinearRegressor(gate), batch_size=2, max_history=3) as classifier:
        classifier.add_many(_feature_sets(6, seed=2))  # three batches waiting at the gate
        classifier.reset()  # a new motion: the queued batches must not count
        gate.set()
        new = np.full((2, NUM_FEATURES), 1.0)
        classifier.add_many(new)
        final = classifier.finish(timeout=10)
        np.testing.assert_allclose(final.pad, [0.1, 0.1, 0.1])
        assert final.num_feature_sets == 2
        classifier.add_many(_feature_sets(10, seed=4))
        classifier.wait(timeout=10)
        assert len(classifier.batches) == 3


def test_bad_feature_sets_and_empty_motion():
    with clf.EmotionClassifier(LinearRegressor()) as classifier:
        with pytest.raises(InputError, match="expected 25 LMA features per feature set, got 24"):
            classifier.add(np.zeros(24))
        with pytest.raises(InputError, match="NaN"):
            classifier.add(np.full(NUM_FEATURES, np.nan))
        with pytest.raises(InputError, match="no LMA feature sets"):
            classifier.finish(timeout=5)


# ---------------------------------------------------------------------------
# Synthetic dataset with the real schema
# ---------------------------------------------------------------------------

def synthetic_table(clips_per_emotion: int = 4, rows_per_clip: int = 24, seed: int = 0):
    rng = np.random.default_rng(seed)
    emotion_means = {name: rng.normal(size=NUM_FEATURES) * 2.0 for name in emotions.EMOTIONS}
    clips = []
    for name, mean in emotion_means.items():
        for clip in range(clips_per_emotion):
            sub = 1 if name in ("Tired", "Angry", "Happy", "Sad", "Proud", "Confident", "Confident 2",
                                "Afraid") else 2
            clip_id = f"dataset-{sub}_walk_{name.lower().replace(' ', '')}_{clip:03d}"
            offset = rng.normal(size=NUM_FEATURES) * 0.3
            features = mean + offset + rng.normal(size=(rows_per_clip, NUM_FEATURES)) * 0.3
            clips.append(clip_rows(clip_id, sub, name, emotions.EMOTIONS[name], features))
    return dataset_table(clips)


def write_synthetic_dataset(path: Path, **kwargs) -> Path:
    return write_dataset(synthetic_table(**kwargs), path)


@pytest.fixture(scope="module")
def synthetic_dataset():
    return lma_dataset.lma_dataset_from_table(synthetic_table(), source="synthetic")


# ---------------------------------------------------------------------------
# Splits, preparation, search space
# ---------------------------------------------------------------------------

def test_clip_split_and_folds_never_put_a_clip_on_both_sides(synthetic_dataset):
    clips, strata = synthetic_dataset.clip_table()
    train_clips, test_clips = lma_dataset.split_clips(clips, strata, 0.25, seed=7)
    assert not set(train_clips) & set(test_clips)
    assert set(train_clips) | set(test_clips) == set(clips)
    # stratified: every emotion (4 clips each) keeps clips on both sides
    train_strata = strata[np.isin(clips, train_clips)]
    assert set(train_strata) == set(strata) == set(strata[np.isin(clips, test_clips)])
    train_rows = synthetic_dataset.rows_of_clips(train_clips)
    test_rows = synthetic_dataset.rows_of_clips(test_clips)
    assert not set(synthetic_dataset.clip_ids[train_rows]) & set(synthetic_dataset.clip_ids[test_rows])

    train = synthetic_dataset.subset(train_rows)
    folds = lma_dataset.clip_folds(train_clips, train_strata, num_folds=3, seed=7)
    assert set(folds) == set(train_clips)
    covered = []
    for fit_rows, validation_rows in lma_dataset.fold_rows(train, folds):
        fit_clips, validation_clips = set(train.clip_ids[fit_rows]), set(train.clip_ids[validation_rows])
        assert fit_clips and validation_clips and not fit_clips & validation_clips
        covered.extend(validation_rows.tolist())
    assert sorted(covered) == list(range(train.num_rows))


def test_row_split_metrics_differ_from_clip_split_as_documented(synthetic_dataset):
    """The row split scores better than held-out clips: the leak the issue asks to show."""
    config = fitting.ClassifierTrainingConfig(num_boost_rounds=30, nthread=1)
    params = [fitting.TABLE_5_3_DEFAULTS] * 3
    row_split = training.row_split_metrics(synthetic_dataset, fitting.Preparation(), params, config)
    clips, strata = synthetic_dataset.clip_table()
    train_clips, test_clips = lma_dataset.split_clips(clips, strata, 0.25, seed=0)
    train = synthetic_dataset.subset(synthetic_dataset.rows_of_clips(train_clips))
    test = synthetic_dataset.subset(synthetic_dataset.rows_of_clips(test_clips))
    regressor = fitting.fit_pad_regressor(train.features, train.targets, train.emotions, train.feature_names,
                                           fitting.Preparation(), params, config)
    clip_split = fitting.regression_metrics(regressor.predict(test.features), test.targets)
    assert row_split["mae_mean"] < clip_split["mae_mean"]


def test_balancing_outliers_and_subsets():
    rng = np.random.default_rng(0)
    emotion_names = np.array(["Neutral"] * 60 + ["Angry"] * 12 + ["Sad"] * 20)
    targets = np.array([emotions.EMOTIONS[name] for name in emotion_names])
    features = rng.normal(size=(emotion_names.size, 6))
    features[:, 0] += targets[:, 0] * 5.0  # feature 0 follows pleasure
    features[5, 3] = 40.0  # one planted outlier
    config = fitting.ClassifierTrainingConfig(subset_min_correlation=0.5, min_subset_features=1)

    under = fitting.prepare_training_data(features, targets, emotion_names,
                                           fitting.Preparation(balancing="undersample"), config, seed=1)
    assert under.features.shape[0] == 3 * 12
    smote = fitting.prepare_training_data(features, targets, emotion_names,
                                           fitting.Preparation(balancing="smote"), config, seed=1)
    assert smote.features.shape[0] == 3 * 60
    assert {tuple(row) for row in smote.targets} == {tuple(emotions.EMOTIONS[n]) for n in ("Neutral", "Angry", "Sad")}
    outliers = fitting.prepare_training_data(features, targets, emotion_names,
                                              fitting.Preparation(remove_outliers=True), config, seed=1)
    assert outliers.num_outliers_removed >= 1
    assert outliers.features.shape[0] == emotion_names.size - outliers.num_outliers_removed
    assert np.abs(outliers.features).max() < 10  # the outlier is gone
    subsets = fitting.prepare_training_data(features, targets, emotion_names,
                                             fitting.Preparation(feature_subsets=True), config, seed=1)
    assert 0 in subsets.feature_indices[0]
    assert len(subsets.feature_indices[0]) < 6
    plain = fitting.prepare_training_data(features, targets, emotion_names, fitting.Preparation(), config, seed=1)
    np.testing.assert_allclose(plain.features.mean(axis=0), 0.0, atol=1e-12)  # standardised on these rows
    np.testing.assert_allclose(plain.features.std(axis=0), 1.0)


def test_random_search_draws_from_table_5_3():
    draws = fitting.draw_hyperparameters(12, seed=5)
    assert draws[0] == fitting.TABLE_5_3_DEFAULTS
    assert len({tuple(sorted(d.items())) for d in draws}) == 12
    for draw in draws:
        assert set(draw) == set(fitting.TABLE_5_3_GRID)
        for name, value in draw.items():
            assert value in fitting.TABLE_5_3_GRID[name]
    assert draws == fitting.draw_hyperparameters(12, seed=5)
    assert fitting.GRID_SIZE == 5 * 4 * 2 * 3 * 4 * 2 * 2 * 2


def test_experiment_plans():
    one = training.experiment_plan("one-at-a-time", [5, 15])
    assert [p.name for p in one] == [
        "standardise (5-frame windows)", "standardise + mirror (5-frame windows)",
        "standardise + undersample (5-frame windows)",
        "standardise + smote (5-frame windows)", "standardise + z-score outliers (5-frame windows)",
        "standardise + feature subsets (5-frame windows)", "standardise (15-frame windows)",
        "standardise + mirror (15-frame windows)"]
    every = training.experiment_plan("all", [5, 15])
    assert len(every) == 2 * (12 + 4) and len(set(every)) == len(every)
    assert not any(p.mirror and p.balancing != "none" for p in every)


def test_mirror_step_adds_each_row_mirrored_with_its_label():
    from eemc.lma import FEATURE_INDEX, MIRRORED_FEATURES

    features = np.arange(2 * 25, dtype=float).reshape(2, 25)
    targets = np.array([[0.1, 0.2, 0.3], [-0.4, -0.5, -0.6]])
    prepared = fitting.prepare_training_data(features, targets, np.array(["Sad", "Happy"]),
                                              fitting.Preparation(mirror=True),
                                              fitting.ClassifierTrainingConfig(), seed=0)
    raw = prepared.features * prepared.scaler.scale + prepared.scaler.mean
    np.testing.assert_allclose(raw[:2], features)
    np.testing.assert_allclose(raw[2:], features[:, list(MIRRORED_FEATURES)])
    np.testing.assert_allclose(raw[2, FEATURE_INDEX["l_hand_speed"]], features[0, FEATURE_INDEX["r_hand_speed"]])
    np.testing.assert_allclose(prepared.targets, np.concatenate([targets, targets]))
    assert training.experiment_plan("none", [5]) == []


def test_mirror_step_swaps_the_gait_sets_left_and_right_columns():
    """49 columns: the thesis's 25 and the 24 gait extras, both swapped l_ <-> r_ by name."""
    names = FEATURE_SETS["gait"]
    features = np.arange(2 * len(names), dtype=float).reshape(2, len(names))
    targets = np.zeros((2, 3))
    for feature_names in (names, None):   # named, or told by the column count
        prepared = fitting.prepare_training_data(features, targets, np.array(["Sad", "Happy"]),
                                                  fitting.Preparation(mirror=True),
                                                  fitting.ClassifierTrainingConfig(), seed=0,
                                                  feature_names=feature_names)
        raw = prepared.features * prepared.scaler.scale + prepared.scaler.mean
        mirrored = dict(zip(names, raw[2]))
        original = dict(zip(names, features[0]))
        for left, right in (("l_hand_speed", "r_hand_speed"), ("l_hand_forward", "r_hand_forward"),
                            ("l_knee_lift", "r_knee_lift")):
            assert mirrored[left] == original[right] and mirrored[right] == original[left]
        assert mirrored["trunk_lean"] == original["trunk_lean"]
    with pytest.raises(InputError, match="no known feature set has 7"):
        fitting.prepare_training_data(np.zeros((2, 7)), targets, np.array(["Sad", "Happy"]),
                                      fitting.Preparation(mirror=True), fitting.ClassifierTrainingConfig(), seed=0)


# ---------------------------------------------------------------------------
# End to end: train on a synthetic CSV, save, load, classify from the CLI
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("trained")
    data = write_synthetic_dataset(folder / "lma_dataset.csv.gz", clips_per_emotion=5, rows_per_clip=20)
    data_15 = write_synthetic_dataset(folder / "lma_dataset_15.csv.gz", clips_per_emotion=5, rows_per_clip=8,
                                      seed=0)
    from eemc import dataset

    dataset.manifest_path_for(data_15).write_text(json.dumps({"lma_config": LMAConfig(pool_rate=-2).to_dict()}))
    config = fitting.ClassifierTrainingConfig(num_draws=2, num_folds=2, experiment_folds=2,
                                               num_boost_rounds=25, nthread=1)
    result = training.train_classifier(data, folder / "model", config, data_15_path=data_15,
                                       log=lambda message: None, command="test")
    assert not (folder / "docs").exists()      # training writes the model only; the report is apart
    classifier_report.write_classifier_report(result, folder / "docs")
    return folder, result


def test_training_writes_model_report_and_figures(trained):
    folder, result = trained
    report = result.report
    assert (folder / "model" / "manifest.json").is_file()
    for name in classifier_report.FIGURE_FILES.values():
        assert (folder / "docs" / "figures" / name).stat().st_size > 1000
    assert json.loads((folder / "docs" / classifier_report.REPORT_FILE).read_text())["command"] == "test"
    assert "| ours, clip split, per clip" in (folder / "docs" / classifier_report.RESULTS_FILE).read_text()
    assert [row["name"] for row in report["experiments"]][-1] == "standardise + mirror (15-frame windows)"
    assert report["chosen_preparation"] in [row["preparation"] for row in report["experiments"]]
    assert len(report["search"]["draws"]) == 2
    manifest = json.loads((folder / "model" / "manifest.json").read_text())
    assert manifest["feature_names"] == list(FEATURE_NAMES)
    assert manifest["data"]["licence"] == "CC BY-NC 4.0"
    # the runtime extracts windows of the length the chosen training data used
    assert manifest["extra"]["lma_config"]["pool_rate"] == {5: -1.0, 15: -2.0}[
        report["chosen_preparation"]["window_frames"]]
    assert set(manifest["files"]) == {"pleasure.ubj", "arousal.ubj", "dominance.ubj", "scaler.json"}
    # no test clip was trained on
    test_clips = set(manifest["extra"]["test_clips"])
    assert test_clips and manifest["metrics"]["clip_split"]["num_test_clips"] == len(test_clips)


def test_training_stages_return_frozen_results(trained):
    """Each stage's result is frozen; the plan's held-out clips are the ones the fit and the manifest name."""
    folder, result = trained
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.plan.test_clips = result.plan.train_clips
    test_clips = set(json.loads((folder / "model" / "manifest.json").read_text())["extra"]["test_clips"])
    assert set(result.plan.test_clips.tolist()) == test_clips
    assert not set(result.plan.train_clips.tolist()) & test_clips
    assert set(result.fitted.test.clip_ids.tolist()) == test_clips
    assert not set(result.fitted.train.clip_ids.tolist()) & test_clips
    assert result.evaluation.test_predictions.shape == (result.fitted.test.num_rows, 3)
    assert result.saved.num_bytes == result.report["model_bytes"]


def test_training_learned_something(trained):
    """Held-out clips are predicted far better than by always answering the mean PAD."""
    clips = trained[1].report["metrics"]["clip_split"]["test_clips"]
    pads = np.array(list(emotions.EMOTIONS.values()))
    baseline = np.abs(pads - pads.mean(axis=0)).mean(axis=0)
    for coordinate, name in enumerate(clf.PAD_NAMES):
        assert clips[f"mae_{name}"] < 0.5 * baseline[coordinate]
    assert clips["nearest_emotion_accuracy"] >= 0.8


def test_saved_model_round_trips(trained, synthetic_dataset):
    folder, _ = trained
    regressor = clf.load_pad_regressor(folder / "model")
    predictions = regressor.predict(synthetic_dataset.features[:7])
    assert predictions.shape == (7, 3) and np.all(np.abs(predictions) <= 1)
    copy = folder / "copy"
    clf.save_pad_regressor(regressor, copy, config={}, metrics={})
    np.testing.assert_array_equal(clf.load_pad_regressor(copy).predict(synthetic_dataset.features[:7]), predictions)
    np.testing.assert_array_equal(regressor.predict(synthetic_dataset.features[0]), predictions[:1])


def _run_cli(monkeypatch, *argv) -> int:
    return cli.main(list(map(str, argv)))


def _records_file(path: Path, features: np.ndarray) -> Path:
    save_records([LMARecord(i, None, row) for i, row in enumerate(features)], path)
    return path


def test_classify_cli_json_output_in_input_order(trained, synthetic_dataset, tmp_path, monkeypatch, capsys):
    folder, _ = trained
    angry = synthetic_dataset.features[synthetic_dataset.emotions == "Angry"][:23]
    sad = synthetic_dataset.features[synthetic_dataset.emotions == "Sad"][:5]
    first = _records_file(tmp_path / "angry.json", angry)
    second = tmp_path / "sad.jsonl"
    second.write_text("".join(json.dumps({"frame_counter": i, "label": None, "lma_features": row.tolist()}) + "\n"
                              for i, row in enumerate(sad)))
    assert _run_cli(monkeypatch, "classify", first, second, "--json", "--model", folder / "model") == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [line["file"] for line in lines] == [str(first), str(second)]
    for line in lines:
        assert {"file", "pleasure", "arousal", "dominance", "emotion", "distance", "batches"} <= set(line)
    assert len(lines[0]["batches"]) == 3 and len(lines[1]["batches"]) == 1
    assert lines[0]["emotion"] == "Angry" and lines[1]["emotion"] == "Sad"
    regressor = clf.load_pad_regressor(folder / "model")
    expected = clf.final_pad_prediction(regressor.predict(angry))
    np.testing.assert_allclose([lines[0][k] for k in ("pleasure", "arousal", "dominance")], expected)


def test_classify_cli_text_output(trained, synthetic_dataset, tmp_path, monkeypatch, capsys):
    folder, _ = trained
    path = _records_file(tmp_path / "happy.json", synthetic_dataset.features[synthetic_dataset.emotions == "Happy"][:12])
    assert _run_cli(monkeypatch, "classify", path, "--model", folder / "model") == 0
    out = capsys.readouterr().out
    assert "batch   1  sets    1-10" in out and "batch   2  sets   11-12" in out
    assert "final" in out and "-> Happy" in out


@pytest.mark.parametrize("content, suffix, message", [
    ("[{\"lma_features\": [1.0, 2.0]}]", ".json", "feature set 0 has 2 LMA features, expected 25"),
    ("hello", ".csv", "unknown file type .csv"),
    ("{not json", ".jsonl", "not valid JSON"),
    ("[]", ".json", "holds no feature sets"),
])
def test_classify_cli_bad_input_exits_2(trained, tmp_path, monkeypatch, capsys, content, suffix, message):
    folder, _ = trained
    path = tmp_path / f"input{suffix}"
    path.write_text(content)
    assert _run_cli(monkeypatch, "classify", path, "--model", folder / "model") == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_classify_cli_refuses_corrupted_or_missing_model(trained, synthetic_dataset, tmp_path, monkeypatch, capsys):
    import shutil

    folder, _ = trained
    model = tmp_path / "model"
    shutil.copytree(folder / "model", model)
    features = _records_file(tmp_path / "f.json", synthetic_dataset.features[:3])
    booster = model / "arousal.ubj"
    data = bytearray(booster.read_bytes())
    data[-10] ^= 0x55
    booster.write_bytes(bytes(data))
    assert _run_cli(monkeypatch, "classify", features, "--model", model) == 2
    err = capsys.readouterr().err
    assert "arousal.ubj" in err and "sha256" in err and err.count("\n") == 1
    booster.unlink()
    assert _run_cli(monkeypatch, "classify", features, "--model", model) == 2
    assert "arousal.ubj: model file missing" in capsys.readouterr().err
    assert _run_cli(monkeypatch, "classify", features, "--model", tmp_path / "absent") == 2
    assert "model folder not found" in capsys.readouterr().err


def test_classify_file_reads_a_motion(trained, deepmimic_walk_path):
    """A DeepMimic motion goes through LMA extraction and the same runtime loop."""
    folder, _ = trained
    regressor = clf.load_pad_regressor(folder / "model")
    result = clf.classify_file(regressor, deepmimic_walk_path)
    assert result.final.num_feature_sets > 0
    assert sum(batch.num_feature_sets for batch in result.batches) == result.final.num_feature_sets
    assert result.final.emotion in emotions.PRESETS


def test_train_cli_bad_data_exits_2(tmp_path, monkeypatch, capsys):
    assert _run_cli(monkeypatch, "train", "classifier", "--data", tmp_path / "none.csv.gz",
                    "--out", tmp_path / "m", "--docs", "none") == 2
    assert "file not found" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# The shipped model
# ---------------------------------------------------------------------------

BANDAI_FIXTURES = Path(__file__).parent / "fixtures" / "bandai"


@pytest.mark.parametrize("folder, names", [(clf.DEFAULT_MODEL_DIR, FEATURE_SETS["gait"]),
                                           (clf.THESIS_MODEL_DIR, FEATURE_NAMES)])
def test_shipped_model_reads_fixture_clips_sensibly(folder, names):
    """Both shipped classifiers load (manifest and sha256 verified) and order emotions sensibly.

    The fixtures are short excerpts of Bandai-1 walks; the shipped models' own figures are
    in docs/classifier.md and docs/classifier_generalisation.md.  Here: the neutral walk
    reads as Neutral, the sad walk has lower pleasure and arousal than the angry one, and
    the angry walk more dominance than the sad one.
    """
    regressor = clf.load_pad_regressor(folder)
    assert regressor.feature_names == names
    read = {name: clf.classify_file(regressor, BANDAI_FIXTURES / f"dataset-1_walk_{name}_001.bvh").final
            for name in ("normal", "sad", "angry")}
    assert read["normal"].emotion == "Neutral"
    assert read["sad"].pad[0] < read["normal"].pad[0]
    assert read["sad"].pad[1] < read["angry"].pad[1]
    assert read["sad"].pad[2] < read["angry"].pad[2]


def test_smote_keeps_an_emotion_with_a_single_row():
    rng = np.random.default_rng(1)
    emotion_names = np.array(["Neutral"] * 20 + ["Sad"] * 6 + ["Angry"])
    targets = np.array([emotions.EMOTIONS[name] for name in emotion_names])
    prepared = fitting.prepare_training_data(rng.normal(size=(27, 4)), targets, emotion_names,
                                              fitting.Preparation(balancing="smote"),
                                              fitting.ClassifierTrainingConfig(), seed=0)
    assert prepared.features.shape[0] == 20 + 20 + 1

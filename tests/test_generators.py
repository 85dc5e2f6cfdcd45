"""eemc.generators and their training (eemc.generator_fitting, eemc.generator_training,
eemc.results.generators_report): PAD -> LMA generation, Direct and AutoEncoder.

Training tests use a small synthetic dataset with the real table schema in which
the features depend linearly on each emotion's PAD (plus a per-clip offset and
per-row noise), so a classifier can read PAD back from them and a generator can
learn to produce them.  A tiny classifier is trained on it first (the generators
need one for relabelling and for the round trip).
"""
from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from eemc import cli, emotions
from eemc import classifier as clf
from eemc import classifier_fitting as cf
from eemc import classifier_training as ct
from eemc import generator_fitting as gf
from eemc import generator_training as gt
from eemc import generators as gen
from eemc import lma_dataset
from eemc.errors import InputError
from eemc.results import generators_report
from eemc.lma import FEATURE_NAMES, FEATURE_SETS, NUM_FEATURES
from synthetic_lma import clip_rows, dataset_table, write_dataset

# ---------------------------------------------------------------------------
# Input checks and the numpy decoder, by hand
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("pad, message", [
    ((0.0, 1.2, 0.0), "arousal 1.2 is outside"),
    ((-1.0001, 0.0, 0.0), "pleasure -1.0001 is outside"),
    ([(0.0, 0.0, 0.0), (0.0, 0.0, -3.0)], "dominance -3 is outside"),
    ((0.0, float("nan"), 0.0), "NaN"),
    ((0.0, 0.0), "3 numbers"),
    ("abc", "3 numbers"),
])
def test_check_pad_refuses_bad_pad(pad, message):
    with pytest.raises(InputError, match=message):
        gen.check_pad(pad)


def test_check_pad_accepts_the_closed_range_unchanged():
    pad = gen.check_pad((-1.0, 1.0, 0.25))
    np.testing.assert_array_equal(pad, [[-1.0, 1.0, 0.25]])
    assert gen.check_pad([(0, 0, 0), (1, -1, 1)]).shape == (2, 3)


def test_dense_stack_matches_a_hand_computation():
    # layer 1: x=(1, -2) -> (1*1 + -2*0 + 0, 1*1 + -2*1 - 0.5) = (1, -1.5); relu -> (1, 0)
    # layer 2: (1, 0) @ [[2], [3]] + 1 = 3, linear
    stack = gen.DenseStack(kernels=(np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[2.0], [3.0]])),
                           biases=(np.array([0.0, -0.5]), np.array([1.0])), activations=("relu", "linear"))
    np.testing.assert_allclose(stack(np.array([[1.0, -2.0]])), [[3.0]])
    elu = gen.DenseStack(kernels=(np.eye(2),), biases=(np.zeros(2),), activations=("elu",))
    np.testing.assert_allclose(elu(np.array([[2.0, -1.0]])), [[2.0, np.expm1(-1.0)]], rtol=1e-6)
    round_trip = gen.DenseStack.from_npz_arrays(stack.to_npz_arrays(), stack.activations)
    np.testing.assert_array_equal(round_trip(np.array([[0.3, 0.7]])), stack(np.array([[0.3, 0.7]])))
    with pytest.raises(ValueError, match="unsupported activation"):
        gen.DenseStack(kernels=(np.eye(2),), biases=(np.zeros(2),), activations=("softmax",))
    with pytest.raises(ValueError, match="does not match"):
        gen.DenseStack(kernels=(np.eye(2), np.eye(3)), biases=(np.zeros(2), np.zeros(3)),
                       activations=("relu", "linear"))


def test_label_pads_are_the_fourteen_distinct_table_5_1_pads():
    names, pads = gf.label_pads()
    assert names == list(emotions.EMOTIONS)
    assert pads.shape == (14, 3) and np.unique(pads, axis=0).shape[0] == 14


def test_choose_draw_takes_the_simplest_draw_close_to_the_best():
    candidates = [{"max_depth": 15, "min_child_weight": 1}, {"max_depth": 6, "min_child_weight": 1},
                  {"max_depth": 6, "min_child_weight": 21}, {"max_depth": 3, "min_child_weight": 5}]
    cv_mae = np.array([1.00, 1.01, 1.015, 1.05])
    assert gf.choose_draw(cv_mae, candidates, 0.0) == 0
    # within 2% of 1.00: draws 0-2; the shallowest are 1 and 2, and 2 has larger leaves
    assert gf.choose_draw(cv_mae, candidates, 0.02) == 2
    assert gf.choose_draw(cv_mae, candidates, 0.05) == 3


def test_verb_and_training_target_are_registered():
    from eemc.commands import train

    assert cli.VERBS["generate"] == "eemc.commands.generate"
    assert train.TARGETS["generators"] == "eemc.commands.train_generators"


# ---------------------------------------------------------------------------
# Synthetic dataset, a tiny classifier, tiny generators
# ---------------------------------------------------------------------------

def synthetic_table(clips_per_emotion: int = 5, rows_per_clip: int = 16, seed: int = 0):
    """Features = 1 + 0.5 * (W @ PAD) + clip offset + noise, W fixed (25, 3): positive, PAD-readable."""
    rng = np.random.default_rng(seed)
    weights = rng.normal(size=(NUM_FEATURES, 3))
    clips = []
    for name, pad in emotions.EMOTIONS.items():
        for clip in range(clips_per_emotion):
            sub = 2 if name in ("Neutral", "Tired 2", "Exhausted", "Happy 2", "Confident 3", "Active") else 1
            mean = 2.0 + 0.5 * weights @ np.asarray(pad) + rng.normal(size=NUM_FEATURES) * 0.05
            features = mean + rng.normal(size=(rows_per_clip, NUM_FEATURES)) * 0.05
            clips.append(clip_rows(f"dataset-{sub}_walk_{name.lower().replace(' ', '')}_{clip:03d}", sub, name,
                                   pad, features))
    return dataset_table(clips)


def write_synthetic_dataset(path: Path, **kwargs) -> Path:
    return write_dataset(synthetic_table(**kwargs), path)


TINY_CONFIG = gf.GeneratorTrainingConfig(num_draws=2, num_folds=2, relabel_folds=2, num_boost_rounds=30,
                                         architectures=((12,), (8,)), max_epochs=40, patience=10,
                                         batch_size=64, learning_rate=3e-3, decoder_refit=True)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("generators")
    data = write_synthetic_dataset(folder / "lma_dataset.csv.gz")
    classifier_config = cf.ClassifierTrainingConfig(num_draws=1, num_folds=2, experiments="none",
                                                    num_boost_rounds=30, nthread=1)
    ct.train_classifier(data, folder / "classifier", classifier_config, log=lambda message: None)
    result = gt.train_generators(folder / "classifier", folder / "generators", TINY_CONFIG,
                                 data_path=data, log=lambda message: None, command="test")
    assert not (folder / "docs").exists()      # training writes the models only; the report is apart
    generators_report.write_generators_report(result, folder / "docs")
    return folder, result


def test_training_writes_both_models_report_and_figures(trained):
    folder, result = trained
    report = result.report
    direct = json.loads((folder / "generators" / "direct" / "manifest.json").read_text())
    ae = json.loads((folder / "generators" / "ae" / "manifest.json").read_text())
    assert direct["kind"] == "pad_to_lma_direct" and ae["kind"] == "pad_to_lma_autoencoder"
    assert direct["feature_names"] == ae["feature_names"] == list(FEATURE_NAMES)
    assert set(direct["files"]) == {gen.direct_model_file(i, n) for i, n in enumerate(FEATURE_NAMES)} | {"scaler.json"}
    assert set(ae["files"]) == {"latent_1.ubj", "latent_2.ubj", "latent_3.ubj", "latent_4.ubj", "latent_5.ubj",
                                "decoder.keras", "encoder.keras", "decoder.npz", "scaler.json"}
    assert direct["data"]["licence"] == "CC BY-NC 4.0" and direct["data"]["relabelled_by"]["files"]
    # The generators' held-out clips are the classifier's.
    classifier_manifest = json.loads((folder / "classifier" / "manifest.json").read_text())
    assert direct["extra"]["test_clips"] == sorted(classifier_manifest["extra"]["test_clips"])
    for name in generators_report.FIGURE_FILES.values():
        assert (folder / "docs" / "figures" / name).stat().st_size > 1000
    assert json.loads((folder / "docs" / generators_report.REPORT_FILE).read_text())["command"] == "test"
    results = (folder / "docs" / generators_report.RESULTS_FILE).read_text()
    assert "| AutoEncoder |" in results and "| Direct |" in results and "(chosen)" in results
    candidates = report["methods"]["ae"]["metrics"]["architecture"]["candidates"]
    chosen = report["methods"]["ae"]["metrics"]["architecture"]["chosen"]
    assert chosen == min(candidates, key=lambda c: c["val_loss"])["name"]
    assert {c["name"] for c in candidates} == {"25-12-5-12-25", "25-8-5-8-25"}


def test_training_result_holds_the_round_trips_the_report_scores(trained):
    """The result is frozen; its round trips (what the figures plot) are the ones the report's MAEs score."""
    _, result = trained
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.plan.data = None
    requested = result.plan.data.relabelled[result.plan.data.is_test]
    for method in ("direct", "ae"):
        scored = result.report["methods"][method]["metrics"]["round_trip_heldout"]
        mae = np.abs(result.recovered[method] - requested).mean(axis=0)
        np.testing.assert_allclose(mae, [scored[f"mae_{name}"] for name in clf.PAD_NAMES])


def test_generators_learned_something(trained):
    """The round trip beats a generator that ignores the PAD, by a wide margin, for both methods."""
    report = trained[1].report
    baseline = report["baselines"]["constant_median_round_trip_heldout"]
    for method in ("direct", "ae"):
        round_trip = report["methods"][method]["metrics"]["round_trip_heldout"]
        for name in clf.PAD_NAMES:
            assert round_trip[f"mae_{name}"] < 0.5 * baseline[f"mae_{name}"], (method, name)
    assert report["methods"]["ae"]["metrics"]["reconstruction"]["mae"] < 0.5


def test_with_decoder_refit_the_saved_decoder_is_the_refit_one(trained):
    """With ``decoder_refit`` the decoder saved (and generating) is the refit copy, not the
    autoencoder's own, and its refit validated better than where it started."""
    folder, result = trained
    refit = result.report["methods"]["ae"]["metrics"]["decoder_refit"]
    assert refit["kept"] and refit["val_loss"] < refit["val_loss_before"]
    assert 1 <= refit["best_epoch"] <= refit["epochs_run"] <= TINY_CONFIG.max_epochs
    keras = pytest.importorskip("keras")
    saved = keras.saving.load_model(folder / "generators" / "ae" / gen.DECODER_KERAS_FILE, safe_mode=True)
    encoder = keras.saving.load_model(folder / "generators" / "ae" / gen.ENCODER_KERAS_FILE, safe_mode=True)
    generator = gen.load_generator("ae", folder / "generators")
    latent = generator.predict_boosters(np.array([emotions.EMOTIONS["Sad"]]))
    np.testing.assert_allclose(generator.decoder(latent), np.asarray(saved(latent)), atol=1e-5)
    assert encoder.output_shape == (None, 5)


def _linear_decoder(keras, size: int):
    """A one-layer linear decoder that starts as the identity."""
    inputs = keras.Input(shape=(size,))
    layer = keras.layers.Dense(size, kernel_initializer="identity", bias_initializer="zeros")
    return keras.Model(inputs, layer(inputs))


def test_refit_decoder_learns_to_undo_a_known_offset_of_the_codes():
    """Codes that come back from the regressors one unit too high: a linear decoder that starts
    as the identity learns a bias of -1 and keeps its kernel; the decoder given is unchanged."""
    keras = pytest.importorskip("keras")
    config = gf.GeneratorTrainingConfig(max_epochs=400, patience=20, batch_size=32, learning_rate=1e-2,
                                        ae_loss="mse")
    rng = np.random.default_rng(0)
    features = rng.normal(size=(400, 3)).astype(np.float32)
    decoder = _linear_decoder(keras, 3)
    validation = np.arange(400) % 5 == 0
    result = gf.refit_decoder(decoder, features + 1.0, features, validation, config, seed=0)
    kernel, bias = result["decoder"].get_weights()
    np.testing.assert_allclose(bias, -1.0, atol=0.05)
    np.testing.assert_allclose(kernel, np.eye(3), atol=0.05)
    assert result["kept"] and result["val_loss_before"] == pytest.approx(1.0, abs=0.05)
    assert result["val_loss"] < 0.01
    np.testing.assert_array_equal(decoder.get_weights()[1], np.zeros(3))


def test_refit_decoder_that_validates_no_better_is_undone():
    """Codes equal to the features the identity decoder already returns: nothing to learn, so
    the copy keeps the decoder's weights."""
    keras = pytest.importorskip("keras")
    config = gf.GeneratorTrainingConfig(max_epochs=5, patience=2, batch_size=32, learning_rate=1e-2)
    features = np.random.default_rng(1).normal(size=(100, 2)).astype(np.float32)
    result = gf.refit_decoder(_linear_decoder(keras, 2), features, features, np.arange(100) % 4 == 0,
                              config, seed=0)
    assert not result["kept"] and result["val_loss"] == result["val_loss_before"] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_array_equal(result["decoder"].get_weights()[0], np.eye(2))


def test_generate_interface_for_both_methods(trained):
    folder, _ = trained
    pads = np.array([[0.1, 0.6, 0.4], [-0.6, -0.4, -0.3], [1.0, -1.0, 0.0]])
    for method in gen.METHODS:
        generator = gen.load_generator(method, folder / "generators")
        many = generator.generate(pads)
        assert many.shape == (3, NUM_FEATURES) and np.all(many >= 0) and np.all(np.isfinite(many))
        one = generator.generate(pads[1])
        assert one.shape == (NUM_FEATURES,)
        np.testing.assert_allclose(one, many[1], rtol=1e-6)
        np.testing.assert_array_equal(gen.generate(pads[1], method, folder / "generators"), one)
        # A generator folder can be named directly.
        np.testing.assert_array_equal(gen.load_generator(method, folder / "generators" / method).generate(pads[1]), one)
        with pytest.raises(InputError, match="outside"):
            generator.generate((0.0, 0.0, 1.5))


def test_numpy_decoder_equals_the_keras_model(trained):
    folder, _ = trained
    pads = np.array(list(emotions.EMOTIONS.values()))
    from_npz = gen.load_generator("ae", folder / "generators", decoder_source="npz")
    from_keras = gen.load_generator("ae", folder / "generators", decoder_source="keras")
    np.testing.assert_allclose(from_keras.generate(pads), from_npz.generate(pads), rtol=1e-6, atol=1e-7)
    model = gen.artifacts.load_artifact(folder / "generators" / "ae", kind="pad_to_lma_autoencoder").load_keras(
        gen.DECODER_KERAS_FILE)
    latent = from_npz.predict_boosters(pads)
    np.testing.assert_allclose(from_npz.decoder(latent), np.asarray(model(latent)), rtol=1e-5, atol=1e-6)


def test_out_of_fold_relabelling_never_uses_a_model_that_saw_the_clip():
    """Clips whose features say nothing about their (random) label: a classifier that saw a
    clip memorises it, one that did not cannot guess it.  Out-of-fold PADs must look like the latter."""
    import pandas as pd

    table = synthetic_table(clips_per_emotion=4, rows_per_clip=8, seed=1)
    rng = np.random.default_rng(2)
    for clip in table["clip_id"].unique():  # a random clip signature, unrelated to its emotion
        rows = table["clip_id"] == clip
        table.loc[rows, list(FEATURE_NAMES)] = rng.normal(size=NUM_FEATURES) * 3 + \
            rng.normal(size=(int(rows.sum()), NUM_FEATURES)) * 0.01
    dataset = lma_dataset.lma_dataset_from_table(pd.DataFrame(table), source="synthetic")
    config = cf.ClassifierTrainingConfig(num_boost_rounds=40, nthread=1)
    seen = cf.fit_pad_regressor(dataset.features, dataset.targets, dataset.emotions, dataset.feature_names,
                                cf.Preparation(), [cf.TABLE_5_3_DEFAULTS] * 3, config)
    seen = clf.PadRegressor(seen.feature_names, seen.scaler, seen.boosters, seen.feature_indices,
                            manifest={"config": {"training": config.to_json(),
                                                 "chosen_preparation": {"balancing": "none", "remove_outliers": False,
                                                                        "feature_subsets": False, "window_frames": 5},
                                                 "hyperparameters": {n: cf.TABLE_5_3_DEFAULTS for n in clf.PAD_NAMES}}})
    clips = np.unique(dataset.clip_ids)
    relabelled = gt.relabel(dataset, seen, clips, dataclasses.replace(TINY_CONFIG, relabel_folds=3),
                            log=lambda message: None)
    in_sample = np.abs(seen.predict(dataset.features) - dataset.targets).mean()
    out_of_fold = np.abs(relabelled - dataset.targets).mean()
    assert in_sample < 0.05 < 0.15 < out_of_fold


# ---------------------------------------------------------------------------
# Corrupted or mismatching model folders
# ---------------------------------------------------------------------------

def _copy(trained, tmp_path, method: str) -> Path:
    folder, _ = trained
    copy = tmp_path / "generators"
    shutil.copytree(folder / "generators", copy)
    return copy


@pytest.mark.parametrize("method, payload", [("direct", "f04_max_stride_length.ubj"), ("ae", "decoder.npz"),
                                             ("ae", "latent_2.ubj"), ("ae", "scaler.json")])
def test_corrupted_model_file_is_refused(trained, tmp_path, method, payload):
    copy = _copy(trained, tmp_path, method)
    path = copy / method / payload
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="sha256"):
        gen.load_generator(method, copy)


def test_corrupted_keras_file_is_refused(trained, tmp_path):
    copy = _copy(trained, tmp_path, "ae")
    path = copy / "ae" / "decoder.keras"
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(InputError, match="decoder.keras"):
        gen.load_generator("ae", copy, decoder_source="keras")


def test_wrong_kind_missing_folder_and_other_features_are_refused(trained, tmp_path):
    folder, _ = trained
    with pytest.raises(InputError, match="expected 'pad_to_lma_direct'"):
        gen.load_generator("direct", folder / "generators" / "ae")
    with pytest.raises(InputError, match="not found"):
        gen.load_generator("ae", tmp_path / "nowhere")
    with pytest.raises(InputError, match="different LMA features"):
        gen.load_generator("direct", folder / "generators", feature_names=FEATURE_NAMES[::-1])
    with pytest.raises(InputError, match="unknown generation method"):
        gen.load_generator("gan", folder / "generators")


def test_training_refuses_a_dataset_the_classifier_was_not_trained_on(trained, tmp_path):
    folder, _ = trained
    other = write_synthetic_dataset(tmp_path / "lma_dataset.csv.gz", seed=7)
    with pytest.raises(InputError, match="sha256 differs"):
        gt.train_generators(folder / "classifier", tmp_path / "out", TINY_CONFIG, data_path=other,
                            log=lambda message: None)
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------
# The CLI
# ---------------------------------------------------------------------------

def _run_cli(monkeypatch, *argv) -> int:
    monkeypatch.setattr(cli, "VERBS", {"classify": "eemc.commands.classify", "generate": "eemc.commands.generate",
                                       "train": "eemc.commands.train"})
    return cli.main(list(map(str, argv)))


def test_generate_cli_json_lines_are_accepted_by_classify(trained, tmp_path, monkeypatch, capsys):
    folder, _ = trained
    pads = [(0.1, 0.6, 0.4), (-0.6, -0.4, -0.3), (0.3, 0.4, 0.6)]
    regressor = clf.load_pad_regressor(folder / "classifier")
    for method in gen.METHODS:
        argv = ["generate", "--method", method, "--json", "--model", folder / "generators"]
        for pad in pads:
            argv += ["--pad", *pad]
        assert _run_cli(monkeypatch, *argv) == 0
        lines = capsys.readouterr().out.strip().splitlines()
        assert len(lines) == len(pads)
        for pad, line in zip(pads, lines):
            record = json.loads(line)
            assert set(record) == {"pad", "method", "lma_features"}
            assert record["pad"] == list(pad) and record["method"] == method
            assert len(record["lma_features"]) == NUM_FEATURES
            # float32 models: a batch of three and a single PAD may differ in the last bits.
            np.testing.assert_allclose(record["lma_features"],
                                       gen.load_generator(method, folder / "generators").generate(pad), rtol=1e-6)
            # Wrapped as a Listing 5.1 record, one feature set per file, classify reads its PAD back.
            listing = tmp_path / f"{method}_{pads.index(pad)}.json"
            listing.write_text(json.dumps({"frame_counter": 0, "label": record["pad"],
                                           "lma_features": record["lma_features"]}))
            assert _run_cli(monkeypatch, "classify", listing, "--json", "--model", folder / "classifier") == 0
            result = json.loads(capsys.readouterr().out)
            assert result["num_feature_sets"] == 1
            # Wiring, not the toy model's accuracy (that depends on the CPU's float path): the
            # verb reads exactly what the library's classifier reads from the same features.
            recovered = [result["pleasure"], result["arousal"], result["dominance"]]
            expected = clf.classify_feature_sets(regressor, np.array([record["lma_features"]])).final
            np.testing.assert_allclose(recovered, expected.pad, rtol=1e-9, atol=1e-12)
        # The lines themselves, saved as JSON lines, are accepted too.
        lines_file = tmp_path / f"{method}.jsonl"
        lines_file.write_text("\n".join(lines) + "\n")
        assert _run_cli(monkeypatch, "classify", lines_file, "--json", "--model", folder / "classifier") == 0
        assert json.loads(capsys.readouterr().out)["num_feature_sets"] == len(pads)


def test_generate_cli_text_output_and_keras_decoder(trained, monkeypatch, capsys):
    folder, _ = trained
    assert _run_cli(monkeypatch, "generate", "--pad", "-0.5", "0.8", "0.9", "--model", folder / "generators",
                    "--decoder", "keras") == 0
    out = capsys.readouterr().out
    assert out.startswith("PAD (-0.500, +0.800, +0.900) via ae:")
    assert "f25 neck_acceleration_magnitude" in out and " m/s^2" in out


@pytest.mark.parametrize("argv, message", [
    (["--pad", "0", "0", "1.01"], "dominance 1.01 is outside [-1, 1]"),
    (["--pad", "0", "0", "0", "--pad", "nan", "0", "0"], "NaN"),
])
def test_generate_cli_bad_pad_exits_2_and_prints_nothing(trained, monkeypatch, capsys, argv, message):
    folder, _ = trained
    assert _run_cli(monkeypatch, "generate", *argv, "--model", folder / "generators", "--json") == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err


def test_generate_cli_missing_model_exits_2(tmp_path, monkeypatch, capsys):
    assert _run_cli(monkeypatch, "generate", "--pad", "0", "0", "0", "--model", tmp_path / "none") == 2
    assert "model folder not found" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# The gait feature set: 49 features, the 24 extras unclipped
# ---------------------------------------------------------------------------

GAIT_NAMES = FEATURE_SETS["gait"]
TRUNK_LEAN = GAIT_NAMES.index("trunk_lean")


def synthetic_gait_table(clips_per_emotion: int = 5, rows_per_clip: int = 8, seed: int = 3):
    """The thesis's 25 as in :func:`synthetic_table` (positive), then the 24 gait extras
    0.5 * (W @ PAD) around 0 (signed), except ``trunk_lean`` = 0.5 * arousal - 0.1 by hand:
    about -0.3 for Sad (arousal -0.4), +0.3 for Angry (arousal 0.8)."""
    rng = np.random.default_rng(seed)
    weights = rng.normal(size=(len(GAIT_NAMES), 3))
    offsets = np.where(np.arange(len(GAIT_NAMES)) < NUM_FEATURES, 2.0, 0.0)
    weights[TRUNK_LEAN], offsets[TRUNK_LEAN] = (0.0, 1.0, 0.0), -0.1
    clips = []
    for name, pad in emotions.EMOTIONS.items():
        for clip in range(clips_per_emotion):
            sub = 2 if name in ("Neutral", "Tired 2", "Exhausted", "Happy 2", "Confident 3", "Active") else 1
            mean = offsets + 0.5 * weights @ np.asarray(pad) + rng.normal(size=len(GAIT_NAMES)) * 0.03
            features = mean + rng.normal(size=(rows_per_clip, len(GAIT_NAMES))) * 0.03
            clips.append(clip_rows(f"dataset-{sub}_walk_{name.lower().replace(' ', '')}_{clip:03d}", sub, name,
                                   pad, features))
    return dataset_table(clips, feature_set="gait")


GAIT_CONFIG = gf.GeneratorTrainingConfig(num_draws=1, num_folds=2, relabel_folds=2, num_boost_rounds=20,
                                         architectures=((12,),), max_epochs=30, patience=10, batch_size=64,
                                         learning_rate=3e-3, ablation=False)


@pytest.fixture(scope="module")
def trained_gait(tmp_path_factory):
    """A gait classifier (mirror step on: it swaps the gait set's l_/r_ columns too) and both
    gait generators, then their report."""
    folder = tmp_path_factory.mktemp("gait_generators")
    data = write_dataset(synthetic_gait_table(), folder / "lma_dataset_gait.csv.gz")
    classifier_config = cf.ClassifierTrainingConfig(num_draws=1, num_folds=2, experiments="none",
                                                    preparation=cf.Preparation(mirror=True),
                                                    num_boost_rounds=20, nthread=1)
    ct.train_classifier(data, folder / "classifier", classifier_config, log=lambda message: None,
                        command="test gait classifier")
    result = gt.train_generators(folder / "classifier", folder / "generators", GAIT_CONFIG,
                                 data_path=data, log=lambda message: None, command="test gait")
    generators_report.write_generators_report(result, folder / "docs")
    return folder, result


def test_gait_generators_are_written_with_the_datasets_49_features(trained_gait):
    folder, result = trained_gait
    classifier_manifest = json.loads((folder / "classifier" / "manifest.json").read_text())
    assert classifier_manifest["feature_names"] == list(GAIT_NAMES)
    assert classifier_manifest["extra"]["command"] == "test gait classifier"
    for method in gen.METHODS:
        manifest = json.loads((folder / "generators" / method / "manifest.json").read_text())
        assert manifest["feature_names"] == list(GAIT_NAMES)
        assert manifest["extra"]["lma_config"]["feature_set"] == "gait"
        assert manifest["extra"]["command"] == "test gait"
        assert manifest["labels"]["units"]["trunk_lean"] == "L" and manifest["labels"]["units"]["cadence"] == "1/s"
        assert manifest["labels"]["outputs"].startswith("the 49 LMA features")
    direct = json.loads((folder / "generators" / "direct" / "manifest.json").read_text())
    assert set(direct["files"]) == {gen.direct_model_file(i, n) for i, n in enumerate(GAIT_NAMES)} | {"scaler.json"}
    assert gen.direct_model_file(48, "trunk_sway") == "f49_trunk_sway.ubj"
    architecture = result.report["methods"]["ae"]["metrics"]["architecture"]
    assert architecture["chosen"] == gf.architecture_name((12,), 5, 49) == "49-12-5-12-49"
    assert result.report["dataset"]["feature_names"] == list(GAIT_NAMES)
    assert list(result.report["methods"]["ae"]["metrics"]["reconstruction"]["per_feature"]) == list(GAIT_NAMES)
    results = (folder / "docs" / generators_report.RESULTS_FILE).read_text()
    assert "of 49 LMA features (the 'gait' feature set)" in results
    assert "| f49 trunk_sway |" in results and " L |" in results
    for name in generators_report.FIGURE_FILES.values():
        assert (folder / "docs" / "figures" / name).stat().st_size > 1000


def test_gait_generators_load_generate_49_features_and_leave_the_extras_unclipped(trained_gait):
    folder, result = trained_gait
    sad, angry = emotions.EMOTIONS["Sad"], emotions.EMOTIONS["Angry"]
    for method in gen.METHODS:
        generator = gen.load_generator(method, folder / "generators")   # names from the manifest
        assert generator.feature_names == GAIT_NAMES
        assert generator.magnitudes.tolist() == [True] * NUM_FEATURES + [False] * (len(GAIT_NAMES) - NUM_FEATURES)
        one = generator.generate(np.array(sad))
        assert one.shape == (49,) and np.all(np.isfinite(one))
        many = generator.generate(np.array([sad, angry, (0.0, 0.0, 0.0)]))
        assert many.shape == (3, 49)
        np.testing.assert_allclose(many[0], one, rtol=1e-6, atol=1e-6)   # float32, batched or not
        assert np.all(many[:, :NUM_FEATURES] >= 0)
        # trunk_lean is about 0.5 * arousal - 0.1: leaning back for Sad, forward for Angry.
        assert many[0, TRUNK_LEAN] < 0 < many[1, TRUNK_LEAN], (method, many[:, TRUNK_LEAN])
        np.testing.assert_array_equal(generator.generate(np.array(sad)), one)   # deterministic
        with pytest.raises(InputError, match="different LMA features"):
            gen.load_generator(method, folder / "generators", feature_names=FEATURE_NAMES)
    reloaded = gen.load_generator("ae", folder / "generators", decoder_source="keras")
    np.testing.assert_allclose(reloaded.generate(np.array(sad)),
                               gen.load_generator("ae", folder / "generators").generate(np.array(sad)),
                               rtol=1e-6, atol=1e-7)
    # The gait classifier reads the generated features back: the round trip beats, by a wide
    # margin, a generator that ignores the PAD.
    baseline = result.report["baselines"]["constant_median_round_trip_heldout"]
    for method in gen.METHODS:
        round_trip = result.report["methods"][method]["metrics"]["round_trip_heldout"]
        for name in clf.PAD_NAMES:
            assert round_trip[f"mae_{name}"] < 0.5 * baseline[f"mae_{name}"], (method, name)


def test_destandardise_clips_only_the_thesis_magnitudes():
    """By hand: mean 0, scale 2; standardised -1 is raw -2, clipped to 0 for the 25 only."""
    scaler = clf.Standardizer(mean=np.zeros(len(GAIT_NAMES)), scale=np.full(len(GAIT_NAMES), 2.0))
    generator = gen.Generator("direct", GAIT_NAMES, scaler, boosters=(None,) * len(GAIT_NAMES))
    raw = generator.destandardise(np.array([[-1.0] * len(GAIT_NAMES), [0.5] * len(GAIT_NAMES)]))
    np.testing.assert_array_equal(raw[0], [0.0] * NUM_FEATURES + [-2.0] * (len(GAIT_NAMES) - NUM_FEATURES))
    np.testing.assert_array_equal(raw[1], [1.0] * len(GAIT_NAMES))
    thesis = gen.Generator("direct", FEATURE_NAMES, clf.Standardizer(mean=np.zeros(NUM_FEATURES),
                                                                      scale=np.ones(NUM_FEATURES)),
                           boosters=(None,) * NUM_FEATURES)
    np.testing.assert_array_equal(thesis.destandardise(np.full((1, NUM_FEATURES), -3.0)), 0.0)


def test_gait_manifest_whose_lma_config_names_another_feature_set_is_refused(trained_gait, tmp_path):
    folder, _ = trained_gait
    copy = tmp_path / "direct"
    shutil.copytree(folder / "generators" / "direct", copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["extra"]["lma_config"]["feature_set"] = "thesis"
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError, match="not the 'thesis' feature set"):
        gen.load_generator("direct", copy)


def test_generate_cli_lists_the_gait_features(trained_gait, monkeypatch, capsys):
    folder, _ = trained_gait
    assert _run_cli(monkeypatch, "generate", "--pad", "-0.6", "-0.4", "-0.3", "--model", folder / "generators") == 0
    out = capsys.readouterr().out
    assert "f25 neck_acceleration_magnitude" in out and "f49 trunk_sway" in out
    assert len([line for line in out.splitlines() if line.startswith("  f")]) == 49

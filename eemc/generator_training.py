"""Training and evaluating the PAD -> LMA generators (thesis §5.4), without leakage between clips.

Glossary (as in :mod:`eemc.classifier` and :mod:`eemc.generators`): ``features`` (N, 25)
raw LMA feature sets, ``standardised`` (N, 25) the same through the generators' own
scaler, ``pad`` (N, 3), ``latent`` (N, 5); "row" = one feature set, "clip" = one motion
file; *relabelled PAD* = the classifier's prediction for a row (below).

What happens, in order (:func:`train_generators`):

1. **Data and split.**  The dataset the shipped classifier was trained on (its
   manifest names the file and its sha256; the generators must speak the same
   LMA windows as the runtime classifier) and the classifier's own held-out clips.
   Nothing of a held-out clip is used for fitting, scaling, relabelling models or
   choosing hyper-parameters or architectures.
2. **Relabelling** (thesis §5.4: "we instead built a new dataset using our LMA to
   PAD ... regressors"), so intensity differences within one style are kept: each
   training row gets the PAD predicted by a classifier that never saw its clip --
   K clip-grouped folds, a classifier fit on the other folds with the shipped
   classifier's preparation and hyper-parameters (out-of-fold).  Held-out rows get
   the shipped classifier's prediction, which never saw them either.  The features
   are standardised with a scaler fit on the training rows (saved with each generator).
3. **Direct** (§5.4.1, Fig. 5.6): a random search over Table 5.3's grid with
   clip-grouped K-fold CV for each of the 25 regressors relabelled PAD -> standardised
   feature (each feature keeps its own draw, or one shared draw: the simplest within 2% of
   the lowest CV MAE, see ``simplicity_tolerance``), then the final fit.
4. **AutoEncoder** (§5.4.2, Figs. 5.7-5.8): Keras autoencoders 25 -> hidden -> 5 ->
   mirror -> 25 for each candidate architecture, trained on the training clips minus a
   validation part (clip-grouped) with early stopping; the lowest validation
   reconstruction loss wins.  Then the same random search and fit for 5 regressors
   relabelled PAD -> latent (the chosen encoder's codes of the training rows).
5. **Evaluation on the held-out clips**, as the thesis: per-feature MAE / MSE between
   the features generated from a row's relabelled PAD and the row's real features
   (standardised units, and raw units); the AutoEncoder's reconstruction MAE; and the
   round trip PAD -> features -> classifier -> PAD, from the held-out rows' relabelled
   PADs and from the 14 distinct label PADs of Table 5.1.
6. Model folders (:func:`eemc.generators.save_direct_generator`,
   :func:`eemc.generators.save_autoencoder_generator`), reloaded and checked against
   the in-memory generators; a JSON report, a Markdown results table and figures.

**Why the regressors fit the median (``reg:absoluteerror``).**  Every emotion mixes
contents (walk, run, dash, sidesteps, turns), so the features of one PAD are
multi-modal: the mean of a walk and a run is neither, and the classifier reads it
as another emotion (the mean Neutral feature set is classified with arousal -0.5).
Per-feature conditional medians stay at values real motions have.  The report's
ablation compares the two losses on the same held-out clips.

All randomness comes from ``GeneratorTrainingConfig.seed`` through :func:`_seeds`.
TensorFlow uses ``tf_threads`` threads and runs deterministically (op determinism on).
"""
from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from eemc import artifacts, emotions, reports
from eemc import generators as gen
from eemc.classifier import PAD_NAMES, PadRegressor, Standardizer, load_pad_regressor
from eemc.errors import InputError
from eemc.lma import LMAConfig

DEFAULT_DATA_DIR = Path(__file__).resolve().parent.parent / "data"
"""Where the classifier's training file (named in its manifest) is looked up."""

OBJECTIVES = ("reg:absoluteerror", "reg:squarederror")
SEARCH_MODES = ("per-feature", "shared")

THESIS_ROUND_TRIP_MAE: dict[str, tuple[float, float, float]] = {
    "direct": (0.20, 0.30, 0.18), "ae": (0.19, 0.24, 0.14)}
"""Thesis §5.4.1 / §5.4.2: MAE (P, A, D) of the classifier's PAD of generated features."""
THESIS_RECONSTRUCTION_MAE = 0.17
"""Thesis §5.4.2: the autoencoder's mean absolute reconstruction error on its test set."""
ROUND_TRIP_TARGET = 0.10
"""Issue 5: round-trip MAE of the better method on each coordinate."""

THESIS_ARCHITECTURE: tuple[int, ...] = (20, 15, 10)
"""Figure 5.8: 25-20-15-10-5 and the mirror."""


# ---------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class GeneratorTrainingConfig:
    """Everything that decides a generator training run; saved in each model's manifest."""

    seed: int = 0
    """Seeds every random choice (folds, draws, validation clips, XGBoost, Keras)."""
    methods: tuple[str, ...] = ("ae", "direct")
    """Which generators to train ("ae", "direct")."""
    relabel_folds: int = 5
    """Clip-grouped folds of the out-of-fold relabelling of the training rows."""
    num_folds: int = 5
    """Clip-grouped CV folds of the random searches."""
    num_draws: int = 20
    """Random-search draws from Table 5.3's grid (the first is XGBoost's defaults)."""
    search: str = "per-feature"
    """"per-feature": each regressor keeps its own draw; "shared": one draw for all regressors
    of the method, chosen on the CV MAE averaged over them."""
    simplicity_tolerance: float = 0.02
    """Among the draws whose CV MAE is within this fraction of the best, take the simplest
    (shallowest trees, then the largest ``min_child_weight``, then the lowest CV MAE).  The
    draws differ by a few per cent at most, but depth-15 trees on 3 inputs make a 25-model
    Direct generator of 11 MB instead of 3; 0 takes the plain best."""
    objective: str = "reg:absoluteerror"
    """XGBoost loss of the generator regressors (see the module docstring for why the median)."""
    num_boost_rounds: int = 100
    """Trees per regressor."""
    max_bin: int = 256
    nthread: int = 1
    """XGBoost threads per fit (one: on a busy 2-core machine more threads wait on each other)."""
    architectures: tuple[tuple[int, ...], ...] = ((20, 15, 10), (32, 16), (64, 32), (64, 32, 16))
    """Encoder hidden sizes to compare (the decoder mirrors them); the first is Figure 5.8's."""
    latent_dim: int = 5
    """Latent features (thesis: 5)."""
    activation: str = "elu"
    """Hidden-layer activation (latent and output layers are linear)."""
    ae_loss: str = "mae"
    """Reconstruction loss, "mae" or "mse" (the thesis reports the MAE)."""
    max_epochs: int = 1024
    """Epoch limit (thesis: 1024 epochs); early stopping usually ends sooner."""
    patience: int = 50
    """Epochs without a better validation loss before stopping (best weights are kept)."""
    batch_size: int = 256
    learning_rate: float = 1e-3
    """Adam's learning rate."""
    validation_fraction: float = 0.15
    """Fraction of the training clips that validate the autoencoders (clip-grouped)."""
    tf_threads: int = 1
    """TensorFlow intra- and inter-op threads."""
    ablation: bool = True
    """Also fit both methods with the other loss (default hyper-parameters) and report
    their held-out round trip."""

    def __post_init__(self) -> None:
        if not self.methods or any(method not in gen.METHODS for method in self.methods):
            raise ValueError(f"methods must be a non-empty subset of {gen.METHODS}")
        if self.relabel_folds < 2 or self.num_folds < 2:
            raise ValueError("cross-validation needs at least 2 folds")
        if self.num_draws < 1:
            raise ValueError("num_draws must be at least 1")
        if not 0.0 <= self.simplicity_tolerance < 1.0:
            raise ValueError("simplicity_tolerance must be in [0, 1)")
        if self.search not in SEARCH_MODES:
            raise ValueError(f"search must be one of {SEARCH_MODES}")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}")
        if not self.architectures or any(not arch or min(arch) < 1 for arch in self.architectures):
            raise ValueError("architectures must be non-empty tuples of positive layer sizes")
        if self.activation not in gen.ACTIVATIONS or self.activation == "linear":
            raise ValueError(f"activation must be one of {[a for a in gen.ACTIVATIONS if a != 'linear']}")
        if self.ae_loss not in ("mae", "mse"):
            raise ValueError("ae_loss must be 'mae' or 'mse'")
        if self.latent_dim < 1 or self.max_epochs < 1 or self.patience < 1 or self.batch_size < 1:
            raise ValueError("latent_dim, max_epochs, patience and batch_size must be positive")
        if not 0.0 < self.validation_fraction < 1.0:
            raise ValueError("validation_fraction must be in (0, 1)")
        object.__setattr__(self, "methods", tuple(self.methods))
        object.__setattr__(self, "architectures", tuple(tuple(int(n) for n in arch)
                                                        for arch in self.architectures))

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def _seeds(seed: int) -> dict[str, int]:
    """The one place every seed comes from (STYLE.md §6)."""
    sequence = np.random.SeedSequence([seed, 5])
    names = ("relabel_folds", "search_folds", "draws", "validation", "xgboost", "keras", "figures")
    return {name: int(child.generate_state(1)[0] % (2**31 - 1))
            for name, child in zip(names, sequence.spawn(len(names)))}


def architecture_name(hidden: Sequence[int], latent_dim: int, num_features: int = 25) -> str:
    """E.g. (20, 15, 10), 5 -> "25-20-15-10-5-10-15-20-25"."""
    sizes = [num_features, *hidden, latent_dim, *reversed(hidden), num_features]
    return "-".join(str(size) for size in sizes)


# ---------------------------------------------------------------------------
# Data, split and relabelling
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class TrainingData:
    """The rows the generators are trained and evaluated on."""

    dataset: object
    """:class:`eemc.classifier_training.LmaDataset`, every labelled row."""
    is_test: np.ndarray
    """(N,) bool, rows of the classifier's held-out clips."""
    relabelled: np.ndarray
    """(N, 3) the PAD each row is trained / evaluated with (out-of-fold, see the module docstring)."""
    scaler: Standardizer
    """Fit on the training rows; the generators' own."""
    standardised: np.ndarray
    """(N, 25)."""


def classifier_config_of(regressor: PadRegressor):
    """The classifier's training config, preparation and hyper-parameters, from its manifest."""
    from eemc import classifier_training as ct

    config = regressor.manifest.get("config", {})
    try:
        training = dict(config["training"])
        preparation = ct.Preparation(**config["chosen_preparation"])
        hyperparameters = [dict(config["hyperparameters"][name]) for name in PAD_NAMES]
        known = {f.name for f in dataclasses.fields(ct.ClassifierTrainingConfig)}
        training = {key: value for key, value in training.items() if key in known and key != "preparation"}
        training_config = ct.ClassifierTrainingConfig(**training, preparation=preparation)
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"the classifier's manifest does not describe its training ({exc}); retrain it "
                         "with `python -m eemc train classifier`") from None
    return training_config, preparation, hyperparameters


def classifier_data_path(regressor: PadRegressor, data_path: str | os.PathLike | None) -> Path:
    """The dataset file the classifier was trained on, checked by sha256."""
    data = regressor.manifest.get("data", {})
    expected = data.get("sha256")
    if data_path is None:
        name = data.get("training_file")
        if not name:
            raise InputError("the classifier's manifest names no training file; pass --data")
        data_path = DEFAULT_DATA_DIR / name
    data_path = Path(data_path)
    if not data_path.is_file():
        raise InputError("dataset not found", data_path)
    if expected and artifacts.sha256_of_file(data_path) != expected:
        raise InputError(f"is not the file the classifier was trained on ({data.get('training_file')}, "
                         "sha256 differs); the generators must use the classifier's data and split",
                         data_path)
    return data_path


def relabel(dataset, regressor: PadRegressor, train_clips: np.ndarray, config: GeneratorTrainingConfig,
            log: Callable[[str], None] = print) -> np.ndarray:
    """Out-of-fold PAD (N, 3) for every row: training rows by K-fold classifiers, the others by ``regressor``."""
    from eemc import classifier_training as ct

    training_config, preparation, hyperparameters = classifier_config_of(regressor)
    training_config = dataclasses.replace(training_config, nthread=config.nthread)
    relabelled = regressor.predict(dataset.features)
    train_rows = dataset.rows_of_clips(train_clips)
    train = dataset.subset(train_rows)
    clips, strata = train.clip_table()
    folds = ct.clip_folds(clips, strata, config.relabel_folds, _seeds(config.seed)["relabel_folds"])
    for fold, (fit_rows, predict_rows) in enumerate(ct.fold_rows(train, folds)):
        fold_regressor = ct.fit_pad_regressor(train.features[fit_rows], train.targets[fit_rows],
                                              train.emotions[fit_rows], train.feature_names, preparation,
                                              hyperparameters, training_config)
        relabelled[train_rows[predict_rows]] = fold_regressor.predict(train.features[predict_rows])
        log(f"  relabelling fold {fold + 1}/{config.relabel_folds} done")
    return relabelled


def prepare_training_data(dataset, regressor: PadRegressor, config: GeneratorTrainingConfig,
                          log: Callable[[str], None] = print) -> TrainingData:
    """Split by the classifier's held-out clips, relabel out-of-fold, standardise (training rows)."""
    test_clips = regressor.manifest.get("extra", {}).get("test_clips")
    if not test_clips:
        raise InputError("the classifier's manifest lists no held-out test clips; retrain it")
    clips, _ = dataset.clip_table()
    unknown = sorted(set(test_clips) - set(clips.tolist()))
    if unknown:
        raise InputError(f"the classifier's held-out clip {unknown[0]} is not in the dataset", dataset.source)
    is_test = np.isin(dataset.clip_ids, np.asarray(test_clips, dtype=dataset.clip_ids.dtype))
    train_clips = np.setdiff1d(clips, np.asarray(test_clips, dtype=clips.dtype))
    relabelled = relabel(dataset, regressor, train_clips, config, log=log)
    scaler = Standardizer.fit(dataset.features[~is_test])
    return TrainingData(dataset=dataset, is_test=is_test, relabelled=relabelled, scaler=scaler,
                        standardised=scaler.transform(dataset.features))


# ---------------------------------------------------------------------------
# Regressors PAD -> targets: random search and fit
# ---------------------------------------------------------------------------

def _xgboost_params(hyperparameters: Mapping, config: GeneratorTrainingConfig, seed: int,
                    objective: str | None = None) -> dict:
    params = {"objective": objective or config.objective, "tree_method": "hist", "max_bin": config.max_bin,
              "nthread": config.nthread, "seed": seed, "verbosity": 0}
    params.update(hyperparameters)
    params["max_depth"] = int(params["max_depth"])
    return params


def _matrix(pad: np.ndarray, config: GeneratorTrainingConfig):
    import xgboost

    return xgboost.QuantileDMatrix(np.ascontiguousarray(pad, dtype=np.float32),
                                   label=np.zeros(pad.shape[0], dtype=np.float32),
                                   max_bin=config.max_bin, nthread=config.nthread)


def fit_regressors(pad: np.ndarray, targets: np.ndarray, hyperparameters: Sequence[Mapping],
                   config: GeneratorTrainingConfig, objective: str | None = None) -> list:
    """One booster per target column: PAD (N, 3) -> targets (N, T); ``hyperparameters`` per column."""
    import xgboost

    matrix = _matrix(pad, config)
    boosters = []
    for column, params in enumerate(hyperparameters):
        matrix.set_label(np.ascontiguousarray(targets[:, column], dtype=np.float32))
        boosters.append(xgboost.train(_xgboost_params(params, config, _seeds(config.seed)["xgboost"], objective),
                                      matrix, num_boost_round=config.num_boost_rounds))
    return boosters


def choose_draw(cv_mae: np.ndarray, candidates: Sequence[Mapping], tolerance: float) -> int:
    """The simplest draw whose CV MAE is within ``tolerance`` (a fraction) of the lowest.

    Simpler = shallower trees, then a larger ``min_child_weight`` (fewer leaves); ties go
    to the lower CV MAE.  ``tolerance`` 0 gives the plain argmin.
    """
    cv_mae = np.asarray(cv_mae, dtype=float)
    best = float(cv_mae.min())
    eligible = [number for number in range(cv_mae.size) if cv_mae[number] <= best * (1.0 + tolerance)]
    return min(eligible, key=lambda number: (candidates[number]["max_depth"], -candidates[number]["min_child_weight"],
                                             cv_mae[number], number))


def search_regressors(pad: np.ndarray, targets: np.ndarray, clip_ids: np.ndarray, strata: np.ndarray,
                      config: GeneratorTrainingConfig, target_names: Sequence[str],
                      log: Callable[[str], None] = print) -> dict:
    """Random search with clip-grouped K-fold CV for each target column of PAD -> targets.

    Every draw is fit for every target on every fold (the cost is the same whether the
    choice is per target or shared).  Returns ``{"draws": [...], "cv_mae": (draws, T)
    list, "best": {target: {"draw", "hyperparameters", "cv_mae"}}, "seconds"}``.
    """
    import xgboost

    from eemc import classifier_training as ct

    start = time.perf_counter()
    seeds = _seeds(config.seed)
    candidates = ct.draw_hyperparameters(config.num_draws, seeds["draws"])
    clips, first = np.unique(clip_ids, return_index=True)
    folds = ct.clip_folds(clips, strata[first], config.num_folds, seeds["search_folds"])
    fold_of_row = np.array([folds[str(clip)] for clip in clip_ids])
    errors = np.zeros((len(candidates), targets.shape[1]))
    for fold in range(config.num_folds):
        fit_rows, validation_rows = np.flatnonzero(fold_of_row != fold), np.flatnonzero(fold_of_row == fold)
        matrix = _matrix(pad[fit_rows], config)
        validation_pad = np.ascontiguousarray(pad[validation_rows], dtype=np.float32)
        for column in range(targets.shape[1]):
            matrix.set_label(np.ascontiguousarray(targets[fit_rows, column], dtype=np.float32))
            truth = targets[validation_rows, column]
            for number, params in enumerate(candidates):
                booster = xgboost.train(_xgboost_params(params, config, seeds["xgboost"]), matrix,
                                        num_boost_round=config.num_boost_rounds)
                errors[number, column] += np.mean(np.abs(booster.inplace_predict(validation_pad) - truth))
        log(f"    search fold {fold + 1}/{config.num_folds} done ({time.perf_counter() - start:.0f} s)")
    errors /= config.num_folds
    if config.search == "shared":
        chosen = [choose_draw(errors.mean(axis=1), candidates, config.simplicity_tolerance)] * targets.shape[1]
    else:
        chosen = [choose_draw(errors[:, column], candidates, config.simplicity_tolerance)
                  for column in range(targets.shape[1])]
    best = {name: {"draw": draw, "hyperparameters": dict(candidates[draw]), "cv_mae": float(errors[draw, column]),
                   "lowest_cv_mae": float(errors[:, column].min())}
            for column, (name, draw) in enumerate(zip(target_names, chosen))}
    return {"draws": [dict(params) for params in candidates], "cv_mae": errors.tolist(), "best": best,
            "search": config.search, "simplicity_tolerance": config.simplicity_tolerance, "num_fits": len(candidates) * targets.shape[1] * config.num_folds,
            "seconds": round(time.perf_counter() - start, 1)}


# ---------------------------------------------------------------------------
# The autoencoder (Keras)
# ---------------------------------------------------------------------------

def _keras(config: GeneratorTrainingConfig):
    gen.configure_tensorflow(config.tf_threads)
    import keras
    import tensorflow as tf

    try:
        tf.config.experimental.enable_op_determinism()
    except (AttributeError, RuntimeError):
        pass
    return keras


def validation_split(clips: np.ndarray, strata: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """Validation clips: ``round(fraction * n)`` random clips of each stratum of n clips (at least one in all)."""
    rng = np.random.default_rng(seed)
    chosen = []
    for stratum in np.unique(strata):
        members = np.sort(clips[strata == stratum])
        count = int(round(fraction * members.size))
        chosen += rng.choice(members, size=min(count, members.size - 1), replace=False).tolist() if count else []
    if not chosen:
        chosen = [rng.choice(np.sort(clips))]
    return np.sort(np.asarray(chosen, dtype=clips.dtype))


def build_autoencoder(hidden: Sequence[int], latent_dim: int, num_features: int, activation: str, seed: int):
    """(encoder, decoder, autoencoder): Dense layers only (loadable with ``safe_mode=True``)."""
    import keras

    def dense(units, name, act, offset):
        return keras.layers.Dense(units, activation=act, name=name,
                                  kernel_initializer=keras.initializers.GlorotUniform(seed=seed + offset))

    features = keras.Input(shape=(num_features,), name="lma_features")
    layer = features
    for i, units in enumerate(hidden):
        layer = dense(units, f"encoder_{i + 1}", activation, i)(layer)
    latent = dense(latent_dim, "latent", "linear", len(hidden))(layer)
    encoder = keras.Model(features, latent, name="encoder")
    latent_input = keras.Input(shape=(latent_dim,), name="latent_features")
    layer = latent_input
    for i, units in enumerate(reversed(hidden)):
        layer = dense(units, f"decoder_{i + 1}", activation, 100 + i)(layer)
    output = dense(num_features, "reconstruction", "linear", 100 + len(hidden))(layer)
    decoder = keras.Model(latent_input, output, name="decoder")
    autoencoder = keras.Model(features, decoder(encoder(features)), name="autoencoder")
    return encoder, decoder, autoencoder


def train_autoencoder(hidden: Sequence[int], fit: np.ndarray, validation: np.ndarray,
                      config: GeneratorTrainingConfig, seed: int) -> dict:
    """Train one architecture on standardised rows; the weights of its best validation epoch are kept."""
    keras = _keras(config)
    keras.utils.set_random_seed(seed)
    encoder, decoder, autoencoder = build_autoencoder(hidden, config.latent_dim, fit.shape[1],
                                                      config.activation, seed)
    autoencoder.compile(optimizer=keras.optimizers.Adam(config.learning_rate), loss=config.ae_loss,
                        metrics=["mae", "mse"])
    start = time.perf_counter()
    stop = keras.callbacks.EarlyStopping(monitor="val_loss", patience=config.patience, restore_best_weights=True)
    history = autoencoder.fit(fit.astype(np.float32), fit.astype(np.float32), epochs=config.max_epochs,
                              batch_size=config.batch_size, shuffle=True, verbose=0, callbacks=[stop],
                              validation_data=(validation.astype(np.float32), validation.astype(np.float32)))
    losses = history.history
    best_epoch = int(np.argmin(losses["val_loss"]))
    return {"hidden": list(hidden), "name": architecture_name(hidden, config.latent_dim, fit.shape[1]),
            "encoder": encoder, "decoder": decoder,
            "num_parameters": int(autoencoder.count_params()),
            "epochs_run": len(losses["loss"]), "best_epoch": best_epoch + 1,
            "val_loss": float(losses["val_loss"][best_epoch]), "val_mae": float(losses["val_mae"][best_epoch]),
            "val_mse": float(losses["val_mse"][best_epoch]), "train_loss": float(losses["loss"][best_epoch]),
            "curve": {"loss": [float(v) for v in losses["loss"]], "val_loss": [float(v) for v in losses["val_loss"]]},
            "seconds": round(time.perf_counter() - start, 1)}


def encode(encoder, standardised: np.ndarray) -> np.ndarray:
    """Latent features (N, latent_dim) of standardised rows (N, 25)."""
    return np.asarray(encoder(standardised.astype(np.float32), training=False), dtype=np.float32)


# ---------------------------------------------------------------------------
# Evaluation
# ---------------------------------------------------------------------------

def _pad_errors(recovered: np.ndarray, requested: np.ndarray) -> dict:
    errors = recovered - requested
    result = {"num": int(requested.shape[0])}
    for column, name in enumerate(PAD_NAMES):
        result[f"mae_{name}"] = float(np.mean(np.abs(errors[:, column])))
        result[f"mse_{name}"] = float(np.mean(errors[:, column] ** 2))
    result["mae_mean"] = float(np.mean(np.abs(errors)))
    return result


def label_pads() -> tuple[list[str], np.ndarray]:
    """The distinct label PADs of Table 5.1: (emotion names, PAD (E, 3)).

    Table 5.1 has 14 emotions and no two share a PAD, so all 14 are distinct.
    """
    names, pads = [], []
    for name, pad in emotions.EMOTIONS.items():
        if not any(np.allclose(pad, other) for other in pads):
            names.append(name)
            pads.append(pad)
    return names, np.array(pads, dtype=float)


def evaluate_generator(generator: gen.Generator, classifier: PadRegressor, data: TrainingData) -> dict:
    """Held-out per-feature errors, round trips (held-out rows and label PADs)."""
    from eemc import classifier_training as ct

    test = data.is_test
    requested = data.relabelled[test]
    start = time.perf_counter()
    standardised = generator.generate_standardised(requested)
    seconds = time.perf_counter() - start
    raw = generator.destandardise(standardised)
    truth_standardised, truth_raw = data.standardised[test], data.dataset.features[test]
    per_feature = {}
    for column, name in enumerate(generator.feature_names):
        error = standardised[:, column] - truth_standardised[:, column]
        per_feature[name] = {"mae": float(np.mean(np.abs(error))), "mse": float(np.mean(error ** 2)),
                             "mae_raw": float(np.mean(np.abs(raw[:, column] - truth_raw[:, column])))}
    recovered = classifier.predict(raw)
    names, pads = label_pads()
    label_recovered = classifier.predict(generator.generate(pads))
    is_preset = np.isin(names, list(emotions.PRESET_NAMES))
    label_rows = [{"emotion": name, "pad": pad.tolist(), "recovered": rec.tolist(),
                   "abs_error": np.abs(rec - pad).tolist(),
                   "nearest_preset": str(ct.nearest_presets(rec)[0])}
                  for name, pad, rec in zip(names, pads, label_recovered)]
    return {
        "features": {"per_feature": per_feature,
                     "mae_mean": float(np.mean([v["mae"] for v in per_feature.values()])),
                     "mse_mean": float(np.mean([v["mse"] for v in per_feature.values()])),
                     "num_rows": int(test.sum())},
        "round_trip_heldout": _pad_errors(recovered, requested),
        "round_trip_heldout_vs_label": _pad_errors(recovered, data.dataset.targets[test]),
        "round_trip_labels": {**_pad_errors(label_recovered, pads), "emotions": label_rows,
                              "nearest_preset_accuracy": float(np.mean(
                                  ct.nearest_presets(label_recovered) == ct.nearest_presets(pads)))},
        "round_trip_presets": _pad_errors(label_recovered[is_preset], pads[is_preset]),
        "batch_generation_ms_per_row": 1000 * seconds / max(1, int(test.sum())),
        "_recovered": recovered,
    }


def baseline_metrics(classifier: PadRegressor, data: TrainingData) -> dict:
    """Context: the classifier on the real held-out features, and a generator that always
    returns the training rows' per-feature median whatever the PAD."""
    test = data.is_test
    median = np.median(data.dataset.features[~test], axis=0)
    constant = classifier.predict(np.repeat(median[None, :], int(test.sum()), axis=0))
    _, pads = label_pads()
    return {
        "classifier_on_real_heldout_vs_label": _pad_errors(data.relabelled[test], data.dataset.targets[test]),
        "relabelled_training_rows_vs_label": _pad_errors(data.relabelled[~test], data.dataset.targets[~test]),
        "constant_median_round_trip_heldout": _pad_errors(constant, data.relabelled[test]),
        "constant_median_round_trip_labels": _pad_errors(classifier.predict(np.repeat(median[None, :], len(pads), 0)),
                                                          pads),
    }


# ---------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------

def plot_feature_errors(report: Mapping, path: str | os.PathLike) -> None:
    """Per-feature held-out MAE (standardised units) of each method, and the AE reconstruction."""
    plt = reports.pyplot()
    from eemc.lma import FEATURE_NAMES

    methods = [m for m in ("direct", "ae") if m in report["methods"]]
    series = [(f"{gen.METHOD_NAMES[m]}: generated from PAD", [report["methods"][m]["metrics"]["features"]
                                                               ["per_feature"][n]["mae"] for n in FEATURE_NAMES])
              for m in methods]
    if "ae" in report["methods"]:
        recon = report["methods"]["ae"]["metrics"]["reconstruction"]["per_feature"]
        series.append(("AutoEncoder: reconstruction of the real features", [recon[n] for n in FEATURE_NAMES]))
    figure, axis = plt.subplots(figsize=(12, 5.5), constrained_layout=True)
    width = 0.8 / max(1, len(series))
    positions = np.arange(len(FEATURE_NAMES))
    for i, (label, values) in enumerate(series):
        axis.bar(positions + (i - (len(series) - 1) / 2) * width, values, width, label=label)
    axis.set_xticks(positions, [f"f{i + 1} {name}" for i, name in enumerate(FEATURE_NAMES)], rotation=70,
                    ha="right", fontsize=8)
    axis.set_ylabel("MAE on held-out clips (standardised units)")
    axis.set_title("PAD -> LMA: per-feature error on the held-out clips")
    axis.legend()
    axis.grid(axis="y", alpha=0.3)
    reports.save_figure(figure, path)


def plot_round_trip(report: Mapping, recovered: Mapping[str, np.ndarray], requested: np.ndarray,
                    path: str | os.PathLike, seed: int, num_points: int = 1500) -> None:
    """Requested vs recovered PAD (classifier of the generated features), per method and coordinate."""
    plt = reports.pyplot()
    methods = [m for m in ("direct", "ae") if m in recovered]
    rows = np.random.default_rng(seed).permutation(requested.shape[0])[:num_points]
    figure, axes = plt.subplots(len(methods), 3, figsize=(12, 4 * len(methods)), squeeze=False,
                                constrained_layout=True)
    for row, method in enumerate(methods):
        metrics = report["methods"][method]["metrics"]
        labels = metrics["round_trip_labels"]["emotions"]
        for column, name in enumerate(PAD_NAMES):
            axis = axes[row, column]
            axis.scatter(requested[rows, column], recovered[method][rows, column], s=4, alpha=0.35,
                         label="held-out rows (relabelled PAD)")
            axis.scatter([e["pad"][column] for e in labels], [e["recovered"][column] for e in labels], s=40,
                         marker="x", color="black", label="Table 5.1 label PADs")
            axis.plot([-1, 1], [-1, 1], color="grey", lw=1)
            axis.set_xlim(-1, 1)
            axis.set_ylim(-1, 1)
            axis.set_aspect("equal")
            axis.grid(alpha=0.3)
            mae = metrics["round_trip_heldout"][f"mae_{name}"]
            axis.set_title(f"{gen.METHOD_NAMES[method]}, {name}\nMAE held-out rows {mae:.3f}, "
                           f"label PADs {metrics['round_trip_labels'][f'mae_{name}']:.3f}", fontsize=10)
            axis.set_xlabel(f"requested {name}")
            axis.set_ylabel(f"classifier's {name} of the generated features")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    reports.save_figure(figure, path, dpi=100)


def plot_autoencoder_curves(candidates: Sequence[Mapping], path: str | os.PathLike) -> None:
    """Validation loss per epoch of every candidate architecture."""
    plt = reports.pyplot()
    figure, axis = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for candidate in candidates:
        axis.plot(np.arange(1, len(candidate["curve"]["val_loss"]) + 1), candidate["curve"]["val_loss"],
                  label=f"{candidate['name']} (best {candidate['val_loss']:.4f})")
    axis.set_xlabel("epoch")
    axis.set_ylabel("validation reconstruction loss")
    axis.set_yscale("log")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    axis.set_title("Autoencoder candidates (validation clips, standardised features)")
    reports.save_figure(figure, path)


# ---------------------------------------------------------------------------
# The whole run
# ---------------------------------------------------------------------------

FIGURE_FILES = {
    "feature_errors": "generators_feature_mae.png",
    "round_trip": "generators_round_trip.png",
    "autoencoder_curves": "generators_ae_validation.png",
}
REPORT_FILE = "generators_report.json"
RESULTS_FILE = "generators_results.md"


def _data_block(data_path: Path, regressor: PadRegressor, data: TrainingData) -> dict:
    classifier_manifest = regressor.manifest
    return {**artifacts.BANDAI_NAMCO_DATA_SOURCE, "training_file": data_path.name,
            "sha256": artifacts.sha256_of_file(data_path),
            "training_clips": int(np.unique(data.dataset.clip_ids[~data.is_test]).size),
            "training_rows": int((~data.is_test).sum()),
            "relabelled_by": {"kind": classifier_manifest.get("kind"),
                              "created_utc": classifier_manifest.get("created_utc"),
                              "files": classifier_manifest.get("files"),
                              "method": "out-of-fold classifier PAD (see eemc.generator_training)"}}


def _strip_private(metrics: Mapping) -> dict:
    return {key: value for key, value in metrics.items() if not key.startswith("_")}


def _check_reloaded(method: str, folder: Path, generator: gen.Generator, log) -> dict:
    """Reload the written folder and compare with the in-memory generator on the label PADs."""
    _, pads = label_pads()
    expected = generator.generate(pads)
    differences = {}
    for source in (("npz", "keras") if method == "ae" else ("npz",)):
        reloaded = gen.load_generator(method, folder, decoder_source=source)
        differences[source] = float(np.max(np.abs(reloaded.generate(pads) - expected)))
        if differences[source] > 1e-5 * max(1.0, float(np.max(np.abs(expected)))):
            raise RuntimeError(f"the reloaded {method} generator ({source}) differs from the trained one "
                               f"by {differences[source]}")
    log(f"  reloaded {folder} and checked it: max difference {differences}")
    return differences


def train_generators(classifier_dir: str | os.PathLike, model_dir: str | os.PathLike,
                     docs_dir: str | os.PathLike | None, config: GeneratorTrainingConfig,
                     data_path: str | os.PathLike | None = None,
                     log: Callable[[str], None] = print, command: str = "") -> dict:
    """Run the whole procedure of the module docstring; returns the report written.

    Args:
        classifier_dir: the trained classifier (relabelling, round trips, held-out clips).
        model_dir: the generators folder; each method goes to ``model_dir/<method>``.
        docs_dir: where the report, results table and figures go; None skips them.
        data_path: the dataset; default the classifier's training file under ``data/``.
        command: the command line that started the run, recorded in the report.
    """
    from eemc import classifier_training as ct
    from eemc.lma import FEATURE_NAMES

    seeds = _seeds(config.seed)
    timings: dict[str, float] = {}
    started = time.perf_counter()
    classifier = load_pad_regressor(classifier_dir)
    data_path = classifier_data_path(classifier, data_path)
    training_config, _, _ = classifier_config_of(classifier)
    dataset = ct.load_lma_dataset(data_path, core_only=training_config.core_only)
    log(f"dataset: {dataset.num_rows} feature sets from {np.unique(dataset.clip_ids).size} clips ({data_path})")

    log(f"relabelling with out-of-fold classifiers ({config.relabel_folds} clip-grouped folds)")
    start = time.perf_counter()
    data = prepare_training_data(dataset, classifier, config, log=log)
    timings["relabel_seconds"] = round(time.perf_counter() - start, 1)
    train = ~data.is_test
    train_pad, train_targets = data.relabelled[train], data.standardised[train]
    train_clip_ids, train_strata = dataset.clip_ids[train], dataset.strata[train]
    log(f"held-out clips: {np.unique(dataset.clip_ids[data.is_test]).size} ({int(data.is_test.sum())} rows)")

    report: dict = {"command": command, "config": config.to_json(), "seeds": seeds, "timings": timings,
                    "dataset": {"source": str(data_path), "num_rows": dataset.num_rows,
                                "num_clips": int(np.unique(dataset.clip_ids).size),
                                "num_train_rows": int(train.sum()), "num_test_rows": int(data.is_test.sum()),
                                "num_test_clips": int(np.unique(dataset.clip_ids[data.is_test]).size),
                                "window_frames": dataset.window_frames},
                    "classifier": {"folder": str(classifier_dir), "created_utc": classifier.manifest.get("created_utc"),
                                   "test_clips_metrics": classifier.manifest.get("metrics", {})
                                   .get("clip_split", {}).get("test_clips")},
                    "baselines": baseline_metrics(classifier, data), "methods": {}}
    data_block = _data_block(data_path, classifier, data)
    base_extra = {"test_clips": sorted(np.unique(dataset.clip_ids[data.is_test]).tolist()),
                  "lma_config": LMAConfig.from_manifest(classifier.manifest, "the classifier").to_dict(),
                  "window_frames": dataset.window_frames}
    recovered: dict[str, np.ndarray] = {}
    model_dir = Path(model_dir)

    if "direct" in config.methods:
        log(f"Direct: random search, {config.num_draws} draws x {config.num_folds}-fold clip-grouped CV "
            f"x 25 regressors ({config.search})")
        search = search_regressors(train_pad, train_targets, train_clip_ids, train_strata, config,
                                   FEATURE_NAMES, log=log)
        timings["direct_search_seconds"] = search["seconds"]
        start = time.perf_counter()
        hyperparameters = [search["best"][name]["hyperparameters"] for name in FEATURE_NAMES]
        boosters = fit_regressors(train_pad, train_targets, hyperparameters, config)
        timings["direct_fit_seconds"] = round(time.perf_counter() - start, 1)
        generator = gen.Generator("direct", tuple(FEATURE_NAMES), data.scaler, tuple(boosters))
        metrics = evaluate_generator(generator, classifier, data)
        recovered["direct"] = metrics.pop("_recovered")
        metrics["search_cv_mae_mean"] = float(np.mean([b["cv_mae"] for b in search["best"].values()]))
        if config.ablation:
            other = next(o for o in OBJECTIVES if o != config.objective)
            ablation = gen.Generator("direct", tuple(FEATURE_NAMES), data.scaler, tuple(fit_regressors(
                train_pad, train_targets, [ct.TABLE_5_3_DEFAULTS] * 25, config, objective=other)))
            default = gen.Generator("direct", tuple(FEATURE_NAMES), data.scaler, tuple(fit_regressors(
                train_pad, train_targets, [ct.TABLE_5_3_DEFAULTS] * 25, config)))
            metrics["ablation"] = {name: {key: _strip_private(evaluate_generator(g, classifier, data))[key]
                                          for key in ("round_trip_heldout", "round_trip_labels")}
                                   for name, g in ((f"{other}, defaults", ablation),
                                                   (f"{config.objective}, defaults", default))}
            for entry in metrics["ablation"].values():
                entry["round_trip_labels"].pop("emotions", None)
        manifest = gen.save_direct_generator(
            model_dir / "direct", scaler=data.scaler, boosters=boosters, feature_names=FEATURE_NAMES,
            config={"training": config.to_json(), "hyperparameters": dict(zip(FEATURE_NAMES, hyperparameters))},
            metrics=metrics, data=data_block, extra=base_extra)
        _check_reloaded("direct", model_dir / "direct", generator, log)
        report["methods"]["direct"] = {"metrics": metrics, "search": search,
                                       "model_bytes": sum(f["bytes"] for f in manifest["files"].values())}
        log(_summary("direct", metrics))

    if "ae" in config.methods:
        keras = _keras(config)
        fit_clips_mask = np.ones(train.sum(), dtype=bool)
        clips, first = np.unique(train_clip_ids, return_index=True)
        validation_clips = validation_split(clips, train_strata[first], config.validation_fraction,
                                            seeds["validation"])
        validation_mask = np.isin(train_clip_ids, validation_clips)
        fit_clips_mask &= ~validation_mask
        log(f"AutoEncoder: {len(config.architectures)} architectures, {int(fit_clips_mask.sum())} fit rows, "
            f"{int(validation_mask.sum())} validation rows ({validation_clips.size} clips)")
        candidates = []
        start = time.perf_counter()
        for number, hidden in enumerate(config.architectures):
            result = train_autoencoder(hidden, train_targets[fit_clips_mask], train_targets[validation_mask],
                                       config, seeds["keras"] + number)
            candidates.append(result)
            log(f"  {result['name']}: validation {config.ae_loss} {result['val_loss']:.4f} (MAE {result['val_mae']:.4f}) "
                f"at epoch {result['best_epoch']}/{result['epochs_run']}, {result['seconds']:.0f} s")
        timings["autoencoder_seconds"] = round(time.perf_counter() - start, 1)
        chosen = min(candidates, key=lambda c: c["val_loss"])
        log(f"  chosen: {chosen['name']}")
        encoder, decoder = chosen["encoder"], chosen["decoder"]
        latent = encode(encoder, data.standardised)
        reconstruction = np.asarray(decoder(latent[data.is_test], training=False))
        reconstruction_error = np.abs(reconstruction - data.standardised[data.is_test])
        latent_names = [f"l{i + 1}" for i in range(config.latent_dim)]
        log(f"AutoEncoder: random search, {config.num_draws} draws x {config.num_folds}-fold x "
            f"{config.latent_dim} latent regressors ({config.search})")
        search = search_regressors(train_pad, latent[train], train_clip_ids, train_strata, config, latent_names,
                                   log=log)
        timings["ae_search_seconds"] = search["seconds"]
        start = time.perf_counter()
        hyperparameters = [search["best"][name]["hyperparameters"] for name in latent_names]
        latent_boosters = fit_regressors(train_pad, latent[train], hyperparameters, config)
        timings["ae_fit_seconds"] = round(time.perf_counter() - start, 1)
        generator = gen.Generator("ae", tuple(FEATURE_NAMES), data.scaler, tuple(latent_boosters),
                                  gen.DenseStack.from_keras(decoder))
        keras_check = float(np.max(np.abs(generator.decoder(latent[:64]) - np.asarray(decoder(latent[:64])))))
        if keras_check > 1e-4:
            raise RuntimeError(f"the numpy decoder differs from Keras by {keras_check}")
        metrics = evaluate_generator(generator, classifier, data)
        recovered["ae"] = metrics.pop("_recovered")
        metrics["reconstruction"] = {
            "mae": float(reconstruction_error.mean()),
            "mse": float(np.mean(reconstruction_error ** 2)),
            "per_feature": dict(zip(FEATURE_NAMES, reconstruction_error.mean(axis=0).tolist())),
            "round_trip_of_reconstruction": _pad_errors(
                classifier.predict(data.scaler.mean + reconstruction * data.scaler.scale),
                data.relabelled[data.is_test])}
        metrics["architecture"] = {"chosen": chosen["name"], "hidden": chosen["hidden"],
                                   "candidates": [{k: v for k, v in c.items() if k not in ("encoder", "decoder", "curve")}
                                                  for c in candidates]}
        metrics["search_cv_mae_mean"] = float(np.mean([b["cv_mae"] for b in search["best"].values()]))
        metrics["numpy_vs_keras_decoder_max_difference"] = keras_check
        if config.ablation:
            other = next(o for o in OBJECTIVES if o != config.objective)
            ablation = {}
            for objective in (other, config.objective):
                g = gen.Generator("ae", tuple(FEATURE_NAMES), data.scaler, tuple(fit_regressors(
                    train_pad, latent[train], [ct.TABLE_5_3_DEFAULTS] * config.latent_dim, config,
                    objective=objective)), generator.decoder)
                result = _strip_private(evaluate_generator(g, classifier, data))
                result["round_trip_labels"].pop("emotions", None)
                ablation[f"{objective}, defaults"] = {key: result[key] for key in
                                                      ("round_trip_heldout", "round_trip_labels")}
            metrics["ablation"] = ablation
        manifest = gen.save_autoencoder_generator(
            model_dir / "ae", scaler=data.scaler, latent_boosters=latent_boosters, encoder=encoder,
            decoder=decoder, feature_names=FEATURE_NAMES,
            config={"training": config.to_json(), "architecture": chosen["name"],
                    "hyperparameters": dict(zip(latent_names, hyperparameters))},
            metrics=metrics, data=data_block, extra={**base_extra, "keras_version": keras.__version__})
        metrics["reloaded_max_difference"] = _check_reloaded("ae", model_dir / "ae", generator, log)
        report["methods"]["ae"] = {"metrics": metrics, "search": search,
                                   "candidates_curves": [{"name": c["name"], "curve": c["curve"],
                                                          "val_loss": c["val_loss"]} for c in candidates],
                                   "model_bytes": sum(f["bytes"] for f in manifest["files"].values())}
        log(_summary("ae", metrics))

    timings["total_seconds"] = round(time.perf_counter() - started, 1)
    if docs_dir is not None:
        docs_dir = Path(docs_dir)
        figures = docs_dir / "figures"
        plot_feature_errors(report, figures / FIGURE_FILES["feature_errors"])
        plot_round_trip(report, recovered, data.relabelled[data.is_test], figures / FIGURE_FILES["round_trip"],
                        seeds["figures"])
        if "ae" in report["methods"]:
            plot_autoencoder_curves(report["methods"]["ae"]["candidates_curves"],
                                    figures / FIGURE_FILES["autoencoder_curves"])
        reports.write_report(docs_dir, report, REPORT_FILE, RESULTS_FILE, results_markdown, log)
    return report


def _summary(method: str, metrics: Mapping) -> str:
    rows, labels = metrics["round_trip_heldout"], metrics["round_trip_labels"]
    triple = lambda values: " / ".join(f"{values[f'mae_{n}']:.3f}" for n in PAD_NAMES)  # noqa: E731
    text = (f"{gen.METHOD_NAMES[method]}: held-out feature MAE {metrics['features']['mae_mean']:.3f} (std. units); "
            f"round-trip MAE P/A/D held-out rows {triple(rows)}, label PADs {triple(labels)}")
    if "reconstruction" in metrics:
        text += f"; reconstruction MAE {metrics['reconstruction']['mae']:.3f}"
    return text


# ---------------------------------------------------------------------------
# Results table (Markdown)
# ---------------------------------------------------------------------------

def results_markdown(report: Mapping) -> str:
    """The tables of docs/generators_results.md from a training report."""
    from eemc.lma import FEATURE_NAMES

    def triple(values: Mapping, kind: str = "mae") -> str:
        return " / ".join(f"{values[f'{kind}_{name}']:.3f}" for name in PAD_NAMES)

    methods = [m for m in ("direct", "ae") if m in report["methods"]]
    dataset = report["dataset"]
    lines = ["# PAD -> LMA generator results (generated by `python -m eemc train generators`)", ""]
    if report.get("command"):
        lines += [f"Command: `{report['command']}`", ""]
    lines += [f"Dataset: {dataset['num_rows']} feature sets ({dataset['window_frames']}-frame windows) from "
              f"{dataset['num_clips']} clips; held-out: the classifier's {dataset['num_test_clips']} test clips "
              f"({dataset['num_test_rows']} feature sets). Training PADs: out-of-fold classifier predictions "
              f"({report['config']['relabel_folds']} folds).", "",
              "## Round trip PAD -> features -> classifier -> PAD, MAE P / A / D", "",
              "| method | held-out rows (relabelled PAD) | held-out rows vs label PAD | 14 label PADs of Table 5.1 | "
              "the 10 preset PADs | thesis |",
              "| --- | --- | --- | --- | --- | --- |"]
    for method in methods:
        metrics = report["methods"][method]["metrics"]
        thesis = " / ".join(f"{v:.2f}" for v in THESIS_ROUND_TRIP_MAE[method])
        lines.append(f"| {gen.METHOD_NAMES[method]} | {triple(metrics['round_trip_heldout'])} | "
                     f"{triple(metrics['round_trip_heldout_vs_label'])} | {triple(metrics['round_trip_labels'])} | "
                     f"{triple(metrics['round_trip_presets'])} | {thesis} |")
    baselines = report["baselines"]
    lines += [f"| constant (training median, ignores PAD) | {triple(baselines['constant_median_round_trip_heldout'])} "
              f"| – | {triple(baselines['constant_median_round_trip_labels'])} | – | – |", "",
              f"Target (issue 5): the better method ≤ {ROUND_TRIP_TARGET:.2f} on each coordinate. Context: the "
              f"classifier's own error on the real held-out features vs their labels is "
              f"{triple(baselines['classifier_on_real_heldout_vs_label'])}; the out-of-fold relabelled training "
              f"PADs differ from the labels by {triple(baselines['relabelled_training_rows_vs_label'])}.", ""]
    if "ae" in methods:
        ae = report["methods"]["ae"]["metrics"]
        lines += ["## Autoencoder architecture (validation clips)", "",
                  f"| architecture | parameters | best epoch / run | validation {report['config']['ae_loss']} | "
                  "validation MAE | validation MSE | seconds |", "| --- | --- | --- | --- | --- | --- | --- |"]
        for candidate in ae["architecture"]["candidates"]:
            mark = " **(chosen)**" if candidate["name"] == ae["architecture"]["chosen"] else ""
            lines.append(f"| {candidate['name']}{mark} | {candidate['num_parameters']} | {candidate['best_epoch']} / "
                         f"{candidate['epochs_run']} | {candidate['val_loss']:.4f} | {candidate['val_mae']:.4f} | "
                         f"{candidate['val_mse']:.4f} | {candidate['seconds']:.0f} |")
        lines += ["", f"Reconstruction of the held-out clips by the chosen autoencoder: MAE "
                  f"{ae['reconstruction']['mae']:.3f}, MSE {ae['reconstruction']['mse']:.3f} (standardised units; "
                  f"thesis: MAE {THESIS_RECONSTRUCTION_MAE}). The classifier reads the reconstructed held-out "
                  f"features as {triple(ae['reconstruction']['round_trip_of_reconstruction'])} away from the "
                  "relabelled PAD.", ""]
    lines += ["## Per-feature error on the held-out clips (generated from the rows' relabelled PAD)", "",
              "MAE and MSE in standardised units (feature / its training standard deviation); raw MAE in the "
              "feature's units.", "",
              "| feature | " + " | ".join(f"{gen.METHOD_NAMES[m]} MAE | {gen.METHOD_NAMES[m]} MSE | "
                                         f"{gen.METHOD_NAMES[m]} raw MAE" for m in methods)
              + (" | AE reconstruction MAE |" if "ae" in methods else " |"),
              "| --- |" + " --- | --- | --- |" * len(methods) + (" --- |" if "ae" in methods else "")]
    from eemc.lma import FEATURE_UNITS
    for i, name in enumerate(FEATURE_NAMES):
        cells = []
        for method in methods:
            entry = report["methods"][method]["metrics"]["features"]["per_feature"][name]
            cells += [f"{entry['mae']:.3f}", f"{entry['mse']:.3f}", f"{entry['mae_raw']:.4g} {FEATURE_UNITS[name]}"]
        if "ae" in methods:
            cells.append(f"{report['methods']['ae']['metrics']['reconstruction']['per_feature'][name]:.3f}")
        lines.append(f"| f{i + 1} {name} | " + " | ".join(cells) + " |")
    means = []
    for method in methods:
        features = report["methods"][method]["metrics"]["features"]
        means += [f"**{features['mae_mean']:.3f}**", f"**{features['mse_mean']:.3f}**", ""]
    if "ae" in methods:
        means.append(f"**{report['methods']['ae']['metrics']['reconstruction']['mae']:.3f}**")
    lines += ["| mean | " + " | ".join(means) + " |", ""]
    lines += ["## Round trip of the label PADs, per emotion", "",
              "| emotion | label PAD | " + " | ".join(f"{gen.METHOD_NAMES[m]} recovered (nearest preset)" for m in methods)
              + " |", "| --- | --- |" + " --- |" * len(methods)]
    per_method = {m: report["methods"][m]["metrics"]["round_trip_labels"]["emotions"] for m in methods}
    for i, entry in enumerate(per_method[methods[0]]):
        cells = [f"({', '.join(f'{v:+.2f}' for v in per_method[m][i]['recovered'])}) {per_method[m][i]['nearest_preset']}"
                 for m in methods]
        lines.append(f"| {entry['emotion']} | ({', '.join(f'{v:+.2f}' for v in entry['pad'])}) | " + " | ".join(cells) + " |")
    lines.append("")
    ablations = [(m, report["methods"][m]["metrics"].get("ablation")) for m in methods]
    if any(a for _, a in ablations):
        lines += ["## Loss of the regressors (default Table 5.3 hyper-parameters), round-trip MAE P / A / D", "",
                  "| method | loss | held-out rows | label PADs |", "| --- | --- | --- | --- |"]
        for method, ablation in ablations:
            for name, entry in (ablation or {}).items():
                lines.append(f"| {gen.METHOD_NAMES[method]} | {name} | {triple(entry['round_trip_heldout'])} | "
                             f"{triple(entry['round_trip_labels'])} |")
        lines.append("")
    lines += ["## Random searches (Table 5.3 grid, clip-grouped CV on the training clips)", "",
              "| method | regressors | draws x folds | fits | choice | seconds | mean CV MAE, chosen draws | "
              "mean CV MAE, best draws | max_depth chosen |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for method in methods:
        search = report["methods"][method]["search"]
        best = search["best"].values()
        depths = sorted({int(entry["hyperparameters"]["max_depth"]) for entry in best})
        choice = f"{search['search']}, simplest within {100 * search.get('simplicity_tolerance', 0):.0f}%"
        lines.append(f"| {gen.METHOD_NAMES[method]} | {len(search['best'])} | {len(search['draws'])} x "
                     f"{report['config']['num_folds']} | {search['num_fits']} | {choice} | "
                     f"{search['seconds']:.0f} | {np.mean([e['cv_mae'] for e in best]):.4f} | "
                     f"{np.mean([e.get('lowest_cv_mae', e['cv_mae']) for e in best]):.4f} | "
                     f"{', '.join(map(str, depths))} |")
    lines += ["", "## Timings (seconds) and model sizes", "",
              ", ".join(f"{key.replace('_seconds', '')} {value}" for key, value in report["timings"].items()), "",
              ", ".join(f"{gen.METHOD_NAMES[m]} {report['methods'][m]['model_bytes'] / 1e6:.2f} MB" for m in methods), ""]
    return "\n".join(lines) + "\n"

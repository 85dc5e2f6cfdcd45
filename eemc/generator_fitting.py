"""The pieces the PAD -> LMA generators are fit with (thesis §5.4): the run's
configuration, the rows, the XGBoost regressors PAD -> targets with their random search,
the Keras autoencoder, and the metrics a generator is scored by on the held-out clips.

Glossary as in :mod:`eemc.generator_training`, which runs these pieces in its stages.
All randomness of a run comes from ``GeneratorTrainingConfig.seed`` through
:func:`run_seeds`; TensorFlow uses ``tf_threads`` threads and runs deterministically
(op determinism on).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from eemc import emotions
from eemc import generators as gen
from eemc.classifier import PadRegressor, Standardizer
from eemc.classifier_fitting import draw_hyperparameters, nearest_presets, pad_errors
from eemc.lma_dataset import LmaDataset, clip_folds

OBJECTIVES = ("reg:absoluteerror", "reg:squarederror")
SEARCH_MODES = ("per-feature", "shared")

THESIS_ARCHITECTURE: tuple[int, ...] = (20, 15, 10)
"""Figure 5.8: 25-20-15-10-5 and the mirror (the encoder's hidden sizes, whatever F is)."""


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
    draws differ by a few per cent at most, but depth-15 trees on 3 inputs make the thesis
    features' 25-model Direct generator 11 MB instead of 3; 0 takes the plain best."""
    objective: str = "reg:absoluteerror"
    """XGBoost loss of the generator regressors (:mod:`eemc.generator_training` says why the median)."""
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
    decoder_refit: bool = False
    """AutoEncoder: after the latent regressors are fit, train a copy of the decoder on the
    latent codes the regressors give for the PAD the classifier reads in each training row,
    instead of the encoder's codes, so that it turns the regressors' answers into the features
    of rows read as that PAD (:mod:`eemc.generator_training`, step 4).  Off by default (False
    keeps the autoencoder's own decoder, as the thesis does); the shipped gait-set
    AutoEncoder was trained with it (``docs/generators.md``)."""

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


def run_seeds(seed: int) -> dict[str, int]:
    """The one place every seed comes from (STYLE.md §6)."""
    sequence = np.random.SeedSequence([seed, 5])
    names = ("relabel_folds", "search_folds", "draws", "validation", "xgboost", "keras", "figures",
             "refit")
    return {name: int(child.generate_state(1)[0] % (2**31 - 1))
            for name, child in zip(names, sequence.spawn(len(names)))}


def architecture_name(hidden: Sequence[int], latent_dim: int, num_features: int) -> str:
    """The layer sizes F-hidden-latent-mirror-F, e.g. (20, 15, 10), 5, 25 -> "25-20-15-10-5-10-15-20-25"
    (and 49 -> "49-20-15-10-5-10-15-20-49" for the gait set)."""
    sizes = [num_features, *hidden, latent_dim, *reversed(hidden), num_features]
    return "-".join(str(size) for size in sizes)


# ---------------------------------------------------------------------------
# The rows
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class TrainingData:
    """The rows the generators are trained and evaluated on
    (:func:`eemc.generator_training.prepare_training_data`)."""

    dataset: LmaDataset
    """Every labelled row."""
    is_test: np.ndarray
    """(N,) bool, rows of the classifier's held-out clips."""
    relabelled: np.ndarray
    """(N, 3) the PAD each row is trained / evaluated with (out-of-fold, see :mod:`eemc.generator_training`)."""
    scaler: Standardizer
    """Fit on the training rows; the generators' own."""
    standardised: np.ndarray
    """(N, F), F = the dataset's feature count (``dataset.feature_names``)."""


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
        boosters.append(xgboost.train(_xgboost_params(params, config, run_seeds(config.seed)["xgboost"], objective),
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

    start = time.perf_counter()
    seeds = run_seeds(config.seed)
    candidates = draw_hyperparameters(config.num_draws, seeds["draws"])
    clips, first = np.unique(clip_ids, return_index=True)
    folds = clip_folds(clips, strata[first], config.num_folds, seeds["search_folds"])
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


def refit_decoder(decoder, latent: np.ndarray, standardised: np.ndarray, validation: np.ndarray,
                  config: GeneratorTrainingConfig, seed: int) -> dict:
    """A copy of ``decoder`` trained further to map ``latent`` (N, L), the codes the latent
    regressors give, to ``standardised`` (N, F), the features of the same rows.

    Starts from the autoencoder's weights; ``validation`` (N,) bool rows (whole clips) stop it
    early (``config.patience``, best weights kept), with the autoencoder's loss, learning rate,
    batch size and epoch limit.  The decoder itself is left as it is.  A refit that validates no
    better than the decoder it started from is undone (the copy gets the decoder's weights back,
    ``kept`` False).  Returns ``{"decoder", "epochs_run", "best_epoch", "val_loss_before",
    "val_loss", "kept", "seconds"}``.
    """
    keras = _keras(config)
    keras.utils.set_random_seed(seed)
    refit = keras.models.clone_model(decoder)
    refit.set_weights(decoder.get_weights())
    refit.compile(optimizer=keras.optimizers.Adam(config.learning_rate), loss=config.ae_loss)
    fit_x, fit_y = latent[~validation].astype(np.float32), standardised[~validation].astype(np.float32)
    val_x, val_y = latent[validation].astype(np.float32), standardised[validation].astype(np.float32)
    before = float(refit.evaluate(val_x, val_y, verbose=0, batch_size=config.batch_size))
    start = time.perf_counter()
    stop = keras.callbacks.EarlyStopping(monitor="val_loss", patience=config.patience, restore_best_weights=True)
    history = refit.fit(fit_x, fit_y, epochs=config.max_epochs, batch_size=config.batch_size, shuffle=True,
                        verbose=0, callbacks=[stop], validation_data=(val_x, val_y)).history
    best_epoch = int(np.argmin(history["val_loss"]))
    after = float(history["val_loss"][best_epoch])
    kept = keras.models.clone_model(decoder)         # uncompiled: no optimizer state is saved
    kept.set_weights(refit.get_weights() if after < before else decoder.get_weights())
    return {"decoder": kept, "epochs_run": len(history["loss"]), "best_epoch": best_epoch + 1,
            "val_loss_before": before, "val_loss": min(after, before), "kept": bool(after < before),
            "seconds": round(time.perf_counter() - start, 1)}


def encode(encoder, standardised: np.ndarray) -> np.ndarray:
    """Latent features (N, latent_dim) of standardised rows (N, F)."""
    return np.asarray(encoder(standardised.astype(np.float32), training=False), dtype=np.float32)


# ---------------------------------------------------------------------------
# Evaluation
# ---------------------------------------------------------------------------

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
                   "nearest_preset": str(nearest_presets(rec)[0])}
                  for name, pad, rec in zip(names, pads, label_recovered)]
    return {
        "features": {"per_feature": per_feature,
                     "mae_mean": float(np.mean([v["mae"] for v in per_feature.values()])),
                     "mse_mean": float(np.mean([v["mse"] for v in per_feature.values()])),
                     "num_rows": int(test.sum())},
        "round_trip_heldout": pad_errors(recovered, requested),
        "round_trip_heldout_vs_label": pad_errors(recovered, data.dataset.targets[test]),
        "round_trip_labels": {**pad_errors(label_recovered, pads), "emotions": label_rows,
                              "nearest_preset_accuracy": float(np.mean(
                                  nearest_presets(label_recovered) == nearest_presets(pads)))},
        "round_trip_presets": pad_errors(label_recovered[is_preset], pads[is_preset]),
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
        "classifier_on_real_heldout_vs_label": pad_errors(data.relabelled[test], data.dataset.targets[test]),
        "relabelled_training_rows_vs_label": pad_errors(data.relabelled[~test], data.dataset.targets[~test]),
        "constant_median_round_trip_heldout": pad_errors(constant, data.relabelled[test]),
        "constant_median_round_trip_labels": pad_errors(classifier.predict(np.repeat(median[None, :], len(pads), 0)),
                                                          pads),
    }

"""One fit of the LMA -> PAD regressors (thesis §5.3): the run's configuration, the data
preparation, the XGBoost fit and the metrics it is scored by.

Glossary as in :mod:`eemc.lma_dataset`.  :mod:`eemc.classifier_training` runs these
pieces in its stages (cross-validation, experiments, random search, the final fit);
the generators' training reuses the fit to relabel its rows out of fold.

All randomness of a run comes from ``ClassifierTrainingConfig.seed`` through
:func:`run_seeds`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from eemc.classifier import PAD_NAMES, PadRegressor, Standardizer, final_pad_prediction
from eemc.errors import InputError

# ---------------------------------------------------------------------------
# Hyper-parameters (thesis Table 5.3)
# ---------------------------------------------------------------------------

TABLE_5_3_GRID: dict[str, tuple] = {
    "learning_rate": (0.01, 0.05, 0.1, 0.3, 0.5),
    "min_child_weight": (1, 5, 11, 21),
    "subsample": (0.75, 1.0),
    "gamma": (0.0, 0.001, 0.01),
    "max_depth": (3, 6, 10, 15),
    "colsample_bytree": (0.75, 1.0),
    "alpha": (0.0, 0.25),
    "lambda": (1.0, 1.25),
}
"""Values tried by the random search for each regressor (XGBoost parameter names)."""

TABLE_5_3_DEFAULTS: dict[str, float] = {
    "learning_rate": 0.3, "min_child_weight": 1, "subsample": 1.0, "gamma": 0.0,
    "max_depth": 6, "colsample_bytree": 1.0, "alpha": 0.0, "lambda": 1.0,
}
"""XGBoost's defaults, as Table 5.3 lists them; used by the data-preparation experiments."""

GRID_SIZE = int(np.prod([len(values) for values in TABLE_5_3_GRID.values()]))


def draw_hyperparameters(num_draws: int, seed: int) -> list[dict[str, float]]:
    """``num_draws`` distinct points of :data:`TABLE_5_3_GRID`; the first is the defaults.

    Drawn without replacement (a grid point is never evaluated twice).
    """
    if num_draws < 1:
        raise ValueError("num_draws must be at least 1")
    names = list(TABLE_5_3_GRID)
    radices = [len(TABLE_5_3_GRID[name]) for name in names]

    def decode(code: int) -> dict[str, float]:
        params = {}
        for name, radix in zip(names, radices):
            code, digit = divmod(code, radix)
            params[name] = TABLE_5_3_GRID[name][digit]
        return params

    default_code = 0
    for name, radix in reversed(list(zip(names, radices))):
        default_code = default_code * radix + TABLE_5_3_GRID[name].index(TABLE_5_3_DEFAULTS[name])
    rng = np.random.default_rng(seed)
    others = [code for code in rng.permutation(GRID_SIZE)[:num_draws + 1].tolist() if code != default_code]
    return [decode(default_code)] + [decode(code) for code in others[:num_draws - 1]]


# ---------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------

BALANCING_CHOICES = ("none", "undersample", "smote")


@dataclass(frozen=True)
class Preparation:
    """One data-preparation pipeline of thesis §5.3; standardisation is always applied."""

    balancing: str = "none"
    """"none", "undersample" (random under-sampling) or "smote", balancing emotions (imbalanced-learn)."""
    remove_outliers: bool = False
    """Drop training rows with any feature's |z-score| above ``zscore_threshold``."""
    feature_subsets: bool = False
    """Each regressor reads only the features whose |Pearson r| with its coordinate is at least
    ``subset_min_correlation`` (computed on the training rows)."""
    window_frames: int = 5
    """LMA extraction window of the dataset used: 5 (every keyframe) or 15 frames (0.5 s at 30 fps)."""
    mirror: bool = False
    """Add each training row's left/right mirror (:func:`eemc.lma.mirrored_columns` of the
    dataset's feature set: the features the same motion reflected through its sagittal plane
    has), with the row's label: an emotion does not depend on which side leads, and a style's
    walk-left clip becomes evidence for its walk-right one.  Not a thesis step."""

    def __post_init__(self) -> None:
        if self.balancing not in BALANCING_CHOICES:
            raise ValueError(f"balancing must be one of {BALANCING_CHOICES}, got {self.balancing!r}")

    @property
    def name(self) -> str:
        steps = ["standardise"]
        if self.mirror:
            steps.append("mirror")
        if self.balancing != "none":
            steps.append(self.balancing)
        if self.remove_outliers:
            steps.append("z-score outliers")
        if self.feature_subsets:
            steps.append("feature subsets")
        return " + ".join(steps) + f" ({self.window_frames}-frame windows)"


EXPERIMENT_PLANS = ("one-at-a-time", "all", "none")
OBJECTIVES = ("reg:squarederror", "reg:absoluteerror", "reg:pseudohubererror")


@dataclass(frozen=True)
class ClassifierTrainingConfig:
    """Everything that decides a classifier training run; saved in the model's manifest."""

    seed: int = 0
    """Seeds every random choice (splits, search draws, resampling, XGBoost)."""
    test_fraction: float = 0.2
    """Fraction of clips held out for the final test (thesis: 20%)."""
    num_folds: int = 10
    """Clip-grouped CV folds of the random search (thesis: 10)."""
    num_draws: int = 30
    """Random-search draws from Table 5.3's grid (the first is XGBoost's defaults)."""
    experiment_folds: int = 5
    """Clip-grouped CV folds of each data-preparation experiment."""
    experiments: str = "one-at-a-time"
    """"one-at-a-time": standardisation alone, then each step alone; "all": every
    combination (thesis); "none": use ``preparation`` directly."""
    core_only: bool = False
    """Train on walk, run and dash only (the thesis's choice) instead of every locomotion clip."""
    preparation: Preparation = field(default_factory=Preparation)
    """Used when ``experiments == "none"``; otherwise replaced by the experiments' winner."""
    num_boost_rounds: int = 100
    """Trees per regressor (not in Table 5.3; XGBoost's scikit-learn default)."""
    search_level: str = "clips"
    """What the random search minimises per coordinate: the CV MAE of the clips' final
    (Algorithm 4.2) predictions, which the classifier reports, or of single feature sets ("rows")."""
    objective: str = "reg:squarederror"
    """XGBoost loss (not in Table 5.3; thesis §2.3 names MSE and MAE): "reg:squarederror"
    or "reg:absoluteerror"."""
    max_bin: int = 256
    """Histogram bins of XGBoost's ``hist`` tree method."""
    nthread: int = 1
    """XGBoost threads per fit.  One by default: on a busy 2-core machine XGBoost's OpenMP
    threads wait on each other at every tree level and two threads ran 5x slower than one
    (measured while other jobs were running); raise it on an idle multi-core machine."""
    zscore_threshold: float = 3.0
    subset_min_correlation: float = 0.1
    min_subset_features: int = 5
    batch_size: int = 10
    """Runtime batch size (feature sets per batch), recorded with the model."""

    def __post_init__(self) -> None:
        if not 0.0 < self.test_fraction < 1.0:
            raise ValueError("test_fraction must be in (0, 1)")
        if self.num_folds < 2 or self.experiment_folds < 2:
            raise ValueError("cross-validation needs at least 2 folds")
        if self.num_draws < 1:
            raise ValueError("num_draws must be at least 1")
        if self.experiments not in EXPERIMENT_PLANS:
            raise ValueError(f"experiments must be one of {EXPERIMENT_PLANS}")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}")
        if self.search_level not in ("clips", "rows"):
            raise ValueError('search_level must be "clips" or "rows"')

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def run_seeds(seed: int) -> dict[str, int]:
    """The one place every seed comes from (STYLE.md §6)."""
    sequence = np.random.SeedSequence(seed)
    names = ("test_split", "row_split", "folds", "draws", "resampling", "xgboost", "figures")
    return {name: int(child.generate_state(1)[0] % (2**31 - 1))
            for name, child in zip(names, sequence.spawn(len(names)))}


# ---------------------------------------------------------------------------
# Data preparation (fit on training rows only)
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class PreparedTrainingData:
    """Training rows after a :class:`Preparation`, ready for XGBoost."""

    scaler: Standardizer
    features: np.ndarray
    """(M, F) standardised (and possibly resampled) training features."""
    targets: np.ndarray
    """(M, 3)."""
    feature_indices: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]]
    num_outliers_removed: int = 0


def prepare_training_data(features: np.ndarray, targets: np.ndarray, emotions: np.ndarray,
                          preparation: Preparation, config: ClassifierTrainingConfig,
                          seed: int, feature_names: Sequence[str] | None = None) -> PreparedTrainingData:
    """Apply ``preparation`` to training rows: mirror -> outliers -> standardise -> balance -> subsets.

    ``feature_names``: the F columns' names, which the mirror step swaps by
    (:func:`eemc.lma.mirrored_columns`); by default the known feature set with F columns
    (:data:`eemc.lma.FEATURE_SETS`, each of a different length).
    """
    features = np.asarray(features, dtype=float)
    targets = np.asarray(targets, dtype=float)
    emotions = np.asarray(emotions)
    if preparation.mirror:
        features = np.concatenate([features, features[:, list(_mirror_columns(features.shape[1], feature_names))]])
        targets, emotions = np.concatenate([targets, targets]), np.concatenate([emotions, emotions])
    keep = np.ones(features.shape[0], dtype=bool)
    if preparation.remove_outliers:
        z_scores = np.abs(Standardizer.fit(features).transform(features))
        keep = np.all(z_scores <= config.zscore_threshold, axis=1)
        if not np.any(keep):
            raise InputError("z-score outlier removal left no training rows")
    scaler = Standardizer.fit(features[keep])
    scaled, targets, emotions = scaler.transform(features[keep]), targets[keep], emotions[keep]
    if preparation.balancing != "none":
        scaled, targets, emotions = _balance(scaled, targets, emotions, preparation.balancing, seed)
    num_features = scaled.shape[1]
    if preparation.feature_subsets:
        indices = tuple(_correlated_features(scaled, targets[:, c], config) for c in range(3))
    else:
        indices = (tuple(range(num_features)),) * 3
    return PreparedTrainingData(scaler=scaler, features=scaled, targets=targets, feature_indices=indices,
                                num_outliers_removed=int(np.sum(~keep)))


def _mirror_columns(num_features: int, feature_names: Sequence[str] | None) -> tuple[int, ...]:
    """Column order of the mirrored rows (:func:`eemc.lma.mirrored_columns`) of F = ``num_features`` columns."""
    from eemc.lma import FEATURE_SETS, mirrored_columns

    if feature_names is None:
        feature_names = next((names for names in FEATURE_SETS.values() if len(names) == num_features), None)
        if feature_names is None:
            raise InputError(f"the mirror step needs the names of the {num_features} feature columns "
                             f"(no known feature set has {num_features})")
    if len(feature_names) != num_features:
        raise ValueError(f"{len(feature_names)} feature names for {num_features} columns")
    return mirrored_columns(tuple(feature_names))


def _balance(features: np.ndarray, targets: np.ndarray, emotions: np.ndarray, method: str,
             seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Balance emotions by random under-sampling or SMOTE; synthetic rows get their emotion's PAD."""
    from imblearn.over_sampling import SMOTE
    from imblearn.under_sampling import RandomUnderSampler

    labels, first = np.unique(emotions, return_index=True)
    if labels.shape[0] < 2:
        return features, targets, emotions
    pad_of_label = dict(zip(labels.tolist(), targets[first]))
    if method == "undersample":
        sampler = RandomUnderSampler(random_state=seed)
        sampler.fit_resample(features, emotions)
        rows = np.sort(sampler.sample_indices_)
        return features[rows], targets[rows], emotions[rows]
    _, counts = np.unique(emotions, return_counts=True)
    # SMOTE interpolates between neighbours of one emotion, so an emotion needs two rows
    # (z-score outlier removal can leave an extreme style, e.g. Angry, with fewer); such an
    # emotion is kept as it is.
    target = int(counts.max())
    strategy = {label: target for label, count in zip(labels.tolist(), counts.tolist()) if count >= 2}
    if not strategy:
        return features, targets, emotions
    smallest = min(count for count in counts.tolist() if count >= 2)
    sampler = SMOTE(sampling_strategy=strategy, random_state=seed, k_neighbors=int(min(5, smallest - 1)))
    resampled, resampled_emotions = sampler.fit_resample(features, emotions)
    resampled_targets = np.stack([pad_of_label[label] for label in resampled_emotions])
    return np.asarray(resampled), resampled_targets, np.asarray(resampled_emotions)


def _correlated_features(features: np.ndarray, target: np.ndarray,
                         config: ClassifierTrainingConfig) -> tuple[int, ...]:
    """Columns with |Pearson r| >= the threshold (at least ``min_subset_features``, best first kept)."""
    centred = features - features.mean(axis=0)
    target_centred = target - target.mean()
    denominator = np.sqrt((centred**2).sum(axis=0) * (target_centred**2).sum())
    correlation = np.abs(np.divide(centred.T @ target_centred, denominator,
                                   out=np.zeros(features.shape[1]), where=denominator > 0))
    chosen = np.flatnonzero(correlation >= config.subset_min_correlation)
    if chosen.shape[0] < config.min_subset_features:
        chosen = np.argsort(-correlation)[:config.min_subset_features]
    return tuple(sorted(int(i) for i in chosen))


# ---------------------------------------------------------------------------
# Fitting
# ---------------------------------------------------------------------------

def xgboost_params(hyperparameters: Mapping, config: ClassifierTrainingConfig, seed: int) -> dict:
    params = {"objective": config.objective, "tree_method": "hist", "max_bin": config.max_bin,
              "nthread": config.nthread, "seed": seed, "verbosity": 0}
    params.update(hyperparameters)
    params["max_depth"] = int(params["max_depth"])
    return params


def train_booster(train_matrix, hyperparameters: Mapping, config: ClassifierTrainingConfig, seed: int):
    import xgboost

    return xgboost.train(xgboost_params(hyperparameters, config, seed), train_matrix,
                         num_boost_round=config.num_boost_rounds)


def quantile_matrix(features: np.ndarray, target: np.ndarray, config: ClassifierTrainingConfig):
    import xgboost

    return xgboost.QuantileDMatrix(np.ascontiguousarray(features, dtype=np.float32),
                                   label=target.astype(np.float32), max_bin=config.max_bin,
                                   nthread=config.nthread)


def fit_pad_regressor(features: np.ndarray, targets: np.ndarray, emotions: np.ndarray,
                      feature_names: Sequence[str], preparation: Preparation,
                      hyperparameters: Sequence[Mapping], config: ClassifierTrainingConfig,
                      seed: int | None = None) -> PadRegressor:
    """Prepare training rows and fit one booster per coordinate (``hyperparameters`` PAD order)."""
    seeds = run_seeds(config.seed if seed is None else seed)
    prepared = prepare_training_data(features, targets, emotions, preparation, config, seeds["resampling"],
                                     feature_names=feature_names)
    boosters = []
    for coordinate in range(3):
        columns = list(prepared.feature_indices[coordinate])
        matrix = quantile_matrix(prepared.features[:, columns], prepared.targets[:, coordinate], config)
        boosters.append(train_booster(matrix, hyperparameters[coordinate], config, seeds["xgboost"]))
    return PadRegressor(feature_names=tuple(feature_names), scaler=prepared.scaler, boosters=tuple(boosters),
                        feature_indices=prepared.feature_indices)


# ---------------------------------------------------------------------------
# Metrics
# ---------------------------------------------------------------------------

def nearest_presets(pad: np.ndarray) -> np.ndarray:
    """Name of the preset emotion nearest (smallest SSE, thesis §5.7.2) to each PAD row (N, 3)."""
    from eemc import emotions

    names = np.array(list(emotions.PRESETS))
    coordinates = np.array(list(emotions.PRESETS.values()), dtype=float)
    pad = np.asarray(pad, dtype=float).reshape(-1, 3)
    errors = ((pad[:, None, :] - coordinates[None, :, :])**2).sum(axis=2)
    return names[np.argmin(errors, axis=1)]


def clip_predictions(predictions: np.ndarray, targets: np.ndarray,
                     clip_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per clip: (clip ids (C,), final PAD (C, 3) by Algorithm 4.2 over its rows, label PAD (C, 3))."""
    clips, inverse = np.unique(clip_ids, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    boundaries = np.flatnonzero(np.diff(inverse[order])) + 1
    final, labels = [], []
    for rows in np.split(order, boundaries):
        final.append(final_pad_prediction(predictions[rows]))
        labels.append(targets[rows[0]])
    return clips, np.array(final).reshape(-1, 3), np.array(labels).reshape(-1, 3)


def pad_errors(predictions: np.ndarray, targets: np.ndarray) -> dict:
    """MAE and MSE per coordinate and the mean MAE of PAD predictions against targets, (N, 3) each."""
    errors = predictions - targets
    metrics = {"num": int(targets.shape[0])}
    for coordinate, name in enumerate(PAD_NAMES):
        metrics[f"mae_{name}"] = float(np.mean(np.abs(errors[:, coordinate])))
        metrics[f"mse_{name}"] = float(np.mean(errors[:, coordinate]**2))
    metrics["mae_mean"] = float(np.mean(np.abs(errors)))
    return metrics


def regression_metrics(predictions: np.ndarray, targets: np.ndarray) -> dict:
    """:func:`pad_errors`, plus nearest-emotion accuracy, for (N, 3) arrays."""
    return {**pad_errors(predictions, targets),
            "nearest_emotion_accuracy": float(np.mean(nearest_presets(predictions) == nearest_presets(targets)))}


def evaluate_predictions(predictions: np.ndarray, targets: np.ndarray, clip_ids: np.ndarray) -> dict:
    """Row-level and clip-level metrics of predictions (N, 3) against labels (N, 3)."""
    _, clip_final, clip_labels = clip_predictions(predictions, targets, clip_ids)
    return {"rows": regression_metrics(predictions, targets),
            "clips": regression_metrics(clip_final, clip_labels)}


def per_emotion_metrics(predictions: np.ndarray, targets: np.ndarray, emotion_names: np.ndarray) -> dict:
    """:func:`regression_metrics` of each emotion's rows (here: clips), keyed by emotion name."""
    return {str(name): regression_metrics(predictions[emotion_names == name], targets[emotion_names == name])
            for name in np.unique(emotion_names)}


def confusion_matrix(true_names: np.ndarray, predicted_names: np.ndarray) -> dict:
    """Counts[true][predicted] over the ten presets, in preset order."""
    from eemc import emotions

    names = list(emotions.PRESETS)
    counts = np.zeros((len(names), len(names)), dtype=int)
    index = {name: i for i, name in enumerate(names)}
    for true, predicted in zip(true_names, predicted_names):
        counts[index[str(true)], index[str(predicted)]] += 1
    return {"labels": names, "counts": counts.tolist()}



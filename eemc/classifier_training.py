"""Training the LMA -> PAD regressors (thesis §5.3), without leakage between clips.

Glossary (as in :mod:`eemc.classifier`): ``features`` (N, F) raw LMA feature sets,
``targets`` (N, 3) PAD labels, ``clip_ids`` (N,) the clip each row was extracted
from.  "Row" = one LMA feature set (one extraction window); "clip" = one motion file.

What happens, in order (:func:`train_classifier`):

1. **Held-out clips.**  20% of the clips (stratified by dataset and emotion) are
   set aside as the test set; no window of a test clip is ever used for fitting,
   scaling, choosing a preparation or choosing hyper-parameters.  The thesis split
   rows at random instead, which puts neighbouring windows of one clip on both
   sides; that split is also reported (:func:`row_split_metrics`) to show the gap.
2. **Data-preparation experiments** (thesis §5.3): standardisation alone, random
   under-sampling, SMOTE, z-score outlier removal, per-coordinate feature subsets
   and 15- instead of 5-frame windows, each scored by clip-grouped K-fold CV on the
   training clips with Table 5.3's default hyper-parameters.  Every step is fit on
   the training folds only and applied to training rows only (validation rows are
   only standardised).  The best pipeline is the one with the lowest mean clip-level
   CV MAE (:func:`best_experiment` says why clip level).
3. **Random search** (thesis: "Random Search 10-Fold Cross Validation") over
   :data:`TABLE_5_3_GRID` with clip-grouped folds; each coordinate gets the draw
   with its lowest CV MAE per feature set (the thesis's criterion; within one window
   length it is a steadier estimate than the fewer clip-level errors).
4. **Final fit** of the three regressors on all training clips with the chosen
   pipeline and hyper-parameters, evaluated on the held-out clips per row and per
   clip (a clip's prediction is Algorithm 4.2's final prediction over its windows),
   with nearest-emotion accuracy over the ten presets and its confusion matrix.
5. The model folder (:func:`eemc.classifier.save_pad_regressor`), a JSON report,
   a Markdown results table and Figures 5.4 / 5.5 are written.

All randomness comes from ``ClassifierTrainingConfig.seed`` through :func:`_seeds`.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from eemc import artifacts, reports
from eemc.classifier import (PAD_NAMES, PadRegressor, Standardizer, final_pad_prediction,
                             save_pad_regressor)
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
    """Add each training row's left/right mirror (:data:`eemc.lma.MIRRORED_FEATURES`: the
    features the same motion reflected through its sagittal plane has), with the row's label:
    an emotion does not depend on which side leads, and a style's walk-left clip becomes
    evidence for its walk-right one.  Not a thesis step."""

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


def _seeds(seed: int) -> dict[str, int]:
    """The one place every seed comes from (STYLE.md §6)."""
    sequence = np.random.SeedSequence(seed)
    names = ("test_split", "row_split", "folds", "draws", "resampling", "xgboost", "figures")
    return {name: int(child.generate_state(1)[0] % (2**31 - 1))
            for name, child in zip(names, sequence.spawn(len(names)))}


# ---------------------------------------------------------------------------
# Data
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class LmaDataset:
    """The labelled LMA feature sets of :mod:`eemc.dataset` as arrays (rows = feature sets)."""

    features: np.ndarray
    """(N, F) raw LMA features."""
    targets: np.ndarray
    """(N, 3) PAD labels."""
    clip_ids: np.ndarray
    """(N,) str, the clip (motion file) of each row."""
    emotions: np.ndarray
    """(N,) str, the emotion label (Table 5.1, e.g. "Tired 2")."""
    strata: np.ndarray
    """(N,) str, "dataset:emotion": what splits are stratified by."""
    feature_names: tuple[str, ...]
    source: str = ""
    window_frames: int = 5

    def __post_init__(self) -> None:
        num_rows = self.features.shape[0]
        if self.features.ndim != 2 or self.features.shape[1] != len(self.feature_names):
            raise ValueError(f"features {self.features.shape} do not match {len(self.feature_names)} names")
        for name in ("targets", "clip_ids", "emotions", "strata"):
            if getattr(self, name).shape[0] != num_rows:
                raise ValueError(f"{name} has {getattr(self, name).shape[0]} rows, expected {num_rows}")

    @property
    def num_rows(self) -> int:
        return int(self.features.shape[0])

    def subset(self, rows: np.ndarray) -> "LmaDataset":
        return dataclasses.replace(self, features=self.features[rows], targets=self.targets[rows],
                                   clip_ids=self.clip_ids[rows], emotions=self.emotions[rows],
                                   strata=self.strata[rows])

    def clip_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Unique clip ids (C,) sorted, and each clip's stratum (C,)."""
        clips, first = np.unique(self.clip_ids, return_index=True)
        return clips, self.strata[first]

    def rows_of_clips(self, clips: Iterable[str]) -> np.ndarray:
        """Row indices whose clip is in ``clips``."""
        return np.flatnonzero(np.isin(self.clip_ids, np.asarray(list(clips), dtype=self.clip_ids.dtype)))


def load_lma_dataset(path: str | os.PathLike, core_only: bool = False) -> LmaDataset:
    """The labelled rows of a dataset written by ``python -m eemc dataset build``.

    Args:
        core_only: keep only walk, run and dash (the thesis's contents, §5.1); otherwise
            every locomotion content in the table (walk-back/left/right and turns too).

    Raises:
        InputError: missing or unreadable file, missing columns, non-finite values,
            PAD outside [-1, 1], or a clip with more than one label.
    """
    from eemc import dataset as dataset_module

    path = Path(path)
    table = dataset_module.read_dataset(path, labelled_only=True,
                                        contents=dataset_module.CORE_CONTENTS if core_only else None)
    return lma_dataset_from_table(table, source=str(path), window_frames=_window_frames_of(path))


def lma_dataset_from_table(table, source: str = "<table>", window_frames: int = 5) -> LmaDataset:
    """:class:`LmaDataset` from a DataFrame with :data:`eemc.dataset.COLUMNS` (labelled rows only)."""
    from eemc.lma import FEATURE_NAMES

    missing = [name for name in ("clip_id", "dataset", "emotion", "P", "A", "D", *FEATURE_NAMES)
               if name not in table.columns]
    if missing:
        raise InputError(f"dataset lacks column(s) {', '.join(missing)}", source)
    if len(table) == 0:
        raise InputError("dataset has no labelled rows", source)
    try:
        features = table[list(FEATURE_NAMES)].to_numpy(dtype=float)
        targets = table[["P", "A", "D"]].to_numpy(dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"dataset has a non-numeric feature or PAD value ({exc})", source) from None
    if not (np.all(np.isfinite(features)) and np.all(np.isfinite(targets))):
        raise InputError("dataset has NaN or infinite feature or PAD values", source)
    if np.any(np.abs(targets) > 1.0):
        raise InputError("dataset has PAD labels outside [-1, 1]", source)
    clip_ids = table["clip_id"].astype(str).to_numpy()
    labels_per_clip = table.groupby("clip_id")[["P", "A", "D"]].nunique()
    if (labels_per_clip > 1).to_numpy().any():
        clip = labels_per_clip.index[(labels_per_clip > 1).any(axis=1)][0]
        raise InputError(f"clip {clip} has more than one PAD label", source)
    emotions = table["emotion"].astype(str).to_numpy()
    strata = (table["dataset"].astype(str) + ":" + table["emotion"].astype(str)).to_numpy()
    return LmaDataset(features=features, targets=targets, clip_ids=clip_ids, emotions=emotions,
                      strata=strata, feature_names=tuple(FEATURE_NAMES), source=str(source),
                      window_frames=int(window_frames))


BANDAI_FRAME_DURATION = 1.0 / 30.0
"""Seconds per frame of every Bandai clip (thesis §5.1), to turn a pool rate into frames."""


def dataset_lma_config(path: str | os.PathLike):
    """The :class:`eemc.lma.LMAConfig` a dataset was extracted with (from its manifest)."""
    from eemc import dataset as dataset_module
    from eemc import lma

    manifest_path = dataset_module.manifest_path_for(path)
    if not manifest_path.is_file():
        raise InputError(f"dataset has no manifest {manifest_path.name} beside it (rebuild it "
                         "with `python -m eemc dataset build`)", path)
    try:
        stored = json.loads(manifest_path.read_text(encoding="utf-8"))["lma_config"]
        return lma.LMAConfig.from_dict(stored)
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise InputError(f"dataset manifest has no valid lma_config ({exc})", manifest_path) from None


def _window_frames_of(path: str | os.PathLike) -> int:
    return dataset_lma_config(path).window_frames(BANDAI_FRAME_DURATION)


# ---------------------------------------------------------------------------
# Splits: by clip, never by row (except the thesis's row split, reported for contrast)
# ---------------------------------------------------------------------------

def split_clips(clips: np.ndarray, strata: np.ndarray, test_fraction: float,
                seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(train clips, test clips), stratified by ``strata`` where every stratum has >= 2 clips."""
    from sklearn.model_selection import train_test_split

    clips, strata = np.asarray(clips), np.asarray(strata)
    _, counts = np.unique(strata, return_counts=True)
    stratify = strata if counts.min() >= 2 else None
    train, test = train_test_split(clips, test_size=test_fraction, random_state=seed, stratify=stratify)
    return np.sort(train), np.sort(test)


def clip_folds(clips: np.ndarray, strata: np.ndarray, num_folds: int, seed: int) -> dict[str, int]:
    """Clip id -> fold number in [0, num_folds), stratified by ``strata``.

    Folds are assigned per clip, so every window of a clip lands in one fold and the
    same assignment applies to datasets extracted with another window length.
    """
    from sklearn.model_selection import StratifiedKFold

    clips, strata = np.asarray(clips), np.asarray(strata)
    if clips.shape[0] < num_folds:
        raise InputError(f"only {clips.shape[0]} training clips for {num_folds}-fold cross-validation")
    folds = {}
    with warnings.catch_warnings():
        # Strata with fewer clips than folds (Table 5.1's Bandai-1 emotions have 6 clips
        # each) are spread as evenly as they can be; scikit-learn warns about it.
        warnings.filterwarnings("ignore", message="The least populated class", category=UserWarning)
        splitter = StratifiedKFold(n_splits=num_folds, shuffle=True, random_state=seed)
        for fold, (_, rows) in enumerate(splitter.split(clips, strata)):
            for clip in clips[rows]:
                folds[str(clip)] = fold
    return folds


def fold_rows(dataset: LmaDataset, folds: Mapping[str, int]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(train rows, validation rows) per fold for ``dataset``; rows of clips not in ``folds`` are unused."""
    fold_of_row = np.array([folds.get(str(clip), -1) for clip in dataset.clip_ids])
    num_folds = max(folds.values()) + 1
    return [(np.flatnonzero((fold_of_row >= 0) & (fold_of_row != fold)), np.flatnonzero(fold_of_row == fold))
            for fold in range(num_folds)]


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
                          seed: int) -> PreparedTrainingData:
    """Apply ``preparation`` to training rows: mirror -> outliers -> standardise -> balance -> subsets."""
    features = np.asarray(features, dtype=float)
    targets = np.asarray(targets, dtype=float)
    emotions = np.asarray(emotions)
    if preparation.mirror:
        from eemc.lma import MIRRORED_FEATURES

        features = np.concatenate([features, features[:, list(MIRRORED_FEATURES)]])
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

def _xgboost_params(hyperparameters: Mapping, config: ClassifierTrainingConfig, seed: int) -> dict:
    params = {"objective": config.objective, "tree_method": "hist", "max_bin": config.max_bin,
              "nthread": config.nthread, "seed": seed, "verbosity": 0}
    params.update(hyperparameters)
    params["max_depth"] = int(params["max_depth"])
    return params


def _train_booster(train_matrix, hyperparameters: Mapping, config: ClassifierTrainingConfig, seed: int):
    import xgboost

    return xgboost.train(_xgboost_params(hyperparameters, config, seed), train_matrix,
                         num_boost_round=config.num_boost_rounds)


def _quantile_matrix(features: np.ndarray, target: np.ndarray, config: ClassifierTrainingConfig):
    import xgboost

    return xgboost.QuantileDMatrix(np.ascontiguousarray(features, dtype=np.float32),
                                   label=target.astype(np.float32), max_bin=config.max_bin,
                                   nthread=config.nthread)


def fit_pad_regressor(features: np.ndarray, targets: np.ndarray, emotions: np.ndarray,
                      feature_names: Sequence[str], preparation: Preparation,
                      hyperparameters: Sequence[Mapping], config: ClassifierTrainingConfig,
                      seed: int | None = None) -> PadRegressor:
    """Prepare training rows and fit one booster per coordinate (``hyperparameters`` PAD order)."""
    seeds = _seeds(config.seed if seed is None else seed)
    prepared = prepare_training_data(features, targets, emotions, preparation, config, seeds["resampling"])
    boosters = []
    for coordinate in range(3):
        columns = list(prepared.feature_indices[coordinate])
        matrix = _quantile_matrix(prepared.features[:, columns], prepared.targets[:, coordinate], config)
        boosters.append(_train_booster(matrix, hyperparameters[coordinate], config, seeds["xgboost"]))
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


def regression_metrics(predictions: np.ndarray, targets: np.ndarray) -> dict:
    """MAE and MSE per coordinate, plus nearest-emotion accuracy, for (N, 3) arrays."""
    errors = predictions - targets
    metrics = {"num": int(targets.shape[0])}
    for coordinate, name in enumerate(PAD_NAMES):
        metrics[f"mae_{name}"] = float(np.mean(np.abs(errors[:, coordinate])))
        metrics[f"mse_{name}"] = float(np.mean(errors[:, coordinate]**2))
    metrics["mae_mean"] = float(np.mean(np.abs(errors)))
    metrics["nearest_emotion_accuracy"] = float(np.mean(nearest_presets(predictions) == nearest_presets(targets)))
    return metrics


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


# ---------------------------------------------------------------------------
# Cross-validation: experiments and random search
# ---------------------------------------------------------------------------

def cross_validate(dataset: LmaDataset, folds: Mapping[str, int], preparation: Preparation,
                   candidates: Sequence[Mapping], config: ClassifierTrainingConfig,
                   log: Callable[[str], None] = lambda message: None) -> list[dict]:
    """Clip-grouped CV of every hyper-parameter candidate (the same for each coordinate).

    Each fold prepares its training rows once; each candidate is then fit per
    coordinate on them and scored on the fold's validation clips.  Returns one entry
    per candidate: CV means of row-level and clip-level metrics, and per-fold row MAEs.
    """
    seeds = _seeds(config.seed)
    per_candidate = [{"rows": [], "clips": []} for _ in candidates]
    for fold, (train_rows, validation_rows) in enumerate(fold_rows(dataset, folds)):
        if train_rows.size == 0 or validation_rows.size == 0:
            raise InputError(f"cross-validation fold {fold} is empty; use fewer folds")
        prepared = prepare_training_data(dataset.features[train_rows], dataset.targets[train_rows],
                                         dataset.emotions[train_rows], preparation, config,
                                         seeds["resampling"] + fold)
        validation = prepared.scaler.transform(dataset.features[validation_rows]).astype(np.float32)
        predictions = np.empty((len(candidates), validation_rows.size, 3))
        for coordinate in range(3):
            columns = list(prepared.feature_indices[coordinate])
            matrix = _quantile_matrix(prepared.features[:, columns], prepared.targets[:, coordinate], config)
            validation_columns = np.ascontiguousarray(validation[:, columns])
            for number, hyperparameters in enumerate(candidates):
                booster = _train_booster(matrix, hyperparameters, config, seeds["xgboost"])
                predictions[number, :, coordinate] = booster.inplace_predict(validation_columns)
            del matrix
        predictions = np.clip(predictions, -1.0, 1.0)
        for number in range(len(candidates)):
            metrics = evaluate_predictions(predictions[number], dataset.targets[validation_rows],
                                           dataset.clip_ids[validation_rows])
            per_candidate[number]["rows"].append(metrics["rows"])
            per_candidate[number]["clips"].append(metrics["clips"])
        log(f"    fold {fold + 1}/{len(set(folds.values()))} done")
    results = []
    for entry in per_candidate:
        result = {"cv_rows": _mean_metrics(entry["rows"]), "cv_clips": _mean_metrics(entry["clips"]),
                  "fold_mae": {name: [fold[f"mae_{name}"] for fold in entry["rows"]] for name in PAD_NAMES}}
        results.append(result)
    return results


def _mean_metrics(per_fold: Sequence[Mapping]) -> dict:
    keys = [key for key in per_fold[0] if key != "num"]
    return {key: float(np.mean([fold[key] for fold in per_fold])) for key in keys}


def experiment_plan(plan: str, windows: Sequence[int]) -> list[Preparation]:
    """The pipelines to compare: one step at a time, or every combination (thesis §5.3).

    "all" is the thesis's 12 combinations of balancing, outlier removal and feature
    subsets per window, plus the mirror step on each of the 4 without resampling (mirrored
    rows are real motions' features, which under-sampling would discard again and SMOTE
    would interpolate).  "one-at-a-time" is standardisation alone and with the mirror for
    every window, and each thesis step alone for the first window.
    """
    if plan == "none":
        return []
    if plan == "all":
        plans = []
        for window in windows:
            plans += [Preparation(balancing=balancing, remove_outliers=outliers, feature_subsets=subsets,
                                  window_frames=window)
                      for balancing in BALANCING_CHOICES for outliers in (False, True) for subsets in (False, True)]
            plans += [Preparation(mirror=True, remove_outliers=outliers, feature_subsets=subsets,
                                  window_frames=window)
                      for outliers in (False, True) for subsets in (False, True)]
        return plans
    plans = []
    for window in windows:
        base = Preparation(window_frames=window)
        plans += [base, dataclasses.replace(base, mirror=True)]
        if window == windows[0]:
            plans += [dataclasses.replace(base, balancing="undersample"),
                      dataclasses.replace(base, balancing="smote"),
                      dataclasses.replace(base, remove_outliers=True),
                      dataclasses.replace(base, feature_subsets=True)]
    return plans


def run_experiments(datasets: Mapping[int, LmaDataset], folds: Mapping[str, int],
                    config: ClassifierTrainingConfig,
                    log: Callable[[str], None] = print) -> list[dict]:
    """Score every pipeline of the config's experiment plan by clip-grouped CV (default hyper-parameters).

    ``datasets`` maps window length -> dataset, the main one first.
    """
    rows = []
    for preparation in experiment_plan(config.experiments, list(datasets)):
        log(f"  experiment: {preparation.name}")
        start = time.perf_counter()
        [result] = cross_validate(datasets[preparation.window_frames], folds, preparation,
                                  [TABLE_5_3_DEFAULTS], config, log=log)
        rows.append({"preparation": dataclasses.asdict(preparation), "name": preparation.name,
                     "cv_rows": result["cv_rows"], "cv_clips": result["cv_clips"],
                     "seconds": round(time.perf_counter() - start, 1)})
    return rows


def best_experiment(rows: Sequence[Mapping]) -> Preparation:
    """The pipeline with the lowest CV clip-level MAE averaged over P, A, D.

    Clip level, not row level: a 15-frame row averages three times as many frames as a
    5-frame row, so row errors of the two window lengths measure different things, while
    every pipeline predicts the same validation clips.  It is also what the classifier
    finally reports (Algorithm 4.2 per motion).
    """
    best = min(rows, key=lambda row: row["cv_clips"]["mae_mean"])
    return Preparation(**best["preparation"])


def random_search(dataset: LmaDataset, folds: Mapping[str, int], preparation: Preparation,
                  config: ClassifierTrainingConfig,
                  log: Callable[[str], None] = print) -> dict:
    """Random-search K-fold CV over Table 5.3; the best draw for each coordinate by CV MAE
    (clip or row level, ``config.search_level``)."""
    candidates = draw_hyperparameters(config.num_draws, _seeds(config.seed)["draws"])
    results = cross_validate(dataset, folds, preparation, candidates, config, log=log)
    draws = [{"hyperparameters": dict(params), **result} for params, result in zip(candidates, results)]
    best = {}
    for name in PAD_NAMES:
        level = f"cv_{config.search_level}"
        number = int(np.argmin([draw[level][f"mae_{name}"] for draw in draws]))
        best[name] = {"draw": number, "hyperparameters": dict(candidates[number]),
                      "cv_mae": draws[number][level][f"mae_{name}"]}
    return {"draws": draws, "best": best}


def row_split_metrics(dataset: LmaDataset, preparation: Preparation, hyperparameters: Sequence[Mapping],
                      config: ClassifierTrainingConfig) -> dict:
    """The thesis's split: rows shuffled 80/20 regardless of clip (leaks neighbouring windows)."""
    from sklearn.model_selection import train_test_split

    rows = np.arange(dataset.num_rows)
    train, test = train_test_split(rows, test_size=config.test_fraction, random_state=_seeds(config.seed)["row_split"])
    regressor = fit_pad_regressor(dataset.features[train], dataset.targets[train], dataset.emotions[train],
                                  dataset.feature_names, preparation, hyperparameters, config)
    metrics = regression_metrics(regressor.predict(dataset.features[test]), dataset.targets[test])
    metrics["num_train_rows"] = int(train.size)
    return metrics


# ---------------------------------------------------------------------------
# Figures (thesis Figures 5.4 and 5.5) and the confusion matrix
# ---------------------------------------------------------------------------

def plot_sorted_predictions(predictions: np.ndarray, targets: np.ndarray, path: str | os.PathLike,
                            seed: int, num_samples: int = 100) -> None:
    """Figure 5.4: predicted and true P, A, D of ``num_samples`` random test rows, sorted by true value."""
    plt = reports.pyplot()
    rng = np.random.default_rng(seed)
    rows = rng.choice(targets.shape[0], size=min(num_samples, targets.shape[0]), replace=False)
    figure, axes = plt.subplots(1, 3, figsize=(15, 4), constrained_layout=True)
    for coordinate, (axis, name) in enumerate(zip(axes, PAD_NAMES)):
        order = rows[np.argsort(targets[rows, coordinate], kind="stable")]
        axis.plot(targets[order, coordinate], label="true", color="black", linewidth=2)
        axis.plot(predictions[order, coordinate], label="predicted", color="tab:orange", linewidth=1.2)
        axis.set_title(name.capitalize())
        axis.set_xlabel("test sample (sorted by true value)")
        axis.set_ylim(-1.05, 1.05)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("coordinate value")
    axes[0].legend(loc="upper left")
    figure.suptitle(f"Predicted vs true PAD of {rows.size} random held-out feature sets (clip split)")
    reports.save_figure(figure, path)


def plot_pad_space(predictions: np.ndarray, emotions: np.ndarray, label_pad: np.ndarray,
                   path: str | os.PathLike, seed: int, num_samples: int = 1000) -> None:
    """Figure 5.5: predicted PAD of random test rows, coloured by true emotion (3 planes + 3-D)."""
    plt = reports.pyplot()
    rng = np.random.default_rng(seed)
    rows = rng.choice(predictions.shape[0], size=min(num_samples, predictions.shape[0]), replace=False)
    names = sorted(set(emotions[rows].tolist()))
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(names), 2)))
    figure = plt.figure(figsize=(19, 4.8), constrained_layout=True)
    grid = figure.add_gridspec(1, 4, width_ratios=(1, 1, 1, 1.5))
    pairs = [(0, 1), (0, 2), (1, 2)]
    for panel, (first, second) in enumerate(pairs):
        axis = figure.add_subplot(grid[0, panel])
        for name, colour in zip(names, colours):
            chosen = rows[emotions[rows] == name]
            axis.scatter(predictions[chosen, first], predictions[chosen, second], s=6, color=colour, alpha=0.6)
            label = label_pad[chosen[0]]
            axis.scatter(label[first], label[second], marker="x", s=50, color="black", linewidths=1)
        axis.set_xlabel(PAD_NAMES[first].capitalize())
        axis.set_ylabel(PAD_NAMES[second].capitalize())
        axis.set_xlim(-1, 1)
        axis.set_ylim(-1, 1)
        axis.grid(alpha=0.3)
    axis3d = figure.add_subplot(grid[0, 3], projection="3d")
    for name, colour in zip(names, colours):
        chosen = rows[emotions[rows] == name]
        axis3d.scatter(*predictions[chosen].T, s=4, color=colour, alpha=0.6, label=name)
    axis3d.set_xlabel("P")
    axis3d.set_ylabel("A")
    axis3d.set_zlabel("D")
    axis3d.set_xlim(-1, 1)
    axis3d.set_ylim(-1, 1)
    axis3d.set_zlim(-1, 1)
    figure.legend(*axis3d.get_legend_handles_labels(), loc="outside right center", markerscale=3, fontsize=8)
    figure.suptitle(f"Predicted PAD of {rows.size} random held-out feature sets, coloured by true emotion "
                    "(x = label)")
    reports.save_figure(figure, path)


def plot_confusion(confusion: Mapping, path: str | os.PathLike, title: str) -> None:
    """Nearest-emotion confusion matrix: rows = preset nearest the label, columns = nearest the prediction."""
    plt = reports.pyplot()
    counts = np.asarray(confusion["counts"])
    labels = confusion["labels"]
    figure, axis = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    axis.imshow(counts, cmap="Blues")
    axis.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
    axis.set_yticks(range(len(labels)), labels)
    axis.set_xlabel("nearest preset to the predicted PAD")
    axis.set_ylabel("nearest preset to the label PAD")
    threshold = counts.max() / 2 if counts.size else 0
    for (row, column), count in np.ndenumerate(counts):
        if count:
            axis.text(column, row, str(count), ha="center", va="center",
                      color="white" if count > threshold else "black", fontsize=9)
    axis.set_title(title)
    reports.save_figure(figure, path)


# ---------------------------------------------------------------------------
# The whole run
# ---------------------------------------------------------------------------

FIGURE_FILES = {
    "figure_5_4": "classifier_fig5_4_sorted_predictions.png",
    "figure_5_5": "classifier_fig5_5_pad_space.png",
    "confusion": "classifier_confusion_clips.png",
}
REPORT_FILE = "classifier_report.json"
RESULTS_FILE = "classifier_results.md"


def train_classifier(data_path: str | os.PathLike, model_dir: str | os.PathLike,
                     docs_dir: str | os.PathLike | None, config: ClassifierTrainingConfig,
                     data_15_path: str | os.PathLike | None = None,
                     log: Callable[[str], None] = print, command: str = "") -> dict:
    """Run the whole training procedure of the module docstring; returns the report written.

    Args:
        data_path: the 5-frame-window dataset (``data/lma_dataset.csv.gz``).
        model_dir: output model folder (``models/classifier``).
        docs_dir: where the report, results table and figures go (``docs``); None skips them.
        config: the run's configuration.
        data_15_path: the same clips extracted with 15-frame windows, for that experiment.
        command: the command line that started the run, recorded in the report.
    """
    seeds = _seeds(config.seed)
    timings: dict[str, float] = {}
    started = time.perf_counter()
    dataset = load_lma_dataset(data_path, core_only=config.core_only)
    datasets = {dataset.window_frames: dataset}
    if data_15_path is not None:
        other = load_lma_dataset(data_15_path, core_only=config.core_only)
        if other.window_frames == dataset.window_frames:
            raise InputError(f"has {other.window_frames}-frame windows like --data; expected another "
                             "window length", other.source)
        datasets[other.window_frames] = other
    log(f"dataset: {dataset.num_rows} feature sets from {np.unique(dataset.clip_ids).size} clips "
        f"({dataset.source})")

    clips, strata = dataset.clip_table()
    train_clips, test_clips = split_clips(clips, strata, config.test_fraction, seeds["test_split"])
    train_strata = strata[np.isin(clips, train_clips)]
    log(f"held-out test clips: {test_clips.size} of {clips.size}")
    for other in datasets.values():
        if not set(np.unique(other.clip_ids)) <= set(clips.tolist()):
            raise InputError("has clips the main dataset lacks; build both from the same clips",
                             other.source)
    train_sets = {window: other.subset(other.rows_of_clips(train_clips)) for window, other in datasets.items()}

    experiments: list[dict] = []
    preparation = config.preparation
    if preparation.window_frames not in datasets:
        preparation = dataclasses.replace(preparation, window_frames=dataset.window_frames)
    if config.experiments != "none":
        log(f"data-preparation experiments ({config.experiments}, {config.experiment_folds}-fold clip-grouped CV)")
        start = time.perf_counter()
        experiment_folds = clip_folds(train_clips, train_strata, config.experiment_folds, seeds["folds"])
        experiments = run_experiments(train_sets, experiment_folds, config, log=log)
        preparation = best_experiment(experiments)
        timings["experiments_seconds"] = round(time.perf_counter() - start, 1)
        log(f"best preparation by CV: {preparation.name}")

    log(f"random search: {config.num_draws} draws x {config.num_folds}-fold clip-grouped CV x 3 coordinates")
    start = time.perf_counter()
    search_folds = clip_folds(train_clips, train_strata, config.num_folds, seeds["folds"])
    search = random_search(train_sets[preparation.window_frames], search_folds, preparation, config, log=log)
    timings["search_seconds"] = round(time.perf_counter() - start, 1)
    hyperparameters = [search["best"][name]["hyperparameters"] for name in PAD_NAMES]
    for name in PAD_NAMES:
        log(f"  {name}: draw {search['best'][name]['draw']} CV MAE {search['best'][name]['cv_mae']:.4f} "
            f"{search['best'][name]['hyperparameters']}")

    log("final fit on all training clips; evaluation on the held-out clips")
    start = time.perf_counter()
    chosen = datasets[preparation.window_frames]
    train, test = chosen.subset(chosen.rows_of_clips(train_clips)), chosen.subset(chosen.rows_of_clips(test_clips))
    regressor = fit_pad_regressor(train.features, train.targets, train.emotions, train.feature_names,
                                  preparation, hyperparameters, config)
    timings["final_fit_seconds"] = round(time.perf_counter() - start, 1)
    test_predictions = regressor.predict(test.features)
    clip_split = evaluate_predictions(test_predictions, test.targets, test.clip_ids)
    clip_names, clip_final, clip_labels = clip_predictions(test_predictions, test.targets, test.clip_ids)
    emotion_of_clip = dict(zip(test.clip_ids.tolist(), test.emotions.tolist()))
    clip_emotions = np.array([emotion_of_clip[name] for name in clip_names.tolist()])
    confusion_clips = confusion_matrix(nearest_presets(clip_labels), nearest_presets(clip_final))
    per_emotion = per_emotion_metrics(clip_final, clip_labels, clip_emotions)
    confusion_rows = confusion_matrix(nearest_presets(test.targets), nearest_presets(test_predictions))

    log("thesis row split (random 80/20 rows, leaks windows of a clip across the split)")
    start = time.perf_counter()
    row_split = row_split_metrics(chosen, preparation, hyperparameters, config)
    timings["row_split_seconds"] = round(time.perf_counter() - start, 1)
    timings["total_seconds"] = round(time.perf_counter() - started, 1)

    # Diagnostic only (the classifier outputs Algorithm 4.2): how other per-clip
    # aggregates of the same window predictions would score.
    aggregates = {}
    for name, aggregate in (("mean", np.mean), ("median", np.median)):
        per_clip = np.stack([aggregate(test_predictions[test.clip_ids == clip], axis=0) for clip in clip_names])
        aggregates[name] = regression_metrics(per_clip, clip_labels)
    metrics = {
        "clip_split": {"test_rows": clip_split["rows"], "test_clips": clip_split["clips"],
                       "test_clips_other_aggregates": aggregates,
                       "num_train_clips": int(train_clips.size), "num_test_clips": int(test_clips.size),
                       "num_train_rows": train.num_rows, "num_test_rows": test.num_rows,
                       "test_clips_per_emotion": per_emotion},
        "row_split": row_split,
        "search_cv_mae": {name: search["best"][name]["cv_mae"] for name in PAD_NAMES},
    }
    lma_config = _lma_config_json(chosen.source)  # the runtime must extract windows like the chosen data
    run_config = {"training": config.to_json(), "chosen_preparation": dataclasses.asdict(preparation),
                  "hyperparameters": dict(zip(PAD_NAMES, hyperparameters))}
    manifest = save_pad_regressor(
        regressor, model_dir, config=run_config, metrics=metrics,
        data={**artifacts.BANDAI_NAMCO_DATA_SOURCE, "training_file": Path(chosen.source).name,
              "sha256": artifacts.sha256_of_file(chosen.source),
              "training_clips": int(train_clips.size), "training_rows": train.num_rows},
        extra={"lma_config": lma_config, "batch_size": config.batch_size,
               "test_clips": test_clips.tolist()})
    log(f"model written to {model_dir} ({sum(f['bytes'] for f in manifest['files'].values()) / 1e6:.2f} MB)")

    report = {"command": command, "config": config.to_json(), "seeds": seeds, "timings": timings,
              "dataset": {"source": dataset.source, "num_rows": dataset.num_rows, "num_clips": int(clips.size),
                          "windows": sorted(datasets)},
              "experiments": experiments, "chosen_preparation": dataclasses.asdict(preparation),
              "search": {"best": search["best"],
                         "draws": [{"hyperparameters": draw["hyperparameters"], "cv_rows": draw["cv_rows"],
                                    "cv_clips": draw["cv_clips"]} for draw in search["draws"]]},
              "metrics": metrics, "confusion_clips": confusion_clips, "confusion_rows": confusion_rows,
              "model_dir": str(model_dir), "model_bytes": sum(f["bytes"] for f in manifest["files"].values())}
    if docs_dir is not None:
        docs_dir = Path(docs_dir)
        figures = docs_dir / "figures"
        plot_sorted_predictions(test_predictions, test.targets, figures / FIGURE_FILES["figure_5_4"], seeds["figures"])
        plot_pad_space(test_predictions, test.emotions, test.targets, figures / FIGURE_FILES["figure_5_5"],
                       seeds["figures"])
        plot_confusion(confusion_clips, figures / FIGURE_FILES["confusion"],
                       f"Nearest emotion of {test_clips.size} held-out clips "
                       f"(accuracy {clip_split['clips']['nearest_emotion_accuracy']:.1%})")
        reports.write_report(docs_dir, report, REPORT_FILE, RESULTS_FILE, results_markdown, log)
    return report


def _lma_config_json(dataset_path: str) -> dict:
    """The LMA extraction config of the training data, as the runtime must use it."""
    config = dataset_lma_config(dataset_path)
    # Labels and output files are per-run extraction details, not how features are computed.
    config = dataclasses.replace(config, label=None, append_to_outfile=False, outfile=None,
                                 write_mocap=False, write_mocap_file=None)
    return config.to_dict()


# ---------------------------------------------------------------------------
# Results table (Markdown)
# ---------------------------------------------------------------------------

THESIS_RESULTS = {
    "row_split_mae": (0.02, 0.06, 0.03), "row_split_mse": (0.002, 0.013, 0.004),
    "animation_split_mae": (0.02, 0.07, 0.05), "animation_split_mse": (0.01, 0.025, 0.02),
}
"""Thesis §5.3's reported test results (P, A, D)."""


def results_markdown(report: Mapping) -> str:
    """The tables of docs/classifier_results.md from a training report."""
    metrics = report["metrics"]
    rows, clips, row_split = metrics["clip_split"]["test_rows"], metrics["clip_split"]["test_clips"], metrics["row_split"]

    def triple(values: Mapping, kind: str) -> str:
        return " / ".join(f"{values[f'{kind}_{name}']:.3f}" for name in PAD_NAMES)

    lines = [
        "# Classifier results (generated by `python -m eemc train classifier`)",
        "",
        f"Command: `{report['command']}`" if report.get("command") else "",
        "",
        f"Dataset: {report['dataset']['num_rows']} feature sets, {report['dataset']['num_clips']} clips; "
        f"held-out test: {metrics['clip_split']['num_test_clips']} clips "
        f"({metrics['clip_split']['num_test_rows']} feature sets).",
        "",
        "## Test results, P / A / D",
        "",
        "| split | MAE | MSE | nearest-emotion accuracy |",
        "| --- | --- | --- | --- |",
        f"| thesis, row split | {' / '.join(map(str, THESIS_RESULTS['row_split_mae']))} | "
        f"{' / '.join(map(str, THESIS_RESULTS['row_split_mse']))} | – |",
        f"| thesis, animation split | {' / '.join(map(str, THESIS_RESULTS['animation_split_mae']))} | "
        f"{' / '.join(map(str, THESIS_RESULTS['animation_split_mse']))} | – |",
        f"| ours, row split (random 80/20 rows, leaky) | {triple(row_split, 'mae')} | {triple(row_split, 'mse')} | "
        f"{row_split['nearest_emotion_accuracy']:.1%} (rows) |",
        f"| ours, clip split, per feature set | {triple(rows, 'mae')} | {triple(rows, 'mse')} | "
        f"{rows['nearest_emotion_accuracy']:.1%} (rows) |",
        f"| ours, clip split, per clip (Algorithm 4.2) | {triple(clips, 'mae')} | {triple(clips, 'mse')} | "
        f"{clips['nearest_emotion_accuracy']:.1%} ({clips['num']} clips) |",
        "",
    ]
    if report["experiments"]:
        lines += ["## Data-preparation experiments (clip-grouped CV on the training clips, default "
                  "hyper-parameters)", "",
                  "| pipeline | CV MAE P / A / D (rows) | mean | CV MAE P / A / D (clips) | clip nearest-emotion acc. | seconds |",
                  "| --- | --- | --- | --- | --- | --- |"]
        chosen = report["chosen_preparation"]
        for row in report["experiments"]:
            mark = " **(chosen)**" if row["preparation"] == chosen else ""
            lines.append(f"| {row['name']}{mark} | {triple(row['cv_rows'], 'mae')} | {row['cv_rows']['mae_mean']:.4f} | "
                         f"{triple(row['cv_clips'], 'mae')} | {row['cv_clips']['nearest_emotion_accuracy']:.1%} | "
                         f"{row['seconds']} |")
        lines.append("")
    per_emotion = metrics["clip_split"].get("test_clips_per_emotion", {})
    if per_emotion:
        lines += ["## Held-out clips per emotion (Algorithm 4.2 per clip)", "",
                  "| emotion | clips | MAE P / A / D | nearest-emotion accuracy |", "| --- | --- | --- | --- |"]
        for name, values in per_emotion.items():
            lines.append(f"| {name} | {values['num']} | {triple(values, 'mae')} | "
                         f"{values['nearest_emotion_accuracy']:.0%} |")
        lines.append("")
    best = report["search"]["best"]
    lines += ["## Random search (Table 5.3 grid)", "",
              f"{report['config']['num_draws']} draws x {report['config']['num_folds']}-fold clip-grouped CV, "
              f"{report['timings'].get('search_seconds', 0):.0f} s on this machine; each coordinate takes "
              f"the draw with the lowest CV MAE of the "
              f"{'clips (Algorithm 4.2)' if report['config'].get('search_level', 'rows') == 'clips' else 'feature sets'}.",
              "", "| coordinate | draw | CV MAE, clips | CV MAE, feature sets | hyper-parameters |",
              "| --- | --- | --- | --- | --- |"]
    for name in PAD_NAMES:
        params = ", ".join(f"{key}={value}" for key, value in best[name]["hyperparameters"].items())
        draw = report["search"]["draws"][best[name]["draw"]]
        lines.append(f"| {name} | {best[name]['draw']} | {draw['cv_clips'][f'mae_{name}']:.4f} | "
                     f"{draw['cv_rows'][f'mae_{name}']:.4f} | {params} |")
    lines += ["", "## Timings (seconds)", "",
              ", ".join(f"{key.replace('_seconds', '')} {value}" for key, value in report["timings"].items()), ""]
    return "\n".join(line for line in lines) + "\n"

"""Training the LMA -> PAD regressors (thesis §5.3), without leakage between clips.

Glossary as in :mod:`eemc.lma_dataset`.  The pieces of one fit (configuration, data
preparation, XGBoost, metrics) are in :mod:`eemc.classifier_fitting`; this module
runs them in five stages, each returning a frozen result, which
:func:`train_classifier` chains:

1. **Plan** (:func:`plan_classifier`): held-out clips.  20% of the clips (stratified by
   dataset and emotion) are set aside as the test set; no window of a test clip is ever
   used for fitting, scaling, choosing a preparation or choosing hyper-parameters.  The
   thesis split rows at random instead, which puts neighbouring windows of one clip on
   both sides; that split is also reported (:func:`row_split_metrics`) to show the gap.
2. **Search** (:func:`search_classifier`).  First the data-preparation experiments
   (thesis §5.3): standardisation alone, random under-sampling, SMOTE, z-score outlier
   removal, per-coordinate feature subsets and 15- instead of 5-frame windows, each
   scored by clip-grouped K-fold CV on the training clips with Table 5.3's default
   hyper-parameters.  Every step is fit on the training folds only and applied to
   training rows only (validation rows are only standardised).  The best pipeline is the
   one with the lowest mean clip-level CV MAE (:func:`best_experiment` says why clip
   level).  Then the random search (thesis: "Random Search 10-Fold Cross Validation")
   over :data:`eemc.classifier_fitting.TABLE_5_3_GRID` with clip-grouped folds; each
   coordinate gets the draw with its lowest CV MAE per feature set (the thesis's
   criterion; within one window length it is a steadier estimate than the fewer
   clip-level errors).
3. **Fit** (:func:`fit_classifier`) of the three regressors on all training clips with
   the chosen pipeline and hyper-parameters.
4. **Evaluate** (:func:`evaluate_classifier`) on the held-out clips per row and per clip
   (a clip's prediction is Algorithm 4.2's final prediction over its windows), with
   nearest-emotion accuracy over the ten presets and its confusion matrix, and the
   thesis's row split.
5. **Save** (:func:`save_classifier`): the model folder
   (:func:`eemc.classifier.save_pad_regressor`).

The JSON report, the Markdown results table and Figures 5.4 / 5.5 are the reports
layer's (:mod:`eemc.results.classifier_report`), written from the
:class:`ClassifierTrainingResult`; ``python -m eemc train classifier`` runs both.

All randomness comes from ``ClassifierTrainingConfig.seed`` through
:func:`eemc.classifier_fitting.run_seeds`.
"""
from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from eemc import artifacts
from eemc.classifier import PAD_NAMES, PadRegressor, save_pad_regressor
from eemc.classifier_fitting import (BALANCING_CHOICES, TABLE_5_3_DEFAULTS, ClassifierTrainingConfig,
                                     Preparation, clip_predictions, confusion_matrix,
                                     draw_hyperparameters, evaluate_predictions, fit_pad_regressor,
                                     nearest_presets, per_emotion_metrics, prepare_training_data,
                                     quantile_matrix, regression_metrics, run_seeds, train_booster)
from eemc.errors import InputError
from eemc.lma_dataset import (LmaDataset, clip_folds, dataset_lma_config, fold_rows, load_lma_dataset,
                              split_clips)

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
    seeds = run_seeds(config.seed)
    per_candidate = [{"rows": [], "clips": []} for _ in candidates]
    for fold, (train_rows, validation_rows) in enumerate(fold_rows(dataset, folds)):
        if train_rows.size == 0 or validation_rows.size == 0:
            raise InputError(f"cross-validation fold {fold} is empty; use fewer folds")
        prepared = prepare_training_data(dataset.features[train_rows], dataset.targets[train_rows],
                                         dataset.emotions[train_rows], preparation, config,
                                         seeds["resampling"] + fold, feature_names=dataset.feature_names)
        validation = prepared.scaler.transform(dataset.features[validation_rows]).astype(np.float32)
        predictions = np.empty((len(candidates), validation_rows.size, 3))
        for coordinate in range(3):
            columns = list(prepared.feature_indices[coordinate])
            matrix = quantile_matrix(prepared.features[:, columns], prepared.targets[:, coordinate], config)
            validation_columns = np.ascontiguousarray(validation[:, columns])
            for number, hyperparameters in enumerate(candidates):
                booster = train_booster(matrix, hyperparameters, config, seeds["xgboost"])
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
    candidates = draw_hyperparameters(config.num_draws, run_seeds(config.seed)["draws"])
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
    train, test = train_test_split(rows, test_size=config.test_fraction,
                                   random_state=run_seeds(config.seed)["row_split"])
    regressor = fit_pad_regressor(dataset.features[train], dataset.targets[train], dataset.emotions[train],
                                  dataset.feature_names, preparation, hyperparameters, config)
    metrics = regression_metrics(regressor.predict(dataset.features[test]), dataset.targets[test])
    metrics["num_train_rows"] = int(train.size)
    return metrics


# ---------------------------------------------------------------------------
# The stages: plan, search, fit, evaluate, save
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ClassifierPlan:
    """Stage 1: the datasets and the split of their clips."""

    seeds: Mapping[str, int]
    """:func:`eemc.classifier_fitting.run_seeds` of the config's seed."""
    dataset: LmaDataset
    """The main dataset (``--data``)."""
    datasets: Mapping[int, LmaDataset]
    """Window length (frames) -> dataset of the same clips, the main one first."""
    clips: np.ndarray
    """(C,) every clip id of the main dataset, sorted."""
    train_clips: np.ndarray
    """(C_train,) sorted."""
    test_clips: np.ndarray
    """(C_test,) sorted; never fit, scaled or searched on."""
    train_strata: np.ndarray
    """(C_train,) "dataset:emotion" of each training clip, what folds are stratified by."""
    train_sets: Mapping[int, LmaDataset]
    """Window length -> the rows of the training clips."""


@dataclass(frozen=True, eq=False)
class ClassifierSearch:
    """Stage 2: the data-preparation experiments and the random search."""

    experiments: tuple[dict, ...]
    """One row per pipeline of :func:`run_experiments`; empty with ``experiments="none"``."""
    preparation: Preparation
    """The chosen pipeline."""
    search: Mapping
    """:func:`random_search`'s ``{"draws", "best"}``."""
    hyperparameters: tuple[dict, dict, dict]
    """The chosen draw of each coordinate, PAD order."""
    timings: Mapping[str, float]
    """``experiments_seconds`` (when run) and ``search_seconds``."""


@dataclass(frozen=True, eq=False)
class FittedClassifier:
    """Stage 3: the regressors fit on every training clip."""

    regressor: PadRegressor
    chosen: LmaDataset
    """The dataset of the chosen window length (every clip)."""
    train: LmaDataset
    """``chosen``'s rows of the training clips."""
    test: LmaDataset
    """``chosen``'s rows of the held-out clips."""
    seconds: float


@dataclass(frozen=True, eq=False)
class ClassifierEvaluation:
    """Stage 4: the fitted regressors on the held-out clips, and the thesis's row split."""

    test_predictions: np.ndarray
    """(N_test, 3) PAD of each held-out row."""
    metrics: Mapping
    """``clip_split``, ``row_split`` and ``search_cv_mae``, as saved in the manifest."""
    confusion_clips: Mapping
    """Nearest-emotion :func:`confusion_matrix` of the held-out clips (Algorithm 4.2 per clip)."""
    confusion_rows: Mapping
    """The same per held-out row."""
    row_split_seconds: float


@dataclass(frozen=True, eq=False)
class SavedClassifier:
    """Stage 5: the model folder written."""

    folder: Path
    manifest: Mapping
    num_bytes: int
    """Size of the model's payload files."""


@dataclass(frozen=True, eq=False)
class ClassifierTrainingResult:
    """A whole run: every stage's result and the run's report (what the report files hold)."""

    report: Mapping
    plan: ClassifierPlan
    searched: ClassifierSearch
    fitted: FittedClassifier
    evaluation: ClassifierEvaluation
    saved: SavedClassifier


def plan_classifier(data_path: str | os.PathLike, config: ClassifierTrainingConfig,
                    data_15_path: str | os.PathLike | None = None,
                    log: Callable[[str], None] = print) -> ClassifierPlan:
    """Load the dataset(s) and hold out the test clips (stage 1)."""
    seeds = run_seeds(config.seed)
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
    return ClassifierPlan(seeds=seeds, dataset=dataset, datasets=datasets, clips=clips, train_clips=train_clips,
                          test_clips=test_clips, train_strata=train_strata, train_sets=train_sets)


def search_classifier(plan: ClassifierPlan, config: ClassifierTrainingConfig,
                      log: Callable[[str], None] = print) -> ClassifierSearch:
    """Choose the preparation (experiments) and the hyper-parameters (random search) by
    clip-grouped CV on the training clips (stage 2)."""
    timings: dict[str, float] = {}
    experiments: list[dict] = []
    preparation = config.preparation
    if preparation.window_frames not in plan.datasets:
        preparation = dataclasses.replace(preparation, window_frames=plan.dataset.window_frames)
    if config.experiments != "none":
        log(f"data-preparation experiments ({config.experiments}, {config.experiment_folds}-fold clip-grouped CV)")
        start = time.perf_counter()
        experiment_folds = clip_folds(plan.train_clips, plan.train_strata, config.experiment_folds,
                                      plan.seeds["folds"])
        experiments = run_experiments(plan.train_sets, experiment_folds, config, log=log)
        preparation = best_experiment(experiments)
        timings["experiments_seconds"] = round(time.perf_counter() - start, 1)
        log(f"best preparation by CV: {preparation.name}")

    log(f"random search: {config.num_draws} draws x {config.num_folds}-fold clip-grouped CV x 3 coordinates")
    start = time.perf_counter()
    search_folds = clip_folds(plan.train_clips, plan.train_strata, config.num_folds, plan.seeds["folds"])
    search = random_search(plan.train_sets[preparation.window_frames], search_folds, preparation, config, log=log)
    timings["search_seconds"] = round(time.perf_counter() - start, 1)
    hyperparameters = tuple(search["best"][name]["hyperparameters"] for name in PAD_NAMES)
    for name in PAD_NAMES:
        log(f"  {name}: draw {search['best'][name]['draw']} CV MAE {search['best'][name]['cv_mae']:.4f} "
            f"{search['best'][name]['hyperparameters']}")
    return ClassifierSearch(experiments=tuple(experiments), preparation=preparation, search=search,
                            hyperparameters=hyperparameters, timings=timings)


def fit_classifier(plan: ClassifierPlan, searched: ClassifierSearch, config: ClassifierTrainingConfig,
                   log: Callable[[str], None] = print) -> FittedClassifier:
    """Fit the three regressors on every training clip with the search's choices (stage 3)."""
    log("final fit on all training clips; evaluation on the held-out clips")
    start = time.perf_counter()
    chosen = plan.datasets[searched.preparation.window_frames]
    train = chosen.subset(chosen.rows_of_clips(plan.train_clips))
    test = chosen.subset(chosen.rows_of_clips(plan.test_clips))
    regressor = fit_pad_regressor(train.features, train.targets, train.emotions, train.feature_names,
                                  searched.preparation, searched.hyperparameters, config)
    return FittedClassifier(regressor=regressor, chosen=chosen, train=train, test=test,
                            seconds=round(time.perf_counter() - start, 1))


def evaluate_classifier(plan: ClassifierPlan, searched: ClassifierSearch, fitted: FittedClassifier,
                        config: ClassifierTrainingConfig,
                        log: Callable[[str], None] = print) -> ClassifierEvaluation:
    """Score the fitted regressors on the held-out clips, and refit on the thesis's row split (stage 4)."""
    test = fitted.test
    test_predictions = fitted.regressor.predict(test.features)
    clip_split = evaluate_predictions(test_predictions, test.targets, test.clip_ids)
    clip_names, clip_final, clip_labels = clip_predictions(test_predictions, test.targets, test.clip_ids)
    emotion_of_clip = dict(zip(test.clip_ids.tolist(), test.emotions.tolist()))
    clip_emotions = np.array([emotion_of_clip[name] for name in clip_names.tolist()])
    confusion_clips = confusion_matrix(nearest_presets(clip_labels), nearest_presets(clip_final))
    confusion_rows = confusion_matrix(nearest_presets(test.targets), nearest_presets(test_predictions))

    log("thesis row split (random 80/20 rows, leaks windows of a clip across the split)")
    start = time.perf_counter()
    row_split = row_split_metrics(fitted.chosen, searched.preparation, searched.hyperparameters, config)
    row_split_seconds = round(time.perf_counter() - start, 1)
    metrics = {
        "clip_split": {"test_rows": clip_split["rows"], "test_clips": clip_split["clips"],
                       "test_clips_other_aggregates": _other_aggregates(test_predictions, test.clip_ids,
                                                                        clip_names, clip_labels),
                       "num_train_clips": int(plan.train_clips.size), "num_test_clips": int(plan.test_clips.size),
                       "num_train_rows": fitted.train.num_rows, "num_test_rows": test.num_rows,
                       "test_clips_per_emotion": per_emotion_metrics(clip_final, clip_labels, clip_emotions)},
        "row_split": row_split,
        "search_cv_mae": {name: searched.search["best"][name]["cv_mae"] for name in PAD_NAMES},
    }
    return ClassifierEvaluation(test_predictions=test_predictions, metrics=metrics,
                                confusion_clips=confusion_clips, confusion_rows=confusion_rows,
                                row_split_seconds=row_split_seconds)


def _other_aggregates(predictions: np.ndarray, clip_ids: np.ndarray, clip_names: np.ndarray,
                      clip_labels: np.ndarray) -> dict:
    """Diagnostic only (the classifier outputs Algorithm 4.2): how other per-clip
    aggregates of the same window predictions (N, 3) would score against the clips' labels (C, 3)."""
    aggregates = {}
    for name, aggregate in (("mean", np.mean), ("median", np.median)):
        per_clip = np.stack([aggregate(predictions[clip_ids == clip], axis=0) for clip in clip_names])
        aggregates[name] = regression_metrics(per_clip, clip_labels)
    return aggregates


def save_classifier(plan: ClassifierPlan, searched: ClassifierSearch, fitted: FittedClassifier,
                    evaluation: ClassifierEvaluation, model_dir: str | os.PathLike,
                    config: ClassifierTrainingConfig, log: Callable[[str], None] = print,
                    command: str = "") -> SavedClassifier:
    """Write the model folder, with the run's choices, metrics and data source in its manifest (stage 5);
    ``command``, the command line that started the run, goes in its ``extra`` when given."""
    chosen, train = fitted.chosen, fitted.train
    lma_config = _lma_config_json(chosen.source)  # the runtime must extract windows like the chosen data
    run_config = {"training": config.to_json(), "chosen_preparation": dataclasses.asdict(searched.preparation),
                  "hyperparameters": dict(zip(PAD_NAMES, searched.hyperparameters))}
    manifest = save_pad_regressor(
        fitted.regressor, model_dir, config=run_config, metrics=evaluation.metrics,
        data={**artifacts.BANDAI_NAMCO_DATA_SOURCE, "training_file": Path(chosen.source).name,
              "sha256": artifacts.sha256_of_file(chosen.source),
              "training_clips": int(plan.train_clips.size), "training_rows": train.num_rows},
        extra={"lma_config": lma_config, "batch_size": config.batch_size,
               "test_clips": plan.test_clips.tolist(), **({"command": command} if command else {})})
    num_bytes = sum(f["bytes"] for f in manifest["files"].values())
    log(f"model written to {model_dir} ({num_bytes / 1e6:.2f} MB)")
    return SavedClassifier(folder=Path(model_dir), manifest=manifest, num_bytes=num_bytes)


def _lma_config_json(dataset_path: str) -> dict:
    """The LMA extraction config of the training data, as the runtime must use it."""
    config = dataset_lma_config(dataset_path)
    # Labels and output files are per-run extraction details, not how features are computed.
    config = dataclasses.replace(config, label=None, append_to_outfile=False, outfile=None,
                                 write_mocap=False, write_mocap_file=None)
    return config.to_dict()


# ---------------------------------------------------------------------------
# The whole run
# ---------------------------------------------------------------------------

def train_classifier(data_path: str | os.PathLike, model_dir: str | os.PathLike,
                     config: ClassifierTrainingConfig, data_15_path: str | os.PathLike | None = None,
                     log: Callable[[str], None] = print, command: str = "") -> ClassifierTrainingResult:
    """Run the five stages of the module docstring; the model folder is written, the report returned.

    Args:
        data_path: the 5-frame-window dataset (``data/lma_dataset.csv.gz``).
        model_dir: output model folder (``models/classifier``).
        config: the run's configuration.
        data_15_path: the same clips extracted with 15-frame windows, for that experiment.
        command: the command line that started the run, recorded in the report.
    """
    started = time.perf_counter()
    plan = plan_classifier(data_path, config, data_15_path, log=log)
    searched = search_classifier(plan, config, log=log)
    fitted = fit_classifier(plan, searched, config, log=log)
    evaluation = evaluate_classifier(plan, searched, fitted, config, log=log)
    timings = {**searched.timings, "final_fit_seconds": fitted.seconds,
               "row_split_seconds": evaluation.row_split_seconds,
               "total_seconds": round(time.perf_counter() - started, 1)}
    saved = save_classifier(plan, searched, fitted, evaluation, model_dir, config, log=log, command=command)
    report = {"command": command, "config": config.to_json(), "seeds": plan.seeds, "timings": timings,
              "dataset": {"source": plan.dataset.source, "num_rows": plan.dataset.num_rows,
                          "num_clips": int(plan.clips.size), "windows": sorted(plan.datasets)},
              "experiments": list(searched.experiments),
              "chosen_preparation": dataclasses.asdict(searched.preparation),
              "search": {"best": searched.search["best"],
                         "draws": [{"hyperparameters": draw["hyperparameters"], "cv_rows": draw["cv_rows"],
                                    "cv_clips": draw["cv_clips"]} for draw in searched.search["draws"]]},
              "metrics": evaluation.metrics, "confusion_clips": evaluation.confusion_clips,
              "confusion_rows": evaluation.confusion_rows,
              "model_dir": str(model_dir), "model_bytes": saved.num_bytes}
    return ClassifierTrainingResult(report=report, plan=plan, searched=searched, fitted=fitted,
                                    evaluation=evaluation, saved=saved)

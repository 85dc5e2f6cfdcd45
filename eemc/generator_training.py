"""Training and evaluating the PAD -> LMA generators (thesis §5.4), without leakage between clips.

Glossary (as in :mod:`eemc.classifier` and :mod:`eemc.generators`): ``features`` (N, F)
raw LMA feature sets, ``standardised`` (N, F) the same through the generators' own
scaler, ``pad`` (N, 3), ``latent`` (N, 5); "row" = one feature set, "clip" = one motion
file; *relabelled PAD* = the classifier's prediction for a row (below).  F and the
features' names are the dataset's feature set (``dataset.feature_names``, which must be
the classifier's inputs): the thesis's 25 or the gait set's 49 (:data:`eemc.lma.FEATURE_SETS`).

The pieces (configuration, regressors and their random search, the Keras autoencoder)
are in :mod:`eemc.generator_fitting`.  :func:`train_generators` runs them in stages,
each returning a frozen result: :func:`plan_generators` (steps 1-2 below) once, then
for each method :func:`search_method`, :func:`fit_method`, :func:`evaluate_method` and
:func:`save_method` (steps 3-6).  What happens, in order:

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
   clip-grouped K-fold CV for each of the F regressors relabelled PAD -> standardised
   feature (each feature keeps its own draw, or one shared draw: the simplest within 2% of
   the lowest CV MAE, see ``simplicity_tolerance``), then the final fit.
4. **AutoEncoder** (§5.4.2, Figs. 5.7-5.8): Keras autoencoders F -> hidden -> 5 ->
   mirror -> F for each candidate architecture, trained on the training clips minus a
   validation part (clip-grouped) with early stopping; the lowest validation
   reconstruction loss wins.  Then the same random search and fit for 5 regressors
   relabelled PAD -> latent (the chosen encoder's codes of the training rows).  Then, only
   with ``decoder_refit`` (off by default), the **decoder refit** (ours, not the
   thesis's): a copy of the decoder, started from its weights, is trained further, with
   the same validation clips and early stopping, to map the codes the latent regressors give for the PAD the shipped classifier
   reads in each training row to that row's features.  The autoencoder's decoder inverts
   the encoder, but the regressors do not return the encoder's codes: the codes are
   heavy-tailed, the regressors' answer at a label PAD lies far from its rows'
   codes, and the decoder's curvature turns that into another emotion (the gait set's
   AutoEncoder generated Angry's PAD as features the classifier reads as Happy).  The
   refit decoder turns the regressors' answer for a PAD into the features of rows the
   classifier reads as that PAD, which is what a generator is asked for (the round trip).
   Its inputs are the classifier's own readings, not the out-of-fold relabelling the
   regressors were fit on: the readings of training rows lie near their labels, so the
   refit learns the presets the synthesis asks for, while the out-of-fold PADs spread
   them (a refit on the regressors' out-of-fold codes improved the held-out rows but not
   the label PADs).  Nothing of a held-out clip is used.  The encoder, the latent
   regressors and the thesis's structure PAD -> XGBoost -> 5 latent -> decoder stay as
   they are.  It is off by default, as the thesis; the shipped gait-set AutoEncoder was
   trained with it (its effect on the round trip and the edits: ``docs/generators.md``).
5. **Evaluation on the held-out clips**, as the thesis: per-feature MAE / MSE between
   the features generated from a row's relabelled PAD and the row's real features
   (standardised units, and raw units); the AutoEncoder's reconstruction MAE; and the
   round trip PAD -> features -> classifier -> PAD, from the held-out rows' relabelled
   PADs and from the 14 distinct label PADs of Table 5.1.
6. Model folders (:func:`eemc.generators.save_direct_generator`,
   :func:`eemc.generators.save_autoencoder_generator`), reloaded and checked against
   the in-memory generators.

The JSON report, the Markdown results table and the figures are the reports layer's
(:mod:`eemc.results.generators_report`), written from the
:class:`GeneratorTrainingResult`; ``python -m eemc train generators`` runs both.

**Why the regressors fit the median (``reg:absoluteerror``).**  Every emotion mixes
contents (walk, run, dash, sidesteps, turns), so the features of one PAD are
multi-modal: the mean of a walk and a run is neither, and the classifier reads it
as another emotion (the mean Neutral feature set is classified with arousal -0.5).
Per-feature conditional medians stay at values real motions have.  The report's
ablation compares the two losses on the same held-out clips.

All randomness comes from ``GeneratorTrainingConfig.seed`` through
:func:`eemc.generator_fitting.run_seeds`.  TensorFlow uses ``tf_threads`` threads and
runs deterministically (op determinism on).
"""
from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from eemc import artifacts
from eemc import generators as gen
from eemc.classifier import PAD_NAMES, PadRegressor, Standardizer, load_pad_regressor
from eemc.classifier_fitting import (TABLE_5_3_DEFAULTS, ClassifierTrainingConfig, Preparation, fit_pad_regressor,
                                     pad_errors)
from eemc.errors import InputError
from eemc.generator_fitting import (OBJECTIVES, GeneratorTrainingConfig, TrainingData, baseline_metrics, encode,
                                    evaluate_generator, fit_regressors, label_pads, refit_decoder, run_seeds,
                                    search_regressors, train_autoencoder, validation_split)
from eemc.lma import LMAConfig
from eemc.lma_dataset import clip_folds, fold_rows, load_lma_dataset

DEFAULT_DATA_DIR = Path(__file__).resolve().parent.parent / "data"
"""Where the classifier's training file (named in its manifest) is looked up."""


# ---------------------------------------------------------------------------
# Data, split and relabelling
# ---------------------------------------------------------------------------

def classifier_config_of(regressor: PadRegressor):
    """The classifier's training config, preparation and hyper-parameters, from its manifest."""
    config = regressor.manifest.get("config", {})
    try:
        training = dict(config["training"])
        preparation = Preparation(**config["chosen_preparation"])
        hyperparameters = [dict(config["hyperparameters"][name]) for name in PAD_NAMES]
        known = {f.name for f in dataclasses.fields(ClassifierTrainingConfig)}
        training = {key: value for key, value in training.items() if key in known and key != "preparation"}
        training_config = ClassifierTrainingConfig(**training, preparation=preparation)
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
    training_config, preparation, hyperparameters = classifier_config_of(regressor)
    training_config = dataclasses.replace(training_config, nthread=config.nthread)
    relabelled = regressor.predict(dataset.features)
    train_rows = dataset.rows_of_clips(train_clips)
    train = dataset.subset(train_rows)
    clips, strata = train.clip_table()
    folds = clip_folds(clips, strata, config.relabel_folds, run_seeds(config.seed)["relabel_folds"])
    for fold, (fit_rows, predict_rows) in enumerate(fold_rows(train, folds)):
        fold_regressor = fit_pad_regressor(train.features[fit_rows], train.targets[fit_rows],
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
# The stages: plan, then search, fit, evaluate and save each method
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class GeneratorPlan:
    """Stage 1: the classifier, its data and split, and the relabelled rows."""

    seeds: Mapping[str, int]
    """:func:`eemc.generator_fitting.run_seeds` of the config's seed."""
    classifier: PadRegressor
    """The trained classifier: relabelling, round trips, held-out clips."""
    data_path: Path
    """The dataset file, the one the classifier was trained on."""
    data: TrainingData
    relabel_seconds: float

    @property
    def train(self) -> np.ndarray:
        """(N,) bool, the training rows (not of a held-out clip)."""
        return ~self.data.is_test

    @property
    def feature_names(self) -> tuple[str, ...]:
        """The F generated features, in order: the dataset's (and the classifier's) columns."""
        return self.data.dataset.feature_names

    @property
    def train_pad(self) -> np.ndarray:
        """(N_train, 3) relabelled PAD of the training rows: the regressors' inputs."""
        return self.data.relabelled[self.train]


@dataclass(frozen=True, eq=False)
class ArchitectureChoice:
    """The autoencoder candidates trained, and the one with the lowest validation loss."""

    candidates: tuple[dict, ...]
    """:func:`eemc.generator_fitting.train_autoencoder`'s result per architecture."""
    chosen: dict
    """The candidate kept (its ``encoder`` and ``decoder`` are the Keras models)."""


@dataclass(frozen=True, eq=False)
class MethodSearch:
    """Stage 2 of one method: what its regressors predict and their random search."""

    method: str
    """"direct" or "ae"."""
    target_names: tuple[str, ...]
    """The regressors' targets: the F features (Direct) or the latent features (AutoEncoder)."""
    targets: np.ndarray
    """(N, T) every row's targets: standardised features, or the chosen encoder's latent codes."""
    search: Mapping
    """:func:`eemc.generator_fitting.search_regressors`'s result."""
    architecture: ArchitectureChoice | None
    """The AutoEncoder's architecture choice; None for Direct."""
    timings: Mapping[str, float]


@dataclass(frozen=True, eq=False)
class FittedMethod:
    """Stage 3 of one method: its regressors fit on every training row, as a generator."""

    generator: gen.Generator
    boosters: tuple
    hyperparameters: tuple[Mapping, ...]
    """The chosen draw of each regressor, in ``target_names`` order."""
    seconds: float
    decoder_difference: float | None = None
    """AutoEncoder: max |numpy decoder - Keras decoder| on 64 training codes."""
    decoder: object = None
    """AutoEncoder: the Keras decoder the generator uses (the refit copy, or the autoencoder's own)."""
    decoder_refit: Mapping | None = None
    """AutoEncoder with ``decoder_refit``: :func:`eemc.generator_fitting.refit_decoder`'s epochs and losses."""


@dataclass(frozen=True, eq=False)
class MethodEvaluation:
    """Stage 4 of one method: its metrics on the held-out clips."""

    metrics: Mapping
    """As saved in the model's manifest."""
    recovered: np.ndarray
    """(N_test, 3) the classifier's PAD of the features generated for the held-out rows."""


@dataclass(frozen=True, eq=False)
class SavedMethod:
    """Stage 5 of one method: the model folder written, reloaded and checked."""

    folder: Path
    manifest: Mapping
    num_bytes: int
    reloaded_max_difference: Mapping[str, float]
    """Decoder source ("npz", "keras") -> max |reloaded - trained| on the label PADs."""


@dataclass(frozen=True, eq=False)
class GeneratorTrainingResult:
    """A whole run: the plan, the report (what the report files hold) and the round trips."""

    report: Mapping
    plan: GeneratorPlan
    recovered: Mapping[str, np.ndarray]
    """Method -> :attr:`MethodEvaluation.recovered`."""


def plan_generators(classifier_dir: str | os.PathLike, config: GeneratorTrainingConfig,
                    data_path: str | os.PathLike | None = None,
                    log: Callable[[str], None] = print) -> GeneratorPlan:
    """Load the classifier and its dataset, split by its held-out clips and relabel (stage 1)."""
    classifier = load_pad_regressor(classifier_dir)
    data_path = classifier_data_path(classifier, data_path)
    training_config, _, _ = classifier_config_of(classifier)
    dataset = load_lma_dataset(data_path, core_only=training_config.core_only)
    if tuple(dataset.feature_names) != tuple(classifier.feature_names):
        raise InputError(f"holds {len(dataset.feature_names)} LMA features, the classifier reads "
                         f"{len(classifier.feature_names)}; the generators must use the classifier's data",
                         data_path)
    log(f"dataset: {dataset.num_rows} feature sets of {len(dataset.feature_names)} LMA features from "
        f"{np.unique(dataset.clip_ids).size} clips ({data_path})")

    log(f"relabelling with out-of-fold classifiers ({config.relabel_folds} clip-grouped folds)")
    start = time.perf_counter()
    data = prepare_training_data(dataset, classifier, config, log=log)
    relabel_seconds = round(time.perf_counter() - start, 1)
    log(f"held-out clips: {np.unique(dataset.clip_ids[data.is_test]).size} ({int(data.is_test.sum())} rows)")
    return GeneratorPlan(seeds=run_seeds(config.seed), classifier=classifier, data_path=data_path, data=data,
                         relabel_seconds=relabel_seconds)


def search_method(plan: GeneratorPlan, method: str, config: GeneratorTrainingConfig,
                  log: Callable[[str], None] = print) -> MethodSearch:
    """Direct: the random search of the F feature regressors.  AutoEncoder: the architecture
    choice, then the random search of the latent regressors (stage 2)."""
    data, train = plan.data, plan.train
    if gen.check_method(method) == "direct":
        log(f"Direct: random search, {config.num_draws} draws x {config.num_folds}-fold clip-grouped CV "
            f"x {len(plan.feature_names)} regressors ({config.search})")
        architecture, target_names, targets = None, tuple(plan.feature_names), data.standardised
        timings: dict[str, float] = {}
    else:
        start = time.perf_counter()
        architecture = choose_architecture(plan, config, log=log)
        timings = {"autoencoder_seconds": round(time.perf_counter() - start, 1)}
        target_names = tuple(f"l{i + 1}" for i in range(config.latent_dim))
        targets = encode(architecture.chosen["encoder"], data.standardised)
        log(f"AutoEncoder: random search, {config.num_draws} draws x {config.num_folds}-fold x "
            f"{config.latent_dim} latent regressors ({config.search})")
    search = search_regressors(plan.train_pad, targets[train], data.dataset.clip_ids[train],
                               data.dataset.strata[train], config, target_names, log=log)
    timings[f"{method}_search_seconds"] = search["seconds"]
    return MethodSearch(method=method, target_names=target_names, targets=targets, search=search,
                        architecture=architecture, timings=timings)


def validation_rows(plan: GeneratorPlan, config: GeneratorTrainingConfig) -> np.ndarray:
    """(N_train,) bool: the training rows of the validation clips (``config.validation_fraction``
    of each stratum's clips) that stop the autoencoders and the decoder's refit early."""
    dataset, train = plan.data.dataset, plan.train
    train_clip_ids = dataset.clip_ids[train]
    clips, first = np.unique(train_clip_ids, return_index=True)
    validation_clips = validation_split(clips, dataset.strata[train][first], config.validation_fraction,
                                        plan.seeds["validation"])
    return np.isin(train_clip_ids, validation_clips)


def choose_architecture(plan: GeneratorPlan, config: GeneratorTrainingConfig,
                        log: Callable[[str], None] = print) -> ArchitectureChoice:
    """Train every candidate autoencoder on the training clips minus validation clips
    (clip-grouped); keep the lowest validation loss."""
    train_targets = plan.data.standardised[plan.train]
    validation_mask = validation_rows(plan, config)
    fit_clips_mask = ~validation_mask
    validation_clips = np.unique(plan.data.dataset.clip_ids[plan.train][validation_mask])
    log(f"AutoEncoder: {len(config.architectures)} architectures, {int(fit_clips_mask.sum())} fit rows, "
        f"{int(validation_mask.sum())} validation rows ({validation_clips.size} clips)")
    candidates = []
    for number, hidden in enumerate(config.architectures):
        result = train_autoencoder(hidden, train_targets[fit_clips_mask], train_targets[validation_mask],
                                   config, plan.seeds["keras"] + number)
        candidates.append(result)
        log(f"  {result['name']}: validation {config.ae_loss} {result['val_loss']:.4f} (MAE {result['val_mae']:.4f}) "
            f"at epoch {result['best_epoch']}/{result['epochs_run']}, {result['seconds']:.0f} s")
    chosen = min(candidates, key=lambda c: c["val_loss"])
    log(f"  chosen: {chosen['name']}")
    return ArchitectureChoice(candidates=tuple(candidates), chosen=chosen)


def fit_method(plan: GeneratorPlan, searched: MethodSearch, config: GeneratorTrainingConfig,
               log: Callable[[str], None] = print) -> FittedMethod:
    """Fit the method's regressors on every training row with the search's draws, and for the
    AutoEncoder refit its decoder on what they give (``config.decoder_refit``) (stage 3)."""
    start = time.perf_counter()
    hyperparameters = tuple(searched.search["best"][name]["hyperparameters"] for name in searched.target_names)
    boosters = tuple(fit_regressors(plan.train_pad, searched.targets[plan.train], hyperparameters, config))
    seconds = round(time.perf_counter() - start, 1)
    if searched.architecture is None:
        generator = gen.Generator("direct", plan.feature_names, plan.data.scaler, boosters)
        return FittedMethod(generator=generator, boosters=boosters, hyperparameters=hyperparameters,
                            seconds=seconds)
    decoder, refit = searched.architecture.chosen["decoder"], None
    if config.decoder_refit:
        train = plan.train
        read = np.clip(plan.classifier.predict(plan.data.dataset.features[train]), -1.0, 1.0)
        latent = gen.Generator("ae", plan.feature_names, plan.data.scaler, boosters,
                               gen.DenseStack.from_keras(decoder)).predict_boosters(read)
        refit = refit_decoder(decoder, latent, plan.data.standardised[train], validation_rows(plan, config),
                              config, plan.seeds["refit"])
        decoder = refit.pop("decoder")
        log(f"  decoder refit on the latent regressors' codes of the classifier's readings: "
            f"validation {config.ae_loss} {refit['val_loss_before']:.4f} -> {refit['val_loss']:.4f} "
            f"at epoch {refit['best_epoch']}/{refit['epochs_run']}, {refit['seconds']:.0f} s")
    generator = gen.Generator("ae", plan.feature_names, plan.data.scaler, boosters,
                              gen.DenseStack.from_keras(decoder))
    latent = searched.targets[:64]
    difference = float(np.max(np.abs(generator.decoder(latent) - np.asarray(decoder(latent)))))
    if difference > 1e-4:
        raise RuntimeError(f"the numpy decoder differs from Keras by {difference}")
    return FittedMethod(generator=generator, boosters=boosters, hyperparameters=hyperparameters,
                        seconds=seconds, decoder_difference=difference, decoder=decoder, decoder_refit=refit)


def evaluate_method(plan: GeneratorPlan, searched: MethodSearch, fitted: FittedMethod,
                    config: GeneratorTrainingConfig) -> MethodEvaluation:
    """The generator on the held-out clips; the AutoEncoder's reconstruction and architecture
    choice; the loss ablation (stage 4)."""
    metrics = evaluate_generator(fitted.generator, plan.classifier, plan.data)
    recovered = metrics.pop("_recovered")
    if searched.architecture is not None:
        metrics["reconstruction"] = reconstruction_metrics(searched, plan.classifier, plan.data)
        chosen, candidates = searched.architecture.chosen, searched.architecture.candidates
        metrics["architecture"] = {"chosen": chosen["name"], "hidden": chosen["hidden"],
                                   "candidates": [{k: v for k, v in c.items() if k not in ("encoder", "decoder", "curve")}
                                                  for c in candidates]}
    metrics["search_cv_mae_mean"] = float(np.mean([b["cv_mae"] for b in searched.search["best"].values()]))
    if fitted.decoder_difference is not None:
        metrics["numpy_vs_keras_decoder_max_difference"] = fitted.decoder_difference
    if fitted.decoder_refit is not None:
        metrics["decoder_refit"] = dict(fitted.decoder_refit)
    if config.ablation:
        metrics["ablation"] = loss_ablation(plan, searched, fitted, config)
    return MethodEvaluation(metrics=metrics, recovered=recovered)


def reconstruction_metrics(searched: MethodSearch, classifier: PadRegressor, data: TrainingData) -> dict:
    """The chosen autoencoder's reconstruction of the held-out rows: its error (standardised
    units) and how far the classifier reads the reconstructed features from the relabelled PAD."""
    decoder = searched.architecture.chosen["decoder"]
    reconstruction = np.asarray(decoder(searched.targets[data.is_test], training=False))
    reconstruction_error = np.abs(reconstruction - data.standardised[data.is_test])
    return {"mae": float(reconstruction_error.mean()),
            "mse": float(np.mean(reconstruction_error ** 2)),
            "per_feature": dict(zip(data.dataset.feature_names, reconstruction_error.mean(axis=0).tolist())),
            "round_trip_of_reconstruction": pad_errors(
                classifier.predict(data.scaler.mean + reconstruction * data.scaler.scale),
                data.relabelled[data.is_test])}


def loss_ablation(plan: GeneratorPlan, searched: MethodSearch, fitted: FittedMethod,
                  config: GeneratorTrainingConfig) -> dict:
    """The method's held-out round trips with Table 5.3's default hyper-parameters, fit with
    the other loss and with the configured one."""
    other = next(o for o in OBJECTIVES if o != config.objective)
    ablation = {}
    for objective in (other, config.objective):
        boosters = fit_regressors(plan.train_pad, searched.targets[plan.train],
                                  [TABLE_5_3_DEFAULTS] * len(searched.target_names), config, objective=objective)
        generator = dataclasses.replace(fitted.generator, boosters=tuple(boosters))
        result = _strip_private(evaluate_generator(generator, plan.classifier, plan.data))
        result["round_trip_labels"].pop("emotions", None)
        ablation[f"{objective}, defaults"] = {key: result[key]
                                              for key in ("round_trip_heldout", "round_trip_labels")}
    return ablation


def save_method(plan: GeneratorPlan, searched: MethodSearch, fitted: FittedMethod,
                evaluation: MethodEvaluation, model_dir: str | os.PathLike, config: GeneratorTrainingConfig,
                log: Callable[[str], None] = print, command: str = "") -> SavedMethod:
    """Write the method's model folder ``model_dir/<method>``, reload it and check it (stage 5);
    ``command``, the command line that started the run, goes in the manifest's ``extra`` when given."""
    folder = Path(model_dir) / searched.method
    hyperparameters = dict(zip(searched.target_names, fitted.hyperparameters))
    common = dict(scaler=plan.data.scaler, feature_names=plan.feature_names, metrics=evaluation.metrics,
                  data=_data_block(plan.data_path, plan.classifier, plan.data))
    extra = {"test_clips": sorted(np.unique(plan.data.dataset.clip_ids[plan.data.is_test]).tolist()),
             "lma_config": LMAConfig.from_manifest(plan.classifier.manifest, "the classifier").to_dict(),
             "window_frames": plan.data.dataset.window_frames, **({"command": command} if command else {})}
    if searched.architecture is None:
        manifest = gen.save_direct_generator(
            folder, boosters=fitted.boosters, extra=extra,
            config={"training": config.to_json(), "hyperparameters": hyperparameters}, **common)
    else:
        import keras

        chosen = searched.architecture.chosen
        manifest = gen.save_autoencoder_generator(
            folder, latent_boosters=fitted.boosters, encoder=chosen["encoder"], decoder=fitted.decoder,
            config={"training": config.to_json(), "architecture": chosen["name"],
                    "hyperparameters": hyperparameters},
            extra={**extra, "keras_version": keras.__version__}, **common)
    reloaded = _check_reloaded(searched.method, folder, fitted.generator, log)
    num_bytes = sum(f["bytes"] for f in manifest["files"].values())
    return SavedMethod(folder=folder, manifest=manifest, num_bytes=num_bytes, reloaded_max_difference=reloaded)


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




# ---------------------------------------------------------------------------
# The whole run
# ---------------------------------------------------------------------------

def train_generators(classifier_dir: str | os.PathLike, model_dir: str | os.PathLike,
                     config: GeneratorTrainingConfig, data_path: str | os.PathLike | None = None,
                     log: Callable[[str], None] = print, command: str = "") -> GeneratorTrainingResult:
    """Run the stages of the module docstring; the model folders are written, the report returned.

    Args:
        classifier_dir: the trained classifier (relabelling, round trips, held-out clips).
        model_dir: the generators folder; each method goes to ``model_dir/<method>``.
        data_path: the dataset; default the classifier's training file under ``data/``.
        command: the command line that started the run, recorded in the report.
    """
    started = time.perf_counter()
    plan = plan_generators(classifier_dir, config, data_path, log=log)
    timings: dict[str, float] = {"relabel_seconds": plan.relabel_seconds}
    methods: dict[str, dict] = {}
    recovered: dict[str, np.ndarray] = {}
    for method in ("direct", "ae"):
        if method not in config.methods:
            continue
        searched = search_method(plan, method, config, log=log)
        fitted = fit_method(plan, searched, config, log=log)
        evaluation = evaluate_method(plan, searched, fitted, config)
        saved = save_method(plan, searched, fitted, evaluation, model_dir, config, log=log, command=command)
        timings.update(searched.timings)
        timings[f"{method}_fit_seconds"] = fitted.seconds
        methods[method] = _method_report(searched, evaluation, saved)
        recovered[method] = evaluation.recovered
        log(_summary(method, evaluation.metrics))
    timings["total_seconds"] = round(time.perf_counter() - started, 1)
    return GeneratorTrainingResult(report=_run_report(plan, classifier_dir, config, timings, methods, command),
                                   plan=plan, recovered=recovered)


def _method_report(searched: MethodSearch, evaluation: MethodEvaluation, saved: SavedMethod) -> dict:
    """One method's entry in the report: its metrics, search and model size."""
    if searched.architecture is None:
        return {"metrics": evaluation.metrics, "search": searched.search, "model_bytes": saved.num_bytes}
    return {"metrics": {**evaluation.metrics, "reloaded_max_difference": saved.reloaded_max_difference},
            "search": searched.search,
            "candidates_curves": [{"name": c["name"], "curve": c["curve"], "val_loss": c["val_loss"]}
                                  for c in searched.architecture.candidates],
            "model_bytes": saved.num_bytes}


def _run_report(plan: GeneratorPlan, classifier_dir: str | os.PathLike, config: GeneratorTrainingConfig,
                timings: Mapping[str, float], methods: Mapping[str, dict], command: str) -> dict:
    """The run's report: configuration, data, the classifier, baselines and each method's entry."""
    dataset, is_test, classifier = plan.data.dataset, plan.data.is_test, plan.classifier
    return {"command": command, "config": config.to_json(), "seeds": plan.seeds, "timings": timings,
            "dataset": {"source": str(plan.data_path), "num_rows": dataset.num_rows,
                        "num_clips": int(np.unique(dataset.clip_ids).size),
                        "num_train_rows": int((~is_test).sum()), "num_test_rows": int(is_test.sum()),
                        "num_test_clips": int(np.unique(dataset.clip_ids[is_test]).size),
                        "window_frames": dataset.window_frames, "feature_names": list(plan.feature_names)},
            "classifier": {"folder": str(classifier_dir), "created_utc": classifier.manifest.get("created_utc"),
                           "test_clips_metrics": classifier.manifest.get("metrics", {})
                           .get("clip_split", {}).get("test_clips")},
            "baselines": baseline_metrics(classifier, plan.data), "methods": dict(methods)}


def _summary(method: str, metrics: Mapping) -> str:
    rows, labels = metrics["round_trip_heldout"], metrics["round_trip_labels"]
    triple = lambda values: " / ".join(f"{values[f'mae_{n}']:.3f}" for n in PAD_NAMES)  # noqa: E731
    text = (f"{gen.METHOD_NAMES[method]}: held-out feature MAE {metrics['features']['mae_mean']:.3f} (std. units); "
            f"round-trip MAE P/A/D held-out rows {triple(rows)}, label PADs {triple(labels)}")
    if "reconstruction" in metrics:
        text += f"; reconstruction MAE {metrics['reconstruction']['mae']:.3f}"
    return text



"""The LMA -> PAD regressor (thesis §4.2.2, Fig. 4.2): what the runtime needs of one, and ours.

Notation as in :mod:`eemc.classifier`: ``F`` LMA features per feature set (25,
:data:`eemc.lma.FEATURE_NAMES` order), ``features`` (N, F) raw (unscaled) feature sets,
``pad`` (N, 3) Pleasure, Arousal, Dominance in [-1, 1] (:data:`PAD_NAMES`).

- :class:`PadModel` -- the protocol the runtime types against: ``predict``, ``num_features``
  and ``manifest`` (:func:`eemc.classifier.classify_motion`, :class:`eemc.classifier.EmotionClassifier`,
  the style calibration, the benchmarks).  Any object with them can replace the shipped
  model without a change to the runtime.
- :class:`Standardizer` -- per-feature mean / scale, fit on training data only, saved as JSON.
- :class:`PadRegressor` -- the shipped :class:`PadModel`: the scaler plus three XGBoost
  boosters, one per coordinate; saved and loaded through :mod:`eemc.artifacts`, never
  pickled (:func:`save_pad_regressor`, :func:`load_pad_regressor`).

:mod:`eemc.classifier` re-exports every name here: callers import them from there.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

from eemc import artifacts
from eemc.errors import InputError

PAD_NAMES: tuple[str, str, str] = ("pleasure", "arousal", "dominance")
"""Output coordinates, in order; also the payload names of the three boosters."""

MODEL_KIND = "lma_to_pad_regressors"
"""``kind`` in the classifier's manifest (see :mod:`eemc.artifacts`)."""

THESIS_MODEL_DIR = Path(__file__).resolve().parent.parent / "models" / "classifier"
"""The thesis's three XGBoost regressors (``python -m eemc train classifier`` rewrites
them; the generators are relabelled with their recipe)."""
GAIT_REGRESSORS_DIR = Path(__file__).resolve().parent.parent / "models" / "classifier_gait"
"""The thesis's recipe of three XGBoost regressors on the gait feature set: what the default
generators (``models/generators_gait``) are relabelled with."""
DEFAULT_MODEL_DIR = Path(__file__).resolve().parent.parent / "models" / "classifier_softmax"
"""The classifier the runtime reads by default: the emotion softmax on the gait feature set
(``python -m eemc train softmax-classifier`` rewrites it), which names the emotion of takes
it never saw far more often (``docs/classifier_generalisation.md``)."""

SCALER_FILE = "scaler.json"


# ---------------------------------------------------------------------------
# What the runtime needs of a model
# ---------------------------------------------------------------------------

@runtime_checkable
class PadModel(Protocol):
    """An LMA -> PAD model, as the runtime uses one.

    :class:`PadRegressor` is the shipped implementation; a model of another kind (a
    network, a linear map, a test double) needs only these three members.
    """

    @property
    def num_features(self) -> int:
        """F: LMA features per feature set the model reads (25)."""

    @property
    def manifest(self) -> dict[str, Any]:
        """The model's manifest (:mod:`eemc.artifacts`), a dict: its ``extra.lma_config`` says
        how its training features were extracted (:meth:`eemc.lma.LMAConfig.from_manifest`;
        the default settings when it has none)."""

    def predict(self, features: np.ndarray) -> np.ndarray:
        """PAD (N, 3) in [-1, 1] for raw LMA feature sets ``features`` (N, F)."""


# ---------------------------------------------------------------------------
# Standardisation
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Standardizer:
    """z = (x - mean) / scale per feature; ``mean``, ``scale`` (F,) in the features' units.

    Fit on training rows only.  A constant feature gets scale 1 (as scikit-learn's
    ``StandardScaler`` does) so it maps to 0 instead of dividing by zero.
    """

    mean: np.ndarray
    scale: np.ndarray

    def __post_init__(self) -> None:
        mean = np.array(self.mean, dtype=float)
        scale = np.array(self.scale, dtype=float)
        if mean.ndim != 1 or mean.shape != scale.shape:
            raise ValueError(f"mean {mean.shape} and scale {scale.shape} must be equal 1-D shapes")
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(scale)) and np.all(scale > 0)):
            raise ValueError("scaler mean must be finite and scale finite and positive")
        mean.setflags(write=False)
        scale.setflags(write=False)
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "scale", scale)

    @classmethod
    def fit(cls, features: np.ndarray) -> "Standardizer":
        """Fit on training features (N, F)."""
        features = np.asarray(features, dtype=float)
        if features.ndim != 2 or features.shape[0] < 1:
            raise ValueError(f"features must have shape (N, F) with N >= 1, got {features.shape}")
        scale = features.std(axis=0)
        scale = np.where(scale > 1e-12, scale, 1.0)
        return cls(mean=features.mean(axis=0), scale=scale)

    @property
    def num_features(self) -> int:
        return int(self.mean.shape[0])

    def transform(self, features: np.ndarray) -> np.ndarray:
        """Standardised copy of ``features`` (N, F)."""
        return (np.asarray(features, dtype=float) - self.mean) / self.scale

    def to_json(self) -> dict:
        return {"mean": self.mean.tolist(), "scale": self.scale.tolist()}

    @classmethod
    def from_json(cls, obj: Mapping, source: str | os.PathLike | None = None) -> "Standardizer":
        try:
            return cls(mean=np.asarray(obj["mean"], dtype=float), scale=np.asarray(obj["scale"], dtype=float))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"not a valid scaler ({exc})", source) from None


def checked_feature_sets(features: np.ndarray, num_features: int) -> np.ndarray:
    """``features`` as a float (N, F) array (one set (F,) becomes (1, F)).

    Raises:
        InputError: another number of features, or a NaN or infinite value.
    """
    features = np.asarray(features, dtype=float)
    if features.ndim == 1:
        features = features[None, :]
    if features.ndim != 2 or features.shape[1] != num_features:
        got = features.shape[-1] if features.ndim >= 1 else 0
        raise InputError(f"expected {num_features} LMA features per feature set, got {got}")
    if not np.all(np.isfinite(features)):
        raise InputError("LMA features contain a NaN or infinite value")
    return features


# ---------------------------------------------------------------------------
# The three regressors
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class PadRegressor:
    """Three XGBoost regressors on standardised LMA features (thesis Fig. 4.2).

    ``feature_indices[c]`` are the columns (of the F standardised features) that
    coordinate ``c``'s booster reads: all F normally, a subset when trained with the
    per-coordinate feature-subset preparation (thesis §5.3).
    """

    feature_names: tuple[str, ...]
    scaler: Standardizer
    boosters: tuple  # three xgboost.Booster, PAD_NAMES order
    feature_indices: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]]
    manifest: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        num_features = len(self.feature_names)
        if self.scaler.num_features != num_features:
            raise ValueError(f"scaler has {self.scaler.num_features} features, expected {num_features}")
        if len(self.boosters) != 3 or len(self.feature_indices) != 3:
            raise ValueError("a PadRegressor needs one booster and one feature list per PAD coordinate")
        for indices in self.feature_indices:
            if not indices or min(indices) < 0 or max(indices) >= num_features:
                raise ValueError(f"feature indices {indices} out of range for {num_features} features")

    @property
    def num_features(self) -> int:
        return len(self.feature_names)

    def predict(self, features: np.ndarray) -> np.ndarray:
        """PAD (N, 3) in [-1, 1] for raw LMA feature sets (N, F) (or one set, (F,))."""
        features = checked_feature_sets(features, self.num_features)
        if features.shape[0] == 0:
            return np.zeros((0, 3))
        standardised = self.scaler.transform(features).astype(np.float32)
        pad = np.empty((features.shape[0], 3))
        for coordinate, (booster, indices) in enumerate(zip(self.boosters, self.feature_indices)):
            columns = standardised if len(indices) == self.num_features else standardised[:, list(indices)]
            pad[:, coordinate] = booster.inplace_predict(np.ascontiguousarray(columns))
        # PAD is defined on [-1, 1] (thesis §4.2); trees can overshoot by a hair.
        return np.clip(pad, -1.0, 1.0)


def save_pad_regressor(regressor: PadRegressor, folder: str | os.PathLike, *, config: Mapping,
                       metrics: Mapping, data: Mapping | None = None,
                       extra: Mapping | None = None) -> dict:
    """Write ``regressor`` as a model folder (boosters ``.ubj``, scaler JSON, manifest).

    ``extra`` should carry the LMA extraction config (``extra["lma_config"]``) so the
    runtime extracts features the way the training data was extracted.
    Returns the manifest written.
    """
    with artifacts.ArtifactWriter(folder) as writer:
        for name, booster in zip(PAD_NAMES, regressor.boosters):
            writer.save_xgboost(f"{name}.ubj", booster)
        writer.save_json(SCALER_FILE, regressor.scaler.to_json())
        labels = {
            "outputs": list(PAD_NAMES),
            "meaning": "Pleasure, Arousal, Dominance emotional coordinates (PAD model, thesis §2.6)",
            "range": [-1.0, 1.0],
            "models": {name: f"{name}.ubj" for name in PAD_NAMES},
            "feature_indices": {name: list(indices)
                                for name, indices in zip(PAD_NAMES, regressor.feature_indices)},
            "input": "raw LMA feature sets in feature_names order; standardised with scaler.json",
        }
        return writer.write_manifest(
            kind=MODEL_KIND, feature_names=regressor.feature_names, labels=labels, config=config,
            data=data if data is not None else artifacts.BANDAI_NAMCO_DATA_SOURCE,
            metrics=metrics, extra=extra)


def load_regressors(folder: str | os.PathLike = THESIS_MODEL_DIR, *,
                    feature_names: Sequence[str] | None = None, nthread: int = 1) -> PadRegressor:
    """Load and verify a folder of the thesis's regressors (:func:`save_pad_regressor`);
    callers load any classifier with :func:`eemc.classifier.load_pad_regressor`.

    Args:
        feature_names: expected ordered feature names; defaults to those of the feature set
            the manifest's ``extra.lma_config`` names (the thesis's 25 when it names none).
        nthread: XGBoost threads for prediction (batches of 10 gain nothing from more).

    Raises:
        InputError: missing, mismatching or corrupted model files (see :func:`eemc.artifacts.load_artifact`).
    """
    from eemc.lma import LMAConfig

    if feature_names is None:
        feature_names = LMAConfig.from_manifest(artifacts.read_manifest(folder)).feature_names
    artifact = artifacts.load_artifact(folder, kind=MODEL_KIND, feature_names=feature_names)
    labels = artifact.manifest["labels"]
    manifest_path = artifact.folder / artifacts.MANIFEST_NAME
    try:
        booster_files = [labels["models"][name] for name in PAD_NAMES]
        indices = tuple(tuple(int(i) for i in labels["feature_indices"][name]) for name in PAD_NAMES)
    except (KeyError, TypeError, ValueError):
        raise InputError("corrupted manifest: labels must name one model and feature list per "
                         "PAD coordinate", manifest_path) from None
    scaler = Standardizer.from_json(artifact.load_json(SCALER_FILE), artifact.path(SCALER_FILE))
    boosters = tuple(artifact.load_xgboost(name, nthread=nthread) for name in booster_files)
    for name, booster, columns in zip(booster_files, boosters, indices):
        if booster.num_features() != len(columns):
            raise InputError(f"model reads {booster.num_features()} features but the manifest "
                             f"lists {len(columns)}", artifact.folder / name)
    try:
        return PadRegressor(feature_names=artifact.feature_names, scaler=scaler, boosters=boosters,
                            feature_indices=indices, manifest=artifact.manifest)
    except ValueError as exc:
        raise InputError(f"inconsistent model folder ({exc})", artifact.folder) from None

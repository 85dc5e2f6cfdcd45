"""A second LMA -> PAD model: emotion probabilities, read as PAD (issue 19).

Notation as in :mod:`eemc.pad_regressor`: ``features`` (N, F) raw feature sets in the
model's ``feature_names`` order, ``pad`` (N, 3).  ``K`` = the labelled emotions the model
was trained on (:data:`eemc.emotions.EMOTIONS` names), ``emotion_pads`` (K, 3) their PAD.

The model is a multinomial logistic regression on standardised features: per feature set,
``p = softmax(W z + b)`` over the K emotions, and the PAD it reports is the expected
label, ``p @ emotion_pads``.  The runtime combines those PADs over a clip exactly as it
does the thesis's regressors' (Algorithm 4.2, :func:`eemc.classifier.final_pad_prediction`),
so the model is a drop-in :class:`eemc.pad_regressor.PadModel`.

Why it exists beside the thesis's three XGBoost regressors: on takes the model never saw
(``docs/classifier_generalisation.md``) it names the emotion far more often.  The PAD it
reports lies inside the hull of the K label points (a mixture of emotions), where a
regressor may land anywhere; that is the price.

Saved through :mod:`eemc.artifacts` as JSON (weights, biases, scaler), never pickled.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from eemc import artifacts
from eemc.errors import InputError
from eemc.pad_regressor import PAD_NAMES, SCALER_FILE, Standardizer, checked_feature_sets

MODEL_KIND = "lma_to_emotion_softmax"
"""``kind`` in this model's manifest (:mod:`eemc.artifacts`)."""

WEIGHTS_FILE = "softmax.json"
DEFAULT_Z_LIMIT = 4.0
"""Standardised features are clipped to [-limit, limit] before the linear map, in training
and at run time: a linear model extrapolates without bound, so one window with a wild value
(a frame hitch in a live stream, a glitch in an edited motion) would otherwise decide a
clip's reading through Algorithm 4.2's largest-prediction term."""


@dataclass(frozen=True, eq=False)
class SoftmaxPadModel:
    """Emotion probabilities from standardised LMA features, reported as their expected PAD.

    ``weights`` (K, F) and ``biases`` (K,) act on ``scaler``-standardised features;
    ``emotions`` (K names) and ``emotion_pads`` (K, 3) are the classes, in order.
    """

    feature_names: tuple[str, ...]
    scaler: Standardizer
    weights: np.ndarray
    biases: np.ndarray
    emotions: tuple[str, ...]
    emotion_pads: np.ndarray
    z_limit: float = DEFAULT_Z_LIMIT
    """Standardised features are clipped to [-z_limit, z_limit] (:data:`DEFAULT_Z_LIMIT`)."""
    manifest: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        weights = np.array(self.weights, dtype=float)
        biases = np.array(self.biases, dtype=float)
        pads = np.array(self.emotion_pads, dtype=float)
        num_classes, num_features = len(self.emotions), len(self.feature_names)
        if weights.shape != (num_classes, num_features) or biases.shape != (num_classes,):
            raise ValueError(f"weights {weights.shape} and biases {biases.shape} do not fit "
                             f"{num_classes} emotions x {num_features} features")
        if pads.shape != (num_classes, 3) or np.any(np.abs(pads) > 1.0):
            raise ValueError(f"emotion PADs must be ({num_classes}, 3) in [-1, 1]")
        if self.scaler.num_features != num_features:
            raise ValueError(f"scaler has {self.scaler.num_features} features, expected {num_features}")
        if not (np.isfinite(self.z_limit) and self.z_limit > 0):
            raise ValueError(f"z_limit must be positive, not {self.z_limit}")
        if not (np.all(np.isfinite(weights)) and np.all(np.isfinite(biases))):
            raise ValueError("weights and biases must be finite")
        for name, value in (("weights", weights), ("biases", biases), ("emotion_pads", pads)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def num_features(self) -> int:
        return len(self.feature_names)

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        """(N, K) emotion probabilities for raw feature sets (N, F) (or one set, (F,))."""
        features = checked_feature_sets(features, self.num_features)
        logits = self.standardised(features) @ self.weights.T + self.biases
        logits -= logits.max(axis=1, keepdims=True)
        odds = np.exp(logits)
        return odds / odds.sum(axis=1, keepdims=True)

    def standardised(self, features: np.ndarray) -> np.ndarray:
        """(N, F) standardised, clipped features of raw ones (N, F)."""
        return np.clip(self.scaler.transform(features), -self.z_limit, self.z_limit)

    def predict(self, features: np.ndarray) -> np.ndarray:
        """PAD (N, 3) in [-1, 1]: each feature set's expected emotion PAD."""
        return self.probabilities(features) @ self.emotion_pads


def fit_softmax(features: np.ndarray, emotion_names: Sequence[str], weights: np.ndarray | None,
                feature_names: Sequence[str], regularisation: float, max_iterations: int = 3000,
                z_limit: float = DEFAULT_Z_LIMIT) -> SoftmaxPadModel:
    """Fit a :class:`SoftmaxPadModel` on training rows (deterministic: L-BFGS, no sampling).

    Args:
        features: (N, F) raw feature sets; emotion_names: (N,) each row's emotion.
        weights: (N,) sample weights, or None for equal ones.
        regularisation: C, the inverse L2 strength (scikit-learn's convention).
    """
    from sklearn.linear_model import LogisticRegression

    from eemc import emotions

    features = np.asarray(features, dtype=float)
    names = np.asarray(emotion_names).astype(str)
    classes = tuple(sorted(set(names)))
    if len(classes) < 2:
        raise ValueError("a softmax classifier needs at least two emotions")
    scaler = Standardizer.fit(features)
    model = LogisticRegression(C=float(regularisation), max_iter=int(max_iterations))
    standardised = np.clip(scaler.transform(features), -z_limit, z_limit)
    model.fit(standardised, np.searchsorted(classes, names), sample_weight=weights)
    pads = np.array([emotions.EMOTIONS[name] for name in classes], dtype=float)
    weights, biases = model.coef_, model.intercept_
    if len(classes) == 2:   # scikit-learn keeps one logit, the second class's; the first's is 0
        weights = np.concatenate([np.zeros_like(weights), weights])
        biases = np.concatenate([np.zeros_like(biases), biases])
    return SoftmaxPadModel(tuple(feature_names), scaler, weights, biases, classes, pads, float(z_limit))


def save_softmax(model: SoftmaxPadModel, folder: str | os.PathLike, *, config: Mapping,
                 metrics: Mapping, data: Mapping | None = None, extra: Mapping | None = None,
                 kind: str = MODEL_KIND, input_note: str | None = None) -> dict:
    """Write ``model`` as a model folder (weights and scaler JSON, manifest); returns the manifest.

    ``extra["lma_config"]`` should say how the training features were extracted.  ``kind``
    and ``input_note`` let a model on other features (:mod:`eemc.pose_reader`) use the same
    files under its own kind."""
    with artifacts.ArtifactWriter(folder) as writer:
        writer.save_json(WEIGHTS_FILE, {"emotions": list(model.emotions),
                                        "emotion_pads": model.emotion_pads.tolist(),
                                        "weights": model.weights.tolist(),
                                        "biases": model.biases.tolist(),
                                        "z_limit": model.z_limit})
        writer.save_json(SCALER_FILE, model.scaler.to_json())
        labels = {
            "outputs": list(PAD_NAMES),
            "meaning": "expected PAD of the emotion probabilities (softmax over the labelled emotions)",
            "range": [-1.0, 1.0],
            "emotions": list(model.emotions),
            "input": input_note or ("raw LMA feature sets in feature_names order; "
                                    "standardised with scaler.json"),
        }
        return writer.write_manifest(
            kind=kind, feature_names=model.feature_names, labels=labels, config=config,
            data=data if data is not None else artifacts.BANDAI_NAMCO_DATA_SOURCE,
            metrics=metrics, extra=extra)


def load_softmax(folder: str | os.PathLike, *, feature_names: Sequence[str] | None = None,
                 kind: str = MODEL_KIND) -> SoftmaxPadModel:
    """Load and verify a folder written by :func:`save_softmax` (with the same ``kind``).

    Raises:
        InputError: missing, mismatching or corrupted model files.
    """
    artifact = artifacts.load_artifact(folder, kind=kind, feature_names=feature_names)
    payload = artifact.load_json(WEIGHTS_FILE)
    scaler = Standardizer.from_json(artifact.load_json(SCALER_FILE), artifact.path(SCALER_FILE))
    try:
        return SoftmaxPadModel(feature_names=artifact.feature_names, scaler=scaler,
                               weights=np.asarray(payload["weights"], dtype=float),
                               biases=np.asarray(payload["biases"], dtype=float),
                               emotions=tuple(str(e) for e in payload["emotions"]),
                               emotion_pads=np.asarray(payload["emotion_pads"], dtype=float),
                               z_limit=float(payload["z_limit"]), manifest=artifact.manifest)
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"inconsistent model folder ({exc})", artifact.folder) from None

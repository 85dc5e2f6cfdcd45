"""LMA -> PAD emotion classifier: the runtime loop around a PAD model (thesis §4.2.2).

Notation used throughout (and in :mod:`eemc.classifier_training`):

- ``F`` = number of LMA features per feature set (25, :data:`eemc.lma.FEATURE_NAMES` order).
- ``features`` (N, F) -- N LMA feature sets, one per extraction window, raw (unscaled) units
  of :mod:`eemc.lma` (metres, m/s, m/s^2, m^2, m^3).
- ``pad`` (3,) or (N, 3) -- Pleasure, Arousal, Dominance in that order, each in [-1, 1]
  (:data:`PAD_NAMES`).

Pieces:

- :class:`PadModel` -- what the loop needs of a model (``predict``, ``num_features``,
  ``manifest``); :class:`PadRegressor` (XGBoost, thesis Fig. 4.2) is the shipped one, with
  :class:`Standardizer`, :func:`save_pad_regressor` and :func:`load_pad_regressor`.  They live
  in :mod:`eemc.pad_regressor` and are re-exported here.
- :func:`final_pad_prediction` / :class:`PadAccumulator` -- Algorithm 4.2's final prediction.
- :class:`EmotionClassifier` -- Algorithm 4.1's runtime loop: feature sets are buffered into
  batches (10 by default), each full batch is predicted on a worker thread, the batch result
  is the mean of its predictions, and :meth:`EmotionClassifier.finish` gives the final one.
- :func:`classify_feature_sets`, :func:`classify_motion` -- offline use of the same loop
  (the ``classify`` CLI verb).

Training (random search, data-preparation experiments) lives in
:mod:`eemc.classifier_training` and its figures in :mod:`eemc.results.classifier_report`,
so that the runtime does not import scikit-learn, imbalanced-learn or matplotlib.
"""
from __future__ import annotations

import collections
import os
import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from eemc.errors import InputError
from eemc.pad_regressor import (  # noqa: F401 (re-exported: callers import the model from here)
    DEFAULT_MODEL_DIR, MODEL_KIND, THESIS_MODEL_DIR, PAD_NAMES, SCALER_FILE, PadModel, PadRegressor, Standardizer,
    load_regressors, save_pad_regressor)
from eemc import softmax_classifier



def load_pad_regressor(folder: str | os.PathLike = DEFAULT_MODEL_DIR, *,
                       feature_names=None, nthread: int = 1) -> PadModel:
    """Load and verify any classifier folder, by the kind its manifest names: the thesis's
    regressors (:class:`PadRegressor`) or the emotion softmax
    (:class:`eemc.softmax_classifier.SoftmaxPadModel`); default the shipped default model.

    ``feature_names``: the expected ordered feature names; by default those of the feature
    set the manifest's ``extra.lma_config`` names.  ``nthread``: XGBoost's prediction threads.

    Raises:
        InputError: missing, mismatching or corrupted model files.
    """
    from eemc import artifacts
    from eemc.lma import LMAConfig

    manifest = artifacts.read_manifest(folder)
    if feature_names is None:
        feature_names = LMAConfig.from_manifest(manifest).feature_names
    if manifest.get("kind") == softmax_classifier.MODEL_KIND:
        return softmax_classifier.load_softmax(folder, feature_names=feature_names)
    return load_regressors(folder, feature_names=feature_names, nthread=nthread)


CLASSIFIER_FRAME_SECONDS = 1.0 / 30.0
"""The frame step of the clips the classifiers learned on (Bandai, 30 fps).  A window is a
number of frames (15 for the shipped models), so a motion at another rate is resampled to
this step before it is read (:func:`classify_motion`; the live reader does the same)."""
RESAMPLE_TOLERANCE = 0.02
"""A motion whose frame steps are all within 2% of :data:`CLASSIFIER_FRAME_SECONDS` is read
as it is (DeepMimic's files round the step to 0.0333 s)."""

DEFAULT_BATCH_SIZE = 10
"""Feature sets per prediction batch (thesis §4.2.2: "Each batch ended up consisting of ten")."""

FINAL_MEAN_WEIGHT = 0.75
FINAL_LARGEST_WEIGHT = 0.25
"""Algorithm 4.2: final = 0.75 * mean + 0.25 * largest when the largest agrees with the majority."""


# ---------------------------------------------------------------------------
# Algorithm 4.2: final prediction
# ---------------------------------------------------------------------------

def _final_from_statistics(mean: float, largest: float, num_positive: int, num_negative: int) -> float:
    """Algorithm 4.2 for one coordinate, from the statistics it needs.

    ``largest`` is the prediction with the largest absolute value (keeping its sign).
    When its sign agrees with the majority of the predictions' signs the result is
    0.75 * mean + 0.25 * largest; otherwise (including a tie between positive and
    negative counts, where there is no majority) it is the plain mean.  The thesis's
    pseudo-code would also weight on a tie; we follow its prose ("the majority of
    predictions is also positive, or vice versa"), which a tie does not satisfy.
    """
    agrees = (largest > 0 and num_positive > num_negative) or (largest < 0 and num_negative > num_positive)
    if agrees:
        return FINAL_MEAN_WEIGHT * mean + FINAL_LARGEST_WEIGHT * largest
    return mean


def final_pad_prediction(predictions: np.ndarray) -> np.ndarray:
    """Algorithm 4.2's final PAD (3,) from every feature set's prediction (N, 3), N >= 1."""
    predictions = np.asarray(predictions, dtype=float)
    if predictions.ndim != 2 or predictions.shape[1] != 3 or predictions.shape[0] == 0:
        raise ValueError(f"predictions must have shape (N, 3) with N >= 1, got {predictions.shape}")
    final = np.empty(3)
    for coordinate in range(3):
        values = predictions[:, coordinate]
        largest = values[int(np.argmax(np.abs(values)))]
        final[coordinate] = _final_from_statistics(values.mean(), largest, int(np.sum(values > 0)),
                                                   int(np.sum(values < 0)))
    return final


class PadAccumulator:
    """Running form of :func:`final_pad_prediction`: constant memory however long the motion.

    Keeps per coordinate the sum, the count, the value with the largest magnitude
    (the first one on a tie, like ``argmax``) and the numbers of positive and negative
    predictions.  Not thread-safe by itself; :class:`EmotionClassifier` guards it.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.num_predictions = 0
        self._sum = np.zeros(3)
        self._largest = np.zeros(3)
        self._num_positive = np.zeros(3, dtype=int)
        self._num_negative = np.zeros(3, dtype=int)

    def add(self, predictions: np.ndarray) -> None:
        """Add per-feature-set predictions (N, 3)."""
        predictions = np.asarray(predictions, dtype=float).reshape(-1, 3)
        if predictions.shape[0] == 0:
            return
        self.num_predictions += predictions.shape[0]
        self._sum += predictions.sum(axis=0)
        self._num_positive += np.sum(predictions > 0, axis=0)
        self._num_negative += np.sum(predictions < 0, axis=0)
        for coordinate in range(3):
            values = predictions[:, coordinate]
            candidate = values[int(np.argmax(np.abs(values)))]
            if abs(candidate) > abs(self._largest[coordinate]):
                self._largest[coordinate] = candidate

    def final(self) -> np.ndarray:
        """Final PAD (3,); raises ValueError if nothing was added."""
        if self.num_predictions == 0:
            raise ValueError("no predictions yet: the motion produced no LMA feature sets")
        mean = self._sum / self.num_predictions
        return np.array([_final_from_statistics(mean[c], self._largest[c], int(self._num_positive[c]),
                                                int(self._num_negative[c])) for c in range(3)])


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PadPrediction:
    """A PAD prediction with its closest preset emotion (thesis §5.7.2)."""

    pad: tuple[float, float, float]
    emotion: str
    distance: float
    """Sum of squared errors between ``pad`` and the emotion's PAD."""
    colour: str
    """"green" (distance < 0.03), "yellow" (< 0.05) or "red"."""
    num_feature_sets: int

    @classmethod
    def from_pad(cls, pad: np.ndarray, num_feature_sets: int, **extra):
        """The prediction for ``pad`` (3,) with its closest emotion; ``extra`` fills subclass fields."""
        from eemc import emotions

        pad = tuple(float(value) for value in np.asarray(pad, dtype=float))
        closest = emotions.closest_emotion(pad)
        return cls(pad=pad, emotion=closest.name, distance=float(closest.distance),
                   colour=closest.colour, num_feature_sets=int(num_feature_sets), **extra)


@dataclass(frozen=True)
class BatchPrediction(PadPrediction):
    """One batch's result: the mean of its feature sets' predictions (Algorithm 4.2, first function)."""

    index: int = 0
    """0-based batch number since the classifier started or was last reset."""


@dataclass(frozen=True)
class Classification:
    """Offline result for one motion or feature file: the batch timeline and the final prediction."""

    batches: tuple[BatchPrediction, ...]
    final: PadPrediction

    def to_json(self) -> dict:
        return {"pleasure": self.final.pad[0], "arousal": self.final.pad[1],
                "dominance": self.final.pad[2], "emotion": self.final.emotion,
                "distance": self.final.distance, "colour": self.final.colour,
                "num_feature_sets": self.final.num_feature_sets,
                "batches": [list(batch.pad) for batch in self.batches]}


# ---------------------------------------------------------------------------
# Algorithm 4.1: the runtime loop
# ---------------------------------------------------------------------------

_STOP = object()


class EmotionClassifier:
    """Buffers LMA feature sets into batches and predicts each full batch on a worker thread.

    Thread-safe: any thread may call :meth:`add`; batch results arrive through
    ``on_batch`` (called on the worker thread: a GUI should only post the immutable
    :class:`BatchPrediction` to its own queue there) and :attr:`latest` / :attr:`batches`.

    Memory stays bounded: the final prediction keeps running statistics
    (:class:`PadAccumulator`), the timeline keeps the last ``max_history`` batches,
    and at most ``max_pending`` batches wait for the worker.  If the worker falls that
    far behind, :meth:`add` waits for it (a batch of 10 takes about a millisecond, so
    in practice it never does).  :meth:`reset` starts a new motion: batches still
    queued for the old one are dropped, never mixed into the new one's result.

    Args:
        regressor: the trained model (any :class:`PadModel`).
        batch_size: feature sets per batch (10 in the thesis).
        on_batch: optional callback for each finished batch.
        max_pending: batches allowed to wait for the worker.
        max_history: batch results kept for :attr:`batches`.
    """

    def __init__(self, regressor: PadModel, batch_size: int = DEFAULT_BATCH_SIZE,
                 on_batch: Callable[[BatchPrediction], None] | None = None,
                 max_pending: int = 64, max_history: int = 10_000):
        if batch_size < 1 or max_pending < 1 or max_history < 1:
            raise ValueError("batch_size, max_pending and max_history must be at least 1")
        self.regressor = regressor
        self.batch_size = int(batch_size)
        self._on_batch = on_batch
        self._lock = threading.Lock()
        # Held from taking a batch until it is queued, so batches reach the worker in index
        # order even with several feeding threads; the worker never takes it (no deadlock
        # when a full queue makes put() wait).
        self._submit_lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._queue: queue.Queue = queue.Queue(maxsize=max_pending)
        self._buffer: list[np.ndarray] = []
        self._history: collections.deque[BatchPrediction] = collections.deque(maxlen=max_history)
        self._accumulator = PadAccumulator()
        self._generation = 0
        self._num_submitted = 0
        self._num_outstanding = 0
        self._error: BaseException | None = None
        self._closed = False
        self._worker: threading.Thread | None = None

    # -- feeding --------------------------------------------------------------
    def add(self, feature_set: np.ndarray) -> None:
        """Buffer one LMA feature set (F,); a full buffer is sent to the worker."""
        feature_set = np.array(feature_set, dtype=float).reshape(-1)
        if feature_set.shape[0] != self.regressor.num_features:
            raise InputError(f"expected {self.regressor.num_features} LMA features per feature set, "
                             f"got {feature_set.shape[0]}")
        if not np.all(np.isfinite(feature_set)):
            raise InputError("LMA features contain a NaN or infinite value")
        with self._submit_lock:
            with self._lock:
                self._check_open()
                self._buffer.append(feature_set)
                batch = self._take_buffer_locked() if len(self._buffer) >= self.batch_size else None
            if batch is not None:
                self._submit(*batch)

    def add_many(self, feature_sets: np.ndarray) -> None:
        """Buffer several feature sets (N, F) in order."""
        for feature_set in np.asarray(feature_sets, dtype=float).reshape(-1, self.regressor.num_features):
            self.add(feature_set)

    def flush(self) -> None:
        """Send a partly filled buffer to the worker (Algorithm 4.1, when the animation ends)."""
        with self._submit_lock:
            with self._lock:
                self._check_open()
                batch = self._take_buffer_locked() if self._buffer else None
            if batch is not None:
                self._submit(*batch)

    def _take_buffer_locked(self) -> tuple[int, int, np.ndarray]:
        batch = np.stack(self._buffer)
        self._buffer = []
        index = self._num_submitted
        self._num_submitted += 1
        self._num_outstanding += 1
        return self._generation, index, batch

    def _submit(self, generation: int, index: int, batch: np.ndarray) -> None:
        self._ensure_worker()
        self._queue.put((generation, index, batch))

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the EmotionClassifier is closed")

    # -- worker ---------------------------------------------------------------
    def _ensure_worker(self) -> None:
        with self._lock:
            if self._worker is None:
                self._worker = threading.Thread(target=self._work, name="eemc-emotion-classifier",
                                                daemon=True)
                self._worker.start()

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            generation, index, batch = item
            with self._lock:
                stale = generation != self._generation
            if stale:  # queued before reset(): superseded by the new motion
                continue
            result = None
            try:
                predictions = self.regressor.predict(batch)
                result = BatchPrediction.from_pad(predictions.mean(axis=0), batch.shape[0], index=index)
            except BaseException as exc:  # reported to the caller by wait()/finish()
                with self._lock:
                    if generation == self._generation and self._error is None:
                        self._error = exc
            with self._lock:
                current = generation == self._generation
                if current and result is not None:
                    self._accumulator.add(predictions)
                    self._history.append(result)
            # the callback runs before the batch counts as done, so that whoever wait()s
            # (finish()) sees every batch's callback: the same messages on every run
            if current and result is not None and self._on_batch is not None:
                self._on_batch(result)
            with self._lock:
                if generation == self._generation:
                    self._num_outstanding -= 1
                    self._idle.notify_all()

    # -- results --------------------------------------------------------------
    @property
    def latest(self) -> BatchPrediction | None:
        """The most recent batch result, or None."""
        with self._lock:
            return self._history[-1] if self._history else None

    @property
    def batches(self) -> tuple[BatchPrediction, ...]:
        """Batch results so far, oldest first (at most ``max_history``)."""
        with self._lock:
            return tuple(self._history)

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until every submitted batch is predicted; False on timeout.  Re-raises worker errors."""
        with self._lock:
            done = self._idle.wait_for(lambda: self._num_outstanding == 0, timeout=timeout)
            error, self._error = self._error, None
        if error is not None:
            raise error
        return done

    def finish(self, timeout: float | None = None) -> PadPrediction:
        """Flush, wait for the worker, and return Algorithm 4.2's final prediction.

        Raises:
            InputError: no feature set was ever added (the motion is too short).
            TimeoutError: the worker did not finish within ``timeout`` seconds.
        """
        self.flush()
        if not self.wait(timeout):
            raise TimeoutError("the emotion classifier's worker did not finish in time")
        with self._lock:
            if self._accumulator.num_predictions == 0:
                raise InputError("no LMA feature sets to classify (the motion is shorter than "
                                 "one extraction window)")
            return PadPrediction.from_pad(self._accumulator.final(), self._accumulator.num_predictions)

    def reset(self) -> None:
        """Forget everything: a new motion starts (queued batches of the old one are dropped)."""
        with self._lock:
            self._generation += 1
            self._buffer = []
            self._history.clear()
            self._accumulator.reset()
            self._num_submitted = 0
            self._num_outstanding = 0
            self._error = None
            self._idle.notify_all()

    def close(self, timeout: float | None = 5.0) -> None:
        """Stop the worker thread (pending batches are still predicted first)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            worker = self._worker
        if worker is not None:
            self._queue.put(_STOP)
            worker.join(timeout)

    def __enter__(self) -> "EmotionClassifier":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


# ---------------------------------------------------------------------------
# Offline use
# ---------------------------------------------------------------------------

def classify_feature_sets(regressor: PadModel, feature_sets: np.ndarray,
                          batch_size: int = DEFAULT_BATCH_SIZE) -> Classification:
    """Run the runtime loop over a whole motion's feature sets (N, F), N >= 1."""
    feature_sets = np.asarray(feature_sets, dtype=float)
    if feature_sets.ndim != 2 or feature_sets.shape[1] != regressor.num_features:
        got = feature_sets.shape[-1] if feature_sets.ndim else 0
        raise InputError(f"expected {regressor.num_features} LMA features per feature set, got {got}")
    with EmotionClassifier(regressor, batch_size=batch_size) as classifier:
        classifier.add_many(feature_sets)
        final = classifier.finish()
        return Classification(batches=classifier.batches, final=final)


def lma_config_of(regressor: PadModel):
    """The :class:`eemc.lma.LMAConfig` the regressor's training data was extracted with."""
    from eemc.lma import LMAConfig

    return LMAConfig.from_manifest(regressor.manifest)


def at_classifier_rate(motion):
    """``motion`` resampled to :data:`CLASSIFIER_FRAME_SECONDS` where its frames are another
    step (beyond :data:`RESAMPLE_TOLERANCE`), else ``motion`` itself: the step the training
    clips' LMA windows were extracted at."""
    steps = np.asarray(motion.frame_durations[:-1], dtype=float)
    if steps.size and np.max(np.abs(steps / CLASSIFIER_FRAME_SECONDS - 1.0)) > RESAMPLE_TOLERANCE:
        return motion.resample(1.0 / CLASSIFIER_FRAME_SECONDS)
    return motion


def motion_feature_sets(regressor: PadModel, motion, lma_config=None) -> np.ndarray:
    """(N, F) a motion's LMA feature sets as the regressor reads them: extracted with its
    training data's LMA config (or ``lma_config``), the motion resampled to
    :data:`CLASSIFIER_FRAME_SECONDS` where its frames are another step."""
    from eemc.lma import extract_lma_features

    config = lma_config if lma_config is not None else lma_config_of(regressor)
    features = np.asarray(extract_lma_features(at_classifier_rate(motion), config), dtype=float)
    if features.ndim != 2 or features.shape[0] == 0:
        raise InputError("the motion is too short for one LMA feature set")
    return features


def classify_motion(regressor: PadModel, motion, batch_size: int = DEFAULT_BATCH_SIZE,
                    lma_config=None) -> Classification:
    """Classify a motion's LMA feature sets (:func:`motion_feature_sets`)."""
    return classify_feature_sets(regressor, motion_feature_sets(regressor, motion, lma_config),
                                 batch_size=batch_size)


# ---------------------------------------------------------------------------
# Files: motions or Listing 5.1 feature files
# ---------------------------------------------------------------------------

FEATURE_FILE_SUFFIXES = (".jsonl",)
"""Suffixes that are always feature files; ``.json``/``.txt`` are told apart by content."""


def read_feature_file(path: str | os.PathLike, num_features: int) -> np.ndarray:
    """LMA feature sets (N, num_features) from a Listing 5.1 file.

    Accepted: one record ``{"frame_counter": .., "label": .., "lma_features": [...]}``,
    a JSON list of records (:func:`eemc.lma.save_records`), or JSON lines (one record
    a line, as the streaming extractor's ``append_to_outfile`` writes).

    Raises:
        InputError: unreadable JSON, a record without ``lma_features``, a feature set of
            the wrong length, a non-numeric or non-finite value, or no records.
    """
    path = Path(path)
    records = _feature_records(path)
    if not records:
        raise InputError("feature file holds no feature sets", path)
    rows = []
    for number, record in enumerate(records):
        if not isinstance(record, dict) or "lma_features" not in record:
            raise InputError(f"record {number} has no \"lma_features\" (thesis Listing 5.1)", path)
        values = record["lma_features"]
        if not isinstance(values, list) or len(values) != num_features:
            got = len(values) if isinstance(values, list) else "no list of"
            hint = (" (the thesis's 25: read it with --model models/classifier, or extract the "
                    "default classifier's with `extract --feature-set gait --pool-rate -2`)"
                    if got == 25 and num_features != 25 else "")
            raise InputError(f"feature set {number} has {got} LMA features, expected {num_features}{hint}",
                             path)
        try:
            row = np.array(values, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"feature set {number} has a non-numeric value", path) from None
        if not np.all(np.isfinite(row)):
            raise InputError(f"feature set {number} has a NaN or infinite value", path)
        rows.append(row)
    return np.stack(rows)


def _feature_records(path: Path) -> list:
    import json

    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file ({exc})", path) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        try:
            return [json.loads(line) for line in text.splitlines() if line.strip()]
        except json.JSONDecodeError as exc:
            raise InputError(f"not valid JSON or JSON lines ({exc})", path) from None
    return data if isinstance(data, list) else [data]


def _is_feature_file(path: Path) -> bool:
    """True for Listing 5.1 content, False for a DeepMimic motion; by suffix, then by content."""
    import json

    suffix = path.suffix.lower()
    if suffix in FEATURE_FILE_SUFFIXES:
        return True
    if suffix not in (".json", ".txt"):
        return False
    if not path.is_file():
        raise InputError("file not found", path)
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return '"lma_features"' in text  # JSON lines; the feature reader reports bad lines
    # A DeepMimic motion is one JSON object with "Frames"; a list is always feature records.
    return isinstance(data, list) or (isinstance(data, dict) and "lma_features" in data)


def classify_file(regressor: PadModel, path: str | os.PathLike,
                  batch_size: int = DEFAULT_BATCH_SIZE) -> Classification:
    """Classify a motion (DeepMimic JSON/.txt or BVH) or a Listing 5.1 feature file.

    Raises:
        InputError: unknown file type, unreadable file, features of the wrong length,
            a motion too short for one feature set.
    """
    from eemc.loading import BVH_SUFFIXES, MOTION_SUFFIXES, load_any_motion

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (*MOTION_SUFFIXES, *BVH_SUFFIXES, *FEATURE_FILE_SUFFIXES):
        raise InputError(f"unknown file type {suffix or '(none)'}; expected a DeepMimic motion "
                         "(.json, .txt), a BVH file (.bvh) or an LMA feature file (.json, .jsonl)",
                         path)
    if _is_feature_file(path):
        features = read_feature_file(path, regressor.num_features)
        return classify_feature_sets(regressor, features, batch_size=batch_size)
    motion = load_any_motion(path)
    try:
        return classify_motion(regressor, motion, batch_size=batch_size)
    except InputError as exc:
        if exc.path is None:
            raise InputError(str(exc), path) from None
        raise

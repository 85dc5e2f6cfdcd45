"""Cost of the runtime emotion classifier (thesis §4.2.2): per batch, and for the caller.

    python benchmarks/classifier_latency.py [--model models/classifier] [--batches 200]

Prints the time to predict one batch of 10 feature sets with the shipped models
(what the worker thread spends), and the time :meth:`EmotionClassifier.add` takes
on the caller's thread (what the animation loop spends; it should be microseconds,
since prediction happens on the worker).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from eemc import classifier as clf  # noqa: E402
from eemc.classifier import PadModel  # noqa: E402


def predict_timings(regressor: PadModel, feature_sets: np.ndarray) -> np.ndarray:
    """Milliseconds to predict each batch of 10 of ``feature_sets`` (B*10, F), after a warm-up."""
    regressor.predict(feature_sets[:10])
    timings = []
    for batch in feature_sets.reshape(-1, 10, feature_sets.shape[1]):
        start = time.perf_counter()
        regressor.predict(batch)
        timings.append(time.perf_counter() - start)
    return np.array(timings) * 1e3


def add_timings(regressor: PadModel, feature_sets: np.ndarray) -> tuple[np.ndarray, float, object]:
    """Microseconds of each :meth:`EmotionClassifier.add` of ``feature_sets`` (N, F), the seconds
    :meth:`EmotionClassifier.finish` took after the last, and its final prediction."""
    timings = []
    with clf.EmotionClassifier(regressor) as classifier:
        for feature_set in feature_sets:
            start = time.perf_counter()
            classifier.add(feature_set)
            timings.append(time.perf_counter() - start)
        start = time.perf_counter()
        final = classifier.finish()
        finish = time.perf_counter() - start
    return np.array(timings) * 1e6, finish, final


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=clf.DEFAULT_MODEL_DIR)
    parser.add_argument("--batches", type=int, default=200)
    args = parser.parse_args()

    regressor = clf.load_pad_regressor(args.model)
    # inputs like the training data: the shipped model's scaler knows its mean and spread
    scaler = regressor.scaler
    rng = np.random.default_rng(0)
    feature_sets = scaler.mean + scaler.scale * rng.normal(size=(args.batches * 10, regressor.num_features))

    timings = predict_timings(regressor, feature_sets)
    print(f"predict one batch of 10 (worker thread): median {np.median(timings):.2f} ms, "
          f"95th percentile {np.percentile(timings, 95):.2f} ms")
    adds, finish, final = add_timings(regressor, feature_sets)
    print(f"EmotionClassifier.add (caller thread): median {np.median(adds):.1f} us, "
          f"max {adds.max():.0f} us over {adds.size} feature sets")
    print(f"finish() after the last add: {finish * 1e3:.1f} ms; final {final.emotion} over "
          f"{final.num_feature_sets} feature sets")


if __name__ == "__main__":
    main()

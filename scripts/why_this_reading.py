"""Why the emotion softmax reads motions as it does: their standardised features side by side.

    python scripts/why_this_reading.py MOTION [MOTION ...] [--versus EMOTION EMOTION]
                                       [--top 12] [--classifier models/classifier_softmax]

For each motion (any file ``classify`` reads): its LMA feature sets as the classifier extracts
them, and its three likeliest emotions (the sets' mean probabilities).  Then the features in the
classifier's standard scores (the training clips' mean 0 and spread 1, clipped as the classifier
clips them), averaged over each motion's sets: the ``--top`` features on which the first two
motions differ most (or, for one motion, the largest).  With ``--versus A B``, per motion, the
features that push its reading furthest toward A and toward B: each feature's standard score times
the difference of the two emotions' weights, whose sum plus the difference of their biases is the
difference of the two logits (a set's probabilities are the softmax of its logits).

A diagnostic for questions such as "why does a policy's walk read Tired when its reference reads
Afraid": a motion the classifier reads right beside one it reads wrong.  Only the emotion softmax
(``lma_to_emotion_softmax``) has the weights this reads.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.errors import InputError  # noqa: E402
from eemc.files import shown_path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def feature_sets(model, path: Path) -> np.ndarray:
    """(N, F) raw feature sets of one motion file, as the classifier reads them."""
    from eemc.classifier import motion_feature_sets
    from eemc.motion import load_motion

    try:
        return motion_feature_sets(model, load_motion(path))
    except InputError as exc:
        if exc.path is not None:
            raise
        raise InputError(str(exc), path) from None


def pushes(model, scores: np.ndarray, toward: str, against: str) -> tuple[np.ndarray, float]:
    """(F,) each feature's share of logit(toward) - logit(against) for mean standard ``scores``
    (F,), and the difference of the two biases."""
    a, b = (model.emotions.index(name) for name in (toward, against))
    return scores * (model.weights[a] - model.weights[b]), float(model.biases[a] - model.biases[b])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("motions", nargs="+", type=Path)
    parser.add_argument("--versus", nargs=2, metavar="EMOTION", default=None,
                        help="two of the classifier's emotions (e.g. Afraid Tired)")
    parser.add_argument("--top", type=int, default=12)
    parser.add_argument("--classifier", type=Path, default=REPO / "models" / "classifier_softmax")
    args = parser.parse_args(argv)
    try:
        return _report(args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _report(args) -> int:
    from eemc.classifier import load_pad_regressor

    model = load_pad_regressor(args.classifier)
    if not hasattr(model, "weights"):
        raise InputError("not the emotion softmax (lma_to_emotion_softmax): no weights to read",
                         args.classifier)
    if args.versus is not None:
        unknown = [name for name in args.versus if name not in model.emotions]
        if unknown:
            raise InputError(f"the classifier has no emotion {unknown[0]!r} (it has "
                             f"{', '.join(model.emotions)})", args.classifier)
    names = [shown_path(path, REPO) for path in args.motions]
    scores = []
    for path, name in zip(args.motions, names):
        sets = feature_sets(model, path)
        probabilities = model.probabilities(sets).mean(axis=0)
        likeliest = np.argsort(-probabilities)[:3]
        print(f"{name}: {sets.shape[0]} feature sets; "
              + ", ".join(f"{model.emotions[i]} {probabilities[i]:.2f}" for i in likeliest))
        scores.append(model.standardised(sets).mean(axis=0))
    scores = np.array(scores)
    spread = np.abs(scores[1] - scores[0]) if len(scores) > 1 else np.abs(scores[0])
    order = np.argsort(-spread)[:args.top]
    print()
    print("| feature | " + " | ".join(names) + " |")
    print("| --- |" + " --- |" * len(names))
    for i in order:
        print(f"| {model.feature_names[i]} | " + " | ".join(f"{row[i]:+.2f}" for row in scores) + " |")
    if args.versus is not None:
        toward, against = args.versus
        for name, row in zip(names, scores):
            shares, bias = pushes(model, row, toward, against)
            print(f"\n{name}: logit {toward} − logit {against} = {shares.sum() + bias:+.2f} "
                  f"(biases {bias:+.2f})")
            for label, picked in ((f"toward {toward}", np.argsort(-shares)[:args.top // 2]),
                                  (f"toward {against}", np.argsort(shares)[:args.top // 2])):
                print(f"  {label}: " + ", ".join(
                    f"{model.feature_names[i]} {row[i]:+.2f} ({shares[i]:+.1f})" for i in picked))
    return 0


if __name__ == "__main__":
    sys.exit(main())

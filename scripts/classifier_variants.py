"""Compare classifier training variants and per-clip aggregations by clip-grouped CV.

    python scripts/classifier_variants.py [--data data/lma_dataset_15.csv.gz]
        [--objective reg:squarederror] [--weighting none|clip|emotion|sqrt-emotion]
        [--rounds 100] [--folds 5] [--core-only] [--mirror]

A development tool for the classifier issue's clip-level target (docs/classifier.md):
it takes the training clips of the shipped classifier's split (the same seeds as
``python -m eemc train classifier``), the shipped model's hyper-parameters
(``models/classifier/manifest.json``) and the shipped preparation (standardise
only), and prints the out-of-fold clip-level MAE P / A / D and nearest-emotion
accuracy for three ways of turning a clip's per-feature-set predictions into one
PAD: Algorithm 4.2 (what the classifier does), the plain mean and the median; then
Algorithm 4.2's error per emotion.  The held-out test clips are never touched.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from eemc import classifier_fitting as cf  # noqa: E402
from eemc import lma_dataset  # noqa: E402
from eemc.classifier import PAD_NAMES, final_pad_prediction  # noqa: E402

WEIGHTINGS = ("none", "clip", "emotion", "sqrt-emotion")


def row_weights(dataset: lma_dataset.LmaDataset, rows: np.ndarray, weighting: str) -> np.ndarray | None:
    """Training weights (mean 1) of ``rows``: equal, 1 / rows of the clip, or 1 / (sqrt of) rows
    of the emotion; None for equal."""
    if weighting == "none":
        return None
    key = dataset.clip_ids if weighting == "clip" else dataset.emotions
    _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    weights = 1.0 / counts[inverse[rows]].astype(float)
    if weighting == "sqrt-emotion":
        weights = np.sqrt(weights)
    return weights / weights.mean()


def out_of_fold(dataset: lma_dataset.LmaDataset, folds, hyperparameters, config, weighting: str,
                mirror: bool = False) -> np.ndarray:
    """(N, 3) out-of-fold predictions for every row of ``dataset``, clipped to [-1, 1]."""
    import xgboost

    predictions = np.zeros((dataset.num_rows, 3))
    preparation = cf.Preparation(window_frames=dataset.window_frames, mirror=mirror)
    for train_rows, validation_rows in lma_dataset.fold_rows(dataset, folds):
        prepared = cf.prepare_training_data(dataset.features[train_rows], dataset.targets[train_rows],
                                            dataset.emotions[train_rows], preparation, config, 0)
        weights = row_weights(dataset, train_rows, weighting)
        if mirror and weights is not None:
            weights = np.concatenate([weights, weights])   # the mirrored rows follow the originals
        validation = prepared.scaler.transform(dataset.features[validation_rows]).astype(np.float32)
        for coordinate, name in enumerate(PAD_NAMES):
            matrix = xgboost.DMatrix(prepared.features.astype(np.float32),
                                     label=prepared.targets[:, coordinate], weight=weights)
            booster = xgboost.train(cf.xgboost_params(hyperparameters[name], config, 0), matrix,
                                    num_boost_round=config.num_boost_rounds)
            predictions[validation_rows, coordinate] = booster.inplace_predict(validation)
    return np.clip(predictions, -1.0, 1.0)


AGGREGATIONS = {"Algorithm 4.2": final_pad_prediction,
                "mean": lambda rows: rows.mean(axis=0),
                "median": lambda rows: np.median(rows, axis=0)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=REPO / "data" / "lma_dataset_15.csv.gz")
    parser.add_argument("--split-data", type=Path, default=REPO / "data" / "lma_dataset.csv.gz",
                        help="the dataset whose clips the shipped split was drawn from")
    parser.add_argument("--model", type=Path, default=REPO / "models" / "classifier")
    parser.add_argument("--objective", choices=cf.OBJECTIVES, default="reg:squarederror")
    parser.add_argument("--weighting", choices=WEIGHTINGS, default="none")
    parser.add_argument("--rounds", type=int, default=100)
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--core-only", action="store_true")
    parser.add_argument("--mirror", action="store_true",
                        help="add the left/right mirror of every training row (Preparation.mirror)")
    args = parser.parse_args()

    manifest = json.loads((args.model / "manifest.json").read_text())
    hyperparameters = manifest["config"]["hyperparameters"]
    config = dataclasses.replace(cf.ClassifierTrainingConfig(), objective=args.objective,
                                 num_boost_rounds=args.rounds, core_only=args.core_only)
    seeds = cf.run_seeds(config.seed)
    dataset = lma_dataset.load_lma_dataset(args.data, core_only=args.core_only)
    clips, strata = lma_dataset.load_lma_dataset(args.split_data, core_only=args.core_only).clip_table()
    train_clips, _ = lma_dataset.split_clips(clips, strata, config.test_fraction, seeds["test_split"])
    folds = lma_dataset.clip_folds(train_clips, strata[np.isin(clips, train_clips)], args.folds, seeds["folds"])
    train = dataset.subset(dataset.rows_of_clips(train_clips))
    predictions = out_of_fold(train, folds, hyperparameters, config, args.weighting, args.mirror)

    names, inverse = np.unique(train.clip_ids, return_inverse=True)
    rows_of = [np.flatnonzero(inverse == k) for k in range(names.size)]
    labels = np.array([train.targets[rows[0]] for rows in rows_of])
    emotions = np.array([train.emotions[rows[0]] for rows in rows_of])
    print(f"{train.num_rows} feature sets of {names.size} training clips, {dataset.window_frames}-frame "
          f"windows, {args.folds}-fold clip-grouped CV; objective {args.objective}, {args.rounds} "
          f"trees, weighting {args.weighting}{', walk/run/dash only' if args.core_only else ''}"
          f"{', mirrored rows added' if args.mirror else ''}")
    print("per-clip aggregation   clip MAE P / A / D     nearest-emotion accuracy")
    finals = {}
    for label, aggregate in AGGREGATIONS.items():
        final = np.array([aggregate(predictions[rows]) for rows in rows_of])
        finals[label] = final
        mae = np.abs(final - labels).mean(axis=0)
        accuracy = np.mean(cf.nearest_presets(final) == cf.nearest_presets(labels))
        print(f"  {label:20s} {' / '.join(f'{v:.3f}' for v in mae)}    {accuracy:.1%}")
    print("Algorithm 4.2 per emotion (clips, MAE P / A / D):")
    for emotion in np.unique(emotions):
        chosen = emotions == emotion
        mae = np.abs(finals["Algorithm 4.2"][chosen] - labels[chosen]).mean(axis=0)
        print(f"  {emotion:12s} {int(chosen.sum()):4d}  {' / '.join(f'{v:.3f}' for v in mae)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

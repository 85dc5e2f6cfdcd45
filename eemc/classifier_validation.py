"""Cross-validation the way a new take or a new actor would be read (issue 19).

The classifier's own held-out clips (:mod:`eemc.classifier_training`) are drawn at random,
so a held-out dataset-1 walk still has the same take's run, dash and side walks in
training, and the score is dominated by dataset-2's many takes per style.  A clip the
project never saw is harder.  Two splits measure that:

- **take-out** (:func:`take_out_folds`, 6 folds): every clip is held out exactly once.
  Dataset-1 has one take per style and content, so its fold is its *content*: the held-out
  angry walk is read by a model that saw the angry run, dash and side walks but no angry
  walk at all (harder than a second take of the same walk).  Dataset-2's takes are spread
  over the folds per (content, style), seeded.
- **actor-out** (:func:`actor_out_folds`): each capture group (:data:`eemc.dataset.CAPTURE_GROUPS`,
  the closest the files come to naming the actor) is held out whole.  Most styles were
  captured in one group only, so for them this asks for a style never seen; the report
  gives the emotions another group also performed (Neutral, Active, Exhausted) apart.

:func:`cross_validate` scores any fit function on such folds, per clip (Algorithm 4.2 over
the clip's feature sets), with the figures of :func:`clip_report`.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from eemc.classifier import final_pad_prediction
from eemc.classifier_fitting import confusion_matrix, nearest_presets, pad_errors
from eemc.dataset import Clip, capture_group, parse_clip_name
from eemc.lma_dataset import LmaDataset

TAKE_OUT_FOLDS = 6
BLIND_CONTENTS = ("walk", "run")
"""The contents of the clips kept back upstream for independent evaluation."""
SHARED_EMOTIONS = ("Neutral", "Active", "Exhausted")
"""Emotions more than one capture group performed: the ones actor-out can test."""

FitPredict = Callable[[LmaDataset, LmaDataset], np.ndarray]
"""(training rows, validation rows) -> PAD (N_validation, 3) per feature set."""


def clip_info(clip_id: str, emotion: str) -> Clip:
    """The clip a Bandai clip id (``dataset-N_content_style_id``) names
    (:func:`eemc.dataset.parse_clip_name`), with the dataset table's emotion label."""
    return dataclasses.replace(parse_clip_name(Path(f"{clip_id}.bvh")), emotion=str(emotion))


def _clip_infos(dataset: LmaDataset) -> dict[str, Clip]:
    clips, first = np.unique(dataset.clip_ids, return_index=True)
    return {str(c): clip_info(c, dataset.emotions[i]) for c, i in zip(clips, first)}


def take_out_folds(dataset: LmaDataset, seed: int = 0, num_folds: int = TAKE_OUT_FOLDS
                   ) -> dict[str, int]:
    """Clip id -> fold: dataset-1 by content, dataset-2 spread per (content, style)."""
    return take_out_folds_of(_clip_infos(dataset), seed, num_folds)


def take_out_folds_of(infos: Mapping[str, Clip], seed: int = 0, num_folds: int = TAKE_OUT_FOLDS
                      ) -> dict[str, int]:
    """:func:`take_out_folds` of clips given as clip id -> :class:`~eemc.dataset.Clip`."""
    contents = sorted({info.content for info in infos.values() if info.dataset == 1})
    rng = np.random.default_rng(seed)
    folds: dict[str, int] = {}
    groups: dict[tuple[str, str], list[str]] = {}
    for clip, info in sorted(infos.items()):
        if info.dataset == 1:
            folds[clip] = contents.index(info.content) % num_folds
        else:
            groups.setdefault((info.content, info.style), []).append(clip)
    for key in sorted(groups):
        clips = list(groups[key])
        rng.shuffle(clips)
        offset = int(rng.integers(num_folds))
        for i, clip in enumerate(clips):
            folds[clip] = (i + offset) % num_folds
    return folds


def actor_out_folds(dataset: LmaDataset) -> dict[str, int]:
    """Clip id -> fold: one fold per capture group."""
    infos = _clip_infos(dataset)
    groups = {clip: capture_group(info.dataset, info.style, info.content) for clip, info in infos.items()}
    names = sorted(set(groups.values()))
    return {clip: names.index(group) for clip, group in groups.items()}


def cross_validate(dataset: LmaDataset, folds: Mapping[str, int], fit_predict: FitPredict
                   ) -> dict[str, np.ndarray]:
    """Clip id -> final PAD (3,) from a model fit on the other folds (every clip of ``folds``)."""
    fold_of_row = np.array([folds[str(clip)] for clip in dataset.clip_ids])
    final: dict[str, np.ndarray] = {}
    for fold in sorted(set(folds.values())):
        train, held = np.flatnonzero(fold_of_row != fold), np.flatnonzero(fold_of_row == fold)
        if held.size == 0:
            continue
        predictions = fit_predict(dataset.subset(train), dataset.subset(held))
        clips = dataset.clip_ids[held]
        for clip in np.unique(clips):
            final[str(clip)] = final_pad_prediction(predictions[clips == clip])
    return final


def clip_report(dataset: LmaDataset, final: Mapping[str, np.ndarray]) -> dict:
    """MAE and nearest-emotion accuracy of the clips' final PADs: all, per dataset, walk and
    run (:data:`BLIND_CONTENTS`), per emotion and dataset; the confusion matrix."""
    from eemc import emotions

    infos = _clip_infos(dataset)
    clips = sorted(final)
    predicted = np.array([final[c] for c in clips]).reshape(-1, 3)
    labels = np.array([emotions.EMOTIONS[infos[c].emotion] for c in clips]).reshape(-1, 3)
    named, truth = nearest_presets(predicted), nearest_presets(labels)

    def summary(mask: np.ndarray) -> dict:
        if not mask.any():
            return {"num": 0}
        errors = pad_errors(predicted[mask], labels[mask])
        return {**errors, "correct": int((named[mask] == truth[mask]).sum()),
                "nearest_emotion_accuracy": float((named[mask] == truth[mask]).mean())}

    data = np.array([infos[c].dataset for c in clips])
    content = np.array([infos[c].content for c in clips])
    emotion = np.array([infos[c].emotion for c in clips])
    return {
        "all": summary(np.ones(len(clips), bool)),
        "dataset_1": summary(data == 1), "dataset_2": summary(data == 2),
        "walk_run": summary(np.isin(content, BLIND_CONTENTS)),
        "per_emotion": {f"{name} (dataset-{d})": summary((emotion == name) & (data == d))
                        for name, d in sorted({(e, int(d)) for e, d in zip(emotion, data)})},
        "confusion": confusion_matrix(truth, named),
        "misread": [{"clip": c, "read_as": str(n), "label": str(t)}
                    for c, n, t in zip(clips, named, truth) if n != t],
    }

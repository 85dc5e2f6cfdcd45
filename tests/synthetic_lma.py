"""Synthetic LMA datasets with the real table schema (:data:`eemc.dataset.COLUMNS`).

The training tests (``test_classifier.py``, ``test_generators.py``) each choose
how features depend on emotion; the rows of one clip and the file written are
laid out here once.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from eemc.lma import FEATURE_SETS, LMAConfig


def clip_rows(clip_id: str, sub: int, emotion: str, pad, features: np.ndarray):
    """One walk clip's rows as a DataFrame with the dataset's columns.

    ``sub`` is the Bandai dataset number (1 or 2), ``pad`` the emotion's label
    (3,), ``features`` the clip's LMA feature sets (rows, F): F = 25 for the thesis
    set, 49 for the gait set (:data:`eemc.lma.FEATURE_SETS`, told apart by F);
    frame counters are those of 5-frame windows (4, 9, 14, ...).
    """
    import pandas as pd

    rows_per_clip, num_features = features.shape
    names = next(names for names in FEATURE_SETS.values() if len(names) == num_features)
    table = pd.DataFrame(features, columns=list(names))
    table.insert(0, "clip_id", clip_id)
    table.insert(1, "dataset", sub)
    table.insert(2, "content", "walk")
    table.insert(3, "style", emotion.lower())
    table.insert(4, "emotion", emotion)
    for column, value in zip("PAD", pad):
        table.insert(len(table.columns) - num_features, column, value)
    table.insert(len(table.columns) - num_features, "frame_counter", np.arange(rows_per_clip) * 5 + 4)
    return table


def dataset_table(clips, feature_set: str = "thesis"):
    """The clips' rows (from :func:`clip_rows`) as one table, numbered from 0, columns in order."""
    import pandas as pd

    from eemc import dataset

    return pd.concat(clips, ignore_index=True)[list(dataset.columns_of(feature_set))]


def write_dataset(table, path: Path) -> Path:
    """Write ``table`` as a dataset file with the manifest of the default LMA config of the
    table's feature set (:func:`eemc.lma.feature_set_of_columns`); ``path``."""
    from eemc import dataset
    from eemc.lma import feature_set_of_columns

    dataset.write_table(table, path)
    config = LMAConfig(feature_set=feature_set_of_columns(table.columns))
    dataset.manifest_path_for(path).write_text(json.dumps({"lma_config": config.to_dict()}))
    return path

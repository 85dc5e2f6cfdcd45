"""Mass LMA extraction and labelling of the Bandai dataset (thesis §5.1, Fig. 5.2).

The thesis's "Mass Kinematic LMA Extractor": every Bandai locomotion clip is
converted to humanoid3d (:func:`eemc.retarget.bvh_file_to_motion`), its LMA
feature sets are extracted (:mod:`eemc.lma`), and each set is labelled with
the clip's emotion and PAD (thesis Table 5.1, :mod:`eemc.emotions`).

Clips are ``dataset-{1|2}_{content}_{style}_{id}.bvh`` (the Bandai naming);
each may have a ``NAME.json`` sidecar ``{"content": i, "style": j}`` indexing
``cfg/content_label.txt`` and ``cfg/style_label.txt``, which is checked
against the name when present.

The dataset table (one row per feature set), columns :data:`COLUMNS`:
``clip_id`` (file stem), ``dataset`` (1 or 2), ``content`` (walk, run, ...),
``style`` (the Bandai style), ``emotion`` (Table 5.1 name, empty for
unlabelled styles), ``P``, ``A``, ``D`` (NaN when unlabelled),
``frame_counter`` (see :class:`eemc.lma.LMARecord`), then the features of the
config's feature set (:attr:`eemc.lma.LMAConfig.feature_names`: the thesis's 25, or
the ``gait`` set's 49) in that order and units.

Written as gzip CSV (floats to :data:`FLOAT_FORMAT`, gzip without a
timestamp, so the same input gives the same bytes) next to a manifest JSON
(command, data source and licence, LMAConfig, row counts, sha256).
"""
from __future__ import annotations

import gzip
import json
import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from eemc import emotions
from eemc.errors import InputError
from eemc.attribution import BANDAI_NAMCO
from eemc.files import atomic_write, sha256_of_file
from eemc.lma import (FEATURE_NAMES, FEATURE_SET_UNITS, FEATURE_SETS, LMAConfig, extract_lma_feature_sets,
                      feature_set_of_columns)
from eemc.parallel import process_map

CORE_CONTENTS: tuple[str, ...] = ("walk", "run", "dash")
"""Locomotion the thesis trained on (§5.1)."""
VARIANT_CONTENTS: tuple[str, ...] = ("walk-back", "walk-left", "walk-right",
                                     "walk-turn-left", "walk-turn-right")
"""Other locomotion kept in the table; training chooses whether to use it."""
LOCOMOTION_CONTENTS: tuple[str, ...] = CORE_CONTENTS + VARIANT_CONTENTS

META_COLUMNS: tuple[str, ...] = ("clip_id", "dataset", "content", "style", "emotion",
                                 "P", "A", "D", "frame_counter")
COLUMNS: tuple[str, ...] = META_COLUMNS + FEATURE_NAMES
"""The columns of a table of the thesis's feature set (:func:`columns_of` for any set)."""


def columns_of(feature_set: str) -> tuple[str, ...]:
    """The table's columns for feature set ``feature_set`` (:data:`eemc.lma.FEATURE_SETS`)."""
    return META_COLUMNS + FEATURE_SETS[feature_set]

CAPTURE_GROUPS: dict[tuple[int, str], str] = {
    **{(1, style): "1a" for style in ("active", "childish", "chimpira", "giant", "masculinity",
                                      "old", "tired")},
    **{(1, style): "1b" for style in ("angry", "feminine", "happy", "musical", "not-confident",
                                      "proud", "sad")},
    **{(2, style): "2a" for style in ("active", "elderly", "exhausted")},
    **{(2, style): "2b" for style in ("feminine", "youthful")},
    **{(2, style): "2c" for style in ("masculine", "normal")},
}
"""(dataset, style) -> capture group: clips that share a capture set-up, the closest the
files come to naming the actor (``scripts/capture_groups.py`` finds them from the hip's
rest height and checks this table).  Dataset-1's normal style was captured in both of its
set-ups: see :func:`capture_group`."""
_NORMAL_1A_CONTENTS = ("dash", "run", "walk-back")


def capture_group(dataset: int, style: str, content: str) -> str:
    """The capture group of a clip (:data:`CAPTURE_GROUPS`); dataset-1's normal dash, run
    and walk-back are in group 1a, its other normal clips in 1b."""
    if (dataset, style) == (1, "normal"):
        return "1a" if content in _NORMAL_1A_CONTENTS else "1b"
    return CAPTURE_GROUPS.get((int(dataset), style), f"{dataset}?")


FLOAT_FORMAT = "%.6g"
"""Six significant digits: far below the features' frame-to-frame variation."""

MANIFEST_FORMAT_VERSION = 1
MANIFEST_KIND = "lma_dataset"

DATA_SOURCE: dict[str, str] = {
    **BANDAI_NAMCO,
    "note": "Derived data: LMA features extracted from the dataset's clips; non-commercial "
            "use only, with attribution, as the source licence requires.",
}

_NAME = re.compile(r"^dataset-(?P<dataset>[12])_(?P<content>[a-z-]+)_(?P<style>[a-z-]+)"
                   r"_(?P<number>\d+)$")


# ------------------------------------------------------------------- clips
@dataclass(frozen=True)
class Clip:
    """One Bandai BVH clip and its labels."""

    path: Path
    clip_id: str
    dataset: int
    content: str
    style: str
    emotion: str | None
    """Table 5.1 emotion, None for the styles without one."""

    @property
    def pad(self) -> tuple[float, float, float] | None:
        return None if self.emotion is None else emotions.pad_of(self.emotion)

    @property
    def is_core(self) -> bool:
        return self.content in CORE_CONTENTS


def parse_clip_name(path: str | os.PathLike) -> Clip:
    """The clip a Bandai file name describes; InputError for a name that is not Bandai's."""
    path = Path(path)
    match = _NAME.match(path.stem)
    if match is None:
        raise InputError("not a Bandai clip name (dataset-N_content_style_id.bvh)", path)
    dataset = int(match["dataset"])
    style = match["style"]
    try:
        emotion = emotions.emotion_of_style(dataset, style)
    except KeyError:
        raise InputError(f"unknown style {style!r} for Bandai dataset {dataset}", path) from None
    return Clip(path, path.stem, dataset, match["content"], style, emotion)


def _check_sidecar(clip: Clip, labels: dict[Path, tuple[list[str], list[str]]]) -> None:
    """Compare the NAME.json sidecar (if any) with what the file name says."""
    sidecar = clip.path.with_suffix(".json")
    cfg = clip.path.parent.parent / "cfg"
    if not sidecar.exists() or not (cfg / "content_label.txt").exists():
        return
    if cfg not in labels:
        labels[cfg] = tuple(
            [line.strip() for line in (cfg / name).read_text().splitlines() if line.strip()]
            for name in ("content_label.txt", "style_label.txt"))
    contents, styles = labels[cfg]
    try:
        meta = json.loads(sidecar.read_text())
        content = contents[meta["content"]]
        style = styles[meta["style"]]
    except (json.JSONDecodeError, KeyError, IndexError, TypeError):
        raise InputError("not a valid Bandai label file", sidecar) from None
    prefix = f"dataset-{clip.dataset}_"
    if content != prefix + clip.content or style != prefix + clip.style:
        raise InputError(f"labels {content}, {style} do not match the file name", sidecar)


def find_clips(data_dir: str | os.PathLike, contents: Sequence[str] = LOCOMOTION_CONTENTS,
               include_unlabelled: bool = False) -> list[Clip]:
    """Bandai clips under ``data_dir`` (searched recursively), sorted by clip id.

    Keeps clips whose content is in ``contents``; styles without an emotion
    only with ``include_unlabelled``.
    """
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise InputError("not a folder", data_dir)
    labels: dict = {}
    clips = []
    for path in sorted(data_dir.rglob("*.bvh")):
        clip = parse_clip_name(path)
        if clip.content not in contents or (clip.emotion is None and not include_unlabelled):
            continue
        _check_sidecar(clip, labels)
        clips.append(clip)
    clips.sort(key=lambda c: c.clip_id)
    ids = [c.clip_id for c in clips]
    if len(set(ids)) != len(ids):
        duplicate = next(i for i in ids if ids.count(i) > 1)
        raise InputError(f"clip {duplicate} appears more than once", data_dir)
    return clips


# -------------------------------------------------------------- extraction
def default_loader(path: Path):
    """Bandai BVH -> humanoid3d Motion (thesis §5.7.1)."""
    from eemc.retarget import bvh_file_to_motion

    return bvh_file_to_motion(path)


@dataclass(frozen=True)
class ClipResult:
    clip: Clip
    frame_counters: np.ndarray
    features: np.ndarray
    num_frames: int
    error: str | None = None


def extract_clip(clip: Clip, config: LMAConfig,
                 loader: Callable[[Path], object] = default_loader) -> ClipResult:
    """Convert one clip and extract its feature sets; a failure becomes ``error``."""
    try:
        motion = loader(clip.path)
        sets = extract_lma_feature_sets(motion, config)
    except (InputError, ValueError, OSError) as exc:
        return ClipResult(clip, np.zeros(0, dtype=int), np.zeros((0, config.num_features)), 0,
                          f"{exc.__class__.__name__}: {exc}")
    return ClipResult(clip, sets.frame_counters, sets.features, motion.num_frames)


def _extract_task(task):
    clip, config, loader = task
    return extract_clip(clip, config, loader)


def extract_clips(clips: Sequence[Clip], config: LMAConfig = LMAConfig(), jobs: int = 1,
                  loader: Callable[[Path], object] = default_loader,
                  progress: bool = False, backend: str = "local",
                  address: str | None = None) -> list[ClipResult]:
    """:func:`extract_clip` for every clip, in order, over ``jobs`` processes (``backend``
    and ``address``: :func:`eemc.parallel.process_map`)."""
    tasks = [(clip, config, loader) for clip in clips]
    bar = _progress_bar(len(tasks), progress)
    results = []
    try:
        for result in process_map(_extract_task, tasks, jobs, chunksize=4, backend=backend,
                                  address=address):
            results.append(result)
            bar.update(1)
    finally:
        bar.close()
    return results


def _progress_bar(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="clip", disable=not enabled, file=sys.stderr,
                desc="LMA features")


def results_to_frame(results: Iterable[ClipResult], feature_set: str = "thesis"):
    """The dataset table (pandas DataFrame, :func:`columns_of` ``feature_set``) of extraction results."""
    import pandas as pd

    columns = columns_of(feature_set)

    parts = []
    for result in results:
        num = result.features.shape[0]
        if num == 0:
            continue
        clip = result.clip
        pad = clip.pad if clip.pad is not None else (np.nan, np.nan, np.nan)
        meta = {
            "clip_id": [clip.clip_id] * num,
            "dataset": np.full(num, clip.dataset),
            "content": [clip.content] * num,
            "style": [clip.style] * num,
            "emotion": [clip.emotion or ""] * num,
            "P": np.full(num, pad[0]), "A": np.full(num, pad[1]), "D": np.full(num, pad[2]),
            "frame_counter": result.frame_counters.astype(int),
        }
        features = dict(zip(FEATURE_SETS[feature_set], result.features.T))
        parts.append(pd.DataFrame({**meta, **features}, columns=list(columns)))
    if not parts:
        return pd.DataFrame({name: [] for name in columns}, columns=list(columns))
    return pd.concat(parts, ignore_index=True)


# ------------------------------------------------------------------ files
def manifest_path_for(output: str | os.PathLike) -> Path:
    """``NAME.manifest.json`` beside a dataset file ``NAME.csv.gz``."""
    output = Path(output)
    return output.with_name(output.name.split(".")[0] + ".manifest.json")


def write_table(frame, path: str | os.PathLike) -> None:
    """Write the table as gzip CSV, deterministically and atomically."""
    path = Path(path)
    if not path.name.endswith(".csv.gz"):
        raise InputError("the dataset is written as .csv.gz", path)
    text = frame.to_csv(index=False, float_format=FLOAT_FORMAT, lineterminator="\n")
    # gzip.compress writes neither a timestamp nor a file name into the header.
    with atomic_write(path, "wb") as handle:
        handle.write(gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0))


def read_dataset(path: str | os.PathLike, labelled_only: bool = True,
                 contents: Sequence[str] | None = None):
    """Read a dataset table (DataFrame) written by :func:`build_dataset`.

    Args:
        labelled_only: drop rows without an emotion (the training set).
        contents: keep only these contents (e.g. :data:`CORE_CONTENTS`); all if None.
    Raises:
        InputError: a missing file or one without the expected columns.
    """
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise InputError("file not found", path)
    try:
        frame = pd.read_csv(path, keep_default_na=False, na_values={"P": [""], "A": [""],
                                                                     "D": [""]})
    except (OSError, ValueError, EOFError) as exc:
        raise InputError(f"cannot read the dataset ({exc})", path) from None
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise InputError(f"not an LMA dataset: columns {missing} are missing", path)
    frame = frame[list(columns_of(feature_set_of_columns(frame.columns)))]
    if labelled_only:
        frame = frame[frame["emotion"] != ""]
    if contents is not None:
        frame = frame[frame["content"].isin(list(contents))]
    return frame.reset_index(drop=True)


@dataclass(frozen=True)
class BuildSummary:
    output: Path
    manifest: Path
    num_clips: int
    num_rows: int
    rows_per_emotion: dict[str, int]
    skipped: list[dict]
    seconds: float


def build_dataset(data_dir: str | os.PathLike, output: str | os.PathLike,
                  config: LMAConfig = LMAConfig(), jobs: int | None = None,
                  contents: Sequence[str] = LOCOMOTION_CONTENTS, include_unlabelled: bool = False,
                  limit: int | None = None, progress: bool = False,
                  loader: Callable[[Path], object] = default_loader,
                  command: str | None = None, backend: str = "local",
                  address: str | None = None) -> BuildSummary:
    """Build the LMA dataset of every Bandai locomotion clip under ``data_dir``.

    Writes ``output`` (.csv.gz) and its manifest (:func:`manifest_path_for`).
    Clips that fail to convert are skipped and listed in the manifest.

    Args:
        jobs: worker processes (default: all CPU cores).
        backend, address: where the clips are read (:func:`eemc.parallel.process_map`:
            local processes, or Ray tasks on this machine or a cluster that sees
            ``data_dir``); the table is the same either way.
        limit: only the first ``limit`` clips (by clip id), for quick checks.
        loader: BVH path -> Motion; a top-level function when ``jobs`` > 1.
        command: the command line recorded in the manifest.
    """
    started = time.perf_counter()
    output = Path(output)
    if not output.name.endswith(".csv.gz"):
        raise InputError("the dataset is written as .csv.gz", output)
    clips = find_clips(data_dir, contents, include_unlabelled)
    if limit is not None:
        clips = clips[:limit]
    if not clips:
        raise InputError("no Bandai locomotion clips found", data_dir)
    jobs = (os.cpu_count() or 1) if jobs is None else max(1, int(jobs))
    results = extract_clips(clips, config, jobs, loader, progress, backend, address)
    frame = results_to_frame(results, config.feature_set)
    skipped = [{"clip_id": r.clip.clip_id, "reason": r.error or "too short for one feature set"}
               for r in results if r.features.shape[0] == 0]
    write_table(frame, output)
    manifest = _manifest(output, frame, results, clips, config, contents, include_unlabelled,
                         skipped, data_dir, command)
    manifest_file = manifest_path_for(output)
    with atomic_write(manifest_file) as handle:
        json.dump(manifest, handle, indent=2)
        handle.write("\n")
    return BuildSummary(output, manifest_file, len(clips), len(frame),
                        manifest["rows_per_emotion"], skipped, time.perf_counter() - started)


def _counts(series) -> dict:
    counts = series.value_counts().items()
    return {str(k): int(v) for k, v in sorted(counts, key=lambda kv: str(kv[0]))}


def _manifest(output: Path, frame, results, clips, config, contents, include_unlabelled,
              skipped, data_dir, command) -> dict:
    from eemc import __version__

    labelled = frame[frame["emotion"] != ""]
    return {
        "format_version": MANIFEST_FORMAT_VERSION,
        "kind": MANIFEST_KIND,
        "file": output.name,
        "sha256": sha256_of_file(output),
        "bytes": output.stat().st_size,
        "command": command,
        "data_source": {**DATA_SOURCE, "folder": Path(data_dir).name},
        "eemc_version": __version__,
        "lma_config": config.to_dict(),
        "columns": list(columns_of(config.feature_set)),
        "feature_units": {name: FEATURE_SET_UNITS[name] for name in config.feature_names},
        "float_format": FLOAT_FORMAT,
        "contents": list(contents),
        "core_contents": list(CORE_CONTENTS),
        "include_unlabelled": include_unlabelled,
        "num_clips": len(clips),
        "num_frames": int(sum(r.num_frames for r in results)),
        "num_rows": int(len(frame)),
        "num_labelled_rows": int(len(labelled)),
        "rows_per_emotion": _counts(labelled["emotion"]),
        "clips_per_emotion": {str(k): int(v) for k, v in sorted(
            labelled.groupby("emotion")["clip_id"].nunique().items())},
        "rows_per_content": _counts(frame["content"]),
        "rows_per_dataset": _counts(frame["dataset"]),
        "rows_per_style": {f"{d}/{s}": int(n) for (d, s), n in sorted(
            frame.groupby(["dataset", "style"]).size().items())},
        "thesis_table_5_1_samples": dict(emotions.THESIS_SAMPLE_COUNTS),
        "skipped_clips": skipped,
    }

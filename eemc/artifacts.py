"""Models on disk: one folder per model, a manifest, no pickle (STYLE.md §7).

Every trained model the project ships or writes lives in its own folder::

    FOLDER/manifest.json     what the folder holds, and a sha256 of every payload
    FOLDER/<payloads>        XGBoost ``.ubj``/``.json``, arrays ``.npz``, plain ``.json``,
                             Keras ``.keras`` (:meth:`ArtifactWriter.save_keras`, loaded with
                             ``safe_mode=True`` by :meth:`Artifact.load_keras`)

``manifest.json`` fields:

- ``format_version`` (int) -- :data:`FORMAT_VERSION` of this module when written.
- ``kind`` (str) -- what the folder holds, e.g. ``"lma_to_pad_regressors"``.
- ``feature_names`` (list of str) -- the model's input columns, in order.
- ``labels`` (dict) -- what the outputs mean (names, ranges).
- ``config`` (dict) -- the training configuration (a frozen dataclass as a dict).
- ``data`` (dict) -- training data: source, licence, attribution.
- ``metrics`` (dict) -- evaluation results of this very model.
- ``files`` (dict) -- payload file name -> ``{"sha256": hex, "bytes": int}``.
- ``extra`` (dict) -- anything else the model's owner needs to rebuild it.
- ``created_utc`` (str) -- ISO 8601 time of writing.

This is the only module that saves or loads model files.  Loading checks the
manifest against what the caller expects (kind, format version, feature
names) and every payload against its sha256 before anything is parsed; any
mismatch is an :class:`~eemc.errors.InputError` naming the file.  Nothing is
ever unpickled: arrays are read with ``allow_pickle=False``.

Two families of folders keep manifests of their own layout, older than this
one and still read as they were written: the DeepMimic actors of
:mod:`eemc.sim.deepmimic_policy` (``kind``, ``format_version``, one ``payload``)
and the PPO checkpoints of :mod:`spacetime.checkpoints` (``format``,
``version``, a ``sha256`` table).  A :class:`ManifestLayout` says where such a
manifest names its family, its version and its payloads;
:meth:`ArtifactWriter.write_manifest_dict` writes one and :func:`open_folder`
checks and verifies it with the same code as this module's own.

Writing is all-or-nothing: payloads and manifest go into a temporary sibling
folder that replaces ``FOLDER`` only when the manifest has been written.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from eemc.errors import InputError
from eemc.attribution import BANDAI_NAMCO
from eemc.files import atomic_write, sha256_of_file  # noqa: F401 (re-exported)

FORMAT_VERSION = 1
"""Version of the folder layout and manifest schema; loading refuses any other."""

MANIFEST_NAME = "manifest.json"

BANDAI_NAMCO_DATA_SOURCE: dict[str, str] = {
    **BANDAI_NAMCO,
    "note": ("Derived data: trained on LMA features extracted from the dataset's clips; "
             "non-commercial use only, with attribution."),
}
"""The ``data`` block of every model trained on the Bandai-Namco clips (thesis §5.1)."""

_REQUIRED_FIELDS: dict[str, type] = {
    "format_version": int,
    "kind": str,
    "feature_names": list,
    "labels": dict,
    "config": dict,
    "data": dict,
    "metrics": dict,
    "files": dict,
}


def _check_payload_name(name: str) -> str:
    """A payload is a plain file name inside the folder: no folders, no manifest clash."""
    if (not isinstance(name, str) or not name or name != Path(name).name
            or name in (".", "..", MANIFEST_NAME) or name.startswith(".")):
        raise ValueError(f"invalid payload file name {name!r}: use a plain file name "
                         f"other than {MANIFEST_NAME}")
    return name


def jsonable(value: Any, allow_nan: bool = False) -> Any:
    """Plain JSON types from numpy scalars/arrays, tuples and Paths (for manifests and payloads).

    A NaN or infinite number is refused unless ``allow_nan`` (Python's ``json`` then writes
    ``NaN``/``Infinity``, which it reads back but strict JSON readers do not).
    """
    if isinstance(value, Mapping):
        return {str(key): jsonable(item, allow_nan) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(item, allow_nan) for item in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), allow_nan)
    if isinstance(value, np.generic):
        return jsonable(value.item(), allow_nan)
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not np.isfinite(value) and not allow_nan:
        raise ValueError("refusing to write a NaN or infinite number to JSON")
    return value


# ---------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------

class ArtifactWriter:
    """Write a model folder all-or-nothing.

    Usage::

        with ArtifactWriter("models/classifier") as writer:
            writer.save_xgboost("pleasure.ubj", booster)
            writer.save_json("scaler.json", {"mean": [...], "scale": [...]})
            writer.write_manifest(kind="lma_to_pad_regressors", feature_names=[...], ...)

    Payloads go into a temporary sibling folder; on leaving the block with a
    manifest written, it replaces ``folder``.  On an exception, or if no
    manifest was written, the temporary folder is removed and ``folder`` is
    left as it was.  An existing ``folder`` is only replaced if it is empty or
    is itself a model folder (has a ``manifest.json``), so a wrong ``--out``
    cannot wipe unrelated files.
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        if self.folder.exists():
            if not self.folder.is_dir():
                raise InputError("exists and is not a folder; cannot write a model there",
                                 self.folder)
            if any(self.folder.iterdir()) and not (self.folder / MANIFEST_NAME).exists():
                raise InputError(f"is not empty and has no {MANIFEST_NAME}; refusing to "
                                 "replace it with a model folder", self.folder)
        self._files: dict[str, dict[str, Any]] = {}
        self._staging: Path | None = None
        self._manifest_written = False

    # -- context manager ----------------------------------------------------
    def __enter__(self) -> "ArtifactWriter":
        self.folder.parent.mkdir(parents=True, exist_ok=True)
        self._staging = Path(tempfile.mkdtemp(prefix=f".{self.folder.name}.tmp-",
                                              dir=self.folder.parent))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._staging, 0o777 & ~umask)  # mkdtemp makes 0700; a model folder is a normal one
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        staging, self._staging = self._staging, None
        if staging is None:
            return
        if exc_type is not None or not self._manifest_written:
            shutil.rmtree(staging, ignore_errors=True)
            if exc_type is None:
                raise RuntimeError("ArtifactWriter closed without write_manifest(); "
                                   "nothing was written")
            return
        self._replace_folder(staging)

    def _replace_folder(self, staging: Path) -> None:
        old = None
        if self.folder.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{self.folder.name}.old-", dir=self.folder.parent))
            os.rmdir(old)
            os.replace(self.folder, old)
        try:
            os.replace(staging, self.folder)
        except BaseException:
            if old is not None:
                os.replace(old, self.folder)
            shutil.rmtree(staging, ignore_errors=True)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    # -- payloads -------------------------------------------------------------
    def path_for(self, name: str) -> Path:
        """Where to write payload ``name`` yourself (e.g. a Keras model); call :meth:`register` after."""
        if self._staging is None:
            raise RuntimeError("use ArtifactWriter as a context manager")
        if self._manifest_written:
            raise RuntimeError("the manifest is already written; payloads come first")
        return self._staging / _check_payload_name(name)

    def register(self, name: str) -> None:
        """Record the size and sha256 of a payload already written at :meth:`path_for`."""
        path = self.path_for(name)
        if not path.is_file():
            raise FileNotFoundError(f"payload {name} was not written")
        self._files[name] = {"sha256": sha256_of_file(path), "bytes": path.stat().st_size}

    def save_xgboost(self, name: str, booster) -> None:
        """An ``xgboost.Booster`` (or sklearn wrapper) in XGBoost's own format (``.ubj`` or ``.json``)."""
        if not name.endswith((".ubj", ".json")):
            raise ValueError(f"XGBoost payload {name!r} must end in .ubj or .json")
        booster = booster.get_booster() if hasattr(booster, "get_booster") else booster
        booster.save_model(str(self.path_for(name)))
        self.register(name)

    def save_json(self, name: str, obj: Any) -> None:
        """A JSON payload (numpy values converted; NaN refused)."""
        if not name.endswith(".json"):
            raise ValueError(f"JSON payload {name!r} must end in .json")
        text = json.dumps(jsonable(obj), indent=1, allow_nan=False)
        self.path_for(name).write_text(text + "\n", encoding="utf-8")
        self.register(name)

    def save_keras(self, name: str, model) -> None:
        """A Keras model in Keras's own ``.keras`` format (built-in layers only, so that
        :meth:`Artifact.load_keras` can load it with ``safe_mode=True``)."""
        if not name.endswith(".keras"):
            raise ValueError(f"Keras payload {name!r} must end in .keras")
        model.save(str(self.path_for(name)))
        self.register(name)

    def save_npz(self, name: str, **arrays: np.ndarray) -> None:
        """Numeric arrays in one compressed ``.npz`` (object arrays refused: they would need
        pickle).  Compressed: a PPO checkpoint's optimiser moments take a quarter less room."""
        if not name.endswith(".npz"):
            raise ValueError(f"array payload {name!r} must end in .npz")
        for key, array in arrays.items():
            if np.asarray(array).dtype == object:
                raise ValueError(f"array {key!r} has dtype object, which cannot be saved without pickle")
        np.savez_compressed(self.path_for(name), **{key: np.asarray(a) for key, a in arrays.items()})
        self.register(name)

    @property
    def files(self) -> dict[str, dict[str, Any]]:
        """Payload name -> ``{"sha256": hex, "bytes": int}`` of every payload saved so far."""
        return {name: dict(entry) for name, entry in self._files.items()}

    # -- manifest -------------------------------------------------------------
    def write_manifest(self, *, kind: str, feature_names: Sequence[str], labels: Mapping,
                       config: Mapping, data: Mapping, metrics: Mapping,
                       extra: Mapping | None = None) -> dict:
        """Write ``manifest.json`` listing every payload saved so far; returns the manifest."""
        manifest = {
            "format_version": FORMAT_VERSION,
            "kind": str(kind),
            "feature_names": [str(name) for name in feature_names],
            "labels": jsonable(labels),
            "config": jsonable(config),
            "data": jsonable(data),
            "metrics": jsonable(metrics),
            "files": dict(sorted(self._files.items())),
            "extra": jsonable(extra or {}),
            "created_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
        }
        return self.write_manifest_dict(manifest, indent=1)

    def write_manifest_dict(self, manifest: Mapping, *, indent: int = 2,
                            allow_nan: bool = False) -> dict:
        """Write ``manifest`` as ``manifest.json`` as it is: for a folder of another
        :class:`ManifestLayout`, whose owner lists the payloads (:attr:`files`) in it.
        Returns the manifest as written (numpy values converted)."""
        if self._staging is None:
            raise RuntimeError("use ArtifactWriter as a context manager")
        if not self._files:
            raise RuntimeError("a model folder needs at least one payload")
        manifest = jsonable(manifest, allow_nan)
        with atomic_write(self._staging / MANIFEST_NAME, encoding="utf-8") as handle:
            json.dump(manifest, handle, indent=indent, allow_nan=allow_nan)
            handle.write("\n")
        self._manifest_written = True
        return manifest


def remove_staging_leftovers(parent: str | os.PathLike) -> None:
    """Delete the temporary folders that a killed :class:`ArtifactWriter` left in ``parent``
    (call it before writing there again, when no other writer can be at work)."""
    for pattern in (".*.tmp-*", ".*.old-*"):
        for leftover in Path(parent).glob(pattern):
            if leftover.is_dir():
                shutil.rmtree(leftover, ignore_errors=True)


# ---------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------

def sha256_by_name(paths: Sequence[str | os.PathLike]) -> dict[str, str]:
    """Hex sha256 of each file, by file name (e.g. the files of a TensorFlow checkpoint)."""
    return {Path(path).name: sha256_of_file(path) for path in paths}


@dataclass(frozen=True)
class Artifact:
    """A verified model folder: its manifest was checked and every payload matched its sha256."""

    folder: Path
    manifest: dict = field(repr=False)
    files: tuple[str, ...]
    """The payloads the manifest lists, each verified."""

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(self.manifest.get("feature_names", ()))

    def path(self, name: str) -> Path:
        """Path of a payload listed in the manifest (for loaders outside this module, e.g. Keras)."""
        if name not in self.files:
            raise InputError(f"{MANIFEST_NAME} lists no file {name!r}; the model folder is "
                             "incomplete or from another version", self.folder)
        return self.folder / name

    def load_xgboost(self, name: str, nthread: int | None = None):
        """An ``xgboost.Booster`` from a ``.ubj``/``.json`` payload."""
        import xgboost

        path = self.path(name)
        params = {} if nthread is None else {"nthread": int(nthread)}
        try:
            booster = xgboost.Booster(params=params)
            booster.load_model(str(path))
        except xgboost.core.XGBoostError as exc:
            first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else "unreadable"
            raise InputError(f"not a readable XGBoost model ({first_line})", path) from None
        return booster

    def load_json(self, name: str) -> Any:
        path = self.path(name)
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"not valid JSON ({exc})", path) from None

    def load_keras(self, name: str):
        """A Keras model from a ``.keras`` payload, loaded with ``safe_mode=True`` (no Lambda
        layers, no arbitrary code) and not compiled.  Imports TensorFlow/Keras (seconds)."""
        path = self.path(name)
        try:
            import keras
        except ImportError:
            raise ImportError("loading a .keras model needs Keras and TensorFlow: "
                              "pip install tensorflow-cpu keras") from None
        try:
            return keras.saving.load_model(str(path), compile=False, safe_mode=True)
        except Exception as exc:  # Keras raises many types (ValueError, OSError, zipfile errors) for a bad archive
            first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else "unreadable"
            raise InputError(f"not a loadable Keras model ({exc.__class__.__name__}: {first_line})",
                             path) from None

    def load_npz(self, name: str) -> dict[str, np.ndarray]:
        path = self.path(name)
        try:
            with np.load(path, allow_pickle=False) as archive:
                return {key: archive[key] for key in archive.files}
        except (ValueError, OSError, EOFError) as exc:
            raise InputError(f"not a readable .npz array file ({exc})", path) from None


@dataclass(frozen=True)
class ManifestLayout:
    """Where a family of model folders names itself, its version and its payloads.

    This module's layout is :func:`load_artifact`'s (``kind``, ``format_version``,
    ``files``); the DeepMimic actors and the PPO checkpoints declare theirs next to
    their code, so that folders they wrote before this module read them still load.
    """

    what: str
    """What such a folder is, for messages: "model", "PPO checkpoint"."""
    tag_field: str
    """The manifest field naming the family ("kind", "format")."""
    tag: str
    """Its value for this family."""
    version_field: str
    """The manifest field holding the layout's version ("format_version", "version")."""
    version: int
    """The one version loading accepts."""
    payloads: Callable[[dict], Mapping[str, Any]]
    """The manifest's payload table: file name -> sha256 hex, or ``{"sha256": hex, "bytes": int}``."""
    required: tuple[str, ...] = ()
    """Payloads every folder of the family has (a manifest without one is refused)."""


def read_manifest_json(folder: str | os.PathLike, what: str = "model") -> dict:
    """The parsed ``manifest.json`` of ``folder`` (a JSON object; nothing else checked)."""
    folder = Path(folder)
    manifest_path = folder / MANIFEST_NAME
    if not folder.is_dir():
        raise InputError(f"{what} folder not found", folder)
    if not manifest_path.is_file():
        raise InputError(f"{what} folder has no {MANIFEST_NAME}", folder)
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"corrupted manifest, not valid JSON ({exc})", manifest_path) from None
    if not isinstance(manifest, dict):
        raise InputError("corrupted manifest, expected a JSON object", manifest_path)
    return manifest


def read_manifest(folder: str | os.PathLike) -> dict:
    """The parsed ``manifest.json`` of ``folder`` (schema checked, payloads not verified)."""
    manifest = read_manifest_json(folder)
    _check_fields(manifest, Path(folder) / MANIFEST_NAME)
    return manifest


def _check_fields(manifest: Mapping, manifest_path: Path) -> None:
    """Every field of this module's layout is there, of its type."""
    for key, kind in _REQUIRED_FIELDS.items():
        if not isinstance(manifest.get(key), kind) or (kind is int and isinstance(manifest[key], bool)):
            raise InputError(f"corrupted manifest, field {key!r} is missing or not a "
                             f"{kind.__name__}", manifest_path)


def check_layout(manifest: Mapping, folder: str | os.PathLike, layout: ManifestLayout) -> None:
    """Refuse a manifest of another family or version than ``layout``'s."""
    manifest_path = Path(folder) / MANIFEST_NAME
    tag = manifest.get(layout.tag_field)
    if tag != layout.tag:
        if isinstance(tag, str):
            raise InputError(f"holds a {tag!r} model, expected {layout.tag!r}", folder)
        raise InputError(f"is not a {layout.what}: its manifest has no {layout.tag_field} "
                         f"{layout.tag!r}", manifest_path)
    version = manifest.get(layout.version_field)
    if version != layout.version or isinstance(version, bool):
        raise InputError(f"manifest {layout.version_field.replace('_', ' ')} {version} is not the "
                         f"supported version {layout.version}; retrain or use a matching EEMC",
                         manifest_path)


def read_checked_manifest(folder: str | os.PathLike, layout: ManifestLayout) -> dict:
    """The manifest of ``folder``, of ``layout``'s family and version (payloads not verified)."""
    manifest = read_manifest_json(folder, layout.what)
    check_layout(manifest, folder, layout)
    return manifest


def _verified(folder: Path, manifest: dict, layout: ManifestLayout) -> Artifact:
    """The artifact, once every payload of the manifest's table exists and matches its sha256."""
    manifest_path = folder / MANIFEST_NAME
    try:
        table = layout.payloads(manifest)
        entries = {name: {"sha256": entry} if isinstance(entry, str) else entry
                   for name, entry in table.items()}
    except (AttributeError, KeyError, TypeError):
        raise InputError("corrupted manifest, no table of its payload files", manifest_path) from None
    for name in layout.required:
        if name not in entries:
            raise InputError(f"corrupted manifest, no sha256 for {name}", manifest_path)
    for name, entry in entries.items():
        try:
            _check_payload_name(name)
        except ValueError:
            raise InputError(f"corrupted manifest, bad file name {name!r}", manifest_path) from None
        if not isinstance(entry, dict) or not isinstance(entry.get("sha256"), str):
            raise InputError(f"corrupted manifest, no sha256 for {name}", manifest_path)
        path = folder / name
        if not path.is_file():
            raise InputError("model file missing (listed in the manifest)", path)
        if "bytes" in entry and path.stat().st_size != entry["bytes"]:
            raise InputError(f"model file has {path.stat().st_size} bytes, the manifest says "
                             f"{entry['bytes']}: corrupted or changed after training", path)
        if sha256_of_file(path) != entry["sha256"]:
            raise InputError("model file does not match its sha256 in the manifest: "
                             "corrupted or changed after training", path)
    return Artifact(folder=folder, manifest=manifest, files=tuple(entries))


def open_folder(folder: str | os.PathLike, layout: ManifestLayout) -> Artifact:
    """Open and verify a model folder of ``layout`` (see :func:`load_artifact` for this
    module's own, which also checks feature names).

    Raises:
        InputError: missing folder or manifest, a manifest of another family or version,
            a payload missing, of the wrong size, or whose sha256 does not match.
    """
    folder = Path(folder)
    return _verified(folder, read_checked_manifest(folder, layout), layout)


def _own_layout(kind: str) -> ManifestLayout:
    return ManifestLayout(what="model", tag_field="kind", tag=kind, version_field="format_version",
                          version=FORMAT_VERSION, payloads=lambda manifest: manifest["files"])


def load_artifact(folder: str | os.PathLike, *, kind: str,
                  feature_names: Sequence[str] | None = None) -> Artifact:
    """Open and verify a model folder written by :class:`ArtifactWriter`.

    Args:
        folder: the model folder.
        kind: the ``kind`` the caller can use; any other is refused.
        feature_names: if given, the manifest's ordered feature names must equal these.

    Raises:
        InputError: missing folder or manifest, a manifest of another format
            version or kind, different feature names, a payload missing, of the
            wrong size, or whose sha256 does not match (corrupted or edited).
    """
    folder = Path(folder)
    layout = _own_layout(kind)
    manifest = read_checked_manifest(folder, layout)   # another family's folder: said so first
    _check_fields(manifest, folder / MANIFEST_NAME)
    if feature_names is not None and list(manifest["feature_names"]) != list(feature_names):
        expected, found = list(feature_names), list(manifest["feature_names"])
        detail = (f"{len(found)} features, expected {len(expected)}" if len(found) != len(expected)
                  else next(f"feature {i} is {a!r}, expected {b!r}"
                            for i, (a, b) in enumerate(zip(found, expected)) if a != b))
        raise InputError(f"model was trained on different LMA features ({detail}); retrain it",
                         folder / MANIFEST_NAME)
    return _verified(folder, manifest, layout)

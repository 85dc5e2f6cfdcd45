"""eemc.artifacts: model folders with manifests, verified on load, never pickled."""
from __future__ import annotations

import json

import numpy as np
import pytest

from eemc import artifacts
from eemc.errors import InputError

FEATURES = ("a", "b", "c")


def _booster():
    import xgboost

    rng = np.random.default_rng(0)
    features = rng.normal(size=(64, 3))
    matrix = xgboost.DMatrix(features, label=features[:, 0] * 2.0)
    return xgboost.train({"max_depth": 2, "nthread": 1, "verbosity": 0}, matrix, num_boost_round=5), features


def _write(folder, booster=None):
    booster = booster or _booster()[0]
    with artifacts.ArtifactWriter(folder) as writer:
        writer.save_xgboost("model.ubj", booster)
        writer.save_json("scaler.json", {"mean": np.zeros(3), "scale": np.ones(3)})
        writer.save_npz("arrays.npz", weights=np.arange(6.0).reshape(2, 3))
        return writer.write_manifest(kind="test_model", feature_names=FEATURES, labels={"out": "x"},
                                     config={"seed": 1}, data=artifacts.BANDAI_NAMCO_DATA_SOURCE,
                                     metrics={"mae": 0.1})


def test_round_trip_restores_payloads_and_predictions(tmp_path):
    booster, features = _booster()
    manifest = _write(tmp_path / "model", booster)
    artifact = artifacts.load_artifact(tmp_path / "model", kind="test_model", feature_names=FEATURES)
    assert artifact.feature_names == FEATURES
    assert set(manifest["files"]) == {"model.ubj", "scaler.json", "arrays.npz"}
    assert artifact.manifest["data"]["licence"] == "CC BY-NC 4.0"
    np.testing.assert_array_equal(artifact.load_npz("arrays.npz")["weights"], np.arange(6.0).reshape(2, 3))
    assert artifact.load_json("scaler.json") == {"mean": [0.0, 0.0, 0.0], "scale": [1.0, 1.0, 1.0]}
    loaded = artifact.load_xgboost("model.ubj")
    np.testing.assert_array_equal(loaded.inplace_predict(features), booster.inplace_predict(features))


def test_corrupted_payload_is_refused_naming_the_file(tmp_path):
    _write(tmp_path / "model")
    payload = tmp_path / "model" / "model.ubj"
    data = bytearray(payload.read_bytes())
    data[len(data) // 2] ^= 0xFF  # same size, one flipped byte
    payload.write_bytes(bytes(data))
    with pytest.raises(InputError, match="model.ubj.*sha256"):
        artifacts.load_artifact(tmp_path / "model", kind="test_model")


def test_truncated_and_missing_payloads_are_refused(tmp_path):
    _write(tmp_path / "model")
    (tmp_path / "model" / "scaler.json").write_text("{")
    with pytest.raises(InputError, match="scaler.json"):
        artifacts.load_artifact(tmp_path / "model", kind="test_model")
    (tmp_path / "model" / "scaler.json").unlink()
    with pytest.raises(InputError, match="scaler.json: model file missing"):
        artifacts.load_artifact(tmp_path / "model", kind="test_model")


@pytest.mark.parametrize("edit, message", [
    (lambda m: m.update(format_version=99), "format version 99"),
    (lambda m: m.update(kind="other"), "'other' model"),
    (lambda m: m.update(feature_names=["a", "x", "c"]), "feature 1 is 'x', expected 'b'"),
    (lambda m: m.update(feature_names=["a"]), "1 features, expected 3"),
    (lambda m: m.pop("files"), "field 'files'"),
    (lambda m: m["files"].update({"../evil.ubj": {"sha256": "0"}}), "bad file name"),
])
def test_manifest_mismatch_is_refused(tmp_path, edit, message):
    _write(tmp_path / "model")
    _edit_manifest(tmp_path / "model", edit)
    with pytest.raises(InputError, match=message):
        artifacts.load_artifact(tmp_path / "model", kind="test_model", feature_names=FEATURES)


def _edit_manifest(folder, edit) -> None:
    """Apply ``edit`` to the parsed manifest of ``folder`` and write it back."""
    manifest_path = folder / artifacts.MANIFEST_NAME
    manifest = json.loads(manifest_path.read_text())
    edit(manifest)
    manifest_path.write_text(json.dumps(manifest))


def test_missing_folder_or_manifest(tmp_path):
    with pytest.raises(InputError, match="model folder not found"):
        artifacts.load_artifact(tmp_path / "nothing", kind="test_model")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="has no manifest.json"):
        artifacts.load_artifact(tmp_path / "empty", kind="test_model")
    (tmp_path / "empty" / "manifest.json").write_text("not json")
    with pytest.raises(InputError, match="corrupted manifest"):
        artifacts.load_artifact(tmp_path / "empty", kind="test_model")


def test_failed_write_leaves_the_old_folder_untouched(tmp_path):
    folder = tmp_path / "model"
    _write(folder)
    before = {path.name: path.read_bytes() for path in folder.iterdir()}
    with pytest.raises(RuntimeError, match="boom"):
        with artifacts.ArtifactWriter(folder) as writer:
            writer.save_json("scaler.json", {"mean": [9.0]})
            raise RuntimeError("boom")
    assert {path.name: path.read_bytes() for path in folder.iterdir()} == before
    assert [path.name for path in tmp_path.iterdir()] == ["model"]  # no temporary left behind


def test_writer_refuses_to_replace_an_unrelated_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("keep me")
    with pytest.raises(InputError, match="refusing to replace"):
        artifacts.ArtifactWriter(tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "keep me"


def test_object_arrays_and_nan_are_refused(tmp_path):
    with artifacts.ArtifactWriter(tmp_path / "model") as writer:
        with pytest.raises(ValueError, match="pickle"):
            writer.save_npz("bad.npz", names=np.array(["x", None], dtype=object))
        with pytest.raises(ValueError, match="NaN"):
            writer.save_json("bad.json", {"value": float("nan")})
        writer.save_json("ok.json", {"value": 1})
        writer.write_manifest(kind="k", feature_names=[], labels={}, config={}, data={}, metrics={})
    assert sorted(p.name for p in (tmp_path / "model").iterdir()) == ["manifest.json", "ok.json"]


def test_model_folder_gets_normal_permissions(tmp_path):
    import os

    _write(tmp_path / "model")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "model").stat().st_mode & 0o777 == 0o777 & ~umask


# ---------------------------------------------------------------------------
# Folders of another layout (DeepMimic actors, PPO checkpoints)
# ---------------------------------------------------------------------------

LAYOUT = artifacts.ManifestLayout(what="test folder", tag_field="format", tag="t",
                                  version_field="version", version=2,
                                  payloads=lambda manifest: manifest["sha256"],
                                  required=("a.npz",))


def _write_layout(folder):
    with artifacts.ArtifactWriter(folder) as writer:
        writer.save_npz("a.npz", x=np.arange(3))
        writer.save_json("b.json", {"v": 1})
        hashes = {name: entry["sha256"] for name, entry in writer.files.items()}
        return writer.write_manifest_dict({"format": "t", "version": 2, "best": -float("inf"),
                                           "sha256": hashes}, allow_nan=True)


def test_a_folder_of_another_layout_round_trips(tmp_path):
    _write_layout(tmp_path / "folder")
    artifact = artifacts.open_folder(tmp_path / "folder", LAYOUT)
    assert artifact.files == ("a.npz", "b.json")
    np.testing.assert_array_equal(artifact.load_npz("a.npz")["x"], np.arange(3))
    assert artifact.load_json("b.json") == {"v": 1}
    assert artifact.manifest["best"] == -float("inf")   # allowed: Python's json reads it back
    with pytest.raises(InputError, match="lists no file 'c.json'"):
        artifact.path("c.json")


@pytest.mark.parametrize("edit, message", [
    (lambda m: m.update(format="u"), "holds a 'u' model, expected 't'"),
    (lambda m: m.pop("format"), "is not a test folder"),
    (lambda m: m.update(version=1), "manifest version 1 is not the supported version 2"),
    (lambda m: m["sha256"].pop("a.npz"), "no sha256 for a.npz"),
    (lambda m: m.update(sha256=["a.npz"]), "no table of its payload files"),
    (lambda m: m["sha256"].update({"b.json": "0" * 64}), "b.json: model file does not match its sha256"),
    (lambda m: m["sha256"].update({"../c.json": "0" * 64}), "bad file name"),
])
def test_a_folder_of_another_layout_is_checked(tmp_path, edit, message):
    _write_layout(tmp_path / "folder")
    _edit_manifest(tmp_path / "folder", edit)
    with pytest.raises(InputError, match=message):
        artifacts.open_folder(tmp_path / "folder", LAYOUT)


def test_a_manifest_dict_refuses_nan_unless_allowed(tmp_path):
    with artifacts.ArtifactWriter(tmp_path / "model") as writer:
        writer.save_json("ok.json", {"value": 1})
        with pytest.raises(ValueError, match="NaN"):
            writer.write_manifest_dict({"format": "t", "best": float("nan")})
        writer.write_manifest_dict({"format": "t", "value": np.float32(0.5)})
    assert json.loads((tmp_path / "model" / "manifest.json").read_text()) == {"format": "t", "value": 0.5}


def test_staging_leftovers_are_removed(tmp_path):
    for name in (".model.tmp-abc", ".model.old-def", "model"):
        (tmp_path / name).mkdir()
    (tmp_path / ".notes.txt.123.tmp").write_text("an atomic_write temporary, not a folder")
    artifacts.remove_staging_leftovers(tmp_path)
    assert sorted(path.name for path in tmp_path.iterdir()) == [".notes.txt.123.tmp", "model"]

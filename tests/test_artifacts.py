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
    manifest_path = tmp_path / "model" / artifacts.MANIFEST_NAME
    manifest = json.loads(manifest_path.read_text())
    edit(manifest)
    manifest_path.write_text(json.dumps(manifest))
    with pytest.raises(InputError, match=message):
        artifacts.load_artifact(tmp_path / "model", kind="test_model", feature_names=FEATURES)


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

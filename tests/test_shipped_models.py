"""The model files the repository ships load as they are on disk, and loading writes nothing.

Every loader goes through :mod:`eemc.artifacts`, which checks each manifest against its
layout and each payload against its sha256 before parsing it: the classifier, the
generators and the style model in this module's layout, the PPO checkpoints of
``models/policies`` (written before the trainer wrote through :mod:`eemc.artifacts`) in
theirs, and the policies the run files of ``data/policies`` name.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eemc import artifacts
from eemc.files import sha256_of_file
from eemc.lma import NUM_FEATURES

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "models"
RUN_FILES = REPO / "data" / "policies"
PPO_RUN = MODELS / "policies" / "walk"


def _digests(*folders: Path) -> dict[str, str]:
    return {str(path.relative_to(REPO)): sha256_of_file(path)
            for folder in folders for path in sorted(folder.rglob("*")) if path.is_file()}


@pytest.fixture(scope="module", autouse=True)
def files_stay_as_they_are():
    """Around every test here: the shipped files are byte for byte what they were."""
    before = _digests(MODELS, RUN_FILES)
    yield
    assert _digests(MODELS, RUN_FILES) == before


def test_the_classifier_loads_and_is_a_pad_model():
    from eemc.classifier import PadModel, load_pad_regressor

    from eemc.classifier import THESIS_MODEL_DIR
    from eemc.lma import FEATURE_SETS

    regressor = load_pad_regressor()
    assert isinstance(regressor, PadModel) and regressor.num_features == len(FEATURE_SETS["gait"])
    pad = regressor.predict(regressor.scaler.mean[None, :])
    assert pad.shape == (1, 3) and np.all(np.abs(pad) <= 1.0)
    regressor = load_pad_regressor(THESIS_MODEL_DIR)
    assert isinstance(regressor, PadModel) and regressor.num_features == NUM_FEATURES
    pad = regressor.predict(regressor.scaler.mean[None, :])
    assert pad.shape == (1, 3) and np.all(np.abs(pad) <= 1.0)


@pytest.mark.parametrize("method, decoder_source", [("direct", "npz"), ("ae", "npz"),
                                                    ("ae", "keras")])
def test_the_generators_load(method, decoder_source):
    """The default generators speak the gait set, the thesis's the 25 features."""
    from eemc.generators import THESIS_MODEL_DIR, load_generator
    from eemc.lma import FEATURE_SETS

    for folder, count in ((None, len(FEATURE_SETS["gait"])), (THESIS_MODEL_DIR, NUM_FEATURES)):
        options = {} if folder is None else {"folder": folder}
        generator = load_generator(method, decoder_source=decoder_source, **options)
        features = generator.generate([0.5, 0.2, -0.1])
        assert np.asarray(features).shape[-1] == count and np.all(np.isfinite(features))


def test_the_gait_classifier_and_generators_load():
    """models/classifier_gait and models/generators_gait: the 49 features of the gait set;
    the generators were relabelled by that classifier (its payloads' sha256 are in their manifests)."""
    from eemc.classifier import load_pad_regressor
    from eemc.generators import load_generator
    from eemc.lma import FEATURE_SETS

    classifier = load_pad_regressor(MODELS / "classifier_gait")
    assert classifier.feature_names == FEATURE_SETS["gait"]
    assert classifier.manifest["data"]["training_file"] == "lma_dataset_gait_15.csv.gz"
    assert classifier.manifest["data"]["licence"] == "CC BY-NC 4.0"
    assert classifier.manifest["config"]["chosen_preparation"]["mirror"]
    for method in ("ae", "direct"):
        generator = load_generator(method, MODELS / "generators_gait")
        assert generator.feature_names == FEATURE_SETS["gait"]
        assert generator.manifest["data"]["relabelled_by"]["files"] == classifier.manifest["files"]
        features = generator.generate([-0.6, -0.4, -0.3])
        assert features.shape == (49,) and np.all(np.isfinite(features)) and np.all(features[:NUM_FEATURES] >= 0)
        assert classifier.predict(features[None, :]).shape == (1, 3)


def test_the_gait_autoencoder_has_its_refit_decoder_and_round_trips_the_user_test_emotions():
    """The shipped gait AutoEncoder was trained with --decoder-refit (kept: it validated better),
    and its features for each user-test emotion read back as that emotion (docs/generators.md)."""
    from eemc import emotions
    from eemc.classifier import load_pad_regressor
    from eemc.generators import load_generator

    generator = load_generator("ae", MODELS / "generators_gait")
    assert generator.manifest["config"]["training"]["decoder_refit"]
    assert generator.manifest["metrics"]["decoder_refit"]["kept"]
    classifier = load_pad_regressor(MODELS / "classifier_gait")
    pads = np.array([emotions.PRESETS[name] for name in emotions.USER_TEST_EMOTIONS])
    readings = classifier.predict(generator.generate(pads))
    assert [emotions.closest_emotion(pad).name for pad in readings] == list(emotions.USER_TEST_EMOTIONS)


def test_the_style_model_loads():
    from eemc.synthesis.style import load_style_model

    model = load_style_model()
    assert set(model.contents) and model.manifest["kind"]


def _played_checkpoints() -> list[str]:
    """The checkpoints the shipped spacetime run files play (repository-relative)."""
    import json

    folder = Path(__file__).resolve().parents[1] / "data" / "policies"
    runs = [json.loads(path.read_text()) for path in sorted(folder.glob("*.json"))]
    return sorted({run["ckpt"] for run in runs if run.get("policy_format") == "spacetime_ppo"})


@pytest.mark.parametrize("name", _played_checkpoints())
def test_the_ppo_checkpoints_load_for_acting(name):
    from spacetime import checkpoints

    folder = Path(__file__).resolve().parents[1] / name
    checkpoint = checkpoints.open_checkpoint(folder)
    assert set(checkpoint.files) == set(checkpoints.PAYLOADS)
    snapshot = checkpoints.load_policy(folder)
    spaces = snapshot.manifest["spaces"]
    actions = snapshot.act(np.zeros((2, spaces["obs_dim"])))
    assert actions.shape == (2, spaces["act_dim"]) and np.all(np.isfinite(actions))


@pytest.mark.parametrize("name", _played_checkpoints())
def test_the_ppo_checkpoints_name_their_data_files_inside_the_repository(name):
    """The bounds and reference a checkpoint's environment reads are repository files, named
    relative to it (a run trained from a copy elsewhere must not ship that copy's paths)."""
    from spacetime import checkpoints
    from spacetime.env import resolve_data_path

    folder = Path(__file__).resolve().parents[1] / name
    env_args = checkpoints.load_policy(folder).manifest["metadata"]["env_args"]
    for key in ("bound", "motion", "motion_file"):
        if env_args.get(key):
            assert not Path(env_args[key]).is_absolute(), (key, env_args[key])
            assert resolve_data_path(env_args[key]).is_file(), (key, env_args[key])


def test_a_shipped_run_folder_resolves_to_its_best_checkpoint():
    """Only the played checkpoint is shipped (no latest.json): --ckpt RUN resumes from best."""
    from spacetime import checkpoints

    assert not (PPO_RUN / "checkpoints" / "latest.json").exists()
    assert checkpoints.resolve(PPO_RUN) == PPO_RUN / "checkpoints" / "best"


def test_a_checkpoint_without_policy_npz_acts_from_actor_keras(tmp_path):
    """Checkpoints written before policy.npz existed: acting reads the Keras actor."""
    import json
    import shutil

    from spacetime import checkpoints

    best = PPO_RUN / "checkpoints" / "best"
    old = tmp_path / "old"
    shutil.copytree(best, old)
    (old / "policy.npz").unlink()
    manifest = json.loads((old / "manifest.json").read_text())
    del manifest["sha256"]["policy.npz"]
    (old / "manifest.json").write_text(json.dumps(manifest, indent=2))
    observations = np.random.default_rng(0).standard_normal((3, manifest["spaces"]["obs_dim"]))
    np.testing.assert_allclose(checkpoints.load_policy(old).act(observations),
                               checkpoints.load_policy(best).act(observations), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("run_file", sorted(p.name for p in RUN_FILES.glob("*.json")))
def test_the_run_files_policies_load(run_file, tmp_path, monkeypatch):
    """data/policies: the PPO walk, and DeepMimic's walk (a TensorFlow checkpoint of
    pybullet_data, converted into a private npz cache here)."""
    from eemc.sim import policy_run

    monkeypatch.setenv(policy_run.CACHE_ENV_VAR, str(tmp_path / "cache"))
    run = policy_run.load_run_file(RUN_FILES / run_file)
    policy, reference = policy_run.load_policy(run)
    assert policy is not None and reference.loop


def test_an_unknown_layout_is_refused():
    """A PPO checkpoint is not a classifier folder, nor a DeepMimic actor."""
    from eemc.errors import InputError
    from eemc.sim.deepmimic_policy import MANIFEST_LAYOUT
    from spacetime import checkpoints

    with pytest.raises(InputError, match="'lma_to_pad_regressors' model"):
        artifacts.open_folder(MODELS / "classifier", MANIFEST_LAYOUT)
    with pytest.raises(InputError, match="is not a PPO checkpoint"):
        checkpoints.open_checkpoint(MODELS / "classifier")
    with pytest.raises(InputError, match="is not a model"):
        artifacts.load_artifact(PPO_RUN / "checkpoints" / "best", kind="lma_to_pad_regressors")

"""Arguments files (Table 5.5, Listing 5.3), training a spacetime run end to end, and playing it."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from eemc.errors import InputError
from spacetime import launch

REPO = Path(__file__).resolve().parents[2]

LISTING_5_3 = {  # verbatim keys and values of thesis Listing 5.3 (its trailing comma removed)
    "env_name": "spacetime",
    "env_args": {"task": "run", "model": "humanoid3d", "engine": "pybullet", "contact": "walk",
                 "self_collision": True, "enable_draw": False, "record_contact": False,
                 "record_torques": False, "use_global_root_ori": True, "heading_vec": [1, 0, 0],
                 "use_spacetime_bounds": True, "bound": "data/bounds/default.txt",
                 "rel_root_pos": False, "rel_root_ori": False, "rel_endeffector": True},
    "model_args": {"noise": 0.1, "with_ffc": True},
    "train_args": {"iter_num": 6000, "gamma": 0.95, "use_importance_sampling": True,
                   "num_segments": 10},
}


def _write(tmp_path, data, name="args.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_listing_5_3_is_accepted(tmp_path):
    args = launch.read_arguments(_write(tmp_path, LISTING_5_3))
    config = launch.ppo_config(args)
    assert config.num_iterations == 6000 and config.gamma == 0.95
    assert config.use_importance_sampling and config.num_segments == 10
    assert config.action_noise == 0.1 and not config.learn_action_noise
    assert config.value_range == pytest.approx((0.0, 20.0))  # survival reward: [0, 1/(1-gamma)]
    assert config.normalizer_skip == (0,) and config.eval_mode == "test"
    launch.check_environment(args)  # every env_arg is understood (the run reference exists)


def test_shipped_walk_arguments():
    args = launch.read_arguments(REPO / "data" / "train_args" / "walk.json")
    config = launch.ppo_config(args)
    assert args.env_args["task"] == "walk" and config.hidden_sizes == (512, 256)


@pytest.mark.parametrize("change, message", [
    ({"extra": 1}, "unknown top-level"),
    ({"model_args": {"dropout": 0.5}}, "unknown model_args"),
    ({"train_args": {"use_state_evolution": True}}, "not implemented"),
    ({"train_args": {"learning_rate": 1}}, "unknown PPO settings"),
    ({"train_args": {"gamma": 1.5}}, "gamma"),
])
def test_bad_arguments_files(tmp_path, change, message):
    data = {**LISTING_5_3, **change}
    with pytest.raises(InputError, match=message):
        launch.ppo_config(launch.read_arguments(_write(tmp_path, data)))


def test_training_refuses_a_window(tmp_path):
    data = {**LISTING_5_3, "env_args": {**LISTING_5_3["env_args"], "enable_draw": True}}
    with pytest.raises(InputError, match="enable_draw"):
        launch.env_factories(launch.read_arguments(_write(tmp_path, data)), 1)


def test_bad_env_args(tmp_path):
    data = {**LISTING_5_3, "env_args": {**LISTING_5_3["env_args"], "gravity": 3}}
    with pytest.raises(InputError, match="bad env_args"):
        launch.check_environment(launch.read_arguments(_write(tmp_path, data)))


TINY = {**LISTING_5_3,
        "env_args": {**LISTING_5_3["env_args"], "task": "walk"},
        "model_args": {"noise": 0.1, "with_ffc": True, "hidden_sizes": [8, 8]},
        "train_args": {"iter_num": 1, "gamma": 0.95, "use_importance_sampling": True,
                       "num_segments": 10, "samples_per_iteration": 64, "envs_per_worker": 1,
                       "num_epochs": 1, "minibatch_size": 32, "eval_every": 1}}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    args_file = _write(folder, TINY)
    result = launch.run_training(args_file, run_id="tiny", workers=0, out=folder, progress=False)
    return folder / "tiny", result


def test_training_a_spacetime_run(tiny_run):
    run_dir, result = tiny_run
    assert result["iteration"] == 1 and result["total_samples"] == 64
    assert "eval/seconds" in result
    manifest = json.loads((run_dir / "checkpoints" / "iter_000001" / "manifest.json").read_text())
    assert manifest["metadata"]["env_args"]["task"] == "walk"
    assert json.loads((run_dir / "arguments.json").read_text())["env_name"] == "spacetime"
    with pytest.raises(InputError, match="already has checkpoints"):
        launch.run_training(run_dir.parent / "args.json", run_id="tiny", workers=0,
                            out=run_dir.parent, progress=False)


def test_a_run_resumed_without_an_id_goes_on_in_its_own_folder(tiny_run, tmp_path, monkeypatch):
    """--ckpt RUN without --id resumes RUN itself, not the task's default run (``walk``, a
    shipped policy's folder): a copy of the tiny run, resumed by its folder alone, gets its
    second iteration there and nothing is written to the default output."""
    import shutil

    run_dir, _ = tiny_run
    copy = tmp_path / "elsewhere" / "tiny_copy"
    shutil.copytree(run_dir, copy)
    default = tmp_path / "default_out"
    monkeypatch.setattr(launch, "DEFAULT_OUT", default)
    args_file = _write(tmp_path, {**TINY, "train_args": {**TINY["train_args"], "iter_num": 2}})
    result = launch.run_training(args_file, workers=0, ckpt=str(copy), progress=False)
    assert result["iteration"] == 2
    assert (copy / "checkpoints" / "iter_000002" / "manifest.json").is_file()
    assert not default.exists()
    # with another parent folder given, the run keeps its name under it
    moved = launch.run_training(args_file, workers=0, ckpt=str(copy), out=tmp_path / "other",
                                iterations=3, progress=False)
    assert moved["iteration"] == 3 and (tmp_path / "other" / "tiny_copy" / "checkpoints").is_dir()


def test_a_warm_started_run_begins_with_the_other_runs_policy(tiny_run, tmp_path):
    """--init: the new run's first learner has the other run's weights and normaliser, and
    its own counters and optimiser start at zero."""
    import numpy as np

    from spacetime import checkpoints

    run_dir, _ = tiny_run
    source = checkpoints.open_checkpoint(checkpoints.resolve(run_dir))
    args_file = _write(tmp_path, TINY)
    result = launch.run_training(args_file, run_id="warm", workers=0, out=tmp_path,
                                 init=str(run_dir), progress=False)
    assert result["iteration"] == 1 and result["total_samples"] == 64     # counted afresh
    first = checkpoints.open_checkpoint(tmp_path / "warm" / "checkpoints" / "iter_000001")
    assert first.manifest["metadata"]["init"] == str(source.folder)
    assert first.manifest["trainer"]["iteration"] == 1
    before = source.load_npz("state.npz")
    after = first.load_npz("state.npz")
    # One small update moves the weights a little from the source's, not from a fresh draw.
    start = source.load_keras("actor.keras").get_weights()
    moved = first.load_keras("actor.keras").get_weights()
    assert all(np.abs(a - b).max() < 0.05 for a, b in zip(start, moved))
    np.testing.assert_allclose(after["log_std"], before["log_std"], atol=0.05)
    with pytest.raises(InputError, match="not both"):
        launch.run_training(args_file, run_id="both", workers=0, out=tmp_path, ckpt=str(run_dir),
                            init=str(run_dir), progress=False)
    with pytest.raises(InputError, match="hidden layers"):
        other = _write(tmp_path, {**TINY, "model_args": {**TINY["model_args"],
                                                         "hidden_sizes": [4, 4]}}, "other.json")
        launch.run_training(other, run_id="other", workers=0, out=tmp_path, init=str(run_dir),
                            progress=False)


def test_play_command_on_a_run_file(tiny_run, tmp_path):
    run_dir, _ = tiny_run
    run_file = _write(tmp_path, {"env_name": "spacetime", "env_args": {"task": "walk"},
                                 "policy_format": "spacetime_ppo",
                                 "ckpt": str(run_dir / "checkpoints" / "best")}, "walk_run.json")
    record = tmp_path / "played.json"
    completed = subprocess.run(
        [sys.executable, "-m", "eemc", "play", str(run_file), "--headless", "--seconds", "1",
         "--seed", "1", "--json", "--record", str(record)],
        cwd=REPO, capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    summary = json.loads(completed.stdout)
    assert {"survived_seconds", "fell", "mean_joint_error_rad"} <= set(summary)
    assert 0 < summary["survived_seconds"] <= 1.0 and summary["seed"] == 1
    from eemc.motion import load_motion

    played = load_motion(record)
    assert played.num_frames == summary["control_steps"] + 1


def test_play_picks_the_policy_trained_on_the_emotion(tiny_run, tmp_path):
    """A run file's emotion_policies: --emotion plays the listed policy unedited (on its own
    reference) and classifies it; an unknown emotion or a missing run file is one line."""
    run_dir, _ = tiny_run
    checkpoint = str(run_dir / "checkpoints" / "best")
    sad_reference = str(REPO / "data" / "motions" / "emotions" / "humanoid3d_walk_sad.txt")
    _write(tmp_path, {"env_name": "spacetime",
                      "env_args": {"task": "walk", "motion_file": sad_reference},
                      "policy_format": "spacetime_ppo", "ckpt": checkpoint}, "walk_sad.json")
    walk = {"env_name": "spacetime", "env_args": {"task": "walk"}, "policy_format": "spacetime_ppo",
            "ckpt": checkpoint, "emotion_policies": {"sad": "walk_sad.json"}}
    run_file = _write(tmp_path, walk, "walk.json")
    from eemc.sim.policy_run import load_run_file

    assert load_run_file(run_file).emotion_policy("Sad") == (tmp_path / "walk_sad.json").resolve()
    assert load_run_file(run_file).emotion_policy("Happy") is None
    completed = subprocess.run(
        [sys.executable, "-m", "eemc", "play", str(run_file), "--headless", "--seconds", "1",
         "--emotion", "SAD", "--json"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    summary = json.loads(completed.stdout)
    assert summary["method"] == "emotion policy" and summary["emotion"] == "Sad"
    assert summary["emotion_policy"] == str((tmp_path / "walk_sad.json").resolve())
    # the intensity the reference was edited at (the shipped Sad reference's row says 0.5)
    from eemc.sim.policy_run import reference_intensity

    assert summary["reference"] == sad_reference
    assert summary["intensity"] == reference_intensity(Path(sad_reference)) == json.loads(
        (REPO / "data" / "motions" / "emotions" / "manifest.json").read_text()
    )["references"]["Sad"]["intensity"]
    assert 0 < summary["survived_seconds"] <= 1.0

    from eemc.commands.play import _trained_policy
    import argparse

    run = load_run_file(run_file)
    asked = dict(intensity=None, method=None, pd_edit=False)
    assert _trained_policy(argparse.Namespace(**asked), run, "Sad") is not None
    for change in ({"pd_edit": True}, {"method": "ae"}, {"intensity": 0.5}):
        assert _trained_policy(argparse.Namespace(**{**asked, **change}), run, "Sad") is None

    for entries, message in (({"gloomy": "walk_sad.json"}, "unknown emotion 'gloomy'"),
                             ({"sad": "nowhere.json"}, "was not found")):
        bad = _write(tmp_path, {**walk, "emotion_policies": entries}, "bad.json")
        completed = subprocess.run(
            [sys.executable, "-m", "eemc", "play", str(bad), "--headless", "--seconds", "1"],
            cwd=REPO, capture_output=True, text=True, timeout=600)
        assert completed.returncode == 2 and message in completed.stderr
        assert completed.stderr.count("\n") == 1 and str(bad) in completed.stderr


def test_an_emotion_reference_says_the_intensity_it_was_edited_at(tmp_path):
    from eemc.sim.policy_run import reference_intensity

    emotions_dir = REPO / "data" / "motions" / "emotions"
    rows = json.loads((emotions_dir / "manifest.json").read_text())["references"]
    for row in rows.values():
        assert reference_intensity(emotions_dir / row["file"]) == row["intensity"]
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"references": {"Sad": {"file": "walk_sad.txt", "intensity": 0.5}}}))
    assert reference_intensity(tmp_path / "walk_sad.txt") == 0.5
    assert reference_intensity(tmp_path / "other.txt") == 1.0          # not listed
    assert reference_intensity(REPO / "data" / "motions" / "bandai_walk_neutral.json") == 1.0


def test_a_pad_conditioned_run_warm_starts_and_plays_each_reference(tiny_run, tmp_path):
    """env_args.references: a conditioned run grows the walk's networks by the PAD's three
    inputs (--init), trains on both references, and a run file naming one reference and its
    PAD plays it; without the PAD it is refused in one line."""
    from eemc.sim.policy_run import play_policy
    from spacetime import checkpoints

    run_dir, _ = tiny_run
    emotions = REPO / "data" / "motions" / "emotions"
    references = [{"motion": str(emotions / "humanoid3d_walk_tired.txt"), "emotion": "Tired"},
                  {"motion": str(emotions / "humanoid3d_walk_sad.txt"), "emotion": "Sad"}]
    conditioned = {**TINY, "env_args": {**TINY["env_args"], "references": references}}
    result = launch.run_training(_write(tmp_path, conditioned), run_id="pad", workers=0,
                                 out=tmp_path, init=str(run_dir), progress=False)
    assert result["iteration"] == 1
    checkpoint = checkpoints.resolve(tmp_path / "pad")
    assert json.loads((checkpoint / "manifest.json").read_text())["spaces"]["obs_dim"] == 200
    # scripts/conditioned_run_files.py: a run file per reference, and a list of them
    from repo_scripts import load_script

    script = load_script("scripts/conditioned_run_files.py")
    # the base lists a separate Sad policy on the same reference that starts from its own state
    _write(tmp_path, {"env_name": "spacetime", "policy_format": "spacetime_ppo",
                      "env_args": {"task": "walk", "motion_file": references[1]["motion"]},
                      "ckpt": str(run_dir / "checkpoints" / "best"), "takes_over_state": False},
           "walk_sad_separate.json")
    base = _write(tmp_path, {"env_name": "spacetime", "env_args": {"task": "walk"},
                             "policy_format": "spacetime_ppo",
                             "ckpt": str(run_dir / "checkpoints" / "best"),
                             "emotion_policies": {"Sad": "walk_sad_separate.json"}}, "walk.json")
    out = tmp_path / "policies"
    assert script.main([str(tmp_path / "pad"), "--out", str(out), "--base", str(base)]) == 0
    sad = json.loads((out / "walk_pad_sad.json").read_text())
    assert sad["env_args"]["pad"] == [-0.6, -0.4, -0.3] and sad["ckpt"] == str(checkpoint)
    assert sad["env_args"]["motion_file"] == "data/motions/emotions/humanoid3d_walk_sad.txt"
    assert sad["takes_over_state"] is False
    assert "takes_over_state" not in json.loads((out / "walk_pad_tired.json").read_text())
    listed = json.loads((out / "walk_pad.json").read_text())
    assert listed["emotion_policies"] == {"Tired": "walk_pad_tired.json", "Sad": "walk_pad_sad.json"}
    played = play_policy(out / "walk_pad_sad.json", gui=False, seconds=0.5, seed=0)
    assert 0 < played.summary.survived_seconds <= 0.5
    completed = subprocess.run(
        [sys.executable, "-m", "eemc", "play", str(out / "walk_pad.json"), "--headless", "--seconds",
         "0.5", "--emotion", "tired", "--json"], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    summary = json.loads(completed.stdout)
    assert summary["method"] == "emotion policy" and summary["emotion"] == "Tired"
    assert script.main([str(run_dir), "--out", str(out), "--base", str(base)]) == 2   # not conditioned
    for env_args in ({"task": "walk"}, {"task": "walk", "motion_file": references[0]["motion"]}):
        no_pad = _write(tmp_path, {"env_name": "spacetime", "policy_format": "spacetime_ppo",
                                   "env_args": env_args, "ckpt": str(checkpoint)}, "no_pad.json")
        completed = subprocess.run(
            [sys.executable, "-m", "eemc", "play", str(no_pad), "--headless", "--seconds", "1"],
            cwd=REPO, capture_output=True, text=True, timeout=600)
        assert completed.returncode == 2 and "plays one reference at a time" in completed.stderr
        assert completed.stderr.count("\n") == 1

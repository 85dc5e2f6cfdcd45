"""The registry of policy formats in :mod:`eemc.sim.policy_run` (docs/architecture.md)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from eemc.errors import InputError
from eemc.sim import policy_run

REPO = Path(__file__).resolve().parents[2]
SPACETIME_RUN_FILE = REPO / "data" / "policies" / "walk.json"


def test_a_spacetime_run_file_registers_its_format_without_importing_spacetime():
    """A fresh interpreter that imports only eemc still loads a spacetime_ppo policy:
    the registry imports the module that :data:`policy_run.PLUGINS` names."""
    code = ("import sys\n"
            "from eemc.sim import policy_run\n"
            "assert not any(name.split('.')[0] == 'spacetime' for name in sys.modules)\n"
            f"run = policy_run.load_run_file({str(SPACETIME_RUN_FILE)!r})\n"
            "policy, reference = policy_run.load_policy(run)\n"
            "print(policy_run.find_policy_format(run.policy_format).name,\n"
            "      type(policy).__module__, reference.loop)\n")
    completed = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                               text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split() == ["spacetime_ppo", "spacetime.character", "True"]


def test_every_format_is_named_in_the_message_for_an_unknown_one(tmp_path):
    path = tmp_path / "run.json"
    path.write_text(json.dumps({"env_name": "x", "env_args": {"task": "walk"},
                                "policy_format": ["not", "a", "name"], "ckpt": "x"}))
    with pytest.raises(InputError, match="unknown \"policy_format\"") as error:
        policy_run.load_run_file(path)
    for name in ("deepmimic_tf_checkpoint", "deepmimic_npz", "spacetime_ppo"):
        assert name in str(error.value)


def test_a_registered_format_loads_makes_characters_and_plays(tmp_path, monkeypatch):
    """A format of another package: found by its own test, loaded and played by its own
    functions, with the run file's paths resolved as for every format."""
    policy_dir = tmp_path / "toy_policy"
    policy_dir.mkdir()
    (policy_dir / "toy.bin").write_bytes(b"")
    calls = []
    toy = policy_run.PolicyFormat(
        name="toy", what="toy policy folder",
        exists=lambda path: (path / "toy.bin").is_file(),
        load=lambda run: calls.append("load") or ("policy", "reference"),
        make_character=lambda run, policy, reference, client, ground, *, show:
            calls.append(("character", policy, reference, client, ground, show)) or "character",
        play=lambda run, *, gui, seconds, seed: calls.append(("play", gui, seconds, seed)) or "played")
    monkeypatch.setitem(policy_run._FORMATS, "toy", toy)
    run_file = tmp_path / "run.json"
    run_file.write_text(json.dumps({"env_name": "toy", "env_args": {"task": "walk"},
                                    "policy_format": "toy", "ckpt": "toy_policy"}))
    run = policy_run.load_run_file(run_file)
    assert run.policy_path == policy_dir.resolve() and run.motion_path.name == "humanoid3d_walk.txt"
    assert "toy" in policy_run.policy_format_names()
    assert policy_run.load_policy(run) == ("policy", "reference")
    assert policy_run.make_character(run, "policy", "reference", 3, 4, show=False) == "character"
    assert policy_run.play_policy(run_file, gui=False, seconds=1.5, seed=7) == "played"
    assert calls == ["load", ("character", "policy", "reference", 3, 4, False),
                     ("play", False, 1.5, 7)]
    (policy_dir / "toy.bin").unlink()
    with pytest.raises(InputError, match="the toy policy folder \"ckpt\""):
        policy_run.load_run_file(run_file)


def test_takes_over_state_is_read_and_checked(tmp_path):
    load_run_file = policy_run.load_run_file
    walk = json.loads((REPO / "data" / "policies" / "walk_tired.json").read_text())
    assert load_run_file(REPO / "data" / "policies" / "walk_tired.json").takes_over_state
    for value, ok in ((False, True), ("no", False)):
        path = tmp_path / "run.json"
        path.write_text(json.dumps({**walk, "takes_over_state": value}))
        if ok:
            assert load_run_file(path).takes_over_state is False
        else:
            with pytest.raises(InputError, match="takes_over_state"):
                load_run_file(path)

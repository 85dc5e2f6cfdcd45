"""Saving and loading PPO checkpoints: ``.keras`` networks, ``.npz`` arrays, a JSON manifest. No pickle.

A checkpoint is a folder::

    manifest.json   format and version, PPO config, trainer counters (iteration,
                    samples, wall time, survival milestones, RNG state), spaces,
                    run metadata (env name and arguments), sha256 of every payload
    actor.keras     the feedback-controller network (built-in layers only: loads with safe_mode=True)
    critic.keras    the value network
    state.npz       observation normaliser, action noise, action/value scaling, both
                    Adam optimisers' variables (loaded with allow_pickle=False)
    policy.npz      what acting needs: the actor's weights (a copy of actor.keras's),
                    normaliser and action scaling.  Playing a policy reads only this,
                    without TensorFlow: TensorFlow and PyBullet's OpenGL window crash
                    when loaded into one process (seen under Xvfb/Mesa), and the
                    command starts seconds faster.

A training run keeps ``checkpoints/iter_NNNNNN/`` folders (the last few),
``checkpoints/best/`` (best evaluation so far) and ``checkpoints/latest.json``
naming the newest numbered one.  Every folder is written under a temporary
name and renamed into place, and ``latest.json`` is replaced atomically, so
an interrupted run leaves the previous checkpoint intact.

:func:`resolve` accepts a checkpoint folder, a ``checkpoints/`` folder or a
run folder.  :func:`load_into` restores a learner exactly (weights, Adam
moments and step counts, normaliser, noise, RNG); :func:`load_policy` reads
only what acting needs.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eemc.errors import InputError
from eemc.files import atomic_write, sha256_of_file
from spacetime.networks import RunningNormalizer, mlp_forward

FORMAT = "eemc-ppo-checkpoint"
VERSION = 1
PAYLOADS = ("actor.keras", "critic.keras", "state.npz", "policy.npz")
REQUIRED_PAYLOADS = ("actor.keras", "critic.keras", "state.npz")
"""Checkpoints written before policy.npz existed have only these; acting then loads actor.keras."""




def _replace_dir(tmp: Path, target: Path) -> None:
    """Move the finished folder ``tmp`` to ``target``, replacing an older one."""
    trash = None
    if target.exists():
        trash = target.with_name(f".trash-{target.name}-{time.time_ns()}")
        target.rename(trash)
    tmp.rename(target)
    if trash is not None:
        shutil.rmtree(trash, ignore_errors=True)


# ------------------------------------------------------------------ state
@dataclass
class TrainerState:
    """Progress that a checkpoint restores besides the learner (JSON-serialisable; the
    manifest's ``"trainer"``)."""

    iteration: int = 0
    total_samples: int = 0
    wall_seconds: float = 0.0
    best_eval: float = -math.inf
    milestones: dict = field(default_factory=dict)
    """Survival milestone (seconds, as a string) -> {"iteration", "samples", "wall_seconds", "eval_seconds"}."""
    rng_state: dict | None = None
    sampler_values: list | None = None


# ------------------------------------------------------------------ saving
def write_checkpoint(folder: Path, learner, config, state, metadata: dict) -> None:
    """Write one complete checkpoint folder (atomically: temp folder, then rename)."""
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{folder.name}-", dir=folder.parent))
    try:
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; a checkpoint is an ordinary folder
        learner.actor.save(tmp / "actor.keras")
        learner.critic.save(tmp / "critic.keras")
        arrays: dict[str, np.ndarray] = {
            f"normalizer_{key}": value for key, value in learner.normalizer.state_dict().items()}
        arrays["log_std"] = learner.log_std_numpy()
        arrays["action_centre"] = learner.action_centre
        arrays["action_scale"] = learner.action_scale
        arrays["value_centre_scale"] = np.array([learner.value_centre, learner.value_scale])
        for prefix, optimizer in (("actor_opt", learner.actor_optimizer),
                                  ("critic_opt", learner.critic_optimizer)):
            for i, variable in enumerate(optimizer.variables):
                arrays[f"{prefix}_{i:03d}"] = np.asarray(variable.numpy())
        with open(tmp / "state.npz", "wb") as handle:
            np.savez(handle, **arrays)
        policy = {f"actor_{i:02d}": w for i, w in enumerate(learner.actor.get_weights())}
        policy.update({key: value for key, value in arrays.items() if key.startswith("normalizer_")},
                      action_centre=learner.action_centre, action_scale=learner.action_scale)
        with open(tmp / "policy.npz", "wb") as handle:
            np.savez(handle, **policy)
        manifest = {
            "format": FORMAT,
            "version": VERSION,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "config": config.to_json(),
            "trainer": dataclasses.asdict(state),
            "spaces": {"obs_dim": learner.obs_dim, "act_dim": learner.act_dim},
            "metadata": metadata,
            "sha256": {name: sha256_of_file(tmp / name) for name in PAYLOADS},
        }
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2, default=_json_default) + "\n")
        _replace_dir(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} in a checkpoint manifest")


def remove_leftovers(checkpoint_dir: Path) -> None:
    """Delete temporary folders a killed writer left behind (call before a run starts writing)."""
    for leftover in list(Path(checkpoint_dir).glob(".tmp-*")) + list(Path(checkpoint_dir).glob(".trash-*")):
        shutil.rmtree(leftover, ignore_errors=True)


def save_training(checkpoint_dir: Path, learner, config, state, metadata: dict, *,
                  numbered: bool, best: bool, keep: int) -> None:
    """Write ``iter_NNNNNN`` (and update ``latest.json``) and/or ``best``; prune old numbered ones."""
    checkpoint_dir = Path(checkpoint_dir)
    if numbered:
        name = f"iter_{state.iteration:06d}"
        write_checkpoint(checkpoint_dir / name, learner, config, state, metadata)
        with atomic_write(checkpoint_dir / "latest.json") as handle:
            json.dump({"checkpoint": name, "iteration": state.iteration,
                       "total_samples": state.total_samples}, handle)
            handle.write("\n")
        numbered_dirs = sorted(p for p in checkpoint_dir.glob("iter_*") if p.is_dir())
        for old in numbered_dirs[:-max(keep, 1)]:
            shutil.rmtree(old, ignore_errors=True)
    if best:
        write_checkpoint(checkpoint_dir / "best", learner, config, state, metadata)


# ----------------------------------------------------------------- loading
def resolve(path: str | Path) -> Path:
    """The checkpoint folder meant by ``path`` (a checkpoint, a ``checkpoints/`` folder or a run folder)."""
    path = Path(path)
    if (path / "manifest.json").is_file():
        return path
    for pointer in (path / "latest.json", path / "checkpoints" / "latest.json"):
        if pointer.is_file():
            try:
                name = json.loads(pointer.read_text())["checkpoint"]
            except (json.JSONDecodeError, KeyError, TypeError):
                raise InputError("latest.json is not a valid checkpoint pointer", pointer) from None
            return pointer.parent / name
    for best in (path / "best", path / "checkpoints" / "best"):
        if (best / "manifest.json").is_file():
            return best  # a fresh clone ships only checkpoints/best
    if not path.exists():
        raise InputError("checkpoint not found", path)
    raise InputError("not a checkpoint (no manifest.json) nor a run folder (no latest.json)", path)


def read_manifest(folder: Path) -> dict:
    """The validated manifest of a checkpoint folder; payload hashes are checked."""
    folder = Path(folder)
    manifest_path = folder / "manifest.json"
    try:
        manifest = json.loads(manifest_path.read_text())
    except FileNotFoundError:
        raise InputError("checkpoint has no manifest.json", folder) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"manifest is not valid JSON (line {exc.lineno})", manifest_path) from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise InputError(f"not an {FORMAT} manifest", manifest_path)
    if manifest.get("version") != VERSION:
        raise InputError(f"checkpoint format version {manifest.get('version')} is not supported "
                         f"(expected {VERSION})", manifest_path)
    hashes = manifest.get("sha256", {})
    for name in sorted(set(REQUIRED_PAYLOADS) | set(hashes)):
        payload = folder / name
        if name not in PAYLOADS:
            raise InputError(f"manifest lists an unknown payload {name!r}", folder)
        if not payload.is_file():
            raise InputError(f"checkpoint is missing {name}", folder)
        if hashes.get(name) != sha256_of_file(payload):
            raise InputError(f"{name} does not match the manifest's sha256 (corrupted or edited)", folder)
    return manifest


def _load_npz(folder: Path, name: str = "state.npz") -> dict[str, np.ndarray]:
    try:
        with np.load(folder / name, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (ValueError, OSError) as exc:
        raise InputError(f"{name} cannot be read ({exc})", folder) from None


def _load_keras(path: Path):
    import keras

    try:
        return keras.saving.load_model(path, safe_mode=True, compile=False)
    except Exception as exc:  # Keras raises many types for a bad archive
        raise InputError(f"cannot load the network ({exc.__class__.__name__}: {exc})", path) from None


def _normalizer_from(arrays: dict[str, np.ndarray]) -> RunningNormalizer:
    prefix = "normalizer_"
    return RunningNormalizer.from_state_dict(
        {key[len(prefix):]: value for key, value in arrays.items() if key.startswith(prefix)})


def load_into(path: str | Path, learner, config) -> TrainerState:
    """Restore ``learner`` from a checkpoint; return the saved :class:`TrainerState`.

    Raises:
        InputError: a missing or corrupted checkpoint, or one whose networks do not fit ``learner``.
    """
    folder = resolve(path)
    manifest = read_manifest(folder)
    spaces = manifest["spaces"]
    if (spaces["obs_dim"], spaces["act_dim"]) != (learner.obs_dim, learner.act_dim):
        raise InputError(f"checkpoint is for observations of {spaces['obs_dim']} and actions of "
                         f"{spaces['act_dim']} numbers, this run has {learner.obs_dim} and "
                         f"{learner.act_dim}", folder)
    saved_hidden = tuple(manifest["config"]["hidden_sizes"])
    if saved_hidden != tuple(config.hidden_sizes):
        raise InputError(f"checkpoint has hidden layers {saved_hidden}, this run "
                         f"{tuple(config.hidden_sizes)}", folder)
    arrays = _load_npz(folder)
    for network, name in ((learner.actor, "actor.keras"), (learner.critic, "critic.keras")):
        network.set_weights(_load_keras(folder / name).get_weights())
    learner.normalizer = _normalizer_from(arrays)
    learner.log_std.assign(arrays["log_std"].astype(np.float32))
    for prefix, optimizer in (("actor_opt", learner.actor_optimizer),
                              ("critic_opt", learner.critic_optimizer)):
        saved = sorted(key for key in arrays if key.startswith(prefix + "_"))
        if len(saved) != len(optimizer.variables):
            raise InputError(f"{prefix} has {len(saved)} saved variables, the optimiser "
                             f"{len(optimizer.variables)}", folder)
        for key, variable in zip(saved, optimizer.variables):
            variable.assign(arrays[key])
    # Adam's variables include its learning rate: the run's configuration decides it, so a
    # resumed run may change it (with an unchanged configuration nothing changes).
    learner.actor_optimizer.learning_rate.assign(config.actor_learning_rate)
    learner.critic_optimizer.learning_rate.assign(config.critic_learning_rate)
    learner.refresh_inference_weights()
    trainer = manifest["trainer"]
    return TrainerState(**{f.name: trainer[f.name] for f in dataclasses.fields(TrainerState)
                           if f.name in trainer})


# ------------------------------------------------------------------ acting
@dataclass(frozen=True)
class PolicySnapshot:
    """Everything needed to act with a trained policy, in numpy (no TensorFlow after loading)."""

    actor_weights: tuple[np.ndarray, ...]
    normalizer: RunningNormalizer
    action_centre: np.ndarray
    action_scale: np.ndarray
    manifest: dict[str, Any]
    folder: Path

    def act(self, observations: np.ndarray) -> np.ndarray:
        """Deterministic actions (N, act_dim) (the Gaussian's mean) for raw observations (N, obs_dim)."""
        unit = mlp_forward(self.actor_weights, self.normalizer.normalize(np.atleast_2d(observations)))
        return self.action_centre + self.action_scale * unit


def load_policy(path: str | Path) -> PolicySnapshot:
    """Read a checkpoint's actor, normaliser and action scaling for acting."""
    folder = resolve(path)
    manifest = read_manifest(folder)
    if "policy.npz" in manifest.get("sha256", {}):
        arrays = _load_npz(folder, "policy.npz")
        names = sorted(key for key in arrays if key.startswith("actor_"))
        weights = tuple(np.asarray(arrays[key], dtype=np.float32) for key in names)
    else:  # an older checkpoint: read the weights from the Keras file (imports TensorFlow)
        arrays = _load_npz(folder)
        actor = _load_keras(folder / "actor.keras")
        weights = tuple(np.asarray(w, dtype=np.float32) for w in actor.get_weights())
    return PolicySnapshot(weights, _normalizer_from(arrays), arrays["action_centre"],
                          arrays["action_scale"], manifest, folder)

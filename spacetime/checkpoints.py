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
name and renamed into place (:class:`eemc.artifacts.ArtifactWriter`), and
``latest.json`` is replaced atomically, so an interrupted run leaves the
previous checkpoint intact.  The manifest keeps the layout it has always had
(:data:`MANIFEST_LAYOUT`), so checkpoints written before the trainer used
:mod:`eemc.artifacts` load as they are.

:func:`resolve` accepts a checkpoint folder, a ``checkpoints/`` folder or a
run folder.  :func:`load_into` restores a learner exactly (weights, Adam
moments and step counts, normaliser, noise, RNG); :func:`load_policy` reads
only what acting needs.
"""
from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eemc import artifacts
from eemc.errors import InputError
from eemc.files import atomic_write
from spacetime.networks import RunningNormalizer, mlp_forward

FORMAT = "eemc-ppo-checkpoint"
VERSION = 1
PAYLOADS = ("actor.keras", "critic.keras", "state.npz", "policy.npz")
REQUIRED_PAYLOADS = ("actor.keras", "critic.keras", "state.npz")
"""Checkpoints written before policy.npz existed have only these; acting then loads actor.keras."""
MANIFEST_LAYOUT = artifacts.ManifestLayout(
    what="PPO checkpoint", tag_field="format", tag=FORMAT, version_field="version",
    version=VERSION, payloads=lambda manifest: manifest.get("sha256", {}),
    required=REQUIRED_PAYLOADS)
"""``format``, ``version`` and a ``sha256`` table (payload name -> hex digest)."""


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
    policy = {f"actor_{i:02d}": w for i, w in enumerate(learner.actor.get_weights())}
    policy.update({key: value for key, value in arrays.items() if key.startswith("normalizer_")},
                  action_centre=learner.action_centre, action_scale=learner.action_scale)
    with artifacts.ArtifactWriter(folder) as writer:
        writer.save_keras("actor.keras", learner.actor)
        writer.save_keras("critic.keras", learner.critic)
        writer.save_npz("state.npz", **arrays)
        writer.save_npz("policy.npz", **policy)
        manifest = {
            "format": FORMAT,
            "version": VERSION,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "config": config.to_json(),
            "trainer": dataclasses.asdict(state),
            "spaces": {"obs_dim": learner.obs_dim, "act_dim": learner.act_dim},
            "metadata": metadata,
            "sha256": {name: writer.files[name]["sha256"] for name in PAYLOADS},
        }
        # best_eval is -inf until the first evaluation: Python's json writes and reads -Infinity
        writer.write_manifest_dict(manifest, allow_nan=True)


def remove_leftovers(checkpoint_dir: Path) -> None:
    """Delete temporary folders a killed writer left behind (call before a run starts writing)."""
    artifacts.remove_staging_leftovers(checkpoint_dir)
    # the names the trainer's own writer used before it wrote through eemc.artifacts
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
    if (path / artifacts.MANIFEST_NAME).is_file():
        return path
    for pointer in (path / "latest.json", path / "checkpoints" / "latest.json"):
        if pointer.is_file():
            try:
                name = json.loads(pointer.read_text())["checkpoint"]
            except (json.JSONDecodeError, KeyError, TypeError):
                raise InputError("latest.json is not a valid checkpoint pointer", pointer) from None
            return pointer.parent / name
    for best in (path / "best", path / "checkpoints" / "best"):
        if (best / artifacts.MANIFEST_NAME).is_file():
            return best  # a fresh clone ships only checkpoints/best
    if not path.exists():
        raise InputError("checkpoint not found", path)
    raise InputError("not a checkpoint (no manifest.json) nor a run folder (no latest.json)", path)


def open_checkpoint(folder: Path) -> artifacts.Artifact:
    """A checkpoint folder whose manifest is checked and whose payloads match their sha256."""
    return artifacts.open_folder(folder, MANIFEST_LAYOUT)


def _normalizer_state(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    prefix = "normalizer_"
    return {key[len(prefix):]: value for key, value in arrays.items() if key.startswith(prefix)}


def _normalizer_from(arrays: dict[str, np.ndarray]) -> RunningNormalizer:
    return RunningNormalizer.from_state_dict(_normalizer_state(arrays))


def load_weights(path: str | Path, learner, config, *,
                 grow_inputs: bool = False) -> tuple[artifacts.Artifact, dict]:
    """Give ``learner`` a checkpoint's networks, observation normaliser and action noise;
    return the opened checkpoint and its arrays (the optimiser and counters untouched).

    ``grow_inputs``: a checkpoint whose observations are ``conditioning.CONDITION_SIZE``
    numbers shorter than the learner's (an unconditioned policy warm-starting a
    PAD-conditioned run) is grown to fit, acting as before (:func:`conditioning.grown_inputs`).

    Raises:
        InputError: a missing or corrupted checkpoint, or one whose networks do not fit ``learner``.
    """
    from spacetime import conditioning

    folder = resolve(path)
    checkpoint = open_checkpoint(folder)
    manifest = checkpoint.manifest
    spaces = manifest["spaces"]
    extra = learner.obs_dim - spaces["obs_dim"]
    grow = grow_inputs and extra == conditioning.CONDITION_SIZE and spaces["act_dim"] == learner.act_dim
    if not grow and (spaces["obs_dim"], spaces["act_dim"]) != (learner.obs_dim, learner.act_dim):
        raise InputError(f"checkpoint is for observations of {spaces['obs_dim']} and actions of "
                         f"{spaces['act_dim']} numbers, this run has {learner.obs_dim} and "
                         f"{learner.act_dim}", folder)
    saved_hidden = tuple(manifest["config"]["hidden_sizes"])
    if saved_hidden != tuple(config.hidden_sizes):
        raise InputError(f"checkpoint has hidden layers {saved_hidden}, this run "
                         f"{tuple(config.hidden_sizes)}", folder)
    arrays = checkpoint.load_npz("state.npz")
    for network, name in ((learner.actor, "actor.keras"), (learner.critic, "critic.keras")):
        weights = checkpoint.load_keras(name).get_weights()
        network.set_weights(conditioning.grown_inputs(weights, extra) if grow else weights)
    state = _normalizer_state(arrays)
    learner.normalizer = RunningNormalizer.from_state_dict(
        conditioning.grown_normalizer_state(state, extra) if grow else state)
    learner.log_std.assign(arrays["log_std"].astype(np.float32))
    learner.refresh_inference_weights()
    return checkpoint, arrays


def load_into(path: str | Path, learner, config) -> TrainerState:
    """Restore ``learner`` from a checkpoint exactly (:func:`load_weights`, the optimisers'
    moments); return the saved :class:`TrainerState`.

    Raises:
        InputError: a missing or corrupted checkpoint, or one whose networks do not fit ``learner``.
    """
    checkpoint, arrays = load_weights(path, learner, config)
    folder = checkpoint.folder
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
    trainer = checkpoint.manifest["trainer"]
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
    checkpoint = open_checkpoint(folder)
    if "policy.npz" in checkpoint.files:
        arrays = checkpoint.load_npz("policy.npz")
        names = sorted(key for key in arrays if key.startswith("actor_"))
        weights = tuple(np.asarray(arrays[key], dtype=np.float32) for key in names)
    else:  # an older checkpoint: read the weights from the Keras file (imports TensorFlow)
        arrays = checkpoint.load_npz("state.npz")
        actor = checkpoint.load_keras("actor.keras")
        weights = tuple(np.asarray(w, dtype=np.float32) for w in actor.get_weights())
    return PolicySnapshot(weights, _normalizer_from(arrays), arrays["action_centre"],
                          arrays["action_scale"], checkpoint.manifest, folder)

"""DeepMimic policies trained by others: checkpoint → numpy actor, state builder, action decoder.

pybullet ships DeepMimic humanoid3d policies (``pybullet_data/data/policies/
humanoid3d/*.ckpt``) trained with pybullet's DeepMimic port.  This module runs
them with numpy only: the weights are read once from the TensorFlow
checkpoint (the one place TensorFlow is imported), can be cached as an
``.npz`` with a ``manifest.json`` (no pickle; written and read by
:mod:`eemc.artifacts`), and are then evaluated without any TensorFlow session.
The conventions below are the ones the policies were trained with (pybullet's
``humanoid_stable_pd.py``, ``pybullet_deep_mimic_env.py``, ``learning/pg_agent.py``);
see :mod:`eemc.sim.physics_character` for the simulation side.

State (:data:`STATE_SIZE` = 197 numbers)
    ``[0]``        phase in [0, 1): (time / reference cycle duration) mod 1
    ``[1]``        root height, metres (y of the root frame)
    ``[2:107]``    for each of the 15 links (``humanoid.LINK_NAMES`` order): the
                   link's centre of mass relative to the root frame's origin (3,
                   metres) and the link's orientation (4, quaternion **w, x, y, z**
                   with w >= 0), both in the heading frame
    ``[107:197]``  for each link: linear velocity of its centre of mass (3, m/s)
                   and angular velocity (3, rad/s), in the heading frame
    Heading frame: the world frame turned about +Y by the root's heading
    (:func:`eemc.rotations.heading_angle`), so the character faces its +X.

Action (:data:`ACTION_SIZE` = 36 numbers), joints in ``humanoid.MOTION_JOINTS`` order
    spherical joint: angle (radians) then a rotation axis (3, any length, normalised
    here; a zero axis means +X, as pybullet's ``getQuaternionFromAxisAngle``);
    hinge joint: the angle (radians).  The decoded rotations are stable-PD targets.

Actor network (PPO actor of DeepMimic, ``fc_2layers_1024units``)
    x = (state - state_mean) / state_std;  h1 = relu(x W0 + b0) (1024);
    h2 = relu(h1 W1 + b1) (512);  action = (h2 W2 + b2) * action_std + action_mean.
    We use the mean action: exploration noise is off, as when pybullet's port
    runs a trained policy.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eemc import artifacts
from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.sim.physics_character import LinkStates

STATE_SIZE = 1 + 1 + hum.NUM_LINKS * (3 + 4) + hum.NUM_LINKS * (3 + 3)
"""197: phase, root height, link positions and rotations, link velocities."""
ACTION_SIZE = 4 * hum.NUM_SPHERICAL + hum.NUM_HINGE
"""36: (angle, axis) per spherical joint, angle per hinge."""

MANIFEST_NAME = artifacts.MANIFEST_NAME
PAYLOAD_NAME = "actor.npz"
FORMAT_VERSION = 1
MANIFEST_KIND = "deepmimic_actor"
MANIFEST_LAYOUT = artifacts.ManifestLayout(
    what="converted DeepMimic policy", tag_field="kind", tag=MANIFEST_KIND,
    version_field="format_version", version=FORMAT_VERSION,
    payloads=lambda manifest: {PAYLOAD_NAME: manifest["payload"]["sha256"]},
    required=(PAYLOAD_NAME,))
"""The manifest of a converted policy folder (as written since the first conversion):
``kind``, ``format_version`` and the sha256 of its one ``payload``, ``actor.npz``."""

CHECKPOINT_VARIABLES: dict[str, str] = {
    "kernel_0": "agent/main/actor/0/dense/kernel",
    "bias_0": "agent/main/actor/0/dense/bias",
    "kernel_1": "agent/main/actor/1/dense/kernel",
    "bias_1": "agent/main/actor/1/dense/bias",
    "kernel_2": "agent/main/actor/dense/kernel",
    "bias_2": "agent/main/actor/dense/bias",
    "state_mean": "agent/resource/s_norm/mean",
    "state_std": "agent/resource/s_norm/std",
    "action_mean": "agent/resource/a_norm/mean",
    "action_std": "agent/resource/a_norm/std",
}
"""Our array names → variable names in a DeepMimic PPO checkpoint."""

NUM_LAYERS = 3
SOURCE_NOTE = ("DeepMimic policy shipped in the pybullet wheel's pybullet_data "
               "(bullet3 project, zlib licence), trained with pybullet's DeepMimic port")


# ------------------------------------------------------------------ the actor
@dataclass(frozen=True, eq=False)
class DeepMimicActor:
    """A DeepMimic PPO actor as numpy arrays (read-only, float64 for evaluation).

    Attributes:
        kernels: per layer (inputs, outputs) weight matrices: (197, 1024), (1024, 512), (512, 36).
        biases: per layer (outputs,) vectors.
        state_mean, state_std: (197,) state normaliser.
        action_mean, action_std: (36,) action normaliser.
    """

    kernels: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    state_mean: np.ndarray
    state_std: np.ndarray
    action_mean: np.ndarray
    action_std: np.ndarray

    def __post_init__(self) -> None:
        if len(self.kernels) != NUM_LAYERS or len(self.biases) != NUM_LAYERS:
            raise ValueError(f"an actor has {NUM_LAYERS} layers, got {len(self.kernels)} kernels "
                             f"and {len(self.biases)} biases")
        width = STATE_SIZE
        kernels, biases = [], []
        for i, (kernel, bias) in enumerate(zip(self.kernels, self.biases)):
            kernel = _frozen(kernel)
            bias = _frozen(bias)
            if kernel.ndim != 2 or kernel.shape[0] != width or bias.shape != (kernel.shape[1],):
                raise ValueError(f"layer {i} has kernel {kernel.shape} and bias {bias.shape}; "
                                 f"expected ({width}, n) and (n,)")
            width = kernel.shape[1]
            kernels.append(kernel)
            biases.append(bias)
        if width != ACTION_SIZE:
            raise ValueError(f"the actor outputs {width} numbers, expected {ACTION_SIZE}")
        object.__setattr__(self, "kernels", tuple(kernels))
        object.__setattr__(self, "biases", tuple(biases))
        for name, size in (("state_mean", STATE_SIZE), ("state_std", STATE_SIZE),
                           ("action_mean", ACTION_SIZE), ("action_std", ACTION_SIZE)):
            value = _frozen(getattr(self, name))
            if value.shape != (size,):
                raise ValueError(f"{name} has shape {value.shape}, expected ({size},)")
            object.__setattr__(self, name, value)
        if np.any(self.state_std <= 0) or np.any(self.action_std <= 0):
            raise ValueError("normaliser standard deviations must be positive")

    @property
    def layer_sizes(self) -> list[int]:
        """[197, 1024, 512, 36]: inputs, hidden widths, outputs."""
        return [STATE_SIZE] + [int(k.shape[1]) for k in self.kernels]

    def act(self, state: np.ndarray) -> np.ndarray:
        """Mean action (..., 36) for states (..., 197) (see the module docstring).

        Call it inside :func:`eemc.blas.single_threaded_blas` in a control loop.
        """
        hidden = (np.asarray(state, dtype=float) - self.state_mean) / self.state_std
        for kernel, bias in zip(self.kernels[:-1], self.biases[:-1]):
            hidden = np.maximum(hidden @ kernel + bias, 0.0)
        normalised = hidden @ self.kernels[-1] + self.biases[-1]
        return normalised * self.action_std + self.action_mean

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays by their :data:`CHECKPOINT_VARIABLES` names (float32, as trained)."""
        out = {}
        for i in range(NUM_LAYERS):
            out[f"kernel_{i}"] = self.kernels[i].astype(np.float32)
            out[f"bias_{i}"] = self.biases[i].astype(np.float32)
        for name in ("state_mean", "state_std", "action_mean", "action_std"):
            out[name] = getattr(self, name).astype(np.float32)
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "DeepMimicActor":
        """Build from arrays named as in :data:`CHECKPOINT_VARIABLES`."""
        missing = sorted(set(CHECKPOINT_VARIABLES) - set(arrays))
        if missing:
            raise ValueError(f"missing arrays: {', '.join(missing)}")
        return cls(
            kernels=tuple(arrays[f"kernel_{i}"] for i in range(NUM_LAYERS)),
            biases=tuple(arrays[f"bias_{i}"] for i in range(NUM_LAYERS)),
            state_mean=arrays["state_mean"], state_std=arrays["state_std"],
            action_mean=arrays["action_mean"], action_std=arrays["action_std"])


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError("actor arrays contain a NaN or infinite value")
    array.setflags(write=False)
    return array


# ------------------------------------------------------- state and action
def phase(time: float, cycle_duration: float) -> float:
    """DeepMimic's phase in [0, 1) of ``time`` seconds in a cycle of ``cycle_duration`` seconds."""
    value = float(np.fmod(time / cycle_duration, 1.0))
    return value + 1.0 if value < 0 else value


def build_state(phase_value: float, links: LinkStates) -> np.ndarray:
    """The (197,) DeepMimic state of a character (layout in the module docstring)."""
    heading = rot.heading_angle(links.base_rotation)
    to_heading = rot.from_axis_angle(rot.UP, -heading)
    positions = rot.rotate(to_heading, links.com_positions - links.base_position)
    rotations = rot.normalize(rot.multiply(to_heading, links.com_rotations))
    rotations_wxyz = np.concatenate([rotations[:, 3:4], rotations[:, :3]], axis=1)
    linear = rot.rotate(to_heading, links.linear_velocities)
    angular = rot.rotate(to_heading, links.angular_velocities)
    return np.concatenate([
        [phase_value, links.base_position[1]],
        np.concatenate([positions, rotations_wxyz], axis=1).ravel(),
        np.concatenate([linear, angular], axis=1).ravel(),
    ])


def decode_action(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PD targets from a (36,) action.

    Returns:
        joint_quaternions (8, 4) in ``SPHERICAL_JOINTS`` order and hinge_angles
        (4,) radians in ``HINGE_JOINTS`` order.
    """
    action = np.asarray(action, dtype=float)
    if action.shape != (ACTION_SIZE,):
        raise ValueError(f"action has shape {action.shape}, expected ({ACTION_SIZE},)")
    quats = np.empty((hum.NUM_SPHERICAL, 4))
    hinges = np.empty(hum.NUM_HINGE)
    index = 0
    for name in hum.MOTION_JOINTS:
        if name in hum.HINGE_INDEX:
            hinges[hum.HINGE_INDEX[name]] = action[index]
            index += 1
            continue
        angle, axis = action[index], action[index + 1:index + 4]
        length = np.linalg.norm(axis)
        axis = axis / length if length > 1e-12 else rot.FORWARD
        quats[hum.SPHERICAL_INDEX[name]] = rot.from_axis_angle(axis, angle)
        index += 4
    return rot.normalize(quats), hinges


OFFSET_SAMPLES = 240
"""Phases per cycle at which a :class:`TargetOffset` is tabulated."""


@dataclass(frozen=True, eq=False)
class TargetOffset:
    """How another reference differs from a policy's own, joint by joint, over the gait cycle.

    A DeepMimic policy's PD targets stay near its own reference's pose.  To walk another
    reference of the same gait (an emotion's edit of its walk, the same cycle retimed),
    each target is moved by the other reference's difference from the policy's own at the
    same phase: ``target ⊗ base⁻¹ ⊗ other`` for a spherical joint (local rotations,
    quaternions x, y, z, w), ``target + (other - base)`` radians for a hinge.  The targets
    of a policy that output its own reference's pose exactly become the other reference's
    pose: the feed-forward term of a policy trained further on that reference
    (``env_args.offset_from``, :mod:`spacetime.env`).

    Attributes:
        joint_offsets: (N, 8, 4) ``base⁻¹ ⊗ other`` at phases k / N, SPHERICAL_JOINTS order,
            sign-continuous over k.
        hinge_offsets: (N, 4) radians, HINGE_JOINTS order.
    """

    joint_offsets: np.ndarray
    hinge_offsets: np.ndarray

    @classmethod
    def between(cls, base, other, samples: int = OFFSET_SAMPLES) -> "TargetOffset":
        """The offset taking ``base``'s poses (a :class:`~eemc.motion.Motion` cycle) to
        ``other``'s at the same phase (each motion's time = phase x its duration)."""
        phases = np.arange(samples) / samples
        a = base.replace(loop=False).sample(phases * base.duration)
        b = other.replace(loop=False).sample(phases * other.duration)
        joints = rot.normalize(rot.multiply(rot.conjugate(a.joint_quaternions), b.joint_quaternions))
        for k in range(1, samples):
            flip = np.sum(joints[k] * joints[k - 1], axis=-1) < 0
            joints[k][flip] *= -1.0
        return cls(joints, b.hinge_angles - a.hinge_angles)

    def at(self, phase_value: float) -> tuple[np.ndarray, np.ndarray]:
        """(joint offsets (8, 4), hinge offsets (4,)) at a phase in [0, 1), interpolated."""
        count = self.joint_offsets.shape[0]
        position = (float(phase_value) % 1.0) * count
        index = int(position) % count
        after, frac = (index + 1) % count, position - int(position)
        first, second = self.joint_offsets[index], self.joint_offsets[after]
        second = np.where((np.sum(first * second, axis=-1) < 0)[:, None], -second, second)
        joints = rot.normalize((1.0 - frac) * first + frac * second)
        hinges = (1.0 - frac) * self.hinge_offsets[index] + frac * self.hinge_offsets[after]
        return joints, hinges

    def apply(self, phase_value: float, joint_quaternions: np.ndarray,
              hinge_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """PD targets (8, 4), (4,) moved by the offset at ``phase_value``."""
        joints, hinges = self.at(phase_value)
        return rot.normalize(rot.multiply(joint_quaternions, joints)), hinge_angles + hinges


@dataclass(frozen=True, eq=False)
class DeepMimicPolicy:
    """An actor with the reference cycle it was trained on: state in, PD targets out."""

    actor: DeepMimicActor
    cycle_duration: float
    """Seconds per cycle of the reference motion (DeepMimic's phase period)."""
    reference: object = None
    """The reference :class:`~eemc.motion.Motion` itself where known (a run file's policy):
    what a character switching to this policy follows (``PolicyCharacter.switch_policy``)."""
    offset: TargetOffset | None = None
    """Moves the actor's targets to ``reference`` from the reference it started from (a
    policy trained further on another reference, :class:`TargetOffset`); None: none."""

    def act(self, time: float, links: LinkStates) -> tuple[np.ndarray, np.ndarray]:
        """PD targets (joint_quaternions (8, 4), hinge_angles (4,)) at ``time`` seconds."""
        phase_value = phase(time, self.cycle_duration)
        targets = decode_action(self.actor.act(build_state(phase_value, links)))
        return targets if self.offset is None else self.offset.apply(phase_value, *targets)


# --------------------------------------------------------------- checkpoints
def checkpoint_files(prefix: str | os.PathLike) -> list[Path]:
    """The files of a TensorFlow checkpoint ``prefix`` (``.index`` and ``.data-*``), sorted."""
    prefix = Path(prefix)
    index = prefix.with_name(prefix.name + ".index")
    if not index.is_file():
        raise InputError("TensorFlow checkpoint not found (no .index file)", prefix)
    data = sorted(prefix.parent.glob(prefix.name + ".data-*"))
    if not data:
        raise InputError("TensorFlow checkpoint has no .data file", prefix)
    return [index] + data


def checkpoint_sha256(prefix: str | os.PathLike) -> dict[str, str]:
    """sha256 of each checkpoint file, by file name."""
    return artifacts.sha256_by_name(checkpoint_files(prefix))


def read_checkpoint(prefix: str | os.PathLike) -> DeepMimicActor:
    """Read a DeepMimic PPO checkpoint's actor (needs TensorFlow, imported here only).

    Raises:
        InputError: missing files, or not a DeepMimic humanoid3d actor.
        ImportError: TensorFlow is not installed.
    """
    checkpoint_files(prefix)
    try:
        os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
        import tensorflow as tf
    except ImportError as exc:
        raise ImportError("reading a DeepMimic TensorFlow checkpoint needs TensorFlow: "
                          "pip install tensorflow-cpu (or use a converted .npz policy)") from exc
    try:
        reader = tf.train.load_checkpoint(str(prefix))
        shapes = reader.get_variable_to_shape_map()
        missing = [v for v in CHECKPOINT_VARIABLES.values() if v not in shapes]
        if missing:
            raise InputError(f"not a DeepMimic PPO checkpoint (no {missing[0]})", prefix)
        arrays = {name: reader.get_tensor(var) for name, var in CHECKPOINT_VARIABLES.items()}
    except InputError:
        raise
    except Exception as exc:  # TensorFlow raises its own error types for corrupt files
        raise InputError(f"cannot read the checkpoint ({exc.__class__.__name__})", prefix) from None
    try:
        return DeepMimicActor.from_arrays(arrays)
    except ValueError as exc:
        raise InputError(f"not a humanoid3d DeepMimic actor: {exc}", prefix) from None


# ------------------------------------------------------- npz + manifest I/O
def save_actor(actor: DeepMimicActor, folder: str | os.PathLike, source: dict,
               command: str) -> Path:
    """Write ``actor.npz`` and ``manifest.json`` into ``folder`` (all or nothing, through
    :class:`eemc.artifacts.ArtifactWriter`); return the folder.

    Args:
        source: where the weights came from (checkpoint path, sha256 of its files...).
        command: the command line that produced the folder, for the manifest.
    """
    arrays = actor.arrays()
    with artifacts.ArtifactWriter(folder) as writer:
        writer.save_npz(PAYLOAD_NAME, **arrays)
        writer.write_manifest_dict({
            "format_version": FORMAT_VERSION,
            "kind": MANIFEST_KIND,
            "architecture": {
                "layer_sizes": actor.layer_sizes,
                "hidden_activation": "relu",
                "output": "linear, then action = output * action_std + action_mean",
                "state_normaliser": "(state - state_mean) / state_std",
            },
            "state_layout": "phase, root height, 15 x (CoM position, rotation wxyz), "
                            "15 x (linear, angular velocity); heading frame (eemc.sim.deepmimic_policy)",
            "action_layout": "MOTION_JOINTS order: spherical (angle, axis xyz), hinge (angle); radians",
            "arrays": {name: list(array.shape) for name, array in arrays.items()},
            "payload": {"file": PAYLOAD_NAME, "sha256": writer.files[PAYLOAD_NAME]["sha256"]},
            "source": source,
            "command": command,
        })
    return Path(folder)


def read_manifest(folder: str | os.PathLike) -> dict:
    """The manifest of a converted policy folder, checked for format and kind."""
    return artifacts.read_checked_manifest(folder, MANIFEST_LAYOUT)


def load_actor(folder: str | os.PathLike) -> DeepMimicActor:
    """Load a folder written by :func:`save_actor`, refusing a payload the manifest does not match."""
    artifact = artifacts.open_folder(folder, MANIFEST_LAYOUT)
    arrays = artifact.load_npz(PAYLOAD_NAME)
    try:
        return DeepMimicActor.from_arrays(arrays)
    except ValueError as exc:
        raise InputError(f"invalid actor arrays: {exc}", artifact.path(PAYLOAD_NAME)) from None


def convert_checkpoint(prefix: str | os.PathLike, folder: str | os.PathLike,
                       command: str) -> DeepMimicActor:
    """Read a checkpoint once (TensorFlow) and save it as ``folder``/actor.npz + manifest."""
    actor = read_checkpoint(prefix)
    source = {
        "checkpoint": str(prefix),
        "checkpoint_name": Path(prefix).name,
        "files_sha256": checkpoint_sha256(prefix),
        "origin": SOURCE_NOTE,
    }
    save_actor(actor, folder, source, command)
    return actor


def checkpoint_cache_folder(prefix: str | os.PathLike,
                            cache_root: str | os.PathLike) -> tuple[Path, dict[str, str]]:
    """The cache folder of a checkpoint, ``cache_root/<name>-<sha>/``, and the sha256 of
    each checkpoint file (the key: a changed checkpoint gets a new folder)."""
    hashes = checkpoint_sha256(prefix)
    digest = hashlib.sha256("".join(f"{k}:{v};" for k, v in sorted(hashes.items()))
                            .encode()).hexdigest()[:16]
    return Path(cache_root) / f"{Path(prefix).name}-{digest}", hashes


def load_checkpoint_cached(prefix: str | os.PathLike, cache_root: str | os.PathLike) -> DeepMimicActor:
    """The actor of a checkpoint, through an npz cache keyed by the checkpoint's sha256.

    The first call reads the checkpoint with TensorFlow (seconds) and writes
    ``cache_root/<name>-<sha>/``; later calls load the npz (milliseconds, no
    TensorFlow).  If the cache cannot be written the actor is still returned.
    """
    folder, hashes = checkpoint_cache_folder(prefix, cache_root)
    if (folder / MANIFEST_NAME).is_file():
        try:
            if read_manifest(folder).get("source", {}).get("files_sha256") == hashes:
                return load_actor(folder)
        except InputError:
            pass  # a damaged cache entry is rebuilt below
    actor = read_checkpoint(prefix)
    source = {"checkpoint": str(prefix), "checkpoint_name": Path(prefix).name,
              "files_sha256": hashes, "origin": SOURCE_NOTE}
    try:
        save_actor(actor, folder, source, command="eemc.sim.deepmimic_policy.load_checkpoint_cached")
    except (OSError, InputError):
        pass  # a read-only cache location, or a foreign folder in the way: run without caching
    return actor



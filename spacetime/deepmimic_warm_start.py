"""A DeepMimic policy trained by others as a PPO checkpoint of ours, and back.

pybullet ships DeepMimic's humanoid3d walk (``humanoid3d_walk.ckpt``), trained for far
longer than our two cores can.  To have *that* character walk an emotion's reference, its
networks become the start of one of our PPO runs (``--init``, :mod:`spacetime.training`)
in an environment that speaks its state and action (``env_args.io = "deepmimic"``,
:mod:`spacetime.env`), and the trained actor is written back as a DeepMimic policy folder
(``policy_format: deepmimic_npz``, :mod:`eemc.sim.deepmimic_policy`), played by the same
character and control loop as the original.

Both directions are exact rewrites of the same functions (tests check them):

- **Actor.**  DeepMimic: ``a = (relu(relu(((s - m_s) / d_s) W0 + b0) W1 + b1) W2 + b2) d_a + m_a``.
  Ours: ``a = c + k · mlp((s - o) / d)``, with our observation normaliser's offset ``o``
  and divisor ``d`` (the phase passes unnormalised) and the action affine ``c``, ``k``
  (0 and pi for the ±pi action box).  With ``x_dm = x · d / d_s + (o - m_s) / d_s`` the
  first layer absorbs the normaliser (``W0' = diag(d / d_s) W0``, ``b0' = b0 + ((o - m_s) / d_s) W0``)
  and the last the action scale (``W2' = W2 d_a / k``, ``b2' = (b2 d_a + m_a - c) / k``).
  The normaliser is set to DeepMimic's statistics, frozen (its count at the maximum) and
  without its ±10 clip, so the exported actor is the trained one exactly.
- **Critic.**  DeepMimic's value network (``V = net · d_v + m_v``, its ``val_norm``) is
  folded the same way into ours (``V = centre + half-width · net``), so the first updates'
  advantages are not a fresh network's noise.  Its values were learned for DeepMimic's
  tracking reward (0 to 1 per step, gamma 0.95), ours count surviving steps (1 per step):
  the same scale, a start, not an answer.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from eemc.errors import InputError
from eemc.sim import deepmimic_policy as dmp
from spacetime import checkpoints
from spacetime.networks import NORMALIZER_STD_EPSILON, RunningNormalizer

CRITIC_VARIABLES: dict[str, str] = {
    "kernel_0": "agent/main/critic/0/dense/kernel",
    "bias_0": "agent/main/critic/0/dense/bias",
    "kernel_1": "agent/main/critic/1/dense/kernel",
    "bias_1": "agent/main/critic/1/dense/bias",
    "kernel_2": "agent/main/critic/dense/kernel",
    "bias_2": "agent/main/critic/dense/bias",
    "value_mean": "agent/resource/val_norm/mean",
    "value_std": "agent/resource/val_norm/std",
}
"""Our array names -> variable names of a DeepMimic PPO checkpoint's critic."""


def read_critic(prefix: str | os.PathLike) -> dict[str, np.ndarray]:
    """The critic arrays (:data:`CRITIC_VARIABLES`) of a DeepMimic checkpoint (TensorFlow).

    Raises:
        InputError: not a DeepMimic PPO checkpoint with a critic.
    """
    dmp.checkpoint_files(prefix)
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
    import tensorflow as tf

    reader = tf.train.load_checkpoint(str(prefix))
    shapes = reader.get_variable_to_shape_map()
    missing = [v for v in CRITIC_VARIABLES.values() if v not in shapes]
    if missing:
        raise InputError(f"not a DeepMimic PPO checkpoint with a critic (no {missing[0]})", prefix)
    return {name: np.asarray(reader.get_tensor(var), dtype=np.float64)
            for name, var in CRITIC_VARIABLES.items()}


def deepmimic_normalizer(actor: dmp.DeepMimicActor, skip, max_count: float) -> RunningNormalizer:
    """Our observation normaliser holding DeepMimic's state statistics, frozen and unclipped
    (``skip``: the indices it passes through, the phase)."""
    normalizer = RunningNormalizer(dmp.STATE_SIZE, skip=skip, max_count=max_count, clip=math.inf)
    normalizer.mean = actor.state_mean.copy()
    normalizer.var = np.maximum(actor.state_std - NORMALIZER_STD_EPSILON, 0.0) ** 2
    normalizer.count = float(max_count)
    return normalizer


def _first_layer(kernel, bias, normalizer: RunningNormalizer, mean, std):
    """The first layer fed our normalised input instead of DeepMimic's (module docstring)."""
    ratio = normalizer.std / std
    shift = (normalizer.offset - mean) / std
    return ratio[:, None] * kernel, bias + shift @ kernel


def fold_actor(actor: dmp.DeepMimicActor, normalizer: RunningNormalizer, action_centre,
               action_scale) -> list[np.ndarray]:
    """Our actor network's weights [W0, b0, W1, b1, W2, b2] (float32) computing ``actor``'s
    action from ``normalizer``'s output, through the action affine ``centre + scale · out``."""
    w0, b0 = _first_layer(actor.kernels[0], actor.biases[0], normalizer, actor.state_mean,
                          actor.state_std)
    centre, scale = np.asarray(action_centre, float), np.asarray(action_scale, float)
    w2 = actor.kernels[2] * (actor.action_std / scale)
    b2 = (actor.biases[2] * actor.action_std + actor.action_mean - centre) / scale
    weights = [w0, b0, actor.kernels[1], actor.biases[1], w2, b2]
    return [np.asarray(w, dtype=np.float32) for w in weights]


def fold_critic(critic: dict[str, np.ndarray], actor: dmp.DeepMimicActor,
                normalizer: RunningNormalizer, value_centre: float,
                value_scale: float) -> list[np.ndarray]:
    """Our critic's weights computing DeepMimic's value (its ``val_norm`` undone) from
    ``normalizer``'s output, through ``value_centre + value_scale · out``."""
    w0, b0 = _first_layer(critic["kernel_0"], critic["bias_0"], normalizer, actor.state_mean,
                          actor.state_std)
    value_std, value_mean = float(critic["value_std"][0]), float(critic["value_mean"][0])
    w2 = critic["kernel_2"] * value_std / value_scale
    b2 = (critic["bias_2"] * value_std + value_mean - value_centre) / value_scale
    weights = [w0, b0, critic["kernel_1"], critic["bias_1"], w2, b2]
    return [np.asarray(w, dtype=np.float32) for w in weights]


def write_warm_start(prefix: str | os.PathLike, folder: str | os.PathLike, config,
                     metadata: dict) -> Path:
    """Write ``folder``, a checkpoint of ours (:mod:`spacetime.checkpoints`, iteration 0)
    holding the DeepMimic checkpoint ``prefix``'s actor and critic for a run of ``config``
    (a :class:`~spacetime.ppo.PPOConfig` with hidden layers (1024, 512)) in an environment
    with ``io = "deepmimic"``: ``scripts/train.py ARGS --init FOLDER`` starts from it.

    Raises:
        InputError: ``prefix`` is not a DeepMimic humanoid3d checkpoint, or ``config``'s
            hidden layers are not the policy's.
    """
    from spacetime.ppo import PPOLearner

    actor = dmp.read_checkpoint(prefix)
    hidden = tuple(actor.layer_sizes[1:-1])
    if tuple(config.hidden_sizes) != hidden:
        raise InputError(f"the policy has hidden layers {hidden}; give model_args.hidden_sizes "
                         f"{list(hidden)}", prefix)
    critic = read_critic(prefix)
    low = np.full(dmp.ACTION_SIZE, -math.pi)
    learner = PPOLearner(config, dmp.STATE_SIZE, dmp.ACTION_SIZE, low, -low)
    learner.normalizer = deepmimic_normalizer(actor, config.normalizer_skip,
                                              config.normalizer_max_samples)
    learner.actor.set_weights(fold_actor(actor, learner.normalizer, learner.action_centre,
                                         learner.action_scale))
    learner.critic.set_weights(fold_critic(critic, actor, learner.normalizer,
                                           learner.value_centre, learner.value_scale))
    learner.refresh_inference_weights()
    source = {"deepmimic_checkpoint": str(prefix), "files_sha256": dmp.checkpoint_sha256(prefix),
              "origin": dmp.SOURCE_NOTE}
    checkpoints.write_checkpoint(Path(folder), learner, config, checkpoints.TrainerState(),
                                 dict(metadata, warm_start_from=source))
    return Path(folder)


def export_actor(path: str | os.PathLike) -> dmp.DeepMimicActor:
    """The actor of a checkpoint of ours trained with ``io = "deepmimic"`` (a checkpoint, a
    ``checkpoints/`` or run folder) as a DeepMimic actor computing the same actions.

    Raises:
        InputError: a checkpoint whose actor a DeepMimic actor cannot hold (another state
            or action size, other hidden layers, a normaliser that clips).
    """
    snapshot = checkpoints.load_policy(path)
    env_args = snapshot.manifest.get("metadata", {}).get("env_args", {})
    if env_args.get("io") != "deepmimic":
        raise InputError('not trained with env_args "io": "deepmimic"', snapshot.folder)
    normalizer = snapshot.normalizer
    if math.isfinite(normalizer.clip):
        raise InputError(f"its observation normaliser clips at ±{normalizer.clip:g}, which a "
                         "DeepMimic actor cannot; warm-start it with "
                         "scripts/deepmimic_warm_start.py", snapshot.folder)
    weights = [np.asarray(w, dtype=np.float64) for w in snapshot.actor_weights]
    try:
        return dmp.DeepMimicActor(
            kernels=tuple(weights[0::2]), biases=tuple(weights[1::2]),
            state_mean=normalizer.offset, state_std=normalizer.std,
            action_mean=np.broadcast_to(snapshot.action_centre, (dmp.ACTION_SIZE,)),
            action_std=np.broadcast_to(snapshot.action_scale, (dmp.ACTION_SIZE,)))
    except ValueError as exc:
        raise InputError(f"not a DeepMimic humanoid3d actor: {exc}", snapshot.folder) from None

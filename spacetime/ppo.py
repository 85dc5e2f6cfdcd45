"""Proximal Policy Optimisation, written to be read top to bottom (thesis §2.1, §3.2, §5.7.3).

PPO (Schulman et al. 2017) alternates two phases: *collect* a batch of
experience with the current stochastic policy, then *improve* the policy with
a few epochs of minibatch gradient steps on a clipped surrogate objective that
keeps the new policy close to the one that collected the data.  This is the
algorithm Spacetime Bounds (Ma et al. 2021) trains its feedback controller
with; the defaults below are Spacetime Bounds' where it has one (4096 samples
per iteration, minibatches of 256, gamma = lambda = 0.95, clip 0.2, fixed
action noise 0.1, observation normaliser frozen after 1M samples, advantages
standardised and clipped to ±4, values clipped to the survival-reward range
[0, 1/(1-gamma)]).  Where we differ we say so: Adam instead of SGD with
momentum (SGD needs an actor learning rate of 2.5e-6 and ~25M samples; on two
cores we want fewer), and several epochs per batch instead of one.

Sections
--------
1. Configuration          :class:`PPOConfig`
2. Gaussian policy        action mapping and log-probabilities (numpy and TF)
3. Rollout storage        :class:`RolloutStorage`, :func:`collect_rollout`
4. GAE                    :func:`compute_gae`
5. Start-phase importance sampling (Spacetime Bounds)  :class:`StartPhaseSampler`
6. Clipped losses         :func:`ppo_losses`
7. Learner                :class:`PPOLearner` (networks, optimisers, one update)
8. Batches                :class:`Batch`, :func:`batch_from_rollout` (a rollout -> what an update learns from)

The training run that alternates collecting and updating (plan, collect, fit,
evaluate, record, save) is :func:`spacetime.training.train`.

Glossary: ``obs`` observation, ``act`` action, ``logp`` log-probability,
``adv`` advantage, ``ret`` return (the value target), ``b_`` a whole batch
(flattened rollout), ``mb_`` one minibatch, T steps per environment per
rollout, N environments.  Metric names are namespaced:
``charts/…`` (episodes), ``losses/…`` (optimisation), ``eval/…``, ``perf/…``.

TensorFlow is imported inside :class:`PPOLearner`; the rollout runs the actor
in numpy (see :mod:`spacetime.networks`).
"""
from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from spacetime.networks import RunningNormalizer, build_mlp, mlp_forward, mlp_weights

LOG_2PI = math.log(2.0 * math.pi)


# ============================================================================
# 1. Configuration
# ============================================================================
@dataclass(frozen=True)
class PPOConfig:
    """Every knob of a training run; saved as JSON next to its checkpoints."""

    seed: int = 0
    """Seeds numpy, Python, TensorFlow/Keras and every environment (see :func:`seed_everything`)."""
    num_iterations: int = 6000
    """Collect/update iterations (``iter_num`` of thesis Table 5.5)."""
    samples_per_iteration: int = 4096
    """Control steps collected per iteration, over all environments (Spacetime Bounds: 4096)."""
    envs_per_worker: int = 2
    """Environments each rollout worker steps; N = workers x envs_per_worker."""
    num_epochs: int = 4
    """Passes over each batch (Spacetime Bounds: 1, with SGD)."""
    minibatch_size: int = 256
    """Samples per gradient step."""
    gamma: float = 0.95
    """Discount factor (Table 5.5 ``gamma``)."""
    gae_lambda: float = 0.95
    """GAE's lambda: 0 is one-step TD, 1 is Monte Carlo."""
    clip_ratio: float = 0.2
    """PPO's epsilon: probability ratios outside [1-eps, 1+eps] get no gradient."""
    actor_learning_rate: float = 5e-5
    """Adam step size of the actor (and the learned noise)."""
    critic_learning_rate: float = 1e-3
    """Adam step size of the critic."""
    max_grad_norm: float = 1.0
    """Global gradient-norm clip of each network's update."""
    action_noise: float = 0.1
    """Standard deviation of the Gaussian action noise, in action units (radians for joint offsets)."""
    learn_action_noise: bool = False
    """False: the noise stays ``action_noise`` (Spacetime Bounds); True: a learned state-independent log-std."""
    entropy_coef: float = 0.0
    """Weight of the entropy bonus (only matters with learned noise)."""
    normalize_advantages: bool = True
    """Standardise advantages over the batch."""
    advantage_clip: float | None = 4.0
    """Clip standardised advantages to ±this (None: no clip)."""
    value_range: tuple[float, float] | None = None
    """(min, max) of the value: the critic outputs centre + half-width x net, targets are clipped,
    and the value loss is divided by half-width² (Spacetime Bounds, survival reward: (0, 1/(1-gamma))).
    None: unbounded value, unit scale."""
    reward_scale: float = 1.0
    """Rewards are multiplied by this before GAE (logged returns are unscaled)."""
    hidden_sizes: tuple[int, ...] = (1024, 512)
    """Hidden ReLU layers of actor and critic (Spacetime Bounds: 1024, 512)."""
    output_init_scale: float = 0.001
    """The actor's output layer starts uniform in ±this."""
    normalizer_skip: tuple[int, ...] = ()
    """Observation indices left unnormalised (the phase, index 0, for Spacetime Bounds)."""
    normalizer_max_samples: float = 1e6
    """The observation statistics freeze after this many samples."""
    target_kl: float | None = None
    """Stop an iteration's epochs early once the approximate KL exceeds this (None: never)."""
    use_importance_sampling: bool = False
    """Sample episode start phases where the value is low (Table 5.5 ``use_importance_sampling``)."""
    num_segments: int = 10
    """Phase bins of the importance sampler (Table 5.5 ``num_segments``)."""
    importance_uniform_share: float = 0.2
    """Share of start phases still drawn uniformly (Spacetime Bounds ``sample_base``)."""
    importance_decay: float = 0.99
    """Running-average factor of each bin's value (Spacetime Bounds ``sample_gamma``)."""
    phase_index: int = 0
    """Observation index holding the phase in [0, 1) (used by the importance sampler)."""
    eval_every: int = 10
    """Evaluate the deterministic policy every this many iterations (0: never)."""
    eval_mode: str | None = None
    """``options={"mode": eval_mode}`` for evaluation resets (Spacetime Bounds: "test"); None: no options."""
    train_mode: str | None = None
    """``options={"mode": train_mode}`` for training resets; None: no options."""
    checkpoint_every: int = 10
    """Write a checkpoint every this many iterations (and at the end)."""
    keep_checkpoints: int = 2
    """Numbered checkpoints kept besides ``best``."""

    def __post_init__(self) -> None:
        positive = ("num_iterations", "samples_per_iteration", "envs_per_worker", "num_epochs",
                    "minibatch_size", "num_segments")
        for name in positive:
            if int(getattr(self, name)) < 1:
                raise ValueError(f"PPOConfig.{name} must be at least 1, got {getattr(self, name)}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"PPOConfig.gamma must be in [0, 1), got {self.gamma}")
        if not 0.0 <= self.gae_lambda <= 1.0:
            raise ValueError(f"PPOConfig.gae_lambda must be in [0, 1], got {self.gae_lambda}")
        if self.action_noise <= 0:
            raise ValueError(f"PPOConfig.action_noise must be positive, got {self.action_noise}")
        if self.value_range is not None:
            low, high = self.value_range
            if not high > low:
                raise ValueError(f"PPOConfig.value_range must be (min, max) with max > min, got {self.value_range}")
            object.__setattr__(self, "value_range", (float(low), float(high)))
        object.__setattr__(self, "hidden_sizes", tuple(int(h) for h in self.hidden_sizes))
        object.__setattr__(self, "normalizer_skip", tuple(int(i) for i in self.normalizer_skip))

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> "PPOConfig":
        """Build from a dict; unknown keys are an error naming them."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown PPO settings: {', '.join(unknown)}")
        values = dict(data)
        for key in ("hidden_sizes", "normalizer_skip", "value_range"):
            if values.get(key) is not None:
                values[key] = tuple(values[key])
        return cls(**values)


def seed_everything(seed: int) -> np.random.Generator:
    """The one place that seeds Python, numpy and (when loaded) TensorFlow/Keras; returns the learner's RNG."""
    import sys

    random.seed(seed)
    np.random.seed(seed % 2**32)
    if "keras" in sys.modules or "tensorflow" in sys.modules:
        import keras

        keras.utils.set_random_seed(seed % 2**32)
    return np.random.default_rng(seed)


# ============================================================================
# 2. Gaussian policy
# ============================================================================
def action_affine(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half-width (act_dim,) mapping the actor's unit output to the action range.

    Unbounded dimensions get centre 0 and scale 1.
    """
    low = np.asarray(low, dtype=np.float64)
    high = np.asarray(high, dtype=np.float64)
    bounded = np.isfinite(low) & np.isfinite(high)
    centre = np.where(bounded, 0.5 * (low + high), 0.0)
    scale = np.where(bounded, 0.5 * (high - low), 1.0)
    return centre.astype(np.float32), scale.astype(np.float32)


def gaussian_logp(actions: np.ndarray, means: np.ndarray, log_std: np.ndarray) -> np.ndarray:
    """Log-density (B,) of actions (B, A) under diagonal Gaussians N(means, exp(log_std)²)."""
    z = (actions - means) / np.exp(log_std)
    return -0.5 * np.sum(z * z + 2.0 * log_std + LOG_2PI, axis=-1)


# ============================================================================
# 3. Rollout storage
# ============================================================================
class RolloutStorage:
    """Preallocated (T, N, ...) arrays for one rollout.

    ``obs`` are raw (unnormalised) observations; the learner normalises them
    with the statistics that were frozen while the rollout ran.
    ``episode_starts[t, i]`` marks the first observation of an episode;
    ``final_values[t, i]`` is V(last observation) where an episode was
    truncated at step t (bootstrapping), 0 elsewhere.
    """

    def __init__(self, num_steps: int, num_envs: int, obs_dim: int, act_dim: int):
        shape = (num_steps, num_envs)
        self.num_steps, self.num_envs = num_steps, num_envs
        self.obs = np.zeros(shape + (obs_dim,), dtype=np.float32)
        self.actions = np.zeros(shape + (act_dim,), dtype=np.float32)
        self.logp = np.zeros(shape, dtype=np.float32)
        self.rewards = np.zeros(shape, dtype=np.float64)
        self.terminated = np.zeros(shape, dtype=bool)
        self.truncated = np.zeros(shape, dtype=bool)
        self.episode_starts = np.zeros(shape, dtype=bool)
        self.values = np.zeros(shape, dtype=np.float64)
        self.final_obs = np.zeros(shape + (obs_dim,), dtype=np.float32)
        self.last_obs = np.zeros((num_envs, obs_dim), dtype=np.float32)
        self.episode_returns: list[float] = []
        self.episode_lengths: list[int] = []

    @property
    def dones(self) -> np.ndarray:
        return self.terminated | self.truncated


class RolloutState:
    """What carries over between rollouts: the current observations and which are episode starts."""

    def __init__(self, obs: np.ndarray):
        self.obs = obs
        self.starts = np.ones(obs.shape[0], dtype=bool)


def collect_rollout(vec_env, learner: "PPOLearner", storage: RolloutStorage,
                    state: RolloutState, rng: np.random.Generator) -> None:
    """Fill ``storage`` with T lock-steps of all N environments, sampling from the policy.

    The actor runs in numpy on the whole batch of environments at once.
    Episodes that do not finish carry over to the next rollout via ``state``.
    """
    std = np.exp(learner.log_std_numpy())
    for t in range(storage.num_steps):
        means = learner.action_means(state.obs)
        actions = (means + std * rng.standard_normal(means.shape)).astype(np.float32)
        storage.obs[t] = state.obs
        storage.actions[t] = actions
        storage.logp[t] = gaussian_logp(actions, means, np.log(std))
        storage.episode_starts[t] = state.starts
        result = vec_env.step(actions)
        storage.rewards[t] = result.rewards
        storage.terminated[t] = result.terminated
        storage.truncated[t] = result.truncated
        storage.final_obs[t] = result.final_observations
        done = result.terminated | result.truncated
        for i in np.flatnonzero(done):
            storage.episode_returns.append(float(result.episode_returns[i]))
            storage.episode_lengths.append(int(result.episode_lengths[i]))
        state.obs = result.observations
        state.starts = done
    storage.last_obs[:] = state.obs


# ============================================================================
# 4. Generalised advantage estimation
# ============================================================================
def compute_gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray,
                terminated: np.ndarray, dones: np.ndarray, gamma: float,
                gae_lambda: float) -> tuple[np.ndarray, np.ndarray]:
    """Advantages and value targets (T, N) by GAE(lambda) (Schulman et al. 2016).

    With the TD error

        delta_t = r_t + gamma * (1 - terminated_t) * V(s_{t+1}) - V(s_t)

    the advantage is the exponentially weighted sum of future TD errors of the
    same episode,

        A_t = delta_t + gamma * lambda * (1 - done_t) * A_{t+1},   A_T = 0,

    and the value target is ``A_t + V(s_t)``.  ``next_values[t]`` is
    V(s_{t+1}) of the state that actually followed step t: the last
    observation of the episode when it was truncated (a time limit: the value
    is bootstrapped), irrelevant when it terminated (the value after a
    terminal state is 0), and V(s_t+1) of the same episode otherwise.
    ``dones`` = terminated or truncated stops the sum at episode boundaries.

    Args:
        rewards, values, next_values: (T, N) floats.
        terminated, dones: (T, N) bools.
    Returns:
        advantages (T, N) and returns (T, N), float64.
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    next_values = np.asarray(next_values, dtype=np.float64)
    not_terminal = 1.0 - np.asarray(terminated, dtype=np.float64)
    not_done = 1.0 - np.asarray(dones, dtype=np.float64)
    advantages = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1:])
    for t in reversed(range(rewards.shape[0])):
        delta = rewards[t] + gamma * not_terminal[t] * next_values[t] - values[t]
        running = delta + gamma * gae_lambda * not_done[t] * running
        advantages[t] = running
    return advantages, advantages + values


def successor_values(values: np.ndarray, last_values: np.ndarray, final_values: np.ndarray,
                     dones: np.ndarray) -> np.ndarray:
    """``next_values`` for :func:`compute_gae`: V(s_{t+1}) (T, N) from a rollout's values.

    ``values`` (T, N) are V(s_t); ``last_values`` (N,) V of the observation after the
    last step; ``final_values`` (T, N) V of each finished episode's last observation.
    """
    next_values = np.empty_like(values)
    next_values[:-1] = values[1:]
    next_values[-1] = last_values
    return np.where(dones, final_values, next_values)


# ============================================================================
# 5. Start-phase importance sampling (Spacetime Bounds)
# ============================================================================
class StartPhaseSampler:
    """Where episodes start: more often in phase segments whose start value is low.

    Spacetime Bounds splits the phase [0, 1) into ``num_segments`` bins and
    keeps a running average of the value target of episodes that started in
    each bin.  Start phases are drawn with probability
    ``uniform_share / K + (1 - uniform_share) * softmax(-(v - v_max) / (gap + 0.01))``,
    so hard-to-survive segments are practised more while every segment keeps
    some samples.
    """

    def __init__(self, num_segments: int, uniform_share: float, decay: float):
        self.num_segments = int(num_segments)
        self.uniform_share = float(uniform_share)
        self.decay = float(decay)
        self.values = np.zeros(self.num_segments)

    def record(self, phases: np.ndarray, start_values: np.ndarray) -> None:
        """Fold in value targets (M,) of episodes that started at phases (M,)."""
        bins = np.clip((np.asarray(phases) * self.num_segments).astype(int), 0, self.num_segments - 1)
        for k in range(self.num_segments):
            mask = bins == k
            if np.any(mask):
                self.values[k] = (self.decay * self.values[k]
                                  + (1.0 - self.decay) * float(np.mean(start_values[mask])))

    def probabilities(self) -> np.ndarray:
        """(num_segments,) probability of starting in each phase segment."""
        gap = self.values.max() - self.values.min()
        logits = -(self.values - self.values.max()) / (gap + 0.01)
        weights = np.exp(logits - logits.max())
        weights /= weights.sum()
        return (1.0 - self.uniform_share) * weights + self.uniform_share / self.num_segments


# ============================================================================
# 6. Clipped losses
# ============================================================================
class Minibatch(NamedTuple):
    obs: Any        # (B, obs_dim) normalised observations
    actions: Any    # (B, act_dim) sampled actions
    logp_old: Any   # (B,) log-probabilities under the rollout policy
    advantages: Any  # (B,)
    returns: Any    # (B,) value targets


def ppo_losses(tf, means, log_std, values, mb: Minibatch, clip_ratio: float,
               value_scale: float):
    """PPO's losses for one minibatch, as TensorFlow tensors.

    - policy: ``-mean(min(ratio * A, clip(ratio, 1-eps, 1+eps) * A))`` with
      ``ratio = pi_new(a|s) / pi_old(a|s)``: no incentive to move the ratio
      beyond the clip range in the direction that the advantage rewards;
    - value: squared error to the targets, divided by ``value_scale²`` so its
      size does not depend on the reward scale;
    - entropy of the Gaussian (per sample, summed over action dimensions);
    - diagnostics: approximate KL(old || new) as ``mean((ratio - 1) - log ratio)``
      (an unbiased, non-negative estimator) and the clipped fraction.
    """
    std = tf.exp(log_std)
    z = (mb.actions - means) / std
    logp = -0.5 * tf.reduce_sum(z * z + 2.0 * log_std + LOG_2PI, axis=-1)
    log_ratio = logp - mb.logp_old
    ratio = tf.exp(log_ratio)
    surrogate = ratio * mb.advantages
    clipped = tf.clip_by_value(ratio, 1.0 - clip_ratio, 1.0 + clip_ratio) * mb.advantages
    policy_loss = -tf.reduce_mean(tf.minimum(surrogate, clipped))
    value_loss = tf.reduce_mean(tf.square(values - mb.returns)) / (value_scale ** 2)
    entropy = tf.reduce_sum(log_std + 0.5 * (LOG_2PI + 1.0)) * tf.ones_like(policy_loss)
    approx_kl = tf.reduce_mean((ratio - 1.0) - log_ratio)
    clip_fraction = tf.reduce_mean(tf.cast(tf.abs(ratio - 1.0) > clip_ratio, tf.float32))
    return policy_loss, value_loss, entropy, approx_kl, clip_fraction


# ============================================================================
# 7. Learner: networks, optimisers, one PPO update
# ============================================================================
class PPOLearner:
    """Actor, critic, action noise, their Adam optimisers and the observation normaliser."""

    def __init__(self, config: PPOConfig, obs_dim: int, act_dim: int,
                 action_low: np.ndarray, action_high: np.ndarray):
        import keras
        import tensorflow as tf

        self.tf = tf
        self.config = config
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        self.action_centre, self.action_scale = action_affine(action_low, action_high)
        if config.value_range is None:
            self.value_centre, self.value_scale = 0.0, 1.0
        else:
            low, high = config.value_range
            self.value_centre, self.value_scale = 0.5 * (low + high), 0.5 * (high - low)
        self.normalizer = RunningNormalizer(obs_dim, skip=config.normalizer_skip,
                                            max_count=config.normalizer_max_samples)
        self.actor = build_mlp(obs_dim, config.hidden_sizes, act_dim,
                               output_init_scale=config.output_init_scale,
                               seed=config.seed * 100 + 1, name="actor")
        self.critic = build_mlp(obs_dim, config.hidden_sizes, 1, output_init_scale=None,
                                seed=config.seed * 100 + 51, name="critic")
        self.log_std = tf.Variable(np.full(act_dim, math.log(config.action_noise), dtype=np.float32),
                                   trainable=config.learn_action_noise, name="log_std")
        self.actor_optimizer = keras.optimizers.Adam(config.actor_learning_rate, epsilon=1e-5)
        self.critic_optimizer = keras.optimizers.Adam(config.critic_learning_rate, epsilon=1e-5)
        self.actor_optimizer.build(self._actor_variables())
        self.critic_optimizer.build(self.critic.trainable_variables)
        self._train_step = tf.function(self._train_step_eager, reduce_retracing=True)
        self.refresh_inference_weights()

    def _actor_variables(self) -> list:
        variables = list(self.actor.trainable_variables)
        if self.config.learn_action_noise:
            variables.append(self.log_std)
        return variables

    # ------------------------------------------------------------ inference
    def refresh_inference_weights(self) -> None:
        """Copy the network weights to numpy for rollouts (after every update or load)."""
        self._actor_np = mlp_weights(self.actor)
        self._critic_np = mlp_weights(self.critic)

    def log_std_numpy(self) -> np.ndarray:
        return np.asarray(self.log_std.numpy(), dtype=np.float64)

    def action_means(self, raw_obs: np.ndarray) -> np.ndarray:
        """Deterministic actions (N, act_dim) for raw observations (N, obs_dim)."""
        unit = mlp_forward(self._actor_np, self.normalizer.normalize(raw_obs))
        return self.action_centre + self.action_scale * unit

    def values(self, raw_obs: np.ndarray) -> np.ndarray:
        """State values (...,) of raw observations (..., obs_dim)."""
        shape = raw_obs.shape[:-1]
        flat = self.normalizer.normalize(raw_obs.reshape(-1, self.obs_dim))
        out = mlp_forward(self._critic_np, flat)[:, 0]
        return (self.value_centre + self.value_scale * out.astype(np.float64)).reshape(shape)

    # --------------------------------------------------------------- update
    def _train_step_eager(self, obs, actions, logp_old, advantages, returns):
        tf = self.tf
        cfg = self.config
        mb = Minibatch(obs, actions, logp_old, advantages, returns)
        with tf.GradientTape(persistent=True) as tape:
            means = self.action_centre + self.action_scale * self.actor(obs, training=True)
            values = self.value_centre + self.value_scale * self.critic(obs, training=True)[:, 0]
            policy_loss, value_loss, entropy, approx_kl, clip_fraction = ppo_losses(
                tf, means, self.log_std, values, mb, cfg.clip_ratio, self.value_scale)
            actor_loss = policy_loss - cfg.entropy_coef * entropy
        actor_vars = self._actor_variables()
        actor_grads = tape.gradient(actor_loss, actor_vars)
        critic_grads = tape.gradient(value_loss, self.critic.trainable_variables)
        del tape
        actor_grads, actor_norm = tf.clip_by_global_norm(actor_grads, cfg.max_grad_norm)
        critic_grads, critic_norm = tf.clip_by_global_norm(critic_grads, cfg.max_grad_norm)
        self.actor_optimizer.apply_gradients(zip(actor_grads, actor_vars))
        self.critic_optimizer.apply_gradients(zip(critic_grads, self.critic.trainable_variables))
        return {"losses/policy": policy_loss, "losses/value": value_loss,
                "losses/entropy": entropy, "losses/approx_kl": approx_kl,
                "losses/clip_fraction": clip_fraction, "losses/actor_grad_norm": actor_norm,
                "losses/critic_grad_norm": critic_norm}

    def update(self, b_obs: np.ndarray, b_actions: np.ndarray, b_logp: np.ndarray,
               b_advantages: np.ndarray, b_returns: np.ndarray,
               rng: np.random.Generator) -> dict[str, float]:
        """Several epochs of shuffled minibatch steps on one batch; returns mean metrics.

        ``b_obs`` are raw observations; they are normalised here with the
        statistics used while collecting them.
        """
        cfg = self.config
        tf = self.tf
        obs = self.normalizer.normalize(b_obs)
        tensors = [tf.constant(a, dtype=tf.float32) for a in
                   (obs, b_actions, b_logp, b_advantages, b_returns)]
        num = obs.shape[0]
        size = min(cfg.minibatch_size, num)
        sums: dict[str, float] = {}
        steps = 0
        stopped_early = False
        for _ in range(cfg.num_epochs):
            order = rng.permutation(num)
            kls = []
            for start in range(0, num - size + 1, size):
                index = tf.constant(order[start:start + size])
                metrics = self._train_step(*[tf.gather(t, index) for t in tensors])
                for key, value in metrics.items():
                    sums[key] = sums.get(key, 0.0) + float(value)
                kls.append(float(metrics["losses/approx_kl"]))
                steps += 1
            if cfg.target_kl is not None and np.mean(kls) > cfg.target_kl:
                stopped_early = True
                break
        self.refresh_inference_weights()
        out = {key: value / max(steps, 1) for key, value in sums.items()}
        out["losses/gradient_steps"] = float(steps)
        out["losses/stopped_early"] = float(stopped_early)
        out["losses/action_std"] = float(np.mean(np.exp(self.log_std_numpy())))
        return out


# ============================================================================
# 8. Batches: a filled rollout, flattened, with its advantages and value targets
# ============================================================================
class Batch(NamedTuple):
    """A rollout flattened to B = T*N samples: what one :meth:`PPOLearner.update` learns from."""

    obs: np.ndarray         # (B, obs_dim) raw observations
    actions: np.ndarray     # (B, act_dim) sampled actions
    logp: np.ndarray        # (B,) log-probabilities under the rollout policy
    advantages: np.ndarray  # (B,) GAE advantages, standardised and clipped as configured
    returns: np.ndarray     # (B,) value targets (clipped to ``value_range`` when set)
    starts: np.ndarray      # (B,) bool: the first observation of an episode


def batch_from_rollout(learner: PPOLearner, storage: RolloutStorage, config: PPOConfig) -> Batch:
    """Values, GAE advantages and value targets of a filled rollout, flattened to (T*N, ...)."""
    storage.values[:] = learner.values(storage.obs)
    last_values = learner.values(storage.last_obs)
    final_values = np.zeros_like(storage.values)
    if storage.truncated.any():
        final_values[storage.truncated] = learner.values(storage.final_obs[storage.truncated])
    next_values = successor_values(storage.values, last_values, final_values, storage.dones)
    advantages, returns = compute_gae(storage.rewards * config.reward_scale, storage.values,
                                      next_values, storage.terminated, storage.dones,
                                      config.gamma, config.gae_lambda)
    if config.value_range is not None:
        returns = np.clip(returns, *config.value_range)
    flat = lambda a: a.reshape((-1,) + a.shape[2:])  # noqa: E731  (T, N, ...) -> (T*N, ...)
    b_adv = flat(advantages)
    if config.normalize_advantages:
        b_adv = (b_adv - b_adv.mean()) / (b_adv.std() + 1e-8)
    if config.advantage_clip is not None:
        b_adv = np.clip(b_adv, -config.advantage_clip, config.advantage_clip)
    return Batch(obs=flat(storage.obs), actions=flat(storage.actions), logp=flat(storage.logp),
                 advantages=b_adv, returns=flat(returns), starts=flat(storage.episode_starts))

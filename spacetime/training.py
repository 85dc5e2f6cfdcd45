"""A PPO training run in named stages (thesis §5.7.3): plan, collect, fit, evaluate, record, save.

:func:`train` (what ``scripts/train.py`` and :func:`spacetime.launch.run_training`
call) opens the environments, builds or restores the learner (:func:`restore`),
plans the run (:func:`plan`) and repeats :func:`run_iteration` until the planned
iteration is reached.  An iteration is these stages, each a function with a typed
result:

=================  =====================================================================
:func:`collect`    one rollout of the stochastic policy and its GAE batch; the start-phase
                   sampler learns where episodes fail (:class:`Collected`)
:func:`fit`        PPO's epochs on the batch, then the observation statistics (:class:`Fitted`)
:func:`evaluate`   every ``eval_every`` iterations: one deterministic episode per environment,
                   the best score so far, fresh training resets (:class:`Evaluation`)
:func:`record`     counters, survival milestones and the iteration's metrics, logged
:func:`save`       the numbered and the best checkpoints (:class:`Saved`)
=================  =====================================================================

The PPO maths (storage, GAE, losses, the learner and its update) is
:mod:`spacetime.ppo`; checkpoints are :mod:`spacetime.checkpoints`.  Seeds: the
learner's RNG comes from :func:`spacetime.ppo.seed_everything`; training resets use
``seed * 10000 + iteration * N + i`` (:attr:`RunPlan.reset_seed`, plus ``7919 *
iteration`` after an evaluation) and evaluations ``10**6 + iteration * N + i``, so a
resumed run continues exactly as an uninterrupted one.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import numpy as np

from eemc.blas import single_threaded_blas
from spacetime import checkpoints
from spacetime.ppo import (Batch, PPOConfig, PPOLearner, RolloutState, RolloutStorage,
                           StartPhaseSampler, batch_from_rollout, collect_rollout, seed_everything)

EVAL_SEED_BASE = 10**6
"""Evaluation episodes of iteration k reset with seeds ``EVAL_SEED_BASE + k * N + i``."""
RESET_SEED_STRIDE = 7919
"""Training resets after the evaluation of iteration k use ``reset_seed + 7919 * k + i``."""


# ============================================================================
# Plan and set-up
# ============================================================================
@dataclass(frozen=True)
class RunPlan:
    """What a run will do, fixed when it starts (or resumes)."""

    total_iterations: int
    """Stop when the trainer's iteration count reaches this (a total, not a number more)."""
    num_envs: int
    """N: environments stepped in lock-step."""
    steps_per_rollout: int
    """T: control steps per environment per iteration, ceil(samples_per_iteration / N)."""
    reset_seed: int
    """Seed of environment 0's first training reset; environment i adds i."""
    train_options: Mapping | None
    """``options`` of training resets (``{"mode": config.train_mode}``), or None."""
    eval_options: Mapping | None
    """``options`` of evaluation resets (``{"mode": config.eval_mode}``), or None."""
    eval_max_steps: int
    """Evaluation episodes are cut after this many control steps."""
    seconds_per_step: float | None
    """Control period of the environment (seconds), to score evaluations by survival time."""
    milestone_seconds: tuple[float, ...]
    """Survival times (seconds) whose first reaching in an evaluation is recorded."""
    checkpoint_dir: Path
    """``run_dir/checkpoints``."""
    metadata: Mapping[str, Any]
    """Extra JSON stored in every checkpoint manifest (env name and arguments, ...)."""


def plan(config: PPOConfig, num_envs: int, start_iteration: int, run_dir: str | Path, *,
         num_iterations: int | None = None, seconds_per_step: float | None = None,
         milestone_seconds: Sequence[float] = (), eval_max_steps: int = 1000,
         metadata: Mapping | None = None) -> RunPlan:
    """The plan of a run with ``num_envs`` environments that starts at ``start_iteration``
    (0, or the iteration of the checkpoint it resumes)."""
    return RunPlan(
        total_iterations=config.num_iterations if num_iterations is None else int(num_iterations),
        num_envs=num_envs,
        steps_per_rollout=math.ceil(config.samples_per_iteration / num_envs),
        reset_seed=config.seed * 10_000 + start_iteration * num_envs,
        train_options=None if config.train_mode is None else {"mode": config.train_mode},
        eval_options=None if config.eval_mode is None else {"mode": config.eval_mode},
        eval_max_steps=int(eval_max_steps),
        seconds_per_step=seconds_per_step,
        milestone_seconds=tuple(milestone_seconds),
        checkpoint_dir=Path(run_dir) / "checkpoints",
        metadata=dict(metadata or {}))


class Restored(NamedTuple):
    """The learner and the trainer's progress a run starts from."""

    learner: PPOLearner
    trainer_state: checkpoints.TrainerState


def restore(config: PPOConfig, vec_env, rng: np.random.Generator,
            resume_from: str | Path | None, init_from: str | Path | None = None) -> Restored:
    """A new learner for ``vec_env``'s spaces, restored exactly from ``resume_from`` when given
    (weights, optimiser moments, normaliser, counters, and ``rng``'s state), or warm-started
    from ``init_from`` (another run's networks, normaliser and action noise: a new run, its
    optimiser and counters fresh)."""
    obs_dim = int(np.prod(vec_env.observation_space.shape))
    act_dim = int(np.prod(vec_env.action_space.shape))
    learner = PPOLearner(config, obs_dim, act_dim, vec_env.action_space.low, vec_env.action_space.high)
    trainer_state = checkpoints.TrainerState()
    if resume_from is not None:
        trainer_state = checkpoints.load_into(resume_from, learner, config)
        if trainer_state.rng_state is not None:
            rng.bit_generator.state = trainer_state.rng_state
    elif init_from is not None:
        checkpoints.load_weights(init_from, learner, config, grow_inputs=True)
    return Restored(learner, trainer_state)


def start_phase_sampler(config: PPOConfig, trainer_state: checkpoints.TrainerState,
                        vec_env) -> StartPhaseSampler | None:
    """The importance sampler of start phases (restored from ``trainer_state``), its weights given
    to every environment; None when the configuration does not use one."""
    if not config.use_importance_sampling:
        return None
    sampler = StartPhaseSampler(config.num_segments, config.importance_uniform_share,
                                config.importance_decay)
    if trainer_state.sampler_values is not None:
        sampler.values = np.asarray(trainer_state.sampler_values, dtype=np.float64)
    vec_env.call("set_start_phase_weights", sampler.probabilities())
    return sampler


def training_reset(vec_env, run_plan: RunPlan, seed_offset: int = 0) -> RolloutState:
    """Reset every environment for training, environment i with ``reset_seed + seed_offset + i``."""
    seed = run_plan.reset_seed + seed_offset
    return RolloutState(vec_env.reset(seeds=[seed + i for i in range(vec_env.num_envs)],
                                      options=run_plan.train_options))


@dataclass(eq=False)
class Session:
    """What a run holds open and carries from one iteration to the next."""

    config: PPOConfig
    plan: RunPlan
    vec_env: Any
    """A :class:`spacetime.workers.VectorEnv` (or anything with its ``reset``/``step``/``call``)."""
    learner: PPOLearner
    rng: np.random.Generator
    """The learner's RNG: action noise and minibatch order."""
    trainer_state: checkpoints.TrainerState
    """Counters saved in every checkpoint; the stages update them."""
    sampler: StartPhaseSampler | None
    rollout: RolloutState
    """The environments' current observations, carried over between rollouts."""
    logger: Any
    """A :class:`spacetime.logger.TrainingLogger`."""


# ============================================================================
# The stages of an iteration
# ============================================================================
class Collected(NamedTuple):
    """One rollout and the batch PPO learns from."""

    storage: RolloutStorage
    batch: Batch
    sample_seconds: float
    """Seconds spent stepping the environments (the GAE batch not included)."""

    @property
    def num_samples(self) -> int:
        return self.storage.num_steps * self.storage.num_envs


def collect(session: Session) -> Collected:
    """T lock-steps of the N environments with the stochastic policy, then values and GAE;
    the start-phase sampler folds in the value targets of the episodes that started."""
    config, learner = session.config, session.learner
    started = time.perf_counter()
    storage = RolloutStorage(session.plan.steps_per_rollout, session.plan.num_envs,
                             learner.obs_dim, learner.act_dim)
    with single_threaded_blas():
        collect_rollout(session.vec_env, learner, storage, session.rollout, session.rng)
        sample_seconds = time.perf_counter() - started
        batch = batch_from_rollout(learner, storage, config)
    if session.sampler is not None and batch.starts.any():
        session.sampler.record(batch.obs[batch.starts, config.phase_index],
                               batch.returns[batch.starts])
        session.vec_env.call("set_start_phase_weights", session.sampler.probabilities())
    return Collected(storage, batch, sample_seconds)


class Fitted(NamedTuple):
    """What one update did."""

    metrics: dict[str, float]
    """``losses/…`` of :meth:`spacetime.ppo.PPOLearner.update`."""
    seconds: float


def fit(learner: PPOLearner, batch: Batch, rng: np.random.Generator) -> Fitted:
    """PPO's epochs on ``batch`` (normalised with the statistics it was collected with), then
    the observation statistics take in the batch's observations."""
    started = time.perf_counter()
    metrics = learner.update(batch.obs, batch.actions, batch.logp, batch.advantages,
                             batch.returns, rng)
    learner.normalizer.update(batch.obs)
    return Fitted(metrics, time.perf_counter() - started)


def iteration_metrics(collected: Collected, fitted: Fitted,
                      sampler: StartPhaseSampler | None) -> dict[str, float]:
    """The update's ``losses/…``, then the rollout's ``charts/…`` and ``perf/…``."""
    storage = collected.storage
    metrics = dict(fitted.metrics)
    if storage.episode_returns:
        metrics["charts/episode_return"] = float(np.mean(storage.episode_returns))
        metrics["charts/episode_length"] = float(np.mean(storage.episode_lengths))
    metrics["charts/episodes"] = float(len(storage.episode_returns))
    metrics["charts/value_mean"] = float(storage.values.mean())
    metrics["perf/samples_per_second"] = collected.num_samples / max(collected.sample_seconds, 1e-9)
    metrics["perf/sample_seconds"] = collected.sample_seconds
    metrics["perf/update_seconds"] = fitted.seconds
    if sampler is not None:
        metrics["charts/start_phase_max_prob"] = float(sampler.probabilities().max())
    return metrics


class Evaluation(NamedTuple):
    """One deterministic episode per environment."""

    returns: np.ndarray
    """(N,) undiscounted return of each episode."""
    lengths: np.ndarray
    """(N,) control steps each episode lasted (at most ``eval_max_steps``)."""
    score: float
    """Mean length when steps have a duration (survival), else mean return."""
    improved: bool
    """The score beat every earlier evaluation's."""

    def metrics(self, seconds_per_step: float | None) -> dict[str, float]:
        metrics = {"eval/return": float(self.returns.mean()),
                   "eval/length": float(self.lengths.mean()),
                   "eval/min_length": float(self.lengths.min())}
        if seconds_per_step:
            metrics["eval/seconds"] = float(self.lengths.mean() * seconds_per_step)
        return metrics


def deterministic_episodes(vec_env, learner: PPOLearner, seeds: Sequence[int],
                           options: Mapping | None,
                           max_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """One episode per environment with the mean action; returns (returns (N,), lengths (N,)).

    Environment i resets with ``seeds[i]`` and ``options``; episodes longer than
    ``max_steps`` are cut there.  The caller resets for training afterwards.
    """
    obs = vec_env.reset(seeds=list(seeds), options=options)
    returns = np.zeros(vec_env.num_envs)
    lengths = np.zeros(vec_env.num_envs, dtype=np.int64)
    alive = np.ones(vec_env.num_envs, dtype=bool)
    for _ in range(max_steps):
        result = vec_env.step(learner.action_means(obs).astype(np.float32))
        returns += np.where(alive, result.rewards, 0.0)
        lengths += alive
        alive &= ~(result.terminated | result.truncated)
        obs = result.observations
        if not alive.any():
            break
    return returns, lengths


def evaluation_due(config: PPOConfig, iteration: int) -> bool:
    return config.eval_every > 0 and iteration % config.eval_every == 0


def evaluate(session: Session) -> Evaluation:
    """Evaluate the deterministic policy after the current iteration, keep the best score, and
    reset the environments for training (the evaluation ended their episodes)."""
    run_plan, state = session.plan, session.trainer_state
    first_seed = EVAL_SEED_BASE + state.iteration * run_plan.num_envs
    with single_threaded_blas():
        returns, lengths = deterministic_episodes(
            session.vec_env, session.learner, range(first_seed, first_seed + run_plan.num_envs),
            run_plan.eval_options, run_plan.eval_max_steps)
    score = float(lengths.mean()) if run_plan.seconds_per_step else float(returns.mean())
    improved = score > state.best_eval
    state.best_eval = max(state.best_eval, score)
    session.rollout = training_reset(session.vec_env, run_plan,
                                     seed_offset=RESET_SEED_STRIDE * state.iteration)
    return Evaluation(returns, lengths, score, improved)


def record(session: Session, metrics: dict[str, float]) -> None:
    """Record first reached survival milestones and the run's totals, and log ``metrics``
    (which gain ``charts/total_samples`` and ``charts/wall_seconds``)."""
    state, run_plan = session.trainer_state, session.plan
    if "eval/seconds" in metrics:
        for threshold in run_plan.milestone_seconds:
            key = f"{threshold:g}"
            if key not in state.milestones and metrics["eval/seconds"] >= threshold:
                state.milestones[key] = {
                    "iteration": state.iteration, "samples": state.total_samples,
                    "wall_seconds": round(state.wall_seconds, 1),
                    "eval_seconds": metrics["eval/seconds"]}
    metrics["charts/total_samples"] = float(state.total_samples)
    metrics["charts/wall_seconds"] = state.wall_seconds
    session.logger.log(state.iteration, metrics)


class Saved(NamedTuple):
    """Which checkpoints an iteration wrote."""

    numbered: bool
    """``iter_NNNNNN`` (and ``latest.json``): every ``checkpoint_every`` iterations and the last."""
    best: bool
    """``best``: the evaluation improved."""


def save(session: Session, improved: bool) -> Saved:
    """Store the RNG and sampler state in the trainer state and write the checkpoints due."""
    state, run_plan, config = session.trainer_state, session.plan, session.config
    state.rng_state = session.rng.bit_generator.state
    state.sampler_values = None if session.sampler is None else session.sampler.values.tolist()
    numbered = (state.iteration >= run_plan.total_iterations
                or state.iteration % config.checkpoint_every == 0)
    if numbered or improved:
        checkpoints.save_training(run_plan.checkpoint_dir, session.learner, config, state,
                                  dict(run_plan.metadata), numbered=numbered, best=improved,
                                  keep=config.keep_checkpoints)
    return Saved(numbered=numbered, best=improved)


class IterationResult(NamedTuple):
    iteration: int
    """The trainer's iteration count after this one."""
    metrics: dict[str, float]
    """Everything logged for it (``losses/``, ``charts/``, ``perf/``, ``eval/``)."""
    evaluation: Evaluation | None
    saved: Saved


def run_iteration(session: Session) -> IterationResult:
    """Collect, fit, (evaluate,) record, save: one iteration of the run."""
    started = time.perf_counter()
    collected = collect(session)
    fitted = fit(session.learner, collected.batch, session.rng)
    state = session.trainer_state
    state.iteration += 1
    state.total_samples += collected.num_samples
    metrics = iteration_metrics(collected, fitted, session.sampler)
    evaluation = evaluate(session) if evaluation_due(session.config, state.iteration) else None
    if evaluation is not None:
        metrics.update(evaluation.metrics(session.plan.seconds_per_step))
    state.wall_seconds += time.perf_counter() - started
    record(session, metrics)
    saved = save(session, improved=evaluation is not None and evaluation.improved)
    return IterationResult(state.iteration, metrics, evaluation, saved)


# ============================================================================
# The run
# ============================================================================
def configure_tensorflow(threads: int) -> None:
    """TensorFlow's intra-op threads for the update (the rollout workers are idle then)."""
    import tensorflow as tf

    try:
        tf.config.threading.set_intra_op_parallelism_threads(threads)
        tf.config.threading.set_inter_op_parallelism_threads(1)
    except RuntimeError:  # TF already initialised in this process (e.g. a second run in tests)
        pass


def open_session(config: PPOConfig, vec_env, run_dir: Path, rng: np.random.Generator, *,
                 resume_from: str | Path | None, init_from: str | Path | None = None,
                 **plan_options) -> Session:
    """Learner, trainer state, plan, start-phase sampler, first training reset and logger of a run
    (``plan_options``: the keyword arguments of :func:`plan`)."""
    from spacetime.logger import TrainingLogger

    learner, state = restore(config, vec_env, rng, resume_from, init_from)
    run_plan = plan(config, vec_env.num_envs, state.iteration, run_dir, **plan_options)
    sampler = start_phase_sampler(config, state, vec_env)   # before the reset draws start phases
    rollout = training_reset(vec_env, run_plan)
    checkpoints.remove_leftovers(run_plan.checkpoint_dir)
    logger = TrainingLogger(run_dir, resume=resume_from is not None)
    return Session(config, run_plan, vec_env, learner, rng, state, sampler, rollout, logger)


def train(config: PPOConfig, env_factories: Sequence[Callable[[], Any]], run_dir: str | Path, *,
          num_workers: int, resume_from: str | Path | None = None,
          init_from: str | Path | None = None, num_iterations: int | None = None, seconds_per_step: float | None = None,
          milestone_seconds: Sequence[float] = (), eval_max_steps: int = 1000,
          learner_threads: int | None = None, progress: bool = True,
          metadata: dict | None = None,
          on_iteration: Callable[[int, dict], None] | None = None,
          backend: str = "local", address: str | None = None) -> dict:
    """Train a PPO policy; write checkpoints and logs under ``run_dir``; return the last metrics.

    Args:
        config: the PPO settings (saved in every checkpoint).
        env_factories: one picklable factory per environment (N of them).
        run_dir: output folder: ``checkpoints/`` (numbered, ``best``, ``latest.json``),
            ``log.csv`` and ``tensorboard/``.
        num_workers: rollout subprocesses (0: step environments in this process).
        resume_from: a checkpoint folder, or a run folder (its latest checkpoint), to continue
            exactly from: weights, optimiser moments, normaliser, RNG, counters.
        init_from: a checkpoint or run folder whose networks, normaliser and action noise a
            new run starts from (a warm start; ignored when ``resume_from`` is given, which
            already carries them).
        num_iterations: stop after this many iterations *in total* (default ``config.num_iterations``).
        seconds_per_step: control period of the environment, to report evaluations in seconds.
        milestone_seconds: evaluation survival times (seconds) whose first reaching is recorded.
        eval_max_steps: cap on evaluation episode length.
        learner_threads: TensorFlow intra-op threads for the update (default: all cores).
        progress: show a progress bar.
        metadata: extra JSON (env name and arguments, ...) stored in each checkpoint manifest.
        on_iteration: called with (iteration, metrics) after each iteration.
        backend: where the rollout workers run, "local" subprocesses or "ray" actors
            (:func:`spacetime.backends.make_vector_env`; the same episodes for the same seeds).
        address: the Ray cluster's address for the "ray" backend (None: a local Ray).

    Returns:
        The last iteration's metrics with ``iteration``, ``total_samples``, ``wall_seconds``
        and ``milestones``.
    """
    from spacetime.backends import make_vector_env

    configure_tensorflow(learner_threads or os.cpu_count() or 1)
    rng = seed_everything(config.seed)   # after TensorFlow's import, so that Keras is seeded too
    run_dir = Path(run_dir)
    metrics: dict[str, float] = {}
    with make_vector_env(env_factories, num_workers, backend, address) as vec_env:
        session = open_session(config, vec_env, run_dir, rng, resume_from=resume_from,
                               init_from=init_from,
                               num_iterations=num_iterations, seconds_per_step=seconds_per_step,
                               milestone_seconds=milestone_seconds, eval_max_steps=eval_max_steps,
                               metadata=metadata)
        bar = _progress_bar(session) if progress else None
        try:
            while session.trainer_state.iteration < session.plan.total_iterations:
                result = run_iteration(session)
                metrics = result.metrics
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(_progress_summary(metrics), refresh=False)
                if on_iteration is not None:
                    on_iteration(result.iteration, metrics)
        finally:
            if bar is not None:
                bar.close()
            session.logger.close()
    state = session.trainer_state
    return {**metrics, "iteration": state.iteration, "total_samples": state.total_samples,
            "wall_seconds": state.wall_seconds, "milestones": state.milestones}


def _progress_bar(session: Session):
    from tqdm import tqdm

    return tqdm(total=session.plan.total_iterations, initial=session.trainer_state.iteration,
                unit="it", dynamic_ncols=True)


def _progress_summary(metrics: dict[str, float]) -> dict[str, str]:
    keys = {"charts/episode_return": "ret", "charts/episode_length": "len",
            "eval/length": "eval_len", "perf/samples_per_second": "sps", "losses/approx_kl": "kl"}
    return {short: f"{metrics[key]:.4g}" for key, short in keys.items() if key in metrics}

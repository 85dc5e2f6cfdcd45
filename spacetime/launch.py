"""Training-arguments files (thesis Table 5.5, Listing 5.3) -> a PPO run.

An arguments file is a JSON object with four keys::

    {"env_name": "spacetime",
     "env_args":   {...},   # SpacetimeEnv keyword arguments (Table 5.5 "env_args")
     "model_args": {...},   # "noise", "with_ffc", optionally "hidden_sizes", "learn_noise"
     "train_args": {...}}   # "iter_num", "gamma", "use_importance_sampling", "num_segments",
                            # and optionally any PPOConfig field by name

The meta arguments of Table 5.5 (``id``, ``workers``, ``ckpt``) are command-line
options of ``scripts/train.py``.  ``env_name`` may also be a gymnasium id
(e.g. ``"Pendulum-v1"``), with ``env_args`` passed to ``gymnasium.make``: the
same trainer then learns a standard control task.

A run writes to ``OUT/ID/`` (default ``models/policies/ID``): ``checkpoints/``,
``log.csv``, ``tensorboard/``, ``arguments.json``.
"""
from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass
from pathlib import Path

import gymnasium

from eemc import artifacts
from eemc.errors import InputError
from eemc.files import atomic_write
from spacetime.ppo import PPOConfig

SPACETIME = "spacetime"
DEFAULT_OUT = Path("models") / "policies"

TRAIN_ARG_NAMES = {"iter_num": "num_iterations"}
"""Table 5.5 names -> PPOConfig names where they differ."""
MODEL_ARG_NAMES = {"noise": "action_noise", "learn_noise": "learn_action_noise",
                   "hidden_sizes": "hidden_sizes"}
SURVIVAL_MILESTONES = (5.0, 10.0, 20.0)
"""Evaluation survival times (seconds) whose first reaching a run records."""


@dataclass(frozen=True)
class TrainingArguments:
    """A parsed arguments file."""

    env_name: str
    env_args: dict
    model_args: dict
    train_args: dict
    source: str

    def to_json(self) -> dict:
        return {"env_name": self.env_name, "env_args": self.env_args,
                "model_args": self.model_args, "train_args": self.train_args}


def read_arguments(path: str | os.PathLike) -> TrainingArguments:
    """Read and check an arguments file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("arguments file not found", path) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON (line {exc.lineno}: {exc.msg})", path) from None
    if not isinstance(data, dict) or "env_name" not in data:
        raise InputError('an arguments file is a JSON object with an "env_name" key', path)
    unknown = sorted(set(data) - {"env_name", "env_args", "model_args", "train_args"})
    if unknown:
        raise InputError(f"unknown top-level keys: {', '.join(unknown)}", path)
    parts = {}
    for key in ("env_args", "model_args", "train_args"):
        value = data.get(key, {})
        if not isinstance(value, dict):
            raise InputError(f'"{key}" must be a JSON object', path)
        parts[key] = dict(value)
    return TrainingArguments(str(data["env_name"]), source=str(path), **parts)


def ppo_config(args: TrainingArguments, seed: int | None = None) -> PPOConfig:
    """The PPO settings of an arguments file (Spacetime Bounds defaults for ``spacetime``)."""
    values: dict = {}
    if args.env_name == SPACETIME:
        gamma = float(args.train_args.get("gamma", PPOConfig.gamma))
        values.update(value_range=(0.0, 1.0 / (1.0 - gamma)), normalizer_skip=(0,),
                      eval_mode="test", train_mode="train")
    for key, value in args.model_args.items():
        if key == "with_ffc":
            continue
        if key not in MODEL_ARG_NAMES:
            raise InputError(f'unknown model_args key "{key}" (known: with_ffc, '
                             f'{", ".join(MODEL_ARG_NAMES)})', args.source)
        values[MODEL_ARG_NAMES[key]] = value
    for key, value in args.train_args.items():
        if key == "use_state_evolution":
            if value:
                raise InputError("use_state_evolution (Spacetime Bounds' initial-state evolution) "
                                 "is not implemented; set it to false", args.source)
            continue
        values[TRAIN_ARG_NAMES.get(key, key)] = value
    if seed is not None:
        values["seed"] = seed
    try:
        return PPOConfig.from_json(values)
    except (TypeError, ValueError) as exc:
        raise InputError(f"bad train/model arguments: {exc}", args.source) from None


def env_factories(args: TrainingArguments, num_envs: int) -> list:
    """``num_envs`` picklable environment factories."""
    if args.env_name == SPACETIME:
        from spacetime.env import make_env

        env_args = {k: v for k, v in args.env_args.items()}
        if env_args.get("enable_draw"):
            # a window per worker, and PyBullet's GUI crashes beside TensorFlow in the learner
            raise InputError("enable_draw must be false for training; watch a checkpoint with "
                             "python -m eemc play RUN.json", args.source)
        with_ffc = args.model_args.get("with_ffc", True)
        if not isinstance(with_ffc, bool):
            raise InputError(f'model_args "with_ffc" must be true or false, got {with_ffc!r}',
                             args.source)
        return [functools.partial(make_env, env_args, with_ffc) for _ in range(num_envs)]
    return [functools.partial(gymnasium.make, args.env_name, **args.env_args)
            for _ in range(num_envs)]


def check_environment(args: TrainingArguments) -> None:
    """Build one environment to report bad env_args before workers start (one clear error)."""
    factory = env_factories(args, 1)[0]
    try:
        env = factory()
    except TypeError as exc:
        raise InputError(f"bad env_args: {exc}", args.source) from None
    except gymnasium.error.Error as exc:
        raise InputError(f"unknown environment {args.env_name!r}: {exc}", args.source) from None
    env.close()


def run_training(arguments_file: str | os.PathLike, *, run_id: str | None = None,
                 workers: int | None = None, ckpt: str | None = None,
                 init: str | None = None, iterations: int | None = None,
                 out: str | os.PathLike | None = None, seed: int | None = None,
                 progress: bool = True, backend: str = "local",
                 address: str | None = None) -> dict:
    """Train (or resume) the run an arguments file describes; returns the final metrics.

    Args:
        arguments_file: JSON as in the module docstring.
        run_id: run name, the output folder ``out/run_id`` (default: resuming, the run the
            checkpoint belongs to, where it is: ``RUN/checkpoints/...``, or under ``out`` when
            ``out`` is given; else the task or env name).
        out: parent folder of runs (default :data:`DEFAULT_OUT`).
        workers: rollout subprocesses (default: all CPU cores).
        ckpt: checkpoint or run folder to resume from (exactly: weights, optimiser, normaliser, RNG).
        init: checkpoint or run folder a new run starts from (its networks, normaliser and
            action noise; e.g. an emotion walk from the shipped walk).  Not with ``ckpt``.
        iterations: total iterations to stop at (default: ``train_args.iter_num``).
        seed: overrides ``train_args.seed``.
        backend: "local" (rollout workers as subprocesses) or "ray" (Ray actors, on a local
            Ray or the cluster at ``address``); the same results for the same seeds.
    """
    from spacetime import checkpoints
    from spacetime.backends import BACKENDS
    from spacetime.training import train

    if backend not in BACKENDS:
        raise InputError(f"--backend must be one of {', '.join(BACKENDS)}, not {backend!r}")
    if address is not None and backend != "ray":
        raise InputError("--address is the Ray cluster's: use it with --backend ray")
    args = read_arguments(arguments_file)
    if ckpt is not None and init is not None:
        raise InputError("give --ckpt (resume this run) or --init (start from another run's "
                         "policy), not both", arguments_file)
    config = ppo_config(args, seed)
    name = run_id or str(args.env_args.get("task", args.env_name))
    run_dir = Path(DEFAULT_OUT if out is None else out) / name
    resumed = None if ckpt is None else checkpoints.resolve(ckpt)
    if resumed is not None and run_id is None and resumed.parent.name == "checkpoints":
        # A resumed run goes on where it is, not in the task's default run (which may be a
        # shipped one: resuming models/policies/walk_sad must not write into .../walk).
        own = resumed.parent.parent
        run_dir = own if out is None else Path(out) / own.name
        name = run_dir.name
    if ckpt is None and (run_dir / "checkpoints" / "latest.json").exists():
        raise InputError(f"already has checkpoints; resume with --ckpt {run_dir} or choose "
                         "another --id", run_dir)
    check_environment(args)
    num_workers = workers if workers is not None else (os.cpu_count() or 1)
    num_envs = max(1, num_workers) * config.envs_per_worker
    run_dir.mkdir(parents=True, exist_ok=True)
    with atomic_write(run_dir / "arguments.json") as handle:
        json.dump(args.to_json(), handle, indent=2)
        handle.write("\n")
    spacetime = args.env_name == SPACETIME
    metadata = {"id": name, **args.to_json(), "workers": num_workers, "num_envs": num_envs,
                "backend": backend}
    if init is not None:         # where a warm-started run came from, in every checkpoint
        metadata["init"] = str(checkpoints.resolve(init))
    elif resumed is not None:    # the manifest only: the trainer verifies and loads it
        manifest = resumed / artifacts.MANIFEST_NAME
        saved = json.loads(manifest.read_text()).get("metadata", {})
        if "init" in saved:
            metadata["init"] = saved["init"]
    return train(config, env_factories(args, num_envs), run_dir, num_workers=num_workers,
                 resume_from=ckpt, init_from=init, num_iterations=iterations,
                 seconds_per_step=(1.0 / 30.0) if spacetime else None,
                 milestone_seconds=SURVIVAL_MILESTONES if spacetime else (),
                 eval_max_steps=100_000 if spacetime else 1000, progress=progress,
                 metadata=metadata, backend=backend, address=address)


def progress_summary(run_dir: str | os.PathLike) -> dict:
    """Where a run stands: iterations, samples, wall time, best evaluation, survival milestones.

    Read from ``log.csv`` (every iteration) and the latest checkpoint's manifest.
    """
    import csv

    from spacetime import checkpoints

    run_dir = Path(run_dir)
    log = run_dir / "log.csv"
    if not log.is_file():
        raise InputError("no log.csv: not a training run folder", run_dir)
    with open(log, newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise InputError("log.csv has no iterations yet", run_dir)
    last = rows[-1]
    evals = [(int(r["iteration"]), float(r["eval/seconds"])) for r in rows if r.get("eval/seconds")]
    milestones: dict = {}
    for seconds in SURVIVAL_MILESTONES:
        first = next((r for r in rows if r.get("eval/seconds") and float(r["eval/seconds"]) >= seconds), None)
        if first is not None:
            milestones[f"{seconds:g}"] = {"iteration": int(first["iteration"]),
                                          "samples": int(float(first["charts/total_samples"])),
                                          "wall_hours": round(float(first["charts/wall_seconds"]) / 3600, 3)}
    summary = {
        "iteration": int(last["iteration"]),
        "samples": int(float(last["charts/total_samples"])),
        "wall_hours": round(float(last["charts/wall_seconds"]) / 3600, 3),
        "train_episode_seconds": round(float(last.get("charts/episode_length") or 0) / 30.0, 3),
        "samples_per_second_last": round(float(last["perf/samples_per_second"]), 1),
        "best_eval_seconds": max((s for _, s in evals), default=None),
        "last_eval": evals[-1] if evals else None,
        "milestones": milestones,
    }
    try:
        summary["latest_checkpoint"] = str(checkpoints.resolve(run_dir))
    except InputError:
        summary["latest_checkpoint"] = None
    return summary

"""Throughput of motion learning: control steps per second of the sampler, and PPO update time.

    python benchmarks/ppo_throughput.py [--repeats 5] [--steps 600] [--json OUT.json]
                                        [--backend local|ray|both]

Reports medians over ``--repeats`` runs of:

1. one Spacetime Bounds environment in this process (walk, small random
   actions, auto-reset), at 240 Hz and 600 Hz simulation;
2. the PPO sampler (:func:`spacetime.ppo.collect_rollout`: subprocess
   workers + batched numpy policy of 512-256 units) for several worker /
   environment layouts, with the rollout workers as local subprocesses or Ray actors
   (``--backend``; ``both`` measures each layout on both, the Ray-vs-local ratio);
3. one PPO update of 4096 samples (4 epochs of minibatches of 256) for the
   512-256 and Spacetime Bounds' 1024-512 networks;

and what that means for Spacetime Bounds' budget (6000 iterations x 4096
samples = 24.6M samples for walk) on this machine.  The 1-minute load
average is printed before and after: other processes on the machine slow
every figure down.
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SPACETIME_BOUNDS_SAMPLES = 6000 * 4096


def env_steps_per_second(sim_hz: int, steps: int, seed: int) -> float:
    from spacetime.env import SpacetimeEnv

    env = SpacetimeEnv(sim_hz=sim_hz)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    started = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step((0.05 * rng.standard_normal(28)).astype(np.float32))
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - started)
    env.close()
    return rate


def sampler_steps_per_second(num_workers: int, envs_per_worker: int, samples: int,
                             repeats: int, backend: str = "local") -> list[float]:
    from spacetime.env import make_env
    from eemc.blas import single_threaded_blas
    from spacetime.ppo import (PPOConfig, PPOLearner, RolloutState, RolloutStorage,
                               collect_rollout)
    from spacetime.backends import make_vector_env

    num_envs = max(1, num_workers) * envs_per_worker
    config = PPOConfig(hidden_sizes=(512, 256), value_range=(0.0, 20.0), normalizer_skip=(0,))
    factories = [functools.partial(make_env, {}, True) for _ in range(num_envs)]
    rates = []
    with make_vector_env(factories, num_workers, backend) as vec:
        learner = PPOLearner(config, 197, 28, vec.action_space.low, vec.action_space.high)
        state = RolloutState(vec.reset(seeds=list(range(num_envs))))
        rng = np.random.default_rng(0)
        steps = max(1, samples // num_envs)
        for _ in range(repeats + 1):
            storage = RolloutStorage(steps, num_envs, 197, 28)
            started = time.perf_counter()
            with single_threaded_blas():
                collect_rollout(vec, learner, storage, state, rng)
            rates.append(steps * num_envs / (time.perf_counter() - started))
    return rates[1:]  # the first run warms up (imports, first episodes)


def update_seconds(hidden: tuple[int, ...], repeats: int) -> list[float]:
    from spacetime.ppo import PPOConfig, PPOLearner

    config = PPOConfig(hidden_sizes=hidden, num_epochs=4, minibatch_size=256,
                       value_range=(0.0, 20.0))
    learner = PPOLearner(config, 197, 28, -np.pi * np.ones(28), np.pi * np.ones(28))
    rng = np.random.default_rng(0)
    n = 4096
    batch = (rng.standard_normal((n, 197)).astype(np.float32),
             rng.standard_normal((n, 28)).astype(np.float32), np.zeros(n, np.float32),
             rng.standard_normal(n).astype(np.float32), 20 * rng.random(n).astype(np.float32))
    times = []
    for _ in range(repeats + 1):
        started = time.perf_counter()
        learner.update(*batch, rng)
        times.append(time.perf_counter() - started)
    return times[1:]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=600, help="control steps per environment-only run")
    parser.add_argument("--samples", type=int, default=2048, help="samples per sampler run")
    parser.add_argument("--layouts", default="1x1,2x1,2x2,2x4",
                        help="WORKERSxENVS_PER_WORKER sampler layouts (0xE: in-process)")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    parser.add_argument("--backend", choices=("local", "ray", "both"), default="local",
                        help="where the sampler's rollout workers run (default local)")
    args = parser.parse_args(argv)
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    import tensorflow as tf

    tf.config.threading.set_intra_op_parallelism_threads(os.cpu_count() or 1)
    results: dict = {"cpu_count": os.cpu_count(), "load_before": os.getloadavg()[0]}

    print(f"{os.cpu_count()} CPU cores, 1-min load average {results['load_before']:.2f}")
    print("\n1. one environment, this process (control steps/s, median)")
    for hz in (240, 600):
        rates = [env_steps_per_second(hz, args.steps, seed) for seed in range(args.repeats)]
        results[f"env_{hz}hz"] = statistics.median(rates)
        print(f"   {hz} Hz ({hz // 30} sub-steps): {statistics.median(rates):7.0f}   "
              f"(min {min(rates):.0f}, max {max(rates):.0f})")

    print("\n2. PPO sampler: workers x envs per worker (control steps/s, median)")
    best = 0.0
    backends = ("local", "ray") if args.backend == "both" else (args.backend,)
    for layout in args.layouts.split(","):
        workers, per_worker = (int(v) for v in layout.split("x"))
        for backend in backends:
            if backend == "ray" and workers == 0:
                continue                     # in-process has no workers to place
            rates = sampler_steps_per_second(workers, per_worker, args.samples, args.repeats,
                                             backend)
            median = statistics.median(rates)
            best = max(best, median)
            key = f"sampler_{layout}" + ("" if backend == "local" else f"_{backend}")
            results[key] = median
            print(f"   {layout:>5} {backend:5s}: {median:7.0f}   (min {min(rates):.0f}, "
                  f"max {max(rates):.0f})")
        if len(backends) == 2 and f"sampler_{layout}_ray" in results:
            ratio = results[f"sampler_{layout}_ray"] / results[f"sampler_{layout}"]
            results[f"ray_over_local_{layout}"] = ratio
            print(f"   {layout:>5} ray / local: {ratio:.2f}")

    print("\n3. PPO update of 4096 samples, 4 epochs x 16 minibatches (seconds, median)")
    for hidden in ((512, 256), (1024, 512)):
        times = update_seconds(hidden, max(2, args.repeats // 2))
        results[f"update_{hidden[0]}_{hidden[1]}"] = statistics.median(times)
        print(f"   {hidden}: {statistics.median(times):6.2f}")

    update = results["update_512_256"]
    per_iteration = 4096 / best + update
    hours = SPACETIME_BOUNDS_SAMPLES / 4096 * per_iteration / 3600
    results.update(best_sampler=best, seconds_per_iteration=per_iteration,
                   hours_for_spacetime_bounds_budget=hours, load_after=os.getloadavg()[0])
    print(f"\nbest sampler {best:.0f} steps/s + update {update:.2f} s -> {per_iteration:.1f} s per "
          f"4096-sample iteration; Spacetime Bounds' 24.6M samples would take {hours:.1f} h")
    print(f"1-min load average after: {results['load_after']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

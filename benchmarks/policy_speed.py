"""Simulation speed (real-time factor) of the DeepMimic walk policy: our scene vs pybullet's port.

    python benchmarks/policy_speed.py [--seconds 10] [--repeats 5] [--start-time 0.331] [--json]

Each repeat runs, one after the other on the same machine, the same numpy
actor from the same RSI start time for ``--seconds`` simulated seconds in

- ``ours``: :class:`eemc.sim.policy_character.PolicyCharacter` with the run
  file's settings (``data/policies/deepmimic_walk.json``: no self-collision);
- ``ours_self_collision``: the same with self-collision on, as in the port;
- ``port``: pybullet's ``PyBulletDeepMimicEnv`` driven the way its
  ``testrl.py`` drives it (a decision when ``need_new_action`` says so, one
  240 Hz ``update`` per loop, ``is_episode_end`` after each), without the
  reward, which only training needs.

The real-time factor is simulated seconds / wall seconds of the loop (set-up
excluded); the table gives the median, min and max over the repeats.  The
machine's load average is printed with it: on shared cores, compare only
figures from the same run.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from eemc.sim import physics_character as pc  # noqa: E402
from eemc.sim import policy_character as pchar  # noqa: E402
from eemc.sim import policy_run, scene  # noqa: E402
from eemc.blas import single_threaded_blas  # noqa: E402

RUN_FILE = ROOT / "data" / "policies" / "deepmimic_walk.json"


@contextlib.contextmanager
def our_character(policy, reference, self_collision: bool):
    """Our :class:`~eemc.sim.policy_character.PolicyCharacter` in a fresh DIRECT scene
    (the ground only), disconnected after the block."""
    pb = scene.import_pybullet()
    client = scene.connect()
    try:
        ground = scene.load_ground(client)
        yield pchar.PolicyCharacter(client, ground, policy, reference,
                                    self_collision=self_collision)
    finally:
        pb.disconnect(client)


def run_ours(policy, reference, start_time: float, seconds: float, self_collision: bool) -> dict:
    with our_character(policy, reference, self_collision) as character:
        character.reset(start_time)
        steps = int(round(seconds * pc.CONTROL_HZ))
        start = time.perf_counter()
        for _ in range(steps):
            if not character.control_step():
                break
        wall = time.perf_counter() - start
        return {"simulated": character.elapsed, "wall": wall, "fell": character.fell}


def run_port(actor, start_time: float, seconds: float) -> dict:
    from deepmimic_port import PortEpisode

    port = PortEpisode()
    try:
        port.reset(start_time)
        start = time.perf_counter()
        steps = port.run_like_testrl(actor.act, int(round(seconds * pc.SIM_HZ)))
        wall = time.perf_counter() - start
        return {"simulated": steps / pc.SIM_HZ, "wall": wall, "fell": port.fell()}
    finally:
        port.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--start-time", type=float, default=0.331,
                        help="RSI start time, s (0.331 = seed 2; no fall in any variant)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)

    run = policy_run.load_run_file(RUN_FILE)
    policy, reference = policy_run.load_policy(run)
    variants = {
        "ours": lambda: run_ours(policy, reference, args.start_time, args.seconds, False),
        "ours_self_collision": lambda: run_ours(policy, reference, args.start_time,
                                                args.seconds, True),
        "port": lambda: run_port(policy.actor, args.start_time, args.seconds),
    }
    results: dict[str, list[dict]] = {name: [] for name in variants}
    load_before = os.getloadavg()
    with single_threaded_blas():  # both sides evaluate the same numpy actor
        for _ in range(args.repeats):
            for name, variant in variants.items():  # interleaved: load changes hit all alike
                results[name].append(variant())
    load_after = os.getloadavg()

    report = {"seconds": args.seconds, "repeats": args.repeats, "start_time": args.start_time,
              "cpu_count": os.cpu_count(), "load_average_1min": [load_before[0], load_after[0]],
              "variants": {}}
    for name, runs in results.items():
        factors = np.array([r["simulated"] / r["wall"] for r in runs])
        report["variants"][name] = {
            "real_time_factor_median": float(np.median(factors)),
            "real_time_factor_min": float(factors.min()),
            "real_time_factor_max": float(factors.max()),
            "fell": any(r["fell"] for r in runs),
        }
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"{args.repeats} repeats x {args.seconds:g} s from t0 = {args.start_time} s; "
          f"{os.cpu_count()} CPUs, load average {load_before[0]:.1f} -> {load_after[0]:.1f}")
    print(f"{'variant':<22}{'RTF median':>12}{'min':>8}{'max':>8}  fell")
    for name, row in report["variants"].items():
        print(f"{name:<22}{row['real_time_factor_median']:>12.1f}{row['real_time_factor_min']:>8.1f}"
              f"{row['real_time_factor_max']:>8.1f}  {row['fell']}")
    ratio = (report["variants"]["ours"]["real_time_factor_median"]
             / report["variants"]["port"]["real_time_factor_median"])
    print(f"ours / port: {ratio:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

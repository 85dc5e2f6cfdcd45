"""How often the DeepMimic walk policy falls, by start phase: ours with and without self-collision,
and pybullet's port.

    python benchmarks/policy_survival.py [--phases 20] [--seconds 20] [--json]

Start times are spread evenly over the walk cycle, (i + 0.5) / phases of it.
For each, an episode of ``--seconds`` runs in

- ``ours``: our scene with the run file's settings (no self-collision),
- ``ours_self_collision``: our scene with self-collision on, as in the port,
- ``port``: pybullet's port driven like its ``testrl.py`` (self-collision on;
  a decision when ``need_new_action`` says so: 8 or 9 substeps, see docs/policies.md),
- ``port_no_self_collision``: the same with the character's link pairs filtered
  out of collision detection (``setCollisionFilterPair``).

and the survived seconds are printed (a fall is a contact of a link other
than the feet with the ground).  This documents the self-collision choice of
:mod:`eemc.sim.physics_character`; it is not a test.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from eemc.sim import physics_character as pc  # noqa: E402
from eemc.sim import policy_run  # noqa: E402
from eemc.blas import single_threaded_blas  # noqa: E402
from policy_speed import RUN_FILE, our_character  # noqa: E402


def survival_ours(policy, reference, start_times, seconds: float, self_collision: bool):
    with our_character(policy, reference, self_collision) as character:
        survived = []
        for start_time in start_times:
            character.reset(start_time)
            for _ in range(int(round(seconds * pc.CONTROL_HZ))):
                if not character.control_step():
                    break
            survived.append(character.elapsed)
        return survived


def survival_port(actor, start_times, seconds: float, self_collision: bool = True):
    from deepmimic_port import PortEpisode

    survived = []
    for start_time in start_times:
        port = PortEpisode()  # a fresh world per episode, as after the port's reset
        try:
            if not self_collision:
                port.disable_self_collision()
            port.reset(start_time)
            survived.append(port.run_like_testrl(actor.act, int(round(seconds * pc.SIM_HZ)))
                            / pc.SIM_HZ)
        finally:
            port.close()
    return survived


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    policy, reference = policy_run.load_policy(policy_run.load_run_file(RUN_FILE))
    start_times = (np.arange(args.phases) + 0.5) / args.phases * reference.duration
    with single_threaded_blas():
        survived = {
            "ours": survival_ours(policy, reference, start_times, args.seconds, False),
            "ours_self_collision": survival_ours(policy, reference, start_times, args.seconds,
                                                 True),
            "port": survival_port(policy.actor, start_times, args.seconds),
            "port_no_self_collision": survival_port(policy.actor, start_times, args.seconds,
                                                    self_collision=False),
        }
    report = {"seconds": args.seconds, "start_times": start_times.tolist(), "survived": survived,
              "fraction_without_fall": {name: float(np.mean(np.array(s) >= args.seconds - 1e-9))
                                        for name, s in survived.items()}}
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"{args.phases} start phases, {args.seconds:g} s episodes; survived seconds:")
    print("start_time " + " ".join(f"{t:5.2f}" for t in start_times))
    for name, values in survived.items():
        print(f"{name:<20} {report['fraction_without_fall'][name]:4.0%} without a fall")
        print("           " + " ".join(f"{v:5.1f}" for v in values))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

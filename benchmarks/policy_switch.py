"""Switching a physics character between its run's policy and an emotion policy, mid-walk.

    python benchmarks/policy_switch.py [RUN.json] [--emotion Tired] [--seeds 8]
                                       [--phase 0.5] [--seconds 5] [--fade 0.3]
                                       [--back-carries-state]

For each seed the run's own policy walks from the seed's start for 1.5 s, then until its
reference reaches ``--phase``; the character switches to the emotion policy listed in the
run file's ``emotion_policies`` (carrying its simulated state over,
:meth:`spacetime.character.SpacetimeCharacter.switch_policy` or, for a DeepMimic run file,
:meth:`eemc.sim.policy_character.PolicyCharacter.switch_policy`; or where that run file says
``"takes_over_state": false``, starting from its reference state there) and walks ``--seconds``; then,
at the same phase, back to the run's own policy, which takes over the simulated state
(fading as the first switch) where the run file allows it (``takes_over_state``, default
true; false for ``walk.json``) or ``--back-carries-state`` asks, and otherwise starts from
its reference state moved to where the character stands, and walks ``--seconds`` more.
Printed: the seconds survived after each switch (``--seconds`` = no fall) and how far the root jumped going back.  This is what the
application does when a preset with an emotion policy is confirmed in physics mode and then
left (``docs/app.md``).  A report, not a test.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eemc.emotions import preset_emotion  # noqa: E402
from eemc.sim import policy_run, scene  # noqa: E402
from eemc.sim.physics_character import CONTROL_TIME_STEP  # noqa: E402

DEFAULT_RUN = ROOT / "data" / "policies" / "walk.json"


def walk_to_phase(character, phase: float, limit_steps: int = 150) -> bool:
    """Step until the reference's phase is within half a control step of ``phase``; False on
    a fall."""
    tolerance = 0.5 * CONTROL_TIME_STEP / character.reference.duration
    for _ in range(limit_steps):
        if abs((character.phase - phase + 0.5) % 1.0 - 0.5) <= tolerance:
            return True
        if not character.control_step():
            return False
    return True


def survive(character, seconds: float) -> float:
    """Seconds walked, up to ``seconds``, before a fall."""
    steps = int(round(seconds / CONTROL_TIME_STEP))
    for step in range(steps):
        if not character.control_step():
            return step * CONTROL_TIME_STEP
    return seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", nargs="?", type=Path, default=DEFAULT_RUN)
    parser.add_argument("--emotion", default="Tired")
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--phase", type=float, default=0.5)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--fade", type=float, default=0.3,
                        help="PD-target cross-fade of a switch that carries the state, seconds")
    parser.add_argument("--back-carries-state", action="store_true")
    args = parser.parse_args()

    run = policy_run.load_run_file(args.run)
    emotion = preset_emotion(args.emotion)[0]
    path = run.emotion_policy(emotion)
    if path is None:
        print(f"{args.run}: lists no emotion policy for {emotion}", file=sys.stderr)
        return 2
    own, reference = policy_run.load_policy(run)
    other_run = policy_run.load_run_file(path)
    other, _ = policy_run.load_policy(other_run)
    carry = other_run.takes_over_state      # as the application switches
    back_carries = args.back_carries_state or run.takes_over_state
    print(f"{args.run.name} -> {emotion} ({path.name}, "
          f"{'carrying the state' if carry else 'from its reference state'}) and back at phase "
          f"{args.phase}, fade {args.fade} s, {args.seconds} s after each switch")
    to, back, jumps = [], [], []
    for seed in range(args.seeds):
        client = scene.connect()
        character = policy_run.make_character(run, own, reference, client, scene.load_ground(client),
                                              show=False)
        try:
            character.reset(np.random.default_rng(seed).uniform(0.0, reference.duration))
            if not (survive(character, 1.5) == 1.5 and walk_to_phase(character, args.phase)):
                print(f"seed {seed}: the run's own policy fell before the switch")
                continue
            character.switch_policy(other, args.fade if carry else 0.0, carry_state=carry)
            to.append(survive(character, args.seconds))
            line = f"seed {seed}: {emotion} policy {to[-1]:.2f} s"
            if to[-1] == args.seconds and walk_to_phase(character, args.phase):
                before = character.pose_state().root_position
                # a start from the reference state has nothing to fade from
                character.switch_policy(own, args.fade if back_carries else 0.0,
                                        carry_state=back_carries)
                jumps.append(float(np.linalg.norm(character.pose_state().root_position - before)))
                back.append(survive(character, args.seconds))
                line += f", back {back[-1]:.2f} s (root moved {100 * jumps[-1]:.1f} cm)"
            print(line)
        finally:
            character.close()
            scene.import_pybullet().disconnect(client)
    full = lambda values: sum(v == args.seconds for v in values)
    print(f"to {emotion}: {full(to)} of {len(to)} walked {args.seconds} s; back: {full(back)} of "
          f"{len(back)}" + (f", root moved at most {100 * max(jumps):.1f} cm" if jumps else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""How far the style method's edits put a limb into the body, with and without the limb guard.

    python scripts/limb_contacts.py [--emotions Sad Angry ...] [--motions FILE ...]

For each baseline (by default the neutral Bandai walk and run and the DeepMimic walk) and each
emotion of the thesis's user test, the style edit at intensity 1 is made twice: as shipped
(``StyleConfig.keep_limbs_clear``) and with the layer's offsets as they are.  Printed per edit:
the deepest new overlap of the character's collision shapes against the baseline at the same
phase (:func:`eemc.body_contact.new_penetration`), its two links, the elbows' range, the
fastest a hand moves relative to the pelvis (m/s, at 30 frames a second: a limb that jumps out
of the body's way in one frame shows here), and the classifier's reading of both edits.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def peak_hand_speed(motion) -> float:
    """m/s: the fastest either wrist moves relative to the root, ``motion`` resampled at 30 fps
    (a looping clip wraps once)."""
    from eemc import humanoid as hum

    times = np.arange(0.0, motion.duration + (1.0 / 30.0 if motion.loop else 1e-9), 1.0 / 30.0)
    sampled = motion.sample(times)
    positions, _ = hum.forward_kinematics(sampled.root_positions, sampled.root_rotations,
                                          sampled.joint_quaternions, sampled.hinge_angles)
    hands = positions[:, [hum.LINK_INDEX["right_wrist"], hum.LINK_INDEX["left_wrist"]]]
    relative = hands - positions[:, :1]
    return float(np.linalg.norm(np.diff(relative, axis=0), axis=-1).max() * 30.0)


def main(argv: list[str] | None = None) -> int:
    from eemc import emotions

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--emotions", nargs="+", default=list(emotions.USER_TEST_EMOTIONS))
    parser.add_argument("--motions", nargs="+", type=Path, default=None,
                        help="baselines (default: the Bandai walk and run, the DeepMimic walk)")
    args = parser.parse_args(argv)


    from eemc import humanoid as hum
    from eemc.classifier import load_pad_regressor
    from eemc.motion import load_motion
    from eemc.synthesis.config import SynthesisConfig
    from eemc.synthesis.evaluation import evaluate_edit
    from eemc.synthesis.synthesizer import Synthesizer
    from spacetime.env import motion_file_for

    motions = args.motions or [REPO / "data/motions/bandai_walk_neutral.json",
                               REPO / "data/motions/bandai_run_neutral.json",
                               motion_file_for("walk")]
    names = [emotions.preset_emotion(e)[0] for e in args.emotions]
    regressor = load_pad_regressor()
    shipped = SynthesisConfig()
    free = dataclasses.replace(shipped, style=dataclasses.replace(shipped.style,
                                                                  keep_limbs_clear=False))
    elbows = [hum.HINGE_INDEX["right_elbow"], hum.HINGE_INDEX["left_elbow"]]
    print("baseline | emotion | guard | deepest new overlap | elbows (rad) | peak hand speed | read as")
    worst = {True: 0.0, False: 0.0}
    with Synthesizer(shipped) as guarded, Synthesizer(free) as unguarded:
        for path in motions:
            baseline = load_motion(path)
            for emotion in names:
                for guard, synthesizer in ((True, guarded), (False, unguarded)):
                    target = emotions.PRESETS[emotion]
                    edited = synthesizer.synthesize(baseline, target, "style", 1.0).motion
                    report = evaluate_edit(baseline, edited, target, regressor)
                    worst[guard] = max(worst[guard], report.body_penetration)
                    bend = edited.hinge_angles[:, elbows]
                    print(f"{path.name} | {emotion} | {'on' if guard else 'off'} | "
                          f"{100 * report.body_penetration:.1f} cm "
                          f"{report.body_penetration_pair or ''} | "
                          f"{bend.min():.2f} to {bend.max():.2f} | "
                          f"{peak_hand_speed(edited):.1f} m/s | {report.nearest}")
    print(f"deepest over all: guard on {100 * worst[True]:.1f} cm, off {100 * worst[False]:.1f} cm")
    return 0


if __name__ == "__main__":
    sys.exit(main())

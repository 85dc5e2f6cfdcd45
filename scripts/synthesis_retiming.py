"""A trial, not part of the synthesizer: re-time each edit to the walking speed its target asks.

    python scripts/synthesis_retiming.py [--method ae|direct] [--limits 0.5 1.5]

The rules keep the baseline's root path and duration (the synthesis issue asks for
it), so an edit keeps the baseline's pace whatever the target asks.  This script
measures what a change of tempo would add: for the neutral walk and run of the
synthesis report and the six user-test emotions it edits the clip as the
synthesizer does, then plays the edited clip faster or slower by the ratio of the
generated target's walking-speed features to the baseline's (``speed_ratios``,
clipped to ``--limits``) and asks the shipped classifier for both versions.  The
re-timed clip keeps the root path but not the duration.  Used by
docs/synthesis.md ("What the classifier says").
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc import emotions  # noqa: E402
from eemc.classifier import classify_motion, load_pad_regressor  # noqa: E402
from eemc.motion import load_motion  # noqa: E402
from eemc.results.synthesis_report import DEFAULT_BASELINES, speed_ratios  # noqa: E402
from eemc.synthesis.synthesizer import Synthesizer  # noqa: E402


def reading(regressor, motion) -> tuple[np.ndarray, str]:
    """The classifier's final PAD (3,) of a motion and its nearest preset."""
    final = classify_motion(regressor, motion).final
    return np.asarray(final.pad, dtype=float), final.emotion


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=("ae", "direct"), default="ae")
    parser.add_argument("--limits", type=float, nargs=2, default=(0.5, 1.5), metavar=("LOW", "HIGH"),
                        help="bounds of the tempo factor (default 0.5 1.5)")
    args = parser.parse_args(argv)
    regressor = load_pad_regressor()
    hits = {"kept": 0, "re-timed": 0}
    print(f"method {args.method}; tempo = speed asked / baseline's, clipped to {list(args.limits)}")
    print("clip  emotion    tempo  kept pace: PAD, nearest           re-timed: PAD, nearest")
    with Synthesizer() as synthesizer:
        for clip, path in DEFAULT_BASELINES.items():
            baseline = load_motion(path)
            for emotion in emotions.USER_TEST_EMOTIONS:
                result = synthesizer.synthesize(baseline, emotions.PRESETS[emotion], args.method)
                tempo = float(np.clip(speed_ratios(result)[0], *args.limits))
                retimed = result.motion.replace(
                    frame_durations=result.motion.frame_durations / tempo).resample(baseline.fps)
                kept_pad, kept_name = reading(regressor, result.motion)
                new_pad, new_name = reading(regressor, retimed)
                hits["kept"] += kept_name == emotion
                hits["re-timed"] += new_name == emotion
                print(f"{clip:5s} {emotion:10s} {tempo:5.2f}  {np.array2string(kept_pad, precision=2)} "
                      f"{kept_name:10s}  {np.array2string(new_pad, precision=2)} {new_name}")
    total = len(DEFAULT_BASELINES) * len(emotions.USER_TEST_EMOTIONS)
    print(f"nearest-emotion hits: kept pace {hits['kept']} of {total}, re-timed {hits['re-timed']} of {total}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

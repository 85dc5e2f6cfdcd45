"""How far the classifier can follow an edit: the best each method's target allows, and the actors' own clips.

    python scripts/synthesis_ceiling.py [--method ae|direct ...]

An analysis, not part of the synthesizer.  Keeping the baseline's root path,
duration and planted footprints (the synthesis issue asks for all three) fixes
the features that measure pace and stride: the stride (f4) and the feet's and
the neck's speeds and accelerations (f18-f20, f23-f25).  This script asks what
the best such edit could reach: it takes the baseline's feature sets, moves every
*other* feature of every set by the generated target's difference from the
baseline's mean -- as if the edit reached the target exactly there -- and reads
the result with the shipped classifier (Algorithm 4.2 over the sets).  Three
cases per baseline and generator:

- "pace kept": the features above stay the baseline's (what any edit under the
  spec gets at best);
- "pace and hand speeds kept": the hands' speeds and accelerations (f16, f17,
  f21, f22) stay the baseline's too;
- "nothing kept": every feature is the target's (an edit free to change pace, as
  the rules now are: the ceiling of the ``ae`` and ``direct`` methods).

Then the ceiling of any edit that imitates the Bandai actors (the style method's
aim): the shipped classifier on the real clips of the same content and style
(dataset 1's sad, giant, tired, not-confident, angry and happy walks and runs;
their feature sets from ``data/lma_dataset_15.csv.gz``, the classifier's training
file), and whether the classifier had those clips in training (it was trained on
most of them, so this is an optimistic ceiling).

Used by docs/synthesis.md ("What the classifier says").
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from eemc import emotions  # noqa: E402
from eemc.emotions import closest_emotion  # noqa: E402
from eemc.classifier import load_pad_regressor  # noqa: E402
from eemc.generators import load_generator  # noqa: E402
from eemc.lma import extract_lma_features  # noqa: E402
from eemc.motion import load_motion  # noqa: E402
from eemc.results.synthesis_report import CEILING_CASES, DEFAULT_BASELINES, best_case_reading  # noqa: E402
from eemc.synthesis.lma_target import generator_lma_config  # noqa: E402

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=("ae", "direct"), nargs="+", default=["ae", "direct"])
    args = parser.parse_args(argv)
    regressor = load_pad_regressor()
    print("baseline, generator, case: nearest-emotion hits of the six user-test emotions, "
          "mean PAD error (Euclidean, as the synthesis report's), nearest presets")
    for method in args.method:
        generator = load_generator(method)
        targets = {emotion: np.asarray(emotions.PRESETS[emotion], dtype=float)
                   for emotion in emotions.USER_TEST_EMOTIONS}
        generated = {emotion: np.asarray(generator.generate(tuple(pad)), dtype=float).reshape(-1)
                     for emotion, pad in targets.items()}
        for clip, path in DEFAULT_BASELINES.items():
            motion = load_motion(path)
            baseline_sets = extract_lma_features(motion, generator_lma_config(generator, method))
            for case, kept in CEILING_CASES.items():
                hits, errors, names = 0, [], []
                for emotion, target in targets.items():
                    pad = best_case_reading(regressor, baseline_sets, generated[emotion], kept)
                    name = closest_emotion(pad).name
                    hits += name == emotion
                    errors.append(float(np.linalg.norm(pad - target)))
                    names.append(name)
                print(f"{clip:4s} {method:6s} {case:26s} hits {hits}/6  error {np.mean(errors):.2f}  "
                      f"{', '.join(names)}")
    actors_own_clips(regressor)
    return 0


ACTOR_STYLES = {"Sad": "sad", "Confident": "giant", "Tired": "tired", "Afraid": "not-confident",
                "Angry": "angry", "Happy": "happy"}
"""The dataset-1 style of each user-test emotion (the Bandai README's table)."""


def actors_own_clips(regressor) -> None:
    from eemc.classifier import final_pad_prediction
    from eemc.dataset import read_dataset
    from eemc.lma import FEATURE_NAMES

    table = read_dataset(REPO / "data" / "lma_dataset_15.csv.gz")
    test_clips = set(regressor.manifest.get("extra", {}).get("test_clips") or [])
    for content in ("walk", "run"):
        hits, errors, names, held = 0, [], [], 0
        for emotion, style in ACTOR_STYLES.items():
            rows = table[(table.dataset == 1) & (table.content == content) & (table["style"] == style)]
            pad = np.asarray(final_pad_prediction(regressor.predict(rows[list(FEATURE_NAMES)].to_numpy())))
            name = closest_emotion(pad).name
            target = np.asarray(emotions.PRESETS[emotion], dtype=float)
            hits += name == emotion
            errors.append(float(np.linalg.norm(pad - target)))
            names.append(name)
            held += bool(set(rows.clip_id) & test_clips)
        print(f"{content:4s} actors' own clips (dataset 1)     hits {hits}/6  error {np.mean(errors):.2f}  "
              f"{', '.join(names)}  ({held} of 6 held out of the classifier's training)")


if __name__ == "__main__":
    sys.exit(main())

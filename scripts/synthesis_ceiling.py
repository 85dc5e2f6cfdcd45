"""How far the classifier can follow an edit: the best each generator's target allows, what
the rules can reach of it, and the actors' own clips.

    python scripts/synthesis_ceiling.py [--method ae direct] [--generators DIR]
                                        [--classifier DIR] [--groups] [--over-edits N]

An analysis, not part of the synthesizer.  Pace, cadence and stride are free (the
synthesis round two), so every feature may move.  For the neutral walk and run, each
generator and each of the six user-test emotions, the classifier's feature sets of the
baseline are shifted and read (Algorithm 4.2 over the sets) in three ways:

- **perfect edit**: every feature the generator speaks moved by the generator's change
  from Neutral to the target, G(target) - G(Neutral) -- the edit the rules aim at
  (``eemc/synthesis/response.py``), met exactly;
- **the rules' reach**: the features moved as far as the rules can take them, by the
  response model at the fitted tempo, stride and coefficients (the fit's own prediction);
- **the edit**: the synthesized motion itself, read as the synthesis report reads it;
- **the fit over the edits** (with ``--over-edits N``, slow): the fit's own objective
  (:func:`eemc.synthesis.response.measured_objective`) minimised by bounded Powell over
  real edits of the baseline, at most N edits each, started at the fit's answer -- what a
  fit that saw the edit itself, instead of the linearised response, would land on.

The gap between the first two is what the six rules and the pace cannot do; between the
last two, what the linearised response gets wrong.  With ``--groups``, that first gap is
taken apart: for each group of features (:data:`FEATURE_GROUPS`, those the generator
speaks), the hits and error of the rules' reach with that group met as the perfect edit
meets it -- what a new rule moving those features would add at most.  Then the ceiling of any edit that
imitates the Bandai actors: the classifier on the dataset-1 clips of the same content and
style (their feature sets from the classifier's training file, which it was trained on:
an optimistic ceiling).

Used by docs/synthesis.md ("The ceiling").
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from eemc import emotions  # noqa: E402
from eemc.classifier import classify_motion, final_pad_prediction, lma_config_of, load_pad_regressor  # noqa: E402
from eemc.classifier import DEFAULT_MODEL_DIR  # noqa: E402
from eemc.emotions import closest_emotion  # noqa: E402
from eemc.generators import DEFAULT_MODEL_DIR as GENERATORS_DIR  # noqa: E402
from eemc.lma import extract_lma_features  # noqa: E402
from eemc.motion import load_motion  # noqa: E402
from eemc.results.synthesis_report import DEFAULT_BASELINES, shifted_reading  # noqa: E402
from eemc.synthesis.lma_target import (ModelGenerator, fit_pace_and_coefficients,  # noqa: E402
                                       generator_units, target_features)
from eemc.synthesis.synthesizer import Synthesizer  # noqa: E402

CASES = ("perfect edit", "the rules' reach", "the edit")
OVER_EDITS = "the fit over the edits"

FEATURE_GROUPS: dict[str, tuple[str, ...]] = {
    "pelvis bounce": ("bounce",),
    "chest-pelvis distance": ("average_chest_pelvis_distance",),
    "shoulder width": ("shoulder_width",),
    "trunk sway": ("trunk_sway",),
    "head": ("head_forward", "head_rise", "neck_height", "average_neck_chest_distance"),
    "trunk lean": ("trunk_lean",),
    "hands forward": ("l_hand_forward", "r_hand_forward"),
    "hands out": ("l_hand_out", "r_hand_out"),
    "hand height": ("l_hand_height", "r_hand_height"),
    "arm swing": ("l_hand_swing", "r_hand_swing"),
    "elbows out": ("l_elbow_out", "r_elbow_out"),
    "knee and foot lift": ("l_knee_lift", "r_knee_lift", "foot_lift"),
    "bounce, chest-pelvis": ("bounce", "average_chest_pelvis_distance"),
}
"""Features a rule could move together (names of the ``gait`` set, :mod:`eemc.gait_features`,
and the thesis's 25); a group the generator does not speak is left out."""

ACTOR_STYLES = {"Sad": "sad", "Confident": "giant", "Tired": "tired", "Afraid": "not-confident",
                "Angry": "angry", "Happy": "happy"}
"""The dataset-1 style of each user-test emotion (the Bandai README's table)."""


def _line(label: str, readings: dict[str, np.ndarray]) -> str:
    names = {emotion: closest_emotion(pad).name for emotion, pad in readings.items()}
    hits = sum(name == emotion for emotion, name in names.items())
    error = np.mean([math.dist(pad, emotions.PRESETS[emotion]) for emotion, pad in readings.items()])
    return f"{label:40s} hits {hits}/6  error {error:.2f}  {', '.join(names.values())}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=("ae", "direct"), nargs="+", default=["ae", "direct"])
    parser.add_argument("--generators", type=Path, default=Path(GENERATORS_DIR))
    parser.add_argument("--classifier", type=Path, default=Path(DEFAULT_MODEL_DIR))
    parser.add_argument("--over-edits", type=int, default=0, metavar="N",
                        help="also the fit's objective minimised over real edits, at most N each (slow)")
    parser.add_argument("--groups", action="store_true",
                        help="also the rules' reach with each group of features met (FEATURE_GROUPS)")
    args = parser.parse_args(argv)
    regressor = load_pad_regressor(args.classifier)
    names = list(regressor.feature_names)
    print("baseline, generator, case: nearest-emotion hits of the six user-test emotions, "
          "mean PAD error (Euclidean, as the synthesis report's), nearest presets")
    generator = ModelGenerator(args.generators)
    with Synthesizer(generator=generator) as synthesizer:
        for method in args.method:
            spoken = generator._model(method).feature_names
            missing = [name for name in spoken if name not in names]
            if missing:
                raise SystemExit(f"the classifier does not read the generator's {missing[0]}")
            columns = [names.index(name) for name in spoken]
            units = generator_units(generator, method)
            groups = {label: [spoken.index(name) for name in members]
                      for label, members in FEATURE_GROUPS.items()
                      if all(name in spoken for name in members)} if args.groups else {}
            grouped: dict[str, list[tuple[str, np.ndarray]]] = {label: [] for label in groups}
            for clip, path in DEFAULT_BASELINES.items():
                motion = load_motion(path)
                sets = extract_lma_features(motion, lma_config_of(regressor))
                baseline = synthesizer.baseline(motion, method)
                cases = CASES + ((OVER_EDITS,) if args.over_edits > 0 else ())
                readings: dict[str, dict[str, np.ndarray]] = {case: {} for case in cases}
                for emotion in emotions.USER_TEST_EMOTIONS:
                    pad = emotions.PRESETS[emotion]
                    wanted, reference = target_features(generator, pad, method, None, len(spoken))
                    readings["perfect edit"][emotion] = shifted_reading(
                        regressor, sets, wanted - reference, columns)
                    pace, coefficients = fit_pace_and_coefficients(
                        wanted, baseline, synthesizer.config, reference, units)
                    response = baseline.response
                    theta = coefficients.as_array()
                    if response.with_pace:
                        theta = np.concatenate([[math.log(pace.tempo), math.log(pace.stride)], theta])
                    reached = response.predict(theta) - response.base
                    readings["the rules' reach"][emotion] = shifted_reading(
                        regressor, sets, reached, columns)
                    for label, members in groups.items():
                        met = reached.copy()
                        met[members] = (wanted - reference)[members]
                        grouped[label].append((emotion, shifted_reading(regressor, sets, met, columns)))
                    edited = synthesizer.synthesize(motion, pad, method).motion
                    readings["the edit"][emotion] = np.asarray(
                        classify_motion(regressor, edited).final.pad, dtype=float)
                    if args.over_edits > 0:
                        best = fit_over_edits(synthesizer, baseline, wanted - reference, theta, units,
                                              args.over_edits)
                        readings[OVER_EDITS][emotion] = np.asarray(
                            classify_motion(regressor, best).final.pad, dtype=float)
                for case in cases:
                    print(_line(f"{clip:4s} {method:6s} {case}", readings[case]))
            for label, rows in grouped.items():
                hits = sum(closest_emotion(pad).name == emotion for emotion, pad in rows)
                error = np.mean([math.dist(pad, emotions.PRESETS[emotion]) for emotion, pad in rows])
                print(f"walk+run {method:6s} the rules' reach + {label:24s} hits {hits}/{len(rows)}  "
                      f"error {error:.2f}")
    actors_own_clips(regressor)
    return 0


def fit_over_edits(synthesizer, baseline, change: np.ndarray, theta: np.ndarray,
                   units: tuple[np.ndarray, np.ndarray], evaluations: int):
    """The baseline edited with the parameters (P,; pace first) that minimise the fit's
    objective measured on real edits (bounded Powell, at most ``evaluations`` edits, from
    ``theta``); ``change`` (F,) is the generator's G(target) - G(reference)."""
    from scipy.optimize import minimize

    from eemc.synthesis.batch_edit import edit_baseline, keyframe_indices, mean_features
    from eemc.synthesis.lma_target import parameter_bounds
    from eemc.synthesis.pace import split_parameters
    from eemc.synthesis.response import measured_objective, reachable_bounds

    config, response = synthesizer.config, baseline.response
    keys = keyframe_indices(baseline.motion.num_frames, config.keyframe_step)
    target = response.base + change
    centre, scale = units
    bounds = list(zip(*reachable_bounds(*parameter_bounds(config, response.with_pace), response,
                                        config.response)))       # as the fit's

    def edit(parameters: np.ndarray):
        pace, coefficients = split_parameters(parameters, config.rules.rule_set.Coefficients,
                                              response.with_pace)
        return edit_baseline(baseline, coefficients, pace, keys, 1.0, synthesizer.solver, config)

    def objective(parameters: np.ndarray) -> float:
        features = mean_features(edit(parameters), baseline.lma_config)
        return measured_objective(features, parameters, target, scale, response.with_pace,
                                  config.response, centre)

    start = objective(theta)
    result = minimize(objective, x0=theta, method="Powell", bounds=bounds,
                      options={"maxfev": evaluations, "xtol": 1e-3, "ftol": 1e-4})
    return edit(result.x if result.fun < start else theta)


def actors_own_clips(regressor) -> None:
    """The classifier on the dataset-1 clips of each emotion's style, per content."""
    from eemc.dataset import read_dataset

    data = regressor.manifest.get("data", {}).get("file")
    table = read_dataset(REPO / "data" / data)
    names = list(regressor.feature_names)
    for content in ("walk", "run"):
        readings = {}
        for emotion, style in ACTOR_STYLES.items():
            rows = table[(table.dataset == 1) & (table.content == content) & (table["style"] == style)]
            readings[emotion] = np.asarray(final_pad_prediction(regressor.predict(
                rows[names].to_numpy())), dtype=float)
        print(_line(f"{content:4s} actors' own clips (dataset 1)", readings))


if __name__ == "__main__":
    sys.exit(main())

"""Closed-loop calibration of the style layers against the classifier (part of ``train style``).

A labelled emotion's layer is the mean change of the actors who performed it
(:mod:`eemc.synthesis.style_training`).  Added to another actor's walk, it often
reads weaker than the actors' own clips, or as the neighbouring preset (Tired as
Exhausted, Confident as Proud; ``docs/style.md``): one actor's angry arms are not
another's.  The thesis fits its rules open loop (Eq. 4.1 compares the target's
features with the baseline's); the synthesis round-two issue allows the fit to read
the edited motion instead, and this module does that, once, at training time:

- per labelled emotion and content, eight **gains** scale the emotion's layer: for
  the trunk (root tilt, chest, neck, with the root height), the arms (shoulders,
  elbows) and the legs (hips, knees, ankles) one for the posture (the offsets' mean
  over the cycle) and one for the swing (their change over the cycle), then the log
  tempo and the log stride (:data:`SPLIT_GAIN_NAMES`; or five, one per limb,
  :data:`GAIN_NAMES`);
- the **cost** of a set of gains is read from edits of a few neutral clips by
  several actors (:func:`calibration_clips`): each clip edited with the scaled layer
  exactly as ``synthesize --method style`` would (:func:`~eemc.synthesis.style_edit.apply_style`),
  the classifier's final reading (thesis Alg. 4.2) compared with the emotion's PAD:
  squared distance, plus, for a preset, how far the reading is from being nearer
  the target than every other preset by ``margin`` (squared), plus ``slide_weight``
  times the squared planted-foot slide beyond ``slide_limit`` (the round-two issue's
  "planted feet stay planted": a stronger leg swing must not buy its reading with
  skating), plus ``penalty`` times the squared log gains (stay near what the actors did);
- the classifier is boosted trees, so the cost is piecewise constant in the gains:
  a scrambled Sobol set of ``starts`` points in the gain box, then SciPy's Powell from
  the best, and the best point seen is kept.  Deterministic given ``seed``.

The gains are multiplied into the labelled layers before the PAD regression is
fitted, so nothing changes at edit time; the manifest records every emotion's gains
and its cost before and after, and which clips and classifier were used.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from eemc import emotions
from eemc import humanoid as hum
from eemc.pad_regressor import PadModel
from eemc.parallel import process_map
from eemc.synthesis.style import ROTATION_CHANNELS, StyleLayer

GAIN_NAMES: tuple[str, ...] = ("trunk", "arms", "legs", "tempo", "stride")
"""What each of the five gains scales (module docs)."""
SPLIT_GAIN_NAMES: tuple[str, ...] = ("trunk posture", "arms posture", "legs posture",
                                     "trunk swing", "arms swing", "legs swing", "tempo", "stride")
"""With ``CalibrationConfig.split_swing``: a limb's mean offset over the cycle (its posture,
the Fourier series' constant term) and its change over the cycle (the swing, the other
terms) get a gain each."""
_LIMBS = {"trunk": ("root_tilt", "chest", "neck"),
          "arms": ("right_shoulder", "right_elbow", "left_shoulder", "left_elbow"),
          "legs": ("right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle")}


@dataclass(frozen=True)
class CalibrationConfig:
    """How the layers are calibrated (saved in the style model's manifest)."""

    enabled: bool = True
    clips_per_dataset: int = 3
    """Neutral clips per dataset and content edited for the cost (evenly spread by id)."""
    gain_bounds: tuple[float, float] = (0.5, 2.0)
    """Smallest and largest gain (1: the actors' own layer).  At most twice what the actors
    did: with 3, the angry walk's calibrated swing moved the fists about twice as fast as in
    the actor's own clip."""
    penalty: float = 0.05
    """Weight of the squared log gains in the cost."""
    margin: float = 0.05
    """PAD units by which a reading should be nearer its preset than any other preset."""
    slide_limit: float = 0.01
    """Metres of planted-foot slide (:func:`eemc.synthesis.evaluation.foot_report`) an
    edit may have before the cost counts it."""
    slide_weight: float = 300.0
    """Cost per squared metre of slide beyond the limit (3 cm beyond: 0.27)."""
    starts: int = 128
    """Sobol points tried before Powell (a power of two)."""
    evaluations: int = 60
    """Most cost evaluations Powell may spend after them."""
    seed: int = 0
    exclude: tuple[str, ...] = ()
    """Clip ids never used for calibration (e.g. a report's baselines)."""
    split_swing: bool = True
    """Separate posture and swing gains per limb (:data:`SPLIT_GAIN_NAMES`, eight gains);
    False: one gain per limb (:data:`GAIN_NAMES`, five)."""

    @property
    def gain_names(self) -> tuple[str, ...]:
        return SPLIT_GAIN_NAMES if self.split_swing else GAIN_NAMES

    def __post_init__(self) -> None:
        low, high = (float(v) for v in self.gain_bounds)
        if not 0.0 < low <= 1.0 <= high:
            raise ValueError("gain_bounds must satisfy 0 < low <= 1 <= high")
        object.__setattr__(self, "gain_bounds", (low, high))
        object.__setattr__(self, "exclude", tuple(self.exclude))
        if self.clips_per_dataset < 1 or self.starts < 1 or self.evaluations < 0:
            raise ValueError("clips_per_dataset and starts must be >= 1, evaluations >= 0")
        if min(self.penalty, self.margin, self.slide_limit, self.slide_weight) < 0:
            raise ValueError("penalty, margin, slide_limit and slide_weight must be >= 0")


def gain_index(harmonics: int, split_swing: bool = False) -> np.ndarray:
    """(D,) which gain (index into :data:`GAIN_NAMES`, or :data:`SPLIT_GAIN_NAMES` with
    ``split_swing``) scales each entry of a layer vector."""
    group = {joint: GAIN_NAMES.index(limb) for limb, joints in _LIMBS.items() for joint in joints}
    rotations = np.repeat([group[name] for name in ROTATION_CHANNELS], 3)
    hinges = np.array([group[name] for name in hum.HINGE_JOINTS])
    # Fourier term 0 is the posture; the others, the swing, take the gains after the posture's
    shift = np.where(np.arange(2 * harmonics + 1) > 0, len(_LIMBS) if split_swing else 0, 0)
    names = SPLIT_GAIN_NAMES if split_swing else GAIN_NAMES
    return np.concatenate([(rotations + shift[:, None]).reshape(-1),
                           (hinges + shift[:, None]).reshape(-1),
                           [0, names.index("tempo"), names.index("stride")]]).astype(int)


def scale_layer(vector: np.ndarray, gains: Sequence[float], harmonics: int) -> np.ndarray:
    """A layer vector (D,) with each part multiplied by its gain: 5 gains
    (:data:`GAIN_NAMES`) or 8 (:data:`SPLIT_GAIN_NAMES`)."""
    gains = np.asarray(gains, dtype=float)
    return np.asarray(vector, dtype=float) * gains[gain_index(harmonics, gains.size == 8)]


def calibration_clips(clips: Sequence, content: str, config: CalibrationConfig) -> list:
    """The neutral clips of ``content`` edited for the cost: per dataset, up to
    ``config.clips_per_dataset`` spread evenly over the ids, none of ``config.exclude``."""
    chosen = []
    for dataset in sorted({clip.dataset for clip in clips}):
        pool = sorted((clip for clip in clips if clip.dataset == dataset and clip.content == content
                       and clip.emotion == "Neutral" and clip.clip_id not in config.exclude),
                      key=lambda clip: clip.clip_id)
        if not pool:
            continue
        count = min(config.clips_per_dataset, len(pool))
        picks = np.unique(np.linspace(0, len(pool) - 1, count).round().astype(int))
        chosen.extend(pool[i] for i in picks)
    return chosen


# ---------------------------------------------------------------- the cost
class GainCost:
    """The cost of one emotion's gains (module docs), over analysed neutral baselines."""

    def __init__(self, layer: np.ndarray, harmonics: int, target_pad, name: str,
                 baselines: Sequence, classifier: PadModel, config: CalibrationConfig) -> None:
        from eemc.classifier import lma_config_of
        from eemc.synthesis.config import SynthesisConfig

        self.layer, self.harmonics, self.baselines = np.asarray(layer, float), harmonics, baselines
        self.target = np.asarray(target_pad, dtype=float)
        self.others = (np.array([pad for other, pad in emotions.PRESETS.items() if other != name])
                       if name in emotions.PRESETS else None)
        self.classifier, self.lma_config = classifier, lma_config_of(classifier)
        self.synthesis = SynthesisConfig()
        self.config = config
        self.best: tuple[float, np.ndarray] = (np.inf, np.zeros(len(config.gain_names)))

    def readings(self, gains: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """The classifier's final PAD (C, 3) on each baseline edited with these gains, and
        each edit's planted-foot slide (C,) metres."""
        from eemc.classifier import classify_motion
        from eemc.synthesis.evaluation import foot_report
        from eemc.synthesis.style_edit import apply_style, style_pace

        layer = StyleLayer.from_vector(scale_layer(self.layer, gains, self.harmonics),
                                       self.harmonics)
        pads, slides = [], []
        for baseline in self.baselines:
            pace = style_pace(layer, self.synthesis, baseline.phase is not None)
            edited = apply_style(baseline, layer, pace, self.synthesis)
            pads.append(classify_motion(self.classifier, edited, lma_config=self.lma_config).final.pad)
            slides.append(foot_report(baseline.motion, edited).planted_slide)
        return np.array(pads, dtype=float), np.array(slides, dtype=float)

    def __call__(self, log_gains: np.ndarray) -> float:
        log_gains = np.asarray(log_gains, dtype=float)
        readings, slides = self.readings(np.exp(log_gains))
        distance = np.linalg.norm(readings - self.target, axis=1)
        cost = distance ** 2 + self.config.slide_weight * np.maximum(
            slides - self.config.slide_limit, 0.0) ** 2
        if self.others is not None:
            nearest_other = np.min(np.linalg.norm(readings[:, None] - self.others[None], axis=2),
                                   axis=1)
            cost = cost + np.maximum(0.0, distance - nearest_other + self.config.margin) ** 2
        value = float(np.mean(cost) + self.config.penalty * np.sum(log_gains ** 2))
        if value < self.best[0]:
            self.best = (value, log_gains.copy())
        return value


def fit_gains(cost: GainCost, config: CalibrationConfig) -> tuple[np.ndarray, float, float]:
    """(gains (5,) or (8,), cost at gains 1, cost at the gains): Sobol starts, then Powell."""
    from scipy.optimize import minimize
    from scipy.stats import qmc

    low, high = np.log(config.gain_bounds)
    size = len(config.gain_names)
    before = cost(np.zeros(size))
    if high > low:
        starts = qmc.scale(qmc.Sobol(size, scramble=True, seed=config.seed).random(config.starts),
                           [low] * size, [high] * size)
        for point in starts:
            cost(point)
        if config.evaluations > 0:
            minimize(cost, cost.best[1], method="Powell", bounds=[(low, high)] * size,
                     options={"maxfev": config.evaluations, "xtol": 0.05, "ftol": 1e-3})
    value, log_gains = cost.best
    return np.exp(log_gains), before, value


# ---------------------------------------------------------------- the run
_WORKER: dict = {}


def _start_worker(classifier_dir: str, baselines_by_content: Mapping[str, Sequence[str]]) -> None:
    from eemc.classifier import lma_config_of, load_pad_regressor
    from eemc.dataset import default_loader
    from eemc.errors import InputError
    from eemc.synthesis.baseline import analyse_baseline
    from eemc.synthesis.config import SynthesisConfig

    classifier = load_pad_regressor(classifier_dir)
    lma_config, synthesis = lma_config_of(classifier), SynthesisConfig()
    baselines = {}
    for content, paths in baselines_by_content.items():
        baselines[content] = []
        for path in paths:
            try:
                baselines[content].append(analyse_baseline(default_loader(Path(path)), synthesis,
                                                           lma_config, measure_pace=False))
            except InputError:
                pass                          # no gait cycle: the clip tells the cost nothing
    _WORKER.update(classifier=classifier, baselines=baselines)


def _gain_job(task) -> tuple[str, str, list[float], float, float]:
    content, name, layer, harmonics, config = task
    cost = GainCost(layer, harmonics, emotions.pad_of(name), name, _WORKER["baselines"][content],
                    _WORKER["classifier"], config)
    gains, before, after = fit_gains(cost, config)
    return content, name, [float(g) for g in gains], before, after


def calibrate(layers: Mapping[str, tuple[Sequence[str], np.ndarray]], harmonics: int,
              clips: Sequence, classifier_dir: str | os.PathLike, config: CalibrationConfig,
              jobs: int = 1, log: Callable[[str], None] = print) -> tuple[dict, dict]:
    """Calibrated layers and the record of it.

    ``layers``: per content, the labelled emotions' names (M,) and layers (M, D)
    (Neutral's row zero and left alone).  Returns (the same mapping with calibrated
    layers, the manifest's record: clips used, per emotion the gains and costs)."""
    chosen = {content: calibration_clips(clips, content, config) for content in layers}
    paths = {content: [str(clip.path) for clip in picked] for content, picked in chosen.items()}
    tasks = [(content, name, np.asarray(rows[i], dtype=float), harmonics, config)
             for content, (names, rows) in layers.items() for i, name in enumerate(names)
             if name != "Neutral" and np.any(rows[i] != 0)]
    log(f"calibrating {len(tasks)} layers on {sum(map(len, paths.values()))} neutral clips "
        f"with {jobs} processes")
    record = {"clips": {content: [clip.clip_id for clip in picked]
                        for content, picked in chosen.items()},
              "classifier": str(classifier_dir), "gains": list(config.gain_names), "emotions": {}}
    calibrated = {content: (names, np.array(rows, dtype=float))
                  for content, (names, rows) in layers.items()}

    def keep(outcome) -> None:
        content, name, gains, before, after = outcome
        names, rows = calibrated[content]
        i = list(names).index(name)
        rows[i] = scale_layer(rows[i], gains, harmonics)
        record["emotions"].setdefault(content, {})[name] = {
            "gains": dict(zip(config.gain_names, gains)), "cost_before": before,
            "cost_after": after}
        log(f"{content} {name}: cost {before:.3f} -> {after:.3f}, gains "
            + ", ".join(f"{g} {v:.2f}" for g, v in zip(config.gain_names, gains)))

    for outcome in process_map(_gain_job, tasks, jobs, initializer=_start_worker,
                               initargs=(str(classifier_dir), paths)):
        keep(outcome)
    return calibrated, record

"""An independent reader of the emotion a walk or run shows: a check on edits (issues 15, 16).

The project's classifier reads the thesis's LMA features (and the ``gait`` set) on short
windows, and the style method's layers are calibrated against a classifier of that
family; an edit that reads right to it could still be a caricature that only that family
likes.  This reader looks at the motion another way, so that the reports can say whether
a second, unrelated model agrees:

- **what it sees**: whole stretches of :data:`ReaderConfig.segment_seconds` (edits are
  2-3 s; a looping clip is played on to that length), resampled to
  :data:`ReaderConfig.fps`.  Every link's position in the heading frame (:func:`frame_points`),
  as its mean over the stretch (the posture) and its standard deviation (the swing, the
  bounce), the root's ground speed, the cadence (steps per second, from the feet passing
  each other), the step length, and the mean speed of the hands, feet and head relative
  to the pelvis (:data:`FEATURE_NAMES`).  No window, no LMA feature, no Algorithm 4.2;
- **the model**: a multinomial logistic regression over the labelled emotions
  (:class:`eemc.softmax_classifier.SoftmaxPadModel`, fitted with mirrored stretches so that
  left and right mean the same), its C chosen by the take-out cross-validation of
  :mod:`eemc.classifier_validation` (whole takes held out);
- **the reading** (:meth:`PoseReader.read`): the stretches' emotion probabilities averaged, the
  expected PAD of that mean, and the preset nearest to it (the reports' "nearest").

Conventions: heading frame and body units as in :mod:`eemc.gait_features` (x' forward, y
up, z' the character's right, lengths in leg lengths ``L``, speeds in ``L/s``); a feature
of a left link is mirrored to its right link with z' negated.  Every motion EEMC reads is
on the humanoid3d body, so a retargeted actor's size no longer shows in metres; the units
keep the figures readable.

Trained by ``python -m eemc train reader --data-dir DIR`` (:func:`train_reader`) on the
Bandai walks and runs, shipped in ``models/reader`` with the Bandai attribution.  The
reader is used to measure, never to fit an edit: nothing in the synthesis reads it.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, NamedTuple, Sequence

import numpy as np

from eemc import emotions
from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.gait_features import LEG_LENGTH
from eemc.motion import Motion
from eemc.softmax_classifier import SoftmaxPadModel, fit_softmax, load_softmax, save_softmax

READER_KIND = "pose_to_emotion_reader"
"""``kind`` in the reader's manifest (:mod:`eemc.artifacts`)."""
DEFAULT_READER_DIR = Path(__file__).resolve().parents[1] / "models" / "reader"
CONTENTS = ("walk", "run")
"""The Bandai contents the reader is trained on."""

_MOVING_LINKS = tuple(name for name in hum.LINK_NAMES if name != "root")
_SPEED_LINKS = ("neck", "right_wrist", "left_wrist", "right_ankle", "left_ankle")


def _mirror_name(name: str) -> str:
    if "right_" in name:
        return name.replace("right_", "left_")
    return name.replace("left_", "right_")


def _feature_names() -> tuple[str, ...]:
    names = ["root_height_mean", "root_height_std"]
    for link in _MOVING_LINKS:
        for statistic in ("mean", "std"):
            names.extend(f"{link}_{axis}_{statistic}" for axis in ("forward", "up", "lateral"))
    names += ["ground_speed", "cadence", "step_length"]
    names += [f"{link}_speed" for link in _SPEED_LINKS]
    return tuple(names)


FEATURE_NAMES: tuple[str, ...] = _feature_names()
"""The reader's features, in order: root height mean and std (L), per moving link its
forward, up and lateral (to the right) coordinate's mean and std over the stretch (L), ground speed (L/s),
cadence (steps/s), step length (L), the head's, hands' and feet's speed relative to the
pelvis (L/s)."""


def _mirror_plan() -> tuple[np.ndarray, np.ndarray]:
    """(K,) the feature each feature becomes in the mirrored motion, and (K,) its sign."""
    index = {name: i for i, name in enumerate(FEATURE_NAMES)}
    source = np.array([index[_mirror_name(name)] for name in FEATURE_NAMES])
    sign = np.array([-1.0 if name.endswith("_lateral_mean") else 1.0 for name in FEATURE_NAMES])
    return source, sign


_MIRROR_SOURCE, _MIRROR_SIGN = _mirror_plan()


def mirrored(features: np.ndarray) -> np.ndarray:
    """(..., K) the features of the mirrored motion (left and right swapped, z' negated)."""
    return np.asarray(features)[..., _MIRROR_SOURCE] * _MIRROR_SIGN


@dataclass(frozen=True)
class ReaderConfig:
    """How the reader cuts and measures motions and how it is trained (saved in its manifest)."""

    segment_seconds: float = 2.5
    hop_seconds: float = 1.25
    """Seconds between the starts of a long clip's stretches."""
    fps: float = 30.0
    heading_seconds: float = 1.0
    """Time the heading is averaged over (about one gait cycle of a walk,
    :func:`eemc.rotations.smoothed_headings`), so the sway of a step does not turn it."""
    regularisations: tuple[float, ...] = (0.01, 0.1, 1.0, 10.0, 100.0)
    """The C values the take-out cross-validation chooses from."""
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("segment_seconds", "hop_seconds", "fps"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"ReaderConfig.{name} must be a positive number")
        if not (math.isfinite(self.heading_seconds) and self.heading_seconds >= 0):
            raise ValueError("ReaderConfig.heading_seconds must be a number >= 0")
        if not self.regularisations or min(self.regularisations) <= 0:
            raise ValueError("ReaderConfig.regularisations must be positive numbers")
        object.__setattr__(self, "regularisations", tuple(float(c) for c in self.regularisations))


# ------------------------------------------------------------------ features
def frame_points(motion: Motion, heading_seconds: float = 1.0) -> np.ndarray:
    """(F, 15, 3) every link frame in the heading frame of the root, in leg lengths: forward
    and right relative to the root, up above the ground; z' made the character's right."""
    positions, _ = hum.forward_kinematics(motion.root_positions, motion.root_rotations,
                                          motion.joint_quaternions, motion.hinge_angles)
    headings = rot.smoothed_headings(motion.root_rotations, motion.frame_times, heading_seconds)
    local = rot.to_heading_frame(positions, motion.root_positions, headings)
    return local / LEG_LENGTH


def _cadence(points: np.ndarray, seconds: np.ndarray) -> float:
    """Steps per second: how often the feet pass each other (the left ankle's forward
    coordinate minus the right's changes sign, with a hysteresis of a quarter of its
    spread), over the time between the first and last passing; 0 with fewer than two."""
    left, right = hum.LINK_INDEX["left_ankle"], hum.LINK_INDEX["right_ankle"]
    gap = points[:, left, 0] - points[:, right, 0]
    gap = gap - gap.mean()
    threshold = 0.25 * gap.std()
    if threshold <= 1e-6:
        return 0.0
    sign = np.where(gap > threshold, 1, np.where(gap < -threshold, -1, 0))
    known = np.flatnonzero(sign)
    if known.size < 2:
        return 0.0
    held = sign[known]
    passings = known[1:][held[1:] != held[:-1]]
    if passings.size < 2:
        return 0.0
    return float((passings.size - 1) / max(seconds[passings[-1]] - seconds[passings[0]], 1e-6))


def stretch_features(motion: Motion, config: ReaderConfig = ReaderConfig()) -> np.ndarray:
    """(K,) :data:`FEATURE_NAMES` of a whole motion at a uniform frame rate (module docs)."""
    points = frame_points(motion, config.heading_seconds)
    seconds = motion.frame_times
    dt = np.maximum(np.diff(seconds), 1e-6)[:, None]
    features = [points[:, 0, 1].mean(), points[:, 0, 1].std()]
    moving = points[:, [hum.LINK_INDEX[name] for name in _MOVING_LINKS]]
    for link in range(moving.shape[1]):
        features.extend(moving[:, link].mean(axis=0))
        features.extend(moving[:, link].std(axis=0))
    ground = np.diff(motion.root_positions[:, [0, 2]], axis=0) / LEG_LENGTH
    speed = float(np.linalg.norm(ground, axis=1).sum() / max(seconds[-1], 1e-6))
    cadence = _cadence(points, seconds)
    features += [speed, cadence, speed / cadence if cadence > 0 else 0.0]
    for name in _SPEED_LINKS:
        step = np.diff(points[:, hum.LINK_INDEX[name]], axis=0)
        features.append(float((np.linalg.norm(step, axis=1)[:, None] / dt).mean()))
    return np.asarray(features, dtype=float)


def stretches(motion: Motion, config: ReaderConfig = ReaderConfig()) -> list[Motion]:
    """The motion resampled at ``config.fps`` and cut into stretches of
    ``config.segment_seconds`` every ``config.hop_seconds``; a looping motion shorter than
    a stretch is played on to one, a shorter one that does not loop is one stretch."""
    step = 1.0 / config.fps
    length = config.segment_seconds
    if motion.num_frames < 2 or motion.duration <= 0:
        raise InputError("a motion of one frame has no walk or run to read")
    if motion.duration < length and motion.loop:
        return [motion.sample(np.arange(0.0, length + 0.5 * step, step))]
    if motion.duration < length:
        return [motion.sample(np.arange(0.0, motion.duration + 0.5 * step, step))]
    starts = np.arange(0.0, motion.duration - length + 1e-9, config.hop_seconds)
    return [motion.sample(start + np.arange(0.0, length + 0.5 * step, step)) for start in starts]


def motion_features(motion: Motion, config: ReaderConfig = ReaderConfig()) -> np.ndarray:
    """(S, K) :func:`stretch_features` of each of the motion's :func:`stretches`."""
    return np.stack([stretch_features(part, config) for part in stretches(motion, config)])


# ------------------------------------------------------------------ reading
class Reading(NamedTuple):
    """What the reader makes of a motion: the expected ``pad`` (3,), the ``emotion`` (the
    preset nearest to it) and the mean ``probabilities`` of its labelled emotions."""

    pad: np.ndarray
    emotion: str
    probabilities: dict


@dataclass(frozen=True)
class PoseReader:
    """The trained model and the :class:`ReaderConfig` its features were measured with."""

    model: SoftmaxPadModel
    config: ReaderConfig

    def read(self, motion: Motion) -> Reading:
        return read_features(self.model, motion_features(motion, self.config))


def read_features(model: SoftmaxPadModel, features: np.ndarray) -> Reading:
    """The :class:`Reading` of stretches' features (S, K)."""
    mean = model.probabilities(np.atleast_2d(features)).mean(axis=0)
    pad = mean @ model.emotion_pads
    return Reading(pad, emotions.closest_emotion(pad).name,
                   {name: float(p) for name, p in zip(model.emotions, mean)})


def load_reader(folder: str | os.PathLike = DEFAULT_READER_DIR) -> PoseReader:
    """The reader saved in ``folder``; InputError for a missing or broken folder."""
    model = load_softmax(folder, feature_names=FEATURE_NAMES, kind=READER_KIND)
    try:
        config = ReaderConfig(**{key: tuple(value) if isinstance(value, list) else value
                                 for key, value in model.manifest["config"]["reader"].items()})
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"the reader's manifest has no usable config ({exc})", folder) from None
    return PoseReader(model, config)


# ------------------------------------------------------------------ training
class ClipStretches(NamedTuple):
    clip_id: str
    emotion: str
    features: np.ndarray
    """(S, K) the clip's stretches."""


def _clip_job(task) -> ClipStretches | None:
    from eemc.dataset import default_loader

    clip, config = task
    try:
        features = motion_features(default_loader(clip.path), config)
    except InputError:
        return None
    return ClipStretches(clip.clip_id, clip.emotion, features)


def _fit(parts: Sequence[ClipStretches], regularisation: float) -> SoftmaxPadModel:
    """The model fitted on the clips' stretches and their mirror images, each emotion's
    rows weighted to the same total."""
    features = np.concatenate([np.concatenate([p.features, mirrored(p.features)]) for p in parts])
    names = np.concatenate([[p.emotion] * (2 * len(p.features)) for p in parts])
    _, inverse, counts = np.unique(names, return_inverse=True, return_counts=True)
    weights = 1.0 / counts[inverse]
    return fit_softmax(features, names, weights / weights.mean(), FEATURE_NAMES, regularisation)


def take_out_readings(parts: Sequence[ClipStretches], regularisation: float, seed: int
                      ) -> dict[str, Reading]:
    """Clip id -> its reading by a model fitted without its take-out fold
    (:func:`eemc.classifier_validation.take_out_folds_of`)."""
    from eemc.classifier_validation import clip_info, take_out_folds_of

    folds = take_out_folds_of({p.clip_id: clip_info(p.clip_id, p.emotion) for p in parts}, seed)
    readings = {}
    for fold in sorted(set(folds.values())):
        train = [p for p in parts if folds[p.clip_id] != fold]
        held = [p for p in parts if folds[p.clip_id] == fold]
        if not held or len({p.emotion for p in train}) < 2:
            continue
        model = _fit(train, regularisation)
        readings.update({p.clip_id: read_features(model, p.features) for p in held})
    return readings


def score(parts: Sequence[ClipStretches], readings: dict[str, Reading]) -> dict:
    """Take-out figures: clips, named right (nearest preset of the reading = of the label),
    per label, and the mean absolute PAD error."""
    right, errors, per_emotion = 0, [], {}
    for part in parts:
        if part.clip_id not in readings:
            continue
        reading = readings[part.clip_id]
        label = np.asarray(emotions.pad_of(part.emotion))
        hit = reading.emotion == emotions.closest_emotion(label).name
        right += hit
        errors.append(np.abs(reading.pad - label))
        tally = per_emotion.setdefault(part.emotion, [0, 0])
        tally[0] += hit
        tally[1] += 1
    count = len(errors)
    return {"clips": count, "named_right": int(right),
            "accuracy": right / count if count else float("nan"),
            "mae_pad": np.mean(errors, axis=0).tolist() if count else None,
            "per_emotion": {name: {"right": r, "clips": n} for name, (r, n) in sorted(per_emotion.items())}}


def train_reader(data_dir: str | os.PathLike, output: str | os.PathLike,
                 config: ReaderConfig = ReaderConfig(), jobs: int | None = None,
                 log: Callable[[str], None] = print, command: str | None = None) -> dict:
    """Measure the Bandai walks and runs under ``data_dir``, choose C by take-out
    cross-validation, fit on every clip and write the reader to ``output``; returns the
    manifest."""
    from eemc.attribution import BANDAI_NAMCO
    from eemc.dataset import find_clips
    from eemc.parallel import process_map

    clips = find_clips(data_dir, contents=CONTENTS)
    if not clips:
        raise InputError("no labelled Bandai walk or run clips found", data_dir)
    jobs = (os.cpu_count() or 1) if jobs is None else max(1, int(jobs))
    log(f"measuring {len(clips)} clips with {jobs} processes")
    outcomes = process_map(_clip_job, [(clip, config) for clip in clips], jobs, chunksize=4)
    parts = [part for part in outcomes if part is not None]
    skipped = sorted({clip.clip_id for clip in clips} - {part.clip_id for part in parts})
    if len({part.emotion for part in parts}) < 2:
        raise InputError("the reader needs clips of at least two emotions", data_dir)
    validation = {}
    for regularisation in config.regularisations:
        validation[regularisation] = score(parts, take_out_readings(parts, regularisation, config.seed))
        log(f"C={regularisation:g}: take-out {validation[regularisation]['named_right']} of "
            f"{validation[regularisation]['clips']} clips named right")
    chosen = max(config.regularisations,
                 key=lambda c: (validation[c]["named_right"], -float(np.mean(validation[c]["mae_pad"]))))
    model = _fit(parts, chosen)
    data = dict(BANDAI_NAMCO, source=str(data_dir), note=(
        "Derived data: a model fitted on the dataset's walk and run clips; non-commercial use "
        "only, with attribution (CC BY-NC 4.0)."))
    log(f"chose C={chosen:g}; writing {output}")
    return save_softmax(
        model, output, kind=READER_KIND, data=data,
        config={"reader": asdict(config), "regularisation": chosen},
        metrics={"take_out": {f"C={c:g}": v for c, v in validation.items()},
                 "chosen": f"C={chosen:g}"},
        extra={"command": command, "clips": len(parts), "stretches": int(sum(len(p.features) for p in parts)),
               "skipped_clips": skipped},
        input_note="pose-reader features (eemc.pose_reader.FEATURE_NAMES) of 2.5 s stretches; "
                   "standardised with scaler.json")

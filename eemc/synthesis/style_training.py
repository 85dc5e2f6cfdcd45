"""Training the style method's layers from the Bandai clips (``python -m eemc train style``).

For every labelled walk and run (:func:`eemc.dataset.find_clips`):

1. convert it to the humanoid (:func:`eemc.dataset.default_loader`), find its feet's
   contacts (:func:`eemc.synthesis.feet.planted_feet`) and its gait phase
   (:func:`eemc.synthesis.style.gait_phase`);
2. its *profile*: per phase bin (``StyleTrainingConfig.phase_bins``), the mean local
   rotation of the root's tilt and of every spherical joint, the mean hinge angles and
   root height; and its median gait-cycle duration and distance per cycle.  A clip
   whose frames cover fewer than ``min_bin_coverage`` of the bins (no clean cycle) is
   reported and skipped, not guessed; a few empty bins take their nearest neighbour's;
3. its *layer* against the neutral profile of the same dataset and content (the
   mean of its neutral clips; Bandai does not say which actor performed what, so the
   dataset's neutral mean stands for the actor's): rotation offsets per bin, as Fourier
   coefficients over the phase, hinge and height offsets, tempo and stride ratios.
   Where a dataset has no usable neutral clip of a content (dataset 1's only neutral
   run is a single pre-cut cycle), the other dataset's neutral is used and the
   manifest says so.
4. Per emotion and content, the mean layer of its clips; Neutral's is zero.
5. Unless switched off, the layers are calibrated closed loop against the project's
   classifier on edits of neutral clips by several actors
   (:mod:`eemc.synthesis.style_calibration`): eight gains per emotion.

Then per content a Gaussian-kernel ridge regression PAD -> layer, its width and
ridge chosen by leaving one emotion out at a time (:func:`leave_one_emotion_out`)
among the kernels that reproduce the labelled emotions (:func:`fit_content`),
compared with a linear ridge in PAD; the manifest records every score.  On the
Bandai clips no candidate predicts a left-out emotion's layer much better than no
layer at all (relative error about 0.9-1.0, ``docs/style.md``): between and beyond
the labels the method is an interpolation, not a prediction.
"""
from __future__ import annotations

import itertools
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, NamedTuple, Sequence

import numpy as np

from eemc import emotions
from eemc import rotations as rot
from eemc.attribution import BANDAI_NAMCO
from eemc.errors import InputError
from eemc.motion import Motion
from eemc.parallel import process_map
from eemc.synthesis.style import (CONTENTS, ContentModel, StyleLayer, alternating_landings,
                                  fit_fourier, fit_kernel_ridge, gait_phase, kernel,
                                  save_style_model)
from eemc.synthesis.style_calibration import CalibrationConfig, calibrate


@dataclass(frozen=True)
class StyleTrainingConfig:
    """How the style layers are learned (saved in the model's manifest)."""

    harmonics: int = 3
    """Fourier terms per offset over the phase (3: up to a third of a cycle's detail)."""
    phase_bins: int = 24
    """Bins a gait cycle's frames are averaged in before the Fourier fit."""
    min_bin_coverage: float = 0.75
    """Share of the bins a clip's frames must fill to count as holding a clean cycle."""
    contact_height: float = 0.02
    """Metres: a foot whose lowest corner is this low is planted (the IK solver's rule)."""
    gammas: tuple[float, ...] = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
    """Kernel widths tried, 1 / PAD units squared."""
    alphas: tuple[float, ...] = (1e-3, 1e-2, 1e-1, 1.0)
    """Ridge strengths tried (the kernel matrix has ones on its diagonal)."""
    max_in_sample_error: float = 0.001
    """Largest relative squared error with which a chosen kernel may reproduce a labelled
    emotion's own layer (:func:`fit_content`)."""
    calibration: CalibrationConfig = CalibrationConfig()
    """The closed-loop gains (:mod:`eemc.synthesis.style_calibration`)."""

    def __post_init__(self) -> None:
        if self.harmonics < 0 or self.phase_bins < 2 * self.harmonics + 2:
            raise ValueError("phase_bins must exceed 2 * harmonics + 1 and harmonics be >= 0")
        if not 0.0 < self.min_bin_coverage <= 1.0:
            raise ValueError("min_bin_coverage must be in (0, 1]")
        if not self.gammas or not self.alphas or min(self.gammas + self.alphas) <= 0:
            raise ValueError("gammas and alphas must be positive and not empty")


# ---------------------------------------------------------------- profiles
class Profile(NamedTuple):
    """A clip's gait averaged per phase bin."""

    rotations: np.ndarray
    """(B, 9, 4) mean local rotations: root tilt, then the spherical joints."""
    hinges: np.ndarray
    """(B, 4) mean hinge angles, radians."""
    heights: np.ndarray
    """(B,) mean root height, metres."""
    cycle_seconds: float
    stride_metres: float
    """Root distance over the ground per gait cycle."""
    speed: float
    """Mean root speed, m/s."""


def local_rotations(motion: Motion) -> np.ndarray:
    """(F, 9, 4): the root rotation with its heading removed, then the spherical joints."""
    heading = rot.heading_quaternion(motion.root_rotations)
    tilt = rot.multiply(rot.conjugate(heading), motion.root_rotations)
    return np.concatenate([tilt[:, None], motion.joint_quaternions], axis=1)


def mean_quaternions(quaternions: np.ndarray, axis: int = 0) -> np.ndarray:
    """Normalised sign-aligned sum along ``axis`` (a good mean of nearby rotations)."""
    q = np.moveaxis(np.asarray(quaternions, dtype=float), axis, 0)
    signs = np.sign(np.sum(q * q[:1], axis=-1, keepdims=True))
    signs[signs == 0] = 1.0
    return rot.normalize(np.sum(q * signs, axis=0))


def clip_profile(motion: Motion, config: StyleTrainingConfig = StyleTrainingConfig()
                 ) -> Profile | None:
    """The clip's :class:`Profile`, or None when it holds no clean cycle (module docs)."""
    from eemc.synthesis.feet import planted_feet

    planted = planted_feet(motion, config.contact_height)
    phase = gait_phase(planted, motion.frame_times)
    if phase is None:
        return None
    landings = [frame for frame, _ in alternating_landings(planted)]
    first, last = landings[0], landings[-1]
    inside = np.zeros(motion.num_frames, dtype=bool)
    inside[first:last] = True                       # frames between the first and last landing
    bins = np.minimum((phase * config.phase_bins).astype(int), config.phase_bins - 1)
    filled = np.array([np.any(inside & (bins == b)) for b in range(config.phase_bins)])
    if filled.mean() < config.min_bin_coverage:
        return None
    rotations = local_rotations(motion)
    mean_rot = np.empty((config.phase_bins,) + rotations.shape[1:])
    mean_hinge = np.empty((config.phase_bins, motion.hinge_angles.shape[1]))
    heights = np.empty(config.phase_bins)
    for b in range(config.phase_bins):
        source = b if filled[b] else _nearest_filled(filled, b)
        chosen = inside & (bins == source)
        mean_rot[b] = mean_quaternions(rotations[chosen])
        mean_hinge[b] = motion.hinge_angles[chosen].mean(axis=0)
        heights[b] = motion.root_positions[chosen, 1].mean()
    times = motion.frame_times
    half_seconds = np.diff(times[landings])
    ground = motion.root_positions[:, [0, 2]]
    half_metres = np.linalg.norm(np.diff(ground[landings], axis=0), axis=1)
    return Profile(mean_rot, mean_hinge, heights, 2.0 * float(np.median(half_seconds)),
                   2.0 * float(np.median(half_metres)), motion.root_speed())


def _nearest_filled(filled: np.ndarray, b: int) -> int:
    count = filled.shape[0]
    for step in range(1, count):
        for candidate in ((b + step) % count, (b - step) % count):
            if filled[candidate]:
                return candidate
    raise ValueError("no filled bin")


def mean_profile(profiles: Sequence[Profile]) -> Profile:
    """The mean of several clips' profiles (rotations averaged, durations geometric)."""
    return Profile(mean_quaternions(np.stack([p.rotations for p in profiles])),
                   np.mean([p.hinges for p in profiles], axis=0),
                   np.mean([p.heights for p in profiles], axis=0),
                   float(np.exp(np.mean([math.log(p.cycle_seconds) for p in profiles]))),
                   float(np.exp(np.mean([math.log(p.stride_metres) for p in profiles]))),
                   float(np.mean([p.speed for p in profiles])))


def layer_between(styled: Profile, neutral: Profile, harmonics: int) -> StyleLayer:
    """The layer taking ``neutral`` to ``styled`` (module docs)."""
    bins = styled.rotations.shape[0]
    phase = (np.arange(bins) + 0.5) / bins
    offsets = rot.to_exp_map(rot.multiply(rot.conjugate(neutral.rotations), styled.rotations))
    return StyleLayer(rotations=fit_fourier(offsets, phase, harmonics),
                      hinges=fit_fourier(styled.hinges - neutral.hinges, phase, harmonics),
                      height=float(np.mean(styled.heights - neutral.heights)),
                      tempo=neutral.cycle_seconds / styled.cycle_seconds,
                      stride=styled.stride_metres / neutral.stride_metres)


# ---------------------------------------------------------------- regression
def fit_linear_ridge(pads: np.ndarray, layers: np.ndarray, alpha: float) -> np.ndarray:
    """(3, D) weights of layer = pad @ W (zero at PAD 0)."""
    return np.linalg.solve(pads.T @ pads + alpha * np.eye(3), pads.T @ layers)


def leave_one_emotion_out(pads: np.ndarray, layers: np.ndarray, scales: np.ndarray,
                          predict: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                          held: Sequence[int]) -> float:
    """Mean over the ``held`` rows of |prediction - layer|^2 / |layer|^2 (each parameter
    divided by ``scales``), each row predicted by ``predict(train_pads, train_layers,
    pad)`` from the other rows."""
    errors = []
    for i in held:
        keep = np.arange(pads.shape[0]) != i
        errors.append(relative_error(predict(pads[keep], layers[keep], pads[i]), layers[i], scales))
    return float(np.mean(errors))


def relative_error(guess: np.ndarray, layer: np.ndarray, scales: np.ndarray) -> float:
    """|guess - layer|^2 / |layer|^2 of one layer vector (D,), each parameter divided by
    ``scales`` (D,)."""
    truth = layer / scales
    return float(np.sum((guess / scales - truth) ** 2) / max(np.sum(truth ** 2), 1e-12))


class ContentFit(NamedTuple):
    model: ContentModel
    scores: dict
    """Leave-one-emotion-out score of every candidate, and which won."""


def in_sample_error(pads: np.ndarray, layers: np.ndarray, scales: np.ndarray, weights: np.ndarray,
                    gamma: float, held: Sequence[int]) -> float:
    """Mean relative squared error (as :func:`leave_one_emotion_out`) of a kernel fit on
    the rows it was fitted to: how far a preset's layer is from its actors'."""
    guess = kernel(pads, pads, gamma) @ weights
    return float(np.mean([relative_error(guess[i], layers[i], scales) for i in held]))


def fit_content(pads: np.ndarray, layers: np.ndarray, neutral_speed: float,
                config: StyleTrainingConfig, names: Sequence[str] = ()) -> ContentFit:
    """Choose and fit PAD -> layer for one content (``pads`` (M, 3), ``layers`` (M, D),
    Neutral's row zero).

    The choice, in two stages (:class:`~eemc.synthesis.style.ContentModel`): the detail
    kernel with the best leave-one-emotion-out score among those that reproduce every
    labelled emotion's own layer to ``config.max_in_sample_error`` (a preset must move like
    its actors; the strongest ridge predicts unseen emotions a little better by predicting
    almost nothing, which no user asked for); then, under it, a wider trend kernel (or
    none) by the same score: the detail alone fades to no change a short way from each
    label, and the trend carries what neighbouring labels share into the PAD between
    them, which is where an unseen emotion, or a slider between presets, lands."""
    scales = np.maximum(np.std(layers, axis=0), 1e-6)
    held = [i for i in range(pads.shape[0]) if np.any(layers[i] != 0)]
    scores: dict[str, float] = {}
    in_sample: dict[str, float] = {}
    for gamma, alpha in itertools.product(config.gammas, config.alphas):
        name = f"kernel gamma={gamma:g} alpha={alpha:g}"
        scores[name] = leave_one_emotion_out(
            pads, layers, scales,
            lambda p, l, x, g=gamma, a=alpha: kernel(x[None], p, g)[0] @ fit_kernel_ridge(p, l, g, a),
            held)
        in_sample[name] = in_sample_error(pads, layers, scales,
                                          fit_kernel_ridge(pads, layers, gamma, alpha), gamma, held)
    for alpha in config.alphas:
        scores[f"linear alpha={alpha:g}"] = leave_one_emotion_out(
            pads, layers, scales, lambda p, l, x, a=alpha: x @ fit_linear_ridge(p, l, a), held)
    faithful = [k for k, v in in_sample.items() if v <= config.max_in_sample_error]
    if not faithful:
        raise ValueError("no kernel reproduces the labelled layers; widen the grid")
    best = min(faithful, key=scores.get)
    gamma = float(best.split("gamma=")[1].split()[0])
    alpha = float(best.split("alpha=")[1])
    lower = np.minimum(layers.min(axis=0), 0.0)
    upper = np.maximum(layers.max(axis=0), 0.0)
    best_linear = min((k for k in scores if k.startswith("linear")), key=scores.get)
    names = tuple(names) or tuple(f"label {i}" for i in range(pads.shape[0]))
    # The trend stage under that detail kernel: the best leave-one-emotion-out score among
    # the trends (and none) whose two-stage fit still reproduces every label.
    fit = lambda p, l, tg, ta: ContentModel.fit(p, l, gamma, alpha, lower, upper,
                                                neutral_speed, (), tg, ta)
    trends = {f"{best} + no trend": (0.0, 0.0)}
    trends.update({f"{best} + trend gamma={tg:g} alpha={ta:g}": (tg, ta)
                   for tg, ta in itertools.product(config.gammas, config.alphas) if tg < gamma})
    for name, (tg, ta) in trends.items():
        scores[name] = leave_one_emotion_out(
            pads, layers, scales, lambda p, l, x, tg=tg, ta=ta: fit(p, l, tg, ta).predict(x), held)
        model = fit(pads, layers, tg, ta)
        in_sample[name] = float(np.mean([relative_error(model.predict(pads[i]), layers[i], scales)
                                         for i in held]))
    chosen = min((k for k in trends if in_sample[k] <= config.max_in_sample_error),
                 key=scores.get)
    model = ContentModel.fit(pads, layers, gamma, alpha, lower, upper, neutral_speed, names,
                             *trends[chosen])
    return ContentFit(model, {"leave_one_emotion_out": scores, "in_sample": in_sample,
                              "chosen": chosen, "detail": best, "best_linear": best_linear})


# ---------------------------------------------------------------- the run
def _profile_job(task) -> tuple[str, Profile | None]:
    path, config = task
    from eemc.dataset import default_loader

    return str(path), clip_profile(default_loader(Path(path)), config)


def _labelled_layers(profiles: dict[tuple[int, str, str], list[Profile]], harmonics: int,
                     log: Callable[[str], None]):
    """Per content (walk, run): the emotion names (Neutral first) and their mean layers as
    vectors (each clip's layer against its dataset's neutral, :func:`layer_between`), the
    neutral clips' mean speed, the clips behind each emotion, and which neutral each
    dataset's layers were measured from."""
    labelled, speeds, counts, references = {}, {}, {}, {}
    for content in CONTENTS:
        neutrals = {d: mean_profile(profiles[(d, content, "Neutral")])
                    for d in (1, 2) if (d, content, "Neutral") in profiles}
        if not neutrals:
            log(f"{content}: no usable neutral clip, no {content} layers")
            continue
        layers_by_emotion: dict[str, list[np.ndarray]] = {}
        for (dataset, clip_content, emotion), group in sorted(profiles.items()):
            if clip_content != content or emotion == "Neutral":
                continue
            reference = dataset if dataset in neutrals else next(iter(neutrals))
            references[f"dataset-{dataset} {content}"] = f"dataset-{reference} neutral {content}"
            for profile in group:
                layer = layer_between(profile, neutrals[reference], harmonics)
                layers_by_emotion.setdefault(emotion, []).append(layer.to_vector())
        if not layers_by_emotion:
            log(f"{content}: no usable styled clip, no {content} layers")
            continue
        names = ["Neutral"] + sorted(layers_by_emotion)
        size = StyleLayer.vector_size(harmonics)
        labelled[content] = (names, np.array([np.zeros(size)] + [
            np.mean(layers_by_emotion[n], axis=0) for n in names[1:]]))
        counts[content] = {name: len(layers_by_emotion[name]) for name in names[1:]}
        counts[content]["Neutral"] = sum(len(profiles[(d, content, "Neutral")]) for d in neutrals)
        speeds[content] = float(np.mean([p.speed for d in neutrals
                                         for p in profiles[(d, content, "Neutral")]]))
    return labelled, speeds, counts, references


def train_style_model(data_dir: str | os.PathLike, output: str | os.PathLike,
                      config: StyleTrainingConfig = StyleTrainingConfig(), jobs: int | None = None,
                      log: Callable[[str], None] = print, command: str | None = None,
                      classifier_dir: str | os.PathLike | None = None) -> dict:
    """Learn the layers from the Bandai clips under ``data_dir`` and write the model folder
    ``output``; returns its manifest.  ``classifier_dir``: the classifier the layers are
    calibrated against (default the thesis regressors, ``models/classifier``, which the
    shipped layers were calibrated against)."""
    from eemc.dataset import find_clips

    clips = find_clips(data_dir, contents=CONTENTS)
    if not clips:
        raise InputError("no labelled Bandai walk or run clips found", data_dir)
    jobs = (os.cpu_count() or 1) if jobs is None else max(1, int(jobs))
    tasks = [(str(clip.path), config) for clip in clips]
    log(f"profiling {len(clips)} clips with {jobs} processes")
    outcomes = dict(process_map(_profile_job, tasks, jobs, chunksize=4))
    profiles: dict[tuple[int, str, str], list[Profile]] = {}
    skipped = []
    for clip in clips:
        profile = outcomes[str(clip.path)]
        if profile is None:
            skipped.append(clip.clip_id)
            continue
        profiles.setdefault((clip.dataset, clip.content, clip.emotion), []).append(profile)
    log(f"skipped {len(skipped)} clips without a clean gait cycle: {', '.join(skipped) or 'none'}")

    labelled, speeds, counts, references = _labelled_layers(profiles, config.harmonics, log)
    calibration = None
    if labelled and config.calibration.enabled:
        from eemc.classifier import THESIS_MODEL_DIR as CLASSIFIER_DIR

        labelled, calibration = calibrate(
            labelled, config.harmonics, clips,
            CLASSIFIER_DIR if classifier_dir is None else classifier_dir,
            config.calibration, jobs=jobs, log=log)

    contents, metrics, per_emotion = {}, {}, {}
    for content, (names, layers) in labelled.items():
        pads = np.array([emotions.pad_of(name) for name in names], dtype=float)
        fit = fit_content(pads, layers, speeds[content], config, names)
        contents[content] = fit.model
        metrics[content] = fit.scores
        per_emotion[content] = {
            name: {"clips": counts[content][name],
                   "tempo": math.exp(layer[-2]), "stride": math.exp(layer[-1]),
                   "height_cm": 100.0 * layer[-3]}
            for name, layer in zip(names, layers)}
        log(f"{content}: {len(names)} emotions, chose {fit.scores['chosen']} "
            f"(leave-one-emotion-out {fit.scores['leave_one_emotion_out'][fit.scores['chosen']]:.3f}; "
            f"best linear {fit.scores['leave_one_emotion_out'][fit.scores['best_linear']]:.3f})")
    if not contents:
        raise InputError("no content has both a usable neutral and a usable styled clip",
                         data_dir)
    data = dict(BANDAI_NAMCO, note=(
        "Derived data: layers learned from the dataset's walk and run clips; non-commercial "
        "use only, with attribution (CC BY-NC 4.0)."), source=str(data_dir))
    return save_style_model(
        output, config.harmonics, contents, config=asdict(config), metrics=metrics, data=data,
        extra={"command": command, "skipped_clips": skipped, "neutral_references": references,
               "per_emotion": per_emotion, "clips_used": len(clips) - len(skipped),
               "calibration": calibration})


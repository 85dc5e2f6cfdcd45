"""Learned style layers: the ``style`` synthesis method's model (issue "learned style method").

The six rules can move six joints; the Bandai actors change every joint, the timing
and the stride when they walk sad, proud or angry.  A *style layer* is that change,
learned once from the clips (:mod:`eemc.synthesis.style_training`) and applied to
any locomotion clip for any PAD point (``Synthesizer.synthesize(..., method="style")``).

Gait phase
----------
:func:`gait_phase` gives every frame a phase in [0, 1): 0 where the left foot
lands, 0.5 where the right foot lands, linear in time in between; before the
first and after the last landing it runs on at the median half-cycle.  A clip
whose feet never land one after the other has no phase (None).

A layer
-------
Relative to the neutral walk (or run) of the same dataset, per phase:

- ``rotations`` (2H+1, 9, 3): the rotation offset, as an exponential-map vector
  (radians) right-multiplied onto the joint's local rotation, of the root's tilt
  (the root rotation with its heading removed, :func:`eemc.rotations.heading_quaternion`)
  and of the eight spherical joints (:data:`eemc.humanoid.SPHERICAL_JOINTS`), as
  Fourier coefficients over the phase: constant, then cos and sin of 2 pi k phase
  for k = 1..H (:func:`fourier_basis`);
- ``hinges`` (2H+1, 4): the same for the four hinge angles, radians;
- ``height``: root height offset, metres (the humanoid is the same size for every clip);
- ``tempo``: neutral gait-cycle duration / styled one (> 1 faster);
- ``stride``: styled distance per cycle / neutral one.

As a vector (:meth:`StyleLayer.to_vector`) the pace numbers are logs, so a layer
scales by intensity linearly: offsets times w, tempo and stride to the power w.

PAD -> layer
------------
Per content (walk, run) a Gaussian-kernel ridge regression from PAD to the
layer vector over the labelled emotions, with Neutral's layer zero:
``layer(p) = sum_i alpha_i exp(-gamma |p - p_i|^2)``, so far from every label it
fades to no change; in two stages (:class:`ContentModel`): a wide trend, which
carries what neighbouring labels share into the PAD between them, and a narrow
detail fitted to what the trend leaves, which brings each label back to its own
layer.  Each parameter is clamped to the range the labelled layers
span (a PAD beyond the presets does not extrapolate); :meth:`StyleModel.layer`
says when it clamped.  A baseline's content is not known: the walk and run layers
are blended by its root speed between the neutral walk's and the neutral run's.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from eemc import humanoid as hum
from eemc.errors import InputError

DEFAULT_MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "style"
MODEL_KIND = "pad_to_style_layer"
MODEL_FILE = "style_layers.npz"
CONTENTS: tuple[str, ...] = ("walk", "run")
ROTATION_CHANNELS: tuple[str, ...] = ("root_tilt",) + hum.SPHERICAL_JOINTS
"""What :attr:`StyleLayer.rotations` rotates, in order (9)."""
PARAMETER_LABELS = ("height_m", "log_tempo", "log_stride")
"""The last three entries of a layer vector, after the rotation and hinge coefficients."""


# ------------------------------------------------------------------ phase
def alternating_landings(planted: np.ndarray) -> list[tuple[int, int]]:
    """(frame, foot) of each landing (a foot's contact starting; foot 0 left, 1 right), in
    time order, keeping the first of every run of landings of the same foot (a foot that
    bounces): the feet alternate.

    Args:
        planted: (F, 2) bool, left and right foot on the ground.
    """
    planted = np.asarray(planted, dtype=bool)
    events = sorted((int(i), foot) for foot in (0, 1)
                    for i in np.flatnonzero(planted[1:, foot] & ~planted[:-1, foot]) + 1)
    kept: list[tuple[int, int]] = []
    for event in events:
        if not kept or event[1] != kept[-1][1]:
            kept.append(event)
    return kept


def gait_phase(planted: np.ndarray, times: np.ndarray) -> np.ndarray | None:
    """(F,) phase in [0, 1) from foot contacts (module docs), or None without alternating
    landings.

    Args:
        planted: (F, 2) bool, left and right foot on the ground.
        times: (F,) seconds, increasing.
    """
    times = np.asarray(times, dtype=float)
    landings = alternating_landings(planted)
    if len(landings) < 2:
        return None
    frames = np.array([frame for frame, _ in landings])
    # the first landing at 0 (left) or 0.5 (right), each next one half a cycle later
    unwrapped = 0.5 * landings[0][1] + 0.5 * np.arange(len(landings))
    event_times = times[frames]
    half = float(np.median(np.diff(event_times)))
    if half <= 0:
        return None
    phase = np.interp(times, event_times, unwrapped)
    before, after = times < event_times[0], times > event_times[-1]
    phase[before] = unwrapped[0] - (event_times[0] - times[before]) * 0.5 / half
    phase[after] = unwrapped[-1] + (times[after] - event_times[-1]) * 0.5 / half
    return np.mod(phase, 1.0)


def fourier_basis(phase: np.ndarray, harmonics: int) -> np.ndarray:
    """(F, 2H+1): 1, cos 2 pi phase, sin 2 pi phase, ..., cos 2 pi H phase, sin 2 pi H phase."""
    phase = np.asarray(phase, dtype=float).reshape(-1)
    columns = [np.ones_like(phase)]
    for k in range(1, harmonics + 1):
        angle = 2.0 * math.pi * k * phase
        columns += [np.cos(angle), np.sin(angle)]
    return np.stack(columns, axis=1)


def fit_fourier(values: np.ndarray, phase: np.ndarray, harmonics: int) -> np.ndarray:
    """Least-squares Fourier coefficients (2H+1, ...) of ``values`` (N, ...) at ``phase`` (N,)."""
    values = np.asarray(values, dtype=float)
    basis = fourier_basis(phase, harmonics)
    coefficients = np.linalg.lstsq(basis, values.reshape(values.shape[0], -1), rcond=None)[0]
    return coefficients.reshape((basis.shape[1],) + values.shape[1:])


class PhaseTracker:
    """:func:`gait_phase` for a stream of poses (per-frame mode): the phase advances at the
    last measured cadence and snaps to 0 when the left foot lands, 0.5 when the right does."""

    def __init__(self, cycle_seconds: float):
        if not (math.isfinite(cycle_seconds) and cycle_seconds > 0):
            raise ValueError(f"cycle_seconds must be positive, not {cycle_seconds}")
        self.cycle_seconds = float(cycle_seconds)
        self.reset()

    def reset(self) -> None:
        self.phase = 0.0
        self._planted: np.ndarray | None = None
        self._last_landing: tuple[float, int] | None = None   # (time, foot)
        self._time = 0.0

    def update(self, planted: np.ndarray, dt: float) -> float:
        """The phase of a frame ``dt`` seconds after the last, with ``planted`` (2,) bool."""
        planted = np.asarray(planted, dtype=bool)
        self._time += max(float(dt), 0.0)
        self.phase = (self.phase + max(float(dt), 0.0) / self.cycle_seconds) % 1.0
        if self._planted is not None:
            for foot in (0, 1):
                if planted[foot] and not self._planted[foot]:
                    previous = self._last_landing
                    if previous is not None and previous[1] != foot:
                        half = self._time - previous[0]
                        if half > 0:
                            self.cycle_seconds = 2.0 * half
                    if previous is None or previous[1] != foot:
                        self._last_landing = (self._time, foot)
                        self.phase = 0.5 * foot
        self._planted = planted
        return self.phase


# ------------------------------------------------------------------ layer
@dataclass(frozen=True, eq=False)
class StyleLayer:
    """One style's change of a gait (module docs for fields and units)."""

    rotations: np.ndarray
    hinges: np.ndarray
    height: float = 0.0
    tempo: float = 1.0
    stride: float = 1.0

    @property
    def harmonics(self) -> int:
        return (self.rotations.shape[0] - 1) // 2

    @classmethod
    def identity(cls, harmonics: int) -> "StyleLayer":
        return cls(np.zeros((2 * harmonics + 1, len(ROTATION_CHANNELS), 3)),
                   np.zeros((2 * harmonics + 1, hum.NUM_HINGE)))

    @staticmethod
    def vector_size(harmonics: int) -> int:
        terms = 2 * harmonics + 1
        return terms * len(ROTATION_CHANNELS) * 3 + terms * hum.NUM_HINGE + len(PARAMETER_LABELS)

    def to_vector(self) -> np.ndarray:
        return np.concatenate([self.rotations.reshape(-1), self.hinges.reshape(-1),
                               [self.height, math.log(self.tempo), math.log(self.stride)]])

    @classmethod
    def from_vector(cls, vector: np.ndarray, harmonics: int) -> "StyleLayer":
        vector = np.asarray(vector, dtype=float).reshape(-1)
        if vector.shape != (cls.vector_size(harmonics),):
            raise ValueError(f"a layer vector with {harmonics} harmonics has "
                             f"{cls.vector_size(harmonics)} entries, not {vector.shape}")
        terms = 2 * harmonics + 1
        split = terms * len(ROTATION_CHANNELS) * 3
        rotations = vector[:split].reshape(terms, len(ROTATION_CHANNELS), 3)
        hinges = vector[split:split + terms * hum.NUM_HINGE].reshape(terms, hum.NUM_HINGE)
        height, log_tempo, log_stride = vector[-3:]
        return cls(rotations, hinges, float(height), math.exp(log_tempo), math.exp(log_stride))

    def scaled(self, intensity: float) -> "StyleLayer":
        """The layer at ``intensity`` (0: no change, 1: itself)."""
        w = float(intensity)
        return StyleLayer(self.rotations * w, self.hinges * w, self.height * w,
                          self.tempo ** w, self.stride ** w)

    def lerp(self, other: "StyleLayer", fraction: float) -> "StyleLayer":
        """Linear in the layer vector (offsets linear, tempo and stride geometric)."""
        mine, theirs = self.to_vector(), other.to_vector()
        return StyleLayer.from_vector(mine + (theirs - mine) * float(fraction), self.harmonics)

    def offsets(self, phase: np.ndarray | None, num_frames: int | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """Rotation offsets (F, 9, 3) and hinge offsets (F, 4) at each frame's ``phase``
        (F,); without a phase (a motion that does not step) the phase-independent part,
        for ``num_frames`` frames."""
        if phase is None:
            count = 1 if num_frames is None else int(num_frames)
            return (np.broadcast_to(self.rotations[0], (count,) + self.rotations.shape[1:]).copy(),
                    np.broadcast_to(self.hinges[0], (count,) + self.hinges.shape[1:]).copy())
        basis = fourier_basis(phase, self.harmonics)
        return (np.einsum("ft,tcj->fcj", basis, self.rotations),
                np.einsum("ft,th->fh", basis, self.hinges))


# ------------------------------------------------------------------ model
@dataclass(frozen=True, eq=False)
class ContentModel:
    """PAD -> layer vector for one content: Gaussian-kernel ridge weights over labels, in two
    stages: a smooth *trend* (a wide kernel, or none) and the *detail* that brings each
    labelled emotion back to its own layer (a narrow kernel fitted to what the trend leaves).
    Far from every label both fade to no change."""

    pads: np.ndarray
    """(M, 3) the labelled emotions' PAD (Neutral among them, with a zero layer)."""
    weights: np.ndarray
    """(M, D) dual coefficients alpha of the detail stage."""
    gamma: float
    """Detail kernel width, 1 / PAD units squared."""
    lower: np.ndarray
    """(D,) smallest value of each parameter over the labelled layers (and zero)."""
    upper: np.ndarray
    """(D,) largest."""
    neutral_speed: float
    """m/s, mean root speed of the content's neutral clips (for blending contents)."""
    layers: np.ndarray
    """(M, D) the labelled emotions' own layers (what the weights were fitted to)."""
    alpha: float
    """The ridge the detail weights were fitted with."""
    names: tuple[str, ...]
    """(M,) the labelled emotions, in :attr:`pads` order."""
    trend_gamma: float = 0.0
    """Trend kernel width (0: no trend stage)."""
    trend_alpha: float = 0.0
    """The ridge the trend weights were fitted with."""
    trend_weights: np.ndarray | None = None
    """(M, D) dual coefficients of the trend stage (None: none)."""

    @classmethod
    def fit(cls, pads: np.ndarray, layers: np.ndarray, gamma: float, alpha: float,
            lower: np.ndarray, upper: np.ndarray, neutral_speed: float, names: tuple[str, ...],
            trend_gamma: float = 0.0, trend_alpha: float = 0.0) -> "ContentModel":
        """Both stages fitted to ``layers`` (M, D) at ``pads`` (M, 3)."""
        pads, layers = np.asarray(pads, dtype=float), np.asarray(layers, dtype=float)
        trend = None
        detail_targets = layers
        if trend_gamma > 0.0:
            trend = fit_kernel_ridge(pads, layers, trend_gamma, trend_alpha)
            detail_targets = layers - kernel(pads, pads, trend_gamma) @ trend
        weights = fit_kernel_ridge(pads, detail_targets, gamma, alpha)
        return cls(pads, weights, float(gamma), lower, upper, neutral_speed, layers, float(alpha),
                   tuple(names), float(trend_gamma), float(trend_alpha), trend)

    def without(self, name: str) -> "ContentModel":
        """The same regression fitted without the labelled emotion ``name`` (its PAD left
        to the others: the generalisation test)."""
        keep = np.array([n != name for n in self.names])
        return ContentModel.fit(self.pads[keep], self.layers[keep], self.gamma, self.alpha,
                                self.lower, self.upper, self.neutral_speed,
                                tuple(n for n in self.names if n != name),
                                self.trend_gamma, self.trend_alpha)

    def predict(self, pad: np.ndarray) -> np.ndarray:
        """(D,) unclamped layer vector at ``pad`` (3,)."""
        pad = np.asarray(pad, dtype=float)[None]
        vector = kernel(pad, self.pads, self.gamma)[0] @ self.weights
        if self.trend_weights is not None:
            vector = vector + kernel(pad, self.pads, self.trend_gamma)[0] @ self.trend_weights
        return vector


def kernel(a: np.ndarray, b: np.ndarray, gamma: float) -> np.ndarray:
    """Gaussian kernel matrix (len(a), len(b)) of PAD points a (N, 3) and b (M, 3)."""
    distance = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
    return np.exp(-gamma * distance)


def fit_kernel_ridge(pads: np.ndarray, targets: np.ndarray, gamma: float, alpha: float
                     ) -> np.ndarray:
    """Dual weights (M, D) of the Gaussian-kernel ridge regression (no intercept: far from
    every label it fades to zero)."""
    gram = kernel(pads, pads, gamma)
    return np.linalg.solve(gram + alpha * np.eye(gram.shape[0]), targets)


@dataclass(frozen=True, eq=False)
class StyleModel:
    """The trained style method: one :class:`ContentModel` per content (module docs)."""

    harmonics: int
    contents: Mapping[str, ContentModel]
    manifest: dict

    def without(self, name: str) -> "StyleModel":
        """Every content's regression refitted without the labelled emotion ``name``."""
        return StyleModel(self.harmonics, {content: model.without(name) if name in model.names
                                           else model for content, model in self.contents.items()},
                          self.manifest)

    def content_weights(self, speed: float) -> dict[str, float]:
        """How much of each content's layer a baseline of root ``speed`` m/s gets: linear
        in speed between the neutral walk's and the neutral run's speeds, clamped."""
        if set(self.contents) != {"walk", "run"}:
            return {name: 1.0 / len(self.contents) for name in self.contents}
        walk, run = self.contents["walk"].neutral_speed, self.contents["run"].neutral_speed
        share = float(np.clip((speed - walk) / max(run - walk, 1e-6), 0.0, 1.0))
        return {"walk": 1.0 - share, "run": share}

    def _vector(self, pad, speed: float) -> tuple[np.ndarray, int]:
        vector = np.zeros(StyleLayer.vector_size(self.harmonics))
        clamped = 0
        for name, weight in self.content_weights(speed).items():
            if weight == 0.0:
                continue
            model = self.contents[name]
            raw = model.predict(pad)
            bounded = np.clip(raw, model.lower, model.upper)
            clamped += int(np.sum(np.abs(raw - bounded) > 1e-9))
            vector += weight * bounded
        return vector, clamped

    def layer(self, pad, speed: float, baseline_pad=None) -> tuple[StyleLayer, str | None]:
        """The layer for ``pad`` (3,) on a baseline moving at ``speed`` m/s, and a note when
        a parameter was clamped to the labelled range (None otherwise).

        ``baseline_pad``: what the baseline already expresses (None: neutral); its own
        layer is taken away first, so a sad walk asked to be confident loses its sadness
        (layer vectors subtract: offsets differ, tempo and stride divide)."""
        vector, clamped = self._vector(pad, speed)
        if baseline_pad is not None:
            source, more = self._vector(baseline_pad, speed)
            vector, clamped = vector - source, clamped + more
        note = None if clamped == 0 else (
            f"{clamped} style parameters clamped to the range of the labelled styles "
            "(a PAD beyond the presets)")
        return StyleLayer.from_vector(vector, self.harmonics), note


def save_style_model(folder: str | os.PathLike, harmonics: int,
                     contents: Mapping[str, ContentModel], *, config: Mapping, metrics: Mapping,
                     data: Mapping, extra: Mapping | None = None) -> dict:
    """Write a style model folder (``style_layers.npz`` and manifest); returns the manifest."""
    from eemc import artifacts

    arrays = {}
    for name, model in contents.items():
        arrays.update({f"{name}_pads": model.pads, f"{name}_weights": model.weights,
                       f"{name}_lower": model.lower, f"{name}_upper": model.upper,
                       f"{name}_layers": model.layers,
                       f"{name}_scalars": np.array([model.gamma, model.neutral_speed, model.alpha]),
                       f"{name}_trend_scalars": np.array([model.trend_gamma, model.trend_alpha]),
                       f"{name}_trend_weights": (np.zeros_like(model.weights)
                                                 if model.trend_weights is None
                                                 else model.trend_weights)})
    with artifacts.ArtifactWriter(folder) as writer:
        writer.save_npz(MODEL_FILE, **arrays)
        labels = {"inputs": ["pleasure", "arousal", "dominance"], "input_range": [-1.0, 1.0],
                  "contents": list(contents), "harmonics": int(harmonics),
                  "rotation_channels": list(ROTATION_CHANNELS),
                  "hinge_channels": list(hum.HINGE_JOINTS),
                  "parameters": list(PARAMETER_LABELS), "model": MODEL_FILE,
                  "emotions": {name: list(model.names) for name, model in contents.items()}}
        return writer.write_manifest(kind=MODEL_KIND, feature_names=[], labels=labels,
                                     config=config, data=data, metrics=metrics, extra=extra)


def load_style_model(folder: str | os.PathLike = DEFAULT_MODEL_DIR) -> StyleModel:
    """Load and verify a style model folder.

    Raises:
        InputError: a missing or corrupted folder, or one of another kind.
    """
    from eemc import artifacts

    artifact = artifacts.load_artifact(folder, kind=MODEL_KIND)
    labels = artifact.manifest["labels"]
    try:
        harmonics = int(labels["harmonics"])
        arrays = artifact.load_npz(labels["model"])
        size = StyleLayer.vector_size(harmonics)
        contents = {}
        for name in labels["contents"]:
            gamma, speed, alpha = (float(v) for v in arrays[f"{name}_scalars"])
            # A model from before the trend stage has none (its files lack the arrays).
            trend_gamma, trend_alpha = (
                (float(v) for v in arrays[f"{name}_trend_scalars"])
                if f"{name}_trend_scalars" in arrays else (0.0, 0.0))
            trend = arrays[f"{name}_trend_weights"] if trend_gamma > 0.0 else None
            model = ContentModel(arrays[f"{name}_pads"], arrays[f"{name}_weights"], gamma,
                                 arrays[f"{name}_lower"], arrays[f"{name}_upper"], speed,
                                 arrays[f"{name}_layers"], alpha,
                                 tuple(labels["emotions"][name]), trend_gamma, trend_alpha, trend)
            if (model.pads.ndim != 2 or model.pads.shape[1] != 3
                    or model.weights.shape != (model.pads.shape[0], size)
                    or model.layers.shape != model.weights.shape
                    or len(model.names) != model.pads.shape[0]
                    or model.lower.shape != (size,) or model.upper.shape != (size,)
                    or (model.trend_weights is not None
                        and model.trend_weights.shape != model.weights.shape)):
                raise ValueError(f"arrays of content {name!r} have the wrong shapes")
            contents[name] = model
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"not a valid style model ({exc})", Path(folder) / MODEL_FILE) from None
    if not contents:
        raise InputError("a style model needs at least one content", Path(folder))
    return StyleModel(harmonics, contents, artifact.manifest)


def as_style_model(source: "StyleModel | str | os.PathLike | None") -> StyleModel:
    """``source`` itself when it is a loaded model, else the model in that folder
    (None: the shipped ``models/style``)."""
    if isinstance(source, StyleModel):
        return source
    return load_style_model(DEFAULT_MODEL_DIR if source is None else source)

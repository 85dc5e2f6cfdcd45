"""Pace: the tempo rule (a time warp) and the stride rule (longer or shorter steps).

The six posture rules (:mod:`eemc.synthesis.rules`) cannot change how fast a
character walks.  Real people walk the same route slower, with shorter steps,
when sad or tired, and faster, with longer steps, when angry or happy; the
LMA features that measure it (the stride f4, the speeds and accelerations
f16-f25) are those the classifier leans on most for arousal.  Two more rules
make the pace free while keeping the *route*:

- **tempo** k (cadence multiple): the whole edit plays k times as fast; its
  duration is the baseline's divided by k (:func:`retime`).  Speeds scale by
  about k, accelerations by about k^2.
- **stride** s (step-length multiple): the root advances s times as far per
  step along the baseline's route, and every foot's offset from the root along
  the direction of travel swings s times as wide about its mean over a gait
  cycle, so a planted foot stays planted (during a stance the root moves s
  times as far and the foot's offset shrinks s times as fast: they cancel).
  The same steps, in the same order, cover s times the distance
  (:func:`stride_layout`).

Conventions: metres, seconds, radians; Y up; the ground plane is (x, z), and
2-D ground vectors below are (x, z).  The *route* is the root's ground path
averaged over about one gait cycle (the sway of the pelvis removed), the
*travel frame* of a frame is its route tangent t and the ground normal n
(t rotated +90 degrees about Y).  For a looping clip the route repeats shifted
by the loop's displacement, so a stride-scaled loop is still seamless.  A
clip on a curved route keeps its curve: the root is placed at s times its arc
length on the same curve and the body turned by the route's heading there.

Coefficients: k and s are fitted by SciPy's Powell method on the Effort
features (:data:`PACE_FEATURES`) as Eq. 4.1 fits the posture rules, but
*closed-loop through a linearisation*: how the baseline's own features respond
to a tempo and a stride change is measured once per baseline on two probe
edits (:func:`measure_sensitivities`: f_i(k, s) ~ f_i k^a_i s^b_i), and Powell
minimises the squared log-ratio between that model and the generated target.
The thesis's Eq. 4.1 is open-loop (it assumes each feature scales with its
coefficient); a time warp scales accelerations with k^2 and leaves distances
alone, which only a measurement of the actual edit gets right.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from eemc.errors import InputError
from eemc.lma import FEATURE_INDEX, LMAConfig, extract_lma_features
from eemc.motion import Motion
from eemc.rotations import windowed_mean

PACE_FEATURES: tuple[str, ...] = (
    "max_stride_length",
    "l_hand_speed", "r_hand_speed", "l_foot_speed", "r_foot_speed", "neck_speed",
    "l_hand_acceleration_magnitude", "r_hand_acceleration_magnitude",
    "l_foot_acceleration_magnitude", "r_foot_acceleration_magnitude",
    "neck_acceleration_magnitude",
)
"""The Effort features (and the stride) the tempo and stride rules are fitted on."""

_PACE_COLUMNS = np.array([FEATURE_INDEX[name] for name in PACE_FEATURES])


@dataclass(frozen=True)
class PaceConfig:
    """Settings of the tempo and stride rules; part of :class:`SynthesisConfig`."""

    enabled: bool = True
    """False: keep the baseline's clock, route and steps (the round-one behaviour)."""
    tempo_bounds: tuple[float, float] = (0.6, 1.6)
    """Bounds of the tempo factor k.  At 0.6 a 1.1 s walk cycle takes 1.8 s (a slow,
    heavy walk); at 1.6 it takes 0.7 s (a brisk march); beyond, a walk stops reading as one."""
    stride_bounds: tuple[float, float] = (0.7, 1.3)
    """Bounds of the stride factor s: at 1.3 a walk's 0.65 m step becomes 0.85 m, which the
    legs still reach with the pelvis lowered by a few centimetres (:func:`rules.max_pelvis_raise`)."""
    probe_factor: float = 1.25
    """Tempo and stride of the two probe edits that measure the features' response."""
    route_window_seconds: float = 1.0
    """Time the route and the feet's mean offsets are averaged over (about a gait cycle)."""
    def __post_init__(self) -> None:
        for name in ("tempo_bounds", "stride_bounds"):
            low, high = (float(v) for v in getattr(self, name))
            if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low <= 1.0 <= high):
                raise ValueError(f"PaceConfig.{name} must satisfy 0 < low <= 1 <= high")
            object.__setattr__(self, name, (low, high))
        if not (math.isfinite(self.probe_factor) and self.probe_factor > 1.0):
            raise ValueError("PaceConfig.probe_factor must be > 1")
        if not (math.isfinite(self.route_window_seconds) and self.route_window_seconds > 0):
            raise ValueError("PaceConfig.route_window_seconds must be > 0")


@dataclass(frozen=True)
class PaceFactors:
    """Tempo k and stride s of an edit (1.0 = the baseline's)."""

    tempo: float = 1.0
    stride: float = 1.0

    def __post_init__(self) -> None:
        for value in (self.tempo, self.stride):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"pace factors must be finite and > 0, not {self}")

    def scaled(self, intensity: float) -> "PaceFactors":
        """The factors at ``intensity`` (0: 1.0, 1: these), geometric in between."""
        return PaceFactors(self.tempo ** intensity, self.stride ** intensity)

    def lerp_log(self, other: "PaceFactors", fraction: float) -> "PaceFactors":
        """``fraction`` (0..1) of the way to ``other``, geometrically (for cross-fades)."""
        mix = lambda a, b: math.exp(math.log(a) + (math.log(b) - math.log(a)) * fraction)
        return PaceFactors(mix(self.tempo, other.tempo), mix(self.stride, other.stride))


# ------------------------------------------------------------------ gait
class Gait(NamedTuple):
    """What the stride rule reads of a baseline, per frame F (ground vectors (x, z))."""

    has_steps: bool
    """Some foot lifts and lands again (a step); False for a dance or a T-pose."""
    route: np.ndarray
    """(F, 2) the root's ground path averaged over ``route_window_seconds``, metres."""
    arc: np.ndarray
    """(F,) arc length along :attr:`route` from frame 0, metres (non-decreasing)."""
    tangents: np.ndarray
    """(F, 2) unit direction of travel (the route's tangent; the heading where it stands still)."""
    sway: np.ndarray
    """(F, 2) the root's offset from the route in the travel frame (along t, along n)."""
    feet: np.ndarray
    """(F, 2, 2) left and right ankle offsets from the root in the travel frame."""
    feet_mean: np.ndarray
    """(F, 2) the ankles' along-t offsets averaged over the route window."""
    loop_shift: np.ndarray
    """(2,) the loop's ground displacement (zeros for a clip that does not loop)."""


def _to_travel(vectors: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """Ground vectors (F, ..., 2) in the travel frames (F, 2): (along t, along n)."""
    t = tangents.reshape(tangents.shape[0], *([1] * (vectors.ndim - 2)), 2)
    n = np.stack([-t[..., 1], t[..., 0]], axis=-1)
    return np.stack([np.sum(vectors * t, -1), np.sum(vectors * n, -1)], axis=-1)


def _from_travel(local: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_to_travel`."""
    t = tangents.reshape(tangents.shape[0], *([1] * (local.ndim - 2)), 2)
    n = np.stack([-t[..., 1], t[..., 0]], axis=-1)
    return local[..., :1] * t + local[..., 1:] * n


def has_steps(planted: np.ndarray) -> bool:
    """True when some foot of ``planted`` (F, 2) bool lifts and later lands (one full step)."""
    planted = np.asarray(planted, dtype=bool)
    for foot in planted.T:
        lifts = np.flatnonzero(foot[:-1] & ~foot[1:])
        lands = np.flatnonzero(~foot[:-1] & foot[1:])
        if lifts.size and lands.size and lands.max() > lifts.min():
            return True
    return False


def analyse_gait(motion: Motion, headings: np.ndarray, planted: np.ndarray,
                 foot_positions: np.ndarray, window: float) -> Gait:
    """The route, travel frames and foot offsets of a baseline (see :class:`Gait`).

    Args:
        headings: (F,) smoothed heading angles, radians (the travel direction where the
            route stands still).
        planted: (F, 2) bool contacts.
        foot_positions: (F, 2, 3) ankle positions, world metres.
    """
    times = motion.frame_times
    root = motion.root_positions[:, [0, 2]]
    shift = root[-1] - root[0] if motion.loop else np.zeros(2)
    route = windowed_mean(root, times, window, motion.loop, shift)
    if motion.loop:   # exactly periodic: the last frame is the first one cycle on
        route[-1] = route[0] + shift
    # Travel direction: the route's displacement over the window (central).
    ahead = np.gradient(route, axis=0) if motion.num_frames > 1 else np.zeros_like(route)
    length = np.linalg.norm(ahead, axis=-1)
    forward = np.stack([np.cos(headings), -np.sin(headings)], axis=-1)   # heading -> (x, z)
    moving = length > 0.05 * np.maximum(motion.frame_durations, 1e-3)   # faster than 5 cm/s
    tangents = np.where(moving[:, None], ahead / np.maximum(length, 1e-12)[:, None], forward)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=-1))])
    sway = _to_travel((root - route)[:, None], tangents)[:, 0]
    feet = _to_travel(foot_positions[..., [0, 2]] - root[:, None], tangents)
    feet_mean = windowed_mean(feet[..., 0], times, window, motion.loop)
    return Gait(has_steps=has_steps(planted), route=route, arc=arc, tangents=tangents, sway=sway,
                feet=feet, feet_mean=feet_mean, loop_shift=shift)


def _route_at(gait: Gait, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Route points (F, 2) and tangents (F, 2) at arc lengths ``lengths`` (F,) metres.

    Beyond the route's end a looping route repeats shifted by its displacement, any
    other continues straight along its last tangent.
    """
    total = float(gait.arc[-1])
    if total <= 1e-9:
        return np.broadcast_to(gait.route[0], (lengths.shape[0], 2)).copy(), \
            np.broadcast_to(gait.tangents[0], (lengths.shape[0], 2)).copy()
    looping = bool(np.any(gait.loop_shift != 0.0))
    if looping:
        cycles = np.floor(lengths / total)
        inside = lengths - cycles * total
        extra = cycles[:, None] * gait.loop_shift
    else:
        inside = np.minimum(lengths, total)
        extra = (np.maximum(lengths - total, 0.0))[:, None] * gait.tangents[-1]
    points = np.stack([np.interp(inside, gait.arc, gait.route[:, i]) for i in range(2)], -1)
    angles = np.unwrap(np.arctan2(gait.tangents[:, 1], gait.tangents[:, 0]))
    angle = np.interp(inside, gait.arc, angles)
    return points + extra, np.stack([np.cos(angle), np.sin(angle)], axis=-1)


class StrideLayout(NamedTuple):
    """Where the stride rule puts the root and the feet in every frame (F)."""

    root: np.ndarray
    """(F, 2) root ground positions, metres."""
    turn: np.ndarray
    """(F,) yaw, radians about +Y, by which the body turns to follow the route's curve."""
    feet: np.ndarray
    """(F, 2, 2) left and right ankle ground positions, metres."""


def stride_layout(gait: Gait, stride: float) -> StrideLayout:
    """Root and ankle ground positions with every step ``stride`` times as long.

    The root goes to ``stride`` times its arc length on the same route (its sway along
    the route scaled with it, its sideways sway kept); each ankle's offset from the
    root along the direction of travel swings ``stride`` times as wide about its
    mean over the route window; sideways offsets are kept.  ``stride = 1`` gives the
    baseline's own positions (to rounding).
    """
    points, tangents = _route_at(gait, stride * gait.arc)
    sway = gait.sway * np.array([stride, 1.0])
    root = points + _from_travel(sway[:, None], tangents)[:, 0]
    feet = np.array(gait.feet)
    mean = gait.feet_mean
    feet[..., 0] = mean + stride * (feet[..., 0] - mean)
    feet = root[:, None] + _from_travel(feet, tangents)
    base_angle = np.arctan2(gait.tangents[:, 1], gait.tangents[:, 0])
    new_angle = np.arctan2(tangents[:, 1], tangents[:, 0])
    # Ground (x, z) angles turn the other way from yaw about +Y.
    turn = -np.angle(np.exp(1j * (new_angle - base_angle)))
    return StrideLayout(root=root, turn=turn, feet=feet)


# ----------------------------------------------------------------- tempo
def tempo_of(baseline: Motion, edited: Motion) -> float:
    """How many times as fast as ``baseline`` an edit of it plays (baseline duration /
    edited duration; 1 where either lasts no time)."""
    if baseline.duration <= 0 or edited.duration <= 0:
        return 1.0
    return baseline.duration / edited.duration


def retime(motion: Motion, tempo: float) -> Motion:
    """``motion`` played ``tempo`` times as fast, resampled near its own frame rate.

    The first and the last frame are kept exactly (so a loop stays seamless); the frame
    duration is the new duration divided into a whole number of frames, as close to
    1/fps as that allows.  ``tempo = 1`` returns ``motion`` itself.
    """
    if tempo == 1.0:
        return motion
    if not (math.isfinite(tempo) and tempo > 0):
        raise ValueError(f"tempo must be finite and > 0, not {tempo}")
    duration = motion.duration / tempo
    count = max(int(round(duration * motion.fps)), 1) + 1
    sampled = motion.sample(np.linspace(0.0, motion.duration, count))
    step = duration / (count - 1)
    durations = np.full(count, step)
    durations[-1] = motion.frame_durations[-1] / tempo if motion.frame_durations[-1] > 0 else 0.0
    return sampled.replace(frame_durations=durations, loop=motion.loop)


# ------------------------------------------------------------- fitting
class Sensitivities(NamedTuple):
    """How the baseline's mean features respond to pace: f_i(k, s) ~ f_i k^tempo_i s^stride_i."""

    tempo: np.ndarray
    """(25,) exponents for the tempo."""
    stride: np.ndarray
    """(25,) exponents for the stride."""

    def scale(self, features: np.ndarray, factors: PaceFactors) -> np.ndarray:
        """Features (..., 25) as the model predicts them after ``factors``."""
        return features * factors.tempo ** self.tempo * factors.stride ** self.stride


def _exponents(base: np.ndarray, probe: np.ndarray, factor: float) -> np.ndarray:
    ratio = np.maximum(probe, 1e-12) / np.maximum(base, 1e-12)
    return np.log(ratio) / math.log(factor)


def measure_sensitivities(base_features: np.ndarray, tempo_probe: Motion, stride_probe: Motion,
                          lma_config: LMAConfig, factor: float) -> Sensitivities:
    """Exponents (25,) from two probe edits (tempo ``factor``, stride ``factor``).

    ``base_features`` (N, 25) are the baseline's; a probe too short for one feature
    window counts as no response (exponent 0).
    """
    base = np.asarray(base_features, dtype=float).mean(axis=0)
    result = []
    for probe in (tempo_probe, stride_probe):
        features = extract_lma_features(probe, lma_config)
        result.append(_exponents(base, features.mean(axis=0), factor) if features.shape[0]
                      else np.zeros_like(base))
    return Sensitivities(*result)


def fit_pace(generated: np.ndarray, baseline_features: np.ndarray, sensitivities: Sensitivities,
             config: PaceConfig = PaceConfig()) -> PaceFactors:
    """Tempo and stride minimising sum_i (log(fhat_i / m_i) - a_i log k - b_i log s)^2 over
    :data:`PACE_FEATURES` (m the baseline's mean features), by bounded Powell started at
    the least-squares answer.

    A target equal to the baseline's mean asks for exactly (1, 1).
    """
    from scipy.optimize import minimize

    mean = np.maximum(np.asarray(baseline_features, dtype=float).mean(axis=0), 1e-12)
    wanted = np.log(np.maximum(np.asarray(generated, dtype=float), 1e-12) / mean)[_PACE_COLUMNS]
    a, b = sensitivities.tempo[_PACE_COLUMNS], sensitivities.stride[_PACE_COLUMNS]
    bounds = [tuple(math.log(v) for v in config.tempo_bounds),
              tuple(math.log(v) for v in config.stride_bounds)]

    def objective(x: np.ndarray) -> float:
        residual = wanted - a * x[0] - b * x[1]
        return float(residual @ residual)

    if np.allclose(wanted, 0.0):
        return PaceFactors()
    lower, upper = [lo for lo, _ in bounds], [hi for _, hi in bounds]
    # Started at the unbounded least-squares answer (clipped into the bounds), Powell only has
    # to settle the bounds: the two directions are strongly correlated (speeds grow with both
    # k and s), which from (1, 1) takes it hundreds of line searches to resolve.
    start = np.clip(np.linalg.lstsq(np.stack([a, b], axis=1), wanted, rcond=None)[0], lower, upper)
    result = minimize(objective, x0=start, method="Powell", bounds=bounds,
                      options={"xtol": 1e-9, "ftol": 1e-13})
    x = np.clip(result.x, lower, upper)
    return PaceFactors(float(math.exp(x[0])), float(math.exp(x[1])))


def split_parameters(theta: np.ndarray, coefficients_type, with_pace: bool):
    """The response fit's parameters ``theta`` (P,: log tempo, log stride when
    ``with_pace``, then the rule coefficients) as (:class:`PaceFactors`, an instance of
    ``coefficients_type``, the rule set's coefficient dataclass)."""
    if not with_pace:
        return PaceFactors(), coefficients_type.from_array(theta)
    return (PaceFactors(float(math.exp(theta[0])), float(math.exp(theta[1]))),
            coefficients_type.from_array(theta[2:]))


def check_gait_length(motion: Motion, planted: np.ndarray, path=None) -> None:
    """Raise InputError for a clip whose feet change contact but that holds no full step."""
    changes = np.any(np.diff(np.asarray(planted, dtype=int), axis=0) != 0)
    if changes and not has_steps(planted):
        raise InputError(f"the motion ({motion.num_frames} frames, {motion.duration:.2f} s) is too "
                         "short for one gait cycle: no foot lifts and lands again", path)

"""The motion synthesizer: a baseline motion and a target emotion in, the same motion
performed with that emotion out (thesis §4.3.2-4.3.3, §5.5-5.6, Fig. 4.5).

Pipeline of one request (:meth:`Synthesizer.synthesize`, kinematic batch mode)::

    baseline LMA feature sets (recorded once per baseline, eemc.lma)
    target PAD --generator--> 25 LMA features                    (thesis §4.3.1)
    Powell on the Effort features -> tempo k and stride s         (pace.py)
    Eq. 4.1 by Powell -> rule coefficients c1 ... c6, against the
        baseline's features as they will be after k and s         (coefficients.py)
    rules g1-g6 on every keyframe, in its heading frame           (rules.py)
    PyBullet IK of all keyframes as one batch, then neck tilt     (ik.py)
    edit offsets interpolated (slerp) to the frames in between    (thesis §4.3.2)
    intensity: offsets scaled towards the baseline                (thesis §7.2)
    stride: root s times as far along the same route, steps wider (pace.py)
    feet: each ankle put on its rule target in every frame        (feet.py)
    tempo: the whole edit played k times as fast                  (pace.py)

In-between frames get the *offsets* of their neighbouring keyframes (the
rotation taking the baseline joint to the edited one, and the root's move),
not the keyframes' absolute poses, so they keep the baseline's own detail.

Per-frame mode (:class:`FrameSynthesizer`) runs the same rules and IK on one
pose at a time, for characters whose poses come from a policy, and
cross-fades between targets.  :func:`crossfade` does the same between two
edited clips of one baseline in kinematic mode.

Glossary: F frames, K keyframes; heading frame as in :mod:`eemc.rotations`;
``pad`` (3,) Pleasure, Arousal, Dominance in [-1, 1]; ``intensity`` in [0, 1]
(0 = the baseline, 1 = the full edit).
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, NamedTuple

import numpy as np

from eemc import generators
from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.files import atomic_write
from eemc.lma import (LMAConfig, NUM_FEATURES, check_long_enough, extract_lma_features,
                      validate_pad)
from eemc.motion import Motion
from eemc.synthesis import feet as feet_ik
from eemc.synthesis import pace as pace_rules
from eemc.synthesis import style as style_layers
from eemc.synthesis.pace import PaceConfig, PaceFactors
from eemc.synthesis.coefficients import DEFAULT_BOUNDS, fit_coefficients
from eemc.synthesis.ik import IKConfig, IKSolver, lowest_sole_heights
from eemc.synthesis.rules import (ArmAngles, BodyStats, NeckEdit, RuleCoefficients, RuleConfig,
                                  RulePose, RuleTargets, calibrate_arms,
                                  apply_rules, body_stats, forward_kinematics, g5_feet_offsets,
                                  leg_length,
                                  from_heading_frame, max_pelvis_raise, multiply, rotate,
                                  rule_pose, smoothed_headings)

GENERATOR_METHODS: tuple[str, ...] = generators.METHODS
"""PAD -> LMA generators (thesis §4.3.1) that drive the rules: the autoencoder approach and
the direct regressors."""
STYLE_METHOD = "style"
"""The learned style layers (:mod:`eemc.synthesis.style`): no LMA target, no rules."""
METHODS: tuple[str, ...] = GENERATOR_METHODS + (STYLE_METHOD,)
"""Every synthesis method."""

Generator = Callable[[tuple[float, float, float], str], np.ndarray]
"""``generator(pad, method) -> (25,)`` LMA features for a PAD target."""


# ------------------------------------------------------------------ config
@dataclass(frozen=True)
class StyleConfig:
    """Limits of the style method (the learned layers' own tempo and stride, clamped)."""

    tempo_bounds: tuple[float, float] = (0.5, 2.0)
    """The labelled layers span 0.67 (sad, proud walks) to 1.33 (angry walk)."""
    stride_bounds: tuple[float, float] = (0.45, 1.6)
    """They span 0.49 (afraid walk) to 1.19; a step half as long is still a step."""
    max_foot_offset: float = 0.06
    """Metres a foot may move sideways from the baseline's footprint (the giant walk's
    legs ask for up to 18 cm, which the humanoid's legs cannot reach without the feet
    slipping); g5's largest is 0.1."""

    def __post_init__(self) -> None:
        for name in ("tempo_bounds", "stride_bounds"):
            low, high = (float(v) for v in getattr(self, name))
            if not (0.0 < low <= 1.0 <= high and math.isfinite(high)):
                raise ValueError(f"StyleConfig.{name} must satisfy 0 < low <= 1 <= high")
            object.__setattr__(self, name, (low, high))
        if not (math.isfinite(self.max_foot_offset) and self.max_foot_offset >= 0):
            raise ValueError("StyleConfig.max_foot_offset must be a finite number >= 0")


@dataclass(frozen=True)
class SynthesisConfig:
    """Settings of the synthesizer; saved as JSON next to what it produces."""

    keyframe_step: int = 5
    """Frames between edited keyframes (the Bandai keyframe interval at 30 fps); the
    last frame is always a keyframe too."""
    coefficient_bounds: tuple[float, float] = DEFAULT_BOUNDS
    """Bounds of every rule coefficient in the Powell fit (see coefficients.py)."""
    relative_coefficients: bool = True
    """Divide each Eq. 4.1 coefficient by the baseline's own, so that a target equal to the
    baseline asks for no change (coefficients.py, "Relative coefficients"); False: Eq. 4.1's
    minimiser as the thesis writes it."""
    heading_window_seconds: float = 1.0
    """Time the heading frame is averaged over (about one gait cycle of a walk)."""
    crossfade_seconds: float = 0.5
    """Time a change of target (or intensity) takes to blend in."""
    foot_follow_speed: float = 0.5
    """m/s: how fast a lifted foot may move to a new sideways offset (a planted one holds)."""
    rules: RuleConfig = field(default_factory=RuleConfig)
    """Gains and limits of the six rules."""
    pace: PaceConfig = field(default_factory=PaceConfig)
    """The tempo and stride rules (pace.py)."""
    style: "StyleConfig" = field(default_factory=lambda: StyleConfig())
    """The style method's limits."""
    ik: IKConfig = field(default_factory=IKConfig)
    """The PyBullet IK solver's settings (its ``foot_contact_height`` also says which
    feet are planted for the rules and the foot lock)."""

    def __post_init__(self) -> None:
        if int(self.keyframe_step) != self.keyframe_step or self.keyframe_step < 1:
            raise ValueError(f"keyframe_step must be a whole number >= 1, not {self.keyframe_step}")
        low, high = (float(v) for v in self.coefficient_bounds)
        if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low <= 1.0 <= high):
            raise ValueError(f"coefficient_bounds must satisfy 0 < low <= 1 <= high, "
                             f"not {self.coefficient_bounds}")
        object.__setattr__(self, "coefficient_bounds", (low, high))
        for name in ("heading_window_seconds", "crossfade_seconds", "foot_follow_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"SynthesisConfig.{name} must be a finite number >= 0")

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["coefficient_bounds"] = list(self.coefficient_bounds)
        for part in ("pace", "style"):
            for name in ("tempo_bounds", "stride_bounds"):
                data[part][name] = list(data[part][name])
        return data

    @classmethod
    def from_dict(cls, data: Mapping) -> "SynthesisConfig":
        data = dict(data)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown SynthesisConfig fields: {sorted(unknown)}")
        if "rules" in data:
            data["rules"] = RuleConfig(**data["rules"])
        if "ik" in data:
            data["ik"] = IKConfig(**data["ik"])
        if "pace" in data:
            pace = dict(data["pace"])
            for name in ("tempo_bounds", "stride_bounds"):
                if name in pace:
                    pace[name] = tuple(pace[name])
            data["pace"] = PaceConfig(**pace)
        if "style" in data:
            data["style"] = StyleConfig(**{name: tuple(value) if isinstance(value, list) else value
                                           for name, value in data["style"].items()})
        if "coefficient_bounds" in data:
            data["coefficient_bounds"] = tuple(data["coefficient_bounds"])
        return cls(**data)


# ----------------------------------------------------------------- inputs
def check_method(method: str) -> str:
    """``method`` if it is a synthesis method (:data:`METHODS`); else InputError."""
    return generators.check_method(method, METHODS, "synthesis method")


def check_intensity(intensity) -> float:
    try:
        value = float(intensity)
    except (TypeError, ValueError):
        raise InputError(f"intensity must be a number in [0, 1], not {intensity!r}") from None
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise InputError(f"intensity must be in [0, 1], not {intensity!r}")
    return value


class ModelGenerator:
    """The trained PAD -> LMA generators (:mod:`eemc.generators`) as a synthesizer generator.

    ``generator(pad, method)`` gives the 25 features; :meth:`lma_config` the
    :class:`eemc.lma.LMAConfig` the generator's training features were extracted with
    (its manifest's ``extra.lma_config``): the baseline's feature sets must be extracted
    the same way for Eq. 4.1 to compare like with like (a 15-frame window's maximum
    hand distance is larger than a 5-frame window's).  Models load on first use.
    """

    def __init__(self, folder: str | os.PathLike | None = None):
        self.folder = folder
        self._models: dict = {}

    def _model(self, method: str):
        if method not in self._models:
            from eemc import generators

            folder = generators.DEFAULT_MODEL_DIR if self.folder is None else self.folder
            self._models[method] = generators.load_generator(method, folder)
        return self._models[method]

    def __call__(self, pad: tuple[float, float, float], method: str) -> np.ndarray:
        return np.asarray(self._model(method).generate(np.asarray(pad, dtype=float)), dtype=float)

    def lma_config(self, method: str) -> LMAConfig:
        return LMAConfig.from_manifest(self._model(method).manifest, f"the {method} generator")


_SHIPPED = ModelGenerator()


def _shipped_generator(pad: tuple[float, float, float], method: str) -> np.ndarray:
    """The shipped PAD -> LMA generators (``models/generators``)."""
    return _SHIPPED(pad, method)


default_generator: Generator = _shipped_generator
"""What a synthesizer built without a generator uses (looked up when it is built, so a
test may replace it with a stub)."""


def generator_lma_config(generator: Generator, method: str) -> LMAConfig:
    """The LMA extraction settings that match ``generator``'s features.

    In order: the generator's own ``lma_config(method)`` (:class:`ModelGenerator`);
    the ``extra.lma_config`` of its ``manifest`` (an :class:`eemc.generators.Generator`);
    for a plain function, that of the shipped generator of ``method``
    (``models/generators/<method>/manifest.json``), which such a function most
    likely wraps; the default :class:`LMAConfig` when there is none.
    """
    if method == STYLE_METHOD:
        return LMAConfig()          # no generated target to compare with; the default windows
    if generator is _shipped_generator:
        generator = _SHIPPED
    config_of = getattr(generator, "lma_config", None)
    if callable(config_of):
        return config_of(method)
    manifest = getattr(generator, "manifest", None)
    if manifest is None:
        path = Path(generators.DEFAULT_MODEL_DIR) / method / "manifest.json"
        try:
            manifest = json.loads(path.read_text())
        except (OSError, ValueError):
            manifest = {}
    return LMAConfig.from_manifest(manifest, f"the {method} generator")


# --------------------------------------------------------------- baseline
@dataclass(frozen=True, eq=False)
class Baseline:
    """What the synthesizer needs of a baseline motion, computed once (thesis §5.5:
    the animation is recorded during its first playback)."""

    motion: Motion
    lma_config: LMAConfig
    """How :attr:`features` were extracted (the generator's settings)."""
    features: np.ndarray
    """(N, 25) recorded LMA feature sets."""
    headings: np.ndarray
    """(F,) smoothed heading angles, radians (:func:`rules.smoothed_headings`)."""
    pose: RulePose
    """What the rules read of every frame, in its heading frame."""
    planted: np.ndarray
    """(F, 2) bool, left and right foot planted."""
    foot_positions: np.ndarray
    """(F, 2, 3) ankle positions, world metres."""
    foot_orientations: np.ndarray
    """(F, 2, 4) ankle link world orientations."""
    hip_positions: np.ndarray
    """(F, 2, 3) hip joint positions, world metres."""
    stats: BodyStats
    """Per-clip numbers the rules scale about (feet's sideways distance, arms' mean swing)."""
    gait: pace_rules.Gait
    """Route, travel frames and foot offsets (the stride rule's view of the clip)."""
    sensitivities: pace_rules.Sensitivities | None
    """How the features respond to tempo and stride (None: pace off or no steps)."""
    phase: np.ndarray | None = None
    """(F,) gait phase in [0, 1) (:func:`style.gait_phase`), None for a motion that does
    not step."""
    sole_heights: np.ndarray | None = None
    """(F, 2) metres of each foot's lowest corner above the floor (:attr:`planted` is these
    at most the contact height)."""

    @property
    def pace_note(self) -> str | None:
        """Why the pace cannot change, or None when it can."""
        if self.sensitivities is not None:
            return None
        if not self.gait.has_steps:
            return "no foot lifts and lands in this motion: tempo and stride kept"
        return "pace rules off (SynthesisConfig.pace.enabled): tempo and stride kept"


def analyse_baseline(motion: Motion, config: SynthesisConfig = SynthesisConfig(),
                     lma_config: LMAConfig = LMAConfig(), *, measure_pace: bool = True,
                     features: np.ndarray | None = None) -> Baseline:
    """Features (extracted with ``lma_config``, unless given as ``features`` (N, 25)),
    heading frames, body points and contacts of a baseline motion.

    With ``measure_pace`` also the pace sensitivities (:func:`with_pace_sensitivities`);
    a caller that only needs the body and the contacts leaves them out.

    Raises:
        InputError: a motion too short for one LMA feature window, or one whose feet
            change contact without completing a step (too short for a gait cycle).
    """
    check_long_enough(motion, lma_config)
    if features is None:
        features = extract_lma_features(motion, lma_config)
    positions, orientations = motion.link_frames
    headings = smoothed_headings(motion.root_rotations, motion.frame_times,
                                 config.heading_window_seconds, motion.loop)
    pose = rule_pose(positions, orientations, motion.hinge_angles, motion.root_positions, headings)
    foot_positions, foot_orientations = feet_ik.foot_frames(motion)
    soles = lowest_sole_heights(foot_positions, foot_orientations)
    planted = soles <= config.ik.foot_contact_height
    if config.pace.enabled:
        pace_rules.check_gait_length(motion, planted)
    gait = pace_rules.analyse_gait(motion, headings, planted, np.asarray(foot_positions),
                                   config.pace.route_window_seconds)
    baseline = Baseline(motion=motion, lma_config=lma_config, features=features, headings=headings,
                        pose=pose,
                        planted=planted, foot_positions=np.array(foot_positions),
                        foot_orientations=np.array(foot_orientations),
                        hip_positions=np.array(positions[:, feet_ik.HIP_LINKS]),
                        stats=body_stats(pose), gait=gait, sensitivities=None,
                        phase=style_layers.gait_phase(planted, motion.frame_times),
                        sole_heights=soles)
    return with_pace_sensitivities(baseline, config) if measure_pace else baseline


def with_pace_sensitivities(baseline: Baseline, config: SynthesisConfig) -> Baseline:
    """``baseline`` with its pace sensitivities: with the pace rules on and a clip that
    steps, two probe edits (tempo and stride ``config.pace.probe_factor``) measure how its
    features respond to pace.  Returns ``baseline`` itself when they are known or cannot apply."""
    if baseline.sensitivities is not None or not (config.pace.enabled and baseline.gait.has_steps):
        return baseline
    motion, factor = baseline.motion, config.pace.probe_factor
    stride_probe = _finish_feet(baseline, PoseArrays.of(motion), np.zeros((motion.num_frames, 2, 3)),
                                config, stride=factor).to_motion(motion)
    sensitivities = pace_rules.measure_sensitivities(
        baseline.features, pace_rules.retime(motion, factor), stride_probe, baseline.lma_config,
        factor)
    return dataclasses.replace(baseline, sensitivities=sensitivities)


def keyframe_indices(num_frames: int, step: int) -> np.ndarray:
    """Every ``step``-th frame from 0, and the last frame."""
    keys = np.arange(0, num_frames, step)
    if keys[-1] != num_frames - 1:
        keys = np.append(keys, num_frames - 1)
    return keys


# ----------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class SynthesisResult:
    """An edited motion and how it was made."""

    motion: Motion
    """The edited motion: the baseline's route and steps, at its own tempo and stride
    (duration = the baseline's / tempo)."""
    target_pad: tuple[float, float, float]
    method: str
    intensity: float
    coefficients: RuleCoefficients
    lma_config: LMAConfig
    """How the baseline's feature sets were extracted (the generator's settings)."""
    generated_features: np.ndarray | None
    """(25,) the generator's features for ``target_pad``; None for the style method."""
    baseline_features: np.ndarray
    """(N, 25) the baseline's recorded feature sets."""
    keyframes: np.ndarray
    """(K,) indices of the frames solved by IK."""
    timings: dict[str, float]
    """Seconds per stage ("baseline", "generate", "coefficients", "rules", "ik",
    "interpolate", "feet", "tempo") and their "total"."""
    config: SynthesisConfig
    pace: PaceFactors = PaceFactors()
    """Tempo and stride of the full edit (before ``intensity`` scales them)."""
    pace_note: str | None = None
    """Why tempo and stride were kept (a motion without steps), or None."""
    style_note: str | None = None
    """The style method's remark on its layer (parameters clamped), or None."""
    baseline_pad: tuple[float, float, float] | None = None
    """The emotion the style method took the baseline to show (None: neutral)."""

    @property
    def applied_pace(self) -> PaceFactors:
        """Tempo and stride as applied (at :attr:`intensity`)."""
        return self.pace.scaled(self.intensity)

    @property
    def synthesis_seconds(self) -> float:
        return self.timings["total"]

    def to_json(self) -> dict:
        """A JSON-ready record (what the CLI saves as ``NAME.synthesis.json``)."""
        return {
            "target_pad": list(self.target_pad),
            "method": self.method,
            "intensity": self.intensity,
            "coefficients": self.coefficients.to_dict(),
            "lma_config": self.lma_config.to_dict(),
            "generated_features": (None if self.generated_features is None
                                   else [float(v) for v in self.generated_features]),
            "num_baseline_feature_sets": int(self.baseline_features.shape[0]),
            "keyframes": [int(k) for k in self.keyframes],
            "tempo": self.applied_pace.tempo,
            "stride_scale": self.applied_pace.stride,
            "duration_seconds": self.motion.duration,
            "pace_note": self.pace_note,
            "style_note": self.style_note,
            "baseline_pad": None if self.baseline_pad is None else list(self.baseline_pad),
            "timings": dict(self.timings),
            "config": self.config.to_dict(),
        }


def synthesis_record_path(output: str | os.PathLike) -> Path:
    """Where a result's record is saved: ``NAME.synthesis.json`` beside the output."""
    output = Path(output)
    return output.with_name(output.name.split(".")[0] + ".synthesis.json")


def save_synthesis_record(result: SynthesisResult, path: str | os.PathLike,
                          extra: Mapping | None = None) -> None:
    with atomic_write(path) as handle:
        json.dump({**result.to_json(), **(extra or {})}, handle, indent=2)
        handle.write("\n")


# ----------------------------------------------------------- edit offsets
class PoseArrays(NamedTuple):
    """The changing parts of F poses (a :class:`Motion` without durations and checks)."""

    root_positions: np.ndarray
    """(F, 3) metres."""
    root_rotations: np.ndarray
    """(F, 4)."""
    joint_quaternions: np.ndarray
    """(F, 8, 4)."""
    hinge_angles: np.ndarray
    """(F, 4) radians."""

    @classmethod
    def of(cls, motion: Motion, frames=slice(None)) -> "PoseArrays":
        return cls(motion.root_positions[frames], motion.root_rotations[frames],
                   motion.joint_quaternions[frames], motion.hinge_angles[frames])

    def to_motion(self, like: Motion) -> Motion:
        """A validated motion with ``like``'s frame durations and loop flag."""
        return like.replace(root_positions=self.root_positions, root_rotations=self.root_rotations,
                            joint_quaternions=self.joint_quaternions,
                            hinge_angles=self.hinge_angles)


def _offsets(baseline: PoseArrays, edited: PoseArrays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Root moves (F, 3), joint rotations (F, 8, 4) taking baseline to edited joints
    (in the parent frame: edited = offset * baseline) and hinge changes (F, 4)."""
    root = edited.root_positions - baseline.root_positions
    joints = multiply(edited.joint_quaternions, rot.conjugate(baseline.joint_quaternions))
    hinges = edited.hinge_angles - baseline.hinge_angles
    return root, rot.normalize(joints), hinges


def _interpolate_offsets(key_times: np.ndarray, times: np.ndarray, root, joints, hinges):
    """Offsets at ``times`` (F,) from offsets at ``key_times`` (K,).

    The offsets are small rotations, so they are interpolated as rotation
    vectors (exponential maps: the tangent space slerp moves along) with a cubic
    spline through the keyframes, together with the root moves and hinge
    changes.  Piecewise slerp (linear in that space) would give every hand a
    kink in velocity at each keyframe -- acceleration spikes the LMA features
    f21-f25 read as an agitated emotion (they doubled the hands' acceleration
    of every edit of the neutral walk, sad ones included); a cubic spline keeps
    velocities continuous.  With two keyframes it is a plain slerp.
    """
    count = key_times.shape[0]
    if count == 1:
        return (np.repeat(root, times.shape[0], 0), np.repeat(joints, times.shape[0], 0),
                np.repeat(hinges, times.shape[0], 0))
    vectors = rot.to_exp_map(joints).reshape(count, -1)
    stacked = np.concatenate([root, vectors, hinges], axis=1)
    if count == 2:
        fraction = np.clip((times - key_times[0]) / (key_times[1] - key_times[0]), 0.0, 1.0)
        values = stacked[0] + (stacked[1] - stacked[0]) * fraction[:, None]
    else:
        from scipy.interpolate import CubicSpline

        values = CubicSpline(key_times, stacked, axis=0, bc_type="not-a-knot")(
            np.clip(times, key_times[0], key_times[-1]))
    num_joints = joints.shape[1]
    joint_offsets = rot.from_exp_map(values[:, 3:3 + 3 * num_joints].reshape(-1, num_joints, 3))
    return values[:, :3], rot.normalize(joint_offsets), values[:, 3 + 3 * num_joints:]


def _scale_offsets(root, joints, hinges, intensity: float):
    """Offsets scaled by ``intensity`` (0: none, 1: all); rotations as slerp from identity."""
    if intensity == 1.0:
        return root, joints, hinges
    joints = rot.from_exp_map(rot.to_exp_map(joints) * intensity)
    return root * intensity, joints, hinges * intensity


_HINGE_LOWER = hum.skeleton().lower_limits[[hum.LINK_INDEX[j] for j in hum.HINGE_JOINTS]]
_HINGE_UPPER = hum.skeleton().upper_limits[[hum.LINK_INDEX[j] for j in hum.HINGE_JOINTS]]


def _apply_offsets(baseline: PoseArrays, root, joints, hinges) -> PoseArrays:
    """The baseline moved by offsets; hinges kept in the URDF's range (or the baseline's, where
    that is outside it), which a spline between keyframes could otherwise overshoot."""
    angles = baseline.hinge_angles + hinges
    angles = np.clip(angles, np.minimum(_HINGE_LOWER, baseline.hinge_angles),
                     np.maximum(_HINGE_UPPER, baseline.hinge_angles))
    return PoseArrays(baseline.root_positions + root, baseline.root_rotations,
                      rot.normalize(multiply(joints, baseline.joint_quaternions)), angles)


def _edit_neck(pose: PoseArrays, headings: np.ndarray, neck: NeckEdit) -> PoseArrays:
    """g6 on solved poses: bow the head about each frame's sideways (heading z) axis through
    the neck joint, or bring it part of the way upright over the chest."""
    index = hum.SPHERICAL_INDEX["neck"]
    quats = np.array(pose.joint_quaternions)
    if neck.tilt != 0.0:
        chest = hum.SPHERICAL_INDEX["chest"]
        sideways = rotate(rot.from_axis_angle(rot.UP, headings), np.array([0.0, 0.0, 1.0]))
        tilt = rot.from_axis_angle(sideways, np.full(headings.shape, neck.tilt))
        chest_world = multiply(pose.root_rotations, quats[:, chest])
        # neck' = chest^-1 * tilt * chest * neck: the tilt applied in the world.
        quats[:, index] = multiply(rot.conjugate(chest_world),
                                   multiply(tilt, multiply(chest_world, quats[:, index])))
    elif neck.straighten > 0.0:
        identity = np.broadcast_to(rot.IDENTITY_Q, quats[:, index].shape)
        quats[:, index] = rot.slerp(quats[:, index], identity,
                                    np.full(headings.shape, neck.straighten))
    else:
        return pose
    return pose._replace(joint_quaternions=rot.normalize(quats))


def hold_planted(offsets: np.ndarray, planted: np.ndarray, durations: np.ndarray,
                 max_speed: float) -> np.ndarray:
    """Per-frame foot offsets (F, 2, 3) world metres, made safe for planted feet.

    A foot planted in this frame and the one before keeps the previous frame's
    offset (so it cannot slide); otherwise it moves towards the wanted offset at
    most ``max_speed`` m/s.  Frame 0 takes its wanted offset.
    """
    held = np.array(offsets, dtype=float)
    steps = max_speed * np.asarray(durations, dtype=float)
    for f in range(1, held.shape[0]):
        for foot in range(held.shape[1]):
            if planted[f, foot] and planted[f - 1, foot]:
                held[f, foot] = held[f - 1, foot]
                continue
            change = offsets[f, foot] - held[f - 1, foot]
            norm = math.sqrt(float(change @ change))
            limit = steps[f - 1]
            if norm > limit:
                change = change * (limit / norm)
            held[f, foot] = held[f - 1, foot] + change
    return held


def _foot_offsets(baseline: Baseline, coefficients: RuleCoefficients, config: SynthesisConfig,
                  intensity: float) -> np.ndarray:
    """(F, 2, 3) world sideways offsets of the feet (g5) for every frame, scaled by intensity."""
    local = g5_feet_offsets(coefficients.c5, baseline.stats.foot_separation,
                            config.rules) * intensity
    turn = rot.from_axis_angle(rot.UP, baseline.headings)
    offsets = rotate(turn[:, None], np.broadcast_to(local, (turn.shape[0], 2, 3)))
    return hold_planted(offsets, baseline.planted, baseline.motion.frame_durations,
                        config.foot_follow_speed)


def _finish_feet(baseline: Baseline, pose: PoseArrays, foot_offsets: np.ndarray,
                 config: SynthesisConfig, stride: float = 1.0) -> PoseArrays:
    """Apply the stride rule (``stride`` != 1: the root further along the same route, the
    steps longer, :func:`pace.stride_layout`), keep the pelvis low enough for planted feet
    to reach their targets (:func:`max_pelvis_raise`; below the baseline where a wider
    stance or a longer step needs it), then lock every ankle on its target."""
    base_roots = baseline.motion.root_positions
    roots = np.array(pose.root_positions)
    rotations = pose.root_rotations
    targets = baseline.foot_positions + foot_offsets
    orientations = baseline.foot_orientations
    shift = np.zeros_like(roots)
    if stride != 1.0:
        layout = pace_rules.stride_layout(baseline.gait, stride)
        turn = rot.from_axis_angle(rot.UP, layout.turn)
        moved = np.array(base_roots)
        moved[:, [0, 2]] = layout.root
        shift = moved - base_roots
        roots = moved + rotate(turn, roots - base_roots)      # the edit's own root move, turned
        rotations = rot.normalize(multiply(turn, rotations))
        targets = np.array(baseline.foot_positions)
        # A planted foot stays put: the layout's feet drift a few millimetres a frame where
        # the route curves or the step is uneven, so each still stance is pinned.
        still = feet_ik.still_feet(baseline.foot_positions, baseline.planted,
                                   baseline.motion.frame_durations)
        targets[..., [0, 2]] = feet_ik.pin_stances(layout.feet,
                                                   baseline.foot_positions[..., [0, 2]], still,
                                                   baseline.planted)
        targets = targets + rotate(turn[:, None], foot_offsets)
        orientations = rot.normalize(multiply(turn[:, None], orientations))
    allowed = max_pelvis_raise(baseline.hip_positions + shift[:, None], targets,
                               baseline.foot_positions + shift[:, None],
                               leg_length(), config.rules.max_leg_extension)
    allowed = np.where(baseline.planted, allowed, np.inf).min(axis=1)
    base_height = base_roots[:, 1]
    roots[:, 1] = base_height + np.minimum(roots[:, 1] - base_height, allowed)
    quats, hinges = feet_ik.lock_leg_joints(roots, rotations, pose.joint_quaternions,
                                            pose.hinge_angles, targets, orientations)
    return PoseArrays(roots, rotations, quats, hinges)


def _ik_targets(targets: RuleTargets, origins: np.ndarray, headings: np.ndarray
                ) -> dict[str, np.ndarray]:
    """IK targets {name: (K, 3) world metres} of the rules' heading-frame targets."""
    local = np.concatenate([targets.pelvis[:, None], targets.chest[:, None], targets.elbows,
                            targets.hands, targets.feet], axis=1)
    world = from_heading_frame(local, origins, headings)
    return dict(zip(_IK_TARGET_ORDER, np.moveaxis(world, 1, 0)))


_IK_TARGET_ORDER = ("pelvis", "chest", "left_elbow", "right_elbow", "left_hand", "right_hand",
                    "left_foot", "right_foot")


# ------------------------------------------------------------ synthesizer
class Synthesizer:
    """Kinematic batch synthesis with one IK solver (thesis §4.3.2: "for all keyframes as
    a batch when the controller is Kinematic").

    Not thread-safe (it owns a PyBullet instance): use one per worker thread and
    close it, or use it as a context manager.  Baselines are analysed once and
    kept for the next request on the same motion.
    """

    def __init__(self, config: SynthesisConfig = SynthesisConfig(),
                 generator: Generator | None = None, solver: IKSolver | None = None,
                 style_model: "style_layers.StyleModel | str | os.PathLike | None" = None):
        self.config = config
        self.generator = generator if generator is not None else default_generator
        self._solver = solver
        self._owns_solver = solver is None
        self._baseline: Baseline | None = None
        self._style_model = style_model

    @property
    def style_model(self) -> "style_layers.StyleModel":
        """The style method's layers (``models/style`` unless given), loaded on first use."""
        self._style_model = style_layers.as_style_model(self._style_model)
        return self._style_model

    @property
    def solver(self) -> IKSolver:
        if self._solver is None:
            self._solver = IKSolver(self.config.ik)
        return self._solver

    def close(self) -> None:
        if self._owns_solver and self._solver is not None:
            self._solver.close()
            self._solver = None

    def __enter__(self) -> "Synthesizer":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def warm_up(self, method: str = "ae") -> None:
        """Start the IK solver and let the generator load its models (start-up costs that
        :attr:`SynthesisResult.timings` should not count)."""
        self.solver
        if check_method(method) == STYLE_METHOD:
            self.style_model
            return
        self.generator(validate_pad((0.0, 0.0, 0.0)), method)
        generator_lma_config(self.generator, method)

    def baseline(self, motion: Motion, method: str = "ae") -> Baseline:
        """The analysed baseline, its features extracted as ``method``'s generator's were
        (cached for the last motion object and settings)."""
        lma_config = generator_lma_config(self.generator, method)
        cached = self._baseline
        if cached is None or cached.motion is not motion or cached.lma_config != lma_config:
            cached = analyse_baseline(motion, self.config, lma_config, measure_pace=False)
        if method != STYLE_METHOD:      # the rules' pace fit needs the sensitivities
            cached = with_pace_sensitivities(cached, self.config)
        self._baseline = cached
        return cached

    def synthesize(self, motion: Motion, target_pad, method: str = "ae",
                   intensity: float = 1.0, baseline_pad=None) -> SynthesisResult:
        """The baseline ``motion`` performed with the emotion ``target_pad``.

        ``baseline_pad``: the emotion the baseline already shows, for the style method
        (None: neutral; :meth:`style.StyleModel.layer`); the rules compare features
        with the baseline's own and need none.

        Raises:
            InputError: PAD outside [-1, 1], intensity outside [0, 1], an unknown
                method, or a motion too short for one LMA feature window.
        """
        pad = validate_pad(target_pad)
        method = check_method(method)
        intensity = check_intensity(intensity)
        config = self.config
        self.solver  # start-up, not part of the edit's time
        timings: dict[str, float] = {}
        start = clock = time.perf_counter()

        def lap(name: str) -> None:
            nonlocal clock
            now = time.perf_counter()
            timings[name] = now - clock
            clock = now

        baseline = self.baseline(motion, method)
        lap("baseline")
        if method == STYLE_METHOD:
            source = None if baseline_pad is None else validate_pad(baseline_pad)
            return self._synthesize_style(baseline, pad, intensity, timings, start, lap, source)
        generated = np.asarray(self.generator(pad, method), dtype=float).reshape(-1)
        if generated.shape != (NUM_FEATURES,) or not np.all(np.isfinite(generated)):
            raise ValueError(f"the generator returned {generated.shape} features, expected "
                             f"{NUM_FEATURES} finite values")
        lap("generate")
        pace, coefficients = fit_pace_and_coefficients(generated, baseline, config)
        lap("coefficients")
        keys = keyframe_indices(motion.num_frames, config.keyframe_step)
        if intensity == 0.0:
            edited = motion
            for name in ("rules", "ik", "interpolate", "feet", "tempo"):
                timings[name] = 0.0
        else:
            edited = self._edit(baseline, coefficients, pace.scaled(intensity), keys, intensity, lap)
        timings["total"] = time.perf_counter() - start
        return SynthesisResult(motion=edited, target_pad=pad, method=method, intensity=intensity,
                               coefficients=coefficients, lma_config=baseline.lma_config,
                               generated_features=generated,
                               baseline_features=baseline.features, keyframes=keys,
                               timings=timings, config=config, pace=pace,
                               pace_note=baseline.pace_note)

    def _synthesize_style(self, baseline: Baseline, pad, intensity: float, timings: dict,
                          start: float, lap, baseline_pad) -> SynthesisResult:
        motion, config = baseline.motion, self.config
        layer, note = self.style_model.layer(pad, motion.root_speed(), baseline_pad)
        pace = style_pace(layer, config, baseline.phase is not None)
        lap("generate")
        edited = motion if intensity == 0.0 else apply_style(
            baseline, layer.scaled(intensity), pace.scaled(intensity), config)
        lap("feet")
        timings["total"] = time.perf_counter() - start
        return SynthesisResult(motion=edited, target_pad=pad, method=STYLE_METHOD,
                               intensity=intensity, coefficients=RuleCoefficients(),
                               lma_config=baseline.lma_config, generated_features=None,
                               baseline_features=baseline.features,
                               keyframes=np.zeros(0, dtype=int), timings=timings, config=config,
                               pace=pace, pace_note=_style_pace_note(baseline, config),
                               style_note=note, baseline_pad=baseline_pad)

    def _edit(self, baseline: Baseline, coefficients: RuleCoefficients, pace: PaceFactors,
              keys: np.ndarray, intensity: float, lap) -> Motion:
        motion, config = baseline.motion, self.config
        pose = RulePose(*(values[keys] for values in baseline.pose))
        targets = apply_rules(pose, coefficients, baseline.planted[keys], baseline.stats,
                              config.rules)
        ik_targets = _ik_targets(targets, motion.root_positions[keys], baseline.headings[keys])
        lap("rules")
        solved = self.solver.solve_motion(motion, ik_targets, keys)
        solved = _edit_neck(PoseArrays.of(solved, keys), baseline.headings[keys], targets.neck)
        lap("ik")
        offsets = _interpolate_offsets(motion.frame_times[keys], motion.frame_times,
                                       *_offsets(PoseArrays.of(motion, keys), solved))
        edited = _apply_offsets(PoseArrays.of(motion), *_scale_offsets(*offsets, intensity))
        lap("interpolate")
        edited = _finish_feet(baseline, edited,
                              _foot_offsets(baseline, coefficients, config, intensity), config,
                              pace.stride)
        result = edited.to_motion(motion)
        lap("feet")
        result = pace_rules.retime(result, pace.tempo)
        lap("tempo")
        return result


def style_pace(layer: "style_layers.StyleLayer", config: SynthesisConfig,
               steps: bool) -> PaceFactors:
    """A style layer's tempo and stride within ``config.style``'s bounds; (1, 1) for a
    motion without steps or with the pace rules off."""
    if not (steps and config.pace.enabled):
        return PaceFactors()
    bounds = config.style
    return PaceFactors(float(np.clip(layer.tempo, *bounds.tempo_bounds)),
                       float(np.clip(layer.stride, *bounds.stride_bounds)))


def _style_pace_note(baseline: Baseline, config: SynthesisConfig) -> str | None:
    """Why the style method kept the baseline's tempo and stride (:func:`style_pace`), or None."""
    if baseline.phase is None:
        return "no foot lifts and lands in this motion: style without phase, tempo and stride kept"
    return None if config.pace.enabled else baseline.pace_note


def style_pose(pose: PoseArrays, layer: "style_layers.StyleLayer",
               phase: np.ndarray | None) -> PoseArrays:
    """``pose`` (F frames) with a style layer's offsets at each frame's gait ``phase`` (F,)
    (None: the phase-independent part): the root's tilt, the joints and the hinges rotated,
    the root raised by the layer's height."""
    rotations, hinges = layer.offsets(phase, pose.root_positions.shape[0])
    heading = rot.heading_quaternion(pose.root_rotations)
    tilt = rot.multiply(rot.conjugate(heading), pose.root_rotations)
    root_rotations = rot.normalize(multiply(heading, multiply(tilt, rot.from_exp_map(rotations[:, 0]))))
    joints = rot.normalize(multiply(pose.joint_quaternions, rot.from_exp_map(rotations[:, 1:])))
    roots = np.array(pose.root_positions)
    roots[:, 1] += layer.height
    return PoseArrays(roots, root_rotations, joints, pose.hinge_angles + hinges)


def apply_style(baseline: Baseline, layer: "style_layers.StyleLayer", pace: PaceFactors,
                config: SynthesisConfig) -> Motion:
    """The baseline with a style layer (already scaled by intensity) added at each frame's
    gait phase (:func:`style_pose`); then the stride (the feet put back on the baseline's
    footprints, stretched along the route) and the tempo (:func:`pace.retime`)."""
    motion = baseline.motion
    styled = style_pose(PoseArrays.of(motion), layer, baseline.phase)
    finished = _finish_feet(baseline, styled, style_foot_offsets(baseline, styled, config),
                            config, pace.stride)
    return pace_rules.retime(finished.to_motion(motion), pace.tempo)


def style_foot_offsets(baseline: Baseline, styled: PoseArrays, config: SynthesisConfig
                       ) -> np.ndarray:
    """(F, 2, 3) world offsets of the feet that the styled legs ask for: where the styled
    pose puts each ankle, relative to the baseline's, sideways (a wider or narrower
    stance) and, while the foot is well off the ground, up or down (a higher or a
    shuffling swing); not forwards (the stride rule owns that).  Planted feet hold their
    sideways offset (:func:`feet.held_per_stance`), so nothing slides."""
    motion = baseline.motion
    ankles = feet_ik.foot_frames(styled.to_motion(motion))[0]
    local = rot.to_heading_frame(ankles, motion.root_positions, baseline.headings)
    base = rot.to_heading_frame(baseline.foot_positions, motion.root_positions, baseline.headings)
    change = local - base
    change[..., 0] = 0.0                                   # forward: the stride rule's
    # Upwards only while the foot is well off the ground: the offset fades to zero as the
    # baseline's sole comes down to twice the contact height, so the foot lands where it
    # did (no dragging, no landing under the floor) and never comes lower than that.
    soles, contact = baseline.sole_heights, config.ik.foot_contact_height
    fade = np.clip((soles - 2.0 * contact) / max(contact, 1e-6), 0.0, 1.0)
    lift = np.maximum(change[..., 1], 2.0 * contact - soles) * fade
    change[..., 1] = 0.0
    limit = config.style.max_foot_offset
    change[..., 2] = np.clip(change[..., 2], -limit, limit)
    turn = rot.from_axis_angle(rot.UP, baseline.headings)[:, None]
    # held wherever the foot is near the ground, not just planted: a foot about to land or
    # just lifted moves no more than the baseline's does
    sideways = feet_ik.held_per_stance(rotate(turn, change), soles <= 2.0 * contact)
    return sideways + lift[..., None] * rot.UP


def fit_pace_and_coefficients(generated: np.ndarray, baseline: Baseline,
                              config: SynthesisConfig) -> tuple[PaceFactors, RuleCoefficients]:
    """Tempo and stride (Powell on the Effort features, :func:`pace.fit_pace`), then the
    posture coefficients (Eq. 4.1 by Powell) against the baseline's feature sets as the
    measured sensitivities predict them after that tempo and stride: the hands' speeds
    a faster tempo already raises are not asked of the arm swing a second time."""
    if baseline.sensitivities is None:
        pace, features = PaceFactors(), baseline.features
    else:
        pace = pace_rules.fit_pace(generated, baseline.features, baseline.sensitivities,
                                   config.pace)
        features = baseline.sensitivities.scale(baseline.features, pace)
    coefficients = fit_coefficients(generated, features, config.coefficient_bounds,
                                    config.relative_coefficients)
    return pace, coefficients


def synthesize(motion: Motion, target_pad, method: str = "ae", intensity: float = 1.0,
               config: SynthesisConfig = SynthesisConfig(),
               generator: Generator | None = None) -> SynthesisResult:
    """One-off :meth:`Synthesizer.synthesize` (starts and closes its own IK solver)."""
    with Synthesizer(config, generator) as synthesizer:
        return synthesizer.synthesize(motion, target_pad, method, intensity)


def _cycle_seconds(baseline: Baseline) -> float | None:
    """Gait-cycle duration (s) of an analysed baseline from its phase, None without steps."""
    if baseline.phase is None or baseline.motion.duration <= 0:
        return None
    cycles = np.sum(np.diff(baseline.phase) < -0.5) + (baseline.phase[-1] - baseline.phase[0])
    return float(baseline.motion.duration / cycles) if cycles > 0 else None


# ------------------------------------------------------------- cross-fade
smoothstep = rot.smoothstep


def crossfade(baseline: Motion, old: Motion, new: Motion, start_time: float,
              config: SynthesisConfig = SynthesisConfig()) -> Motion:
    """Kinematic mode: ``old`` until ``start_time`` seconds, then blended into ``new`` over
    ``config.crossfade_seconds`` (smoothstep weights), ``new`` after.

    ``old`` and ``new`` are edits of ``baseline`` (same frames).  Their offsets
    from the baseline are blended, not their poses, and the feet are put on the
    blended targets with planted feet held, so nothing pops or slides.
    """
    for other in (old, new):
        if other.num_frames != baseline.num_frames:
            raise ValueError("cross-faded motions must be edits of the same baseline (same frames)")
    seconds = max(config.crossfade_seconds, 1e-9)
    weight = smoothstep((baseline.frame_times - start_time) / seconds)
    base = PoseArrays.of(baseline)
    old_root, old_joints, old_hinges = _offsets(base, PoseArrays.of(old))
    new_root, new_joints, new_hinges = _offsets(base, PoseArrays.of(new))
    blended = _apply_offsets(
        base, old_root + (new_root - old_root) * weight[:, None],
        rot.slerp(old_joints, new_joints, np.repeat(weight[:, None], old_joints.shape[1], 1)),
        old_hinges + (new_hinges - old_hinges) * weight[:, None])
    analysed = analyse_baseline(baseline, config, measure_pace=False)
    old_feet = feet_ik.foot_frames(old)[0] - analysed.foot_positions
    new_feet = feet_ik.foot_frames(new)[0] - analysed.foot_positions
    wanted = old_feet + (new_feet - old_feet) * weight[:, None, None]
    held = hold_planted(wanted, analysed.planted, baseline.frame_durations, config.foot_follow_speed)
    return _finish_feet(analysed, blended, held, config).to_motion(baseline)


# --------------------------------------------------------- per-frame mode
class EditState(NamedTuple):
    """What a per-frame edit applies: the coefficients, the arm angles calibrated for them,
    the intensity, the pace and (style method) the style layer.  Cross-fades interpolate
    all of them; a rules target has no layer, a style target identity coefficients."""

    coefficients: RuleCoefficients
    arms: ArmAngles
    intensity: float
    pace: PaceFactors = PaceFactors()
    """Tempo and stride of the full edit (the playback rate is its tempo at the intensity)."""
    style: "style_layers.StyleLayer | None" = None

    def lerp(self, other: "EditState", fraction: float) -> "EditState":
        mix = lambda a, b: a + (b - a) * fraction
        style = None
        if self.style is not None or other.style is not None:
            harmonics = (self.style or other.style).harmonics
            identity = style_layers.StyleLayer.identity(harmonics)
            style = (self.style or identity).lerp(other.style or identity, fraction)
        return EditState(self.coefficients.lerp(other.coefficients, fraction),
                         ArmAngles(*(mix(a, b) for a, b in zip(self.arms, other.arms))),
                         mix(self.intensity, other.intensity),
                         self.pace.lerp_log(other.pace, fraction), style)


class FrameSynthesizer:
    """Per-frame synthesis for characters whose poses come one at a time (thesis §4.3.2:
    "synthesized at each frame when the character controller is Policy-Based").

    Built from the baseline recorded during the character's first playback
    (thesis §5.5: "the animation has to have looped at least once"): its LMA
    feature sets (for the coefficients), its feet's sideways distance and arm
    swing, and its keyframes (on which each target's arm angles are calibrated,
    :func:`rules.calibrate_arms`).
    Each :meth:`edit` runs the rules on the pose in its heading frame (smoothed
    over time), one IK solve, the neck tilt, the intensity blend and the foot lock.

    A new target or intensity does not pop: coefficients, arm angles and
    intensity (:class:`EditState`) move from their current values to the new
    ones over ``config.crossfade_seconds`` (smoothstep), and a planted foot
    keeps its place until it lifts.

    Not thread-safe; one per character and thread.
    """

    def __init__(self, baseline: Motion, config: SynthesisConfig = SynthesisConfig(),
                 generator: Generator | None = None, solver: IKSolver | None = None,
                 style_model: "style_layers.StyleModel | str | os.PathLike | None" = None):
        self.config = config
        self.generator = generator if generator is not None else default_generator
        self._solver = solver if solver is not None else IKSolver(config.ik)
        self._owns_solver = solver is None
        self._style_model = style_model
        self._recorded = baseline
        analysed = analyse_baseline(baseline, config, measure_pace=False)
        self._features = {analysed.lma_config: analysed.features}
        # The recorded baseline analysed per LMA config; pace sensitivities added on first use.
        self._baselines = {analysed.lma_config: analysed}
        self.stats = analysed.stats
        keys = keyframe_indices(baseline.num_frames, config.keyframe_step)
        self._keyframe_pose = RulePose(*(values[keys] for values in analysed.pose))
        self._identity_arms = calibrate_arms(self._keyframe_pose, RuleCoefficients(), self.stats)
        self._from = self._to = EditState(RuleCoefficients(), ArmAngles(0.0, 0.0), 0.0)
        self._fade_start = 0.0
        self._target: tuple[tuple[float, float, float], str] | None = None
        self._cycle_seconds = _cycle_seconds(analysed)
        self.reset()

    # ---------------------------------------------------------- lifecycle
    def close(self) -> None:
        if self._owns_solver and self._solver is not None:
            self._solver.close()
            self._solver = None

    def __enter__(self) -> "FrameSynthesizer":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def reset(self) -> None:
        """Forget the per-stream state (smoothed heading, held feet): the motion restarts."""
        self._last_time: float | None = None
        self._heading: np.ndarray | None = None
        self._feet: np.ndarray | None = None        # (2, 3) world offsets of the feet
        self._ik_start: tuple[Motion, Motion] | None = None   # last (pose, IK solution)
        self._planted: np.ndarray | None = None
        self._phase = (style_layers.PhaseTracker(self._cycle_seconds)
                       if self._cycle_seconds is not None else None)

    @property
    def style_model(self) -> "style_layers.StyleModel":
        """The style method's layers (``models/style`` unless given), loaded on first use."""
        self._style_model = style_layers.as_style_model(self._style_model)
        return self._style_model

    # ------------------------------------------------------------ targets
    def state(self, now: float) -> "EditState":
        """The edit in effect at stream time ``now`` seconds."""
        seconds = self.config.crossfade_seconds
        weight = 1.0 if seconds <= 0 else float(smoothstep((now - self._fade_start) / seconds))
        if weight >= 1.0:              # the fade is over: no interpolation per frame
            return self._to
        return self._from.lerp(self._to, weight)

    def set_target(self, target_pad, method: str = "ae", intensity: float = 1.0,
                   now: float | None = None, baseline_pad=None) -> RuleCoefficients:
        """Aim at a new emotion from stream time ``now`` (default: the last edited frame's).

        Returns the new coefficients.  Raises InputError for a bad PAD, method or intensity.
        """
        pad = validate_pad(target_pad)
        method = check_method(method)
        intensity = check_intensity(intensity)
        if method == STYLE_METHOD:
            source = None if baseline_pad is None else validate_pad(baseline_pad)
            layer, _ = self.style_model.layer(pad, self._recorded.root_speed(), source)
            pace = style_pace(layer, self.config, self._phase is not None)
            coefficients = RuleCoefficients()
            self._start_fade(EditState(coefficients, self._identity_arms, intensity, pace, layer),
                             now)
            self._target = (pad, method)
            return coefficients
        generated = np.asarray(self.generator(pad, method), dtype=float).reshape(-1)
        pace, coefficients = fit_pace_and_coefficients(generated, self._analysed(method),
                                                       self.config)
        arms = calibrate_arms(self._keyframe_pose, coefficients, self.stats)
        self._start_fade(EditState(coefficients, arms, intensity, pace), now)
        self._target = (pad, method)
        return coefficients

    @property
    def target_pace(self) -> PaceFactors:
        """Tempo and stride of the edit being faded to (or in effect), at its intensity."""
        return self._to.pace.scaled(self._to.intensity)

    def playback_rate(self, now: float) -> float:
        """The tempo the caller should play the stream at, at stream time ``now`` (1: the
        recorded baseline's clock).  Per-frame mode edits poses; the caller owns the clock
        (a kinematic player advances its clip this many times as fast)."""
        state = self.state(now)
        return state.pace.scaled(state.intensity).tempo

    def _analysed(self, method: str) -> Baseline:
        """The recorded baseline analysed with ``method``'s generator's LMA settings (cached)."""
        lma_config = generator_lma_config(self.generator, method)
        analysed = self._baselines.get(lma_config)
        if analysed is None:
            analysed = analyse_baseline(self._recorded, self.config, lma_config, measure_pace=False,
                                        features=self.baseline_features(method))
        self._baselines[lma_config] = analysed = with_pace_sensitivities(analysed, self.config)
        return analysed

    def baseline_features(self, method: str = "ae") -> np.ndarray:
        """(N, 25) the recorded baseline's feature sets, extracted as ``method``'s generator's."""
        lma_config = generator_lma_config(self.generator, method)
        if lma_config not in self._features:
            check_long_enough(self._recorded, lma_config)
            self._features[lma_config] = extract_lma_features(self._recorded, lma_config)
        return self._features[lma_config]

    def set_intensity(self, intensity: float, now: float | None = None) -> None:
        """Change the intensity only (cross-faded like a new target)."""
        intensity = check_intensity(intensity)
        self._start_fade(self._to._replace(intensity=intensity), now)

    def _start_fade(self, goal, now: float | None) -> None:
        now = self._last_time if now is None and self._last_time is not None else (now or 0.0)
        self._from = self.state(now)
        self._to = goal
        self._fade_start = now

    # --------------------------------------------------------------- edit
    def edit(self, pose: Motion, now: float) -> Motion:
        """The edited version of a one-frame ``pose`` shown at stream time ``now`` seconds."""
        if pose.num_frames != 1:
            raise ValueError(f"edit takes a one-frame pose, got {pose.num_frames} frames")
        config = self.config
        dt = 0.0 if self._last_time is None or now < self._last_time else now - self._last_time
        if self._last_time is not None and now < self._last_time:
            self.reset()
        self._last_time = now
        coefficients, arms, intensity, _, layer = self.state(now)
        heading = self._smoothed_heading(pose, dt)

        positions, orientations = forward_kinematics(pose.root_positions, pose.root_rotations,
                                                     pose.joint_quaternions, pose.hinge_angles)
        foot_positions = positions[:, feet_ik.ANKLE_LINKS]
        foot_orientations = orientations[:, feet_ik.ANKLE_LINKS]
        planted = (lowest_sole_heights(foot_positions, foot_orientations)
                   <= config.ik.foot_contact_height)[0]
        feet = self._follow_feet(coefficients, intensity, heading, planted, dt)
        phase = None if self._phase is None else self._phase.update(planted, dt)
        if intensity == 0.0:
            return pose

        base = solved = PoseArrays.of(pose)
        local = None
        # a rule asks for a change (not a style target, whose coefficients are all 1): IK
        if any(abs(c - 1.0) > 1e-9 for c in coefficients.as_array().tolist()):
            local = rule_pose(positions, orientations, pose.hinge_angles, pose.root_positions,
                              heading[None])
            targets = apply_rules(local, coefficients, planted[None], self.stats, config.rules,
                                  arms)
            ik_targets = _ik_targets(targets, pose.root_positions, heading[None])
            solved = self._solver.solve(pose, {name: value[0] for name, value in ik_targets.items()},
                                        start=self._ik_start)
            self._ik_start = (pose, solved)         # the next frame starts from this solution
            solved = _edit_neck(PoseArrays.of(solved), heading[None], targets.neck)
            if intensity < 1.0:
                solved = _apply_offsets(base, *_scale_offsets(*_offsets(base, solved), intensity))
        if layer is not None:
            solved = style_pose(solved, layer.scaled(intensity),
                                None if phase is None else np.array([phase]))
        baseline = Baseline(motion=pose, lma_config=LMAConfig(), features=np.empty((0, NUM_FEATURES)),
                            headings=heading[None],
                            pose=local, planted=planted[None], foot_positions=foot_positions,
                            foot_orientations=foot_orientations,
                            hip_positions=positions[:, feet_ik.HIP_LINKS], stats=self.stats,
                            gait=None, sensitivities=None)
        return _finish_feet(baseline, solved, feet[None], config).to_motion(pose)

    def _smoothed_heading(self, pose: Motion, dt: float) -> np.ndarray:
        """Exponentially smoothed heading angle (scalar array), time constant half the window."""
        angle = float(rot.heading_angle(pose.root_rotations[0]))
        direction = np.array([math.cos(angle), math.sin(angle)])
        tau = 0.5 * self.config.heading_window_seconds
        if self._heading is None or tau <= 0:
            self._heading = direction
        else:
            keep = math.exp(-dt / tau)
            mixed = keep * self._heading + (1.0 - keep) * direction
            norm = float(np.linalg.norm(mixed))
            self._heading = mixed / norm if norm > 1e-9 else direction
        return np.array(math.atan2(self._heading[1], self._heading[0]))

    def _follow_feet(self, coefficients, intensity, heading, planted, dt) -> np.ndarray:
        """(2, 3) world sideways offsets of the feet, planted feet held (see :func:`hold_planted`)."""
        local = g5_feet_offsets(coefficients.c5, self.stats.foot_separation,
                                self.config.rules) * intensity
        wanted = rotate(rot.from_axis_angle(rot.UP, heading)[None], local)
        if self._feet is None:
            self._feet = wanted
        else:
            stacked = hold_planted(np.stack([self._feet, wanted]),
                                   np.stack([self._planted, planted]), np.array([dt, 0.0]),
                                   self.config.foot_follow_speed)
            self._feet = stacked[1]
        self._planted = planted
        return self._feet

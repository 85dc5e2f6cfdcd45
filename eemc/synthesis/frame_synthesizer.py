"""Per-frame synthesis (:class:`FrameSynthesizer`, thesis §4.3.2) for characters whose
poses come from a policy: the same rules and IK as the batch
:class:`~eemc.synthesis.synthesizer.Synthesizer`, one pose at a time, cross-fading
between targets.  :func:`crossfade` does the same between two edited clips of one
baseline in kinematic mode.

Glossary: heading frame as in :mod:`eemc.rotations`; ``pad`` (3,) Pleasure, Arousal,
Dominance in [-1, 1]; ``intensity`` in [0, 1] (0 = the baseline, 1 = the full edit).
"""
from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np

from eemc import rotations as rot
from eemc.lma import (LMAConfig, NUM_FEATURES, check_long_enough, extract_lma_features,
                      validate_pad)
from eemc.motion import Motion
from eemc.synthesis import feet as feet_ik
from eemc.synthesis import limb_clearance
from eemc.synthesis import lma_target
from eemc.synthesis import style as style_layers
from eemc.synthesis.baseline import (Baseline, analyse_baseline, cycle_seconds, finish_feet,
                                     keyframe_indices, with_pace_sensitivities)
from eemc.synthesis.config import (GENERATOR_METHODS, STYLE_METHOD, Generator, SynthesisConfig,
                                   check_intensity, check_method)
from eemc.synthesis.ik import FEET, IKSolver, SolverOwner, lowest_sole_heights
from eemc.synthesis.batch_edit import with_response
from eemc.synthesis.lma_target import (fit_pace_and_coefficients, generator_units,
                                       generator_lma_config, target_features)
from eemc.synthesis.pace import PaceFactors
from eemc.synthesis.pose_offsets import (PoseArrays, apply_offsets, hold_planted,
                                         offsets_between, scale_offsets)
from eemc.synthesis.rule_pose import RulePose, link_frames, rule_pose
from eemc.synthesis.rules import RuleCoefficients
from eemc.synthesis.style_edit import style_pace, style_pose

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
    old_root, old_joints, old_hinges = offsets_between(base, PoseArrays.of(old))
    new_root, new_joints, new_hinges = offsets_between(base, PoseArrays.of(new))
    blended = apply_offsets(
        base, old_root + (new_root - old_root) * weight[:, None],
        rot.slerp(old_joints, new_joints, np.repeat(weight[:, None], old_joints.shape[1], 1)),
        old_hinges + (new_hinges - old_hinges) * weight[:, None])
    analysed = analyse_baseline(baseline, config, measure_pace=False)
    old_feet = feet_ik.foot_frames(old)[0] - analysed.foot_positions
    new_feet = feet_ik.foot_frames(new)[0] - analysed.foot_positions
    wanted = old_feet + (new_feet - old_feet) * weight[:, None, None]
    held = hold_planted(wanted, analysed.planted, baseline.frame_durations, config.foot_follow_speed)
    return finish_feet(analysed, blended, held, config).to_motion(baseline)


# --------------------------------------------------------- per-frame mode
class EditState(NamedTuple):
    """What a per-frame edit applies: the coefficients, the rules' clip-wide values
    calibrated for them (the arm angles), the intensity, the pace and (style method) the
    style layer.  Cross-fades interpolate all of them; a rules target has no layer, a style
    target identity coefficients."""

    coefficients: RuleCoefficients
    calibration: dict[str, tuple]
    """{rule name: NamedTuple of floats} (:meth:`RuleSet.calibrate
    <eemc.synthesis.rule_set.RuleSet.calibrate>`)."""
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
                         {name: type(value)(*(mix(a, b) for a, b in
                                              zip(value, other.calibration[name])))
                          for name, value in self.calibration.items()},
                         mix(self.intensity, other.intensity),
                         self.pace.lerp_log(other.pace, fraction), style)


class FrameSynthesizer(SolverOwner):
    """Per-frame synthesis for characters whose poses come one at a time (thesis §4.3.2:
    "synthesized at each frame when the character controller is Policy-Based").

    Built from the baseline recorded during the character's first playback
    (thesis §5.5: "the animation has to have looped at least once"): its LMA
    feature sets (for the coefficients), its feet's sideways distance and arm
    swing, and its keyframes (on which each target's arm angles are calibrated,
    :meth:`RuleSet.calibrate <eemc.synthesis.rule_set.RuleSet.calibrate>`).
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
        self.generator = generator if generator is not None else lma_target.default_generator
        self._solver = solver if solver is not None else IKSolver(config.ik)
        self._owns_solver = solver is None
        self._style_model = style_model
        self._recorded = baseline
        self._references: dict = {}          # the generator's reference features (lma_target)
        analysed = analyse_baseline(baseline, config, measure_pace=False)
        self._features = {analysed.lma_config: analysed.features}
        # The recorded baseline analysed per LMA config; pace sensitivities added on first use.
        self._baselines = {analysed.lma_config: analysed}
        self.stats = analysed.stats
        keys = keyframe_indices(baseline.num_frames, config.keyframe_step)
        self._keyframe_pose = RulePose(*(values[keys] for values in analysed.pose))
        self.rules = rules = config.rules.rule_set
        """The rule table (:data:`eemc.synthesis.rules.RULES` unless ``config.rules`` is
        another's)."""
        self._identity_calibration = rules.calibrate(self._keyframe_pose, rules.Coefficients(),
                                                     self.stats)
        self._from = self._to = EditState(rules.Coefficients(), rules.neutral_calibration(), 0.0)
        self._fade_start = 0.0
        self._target: tuple[tuple[float, float, float], str] | None = None
        self._cycle_seconds = cycle_seconds(analysed)
        self._allowance: np.ndarray | None = None   # see _limb_allowance
        self.reset()

    # ---------------------------------------------------------- lifecycle
    def reset(self) -> None:
        """Forget the per-stream state (smoothed heading, held feet): the motion restarts."""
        self._last_time: float | None = None
        self._heading: np.ndarray | None = None
        self._feet: np.ndarray | None = None        # (2, 3) world offsets of the feet
        self._ik_start: tuple[Motion, Motion] | None = None   # last (pose, IK solution)
        self._planted: np.ndarray | None = None
        self._pelvis_mean: float | None = None      # metres, the root's running mean height
        self._easing = limb_clearance.StreamEasing(self.config.style.arm_ease_seconds)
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
            coefficients = self.rules.Coefficients()
            self._start_fade(EditState(coefficients, self._identity_calibration, intensity, pace,
                                       layer), now)
            self._target = (pad, method)
            return coefficients
        analysed = self._analysed(method)
        generated, reference = target_features(self.generator, pad, method, baseline_pad,
                                               analysed.features.shape[1], self._references)
        pace, coefficients = fit_pace_and_coefficients(
            generated, analysed, self.config, reference,
            generator_units(self.generator, method))
        calibration = self.rules.calibrate(self._keyframe_pose, coefficients, self.stats)
        self._start_fade(EditState(coefficients, calibration, intensity, pace), now)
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

    def prepare(self, methods=GENERATOR_METHODS) -> None:
        """Analyse the recorded baseline for each of ``methods`` now: the response fit's
        probe edits (:func:`batch_edit.with_response`) take about a second, which the first
        :meth:`set_target` would otherwise spend on the caller's (display) thread."""
        for method in methods:
            if check_method(method) != STYLE_METHOD:
                self._analysed(method)

    def _analysed(self, method: str) -> Baseline:
        """The recorded baseline analysed with ``method``'s generator's LMA settings (cached)."""
        lma_config = generator_lma_config(self.generator, method)
        analysed = self._baselines.get(lma_config)
        if analysed is None:
            analysed = analyse_baseline(self._recorded, self.config, lma_config, measure_pace=False,
                                        features=self.baseline_features(method))
        analysed = with_response(with_pace_sensitivities(analysed, self.config), self._solver,
                                 self.config)
        self._baselines[lma_config] = analysed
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
        coefficients, calibration, intensity, _, layer = self.state(now)
        heading = self._smoothed_heading(pose, dt)

        positions, orientations = link_frames(pose)     # the pose's cached FK, which the IK reads too
        foot_positions = positions[:, feet_ik.ANKLE_LINKS]
        foot_orientations = orientations[:, feet_ik.ANKLE_LINKS]
        planted = (lowest_sole_heights(foot_positions, foot_orientations)
                   <= config.ik.foot_contact_height)[0]
        feet = self._follow_feet(coefficients, intensity, heading, planted, dt)
        phase = None if self._phase is None else self._phase.update(planted, dt)
        rise = self._pelvis_rise(float(pose.root_positions[0, 1]), dt)
        if intensity == 0.0:
            return pose

        base = solved = PoseArrays.of(pose)
        local = None
        # a rule asks for a change (not a style target, whose coefficients are all 1): IK
        if any(abs(c - 1.0) > 1e-9 for c in coefficients.as_array().tolist()):
            local = rule_pose(positions, orientations, pose.hinge_angles, pose.root_positions,
                              heading[None])
            targets = self.rules.apply(local, coefficients, planted[None], self.stats,
                                       config.rules, calibration)
            ik_targets = targets.ik_targets(pose.root_positions, heading[None])
            # the legs are finish_feet's (it locks them on their targets below): not the IK's
            solved = self._solver.solve(pose, {name: value[0] for name, value in ik_targets.items()
                                               if name not in FEET},
                                        start=self._ik_start, place_feet=False)
            self._ik_start = (pose, solved)         # the next frame starts from this solution
            solved = self.rules.after_ik(PoseArrays.of(solved), heading[None], coefficients,
                                         config.rules)
            if intensity < 1.0:
                offsets = offsets_between(base, solved)
                solved = apply_offsets(base, *scale_offsets(*offsets, intensity))
        if layer is not None:
            solved = style_pose(solved, layer.scaled(intensity),
                                None if phase is None else np.array([phase]),
                                self._eased(dt), config.style.keep_limbs_clear,
                                self._limb_allowance())
        baseline = Baseline(motion=pose, lma_config=LMAConfig(), features=np.empty((0, NUM_FEATURES)),
                            headings=heading[None],
                            pose=local, planted=planted[None], foot_positions=foot_positions,
                            foot_orientations=foot_orientations,
                            hip_positions=positions[:, feet_ik.HIP_LINKS], stats=self.stats,
                            gait=None, sensitivities=None,
                            pelvis_rise=None if rise is None else np.array([rise]))
        solved = self.rules.every_frame(solved, coefficients, config.rules, intensity)
        bounce = self.rules.bounce_scale(coefficients, config.rules, intensity)
        return finish_feet(baseline, solved, feet[None], config, bounce=bounce).to_motion(pose)

    def _limb_allowance(self) -> np.ndarray:
        """(1, P) what each pair of the collision shapes may overlap in an edited frame: as
        much as anywhere in the recorded baseline, plus the tolerance (a batch edit compares
        frame by frame).  Computed on the first style edit, once."""
        if self._allowance is None:
            self._allowance = limb_clearance.allowance(PoseArrays.of(self._recorded)).max(
                axis=0, keepdims=True)
        return self._allowance

    def _eased(self, dt: float) -> limb_clearance.StreamEasing:
        """The stream's easing of the limbs' give-way, advanced by this frame's ``dt``."""
        self._easing.advance(dt)
        return self._easing

    def _pelvis_rise(self, height: float, dt: float) -> float | None:
        """Metres the root is above its running mean height (an exponential mean with a time
        constant of half the recorded gait cycle: per-frame mode's stand-in for batch mode's
        centred cycle mean, :func:`eemc.synthesis.baseline.pelvis_rise`); None for a baseline
        that does not step."""
        if self._cycle_seconds is None:
            return None
        if self._pelvis_mean is None:
            self._pelvis_mean = height
        else:
            keep = math.exp(-dt / (0.5 * self._cycle_seconds))
            self._pelvis_mean = keep * self._pelvis_mean + (1.0 - keep) * height
        return height - self._pelvis_mean

    def _smoothed_heading(self, pose: Motion, dt: float) -> np.ndarray:
        """Exponentially smoothed heading angle (scalar array), time constant half the window."""
        forward = rot.rotate_floats(pose.root_rotations[0].tolist(), (1.0, 0.0, 0.0))
        angle = math.atan2(-forward[2], forward[0])         # rot.heading_angle, in floats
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
        local = self.rules.foot_offsets(coefficients, self.stats, self.config.rules) * intensity
        wanted = rot.rotate_about_axis(local, 1, heading)
        if self._feet is None:
            self._feet = wanted
        else:
            stacked = hold_planted(np.stack([self._feet, wanted]),
                                   np.stack([self._planted, planted]), np.array([dt, 0.0]),
                                   self.config.foot_follow_speed)
            self._feet = stacked[1]
        self._planted = planted
        return self._feet

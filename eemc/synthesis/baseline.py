"""What the synthesizer needs of a baseline motion, computed once (thesis §5.5: the
animation is recorded during its first playback): LMA feature sets, heading frames,
body points, foot contacts, gait and pace sensitivities; and :func:`finish_feet`, which
puts an edit of it back on its footprints (the stride rule and the foot lock).

Glossary: F frames, K keyframes; heading frame as in :mod:`eemc.rotations`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from eemc import rotations as rot
from eemc.lma import LMAConfig, check_long_enough, extract_lma_features
from eemc.motion import Motion
from eemc.synthesis import feet as feet_ik
from eemc.synthesis import pace as pace_rules
from eemc.synthesis import style as style_layers
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.ik import lowest_sole_heights
from eemc.synthesis.pose_offsets import PoseArrays
from eemc.synthesis.response import Response
from eemc.synthesis.rule_pose import (BodyStats, RulePose, body_stats, multiply, rotate,
                                      rule_pose)
from eemc.synthesis.rules import leg_length, max_pelvis_raise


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
    """(F,) smoothed heading angles, radians (:func:`eemc.rotations.smoothed_headings`)."""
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
    response: "Response | None" = None
    """How the mean features follow tempo, stride and the rule coefficients
    (:func:`batch_edit.with_response`), None until measured."""
    pelvis_rise: np.ndarray | None = None
    """(F,) metres the pelvis is above its gait-cycle mean height (:func:`pelvis_rise`): the
    rise and fall the bounce rule scales; None (no bounce) for a motion that does not step."""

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
    headings = rot.smoothed_headings(motion.root_rotations, motion.frame_times,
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
    cycle = cycle_seconds(baseline)
    if cycle is not None:
        baseline = dataclasses.replace(baseline, pelvis_rise=pelvis_rise(
            motion.root_positions[:, 1], motion.frame_durations, cycle, motion.loop))
    return with_pace_sensitivities(baseline, config) if measure_pace else baseline


def pelvis_rise(heights: np.ndarray, durations: np.ndarray, cycle: float, loop: bool) -> np.ndarray:
    """(F,) metres each of ``heights`` (F,) (the root's) is above their mean over the gait
    cycle around it: a centred moving average one cycle (``cycle`` seconds, at the median
    frame step of ``durations`` (F-1,)) wide, wrapping around a looping clip, the ends held
    otherwise."""
    from scipy.ndimage import uniform_filter1d

    heights = np.asarray(heights, dtype=float)
    step = float(np.median(durations)) if len(durations) else 0.0
    width = int(round(cycle / step)) if step > 0 else 0
    if width < 2 or heights.shape[0] < 2:
        return np.zeros_like(heights)
    if loop:
        # A DeepMimic loop's last frame is its first again: the period is F - 1 frames.
        period = heights[:-1]
        mean = uniform_filter1d(period, min(width, period.shape[0]), mode="wrap")
        mean = np.append(mean, mean[0])
    else:
        mean = uniform_filter1d(heights, min(width, heights.shape[0]), mode="nearest")
    return heights - mean


def with_pace_sensitivities(baseline: Baseline, config: SynthesisConfig) -> Baseline:
    """``baseline`` with its pace sensitivities: with the pace rules on and a clip that
    steps, two probe edits (tempo and stride ``config.pace.probe_factor``) measure how its
    features respond to pace.  Returns ``baseline`` itself when they are known or cannot apply."""
    if baseline.sensitivities is not None or not (config.pace.enabled and baseline.gait.has_steps):
        return baseline
    motion, factor = baseline.motion, config.pace.probe_factor
    stride_probe = finish_feet(baseline, PoseArrays.of(motion), np.zeros((motion.num_frames, 2, 3)),
                               config, stride=factor).to_motion(motion)
    sensitivities = pace_rules.measure_sensitivities(
        baseline.features, pace_rules.retime(motion, factor), stride_probe, baseline.lma_config,
        factor)
    return dataclasses.replace(baseline, sensitivities=sensitivities)


def finish_feet(baseline: Baseline, pose: PoseArrays, foot_offsets: np.ndarray,
                 config: SynthesisConfig, stride: float = 1.0, bounce: float = 1.0) -> PoseArrays:
    """Apply the stride rule (``stride`` != 1: the root further along the same route, the
    steps longer, :func:`pace.stride_layout`) and the bounce (``bounce`` != 1: the pelvis's
    rise and fall about its cycle mean, :attr:`Baseline.pelvis_rise`, scaled by it), keep the
    pelvis low enough for planted feet to reach their targets (:func:`max_pelvis_raise`;
    below the baseline where a wider stance or a longer step needs it), then lock every
    ankle on its target."""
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
    if bounce != 1.0 and baseline.pelvis_rise is not None:
        roots[:, 1] += (bounce - 1.0) * baseline.pelvis_rise
    allowed = max_pelvis_raise(baseline.hip_positions + shift[:, None], targets,
                               baseline.foot_positions + shift[:, None],
                               leg_length(), config.rules.max_leg_extension)
    allowed = np.where(baseline.planted, allowed, np.inf).min(axis=1)
    base_height = base_roots[:, 1]
    roots[:, 1] = base_height + np.minimum(roots[:, 1] - base_height, allowed)
    quats, hinges = feet_ik.lock_leg_joints(roots, rotations, pose.joint_quaternions,
                                            pose.hinge_angles, targets, orientations)
    return PoseArrays(roots, rotations, quats, hinges)




def keyframe_indices(num_frames: int, step: int) -> np.ndarray:
    """Every ``step``-th frame from 0, and the last frame."""
    keys = np.arange(0, num_frames, step)
    if keys[-1] != num_frames - 1:
        keys = np.append(keys, num_frames - 1)
    return keys



def cycle_seconds(baseline: Baseline) -> float | None:
    """Gait-cycle duration (s) of an analysed baseline from its phase, None without steps."""
    if baseline.phase is None or baseline.motion.duration <= 0:
        return None
    cycles = np.sum(np.diff(baseline.phase) < -0.5) + (baseline.phase[-1] - baseline.phase[0])
    return float(baseline.motion.duration / cycles) if cycles > 0 else None

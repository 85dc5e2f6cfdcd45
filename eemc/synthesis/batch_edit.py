"""The rules' edit of a whole baseline in kinematic batch mode (thesis §4.3.2: "for all
keyframes as a batch"): rules on the keyframes, one PyBullet IK batch, the neck tilt,
offsets interpolated to the frames in between, intensity, stride and feet, then tempo.

:func:`edit_baseline` is what :class:`~eemc.synthesis.synthesizer.Synthesizer` runs for a
request and what :mod:`~eemc.synthesis.response` runs to measure how the features follow
the rule parameters.

Glossary: F frames, K keyframes; heading frame as in :mod:`eemc.rotations`; ``intensity``
in [0, 1] (0 = the baseline, 1 = the full edit).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import threading
from typing import Callable

import numpy as np

from eemc import rotations as rot
from eemc.errors import InputError
from eemc.lma import LMAConfig, check_long_enough, extract_lma_features
from eemc.motion import Motion
from eemc.synthesis import pace as pace_rules
from eemc.synthesis.baseline import Baseline, analyse_baseline, finish_feet, keyframe_indices
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.ik import IKSolver
from eemc.synthesis.pace import PaceFactors
from eemc.synthesis.pose_offsets import (PoseArrays, apply_offsets, hold_planted,
                                         interpolate_offsets, offsets_between, scale_offsets)
from eemc.synthesis.response import PACE_PARAMETERS, Response, measure_response
from eemc.synthesis.rule_pose import RulePose, rotate
from eemc.synthesis.rules import RuleCoefficients


def foot_offsets(baseline: Baseline, coefficients: RuleCoefficients, config: SynthesisConfig,
                 intensity: float) -> np.ndarray:
    """(F, 2, 3) world sideways offsets of the feet (g5) for every frame, scaled by intensity."""
    local = config.rules.rule_set.foot_offsets(coefficients, baseline.stats,
                                               config.rules) * intensity
    turn = rot.from_axis_angle(rot.UP, baseline.headings)
    offsets = rotate(turn[:, None], np.broadcast_to(local, (turn.shape[0], 2, 3)))
    return hold_planted(offsets, baseline.planted, baseline.motion.frame_durations,
                        config.foot_follow_speed)


def edit_baseline(baseline: Baseline, coefficients: RuleCoefficients, pace: PaceFactors,
                  keys: np.ndarray, intensity: float, solver: IKSolver, config: SynthesisConfig,
                  lap: Callable[[str], None] | None = None) -> Motion:
    """``baseline``'s motion edited by the rules with ``coefficients``, played at ``pace``.

    Args:
        keys: (K,) indices of the keyframes the rules and the IK solve.
        intensity: how much of the rules' offsets is applied (``pace`` is taken as given:
            the caller scales it).
        lap: called with each stage's name as it ends ("rules", "ik", "interpolate",
            "feet", "tempo"), for timings.
    Returns the edited motion (duration = the baseline's / ``pace.tempo``).
    """
    lap = lap or (lambda name: None)
    posed = posture_edit(baseline, coefficients, keys, intensity, solver, config, lap)
    return finish_edit(baseline, posed, coefficients, pace, intensity, config, lap)


def posture_edit(baseline: Baseline, coefficients: RuleCoefficients, keys: np.ndarray,
                 intensity: float, solver: IKSolver, config: SynthesisConfig,
                 lap: Callable[[str], None]) -> PoseArrays:
    """The rules on the keyframes, their IK batch and neck tilt, and the edit offsets
    interpolated to every frame at ``intensity``: the part of the edit the pace does not
    change (F frames, the baseline's clock and steps)."""
    motion = baseline.motion
    rules = config.rules.rule_set
    pose = RulePose(*(values[keys] for values in baseline.pose))
    targets = rules.apply(pose, coefficients, baseline.planted[keys], baseline.stats, config.rules)
    ik_targets = targets.ik_targets(motion.root_positions[keys], baseline.headings[keys])
    lap("rules")
    solved = solver.solve_motion(motion, ik_targets, keys)
    solved = rules.after_ik(PoseArrays.of(solved, keys), baseline.headings[keys], coefficients,
                            config.rules)
    lap("ik")
    offsets = interpolate_offsets(motion.frame_times[keys], motion.frame_times,
                                  *offsets_between(PoseArrays.of(motion, keys), solved))
    edited = apply_offsets(PoseArrays.of(motion), *scale_offsets(*offsets, intensity))
    lap("interpolate")
    return edited


def finish_edit(baseline: Baseline, posed: PoseArrays, coefficients: RuleCoefficients,
                pace: PaceFactors, intensity: float, config: SynthesisConfig,
                lap: Callable[[str], None]) -> Motion:
    """A :func:`posture_edit` put on its footprints (g5 and the stride), with the pelvis's
    bounce (c7) and the rules' other edits of every frame (the chest's twist c8 and sway c9), played
    at the tempo."""
    rules = config.rules.rule_set
    posed = rules.every_frame(posed, coefficients, config.rules, intensity)
    edited = finish_feet(baseline, posed, foot_offsets(baseline, coefficients, config, intensity),
                         config, pace.stride,
                         rules.bounce_scale(coefficients, config.rules, intensity))
    result = edited.to_motion(baseline.motion)
    lap("feet")
    result = pace_rules.retime(result, pace.tempo)
    lap("tempo")
    return result


# ------------------------------------------------------------ response
def mean_features(motion: Motion, lma_config: LMAConfig) -> np.ndarray:
    """(F,) the mean LMA feature set of ``motion``, read as the classifier reads it
    (resampled to its frame step where the motion's frames are another, e.g. after a
    tempo change)."""
    from eemc.classifier import at_classifier_rate

    features = np.asarray(extract_lma_features(at_classifier_rate(motion), lma_config), dtype=float)
    if features.ndim != 2 or features.shape[0] == 0:
        raise ValueError("the probe edit is too short for one LMA feature set")
    return features.mean(axis=0)


def with_response(baseline: Baseline, solver: IKSolver, config: SynthesisConfig) -> Baseline:
    """``baseline`` with its measured :class:`~eemc.synthesis.response.Response` (1 + 4P
    probe edits of at most ``config.response.seconds`` of it, each read by
    :func:`mean_features`).  Returns ``baseline`` itself when it has one already or the
    configuration fits by Eq. 4.1.  The pace parameters take part only where the clip
    steps and the pace rules are on."""
    settings = config.response
    if baseline.response is not None or settings.fit != "response":
        return baseline
    key = _response_key(baseline, config)
    with _RESPONSES_LOCK:
        measured = _RESPONSES.get(key)
    if measured is None:
        measured = _measure(baseline, solver, config)      # outside the lock: seconds
        with _RESPONSES_LOCK:
            _RESPONSES[key] = measured
            while len(_RESPONSES) > RESPONSE_CACHE_SIZE:    # the oldest goes first
                _RESPONSES.pop(next(iter(_RESPONSES)))
    return dataclasses.replace(baseline, response=measured)


RESPONSE_CACHE_SIZE = 16
"""Responses remembered per process (the app reopening a clip, a report editing one baseline
with several synthesizers): each costs 93 probe edits (53 single, 40 for the arm rules' pairs)."""
_RESPONSES: dict[tuple, Response] = {}
_RESPONSES_LOCK = threading.Lock()


def forget_responses() -> None:
    """Empty the per-process memory of responses (a benchmark's cold request measures one)."""
    with _RESPONSES_LOCK:
        _RESPONSES.clear()


def _response_key(baseline: Baseline, config: SynthesisConfig) -> tuple:
    """What a response depends on: the motion's frames (by content, to 1e-12: a copy whose
    quaternions were normalised once more is the same motion), the LMA settings and every
    synthesis setting."""
    digest = hashlib.sha256()
    motion = baseline.motion
    for values in (motion.frame_durations, motion.root_positions, motion.root_rotations,
                   motion.joint_quaternions, motion.hinge_angles):
        # + 0.0 turns a rounded -0.0 into 0.0, whose bytes differ
        digest.update(np.ascontiguousarray(np.round(values, 12) + 0.0, dtype=float).tobytes())
    digest.update(bytes([motion.loop]))
    return (digest.hexdigest(), json.dumps(baseline.lma_config.to_dict(), sort_keys=True),
            json.dumps(config.to_dict(), sort_keys=True))


def _measure(baseline: Baseline, solver: IKSolver, config: SynthesisConfig) -> Response:
    """The probe edits of :func:`with_response`."""
    settings = config.response
    probe = baseline
    motion = baseline.motion
    if motion.duration > settings.seconds:
        count = int(np.searchsorted(motion.frame_times, settings.seconds, side="right"))
        cropped = motion.slice(0, max(count, 2)).replace(loop=False)
        try:
            check_long_enough(cropped, baseline.lma_config)
            probe = analyse_baseline(cropped, config, baseline.lma_config, measure_pace=False)
        except InputError:     # the crop holds no full window or step: probe the whole clip
            probe = baseline
    with_pace = bool(config.pace.enabled and probe.gait.has_steps)
    rules = config.rules.rule_set
    num_coefficients = len(rules.Coefficients().as_array())
    keys = keyframe_indices(probe.motion.num_frames, settings.keyframe_step)

    identity = rules.Coefficients()
    unposed = (lambda name: None)
    identity_pose = posture_edit(probe, identity, keys, 1.0, solver, config, unposed)

    def edit_features(theta: np.ndarray) -> np.ndarray:
        pace, coefficients = pace_rules.split_parameters(theta, rules.Coefficients, with_pace)
        # The tempo and stride probes keep the identity's posture: its IK is solved once.
        posed = identity_pose if coefficients == identity else posture_edit(
            probe, coefficients, keys, 1.0, solver, config, unposed)
        edited = finish_edit(probe, posed, coefficients, pace, 1.0, config, unposed)
        return mean_features(edited, probe.lma_config)

    return measure_response(edit_features, num_coefficients, with_pace, settings,
                            interacting_indices(settings, rules.coefficient_names, with_pace))


def interacting_indices(settings, coefficient_names: tuple[str, ...], with_pace: bool) -> list[int]:
    """Indices into theta of ``settings.interacting`` (a :class:`ResponseConfig`): the pace
    parameters first when ``with_pace`` (a pace name without pace is left out)."""
    names = (list(PACE_PARAMETERS) if with_pace else []) + list(coefficient_names)
    known = set(PACE_PARAMETERS) | set(coefficient_names)
    unknown = [name for name in settings.interacting if name not in known]
    if unknown:
        raise ValueError(f"ResponseConfig.interacting: no parameter {unknown[0]!r} "
                         f"(the rules' are {', '.join(coefficient_names)})")
    return [names.index(name) for name in settings.interacting if name in names]

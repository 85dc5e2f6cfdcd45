"""How good an edit is: the classifier's verdict and what the edit did to the body and feet.

Used by ``scripts/synthesis_report.py``, ``benchmarks/synthesis_latency.py``
and the tests.  Every number compares an edited motion with its baseline.  An
edit may run on its own clock (the tempo rule: duration = the baseline's /
tempo), so each edited frame is compared with the baseline *at the same phase*:
the baseline sampled at the edited frame's time times the tempo
(:func:`aligned_baseline`; the same frames when the tempo is 1):

- ``pad_error``: Euclidean distance in PAD space between the classifier's
  final prediction (thesis Alg. 4.2) on the edited motion and the target.
- ``nearest``: the preset closest to that prediction (``hit`` when it is the
  target emotion).
- ``mean_joint_displacement``: metres, mean over frames and the 15 link
  origins of |edited - baseline|, each pose taken relative to its own root's
  ground point (so it measures the pose, not the pelvis's height alone).
- ``root_path_error``: metres, largest horizontal (x, z) distance between
  the edited root and the baseline's root *path* (the polyline of its ground
  positions, continued along its end directions, or periodically for a loop):
  the lateral deviation after arc-length matching, 0 when the route is kept
  whatever the pace.  ``route_error``: the same between the two routes, each
  root path averaged over a second of the baseline's clock (:func:`route_error`:
  the steps' sway taken out).  ``duration_error``: seconds between the edit's duration
  and the baseline's divided by the edit's tempo.
- ``contact_order_kept``: the feet land in the same order, as many times
  (:func:`landing_order`, a foot down where it is planted, below), in the edit as in the
  baseline.
- ``tempo``: baseline duration / edited duration; ``stride``: the edited root's
  ground distance / the baseline's.
- feet: ``min_sole_height`` (metres above y = 0 of the lowest foot-box corner,
  over all frames), ``new_penetration`` (deepest that any sole goes below
  both the floor and its own baseline height; 0 = none), ``planted_slide``
  (metres, the largest extra horizontal ankle movement between two
  consecutive frames in which the baseline foot was planted, beyond what
  the baseline itself moved) and ``planted_lift`` (the largest rise of a
  planted ankle above its baseline height).  A baseline foot is *planted*
  where the lowest corner of its box is within the contact height of the
  floor and its ankle moves slower than :data:`feet.STILL_SPEED` on the ground:
  a foot that grazes the floor at 2-4 m/s as it swings through is not
  planted, and a longer stride rightly moves it further.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from eemc import body_contact
from eemc.motion import Motion
from eemc.pad_regressor import PadModel
from eemc.synthesis.feet import STILL_SPEED, foot_frames, still_feet
from eemc.synthesis.ik import lowest_sole_heights
from eemc.synthesis.pace import PaceConfig, tempo_of
from eemc.rotations import windowed_mean


ROUTE_WINDOW = PaceConfig.route_window_seconds
"""Seconds over which :func:`route_error` averages a root path into a route (the stride
rule's own route window)."""


@dataclass(frozen=True)
class FootReport:
    min_sole_height: float
    baseline_min_sole_height: float
    new_penetration: float
    planted_slide: float
    planted_lift: float


def aligned_baseline(baseline: Motion, edited: Motion) -> Motion:
    """The baseline at the edit's frames' phases: one frame per edited frame (its time times
    the tempo), with the edit's frame durations; the baseline itself at tempo 1 and equal frames."""
    tempo = tempo_of(baseline, edited)
    if edited.num_frames == baseline.num_frames and np.allclose(edited.frame_durations,
                                                                baseline.frame_durations):
        return baseline
    times = np.minimum(edited.frame_times * tempo, baseline.duration)
    sampled = baseline.sample(times) if baseline.num_frames > 1 else baseline
    return sampled.replace(frame_durations=edited.frame_durations)


def landing_order(motion: Motion, contact_height: float = 0.02,
                  planted_speed: float = STILL_SPEED) -> list[int]:
    """Which foot lands (0 left, 1 right) at each touchdown, in order; a foot landing again
    before the other one lands counts once (the contact order of the steps).  A foot is down
    where it is *planted* as the module docstring says: near the floor and still.  By height
    alone a shuffling walk (the bundled Bandai sad walk's swing foot rises above 2 cm for only
    a few frames a step) has both feet down nearly always, and a swing a few millimetres lower
    made a step disappear.  A looping clip is read round its loop: the step from its last
    frame to its first counts, and one foot landing at both ends counts once;
    :func:`same_landing_order` compares two loops' orders as cycles (an edit whose foot lands a
    frame before the loop closes, where its baseline's lands just after, keeps the order).
    """
    positions, orientations = foot_frames(motion)
    planted = still_feet(positions, lowest_sole_heights(positions, orientations) <= contact_height,
                         motion.frame_durations, planted_speed)
    before = (np.roll(planted, 1, axis=0) if motion.loop
              else np.concatenate([planted[:1], planted[:-1]]))
    landed = planted & ~before
    events = [(frame, foot) for foot in (0, 1) for frame in np.flatnonzero(landed[:, foot])]
    order = [foot for _, foot in sorted(events)]
    order = [foot for i, foot in enumerate(order) if i == 0 or foot != order[i - 1]]
    if motion.loop and len(order) > 1 and order[0] == order[-1]:
        order = order[:-1]             # the loop's last landing and its first are one foot's
    return order


def same_landing_order(edited: list[int], baseline: list[int], loop: bool) -> bool:
    """Whether two :func:`landing_order` results agree: equal, or for a looping clip the same
    cycle of landings started at another step."""
    if edited == baseline:
        return True
    if not loop or len(edited) != len(baseline):
        return False
    return any(edited[i:] + edited[:i] == baseline for i in range(1, len(edited)))


def foot_report(baseline: Motion, edited: Motion, contact_height: float = 0.02,
                planted_speed: float = STILL_SPEED, tempo: float | None = None) -> FootReport:
    """Floor contact and foot skating of ``edited`` against ``baseline`` (see module docstring).

    ``tempo``: given, ``baseline`` is already :func:`aligned_baseline` and the edit runs at
    this tempo (how :func:`evaluate_edit` calls it, having aligned it once)."""
    if tempo is None:
        tempo = tempo_of(baseline, edited)
        baseline = aligned_baseline(baseline, edited)
    base_positions, base_orientations = foot_frames(baseline)
    positions, orientations = foot_frames(edited)
    base_soles = lowest_sole_heights(base_positions, base_orientations)
    soles = lowest_sole_heights(positions, orientations)
    penetration = np.maximum(np.minimum(base_soles, 0.0) - soles, 0.0)
    # the baseline's own time between two edited frames is their duration times the tempo
    planted = still_feet(base_positions, base_soles <= contact_height,
                         edited.frame_durations * tempo, planted_speed)
    both = planted[1:] & planted[:-1]
    step = lambda p: np.linalg.norm(np.diff(p[..., [0, 2]], axis=0), axis=-1)
    slide = np.where(both, step(positions) - step(base_positions), 0.0)
    lift = np.where(planted, positions[..., 1] - base_positions[..., 1], 0.0)
    return FootReport(min_sole_height=float(soles.min()),
                      baseline_min_sole_height=float(base_soles.min()),
                      new_penetration=float(penetration.max()),
                      planted_slide=float(max(slide.max(initial=0.0), 0.0)),
                      planted_lift=float(max(lift.max(initial=0.0), 0.0)))


def mean_joint_displacement(baseline: Motion, edited: Motion) -> float:
    """Metres: mean |edited - baseline| of the link origins relative to the root's ground point
    (at the same phase, :func:`aligned_baseline`)."""
    baseline = aligned_baseline(baseline, edited)

    def relative(motion: Motion) -> np.ndarray:
        ground = np.array(motion.root_positions)
        ground[:, 1] = 0.0
        return motion.link_positions - ground[:, None]
    return float(np.linalg.norm(relative(edited) - relative(baseline), axis=-1).mean())


def root_path_error(baseline: Motion, edited: Motion) -> float:
    """Metres: largest horizontal distance from the edited root to the baseline's root path
    (a polyline, extended straight past its ends, or by whole loops for a looping clip)."""
    path = baseline.root_positions[:, [0, 2]]
    if baseline.loop and baseline.num_frames > 2:
        shift = path[-1] - path[0]
        reach = np.linalg.norm(edited.root_positions[:, [0, 2]] - path[0], axis=-1).max()
        cycles = int(np.ceil(reach / max(np.linalg.norm(shift), 1e-9))) + 1 \
            if np.linalg.norm(shift) > 1e-6 else 0
        path = np.concatenate([path[:-1] + n * shift for n in range(-1, cycles + 1)])
    else:
        far = 1e3
        ends = []
        for end, inner in ((path[0], path[min(1, len(path) - 1)]), (path[-1], path[max(len(path) - 2, 0)])):
            direction = end - inner
            norm = np.linalg.norm(direction)
            ends.append(end + far * direction / norm if norm > 1e-9 else end)
        path = np.concatenate([[ends[0]], path, [ends[1]]])
    points = edited.root_positions[:, [0, 2]]
    a, b = path[:-1], path[1:]
    ab = b - a
    length = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    fraction = np.clip(np.einsum("fsk,sk->fs", points[:, None] - a[None], ab) / length, 0.0, 1.0)
    nearest = a[None] + fraction[..., None] * ab[None]
    return float(np.linalg.norm(points[:, None] - nearest, axis=-1).min(axis=1).max())


def route_error(baseline: Motion, edited: Motion, window: float = ROUTE_WINDOW) -> float:
    """Metres: :func:`root_path_error` between the two *routes*: each root's ground path
    averaged over ``window`` seconds of the baseline's clock (the edit's window is that over
    its tempo), which takes out the sway of each step.  An edit with shorter steps sways
    at a shorter spacing along the same route, so its root leaves the baseline's swaying
    root path by up to twice the sway while its route stays on the baseline's."""
    tempo = tempo_of(baseline, edited)

    def route(motion: Motion, seconds: float) -> Motion:
        if motion.num_frames < 3:
            return motion
        roots = np.array(motion.root_positions)
        shift = roots[-1] - roots[0] if motion.loop else None
        roots[:, [0, 2]] = windowed_mean(roots[:, [0, 2]], motion.frame_times, seconds,
                                         motion.loop, None if shift is None else shift[[0, 2]])
        return motion.replace(root_positions=roots)
    return root_path_error(route(baseline, window), route(edited, window / tempo))


def ground_distance(motion: Motion) -> float:
    """Metres the root travels on the ground over the clip."""
    return float(np.linalg.norm(np.diff(motion.root_positions[:, [0, 2]], axis=0), axis=-1).sum())


@dataclass(frozen=True)
class EditReport:
    target_pad: tuple[float, float, float]
    predicted_pad: tuple[float, float, float] | None
    pad_error: float | None
    nearest: str | None
    mean_joint_displacement: float
    root_path_error: float
    duration_error: float
    feet: FootReport
    contact_order_kept: bool = True
    route_error: float = 0.0
    tempo: float = 1.0
    stride: float = 1.0
    body_penetration: float = 0.0
    body_penetration_pair: str | None = None

    def hit(self, emotion: str) -> bool:
        return self.nearest == emotion

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_edit(baseline: Motion, edited: Motion, target_pad, regressor: PadModel | None = None,
                  contact_height: float = 0.02) -> EditReport:
    """All the numbers of the module docstring; the PAD ones need a classifier ``regressor``."""
    predicted = error = nearest = None
    if regressor is not None:
        from eemc.classifier import classify_motion

        final = classify_motion(regressor, edited).final
        predicted = tuple(float(v) for v in final.pad)
        error = float(math.dist(predicted, target_pad))
        nearest = final.emotion
    tempo = tempo_of(baseline, edited)
    distance = ground_distance(baseline)
    aligned = aligned_baseline(baseline, edited)      # once, for the per-frame comparisons
    body, pair = body_contact.new_penetration(aligned, edited)
    return EditReport(
        target_pad=tuple(float(v) for v in target_pad), predicted_pad=predicted, pad_error=error,
        nearest=nearest, mean_joint_displacement=mean_joint_displacement(aligned, edited),
        root_path_error=root_path_error(baseline, edited),
        route_error=route_error(baseline, edited),
        duration_error=abs(edited.duration - baseline.duration / tempo),
        feet=foot_report(aligned, edited, contact_height, tempo=tempo),
        contact_order_kept=same_landing_order(landing_order(edited, contact_height),
                                              landing_order(baseline, contact_height),
                                              baseline.loop and edited.loop),
        tempo=tempo, stride=ground_distance(edited) / distance if distance > 1e-9 else 1.0,
        body_penetration=body, body_penetration_pair=pair)

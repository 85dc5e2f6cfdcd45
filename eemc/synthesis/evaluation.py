"""How good an edit is: the classifier's verdict and what the edit did to the body and feet.

Used by ``scripts/synthesis_report.py``, ``benchmarks/synthesis_latency.py``
and the tests.  Every number compares an edited motion with its baseline
(same frames):

- ``pad_error``: Euclidean distance in PAD space between the classifier's
  final prediction (thesis Alg. 4.2) on the edited motion and the target.
- ``nearest``: the preset closest to that prediction (``hit`` when it is the
  target emotion).
- ``mean_joint_displacement``: metres, mean over frames and the 15 link
  origins of |edited - baseline|, each pose taken relative to its own root's
  ground point (so it measures the pose, not the pelvis's height alone).
- ``root_path_error``: metres, largest horizontal (x, z) distance between
  the two root paths.  ``duration_error``: seconds.
- feet: ``min_sole_height`` (metres above y = 0 of the lowest foot-box corner,
  over all frames), ``new_penetration`` (deepest that any sole goes below
  both the floor and its own baseline height; 0 = none), ``planted_slide``
  (metres, the largest extra horizontal ankle movement between two
  consecutive frames in which the baseline foot was planted, beyond what
  the baseline itself moved) and ``planted_lift`` (the largest rise of a
  planted ankle above its baseline height).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from eemc.motion import Motion
from eemc.synthesis.feet import foot_frames
from eemc.synthesis.ik import lowest_sole_heights


@dataclass(frozen=True)
class FootReport:
    min_sole_height: float
    baseline_min_sole_height: float
    new_penetration: float
    planted_slide: float
    planted_lift: float


def foot_report(baseline: Motion, edited: Motion, contact_height: float = 0.02) -> FootReport:
    """Floor contact and foot skating of ``edited`` against ``baseline`` (see module docstring)."""
    base_positions, base_orientations = foot_frames(baseline)
    positions, orientations = foot_frames(edited)
    base_soles = lowest_sole_heights(base_positions, base_orientations)
    soles = lowest_sole_heights(positions, orientations)
    penetration = np.maximum(np.minimum(base_soles, 0.0) - soles, 0.0)
    planted = base_soles <= contact_height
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
    """Metres: mean |edited - baseline| of the link origins relative to the root's ground point."""
    def relative(motion: Motion) -> np.ndarray:
        ground = np.array(motion.root_positions)
        ground[:, 1] = 0.0
        return motion.link_positions - ground[:, None]
    return float(np.linalg.norm(relative(edited) - relative(baseline), axis=-1).mean())


def root_path_error(baseline: Motion, edited: Motion) -> float:
    """Metres: largest horizontal distance between the two root paths."""
    difference = edited.root_positions[:, [0, 2]] - baseline.root_positions[:, [0, 2]]
    return float(np.linalg.norm(difference, axis=-1).max())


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

    def hit(self, emotion: str) -> bool:
        return self.nearest == emotion

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_edit(baseline: Motion, edited: Motion, target_pad, regressor=None,
                  contact_height: float = 0.02) -> EditReport:
    """All the numbers of the module docstring; the PAD ones need a classifier ``regressor``."""
    predicted = error = nearest = None
    if regressor is not None:
        from eemc.classifier import classify_motion

        final = classify_motion(regressor, edited).final
        predicted = tuple(float(v) for v in final.pad)
        error = float(math.dist(predicted, target_pad))
        nearest = final.emotion
    return EditReport(
        target_pad=tuple(float(v) for v in target_pad), predicted_pad=predicted, pad_error=error,
        nearest=nearest, mean_joint_displacement=mean_joint_displacement(baseline, edited),
        root_path_error=root_path_error(baseline, edited),
        duration_error=abs(edited.duration - baseline.duration),
        feet=foot_report(baseline, edited, contact_height))

"""An optional tracking term in the Spacetime Bounds reward: links kept as upright as the reference's.

Spacetime Bounds rewards survival alone (1 per control step inside the bounds):
anything within the bounds is as good as the reference.  A policy may therefore
sway the pelvis and chest far more than the reference does and still score
full marks, and for a style reference the sway is part of what the style is
read from (the classifier's ``trunk_sway``, the independent reader's posture).
The paper's stylistic exploration adds a style reward to the survival reward;
this is one, aimed at tracking instead of exploring:

    r = (1 - w) + w · exp(-k · mean_l θ_l² - k_h · Δh²)

per control step that does not fail (0 on the step that fails, as before),
where θ_l is the angle, radians, between link l's up axis (its +Y) in the
simulation and in the reference at the same time, over the links named, and
Δh the root's height above the reference's, metres (k_h = 0 by default: off;
it pays for the reference's bounce, the pelvis's rise and fall over a step).  The
up axis ignores the turn about the vertical (heading drift is the bounds'
business) and the twist about the bone, so for the root and the chest it is
their tilt and for a limb its direction.  With w = 0 (no ``tracking`` in the
environment's arguments) the reward is the binary survival reward.

A policy warm-started from a survival-only checkpoint keeps surviving (every
step alive still earns at least 1 - w) and is pushed toward the reference's
posture.  Evaluation scores survival as before (``training.evaluate``); the
tracking shows in ``eval/return`` (at most the length).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError

DEFAULT_LINKS: tuple[str, ...] = ("root", "chest", "neck")


@dataclass(frozen=True)
class TrackingConfig:
    """The tracking term (module docstring).

    Attributes:
        weight: w in (0, 1], the share of each step's reward that tracking decides.
        scale: k > 0, 1/rad²: at k = 20 a mean tilt error of 10° keeps exp(-0.61) = 0.54.
        links: the tracked links, names from ``humanoid.LINK_NAMES``.
        height_scale: k_h >= 0, 1/m²: at 400 a root 5 cm off its reference's height keeps exp(-1).
    """

    weight: float = 0.5
    scale: float = 20.0
    links: tuple[str, ...] = DEFAULT_LINKS
    height_scale: float = 0.0

    @classmethod
    def from_arguments(cls, value) -> "TrackingConfig | None":
        """The config from the environment argument ``tracking`` (a mapping or None).

        Raises:
            InputError: an unknown key, a weight outside (0, 1], a scale ≤ 0, an unknown link.
        """
        if value is None:
            return None
        if not isinstance(value, dict):
            raise InputError("tracking must be a mapping of weight, scale, links, height_scale; "
                             f"got {value!r}")
        unknown = sorted(set(value) - {"weight", "scale", "links", "height_scale"})
        if unknown:
            raise InputError(f"tracking has unknown keys {', '.join(unknown)} "
                             "(weight, scale, links, height_scale)")
        config = cls(weight=float(value.get("weight", cls.weight)),
                     scale=float(value.get("scale", cls.scale)),
                     links=tuple(value.get("links", DEFAULT_LINKS)),
                     height_scale=float(value.get("height_scale", cls.height_scale)))
        if not 0.0 < config.weight <= 1.0 or not math.isfinite(config.weight):
            raise InputError(f"tracking weight must be in (0, 1], got {config.weight}")
        if not config.scale > 0.0 or not math.isfinite(config.scale):
            raise InputError(f"tracking scale must be positive, got {config.scale}")
        if not config.height_scale >= 0.0 or not math.isfinite(config.height_scale):
            raise InputError(f"tracking height_scale must be >= 0, got {config.height_scale}")
        bad = [name for name in config.links if name not in hum.LINK_INDEX]
        if bad or not config.links:
            raise InputError(f"tracking links must be names from {', '.join(hum.LINK_NAMES)}; "
                             f"got {list(config.links)}")
        return config

    @functools.cached_property
    def link_indices(self) -> np.ndarray:
        """(L,) indices into ``humanoid.LINK_NAMES`` (computed once: read every control step)."""
        return np.array([hum.LINK_INDEX[name] for name in self.links])


def up_axes(rotations: np.ndarray) -> np.ndarray:
    """(..., 3) unit up axes (+Y) of link rotations (..., 4)."""
    return rot.rotate(rotations, rot.UP)


def tilt_errors(simulated_up: np.ndarray, reference_up: np.ndarray) -> np.ndarray:
    """(L,) radians between simulated and reference up axes (L, 3)."""
    cosine = np.sum(simulated_up * reference_up, axis=-1)
    norms = np.linalg.norm(simulated_up, axis=-1) * np.linalg.norm(reference_up, axis=-1)
    return np.arccos(np.clip(cosine / norms, -1.0, 1.0))


def tracking_reward(config: TrackingConfig, simulated_up: np.ndarray,
                    reference_up: np.ndarray, height_error: float = 0.0) -> float:
    """One surviving step's reward, in [1 - w, 1], from the tracked links' up axes (L, 3)
    and the root's height above the reference's, metres."""
    errors = tilt_errors(simulated_up, reference_up)
    return float((1.0 - config.weight) + config.weight * math.exp(
        -config.scale * float(np.mean(errors ** 2)) - config.height_scale * height_error ** 2))

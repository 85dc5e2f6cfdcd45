"""Settings and input checks of the synthesizer (:mod:`eemc.synthesis.synthesizer`,
:mod:`eemc.synthesis.frame_synthesizer`): the synthesis methods, :class:`SynthesisConfig`
(saved as JSON next to what it produces) and the style method's :class:`StyleConfig`.

Glossary: ``pad`` (3,) Pleasure, Arousal, Dominance in [-1, 1]; ``intensity`` in [0, 1]
(0 = the baseline, 1 = the full edit).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from eemc import generators
from eemc.errors import InputError
from eemc.synthesis.coefficients import DEFAULT_BOUNDS
from eemc.synthesis.ik import IKConfig
from eemc.synthesis.pace import PaceConfig
from eemc.synthesis.response import ResponseConfig
from eemc.synthesis.rules import RuleConfig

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
    keep_limbs_clear: bool = True
    """Keep the limbs out of the body and the hinges in range
    (:mod:`~eemc.synthesis.limb_clearance`); False: the layer's offsets as they are
    (``scripts/limb_contacts.py`` compares the two)."""
    arm_ease_seconds: float = 0.1
    """A limb that gives way to keep out of the body (:mod:`~eemc.synthesis.limb_clearance`)
    starts and ends doing so over this many seconds on either side of the contact."""

    def __post_init__(self) -> None:
        for name in ("tempo_bounds", "stride_bounds"):
            low, high = (float(v) for v in getattr(self, name))
            if not (0.0 < low <= 1.0 <= high and math.isfinite(high)):
                raise ValueError(f"StyleConfig.{name} must satisfy 0 < low <= 1 <= high")
            object.__setattr__(self, name, (low, high))
        for name in ("max_foot_offset", "arm_ease_seconds"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"StyleConfig.{name} must be a finite number >= 0")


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
    """Gains and limits of the rules (g1-g6 and the bounce, c7)."""
    pace: PaceConfig = field(default_factory=PaceConfig)
    """The tempo and stride rules (pace.py)."""
    response: ResponseConfig = field(default_factory=ResponseConfig)
    """How tempo, stride and the rule coefficients are fitted: closed-loop through the
    edit's measured response (response.py, the default) or the thesis's Eq. 4.1."""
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
        data["response"]["coefficient_bounds"] = list(self.response.coefficient_bounds)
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
        if "response" in data:
            response = dict(data["response"])
            if "coefficient_bounds" in response:
                response["coefficient_bounds"] = tuple(response["coefficient_bounds"])
            data["response"] = ResponseConfig(**response)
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

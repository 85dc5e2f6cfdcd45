"""The settings of a live session (thesis Table 6.1 plus timing).

Units: seconds, Hz.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

RATE_HZ = 30.0
"""Display frames per second (DeepMimic's control rate; the policy character steps at it)."""

CROSSFADE_SECONDS = 0.5
"""Time an applied kinematic edit takes to blend in (smoothstep weights)."""


@dataclass(frozen=True)
class LiveConfig:
    """Settings of a live session (thesis Table 6.1 plus timing)."""

    method: str = "ae"
    """Synthesis method (``--ms``): "ae" or "direct" (the rules driven by that PAD -> LMA
    generator) or "style" (the learned style layers)."""
    show_reference: bool = False
    """Also show the orange reference character (the unedited baseline)."""
    record_lma: str | None = None
    """Listing 5.1 feature records of the session are written here on close."""
    record_mocap: str | None = None
    """The main character's displayed motion is written here (DeepMimic JSON) on close."""
    rate_hz: float = RATE_HZ
    """Display frames per second."""
    crossfade_seconds: float = CROSSFADE_SECONDS
    """Blend time of an applied kinematic edit."""
    classifier_folder: str | None = None
    """The LMA -> PAD model folder (default: the shipped one)."""
    generator_folder: str | None = None
    """The generators folder (default: the shipped ``models/generators_gait``)."""

    def __post_init__(self) -> None:
        from eemc.synthesis.config import check_method

        check_method(self.method)
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be positive, not {self.rate_hz}")
        if not (math.isfinite(self.crossfade_seconds) and self.crossfade_seconds >= 0):
            raise ValueError(f"crossfade_seconds must be >= 0, not {self.crossfade_seconds}")

"""A clip made ready to be a Spacetime Bounds reference for a policy trained on the walk.

The shipped walk policy imitates DeepMimic's ``humanoid3d_walk``: it travels along +X
(``heading_vec`` [1, 0, 0]), starts at the origin and its soles touch the floor.  Its
observation holds the root's orientation in the world frame (``use_global_root_ori``),
so a policy warm-started from it expects a reference that travels the same way: a clip
converted from motion capture (a Bandai walk travels along +Z, its soles up to 3 cm
under the floor) is first turned about the vertical so its root's net displacement
points along +X, moved so its first frame's root is above the origin, and lifted or
lowered so its lowest sole point is on the floor (y = 0).  Its joint rotations, timing
and looping are kept.
"""
from __future__ import annotations

import math

import numpy as np

from eemc import rotations as rot
from eemc.conversion_quality import lowest_sole_point
from eemc.errors import InputError
from eemc.motion import Motion

MIN_TRAVEL_METRES = 0.05
"""A clip whose root moves less than this over the ground has no direction of travel."""


def travel_heading(motion: Motion) -> float:
    """Radians about +Y of the root's net ground displacement (0 along +X, as
    :func:`eemc.rotations.heading_angle` measures headings).

    Raises:
        InputError: the root moves less than :data:`MIN_TRAVEL_METRES` over the ground.
    """
    shift = motion.root_positions[-1] - motion.root_positions[0]
    if math.hypot(shift[0], shift[2]) < MIN_TRAVEL_METRES:
        raise InputError(f"the clip's root moves {math.hypot(shift[0], shift[2]):.3f} m over the "
                         f"ground; a reference must travel at least {MIN_TRAVEL_METRES} m")
    return float(math.atan2(-shift[2], shift[0]))


def placed_reference(motion: Motion) -> Motion:
    """``motion`` travelling along +X from the origin, its lowest sole on the floor (module docstring)."""
    turn = rot.from_axis_angle(rot.UP, -travel_heading(motion))
    start = motion.root_positions[0] * np.array([1.0, 0.0, 1.0])
    positions = rot.rotate(turn, motion.root_positions - start)
    turned = motion.replace(root_positions=positions,
                            root_rotations=rot.normalize(rot.multiply(turn, motion.root_rotations)))
    lift = -lowest_sole_point(turned)
    return turned.replace(root_positions=positions + np.array([0.0, lift, 0.0]))


def reference_config(min_tempo: float | None = None, min_stride: float | None = None,
                     method: str = "style"):
    """The synthesizer settings an emotion reference is made with (``scripts/emotion_references.py``,
    ``benchmarks/conditioned_between.py``): the default :class:`SynthesisConfig` with the style
    method's lowest tempo and stride raised to ``min_tempo`` and ``min_stride`` where given (a
    slow emotion's posture at full intensity, at more pace: what PD tracking of a policy
    warm-started on the walk follows).  InputError, naming the ``--min-tempo`` / ``--min-stride``
    options, for a value outside [the default lowest, 1] (the highest stays the default's), or
    for a floor with another ``method`` (the rules fit their own pace)."""
    from dataclasses import replace

    from eemc.synthesis.config import STYLE_METHOD, SynthesisConfig

    config = SynthesisConfig()
    if method != STYLE_METHOD and (min_tempo is not None or min_stride is not None):
        raise InputError(f"--min-tempo and --min-stride apply to the style method, not {method}")
    style = config.style
    bounds = {}
    for name, value, (low, high) in (("tempo", min_tempo, style.tempo_bounds),
                                     ("stride", min_stride, style.stride_bounds)):
        if value is None:
            continue
        if not low <= value <= 1.0:
            raise InputError(f"--min-{name} must be in [{low:g}, 1], not {value:g}")
        bounds[f"{name}_bounds"] = (float(value), high)
    return replace(config, style=replace(style, **bounds)) if bounds else config

"""A camera that follows the character, shared by the offline renderer and the live viewer.

Conventions (see :mod:`eemc.rotations`): metres, seconds, radians, Y up.  The
camera sits in the character's heading frame (+X forward, +Z right) at
``azimuth`` radians from the forward axis towards the right side and
``elevation`` radians above the horizon, ``distance`` metres from the target,
and looks at the target.

The default azimuth puts the camera in front of the character and to its
right, so a reference character standing on the main character's left (see
:func:`left_of`) appears on the right of the picture, as in the
thesis's display window (§5.7.2, Figure 5.10: main left, reference right).

The camera looks at the middle of the characters' roots at a fixed height
(so it does not bob with every step) and backs off when they spread apart.
Its heading is low-pass filtered: a walking root yaws several degrees each
step, which would swing the view.  The filter is causal, so the live viewer
and the renderer frame a motion the same way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eemc import rotations as rot
from eemc.motion import Motion


@dataclass(frozen=True)
class CameraConfig:
    """Where the following camera sits relative to the character."""

    azimuth: float = math.radians(35.0)
    """Radians from the character's forward axis towards its right side."""
    elevation: float = math.radians(12.0)
    """Radians above the horizon."""
    distance: float = 3.2
    """Metres from the camera to the target, at least; further when a wide scene needs it."""
    margin: float = 1.2
    """Metres of ground kept in view on each side of the characters' span."""
    target_height: float = 0.85
    """Height, metres, of the point looked at (about the humanoid3d's pelvis)."""
    heading_smoothing_time: float = 1.0
    """Time constant, seconds, of the first-order low-pass filter on the heading."""
    fov: float = 45.0
    """Vertical field of view in degrees (PyBullet's unit)."""


def circular_mean(angles: np.ndarray) -> float:
    """Mean direction, radians, of angles (N,) in radians."""
    angles = np.asarray(angles, dtype=float)
    return float(np.arctan2(np.mean(np.sin(angles)), np.mean(np.cos(angles))))


def heading_axes(heading: float) -> tuple[np.ndarray, np.ndarray]:
    """World forward and right unit vectors (3,) of the heading frame at ``heading`` radians."""
    forward = np.array([math.cos(heading), 0.0, -math.sin(heading)])
    right = np.array([math.sin(heading), 0.0, math.cos(heading)])
    return forward, right


def left_of(motion: Motion, spacing: float) -> np.ndarray:
    """(3,) metres: ``spacing`` to the left of ``motion``'s character in its mean heading frame."""
    _, right = heading_axes(circular_mean(motion.headings))
    return -spacing * right


class FollowCamera:
    """A camera following the characters' roots, with a low-pass-filtered heading.

    Call :meth:`update` once per shown frame.  ``aspect`` is the picture's
    width / height, used to back off far enough to keep every character in view.
    """

    def __init__(self, config: CameraConfig = CameraConfig(), aspect: float = 4.0 / 3.0):
        self.config = config
        self.aspect = aspect
        self._target: np.ndarray | None = None
        self._heading = 0.0
        self._distance = config.distance

    def update(self, root_positions: np.ndarray, root_rotation: np.ndarray, dt: float) -> None:
        """Frame the roots ``root_positions`` (K, 3) metres, the first one the main
        character's with orientation ``root_rotation`` (4,), ``dt`` seconds after the last call.
        """
        roots = np.atleast_2d(np.asarray(root_positions, dtype=float))
        target = roots.mean(axis=0)
        target[1] = self.config.target_height
        heading = float(rot.heading_angle(np.asarray(root_rotation, dtype=float)))
        if self._target is None:
            self._heading = heading
        else:
            blend = 1.0 - math.exp(-max(dt, 0.0) / self.config.heading_smoothing_time)
            self._heading += blend * math.remainder(heading - self._heading, math.tau)
        self._target = target
        self._distance = self._distance_to_fit(roots)

    def _distance_to_fit(self, roots: np.ndarray) -> float:
        """Metres at which the horizontal span of ``roots`` (K, 3), plus margins, fits the width."""
        ground = roots[:, [0, 2]]
        span = float(np.max(np.linalg.norm(ground[:, None] - ground[None, :], axis=-1)))
        half_width = math.tan(math.radians(self.config.fov) / 2.0) * self.aspect
        needed = (span / 2.0 + self.config.margin) / half_width
        return max(self.config.distance, needed)

    @property
    def distance(self) -> float:
        """Metres from the eye to the target."""
        return self._distance

    @property
    def target(self) -> np.ndarray:
        """(3,) metres: the point looked at."""
        if self._target is None:
            raise RuntimeError("FollowCamera.update has not been called yet")
        return self._target.copy()

    @property
    def eye(self) -> np.ndarray:
        """(3,) metres: the camera position."""
        forward, right = heading_axes(self._heading)
        cfg = self.config
        horizontal = math.cos(cfg.azimuth) * forward + math.sin(cfg.azimuth) * right
        direction = math.cos(cfg.elevation) * horizontal + math.sin(cfg.elevation) * rot.UP
        return self.target + self._distance * direction

    def debug_visualizer_angles(self) -> tuple[float, float]:
        """(yaw, pitch) in degrees for ``resetDebugVisualizerCamera`` in a Y-up GUI.

        In PyBullet's Y-up GUI, yaw 0 looks along +Z and yaw 90 along +X, so the
        viewing direction (from eye to target) is (sin yaw, ., cos yaw).
        """
        look = self.target - self.eye
        yaw = math.degrees(math.atan2(look[0], look[2]))
        return yaw, -math.degrees(self.config.elevation)

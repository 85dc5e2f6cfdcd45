"""The Motion Display window (thesis §4.4.2, Fig. 4.9): a PyBullet GUI client.

PyBullet's GUI is driven from one thread, the Tk main thread (see
:mod:`gui.app`).  The user orbits and zooms with the mouse; the camera only
moves its target to follow the characters: every frame it reads back the
user's yaw, pitch and distance (``getDebugVisualizerCamera``) and keeps them.
"""
from __future__ import annotations

import math

import numpy as np

from eemc.sim import scene
from eemc.sim.camera import FollowCamera

WINDOW_TITLE = "Bullet Physics"
"""PyBullet names its window this way (the tests find it by this name)."""


class Viewer:
    """A PyBullet GUI window of ``width`` x ``height`` pixels, Y up; ``options`` are more of
    PyBullet's connect options (``benchmarks/gui_cost.py --options``)."""

    def __init__(self, width: int = 640, height: int = 480, options: str = ""):
        self.pb = scene.import_pybullet()
        with scene.native_stdout_silenced():
            self.client = scene.connect(gui=True,
                                        options=f"--width={width} --height={height} {options}".strip())
        # No shadow pass: under a software OpenGL (Xvfb, remote desktops) it costs the CPU
        # time the display loop needs, and the characters read well without it.
        self.pb.configureDebugVisualizer(self.pb.COV_ENABLE_SHADOWS, 0, physicsClientId=self.client)
        self.width, self.height = width, height
        self._camera = FollowCamera(aspect=width / height)
        self._placed = False
        self._last_seconds: float | None = None

    @property
    def connected(self) -> bool:
        """False once the user has closed the window (Escape or the window manager)."""
        try:
            return bool(self.pb.isConnected(self.client))
        except self.pb.error:
            return False

    def follow(self, roots: np.ndarray, root_rotation: np.ndarray, seconds: float) -> None:
        """Aim at the characters' roots (K, 3) metres; the user's orbit and zoom are kept."""
        dt = 0.0 if self._last_seconds is None else max(0.0, seconds - self._last_seconds)
        self._last_seconds = seconds
        self._camera.update(roots, root_rotation, dt)
        target = self._camera.target.tolist()
        if not self._placed:
            # The first view is the renderer's (eemc.sim.camera); the user takes over after it.
            yaw, pitch = self._camera.debug_visualizer_angles()
            distance = self._camera.distance
            self._placed = True
        else:
            camera = self.pb.getDebugVisualizerCamera(physicsClientId=self.client)
            yaw, pitch, distance = camera[8], camera[9], camera[10]
            if not all(math.isfinite(v) for v in (yaw, pitch, distance)) or distance <= 0:
                yaw, pitch = self._camera.debug_visualizer_angles()
                distance = self._camera.distance
        self.pb.resetDebugVisualizerCamera(distance, yaw, pitch, target,
                                           physicsClientId=self.client)

    def close(self) -> None:
        if self.connected:
            with scene.native_stdout_silenced():
                self.pb.disconnect(self.client)

"""Kinematic playback: a character driven by a motion, live in a window or headless.

The kinematic character controller (thesis §4.4.1, §4.4.2, §5.7.2) poses the
humanoid3d at any playback time with :meth:`eemc.motion.Motion.sample`:
looping motions wrap, each completed cycle adding the root's displacement,
and non-looping motions stop on their last frame.  An optional reference
character (orange, :class:`ReferenceCharacter`) plays its own motion beside
the main one (green).  :class:`KinematicScene` holds both; the renderer and
the application's kinematic character (:mod:`eemc.app.characters`, which
poses the main character itself to cross-fade its edits) build on it.

:func:`play` runs one loop for both modes: in a PyBullet GUI window it is
paced by the wall clock at ``rate_hz``, the camera following the characters
(:mod:`eemc.sim.camera`); headless it runs the same loop in a DIRECT client
on a simulated clock, as fast as it can, and returns the same
:class:`PlaybackSummary`.

Units: seconds, metres, Hz.
"""
from __future__ import annotations

import ctypes
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from typing import Callable, NamedTuple

import numpy as np

from eemc.errors import InputError
from eemc.motion import Motion
from eemc.sim import scene
from eemc.sim.camera import CameraConfig, FollowCamera, left_of

NO_DISPLAY_MESSAGE = ("no display to open the PyBullet window on; pass --headless, "
                      "or set DISPLAY to a running X server (e.g. under xvfb-run)")

VIEWER_HINT = "playing in the PyBullet viewer; press Escape in its window or Ctrl-C to stop"

REFERENCE_SPACING = 1.0
"""Metres between the main and the reference character, sideways."""


_DISPLAY_PROBES: dict[str, int] = {}
"""X display name -> the probe connection kept open (see :func:`display_available`)."""


def display_available() -> bool:
    """Whether a PyBullet GUI window can open.

    On Linux PyBullet calls ``exit(1)`` when it cannot reach the X server, so
    we try ``XOpenDisplay`` ourselves first.  The probe connection stays open:
    an X server with no clients left resets itself (Xvfb under ``xvfb-run``
    does), and PyBullet connecting during that reset would be refused.
    Other platforms use native windows.
    """
    if not sys.platform.startswith("linux"):
        return True
    display = os.environ.get("DISPLAY")
    if not display:
        return False
    if display in _DISPLAY_PROBES:
        return True
    try:
        xlib = ctypes.CDLL("libX11.so.6")
    except OSError:
        return False
    xlib.XOpenDisplay.restype = ctypes.c_void_p
    xlib.XOpenDisplay.argtypes = [ctypes.c_char_p]
    handle = xlib.XOpenDisplay(display.encode())
    if not handle:
        return False
    _DISPLAY_PROBES[display] = handle
    return True


def announce_viewer() -> None:
    """Tell the user (on stderr, so stdout stays machine-readable) how to stop the viewer."""
    print(VIEWER_HINT, file=sys.stderr, flush=True)


class KinematicController:
    """The pose of a motion at any playback time (seconds from its first frame)."""

    def __init__(self, motion: Motion):
        self.motion = motion

    def playback_time(self, seconds: float) -> float:
        """``seconds`` for a looping motion; clamped to the motion's duration otherwise."""
        return seconds if self.motion.loop else min(seconds, self.motion.duration)

    def ended(self, seconds: float) -> bool:
        """True once a non-looping motion has reached its last frame."""
        return not self.motion.loop and seconds >= self.motion.duration

    def cycles(self, seconds: float) -> int:
        """Completed loops of a looping motion at ``seconds`` (0 for a non-looping one)."""
        if not self.motion.loop or self.motion.duration <= 0:
            return 0
        return int(math.floor(seconds / self.motion.duration + 1e-9))

    def pose(self, seconds: float) -> Motion:
        """A one-frame Motion: the pose at ``seconds`` (wrapped or clamped)."""
        return self.motion.sample([self.playback_time(seconds)])


class ReferenceCharacter:
    """The orange reference character: ``motion`` posed beside a main character.

    It starts where the main character's motion ``main_motion`` starts, stepped
    ``spacing`` metres to that character's left (:func:`eemc.sim.camera.left_of`);
    a constant shift, so it never slides.
    """

    def __init__(self, client: int, motion: Motion, main_motion: Motion,
                 spacing: float = REFERENCE_SPACING):
        self.client = client
        self.controller = KinematicController(motion)
        self.body = scene.load_character(client, scene.ORANGE, posable=True)
        start_shift = np.array(main_motion.root_positions[0] - motion.root_positions[0])
        start_shift[1] = 0.0
        self.offset = start_shift + left_of(main_motion, spacing)
        """(3,) metres added to every pose of ``motion``."""

    def show(self, seconds: float) -> Motion:
        """Pose the reference at playback time ``seconds``; its one-frame pose (before the
        offset)."""
        pose = self.controller.pose(seconds)
        scene.set_pose(self.client, self.body, pose, 0, offset=self.offset)
        return pose

    def world_root(self, pose: Motion) -> np.ndarray:
        """(3,) metres: where the root of ``pose`` (from :meth:`show`) stands in the world."""
        return pose.root_positions[0] + self.offset


class KinematicScene:
    """Ground, a green main character and an optional orange reference, in one client."""

    def __init__(self, client: int, motion: Motion, reference: Motion | None = None,
                 spacing: float = REFERENCE_SPACING):
        self.client = client
        self.main = KinematicController(motion)
        scene.load_ground(client)
        self.main_body = scene.load_character(client, scene.GREEN, posable=True)
        self.reference = None if reference is None else ReferenceCharacter(
            client, reference, motion, spacing)

    def show(self, seconds: float) -> tuple[Motion, np.ndarray]:
        """Pose the characters at ``seconds``.

        Returns the main character's one-frame pose and the world root
        positions (K, 3), metres, of all K shown characters, main first.
        """
        pose = self.main.pose(seconds)
        reference_pose = self.show_pose(pose, seconds)
        return pose, self.roots(pose, reference_pose)

    def show_pose(self, pose: Motion, seconds: float) -> Motion | None:
        """Put the main character in ``pose`` (one frame) and the reference at ``seconds``.

        For a caller that poses the main character itself (the application's
        cross-faded edits); returns the reference's one-frame pose, None without one.
        """
        scene.set_pose(self.client, self.main_body, pose, 0)
        return None if self.reference is None else self.reference.show(seconds)

    def roots(self, pose: Motion, reference_pose: Motion | None) -> np.ndarray:
        """(K, 3) world root positions, metres, of the K shown characters, main first."""
        return world_roots(pose, self.reference, reference_pose)


def world_roots(pose: Motion, reference: ReferenceCharacter | None,
                reference_pose: Motion | None) -> np.ndarray:
    """(K, 3) world root positions, metres: the main character's ``pose`` and, when shown,
    the ``reference``'s ``reference_pose`` (from :meth:`ReferenceCharacter.show`)."""
    roots = [pose.root_positions[0]]
    if reference_pose is not None:
        roots.append(reference.world_root(reference_pose))
    return np.array(roots)


@dataclass(frozen=True)
class PlaybackSummary:
    """What a playback did; ``to_dict`` gives the ``--json`` object."""

    mode: str
    """"gui" or "headless"."""
    seconds: float
    """Playback time reached, seconds."""
    ticks: int
    """Loop iterations (poses shown)."""
    cycles: int
    """Completed loops of a looping motion."""
    ended: bool
    """A non-looping motion reached its last frame."""
    distance_m: float
    """Horizontal root displacement from the first to the last pose, metres."""
    mean_speed_m_s: float
    """distance_m / seconds."""
    wall_seconds: float
    """Wall-clock time the loop took."""
    ticks_per_second: float
    """ticks / wall_seconds: real time in the GUI, throughput headless."""

    def to_dict(self) -> dict:
        return asdict(self)


class PlaybackResult(NamedTuple):
    summary: PlaybackSummary
    recording: Motion | None
    """The main character's poses at every tick (non-looping), when asked for."""


@dataclass(frozen=True)
class PlaybackConfig:
    """Settings of :func:`play`."""

    rate_hz: float = 60.0
    """Loop iterations per second of playback time."""
    spacing: float = REFERENCE_SPACING
    """Metres between the main and reference characters."""
    camera: CameraConfig = field(default_factory=CameraConfig)


def play(motion: Motion, *, gui: bool, seconds: float | None = None,
         reference: Motion | None = None, record: bool = False,
         config: PlaybackConfig = PlaybackConfig(),
         on_start: Callable[[], None] | None = None) -> PlaybackResult:
    """Play ``motion`` kinematically, live in a window (``gui``) or headless.

    ``seconds`` limits the playback time.  Headless, the default is one pass
    (the motion's duration) and a non-looping motion always stops at its end.
    In the window the default is until the window is closed (Escape) or
    Ctrl-C; a non-looping motion then holds its last pose.  ``on_start`` is
    called once the scene is loaded, just before the first pose.

    Raises:
        InputError: ``gui`` without a display (see :func:`display_available`).
    """
    if gui and not display_available():
        raise InputError(NO_DISPLAY_MESSAGE)
    if seconds is not None and not seconds >= 0:
        raise InputError(f"--seconds must be 0 or more, got {seconds}")
    limit = seconds if seconds is not None else (math.inf if gui else motion.duration)
    if not gui and not motion.loop:
        limit = min(limit, motion.duration)
    # The GUI thread printf()s while it runs and when it shuts down: keep all of
    # it off stdout, which may carry --json.
    with scene.native_stdout_silenced():
        return _loop(scene.import_pybullet(), motion, reference, gui, limit, record, config,
                     on_start)


def _loop(pb, motion: Motion, reference: Motion | None, gui: bool, limit: float, record: bool,
          config: PlaybackConfig, on_start: Callable[[], None] | None) -> PlaybackResult:
    """The playback loop of :func:`play`; the window may close at any PyBullet call."""
    controller = KinematicController(motion)
    camera = FollowCamera(config.camera)
    tick_seconds = 1.0 / config.rate_hz
    shown_times: list[float] = []
    recorded: list[Motion] = []
    first_root = last_root = None
    previous = None
    ticks = 0
    ended = False
    client = None
    start = time.perf_counter()
    try:
        client = scene.connect(gui=gui)
        kinematic = KinematicScene(client, motion, reference, config.spacing)
        if on_start is not None:
            on_start()
        start = time.perf_counter()
        while True:
            now = ticks * tick_seconds if not gui else time.perf_counter() - start
            final = now >= limit
            now = min(now, limit)
            if not ended:
                pose, roots = kinematic.show(now)
                shown_times.append(controller.playback_time(now))
                if record:
                    recorded.append(pose)
                last_root = np.array(pose.root_positions[0])
                first_root = last_root if first_root is None else first_root
                ended = controller.ended(now)
                camera.update(roots, pose.root_rotations[0],
                              0.0 if previous is None else now - previous)
            if gui:
                yaw, pitch = camera.debug_visualizer_angles()
                pb.resetDebugVisualizerCamera(camera.distance, yaw, pitch,
                                              camera.target.tolist(), physicsClientId=client)
            previous = now
            ticks += 1
            if final or (ended and not gui):
                break
            if gui:
                time.sleep(max(0.0, start + ticks * tick_seconds - time.perf_counter()))
    except KeyboardInterrupt:
        pass
    except pb.error:
        if not gui or (client is not None and pb.isConnected(client)):
            raise
        # The viewer window was closed (Escape or the window manager), perhaps
        # while it was still opening: a normal end.
    finally:
        if client is not None and pb.isConnected(client):
            pb.disconnect(client)
    wall = time.perf_counter() - start
    played = shown_times[-1] if shown_times else 0.0
    distance = 0.0
    if first_root is not None:
        distance = float(np.linalg.norm((last_root - first_root)[[0, 2]]))
    summary = PlaybackSummary(
        mode="gui" if gui else "headless",
        seconds=float(previous or 0.0),
        ticks=ticks,
        cycles=controller.cycles(played),
        ended=ended,
        distance_m=distance,
        mean_speed_m_s=distance / played if played > 0 else 0.0,
        wall_seconds=wall,
        ticks_per_second=ticks / wall if wall > 0 else 0.0,
    )
    recording = stack_poses(recorded, shown_times) if recorded else None
    return PlaybackResult(summary, recording)


def stack_poses(poses: list[Motion], times) -> Motion:
    """One non-looping Motion from one-frame poses shown at increasing ``times`` (N,) seconds."""
    # Built from the shown poses rather than re-sampled: the times of a looping
    # motion run past its duration, and each pose is exactly what was displayed.
    return Motion(
        frame_durations=np.append(np.diff(np.asarray(times, dtype=float)), 0.0),
        root_positions=np.concatenate([p.root_positions for p in poses]),
        root_rotations=np.concatenate([p.root_rotations for p in poses]),
        joint_quaternions=np.concatenate([p.joint_quaternions for p in poses]),
        hinge_angles=np.concatenate([p.hinge_angles for p in poses]),
        loop=False,
    )

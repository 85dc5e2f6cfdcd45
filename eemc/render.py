"""Headless rendering of motions to GIF, MP4 or a PNG contact sheet.

Frames come from PyBullet's ``getCameraImage`` in a DIRECT client (no window):
TinyRenderer, the CPU software rasteriser, by default; or PyBullet's EGL
plugin (``renderer="egl"``), which is faster for large pictures or on a GPU.
The camera follows the character (:mod:`eemc.sim.camera`).  With a reference
motion the main character is green and the reference orange, standing to
the main character's left (thesis §5.7.2).

The output's suffix picks the format:

- ``.gif``  an animation looping forever, one frame per 1/fps seconds.
- ``.mp4``  H.264 video (imageio-ffmpeg); width and height must be even.
- ``.png``  a contact sheet: ``sheet_frames`` frames evenly spaced in time,
  ``sheet_columns`` per row, each labelled with its time.

Images are arrays (height, width, 3) of uint8 RGB.  Units: seconds, metres, pixels.
"""
from __future__ import annotations

import contextlib
import functools
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from eemc import rotations as rot
from eemc.errors import InputError
from eemc.files import atomic_path
from eemc.motion import Motion
from eemc.sim import scene
from eemc.sim.camera import CameraConfig, FollowCamera
from eemc.sim.playback import REFERENCE_SPACING, KinematicScene

FORMATS = {".gif": "gif", ".mp4": "mp4", ".png": "sheet"}
"""Output suffix -> kind of output."""
RENDERERS = ("tiny", "egl")


@dataclass(frozen=True)
class RenderConfig:
    """Picture and timing settings; the defaults render a walk cycle in about a second."""

    width: int = 320
    """Pixels per frame, horizontally."""
    height: int = 240
    """Pixels per frame, vertically."""
    fps: float = 30.0
    """Frames per second of GIF and MP4 output."""
    seconds: float | None = None
    """Playback time to render; None: one pass of the longer motion."""
    sheet_frames: int = 12
    """Frames on a PNG contact sheet."""
    sheet_columns: int = 4
    """Frames per row on a PNG contact sheet."""
    renderer: str = "tiny"
    """"tiny" (TinyRenderer, CPU) or "egl" (PyBullet's EGL plugin)."""
    spacing: float = REFERENCE_SPACING
    """Metres between the main and the reference character."""
    camera: CameraConfig = field(default_factory=CameraConfig)

    def validate(self) -> None:
        """Raise InputError for a setting a user could have typed wrong."""
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise InputError(f"frame size {self.width}x{self.height} must be 16 to 4096 "
                             "pixels a side")
        if not 0 < self.fps <= 240:
            raise InputError(f"fps must be in (0, 240], got {self.fps}")
        if self.seconds is not None and not self.seconds >= 0:
            raise InputError(f"seconds must be 0 or more, got {self.seconds}")
        if self.sheet_frames < 1 or self.sheet_columns < 1:
            raise InputError("a contact sheet needs at least one frame and one column")
        if self.renderer not in RENDERERS:
            raise InputError(f"renderer {self.renderer!r} is not one of {', '.join(RENDERERS)}")


@dataclass(frozen=True)
class RenderReport:
    """What :func:`render_motion` wrote."""

    path: str
    kind: str
    num_frames: int
    image_width: int
    image_height: int
    wall_seconds: float
    frames_per_second: float
    """Rendered frames per wall-clock second (camera images, not file frames)."""


def gif_delays(num_frames: int, fps: float) -> list[int]:
    """Per-frame GIF delays, milliseconds in whole hundredths (GIF stores 1/100 s), that add
    up to real time: frame i ends at round(100 (i + 1) / fps) hundredths, so 30 fps
    alternates 30, 40 and 30 ms instead of playing every frame in 30 ms (11 % fast)."""
    ends = np.round(100.0 * np.arange(1, num_frames + 1) / fps).astype(int)
    hundredths = np.diff(np.concatenate([[0], ends]))
    return [int(10 * max(h, 1)) for h in hundredths]


def output_kind(path: str | os.PathLike) -> str:
    """"gif", "mp4" or "sheet" from the output suffix; InputError for any other suffix."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"unknown output type {suffix or '(no suffix)'}; expected "
                         + ", ".join(FORMATS), path)
    return FORMATS[suffix]


def frame_times(motion: Motion, config: RenderConfig, kind: str,
                reference: Motion | None = None) -> np.ndarray:
    """(N,) playback times, seconds, of the frames to render.

    Videos take one frame every 1/fps seconds over [0, seconds); for a
    non-looping main motion the last pose (t = seconds) is added so the clip
    ends on it.  A sheet spreads ``sheet_frames`` over the same span.
    """
    seconds = config.seconds
    if seconds is None:
        seconds = max(motion.duration, reference.duration if reference is not None else 0.0)
    include_end = not motion.loop
    if kind == "sheet":
        return np.linspace(0.0, seconds, config.sheet_frames, endpoint=include_end)
    num = max(1, int(round(seconds * config.fps)))
    times = np.arange(num) / config.fps
    if include_end and seconds - times[-1] > 1e-9:
        times = np.append(times, seconds)
    return times


def egl_plugin_path() -> str:
    """File of PyBullet's EGL renderer plugin (shipped in the pybullet wheel)."""
    import importlib.util

    spec = importlib.util.find_spec("eglRenderer")
    if spec is None or spec.origin is None:
        raise InputError("this pybullet build has no EGL plugin; use the tiny renderer")
    return spec.origin


@functools.cache
def egl_available() -> bool:
    """Whether PyBullet's EGL plugin renders here.

    Probed in a child process: when EGL cannot start, the plugin may end the
    whole process rather than report an error.
    """
    probe = ("import sys, pybullet as p;"
             "p.connect(p.DIRECT);"
             "sys.exit(p.loadPlugin(sys.argv[1], '_eglRendererPlugin') < 0 or"
             " p.getCameraImage(8, 8, renderer=p.ER_BULLET_HARDWARE_OPENGL)[0] != 8)")
    try:
        plugin = egl_plugin_path()
    except InputError:
        return False
    try:
        result = subprocess.run([sys.executable, "-c", probe, plugin], capture_output=True,
                                timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return result.returncode == 0


def iter_frames(motion: Motion, times: np.ndarray, config: RenderConfig = RenderConfig(),
                reference: Motion | None = None) -> Iterator[np.ndarray]:
    """Images (height, width, 3) uint8 of the motion at ``times`` (N,) seconds, in order.

    Settings are checked at once (InputError); one DIRECT PyBullet client then
    lives as long as the iterator.
    """
    config.validate()
    if config.renderer == "egl" and not egl_available():
        raise InputError("EGL rendering is not available on this machine; use the tiny renderer")
    return _frames(motion, np.asarray(times, dtype=float), config, reference)


def _frames(motion: Motion, times: np.ndarray, config: RenderConfig,
            reference: Motion | None) -> Iterator[np.ndarray]:
    pb = scene.import_pybullet()
    with scene.native_stdout_silenced():
        client = scene.connect(gui=False)
        if config.renderer == "egl":
            # The plugin must load before any body so that it sees every shape.
            pb.loadPlugin(egl_plugin_path(), "_eglRendererPlugin", physicsClientId=client)
        kinematic = KinematicScene(client, motion, reference, config.spacing)
    renderer = pb.ER_BULLET_HARDWARE_OPENGL if config.renderer == "egl" else pb.ER_TINY_RENDERER
    projection = pb.computeProjectionMatrixFOV(config.camera.fov, config.width / config.height,
                                               0.05, 60.0)
    camera = FollowCamera(config.camera, aspect=config.width / config.height)
    try:
        previous = None
        for now in times:
            pose, roots = kinematic.show(float(now))
            camera.update(roots, pose.root_rotations[0],
                          0.0 if previous is None else float(now) - previous)
            previous = float(now)
            view = pb.computeViewMatrix(camera.eye.tolist(), camera.target.tolist(),
                                        rot.UP.tolist())
            # The EGL plugin printf()s from inside getCameraImage; TinyRenderer is quiet.
            quiet = config.renderer == "egl"
            with scene.native_stdout_silenced() if quiet else contextlib.nullcontext():
                image = pb.getCameraImage(config.width, config.height, view, projection,
                                          renderer=renderer, flags=pb.ER_NO_SEGMENTATION_MASK,
                                          physicsClientId=client)[2]
            rgba = np.asarray(image, dtype=np.uint8).reshape(config.height, config.width, 4)
            yield np.ascontiguousarray(rgba[..., :3])
    finally:
        with scene.native_stdout_silenced():
            pb.disconnect(client)


def contact_sheet(frames: list[np.ndarray], columns: int,
                  labels: list[str] | None = None) -> np.ndarray:
    """Tile frames (each (H, W, 3) uint8) row by row into one (rows*H, columns*W, 3) image.

    Empty cells of the last row are white; ``labels`` are written in each frame's corner.
    """
    from PIL import Image, ImageDraw

    height, width = frames[0].shape[:2]
    columns = min(columns, len(frames))
    rows = math.ceil(len(frames) / columns)
    sheet = Image.new("RGB", (columns * width, rows * height), "white")
    for i, frame in enumerate(frames):
        tile = Image.fromarray(frame)
        if labels is not None:
            ImageDraw.Draw(tile).text((5, 4), labels[i], fill=(20, 20, 20))
        sheet.paste(tile, ((i % columns) * width, (i // columns) * height))
    return np.asarray(sheet)


def render_motion(motion: Motion, output: str | os.PathLike,
                  config: RenderConfig = RenderConfig(),
                  reference: Motion | None = None) -> RenderReport:
    """Render ``motion`` (green) and an optional ``reference`` (orange) to ``output``.

    The file is written atomically: on any error nothing appears at ``output``.

    Raises:
        InputError: a wrong output suffix, a bad setting, odd MP4 dimensions.
    """
    kind = output_kind(output)
    config.validate()
    if kind == "mp4" and (config.width % 2 or config.height % 2):
        raise InputError(f"MP4 frames need an even width and height, got "
                         f"{config.width}x{config.height}", output)
    times = frame_times(motion, config, kind, reference)
    start = time.perf_counter()
    frames = iter_frames(motion, times, config, reference)
    with atomic_path(output) as tmp:
        if kind == "mp4":
            import imageio.v2 as imageio

            writer = imageio.get_writer(tmp, format="FFMPEG", fps=config.fps, codec="libx264",
                                        quality=7, macro_block_size=2)
            try:
                for frame in frames:
                    writer.append_data(frame)
            except BaseException:
                # imageio's writer does not close itself when the block fails; ffmpeg
                # would go on writing the temporary file after it has been removed.
                with contextlib.suppress(Exception):
                    writer.close()
                raise
            writer.close()
            shape = (config.height, config.width)
        elif kind == "gif":
            import imageio.v3 as iio

            images = np.stack(list(frames))
            iio.imwrite(tmp, images, extension=".gif",
                        duration=gif_delays(images.shape[0], config.fps), loop=0)
            shape = (config.height, config.width)
        else:
            from PIL import Image

            sheet = contact_sheet(list(frames), config.sheet_columns,
                                  [f"{t:.2f} s" for t in times])
            Image.fromarray(sheet).save(tmp)
            shape = sheet.shape[:2]
    wall = time.perf_counter() - start
    return RenderReport(path=str(output), kind=kind, num_frames=len(times),
                        image_width=int(shape[1]), image_height=int(shape[0]),
                        wall_seconds=wall, frames_per_second=len(times) / wall if wall > 0 else 0.0)

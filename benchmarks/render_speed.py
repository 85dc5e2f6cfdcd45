"""Rendering and headless playback speed, medians over repeats.

    python benchmarks/render_speed.py [--repeats 5] [--frames 60] [--egl]

Prints frames/s of camera images (one and two characters, a few sizes),
end-to-end frames/s of writing GIF / MP4 / PNG sheet files, and ticks/s of
the headless playback loop.  Motion: pybullet_data's humanoid3d_walk.txt.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from eemc.motion import load_motion  # noqa: E402
from eemc.render import RenderConfig, egl_available, iter_frames, render_motion  # noqa: E402
from eemc.sim.playback import play  # noqa: E402


def walk_path() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "data" / "motions" / "humanoid3d_walk.txt"


def camera_fps(motion, config: RenderConfig, num_frames: int, reference=None) -> float:
    """Frames per second of camera images, scene set-up excluded."""
    frames = iter_frames(motion, np.arange(num_frames) / config.fps, config, reference)
    next(frames)  # set-up and the first image
    start = time.perf_counter()
    count = sum(1 for _ in frames)
    return count / (time.perf_counter() - start)


def file_fps(motion, suffix: str, config: RenderConfig) -> float:
    """Rendered frames per second of a whole render_motion call, file writing included."""
    with tempfile.TemporaryDirectory() as folder:
        report = render_motion(motion, Path(folder) / f"walk{suffix}", config)
    return report.frames_per_second


def median(function, repeats: int) -> float:
    return statistics.median(function() for _ in range(repeats))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--frames", type=int, default=60, help="camera images per measurement")
    parser.add_argument("--egl", action="store_true", help="also measure the EGL renderer")
    args = parser.parse_args()
    walk = load_motion(walk_path())
    load = ", ".join(f"{value:.1f}" for value in os.getloadavg())
    print(f"CPU cores: {os.cpu_count()}, load average {load}; medians of {args.repeats} runs")
    renderers = ["tiny"] + (["egl"] if args.egl else [])
    if args.egl and not egl_available():
        print("EGL: not available here")
        renderers = ["tiny"]
    for renderer in renderers:
        for width, height in ((320, 240), (640, 480)):
            config = RenderConfig(width=width, height=height, renderer=renderer)
            one = median(lambda: camera_fps(walk, config, args.frames), args.repeats)
            two = median(lambda: camera_fps(walk, config, args.frames, walk), args.repeats)
            print(f"render {renderer:4s} {width}x{height}: {one:6.1f} frames/s one character, "
                  f"{two:6.1f} frames/s with a reference")
    default = RenderConfig()
    for suffix in (".gif", ".mp4", ".png"):
        fps = median(lambda: file_fps(walk, suffix, default), args.repeats)
        print(f"render_motion {suffix} (default settings, one walk cycle): {fps:6.1f} frames/s")
    ticks = median(lambda: play(walk, gui=False, seconds=20.0).summary.ticks_per_second,
                   args.repeats)
    print(f"headless playback (60 Hz ticks, 20 s of walk): {ticks:8.0f} ticks/s "
          f"= {ticks / 60:.0f}x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())

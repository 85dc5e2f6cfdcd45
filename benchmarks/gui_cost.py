"""What the PyBullet GUI window costs by itself: CPU of its threads and the time of the
display's per-frame commands.

    python benchmarks/gui_cost.py [--seconds 5] [--frames 300] [--options=--minGraphicsUpdateTimeMs=33000]

Runs in a private Xvfb (as ``benchmarks/app_frame_times.py`` does) unless ``--display`` says to
use the current one.  Two humanoids and the ground, as the application shows them:

- **idle**: the window open, nothing sent, for ``--seconds``; the CPU (cores) of each thread
  PyBullet started, from ``/proc/self/task`` (Linux only), grouped by thread name;
- **frames**: ``--frames`` display frames at 30 Hz, each the commands the application's
  frame sends, through the same code (per character one pose, ``eemc.sim.scene.set_pose`` on a
  posable character, then reading and setting the camera, ``gui.viewer.Viewer.follow``: four;
  ``--two-command-pose``: the characters as they were before 2026-12-18, a base pose and a joint
  pose each, six);
  printed: median, 90th and 99th percentile and worst of a frame's commands, and of the first
  command of a frame.

The window is the application's (``gui.viewer.Viewer``, 640 x 480); ``--options`` adds to its
connect options (e.g. ``--minGraphicsUpdateTimeMs=33000``, the microseconds PyBullet's window
waits between renders, default 4000).  Figures depend on the machine:
on a machine without a GPU the window renders in software (Mesa's llvmpipe) on the CPU cores the
application also needs.
"""
from __future__ import annotations

import argparse
import collections
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.motion import load_motion  # noqa: E402
from eemc.sim import scene  # noqa: E402
from gui.unattended import start_xvfb, stop_xvfb  # noqa: E402
from gui.viewer import Viewer  # noqa: E402

FRAME_SECONDS = 1.0 / 30.0


def thread_ticks() -> dict[str, tuple[str, int]]:
    """{thread id: (name, user + system clock ticks)} of this process's threads."""
    threads = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            stat = Path(f"/proc/self/task/{tid}/stat").read_text()
        except OSError:
            continue                       # the thread ended meanwhile
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2:].split()
        threads[tid] = (name, int(fields[11]) + int(fields[12]))
    return threads


def idle_cpu(seconds: float, ours: set[str]) -> dict[str, float]:
    """Cores used per thread name over ``seconds`` of sleep, threads not in ``ours`` only."""
    before = thread_ticks()
    time.sleep(seconds)
    after = thread_ticks()
    cores: dict[str, float] = collections.defaultdict(float)
    for tid, (name, ticks) in after.items():
        if tid in ours:
            continue
        used = ticks - before.get(tid, (name, ticks))[1]
        cores[name] += used / os.sysconf("SC_CLK_TCK") / seconds
    return dict(cores)


def frame_commands(viewer, bodies: list[int], motion, frames: int) -> tuple[list, list]:
    """(ms of each frame's commands, ms of each frame's first command) at 30 Hz."""
    whole, first = [], []
    for number in range(frames):
        frame = number % motion.num_frames
        start = time.perf_counter()
        for index, body in enumerate(bodies):
            scene.set_pose(viewer.client, body, motion, frame, offset=[0.0, 0.0, 0.8 * index])
            if index == 0:
                first.append((time.perf_counter() - start) * 1000.0)
        viewer.follow(motion.root_positions[frame][None], motion.root_rotations[frame],
                      number * FRAME_SECONDS)
        spent = time.perf_counter() - start
        whole.append(spent * 1000.0)
        time.sleep(max(0.0, FRAME_SECONDS - spent))
    return whole, first


def percentiles(values: list[float]) -> str:
    ordered = sorted(values)

    def at(share: float) -> float:
        return ordered[min(len(ordered) - 1, int(share * len(ordered)))]

    return (f"median {statistics.median(ordered):.1f} ms, p90 {at(0.9):.1f}, p99 {at(0.99):.1f}, "
            f"max {ordered[-1]:.1f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--options", default="",
                        help="more PyBullet connect options for the window")
    parser.add_argument("--display", action="store_true", help="use $DISPLAY, no private Xvfb")
    parser.add_argument("--two-command-pose", action="store_true",
                        help="characters posed by a base pose and a joint pose (six commands a "
                             "frame), as before posable characters")
    args = parser.parse_args(argv)
    if not Path("/proc/self/task").is_dir():
        print("error: this benchmark reads /proc/self/task (Linux only)", file=sys.stderr)
        return 2
    server = None
    if not args.display:
        server, display = start_xvfb()
        os.environ["DISPLAY"] = display
    try:
        import pybullet_data

        motion = load_motion(Path(pybullet_data.getDataPath()) / "data/motions/humanoid3d_walk.txt")
        ours = set(thread_ticks())
        viewer = Viewer(options=args.options)
        scene.load_ground(viewer.client)
        posable = not args.two_command_pose
        bodies = [scene.load_character(viewer.client, posable=posable),
                  scene.load_character(viewer.client, color=scene.ORANGE, posable=posable)]
        time.sleep(1.0)                                   # the window settles
        cores = idle_cpu(args.seconds, ours)
        whole, first = frame_commands(viewer, bodies, motion, args.frames)
        viewer.close()
    finally:
        if server is not None:
            stop_xvfb(server)
    print(f"PyBullet GUI (640 x 480{', ' + args.options if args.options else ''}), "
          f"{os.cpu_count()} CPUs, load average "
          + ", ".join(f"{v:.1f}" for v in os.getloadavg()))
    print(f"  idle {args.seconds:g} s, cores used by the threads PyBullet started: "
          f"{sum(cores.values()):.2f} ("
          + ", ".join(f"{name} {value:.2f}" for name, value in sorted(cores.items()) if value >= 0.01)
          + ")")
    commands = len(bodies) * (2 if args.two_command_pose else 1) + 2    # and the camera's two
    print(f"  {args.frames} frames at 30 Hz, {commands} commands each: {percentiles(whole)}")
    print(f"  the first command of a frame: {percentiles(first)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

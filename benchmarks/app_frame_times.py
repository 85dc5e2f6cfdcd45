"""Frame times of the running application, with live classification and an edit every 5 s.

    python benchmarks/app_frame_times.py [--seconds 60] [--edit-every 5] [--headless]
                                         [--no-pad-view] [--mocap FILE] [--stub-generator]
                                         [--json OUT]

By default it starts a private Xvfb and runs the real application in it (the
PyBullet display window and the Tk control window, rendered by the X server's
software OpenGL): "headless-rendered".  ``--headless`` runs the same engine on a
DIRECT client instead (no rendering: the engine's own cost).  Either way:

- the bundled neutral walk plays for ``--seconds`` after the models load, with
  the orange reference, LMA extraction and batches of 10 classified in the
  classifier's worker;
- every ``--edit-every`` seconds (once Confirm is available) the next preset
  (Sad, Happy, Angry, Afraid, Confident, Tired) is confirmed at intensity 1;
- with windows, the control window's PAD view is on (``--no-pad-view``: off, to
  compare) and what its redraws cost is printed too (the first one draws it all);
- printed: median, 99th-percentile and worst frame time (time between
  consecutive display ticks; target 33 ms median, p99 <= 50 ms), and the 99th percentile
  once :data:`SETTLED_SECONDS` have passed since the animation started (the models' warm-up,
  the PAD view's first draw and the first classification are over by then); start-up to the
  first frame, to the character moving (target <= 3 s) and to the models being ready
  (the controls on); and per edit the
  time from Confirm to the synthesis being applied and to the edit being
  *visible* -- a link of the main character more than 1 cm from where the
  previous motion would have put it (target <= 0.5 s).

Frame times depend on the machine: on a shared 2-core machine the figures
include other jobs' time on the cores.  The load average is printed with them.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import time
from pathlib import Path

PROCESS_START = time.perf_counter()
REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from eemc.app.config import LiveConfig  # noqa: E402
from eemc.app.engine import LiveEngine  # noqa: E402
from eemc.app.headless import run_headless as run_session  # noqa: E402
from eemc.app.sources import load_source  # noqa: E402
from eemc.files import atomic_write  # noqa: E402
from eemc.emotions import PRESETS  # noqa: E402
from gui.unattended import generator_factory_for, start_xvfb, stop_xvfb  # noqa: E402

EDIT_ORDER = ("Sad", "Happy", "Angry", "Afraid", "Confident", "Tired")
VISIBLE_METRES = 0.01


class EditClock:
    """Requests an edit every ``every`` seconds and times when it is applied and visible."""

    def __init__(self, every: float):
        self.every = every
        self.next_at: float | None = None
        self.count = 0
        self.pending: dict | None = None
        self.edits: list[dict] = []

    def on_tick(self, engine: LiveEngine, now: float) -> None:
        if self.pending is not None:
            self._watch(engine, now)
        if not engine.confirm_enabled:
            return
        if self.next_at is None:
            self.next_at = now
        if now >= self.next_at and self.pending is None:
            emotion = EDIT_ORDER[self.count % len(EDIT_ORDER)]
            self.count += 1
            previous = engine.character.current if engine.mode == "kinematic" else None
            request = engine.request_edit(PRESETS[emotion], 1.0)
            self.pending = {"emotion": emotion, "request": request, "confirm": now,
                            "previous": previous}
            self.next_at = now + self.every

    def _watch(self, engine: LiveEngine, now: float) -> None:
        pending = self.pending
        applied = engine.applied
        if "applied" not in pending and applied is not None and \
                applied.request == pending["request"]:
            pending["applied"] = now - pending["confirm"]
        if "applied" in pending and "visible" not in pending and pending["previous"] is not None:
            expected = pending["previous"].sample(
                [engine.character.playback_time(engine.playback_seconds)])
            shown = engine.last_pose.link_frames[0][0]
            distance = np.max(np.linalg.norm(shown - expected.link_frames[0][0], axis=-1))
            if distance > VISIBLE_METRES:
                pending["visible"] = now - pending["confirm"]
        if "visible" in pending or ("applied" in pending and pending["previous"] is None) or \
                now - pending["confirm"] > self.every:
            self.edits.append({k: v for k, v in pending.items() if k != "previous"})
            self.pending = None


def run_windows(source, config, seconds: float, clock: EditClock, factory,
                pad_view: bool = True) -> dict:
    from eemc.sim import scene
    from gui.app import Application

    marks: dict[str, float] = {}

    def on_start(app):
        original = app.engine.tick

        def tick(now):
            info = original(now)
            marks.setdefault("first_frame", time.perf_counter())
            if app.engine.playback_seconds > 0:
                marks.setdefault("first_moving_frame", time.perf_counter())
            if app.engine.ready:
                marks.setdefault("animation_start", time.perf_counter())
                clock.on_tick(app.engine, now)
            return info

        app.engine.tick = tick

    with scene.native_stdout_silenced():
        app = Application(source, config, seconds=seconds, generator_factory=factory,
                          on_start=on_start, pad_view=pad_view)
        app.FRAME_HISTORY = 10 ** 6
        import collections

        app.tick_times = collections.deque(maxlen=10 ** 6)
        summary = app.run()
    ticks = np.array([t for t in app.tick_times if t >= marks.get("animation_start", 0.0)])
    return {"frames": np.diff(ticks), "frame_ends": ticks[1:], "marks": marks,
            "error": summary.error,
            "load_seconds": app.engine.load_seconds,
            "pad_view_redraws": np.array(app.window.pad_view.redraw_seconds)}


def run_headless(source, config, seconds: float, clock: EditClock, factory) -> dict:
    marks: dict[str, float] = {}

    def on_tick(engine, info, now):
        marks.setdefault("animation_start", time.perf_counter())
        clock.on_tick(engine, now)

    summary = run_session(source, config, seconds=seconds, on_tick=on_tick,
                          generator_factory=factory)
    marks["first_frame"] = marks["first_moving_frame"] = marks["animation_start"]
    frames = np.array(summary.frame_seconds)
    return {"frames": frames, "frame_ends": marks["animation_start"] + np.cumsum(frames),
            "marks": marks, "error": None, "load_seconds": summary.load_seconds}


def edit_seconds(clock: EditClock) -> tuple[list[float], list[float]]:
    """Seconds from Confirm to each edit being applied, and to each being visible."""
    return ([e["applied"] for e in clock.edits if "applied" in e],
            [e["visible"] for e in clock.edits if "visible" in e])


def collect_figures(args, outcome: dict, clock: EditClock, stub: bool) -> dict:
    """The figures of a run (the ``--json`` object): frame times ms, start-up and edit times s."""
    frames_ms = outcome["frames"] * 1000.0
    marks = outcome["marks"]
    applied, visible = edit_seconds(clock)
    return {
        "mode": "headless (DIRECT)" if args.headless else "windows under Xvfb"
                + ("" if args.headless or not args.no_pad_view else ", no PAD view"),
        "generator": "stub" if stub else f"shipped {args.ms}",
        "seconds": args.seconds,
        "edit_every": args.edit_every,
        "frames": int(frames_ms.size),
        "frame_median_ms": float(np.median(frames_ms)),
        "frame_p99_ms": float(np.percentile(frames_ms, 99)),
        "frame_max_ms": float(frames_ms.max()),
        "frames_over_50ms": int(np.sum(frames_ms > 50.0)),
        "frame_p99_settled_ms": _settled_p99(frames_ms, outcome, marks),
        "startup_first_frame_s": marks["first_frame"] - PROCESS_START,
        "startup_moving_s": marks.get("first_moving_frame", marks["animation_start"]) - PROCESS_START,
        "startup_animation_s": marks["animation_start"] - PROCESS_START,
        "model_load_s": outcome["load_seconds"],
        "edits": len(clock.edits),
        "edit_applied_median_s": statistics.median(applied) if applied else None,
        "edit_applied_max_s": max(applied) if applied else None,
        "edit_visible_median_s": statistics.median(visible) if visible else None,
        "edit_visible_max_s": max(visible) if visible else None,
        "edits_visible_within_0_5_s": sum(v <= 0.5 for v in visible),
        **pad_view_figures(args, outcome),
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg(),
        "error": outcome["error"],
    }


SETTLED_SECONDS = 3.0
"""Seconds after the animation starts from which frames count as settled."""


def _settled_p99(frames_ms: np.ndarray, outcome: dict, marks: dict) -> float | None:
    """The 99th percentile, ms, of the frames ending :data:`SETTLED_SECONDS` or more after the
    animation started; None when the run is too short to have any."""
    settled = frames_ms[np.asarray(outcome["frame_ends"]) >= marks["animation_start"]
                        + SETTLED_SECONDS]
    return float(np.percentile(settled, 99)) if settled.size else None


def pad_view_figures(args, outcome: dict) -> dict:
    """What the PAD view's redraws cost, ms: the first (a full draw, while the models load),
    then the median and worst of the blitted ones."""
    if args.headless or args.no_pad_view:
        return {"pad_view": False}
    redraws = outcome["pad_view_redraws"] * 1000.0
    later = redraws[1:]
    return {"pad_view": True, "pad_view_redraws": int(redraws.size),
            "pad_view_first_ms": float(redraws[0]) if redraws.size else None,
            "pad_view_redraw_median_ms": float(np.median(later)) if later.size else None,
            "pad_view_redraw_max_ms": float(later.max()) if later.size else None}


def print_figures(figures: dict, args, clock: EditClock) -> None:
    applied, visible = edit_seconds(clock)
    print(f"app frame times ({figures['mode']}, generator {figures['generator']}, "
          f"{args.seconds:.0f} s, an edit every {args.edit_every:g} s)")
    print(f"  frames: {figures['frames']}, median {figures['frame_median_ms']:.1f} ms, "
          f"p99 {figures['frame_p99_ms']:.1f} ms, max {figures['frame_max_ms']:.1f} ms, "
          f"{figures['frames_over_50ms']} over 50 ms   (target: 33 ms, p99 <= 50 ms)")
    if figures["frame_p99_settled_ms"] is not None:
        print(f"  frames from {SETTLED_SECONDS:g} s after the animation started: "
              f"p99 {figures['frame_p99_settled_ms']:.1f} ms")
    print(f"  start-up: first frame {figures['startup_first_frame_s']:.2f} s, character "
          f"moving {figures['startup_moving_s']:.2f} s (target <= 3 s), models ready and "
          f"controls on {figures['startup_animation_s']:.2f} s (models {figures['model_load_s']:.2f} s)")
    if applied:
        print(f"  edits: {len(clock.edits)}; Confirm -> applied median "
              f"{figures['edit_applied_median_s']:.3f} s, max {figures['edit_applied_max_s']:.3f} s;"
              f" -> visible median {figures['edit_visible_median_s'] or float('nan'):.3f} s, max "
              f"{figures['edit_visible_max_s'] or float('nan'):.3f} s, "
              f"{figures['edits_visible_within_0_5_s']}/{len(visible)} within 0.5 s   "
              "(target <= 0.5 s)")
    if figures["pad_view"] and figures["pad_view_redraw_median_ms"] is not None:
        print(f"  PAD view: {figures['pad_view_redraws']} redraws; the first (everything) "
              f"{figures['pad_view_first_ms']:.0f} ms, then median "
              f"{figures['pad_view_redraw_median_ms']:.1f} ms, max "
              f"{figures['pad_view_redraw_max_ms']:.1f} ms")
    elif not args.headless:
        print("  PAD view: " + ("off (--no-pad-view)" if args.no_pad_view else "not redrawn"))
    print(f"  machine: {figures['cpu_count']} CPUs, load average "
          + ", ".join(f"{v:.1f}" for v in figures["load_average"]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--edit-every", type=float, default=5.0)
    parser.add_argument("--headless", action="store_true")
    parser.add_argument("--no-pad-view", action="store_true",
                        help="leave the control window's PAD view out (to compare)")
    parser.add_argument("--mocap", default=str(REPO / "data" / "motions" /
                                               "bandai_walk_neutral.json"))
    parser.add_argument("--ms", choices=("ae", "direct", "style"), default="style")
    parser.add_argument("--stub-generator", action="store_true",
                        help="replace the PAD -> LMA generator (automatic when it is not shipped)")
    parser.add_argument("--json", default=None, help="also write the figures here")
    args = parser.parse_args()

    server = None
    if not args.headless:
        if shutil.which("Xvfb") is None:
            sys.exit("error: Xvfb is not installed (apt-get install xvfb), or pass --headless")
        try:
            server, name = start_xvfb()
        except RuntimeError as exc:
            sys.exit(f"error: {exc}")
        os.environ["DISPLAY"] = name
    try:
        source = load_source(args.mocap)
        factory = generator_factory_for(source, args.ms, args.stub_generator)
        stub = factory is not None
        config = LiveConfig(method=args.ms, show_reference=True)
        clock = EditClock(args.edit_every)
        if args.headless:
            outcome = run_headless(source, config, args.seconds, clock, factory)
        else:
            outcome = run_windows(source, config, args.seconds, clock, factory,
                                  pad_view=not args.no_pad_view)
    finally:
        if server is not None:
            stop_xvfb(server)
    figures = collect_figures(args, outcome, clock, stub)
    print_figures(figures, args, clock)
    if args.json:
        with atomic_write(args.json) as handle:
            json.dump(figures, handle, indent=2)
    return 1 if outcome["error"] else 0


if __name__ == "__main__":
    sys.exit(main())

"""Soak test of the application engine: memory and thread count stay flat for an hour.

    python benchmarks/app_soak.py [--seconds 3600] [--edit-every 60] [--sample-every 10]
                                  [--mocap FILE] [--stub-generator] [--json OUT]

Runs the live engine headless (DIRECT client, paced at 30 Hz) on the bundled
neutral walk with the reference character and live classification, confirms
the next preset every ``--edit-every`` seconds, and samples the resident memory
(VmRSS) and ``threading.active_count()`` every ``--sample-every`` seconds.
Printed: first / last / largest memory, the memory slope over the second half
(MiB per hour; flat means about 0), thread counts, edits, failures.  Not a CI
step: an hour by default.
"""
from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import numpy as np  # noqa: E402

from app_frame_times import EditClock  # noqa: E402
from eemc.app.config import LiveConfig  # noqa: E402
from eemc.app.headless import run_headless  # noqa: E402
from eemc.app.sources import load_source  # noqa: E402
from eemc.files import atomic_write  # noqa: E402
from gui.unattended import generator_factory_for  # noqa: E402


def rss_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=3600.0)
    parser.add_argument("--edit-every", type=float, default=60.0)
    parser.add_argument("--sample-every", type=float, default=10.0)
    parser.add_argument("--mocap", default=str(REPO / "data" / "motions" /
                                               "bandai_walk_neutral.json"))
    parser.add_argument("--ms", choices=("ae", "direct"), default="ae")
    parser.add_argument("--stub-generator", action="store_true")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()

    source = load_source(args.mocap)
    factory = generator_factory_for(source, args.ms, args.stub_generator)
    stub = factory is not None
    clock = EditClock(args.edit_every)
    samples: list[tuple[float, float, int]] = []
    state = {"next": 0.0, "start": None}

    def on_tick(engine, info, now):
        clock.on_tick(engine, now)
        if state["start"] is None:
            state["start"] = now
        if now >= state["next"]:
            samples.append((now - state["start"], rss_mib(), threading.active_count()))
            state["next"] = now + args.sample_every

    summary = run_headless(source, LiveConfig(method=args.ms, show_reference=True),
                           seconds=args.seconds,
                           on_tick=on_tick, generator_factory=factory)
    times = np.array([s[0] for s in samples])
    memory = np.array([s[1] for s in samples])
    threads = np.array([s[2] for s in samples])
    half = times >= times[-1] / 2
    slope = float(np.polyfit(times[half] / 3600.0, memory[half], 1)[0]) if half.sum() > 2 else 0.0
    frames = np.array(summary.frame_seconds) * 1000
    figures = {
        "seconds": summary.playback_seconds, "generator": "stub" if stub else "shipped",
        "edits": summary.edits, "failures": list(summary.failures),
        "rss_first_mib": float(memory[0]), "rss_last_mib": float(memory[-1]),
        "rss_max_mib": float(memory.max()), "rss_slope_second_half_mib_per_hour": slope,
        "threads_min": int(threads.min()), "threads_max": int(threads.max()),
        "threads_last": int(threads[-1]),
        "frame_median_ms": float(np.median(frames)), "frame_p99_ms": float(np.percentile(frames, 99)),
        "samples": [list(s) for s in samples],
    }
    print(f"soak: {summary.playback_seconds:.0f} s headless, generator {figures['generator']}, "
          f"{summary.edits} edits, {len(summary.failures)} failures")
    print(f"  memory: first {figures['rss_first_mib']:.1f} MiB, last {figures['rss_last_mib']:.1f} MiB,"
          f" max {figures['rss_max_mib']:.1f} MiB, second-half slope {slope:+.1f} MiB/h")
    print(f"  threads: {figures['threads_min']}..{figures['threads_max']} (last "
          f"{figures['threads_last']})")
    print(f"  frames: median {figures['frame_median_ms']:.1f} ms, p99 {figures['frame_p99_ms']:.1f} ms")
    if args.json:
        with atomic_write(args.json) as handle:
            json.dump(figures, handle, indent=2)
    return 1 if summary.failures else 0


if __name__ == "__main__":
    sys.exit(main())

"""A live session without windows: ``main.py --headless``, the tests and the benchmarks.

The engine (:class:`eemc.app.engine.LiveEngine`) runs on a PyBullet DIRECT
client, paced by the wall clock at the configured rate; the messages it posts
are collected into a :class:`SessionSummary`.

Units: seconds, Hz.
"""
from __future__ import annotations

import math
import queue
import time
from array import array
from dataclasses import dataclass, field
from typing import Callable

from eemc.app.config import LiveConfig
from eemc.app.engine import LiveEngine
from eemc.app.messages import EditApplied, Failure, PadReading, drain
from eemc.app.sources import KinematicSource, PolicySource
from eemc.errors import InputError


@dataclass(frozen=True)
class SessionSummary:
    """What a headless session did."""

    mode: str
    playback_seconds: float
    cycles: int
    ended: bool
    ticks: int
    load_seconds: float
    latest: PadReading | None
    final: PadReading | None
    edits: int
    failures: tuple[str, ...] = ()
    """Messages of the :class:`~eemc.app.messages.Failure` reports during the session."""
    frame_seconds: tuple[float, ...] = field(repr=False, default=())
    """Wall-clock seconds between consecutive ticks after the models loaded."""


class _Readings:
    """What the session's messages said: the latest and final readings, edits, failures."""

    def __init__(self):
        self.latest: PadReading | None = None
        self.final: PadReading | None = None
        self.edits = 0
        self.failures: list[str] = []

    def take(self, messages: queue.Queue) -> None:
        for message in drain(messages):
            if isinstance(message, PadReading):
                if message.final:
                    self.final = message
                else:
                    self.latest = message
            elif isinstance(message, EditApplied):
                self.edits += 1
            elif isinstance(message, Failure):
                self.failures.append(message.message)


def run_headless(source: KinematicSource | PolicySource, config: LiveConfig = LiveConfig(), *,
                 seconds: float | None = None, on_tick: Callable | None = None,
                 generator_factory: Callable | None = None,
                 load_timeout: float = 120.0) -> SessionSummary:
    """A session without windows, paced at ``config.rate_hz`` by the wall clock.

    Plays ``seconds`` of animation after the models load and the synthesis worker has
    analysed the baseline (a benchmark's edits then take their own time; default: one pass
    of the motion, or one reference cycle of a policy), then waits for the
    whole-animation prediction.  ``on_tick(engine, info, now)`` is called after
    every tick (the benchmarks request edits from it).

    Raises:
        InputError: the models could not be loaded.
    """
    from eemc.sim import scene

    pb = scene.import_pybullet()
    with scene.native_stdout_silenced():
        client = scene.connect(gui=False)
    engine = LiveEngine(client, source, config, generator_factory, play_while_loading=False)
    readings = _Readings()
    frames = array("d")  # 8 bytes a frame (a list of floats takes 32): long soaks stay flat
    try:
        engine.start()
        _wait_for_models(engine, load_timeout)
        limit = seconds if seconds is not None else engine.character.duration
        _play(engine, limit, 1.0 / config.rate_hz, readings, frames, on_tick)
        engine.join_final_prediction(60.0)
        # Only the readings: edits and failures posted after the last tick are not counted.
        for message in drain(engine.messages):
            if isinstance(message, PadReading):
                readings.final = message if message.final else readings.final
                readings.latest = message if not message.final else readings.latest
    finally:
        engine.close()
        if pb.isConnected(client):
            pb.disconnect(client)
    duration = engine.character.duration
    playback = float(min(engine.playback_seconds, limit))
    cycles = int(math.floor(playback / duration + 1e-9)) if engine.character.loop and duration > 0 \
        else 0
    return SessionSummary(engine.mode, playback, cycles, engine.finished, engine.num_ticks,
                          engine.load_seconds or 0.0, readings.latest, readings.final,
                          readings.edits, tuple(readings.failures), tuple(frames))


def _wait_for_models(engine: LiveEngine, load_timeout: float) -> None:
    """Tick (the first pose) until the models are loaded and the synthesizer is warm.

    Raises:
        InputError: they failed to load, or took more than ``load_timeout`` seconds.
    """
    start = time.perf_counter()
    while not (engine.ready and engine.synthesizer_warm):
        if engine.fatal or time.perf_counter() - start > load_timeout:
            break
        engine.tick(time.perf_counter())
        time.sleep(0.02)
    if not engine.ready:
        message = next((m.message for m in drain(engine.messages) if isinstance(m, Failure)),
                       "the models did not load in time")
        raise InputError(message)


def _play(engine: LiveEngine, limit: float, period: float, readings: _Readings, frames: array,
          on_tick: Callable | None) -> None:
    """Tick every ``period`` seconds until ``limit`` seconds of animation have played."""
    # the first tick after the one that started playback, one period later
    deadline = (engine.play_start + period if engine.play_start is not None
                else time.perf_counter())
    last = None
    while True:
        # The engine's clock is the schedule, not the wall: tick k is at exactly
        # k / rate_hz (paced in real time by the sleep below), so the frames the
        # classifier reads, and what is printed, are the same on every run.
        now = deadline
        info = engine.tick(now)
        if last is not None:
            frames.append(now - last)
        last = now
        readings.take(engine.messages)
        if on_tick is not None:
            on_tick(engine, info, now)
        if info.playback_seconds >= limit - 1e-9:
            break
        deadline += period
        time.sleep(max(0.0, deadline - time.perf_counter()))


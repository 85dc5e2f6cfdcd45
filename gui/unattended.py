"""Running EEMC's windows unattended: a private Xvfb X server and a stand-in generator.

For the GUI tests (``tests/conftest.py``, ``tests/gui/app_driver.py``) and the
application benchmarks (``benchmarks/app_frame_times.py``, ``benchmarks/app_soak.py``);
the application itself never imports this module.  The stand-in generator is a
test double, not algorithm code: it lets the application run, and be timed,
where no trained PAD -> LMA generator is shipped.
"""
from __future__ import annotations

import random
import subprocess
import time
from pathlib import Path
from typing import Callable

import numpy as np

XVFB_SCREEN = "1280x720x24"
"""Xvfb's screen, width x height x bits per pixel: the display and control windows fit side by side."""


# ====================================================================== Xvfb
def x_server_answers(display: str) -> bool:
    """Whether an X client can connect to ``display`` (":N") now."""
    import ctypes

    xlib = ctypes.CDLL("libX11.so.6")
    xlib.XOpenDisplay.restype = ctypes.c_void_p
    xlib.XOpenDisplay.argtypes = [ctypes.c_char_p]
    xlib.XCloseDisplay.argtypes = [ctypes.c_void_p]
    handle = xlib.XOpenDisplay(display.encode())
    if handle:
        xlib.XCloseDisplay(handle)
    return bool(handle)


def start_xvfb(screen: str = XVFB_SCREEN, attempts: int = 5,
               timeout_seconds: float = 20.0) -> tuple[subprocess.Popen, str]:
    """Start a private Xvfb server; return it and its display name (":N") once it answers.

    The number is random and high: other test runs on the machine may share
    /tmp (X lock files and sockets) without sharing process ids, so Xvfb's
    own choice (-displayfd, lowest free number) can take over another's display.
    Like ``xvfb-run``'s server it resets whenever its last client leaves,
    which :func:`eemc.sim.playback.display_available` must cope with.
    Stop it with :func:`stop_xvfb`.

    Raises:
        RuntimeError: no server answered on any of ``attempts`` display numbers.
    """
    rng = random.Random()  # its own generator: a test's seeding of ``random`` must not pick the number
    for _ in range(attempts):
        display = f":{rng.randrange(1000, 30000)}"
        if Path(f"/tmp/.X11-unix/X{display[1:]}").exists():
            continue
        server = subprocess.Popen(["Xvfb", display, "-screen", "0", screen, "-nolisten", "tcp"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout_seconds
        while server.poll() is None and time.monotonic() < deadline:
            if x_server_answers(display):
                return server, display
            time.sleep(0.1)
        server.kill()
        server.wait()
    raise RuntimeError("could not start Xvfb")


def stop_xvfb(server: subprocess.Popen) -> None:
    """Stop a server from :func:`start_xvfb`."""
    server.terminate()
    server.wait(timeout=10)


# ========================================================= stand-in generator
def stub_generator_factory(motion) -> Callable:
    """A generator factory: PAD -> the baseline's mean LMA features, scaled by arousal and
    dominance (costs nothing).  ``motion`` is the baseline :class:`eemc.motion.Motion`."""
    from eemc.lma import extract_lma_features

    mean = extract_lma_features(motion).mean(axis=0)

    class Stub:
        def generate(self, pad):
            pad = np.asarray(pad, dtype=float)
            return mean * (1.0 + 0.4 * pad[1] + 0.2 * pad[2])

    return Stub


def generator_factory_for(source, method: str, stub: bool) -> Callable | None:
    """The ``generator_factory`` to start the application with.

    ``source`` is from :func:`eemc.app.sources.load_source`, ``method`` "ae", "direct" or
    "style".  The stand-in (:func:`stub_generator_factory` of the baseline motion) when
    ``stub`` is asked for or no ``method`` generator is shipped under ``models/``;
    otherwise None, which means the shipped generator.  The style method has no PAD ->
    LMA generator (it loads ``models/style``): always None.
    """
    from eemc.app.sources import KinematicSource
    from eemc.generators import DEFAULT_MODEL_DIR

    if method == "style":
        return None

    shipped = (DEFAULT_MODEL_DIR / method / "manifest.json").is_file()
    if shipped and not stub:
        return None
    motion = source.motion if isinstance(source, KinematicSource) else source.reference
    return stub_generator_factory(motion)

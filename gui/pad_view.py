"""The control window's PAD view: the picture of :mod:`eemc.pad_plot` embedded in Tk.

Threads: the Tk main thread only, but for one import.  The figure is matplotlib's
TkAgg canvas, here and nowhere else in the application (``classify --plot`` draws with
Agg).  Importing matplotlib takes a second or two, so :func:`start_import` does it in a
thread while the window opens and the models load, and the window builds the view on
a display tick once it is done (:class:`Placeholder` stands in meanwhile; what it is
told is kept in the :class:`Contents` the view takes over).

Redrawing stays off the display loop's critical path: the still part (axes, presets,
legend, colour bar) is drawn once and kept as a bitmap; a redraw puts that back and
draws only the changing points over it (blitting, a few milliseconds), at most
:data:`REDRAW_SECONDS` apart and only when something changed; the application calls
it in a frame's spare time (:mod:`gui.app`).  :attr:`PadView.redraw_seconds` keeps what
each redraw cost (``benchmarks/app_frame_times.py`` reports it).

A click on the plane calls ``on_click(pleasure, arousal)``.
"""
from __future__ import annotations

import collections
import math
import threading
import time
import tkinter as tk
from typing import Callable

import numpy as np

from eemc import pad_plot

REDRAW_SECONDS = 0.25
"""At most four redraws a second."""
FADE_REDRAW_SECONDS = 5.0
"""While the trail fades (and nothing else changes), one redraw in 5 s is enough (about
the time between two readings)."""
TRAIL_LENGTH = 24
"""Readings kept on the trail (two minutes at a batch every 5 s)."""
SIZE_PIXELS = (260, 300)
"""Width and height of the view."""
PLANE_PIXELS = 190
"""Side of the square plane in the view."""
DPI = 90

_IMPORTED = threading.Event()


def start_import() -> None:
    """Import matplotlib's Tk canvas in a thread (no widget is touched); :func:`imported`
    says when it is done."""

    def load() -> None:
        import matplotlib.backends.backend_tkagg  # noqa: F401
        import matplotlib.figure  # noqa: F401

        _IMPORTED.set()

    if not _IMPORTED.is_set():
        threading.Thread(target=load, name="eemc-matplotlib-import", daemon=True).start()


def imported() -> bool:
    return _IMPORTED.is_set()


class Contents:
    """What the view shows: the trail of readings, the whole-animation reading, the edit's
    target and the sliders' point (PAD tuples, or None)."""

    def __init__(self) -> None:
        self.readings: collections.deque = collections.deque(maxlen=TRAIL_LENGTH)
        """(display-clock seconds, PAD) of the latest readings, oldest first."""
        self.final = self.target = self.sliders = None
        self.dirty = True

    def add_reading(self, pad, now: float) -> None:
        """A latest-batch reading (3,) at display-clock time ``now`` seconds."""
        self.readings.append((now, tuple(float(v) for v in pad)))
        self.dirty = True

    def set_final(self, pad) -> None:
        self.final, self.dirty = pad, True

    def set_target(self, pad) -> None:
        """The target of the edit on the character, or None (the baseline)."""
        if pad != self.target:
            self.target, self.dirty = pad, True

    def set_sliders(self, pad) -> None:
        if pad != self.sliders:
            self.sliders, self.dirty = pad, True

    def clear(self) -> None:
        """Another motion: no readings, final or target any more."""
        self.readings.clear()
        self.final = self.target = None
        self.dirty = True

    @property
    def trail(self) -> list[tuple[float, float, float]]:
        return [pad for _, pad in self.readings]

    def shown(self) -> dict:
        return {"trail": self.trail, "final": self.final, "target": self.target,
                "sliders": self.sliders}


def screen_size(widget: tk.Misc) -> tuple[int, int]:
    """The view's size on this screen, pixels: :data:`SIZE_PIXELS` at the screen's scale
    (matplotlib's Tk canvas draws at the screen's dots per inch over 96)."""
    ratio = max(1.0, widget.winfo_fpixels("1i") / 96.0)
    return tuple(int(math.ceil(size * ratio)) for size in SIZE_PIXELS)


class Placeholder:
    """The frame the view goes in, empty until the view is built (or for a window without
    one: a benchmark's comparison); its size is fixed, so that the window keeps its own."""

    def __init__(self, parent: tk.Misc, contents: Contents):
        width, height = screen_size(parent)
        self.widget = tk.Frame(parent, width=width, height=height)
        self.widget.grid_propagate(False)
        self.contents = contents
        self.redraw_seconds: collections.deque[float] = collections.deque()

    def due(self, now: float) -> bool:
        return False


class PadView:
    """The PAD plane in a Tk widget (``widget``, placed by the caller), showing ``contents``."""

    def __init__(self, parent: tk.Misc, on_click: Callable[[float, float], None],
                 contents: Contents):
        from matplotlib.backends.backend_tkagg import FigureCanvasTkAgg
        from matplotlib.figure import Figure

        self._on_click = on_click
        self.contents = contents
        width, height = SIZE_PIXELS
        self.figure = Figure(figsize=(width / DPI, height / DPI), dpi=DPI)
        self.figure.patch.set_facecolor("#d9d9d9")        # Tk's default background
        left, bottom, side = 34 / width, 62 / height, PLANE_PIXELS
        self.axes = self.figure.add_axes((left, bottom, side / width, side / height))
        colourbar = self.figure.add_axes((left + (side + 7) / width, bottom, 8 / width,
                                          side / height))
        pad_plot.draw_plane(self.axes, colourbar_axes=colourbar, fontsize=7.0,
                            legend_below=0.17, colourbar_label=None)
        self.figure.text(0.5, 1 - 6 / height, "PAD view (colour: Dominance)", ha="center",
                         va="top", fontsize=7.5, fontweight="bold")
        self.artists = pad_plot.add_plane_artists(self.axes, animated=True)
        self.canvas = FigureCanvasTkAgg(self.figure, master=parent)
        self.widget = self.canvas.get_tk_widget()
        self.widget.configure(width=width, height=height, highlightthickness=0)
        self.canvas.mpl_connect("draw_event", self._on_draw)
        self.canvas.mpl_connect("button_press_event", self._on_press)
        self._background = None
        self._last_redraw = -np.inf
        self.redraw_seconds: collections.deque[float] = collections.deque(maxlen=4096)
        """Wall-clock seconds each redraw took."""

    # -------------------------------------------------------------- drawing
    def waited(self, now: float) -> float:
        """Seconds since the last redraw."""
        return now - self._last_redraw

    def due(self, now: float) -> bool:
        """Whether a redraw is wanted at display-clock time ``now``."""
        since = now - self._last_redraw
        readings = self.contents.readings
        fading = bool(readings) and now - readings[0][0] < \
            pad_plot.TRAIL_FADE_SECONDS + FADE_REDRAW_SECONDS
        return ((self.contents.dirty and since >= REDRAW_SECONDS)
                or (fading and since >= FADE_REDRAW_SECONDS))

    def redraw(self, now: float) -> None:
        """Blit the changing points over the still background (Tk main thread)."""
        start = time.perf_counter()
        if self._background is None:
            self.canvas.draw()               # the first time: everything (calls _on_draw)
        contents = self.contents
        ages = [now - when for when, _ in contents.readings]
        pad_plot.set_plane_artists(self.artists, trail=contents.trail,
                                   alphas=pad_plot.trail_alphas(ages), final=contents.final,
                                   target=contents.target, sliders=contents.sliders)
        self.canvas.restore_region(self._background)
        for artist in self.artists:
            self.axes.draw_artist(artist)
        self.canvas.blit(self.axes.bbox)
        contents.dirty = False
        self._last_redraw = now
        self.redraw_seconds.append(time.perf_counter() - start)

    def _on_draw(self, event) -> None:
        """A full draw (the first, or Tk resized the canvas): keep the new background."""
        self._background = self.canvas.copy_from_bbox(self.figure.bbox)
        self.contents.dirty = True

    # ---------------------------------------------------------------- input
    def _on_press(self, event) -> None:
        if event.inaxes is self.axes and event.xdata is not None and event.ydata is not None:
            self._on_click(float(np.clip(event.xdata, -1.0, 1.0)),
                           float(np.clip(event.ydata, -1.0, 1.0)))

    def screen_point(self, pleasure: float, arousal: float) -> tuple[int, int]:
        """Screen pixel (x, y) of the plane's point (``pleasure``, ``arousal``) (for a test's
        real click)."""
        x, y = self.axes.transData.transform((pleasure, arousal))
        height = self.figure.bbox.height
        return (self.widget.winfo_rootx() + int(round(x)),
                self.widget.winfo_rooty() + int(round(height - y)))

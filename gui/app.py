"""The application: the PyBullet display and the control window in one process, one thread
(thesis §4.4.2, §5.7.2, Figs. 4.7-4.10, 6.1).

Threads: everything here runs on the Tk main thread.  :class:`Application`
drives the engine (:class:`eemc.app.engine.LiveEngine`) and the PyBullet window
(:class:`gui.viewer.Viewer`) from one ``root.after`` loop at 30 Hz, drains the
engine's message queue there, and redraws the PAD view in the loop's spare time
(:mod:`gui.pad_view`); the engine's workers never touch a widget.  The window
(:class:`gui.control_window.ControlWindow`) turns its controls into calls of the
actions below; each action that a dialog starts also takes a path directly
(:meth:`Application.open_source`, :meth:`~Application.save_edit`,
:meth:`~Application.save_screenshot`), so that tests drive them without a dialog.

Opening another file loads it in a thread (:func:`eemc.app.sources.open_in_background`);
once it has loaded, the engine of the old one is closed, its bodies leave the display,
and a new engine plays the new file with the models already loaded.  A file that does
not load leaves the current one playing and says why under the state line.
"""
from __future__ import annotations

import collections
import dataclasses
import os
import queue
import sys
import time
import tkinter as tk
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from eemc.app.config import LiveConfig
from eemc.app.engine import LiveEngine
from eemc.app.messages import PadReading, SourceFailed, SourceOpened, drain
from eemc.errors import InputError
from gui import pad_view as pad_views
from gui.control_window import ControlWindow, WindowActions

LOADING_TICK_MS = 250
"""Display loop interval while the models load and nothing moves (a policy character),
milliseconds."""
LOADING_PLAY_TICK_MS = 66
"""The same while a motion file plays during the load: 15 frames a second, smooth enough
to see the character walk, few enough to leave the loading worker the GIL."""
PAD_VIEW_SLACK_SECONDS = 0.008
"""The PAD view is redrawn only when this much time is left before the next frame ..."""
PAD_VIEW_OVERDUE_SECONDS = 1.0
"""... or when it has waited this long for such a moment (a loop that never has one)."""
OPEN_TYPES = [("Motions and policy run files", "*.json *.txt *.bvh"),
              ("DeepMimic motions", "*.json *.txt"), ("BVH files", "*.bvh"),
              ("All files", "*")]
SAVE_TYPES = [("DeepMimic motion", "*.json"), ("BVH", "*.bvh")]


@dataclass(frozen=True)
class AppSummary:
    """What a windowed session did (printed by main.py)."""

    playback_seconds: float
    cycles: int
    ended: bool
    ticks: int
    closed_by: str
    """"display" (the PyBullet window), "control" (the Tk window), "seconds" or "error"."""
    error: str | None


def grab_screen(path: str | os.PathLike) -> tuple[int, int]:
    """Write a PNG of the screen (both windows) to ``path``, atomically; its (width, height).

    Raises:
        InputError: ``path`` cannot be written, or the screen cannot be read.
    """
    from PIL import ImageGrab

    from eemc.files import atomic_path, check_output

    check_output(path, "the screenshot", (".png",))
    try:
        image = (ImageGrab.grab(xdisplay=os.environ.get("DISPLAY"))
                 if sys.platform.startswith("linux") else ImageGrab.grab(all_screens=True))
    except OSError as exc:
        raise InputError(f"cannot read the screen ({exc})", path) from None
    with atomic_path(path) as tmp:
        image.save(tmp, format="PNG")
    return image.size


class Application:
    """The PyBullet display and the control window in one process, one thread.

    ``seconds`` ends the session after that much playback (tests, benchmarks);
    ``on_start(app)`` runs once the windows exist (test drivers schedule their
    steps with ``app.root.after`` from it); ``on_playing()`` once the animation
    starts; ``pad_view=False`` leaves the PAD view out (benchmarks compare).
    """

    FRAME_HISTORY = 4096

    def __init__(self, source, config: LiveConfig = LiveConfig(), *,
                 seconds: float | None = None, generator_factory=None,
                 on_start: Callable[["Application"], None] | None = None,
                 on_playing: Callable[[], None] | None = None,
                 display_size: tuple[int, int] = (640, 480), pad_view: bool = True):
        from gui.viewer import Viewer

        self.seconds = seconds
        self.config = config
        self._generator_factory = generator_factory
        self._on_playing = on_playing
        self.viewer = Viewer(*display_size)
        self.root = tk.Tk()
        self.root.report_callback_exception = self._callback_error
        self.root.geometry(f"+{display_size[0] + 10}+0")
        self.window = ControlWindow(self.root, WindowActions(
            confirm=self.confirm, open_file=self.ask_open, save_edit=self.ask_save_edit,
            save_screenshot=self.ask_save_screenshot, set_method=self.set_method,
            compare=self.compare, show_reference=self.show_reference, reset=self.reset,
            toggle_pause=self.toggle_pause, close=self.close_from_control), pad_view=pad_view)
        self.engine = LiveEngine(self.viewer.client, source, config, generator_factory)
        self.window.source_changed(Path(source.path).name)
        self.period = 1.0 / config.rate_hz
        self.tick_times: collections.deque[float] = collections.deque(maxlen=self.FRAME_HISTORY)
        """perf_counter() of the latest display ticks."""
        self.last_messages: dict[type, object] = {}
        """The latest message of each type shown."""
        self.closed_by: str | None = None
        self.error: str | None = None
        self._opened: queue.Queue = queue.Queue()
        self._retired: list[LiveEngine] = []
        self._playing = False
        self._deadline = 0.0
        self._after_id = None
        self.engine.start()
        if on_start is not None:
            on_start(self)

    # ----------------------------------------------------------------- loop
    def run(self) -> AppSummary:
        self._deadline = time.perf_counter()
        self._after_id = self.root.after(0, self._tick)
        try:
            self.root.mainloop()
        except KeyboardInterrupt:
            self.closed_by = self.closed_by or "interrupt"
            self.shutdown()
        character = self.engine.character
        playback = self.engine.playback_seconds
        if self.seconds is not None:
            playback = min(playback, self.seconds)
        cycles = (int(playback // character.duration + 1e-9)
                  if character.loop and character.duration > 0 else 0)
        return AppSummary(playback, cycles, self.engine.finished, self.engine.num_ticks,
                          self.closed_by or "control", self.error)

    def _tick(self) -> None:
        self._after_id = None
        if self.closed_by is not None:
            return
        if not self.viewer.connected:
            self.close("display")
            return
        now = time.perf_counter()
        pb = self.viewer.pb
        try:
            info = self.engine.tick(now)
            self.viewer.follow(info.roots, info.root_rotation, now)
        except pb.error:
            if not self.viewer.connected:
                self.close("display")
                return
            raise
        if not self.tick_times and self.window.pad_view_pending:
            pad_views.start_import()     # once the first frame is up: it competes for the GIL
        self.tick_times.append(now)
        self.drain()
        self._drain_opened()
        if (self.engine.ready or self.engine.mode != "physics") and not self._playing:
            self._playing = True
            if self._on_playing is not None:
                self._on_playing()
        if self.seconds is not None and self.engine.ready and info.playback_seconds >= self.seconds:
            self.close("seconds")
            return
        if not self.engine.ready:
            # PyBullet holds the GIL while a GUI command waits for the window's render
            # loop, so a 30 Hz loop here would starve the loading worker: a motion file
            # plays at 15 frames a second meanwhile, a policy character (which waits for
            # the models) is looked at four times a second.
            self._redraw_pad_view(now, force=True)
            self._deadline = time.perf_counter()
            interval = LOADING_TICK_MS if self.engine.mode == "physics" else LOADING_PLAY_TICK_MS
            self._after_id = self.root.after(interval, self._tick)
            return
        self._deadline += self.period
        if self._deadline < now - self.period:
            self._deadline = now  # fell behind (a stall): do not try to catch up with a burst
        self._redraw_pad_view(now)
        delay = max(1, int(round((self._deadline - time.perf_counter()) * 1000)))
        self._after_id = self.root.after(delay, self._tick)

    def _redraw_pad_view(self, now: float, force: bool = False) -> None:
        """Redraw the PAD view if it is due and the frame leaves time for it (or it is overdue);
        build it first once matplotlib has been imported."""
        if self.window.pad_view_pending and pad_views.imported():
            self.window.build_pad_view()
        view = self.window.pad_view
        if not view.due(now):
            return
        slack = self._deadline - time.perf_counter()
        if force or slack >= PAD_VIEW_SLACK_SECONDS or view.waited(now) >= PAD_VIEW_OVERDUE_SECONDS:
            view.redraw(now)

    def drain(self) -> None:
        """Show every message the engine posted (Tk main thread)."""
        now = time.perf_counter()
        for message in drain(self.engine.messages):
            self.last_messages[type(message)] = message
            if isinstance(message, PadReading):
                self.last_messages["final" if message.final else "latest"] = message
            self.window.show(message, now)

    # ------------------------------------------------------------- actions
    def confirm(self, pad, intensity: float) -> None:
        """The Confirm button: start a synthesis (a newer one supersedes this one)."""
        if not self.engine.confirm_enabled:
            return
        self.engine.request_edit(pad, intensity)
        self.drain()

    def set_method(self, method: str) -> None:
        """The method selector: the next edit's method (an edit shown is made again with it)."""
        self.engine.set_method(method)
        self.drain()

    def compare(self, show_baseline: bool) -> None:
        """The compare toggle: the baseline on the main character, or the edit again."""
        self.engine.compare(show_baseline)
        self.drain()

    def show_reference(self, visible: bool) -> None:
        self.engine.show_reference(visible)
        self.drain()

    def reset(self) -> None:
        """Reset to baseline: the edit is dropped."""
        self.engine.reset_to_baseline()
        self.drain()

    def toggle_pause(self) -> None:
        self.engine.set_paused(not self.engine.paused, time.perf_counter())
        self.drain()

    def open_source(self, path: str | os.PathLike) -> None:
        """Play ``path`` (a motion, a BVH or a policy run file) once it has loaded."""
        self.window.say(f"Opening {path} ...", error=False)
        from eemc.app.sources import open_in_background

        open_in_background(path, self._opened)

    def save_edit(self, path: str | os.PathLike) -> None:
        """Write the edit shown (and its record) to ``path``; the window says how it went."""
        try:
            self.engine.save_edit(path)
        except InputError as exc:
            self.window.say(str(exc))
            return
        self.window.say(f"Saving {path} ...", error=False)

    def save_screenshot(self, path: str | os.PathLike) -> None:
        """Write a PNG of the screen (the display and the control window) to ``path``."""
        self.root.update_idletasks()
        try:
            width, height = grab_screen(path)
        except InputError as exc:
            self.window.say(str(exc))
            return
        self.window.say(f"Saved a {width} x {height} screenshot to {path}", error=False)

    def ask_open(self) -> None:
        from tkinter import filedialog

        path = filedialog.askopenfilename(parent=self.root, title="Open a motion or a policy",
                                          filetypes=OPEN_TYPES)
        if path:
            self.open_source(path)

    def ask_save_edit(self) -> None:
        from tkinter import filedialog

        path = filedialog.asksaveasfilename(parent=self.root, title="Save the edited motion",
                                            filetypes=SAVE_TYPES, defaultextension=".json")
        if path:
            self.save_edit(path)

    def ask_save_screenshot(self) -> None:
        from tkinter import filedialog

        path = filedialog.asksaveasfilename(parent=self.root, title="Save a screenshot",
                                            filetypes=[("PNG", "*.png")], defaultextension=".png")
        if path:
            self.save_screenshot(path)

    # ---------------------------------------------------------- switching
    def _drain_opened(self) -> None:
        for message in drain(self._opened):
            self.last_messages[type(message)] = message
            if isinstance(message, SourceOpened):
                self._switch_to(message.source)
            elif isinstance(message, SourceFailed):
                self.window.say(message.message)     # the current motion plays on

    def _switch_to(self, source) -> None:
        """Play ``source`` from now on, with the models (and settings) of the current engine."""
        from eemc.sim.scene import remove_bodies

        old = self.engine
        old.close(write_recordings=False, timeout=1.0)
        self._retired.append(old)
        remove_bodies(self.viewer.client)
        config = dataclasses.replace(self.config, method=old.method,
                                     show_reference=old.reference_shown)
        self.engine = LiveEngine(self.viewer.client, source, config, self._generator_factory,
                                 models=old.models)
        for key in ("latest", "final"):
            self.last_messages.pop(key, None)
        self.window.source_changed(Path(source.path).name)
        self.window.say(f"Opened {source.path}", error=False)
        self.engine.start()
        self.drain()

    # -------------------------------------------------------------- closing
    def close_from_control(self) -> None:
        self.close("control")

    def close(self, by: str) -> None:
        if self.closed_by is None:
            self.closed_by = by
        self.shutdown()

    def shutdown(self) -> None:
        """Join the workers, write recordings, close both windows."""
        if self._after_id is not None:
            try:
                self.root.after_cancel(self._after_id)
            except tk.TclError:
                pass
            self._after_id = None
        self.engine.close()
        for engine in self._retired:
            engine.join(10.0)
        self.viewer.close()
        try:
            self.root.destroy()
        except tk.TclError:
            pass

    def _callback_error(self, exc_type, exc, tb) -> None:
        import traceback

        self.error = "".join(traceback.format_exception(exc_type, exc, tb))
        print(self.error, file=sys.stderr)
        self.close("error")

"""The Motion Controller & Emotion Classifier window (thesis §4.4.2, §5.7.2, Figs. 4.8, 4.10, 6.1)
and the application that runs it beside the PyBullet display.

Threads: everything here runs on the Tk main thread.  :class:`Application`
drives the engine (:class:`eemc.app.engine.LiveEngine`) and the PyBullet window
(:class:`gui.viewer.Viewer`) from one ``root.after`` loop at 30 Hz and drains
the engine's message queue there; the engine's workers never touch a widget.
:class:`ControlWindow` only builds widgets and shows messages.
"""
from __future__ import annotations

import collections
import sys
import time
import tkinter as tk
from dataclasses import dataclass
from tkinter import ttk
from typing import Callable

from eemc.app.config import LiveConfig
from eemc.app.engine import LiveEngine
from eemc.app.messages import EditApplied, Failure, ModelsReady, PadReading, SystemState
from eemc.emotions import PRESETS

WINDOW_TITLE = "EEMC - Motion Controller & Emotion Classifier"
LOADING_TEXT = ("Loading the emotion classification and motion synthesis models...\n"
                "The emotion reading and the controls start when they are ready.")
READY_TEXT = ("Models loaded in {seconds:.1f} s.\n"
              "Choose an emotion (sliders or a preset), then Confirm.")
"""Takes the loading notice's place (same two lines: the window keeps its size)."""
LOADING_TICK_MS = 250
"""Display loop interval while the models load and nothing moves (a policy character),
milliseconds."""
LOADING_PLAY_TICK_MS = 66
"""The same while a motion file plays during the load: 15 frames a second, smooth enough
to see the character walk, few enough to leave the loading worker the GIL."""
COLOURS = {"green": "#168a2e", "yellow": "#b38f00", "red": "#c62020"}
"""Text colours of the closest emotion (thesis §5.7.2); darker than pure yellow to stay readable."""
PRESET_BUTTONS: dict[str, str] = {
    "Exhausted/Tired": "Tired", "Confident": "Confident", "Angry": "Angry",
    "Afraid": "Afraid", "Happy": "Happy", "Sad": "Sad",
}
"""The six template buttons of the control window (thesis §4.4.2) -> the emotion whose PAD
(:data:`eemc.emotions.PRESETS`) they put on the sliders."""


def state_line(state: SystemState) -> str:
    """The system state line's text (thesis §4.4.2)."""
    return (f"Animation: {state.animation}  |  Emotion prediction: {state.prediction}  |  "
            f"Motion synthesis: {state.synthesis}")


class ControlWindow:
    """The control window's widgets; ``on_confirm(pad, intensity)`` and ``on_close()`` are callbacks."""

    def __init__(self, root: tk.Tk, on_confirm: Callable[[tuple, float], None],
                 on_close: Callable[[], None]):
        self.root = root
        self._on_confirm = on_confirm
        root.title(WINDOW_TITLE)
        root.protocol("WM_DELETE_WINDOW", on_close)
        root.resizable(False, False)
        frame = ttk.Frame(root, padding=10)
        frame.grid(sticky="nsew")

        widest = max(len(line) for text in (LOADING_TEXT, READY_TEXT.format(seconds=99.9))
                     for line in text.splitlines())
        self.loading_label = ttk.Label(frame, text=LOADING_TEXT, foreground="#444",
                                       justify="center", anchor="center", width=widest,
                                       padding=(0, 4, 0, 8))
        self.loading_label.grid(row=0, column=0, columnspan=3)

        ttk.Label(frame, text="Emotion Classifier", font=("TkDefaultFont", 11, "bold")).grid(
            row=1, column=0, columnspan=3, sticky="w")
        self.pad_labels = {}
        for column, name in enumerate(("Pleasure", "Arousal", "Dominance")):
            label = ttk.Label(frame, text=f"{name}: -", width=16)
            label.grid(row=2, column=column, sticky="w")
            self.pad_labels[name] = label
        self.emotion_label = tk.Label(frame, text="Closest emotion: -", font=("TkDefaultFont", 11))
        self.emotion_label.grid(row=3, column=0, columnspan=3, sticky="w", pady=(2, 0))
        self.final_label = ttk.Label(frame, text="Whole animation: (after the first play-through)")
        self.final_label.grid(row=4, column=0, columnspan=3, sticky="w")

        ttk.Separator(frame).grid(row=5, column=0, columnspan=3, sticky="ew", pady=8)
        ttk.Label(frame, text="Motion Controller", font=("TkDefaultFont", 11, "bold")).grid(
            row=6, column=0, columnspan=3, sticky="w")
        self.pad_variables = {}
        self.sliders = {}
        for row, name in enumerate(("Pleasure", "Arousal", "Dominance"), start=7):
            variable = tk.DoubleVar(value=0.0)
            slider = tk.Scale(frame, from_=-1.0, to=1.0, resolution=0.01, orient="horizontal",
                              length=330, label=name, variable=variable)
            slider.grid(row=row, column=0, columnspan=3, sticky="ew")
            self.pad_variables[name] = variable
            self.sliders[name] = slider
        self.intensity_variable = tk.DoubleVar(value=1.0)
        self.intensity_slider = tk.Scale(frame, from_=0.0, to=1.0, resolution=0.01,
                                         orient="horizontal", length=330, label="Intensity",
                                         variable=self.intensity_variable)
        self.intensity_slider.grid(row=10, column=0, columnspan=3, sticky="ew")

        presets = ttk.Frame(frame)
        presets.grid(row=11, column=0, columnspan=3, pady=(6, 0))
        self.preset_buttons = {}
        for index, (label, emotion) in enumerate(PRESET_BUTTONS.items()):
            button = ttk.Button(presets, text=label, width=15,
                                command=lambda emotion=emotion: self.set_sliders(PRESETS[emotion]))
            button.grid(row=index // 3, column=index % 3, padx=2, pady=2)
            self.preset_buttons[label] = button
        self.confirm_button = ttk.Button(frame, text="Confirm", command=self._confirm)
        self.confirm_button.grid(row=12, column=0, columnspan=3, pady=(8, 4))

        ttk.Separator(frame).grid(row=13, column=0, columnspan=3, sticky="ew", pady=6)
        self.state_label = ttk.Label(frame, text="Animation: loading", foreground="#333")
        self.state_label.grid(row=14, column=0, columnspan=3, sticky="w")
        self.message_label = ttk.Label(frame, text="", foreground=COLOURS["red"], wraplength=420)
        self.message_label.grid(row=15, column=0, columnspan=3, sticky="w")
        self.set_interactive(False)
        self.confirm_button.state(["disabled"])

    # ------------------------------------------------------------ controls
    def set_sliders(self, pad) -> None:
        """Put a PAD point on the three sliders (what a preset button does)."""
        for name, value in zip(("Pleasure", "Arousal", "Dominance"), pad):
            self.pad_variables[name].set(round(float(value), 2))

    def slider_pad(self) -> tuple[float, float, float]:
        return tuple(float(self.pad_variables[name].get())
                     for name in ("Pleasure", "Arousal", "Dominance"))

    def _confirm(self) -> None:
        self._on_confirm(self.slider_pad(), float(self.intensity_variable.get()))

    def set_interactive(self, enabled: bool) -> None:
        """Sliders and preset buttons on or off (off while the models load, Fig. 4.8)."""
        for slider in (*self.sliders.values(), self.intensity_slider):
            slider.configure(state="normal" if enabled else "disabled")
        for button in self.preset_buttons.values():
            button.state(["!disabled"] if enabled else ["disabled"])

    # ------------------------------------------------------------ messages
    def show(self, message) -> None:
        if isinstance(message, ModelsReady):
            self.loading_label.configure(text=READY_TEXT.format(seconds=message.seconds))
            self.set_interactive(True)
        elif isinstance(message, SystemState):
            self.state_label.configure(text=state_line(message))
            self.confirm_button.state(["!disabled"] if message.confirm_enabled else ["disabled"])
        elif isinstance(message, PadReading):
            text = (f"{message.emotion}  (SSE {message.distance:.3f})")
            if message.final:
                pad = ", ".join(f"{v:+.2f}" for v in message.pad)
                self.final_label.configure(text=f"Whole animation: {message.emotion}  ({pad})")
                return
            for name, value in zip(("Pleasure", "Arousal", "Dominance"), message.pad):
                self.pad_labels[name].configure(text=f"{name}: {value:+.2f}")
            self.emotion_label.configure(text=f"Closest emotion: {text}",
                                         foreground=COLOURS[message.colour])
        elif isinstance(message, EditApplied):
            self.message_label.configure(text="", foreground="#333")
        elif isinstance(message, Failure):
            self.message_label.configure(text=message.message, foreground=COLOURS["red"])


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


class Application:
    """The PyBullet display and the control window in one process, one thread.

    ``seconds`` ends the session after that much playback (tests, benchmarks);
    ``on_start(app)`` runs once the windows exist (test drivers schedule their
    steps with ``app.root.after`` from it); ``on_playing()`` once the animation
    starts.
    """

    FRAME_HISTORY = 4096

    def __init__(self, source, config: LiveConfig = LiveConfig(), *,
                 seconds: float | None = None, generator_factory=None,
                 on_start: Callable[["Application"], None] | None = None,
                 on_playing: Callable[[], None] | None = None,
                 display_size: tuple[int, int] = (640, 480)):
        from gui.viewer import Viewer

        self.seconds = seconds
        self._on_playing = on_playing
        self.viewer = Viewer(*display_size)
        self.root = tk.Tk()
        self.root.report_callback_exception = self._callback_error
        self.root.geometry(f"+{display_size[0] + 10}+0")
        self.window = ControlWindow(self.root, self.confirm, self.close_from_control)
        self.engine = LiveEngine(self.viewer.client, source, config, generator_factory)
        self.period = 1.0 / config.rate_hz
        self.tick_times: collections.deque[float] = collections.deque(maxlen=self.FRAME_HISTORY)
        """perf_counter() of the latest display ticks."""
        self.last_messages: dict[type, object] = {}
        """The latest message of each type shown."""
        self.closed_by: str | None = None
        self.error: str | None = None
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
        self.tick_times.append(now)
        self.drain()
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
            self._deadline = time.perf_counter()
            interval = LOADING_TICK_MS if self.engine.mode == "physics" else LOADING_PLAY_TICK_MS
            self._after_id = self.root.after(interval, self._tick)
            return
        self._deadline += self.period
        if self._deadline < now - self.period:
            self._deadline = now  # fell behind (a stall): do not try to catch up with a burst
        delay = max(1, int(round((self._deadline - time.perf_counter()) * 1000)))
        self._after_id = self.root.after(delay, self._tick)

    def drain(self) -> None:
        """Show every message the engine posted (Tk main thread)."""
        while True:
            try:
                message = self.engine.messages.get_nowait()
            except Exception:  # queue.Empty
                return
            self.last_messages[type(message)] = message
            if isinstance(message, PadReading):
                self.last_messages["final" if message.final else "latest"] = message
            self.window.show(message)

    # -------------------------------------------------------------- actions
    def confirm(self, pad, intensity: float) -> None:
        """The Confirm button: start a synthesis (a newer one supersedes this one)."""
        if not self.engine.confirm_enabled:
            return
        self.engine.request_edit(pad, intensity)
        self.drain()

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

"""The Motion Controller & Emotion Classifier window (thesis §4.4.2, §5.7.2, Figs. 4.8, 4.10,
5.11, 5.12, 6.1): its widgets, menus and keyboard shortcuts.

Threads: the Tk main thread only.  The window holds no state of the session: it shows
the engine's messages (:meth:`ControlWindow.show`) and turns every control into a call
of :class:`WindowActions` (the application's methods).  Its wording lives here.

Layout: the loading notice on top; left, the Emotion Classifier readouts and the
Motion Controller (P, A, D and intensity sliders, the six presets, the method, Confirm,
compare / reference / reset); right, the PAD view (:mod:`gui.pad_view`); below, the
edit's readout, the system state line and the last message.
"""
from __future__ import annotations

import tkinter as tk
from dataclasses import dataclass
from tkinter import font, ttk
from typing import Callable

from eemc.app.messages import (EditApplied, EditSaved, Failure, ModelsReady, PadReading,
                               Showing, SystemState)
from eemc.emotions import PRESETS
from eemc.synthesis.config import METHODS
from gui.pad_view import Contents, PadView, Placeholder

WINDOW_TITLE = "EEMC - Motion Controller & Emotion Classifier"
LOADING_TEXT = ("Loading the emotion classification and motion synthesis models...\n"
                "The emotion reading and the controls start when they are ready.")
READY_TEXT = ("Models loaded in {seconds:.1f} s.\n"
              "Choose an emotion (sliders, a preset or the PAD plane), then Confirm.")
"""Takes the loading notice's place (same two lines: the window keeps its size)."""
COLOURS = {"green": "#168a2e", "yellow": "#b38f00", "red": "#c62020"}
"""Text colours of the closest emotion (thesis §5.7.2); darker than pure yellow to stay readable."""
INFO_COLOUR = "#1d4f91"
PRESET_BUTTONS: dict[str, str] = {
    "Exhausted/Tired": "Tired", "Confident": "Confident", "Angry": "Angry",
    "Afraid": "Afraid", "Happy": "Happy", "Sad": "Sad",
}
"""The six template buttons of the control window (thesis §4.4.2) -> the emotion whose PAD
(:data:`eemc.emotions.PRESETS`) they put on the sliders."""
METHOD_LABELS: dict[str, str] = {"style": "style layers", "ae": "rules + AutoEncoder",
                                 "direct": "rules + Direct"}
"""Synthesis method -> its name in the selector (every one of
:data:`eemc.synthesis.synthesizer.METHODS`)."""
AXES = ("Pleasure", "Arousal", "Dominance")
NO_EDIT_TEXT = "Edit: none (the baseline)"
STATE_WIDTH = 68
"""Characters of the state line and the message (a fixed width: the window keeps its size)."""
LEFT_PIXELS = 340
"""Width of the classifier's and the controller's column; the PAD view is beside it."""
FONT_SIZE = 9
"""Points of the window's text: the PAD view beside the controls fits a 1280-pixel-wide
screen next to the 640-pixel display."""


def state_line(state: SystemState) -> str:
    """The system state line's text (thesis §4.4.2), on two lines."""
    return (f"Animation: {state.animation}  |  Emotion prediction: {state.prediction}\n"
            f"Motion synthesis: {state.synthesis} | Method: {state.method} | "
            f"Showing: {state.showing}")


def edit_text(applied: EditApplied) -> str:
    """The readout of an applied edit: its target, intensity, method, tempo and stride."""
    pad = ", ".join(f"{v:+.2f}" for v in applied.pad)
    return (f"Edit: ({pad}) at {applied.intensity:.2f}, {applied.method}: "
            f"tempo x{applied.tempo:.2f}, stride x{applied.stride:.2f}")


@dataclass(frozen=True)
class WindowActions:
    """What the window's controls call (:class:`gui.app.Application` provides them)."""

    confirm: Callable[[tuple, float], None]
    open_file: Callable[[], None]
    """Ask for a file and open it (File > Open, Ctrl+O)."""
    save_edit: Callable[[], None]
    """Ask for a path and save the edit (File > Save edited motion, Ctrl+S)."""
    save_screenshot: Callable[[], None]
    set_method: Callable[[str], None]
    compare: Callable[[bool], None]
    show_reference: Callable[[bool], None]
    reset: Callable[[], None]
    toggle_pause: Callable[[], None]
    close: Callable[[], None]


class ControlWindow:
    """The control window's widgets on ``root``, calling ``actions``; ``pad_view=False``
    leaves the PAD view out (a benchmark's comparison)."""

    def __init__(self, root: tk.Tk, actions: WindowActions, pad_view: bool = True):
        self.root = root
        self.actions = actions
        root.title(WINDOW_TITLE)
        root.protocol("WM_DELETE_WINDOW", actions.close)
        root.resizable(False, False)
        for name in ("TkDefaultFont", "TkTextFont", "TkMenuFont"):
            font.nametofont(name, root).configure(size=FONT_SIZE)
        self._build_menus()
        frame = ttk.Frame(root, padding=(8, 4, 8, 6))
        frame.grid(sticky="nsew")
        self.loading_label = ttk.Label(frame, text=LOADING_TEXT, foreground="#444",
                                       justify="center", anchor="center", width=STATE_WIDTH,
                                       padding=(0, 0, 0, 4))
        self.loading_label.grid(row=0, column=0, columnspan=2)
        left = ttk.Frame(frame)
        left.grid(row=1, column=0, sticky="nw")
        self._build_classifier(left)
        ttk.Separator(left).grid(row=5, column=0, columnspan=3, sticky="ew", pady=4)
        self._build_controller(left)
        root.update_idletasks()        # a fixed width: no reading ever resizes the window
        left.configure(width=LEFT_PIXELS, height=left.winfo_reqheight())
        left.grid_propagate(False)
        left.columnconfigure(0, weight=1)
        self.pad_contents = Contents()
        """What the PAD view shows (kept while the view waits to be built)."""
        self._pad_view_wanted = pad_view
        self.pad_view = Placeholder(frame, self.pad_contents)
        self.pad_view.widget.grid(row=1, column=1, sticky="n", padx=(4, 0))
        self._build_status(frame)
        self.set_interactive(False)
        self.confirm_button.state(["disabled"])
        self._sliders_moved()
        self._bind_keys()

    # ------------------------------------------------------------ building
    def _build_menus(self) -> None:
        menubar = tk.Menu(self.root)
        files = tk.Menu(menubar, tearoff=False)
        files.add_command(label="Open...", accelerator="Ctrl+O", command=self.actions.open_file)
        files.add_command(label="Save edited motion...", accelerator="Ctrl+S",
                          command=self.actions.save_edit)
        files.add_command(label="Save screenshot...", command=self.actions.save_screenshot)
        files.add_separator()
        files.add_command(label="Quit", accelerator="Ctrl+Q", command=self.actions.close)
        menubar.add_cascade(label="File", menu=files)
        self.file_menu = files
        self.root.configure(menu=menubar)

    def _build_classifier(self, frame: ttk.Frame) -> None:
        ttk.Label(frame, text="Emotion Classifier", font=("TkDefaultFont", FONT_SIZE + 1, "bold")).grid(
            row=1, column=0, columnspan=3, sticky="w")
        self.pad_labels = {}
        readouts = ttk.Frame(frame)
        readouts.grid(row=2, column=0, columnspan=3, sticky="ew")
        for column, name in enumerate(AXES):
            label = ttk.Label(readouts, text=f"{name}: -")
            label.grid(row=0, column=column, sticky="w")
            readouts.columnconfigure(column, weight=1)
            self.pad_labels[name] = label
        self.emotion_label = tk.Label(frame, text="Closest emotion: -",
                                      font=("TkDefaultFont", FONT_SIZE + 1))
        self.emotion_label.grid(row=3, column=0, columnspan=3, sticky="w")
        self.final_label = ttk.Label(frame, text="Whole animation: (after the first play-through)")
        self.final_label.grid(row=4, column=0, columnspan=3, sticky="w")

    def _build_controller(self, frame: ttk.Frame) -> None:
        ttk.Label(frame, text="Motion Controller", font=("TkDefaultFont", FONT_SIZE + 1, "bold")).grid(
            row=6, column=0, columnspan=3, sticky="w")
        self.pad_variables, self.sliders = {}, {}
        for row, name in enumerate(AXES, start=7):
            variable = tk.DoubleVar(value=0.0)
            slider = tk.Scale(frame, from_=-1.0, to=1.0, resolution=0.01, orient="horizontal",
                              length=300, label=name, variable=variable, width=12)
            slider.grid(row=row, column=0, columnspan=3, sticky="ew")
            variable.trace_add("write", lambda *_: self._sliders_moved())
            self.pad_variables[name], self.sliders[name] = variable, slider
        self.intensity_variable = tk.DoubleVar(value=1.0)
        self.intensity_slider = tk.Scale(frame, from_=0.0, to=1.0, resolution=0.01,
                                         orient="horizontal", length=300, label="Intensity",
                                         variable=self.intensity_variable, width=12)
        self.intensity_slider.grid(row=10, column=0, columnspan=3, sticky="ew")
        presets = ttk.Frame(frame)
        presets.grid(row=11, column=0, columnspan=3, pady=(4, 0), sticky="ew")
        ttk.Style(self.root).configure("Preset.TButton", padding=(1, 1))
        self.preset_buttons = {}
        for index, (label, emotion) in enumerate(PRESET_BUTTONS.items()):
            button = ttk.Button(presets, text=label, style="Preset.TButton", takefocus=False,
                                command=lambda emotion=emotion: self.set_sliders(PRESETS[emotion]))
            button.grid(row=index // 3, column=index % 3, padx=1, pady=1, sticky="ew")
            presets.columnconfigure(index % 3, weight=1)
            self.preset_buttons[label] = button
        row = ttk.Frame(frame)
        row.grid(row=12, column=0, columnspan=3, sticky="ew", pady=(6, 2))
        ttk.Label(row, text="Method:").pack(side="left")
        self.method_variable = tk.StringVar(value=METHOD_LABELS["style"])
        self.method_box = ttk.Combobox(row, textvariable=self.method_variable, state="readonly",
                                       values=[METHOD_LABELS[m] for m in METHODS], width=18,
                                       takefocus=False)
        self.method_box.bind("<<ComboboxSelected>>", lambda _: self._method_chosen())
        self.method_box.pack(side="left", padx=(4, 8))
        self.confirm_button = ttk.Button(row, text="Confirm", takefocus=False,
                                         command=self._confirm)
        self.confirm_button.pack(side="right")
        self._build_compare(frame)

    def _build_compare(self, frame: ttk.Frame) -> None:
        row = ttk.Frame(frame)
        row.grid(row=13, column=0, columnspan=3, sticky="ew")
        self.compare_variable = tk.BooleanVar(value=False)
        self.compare_button = ttk.Checkbutton(
            row, text="Show baseline", variable=self.compare_variable, takefocus=False,
            command=lambda: self.actions.compare(self.compare_variable.get()))
        self.compare_button.pack(side="left")
        self.reference_variable = tk.BooleanVar(value=False)
        self.reference_button = ttk.Checkbutton(
            row, text="Reference", variable=self.reference_variable, takefocus=False,
            command=lambda: self.actions.show_reference(self.reference_variable.get()))
        self.reference_button.pack(side="left", padx=(8, 0))
        self.reset_button = ttk.Button(row, text="Reset to baseline", takefocus=False,
                                       command=self.actions.reset)
        self.reset_button.pack(side="right")

    def _build_status(self, frame: ttk.Frame) -> None:
        self.edit_label = ttk.Label(frame, text=NO_EDIT_TEXT, width=STATE_WIDTH)
        self.edit_label.grid(row=2, column=0, columnspan=2, sticky="w", pady=(4, 0))
        ttk.Separator(frame).grid(row=3, column=0, columnspan=2, sticky="ew", pady=4)
        self.state_label = ttk.Label(frame, text="Animation: loading\n", foreground="#333",
                                     width=STATE_WIDTH)
        self.state_label.grid(row=4, column=0, columnspan=2, sticky="w")
        self.message_label = ttk.Label(frame, text="", foreground=COLOURS["red"],
                                       width=STATE_WIDTH, wraplength=590)
        self.message_label.grid(row=5, column=0, columnspan=2, sticky="w")

    def _bind_keys(self) -> None:
        """Space: pause; Enter: Confirm; Ctrl+O, Ctrl+S: open, save the edit; Ctrl+Q: quit.
        The buttons take no keyboard focus, so that space never presses one of them."""
        root = self.root
        root.bind("<space>", lambda _: self.actions.toggle_pause())
        root.bind("<Return>", lambda _: self._confirm())
        root.bind("<KP_Enter>", lambda _: self._confirm())
        root.bind("<Control-o>", lambda _: self.actions.open_file())
        root.bind("<Control-s>", lambda _: self.actions.save_edit())
        root.bind("<Control-q>", lambda _: self.actions.close())

    # ------------------------------------------------------------ controls
    def set_sliders(self, pad) -> None:
        """Put a PAD point on the three sliders (what a preset button does)."""
        for name, value in zip(AXES, pad):
            self.pad_variables[name].set(round(float(value), 2))

    def slider_pad(self) -> tuple[float, float, float]:
        return tuple(float(self.pad_variables[name].get()) for name in AXES)

    @property
    def pad_view_pending(self) -> bool:
        """The PAD view is wanted and not built yet (:meth:`build_pad_view`)."""
        return self._pad_view_wanted and isinstance(self.pad_view, Placeholder)

    def build_pad_view(self) -> None:
        """Put the PAD view in its frame (once matplotlib is imported, :mod:`gui.pad_view`)."""
        frame = self.pad_view.widget
        self.pad_view = PadView(frame, self._plane_clicked, self.pad_contents)
        self.pad_view.widget.grid(row=0, column=0, sticky="nw")

    def _sliders_moved(self) -> None:
        try:
            self.pad_contents.set_sliders(self.slider_pad())
        except tk.TclError:
            pass                       # a slider's text is being edited (not a number yet)

    def _plane_clicked(self, pleasure: float, arousal: float) -> None:
        """A click on the PAD plane: Pleasure and Arousal from it, Dominance from its slider."""
        if str(self.sliders["Pleasure"].cget("state")) == "disabled":
            return
        self.set_sliders((pleasure, arousal, self.slider_pad()[2]))

    def _confirm(self) -> None:
        if not self.confirm_button.instate(["disabled"]):
            self.actions.confirm(self.slider_pad(), float(self.intensity_variable.get()))

    def _method_chosen(self) -> None:
        label = self.method_variable.get()
        self.actions.set_method(next(m for m, text in METHOD_LABELS.items() if text == label))

    def set_interactive(self, enabled: bool) -> None:
        """Sliders, presets and the editing controls on or off (off while the models load,
        Fig. 4.8)."""
        for slider in (*self.sliders.values(), self.intensity_slider):
            slider.configure(state="normal" if enabled else "disabled")
        for button in (*self.preset_buttons.values(), self.compare_button, self.reset_button):
            button.state(["!disabled"] if enabled else ["disabled"])
        self.method_box.state(["!disabled", "readonly"] if enabled else ["disabled"])

    def source_changed(self, name: str) -> None:
        """Another file plays: the readings start again."""
        self.root.title(f"{WINDOW_TITLE} - {name}")
        for axis in AXES:
            self.pad_labels[axis].configure(text=f"{axis}: -")
        self.emotion_label.configure(text="Closest emotion: -", foreground="black")
        self.final_label.configure(text="Whole animation: (after the first play-through)")
        self.edit_label.configure(text=NO_EDIT_TEXT)
        self.loading_label.configure(text=LOADING_TEXT)
        self.set_interactive(False)
        self.pad_contents.clear()

    def say(self, text: str, error: bool = True) -> None:
        """One line under the state line: an error (red) or a note."""
        self.message_label.configure(text=text, foreground=COLOURS["red"] if error else INFO_COLOUR)

    # ------------------------------------------------------------ messages
    def show(self, message, now: float = 0.0) -> None:
        """Show one engine message (display-clock time ``now``, for the PAD view's trail)."""
        if isinstance(message, ModelsReady):
            self.loading_label.configure(text=READY_TEXT.format(seconds=message.seconds))
            self.set_interactive(True)
        elif isinstance(message, SystemState):
            self._show_state(message)
        elif isinstance(message, PadReading):
            self._show_reading(message, now)
        elif isinstance(message, EditApplied):
            self.say("", error=False)
            self.edit_label.configure(text=edit_text(message))
            self.pad_contents.set_target(message.pad)
        elif isinstance(message, EditSaved):
            self.say(f"Saved {message.path} and {message.record}", error=False)
        elif isinstance(message, Failure):
            self.say(message.message)

    def _show_state(self, state: SystemState) -> None:
        self.state_label.configure(text=state_line(state))
        self.confirm_button.state(["!disabled"] if state.confirm_enabled else ["disabled"])
        self.method_variable.set(METHOD_LABELS[state.method])
        self.compare_variable.set(state.showing is Showing.COMPARING)
        self.reference_variable.set(state.reference_shown)
        if state.showing is Showing.BASELINE:
            self.edit_label.configure(text=NO_EDIT_TEXT)
            self.pad_contents.set_target(None)

    def _show_reading(self, reading: PadReading, now: float) -> None:
        pad = ", ".join(f"{v:+.2f}" for v in reading.pad)
        if reading.final:
            self.final_label.configure(text=f"Whole animation: {reading.emotion} ({pad})")
            self.pad_contents.set_final(reading.pad)
            return
        for name, value in zip(AXES, reading.pad):
            self.pad_labels[name].configure(text=f"{name}: {value:+.2f}")
        self.emotion_label.configure(
            text=f"Closest emotion: {reading.emotion}  (SSE {reading.distance:.3f})",
            foreground=COLOURS[reading.colour])
        self.pad_contents.add_reading(reading.pad, now)

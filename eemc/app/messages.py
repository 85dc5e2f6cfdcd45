"""The typed messages in and out of the live engine (thesis §4.4.2).

Every message is a frozen dataclass put on a ``queue.Queue``; none is a
string-tagged tuple.

- **Out of the engine**, on :attr:`eemc.app.engine.LiveEngine.messages`, for
  whoever shows the session (the Tk window drains it with ``root.after``, the
  headless runner after every tick): :class:`ModelsReady`, :class:`SystemState`,
  :class:`PadReading`, :class:`EditApplied`, :class:`EditSaved`, :class:`Failure`.
  What one display tick showed is returned by ``LiveEngine.tick`` as a :class:`TickInfo`.
- **Opening a file** in a running window (:func:`eemc.app.sources.open_in_background`):
  :class:`SourceOpened` or :class:`SourceFailed`.
- **Into the synthesis worker** (:class:`eemc.app.worker.SynthesisWorker`):
  :class:`EditRequest` and :class:`FrameSynthesisRequest`.
- **From the worker into the engine**, on its inbox: :class:`ModelsLoaded`,
  :class:`LoadFailed`, :class:`EditSynthesized`, :class:`FrameSynthesizerBuilt`,
  :class:`SynthesisFailed`.

The models themselves (:class:`~eemc.app.models.Models`) live in :mod:`eemc.app.models`.

PAD values are in [-1, 1]; times in seconds.
"""
from __future__ import annotations

import queue
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from eemc.app.models import Models
from eemc.classifier import PadPrediction
from eemc.motion import Motion

__all__ = ["Animation", "Prediction", "Synthesis", "Showing", "ModelsReady", "SystemState",
           "PadReading", "EditApplied", "EditSaved", "Failure", "TickInfo", "EditRequest",
           "FrameSynthesisRequest", "Models", "ModelsLoaded", "LoadFailed", "EditSynthesized",
           "FrameSynthesizerBuilt", "SynthesisFailed", "SourceOpened", "SourceFailed", "drain"]


def drain(messages: queue.Queue) -> list:
    """Every message waiting on ``messages``, oldest first; never blocks."""
    items = []
    while True:
        try:
            items.append(messages.get_nowait())
        except queue.Empty:
            return items


# ============================================================ the state line
class Animation(StrEnum):
    """What the animation does (the state line's first part, thesis §4.4.2)."""

    LOADING = "loading"
    FIRST_PLAY = "first play"
    LOOPING = "looping"
    FINISHED = "finished"
    REPLAYING = "replaying"
    FELL = "fell"
    PAUSED = "paused"


class Prediction(StrEnum):
    """What the emotion classifier does."""

    WAITING = "waiting"
    PREDICTING = "predicting"
    STOPPED = "stopped"
    UNAVAILABLE = "unavailable"


class Synthesis(StrEnum):
    """What the motion synthesis does."""

    LOADING = "loading"
    WAITING_FOR_FIRST_LOOP = "waiting for first loop"
    STANDBY = "standby"
    SYNTHESIZING = "synthesizing"
    FAILED = "failed"
    UNAVAILABLE = "unavailable"


class Showing(StrEnum):
    """What the main character shows: the baseline, the edit, or the baseline while an edit
    is held for comparison (the control window's compare toggle)."""

    BASELINE = "baseline"
    EDIT = "edit"
    COMPARING = "baseline (comparing)"


# ====================================================== out of the engine
@dataclass(frozen=True)
class ModelsReady:
    """The classifier and the generator are loaded: classification and the controls start
    (a policy character's animation too; a motion file is already playing)."""

    seconds: float
    """Wall-clock seconds the loading took."""


@dataclass(frozen=True)
class SystemState:
    """The system state line (thesis §4.4.2); the values compare equal to their text."""

    animation: Animation
    prediction: Prediction
    synthesis: Synthesis
    confirm_enabled: bool
    """Whether an edit may be requested (after one full play-through, thesis §5.5)."""
    mode: str
    """"kinematic" or "physics"."""
    method: str = "style"
    """The synthesis method the next Confirm uses (:data:`eemc.synthesis.synthesizer.METHODS`)."""
    showing: Showing = Showing.BASELINE
    reference_shown: bool = False
    """Whether the orange reference character is in the display."""


@dataclass(frozen=True)
class PadReading(PadPrediction):
    """A prediction: the latest batch of 10 feature sets, or the whole animation's (Alg. 4.2),
    with its closest preset emotion (thesis §5.7.2); build it with ``from_pad``."""

    final: bool
    """True for the whole-animation prediction at the end of the first play-through."""


@dataclass(frozen=True)
class EditApplied:
    """An edit reached the character (kinematic: its cross-fade started)."""

    request: int
    pad: tuple[float, float, float]
    intensity: float
    method: str
    synthesis_seconds: float
    """From the request to the edit being applied, wall-clock seconds."""
    tempo: float = 1.0
    """How many times as fast as the baseline the edit plays (at its intensity)."""
    stride: float = 1.0
    """How many times as far as the baseline's the edit's steps reach (at its intensity)."""


@dataclass(frozen=True)
class EditSaved:
    """The edit was written: the motion ``path`` and its record (``NAME.synthesis.json``)."""

    path: str
    record: str


@dataclass(frozen=True)
class Failure:
    """Something went wrong in a worker; ``fatal`` when the session cannot go on."""

    message: str
    fatal: bool = False


@dataclass(frozen=True)
class TickInfo:
    """What one display tick showed."""

    playback_seconds: float
    roots: np.ndarray
    """(K, 3) world root positions, metres, of the K shown characters, main first."""
    root_rotation: np.ndarray
    """(4,) the main character's root orientation."""


# ================================================= into the synthesis worker
@dataclass(frozen=True)
class EditRequest:
    """A kinematic edit for the worker: the baseline performed with emotion ``pad``."""

    request: int
    """The engine's request number; a higher one supersedes this one."""
    pad: tuple[float, float, float]
    intensity: float
    method: str
    submitted: float
    """time.perf_counter() at the request."""
    baseline_pad: tuple[float, float, float] | None = None
    """What the classifier read the unedited first play-through as; None: taken as
    neutral.  The style method takes its layer away before adding the target's; the
    rules aim at the generator's change from it to the target."""


@dataclass(frozen=True, eq=False)
class FrameSynthesisRequest:
    """Build a per-frame synthesizer of a recorded baseline (physics mode, thesis §5.5)."""

    baseline: Motion
    """The simulated character's first uninterrupted cycle."""


# ============================================== from the worker to the engine
@dataclass(frozen=True, eq=False)
class ModelsLoaded:
    """The worker has loaded what it could; a model that failed to load is None in it."""

    models: Models


@dataclass(frozen=True)
class SynthesizerWarm:
    """The worker has analysed the baseline (for the rules: measured its response) and waits
    for requests; a first edit now takes the edit's own time."""


@dataclass(frozen=True)
class LoadFailed:
    """The models could not be loaded at all: the session cannot go on."""

    message: str


@dataclass(frozen=True, eq=False)
class EditSynthesized:
    """The edit of ``request`` (not posted when a newer request exists)."""

    request: EditRequest
    result: object
    """The :class:`eemc.synthesis.synthesizer.SynthesisResult` (its ``motion`` is shown)."""

    @property
    def motion(self) -> Motion:
        return self.result.motion


@dataclass(frozen=True, eq=False)
class FrameSynthesizerBuilt:
    """The per-frame synthesizer of a :class:`FrameSynthesisRequest`."""

    synthesizer: object
    """An :class:`eemc.synthesis.frame_synthesizer.FrameSynthesizer`."""


@dataclass(frozen=True)
class SynthesisFailed:
    """A synthesis failed; ``request`` is the edit's number (0: the per-frame synthesizer)."""

    request: int
    message: str


# ===================================================== opening another file
@dataclass(frozen=True, eq=False)
class SourceOpened:
    """A file opened from the window loaded: the session switches to it."""

    source: object
    """A :class:`eemc.app.sources.KinematicSource` or :class:`eemc.app.sources.PolicySource`."""


@dataclass(frozen=True)
class SourceFailed:
    """A file opened from the window could not be loaded; the current motion stays."""

    path: str
    message: str
    """One line naming the file and the problem (what ``--mocap`` would print)."""

"""The synthesis worker: loads the models, then runs kinematic syntheses one at a time
(thesis Fig. 4.8, §4.3.2, §5.5).

The thread (``eemc-live-synthesis``) never touches the scene.  It loads the
classifier and the starting method's model (Fig. 4.8 waits for them before anything
plays; the application plays a motion file at once and classifies the frames shown
meanwhile once the classifier is ready) -- or takes the :class:`~eemc.app.models.Models`
of the file open before, when the window opens another -- then serves the engine's requests
with :class:`eemc.synthesis.synthesizer.Synthesizer` (kinematic batch mode)
and builds a physics session's
:class:`~eemc.synthesis.frame_synthesizer.FrameSynthesizer`.  Requests do not queue:
a new one replaces a waiting one, and the result of one that was overtaken
while it ran is dropped (newer supersedes older).  Its results are the
messages of :mod:`eemc.app.messages` put on the engine's inbox.
"""
from __future__ import annotations

import queue
import threading
from typing import Callable

from eemc.app.config import LiveConfig
from eemc.app.messages import (EditRequest, EditSynthesized, FrameSynthesisRequest,
                               FrameSynthesizerBuilt, LoadFailed, ModelsLoaded, SynthesisFailed,
                               SynthesizerWarm)
from eemc.app.models import MethodModels, Models
from eemc.errors import InputError
from eemc.motion import Motion


class SynthesisWorker:
    """Loads the models, then runs kinematic batch syntheses one at a time.

    ``submit`` never blocks and never queues more than one request: a request
    waiting to start is replaced by a newer one, and a running one's result is
    dropped if a newer request exists when it finishes (newer supersedes older).
    Results go to ``inbox`` as :class:`~eemc.app.messages.ModelsLoaded`,
    :class:`~eemc.app.messages.LoadFailed`, :class:`~eemc.app.messages.EditSynthesized`,
    :class:`~eemc.app.messages.FrameSynthesizerBuilt` or
    :class:`~eemc.app.messages.SynthesisFailed`.
    """

    def __init__(self, config: LiveConfig, baseline: Motion | None, inbox: queue.Queue,
                 generator_factory: Callable | None = None, models: Models | None = None):
        self.config = config
        self.baseline = baseline
        self.inbox = inbox
        self._generator_factory = generator_factory
        self._given_models = models
        self._condition = threading.Condition()
        self._pending: EditRequest | FrameSynthesisRequest | None = None
        self._latest_request = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="eemc-live-synthesis", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def submit(self, request: EditRequest) -> None:
        with self._condition:
            self._latest_request = request.request
            self._pending = request
            self._condition.notify()

    def build_frame_synthesizer(self, baseline: Motion) -> None:
        """Ask for a per-frame synthesizer of a recorded baseline (physics mode)."""
        with self._condition:
            self._pending = FrameSynthesisRequest(baseline)
            self._condition.notify()

    def stop(self, timeout: float = 10.0) -> None:
        self._stop.set()
        with self._condition:
            self._condition.notify()
        if self._thread.is_alive():
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # ---------------------------------------------------------------- thread
    def _load(self) -> Models:
        from eemc.classifier import DEFAULT_MODEL_DIR, load_pad_regressor

        regressor = None
        errors = []
        try:
            regressor = load_pad_regressor(self.config.classifier_folder or DEFAULT_MODEL_DIR)
        except InputError as exc:
            errors.append(f"emotion classification unavailable: {exc}")
        methods = MethodModels(self.config.generator_folder, self._generator_factory)
        try:
            methods.load(self.config.method)
        except InputError as exc:
            errors.append(str(exc))
        methods.style_model()        # a few milliseconds; the method selector may want it
        return Models(regressor, methods, tuple(errors))

    def _run(self) -> None:
        from eemc.synthesis.synthesizer import Synthesizer

        method = self.config.method
        try:
            models = self._given_models or self._load()
            synthesizer = Synthesizer(generator=models,
                                      style_model=models.methods.style_model())
            loads = _loads(models.methods, method)     # else the state line says "unavailable"
            if loads:
                synthesizer.warm_up(method)
        except Exception as exc:  # noqa: BLE001 - reported in the window, not as a traceback
            self.inbox.put(LoadFailed(f"cannot load the models ({exc.__class__.__name__}: {exc})"))
            return
        with synthesizer:
            if loads and self.baseline is not None:
                # Before the window is told the models are in, so the controls come on with
                # everything warm: the baseline's analysis (and for the rules their response,
                # batch_edit.with_response, a second or two) competes with the display for the
                # two cores, and while the character plays during the load the window expects
                # that; once the controls are on, frames keep their 30 Hz (docs/app.md).
                try:
                    synthesizer.baseline(self.baseline, method)
                except Exception:  # noqa: BLE001 -- the first request reports it
                    pass
            self.inbox.put(ModelsLoaded(models))
            self.inbox.put(SynthesizerWarm())
            while (job := self._next_job()) is not None:
                if isinstance(job, FrameSynthesisRequest):
                    self._build_frames(job, synthesizer, models)
                else:
                    self._synthesize(job, synthesizer)

    def _next_job(self) -> EditRequest | FrameSynthesisRequest | None:
        """The request waiting (waits for one); None once the worker is stopped."""
        with self._condition:
            while self._pending is None and not self._stop.is_set():
                self._condition.wait()
            if self._stop.is_set():
                return None
            job, self._pending = self._pending, None
            return job

    def _build_frames(self, job: FrameSynthesisRequest, synthesizer, models: Models) -> None:
        from eemc.synthesis.config import METHODS
        from eemc.synthesis.frame_synthesizer import FrameSynthesizer

        for method in METHODS:
            # The per-frame editor runs on the display thread: every method's model is
            # loaded here first, so that switching methods there never waits for a load
            # (one that cannot load says so when it is chosen).
            _loads(models.methods, method)
        try:
            frames = FrameSynthesizer(job.baseline, synthesizer.config,
                                      generator=models,
                                      style_model=models.methods.style_model())
            try:     # the rules' response, measured here and not on the display thread
                frames.prepare()
            except Exception:  # noqa: BLE001 -- a method that cannot prepare says so when chosen
                pass
            self.inbox.put(FrameSynthesizerBuilt(frames))
        except Exception as exc:  # noqa: BLE001
            self.inbox.put(SynthesisFailed(0, f"per-frame synthesis unavailable: {exc}"))

    def _synthesize(self, job: EditRequest, synthesizer) -> None:
        try:
            result = synthesizer.synthesize(self.baseline, job.pad, job.method,
                                            job.intensity, job.baseline_pad)
        except InputError as exc:        # e.g. the method's model cannot be loaded
            self.inbox.put(SynthesisFailed(job.request, str(exc)))
            return
        except Exception as exc:  # noqa: BLE001
            self.inbox.put(SynthesisFailed(job.request, f"synthesis failed: {exc}"))
            return
        with self._condition:
            superseded = job.request != self._latest_request
        if not superseded:
            self.inbox.put(EditSynthesized(job, result))


def _loads(methods: MethodModels, method: str) -> bool:
    """Whether ``method``'s model is (now) loaded."""
    try:
        methods.load(method)
    except InputError:
        return False
    return True

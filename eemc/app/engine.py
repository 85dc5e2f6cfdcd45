"""The live EEMC engine: play a character, read its emotion, edit it on request
(thesis §4.4, Algorithm 4.1, §5.5, §5.7.2).

The engine has no window: :mod:`gui.app` drives it from the Tk main loop with a
PyBullet GUI client, ``main.py --headless`` and the benchmarks drive it with a
DIRECT client (:mod:`eemc.app.headless`).  Every call below is made from one
thread (the *display thread*); the work that must not stall the display runs
in workers that never touch the scene:

- **display thread** -- :meth:`LiveEngine.tick`, 30 times a second: advance the
  character (:mod:`eemc.app.characters`: the kinematic controller or the policy
  character), pose the green main and the optional orange reference character,
  give the frame to the classifier (:class:`eemc.app.reading.EmotionReader`: the
  streaming LMA extractor, the classifier whose own worker predicts each batch
  of 10), pick up finished syntheses and cross-fade them in.  The controls are
  methods called between ticks: :meth:`~LiveEngine.request_edit`,
  :meth:`~LiveEngine.set_method`, :meth:`~LiveEngine.compare`,
  :meth:`~LiveEngine.reset_to_baseline`, :meth:`~LiveEngine.show_reference`,
  :meth:`~LiveEngine.set_paused`, :meth:`~LiveEngine.save_edit`.
- **synthesis worker** (:class:`eemc.app.worker.SynthesisWorker`) -- loads the
  models, then serves edit requests one at a time (newer supersedes older).
- **final-prediction worker** -- waits for the classifier's last batches at the
  end of the first play-through and posts Algorithm 4.2's prediction.
- **save worker** (:mod:`eemc.app.saving`) -- writes the edit shown and its record.

The engine reports to whoever shows it by posting immutable messages
(:mod:`eemc.app.messages`: ``ModelsReady``, ``SystemState``, ``PadReading``,
``EditApplied``, ``EditSaved``, ``Failure``) on :attr:`LiveEngine.messages`, a ``queue.Queue``;
the Tk window drains it with ``root.after``.  Where the session is, is one
:class:`Phase`.

Policy characters (physics mode; DeepMimic and Spacetime Bounds policies,
:func:`eemc.sim.policy_run.make_character`) are edited per frame (thesis
§4.3.2): once the simulated baseline has been recorded for one reference cycle
(§5.5) a :class:`~eemc.synthesis.frame_synthesizer.FrameSynthesizer` edits the
policy's PD targets before every control step through
:class:`eemc.sim.policy_emotion.FrameEditor` (shared with ``python -m eemc play
RUN.json --emotion NAME``), cross-fading between targets.

One engine plays one source; the window opens another file by building a new engine
on the same client with the first one's :class:`~eemc.app.models.Models`.

Units: seconds, metres, radians, Hz; conventions of :mod:`eemc.rotations`.
"""
from __future__ import annotations

import queue
import threading
import time
from typing import Callable

import numpy as np

from eemc.app.characters import KinematicCharacter, PolicyCharacter
from eemc.app.config import LiveConfig
from eemc.app.messages import (Animation, EditApplied, EditRequest, EditSynthesized, Failure,
                               FrameSynthesizerBuilt, LoadFailed, ModelsLoaded, ModelsReady,
                               Prediction, Showing, Synthesis, SynthesisFailed, SynthesizerWarm,
                               SystemState, TickInfo, drain)
from eemc.app.models import Models
from eemc.app.phases import (ANIMATION, FALL, GET_UP, PASS_END, PLAYED_THROUGH, Phase)
from eemc.app.reading import EmotionReader
from eemc.app.sources import KinematicSource, PolicySource
from eemc.app.worker import SynthesisWorker
from eemc.errors import InputError
from eemc.motion import Motion
from eemc.sim.playback import stack_poses

FALL_SECONDS = 1.0
"""A fallen policy character gets up (a new episode from the same start) after this long."""

__all__ = ["LiveEngine", "Phase", "FALL_SECONDS"]


class LiveEngine:
    """The live system on one PyBullet client; call every method from one thread only.

    Args:
        client: a PyBullet client (GUI or DIRECT) from :func:`eemc.sim.scene.connect`.
        source: from :func:`eemc.app.sources.load_source`.
        config: the session's settings (``config.method`` is the starting method).
        generator_factory: tests and benchmarks may replace the shipped PAD -> LMA
            generators (a callable returning an object with ``generate(pad)``).
        play_while_loading: a motion file plays while the models load (its frames are
            classified once the classifier is ready); False waits, as Fig. 4.8 does, for the
            models and for the synthesis worker's analysis of the baseline (the headless
            runner, whose readings and edits must not depend on how long either took).
        models: the models of an engine that played another file in this window
            (:attr:`models`): not loaded again.
    """

    def __init__(self, client: int, source: KinematicSource | PolicySource,
                 config: LiveConfig = LiveConfig(), generator_factory: Callable | None = None,
                 play_while_loading: bool = True, models: Models | None = None):
        self.client = client
        self.source = source
        self.config = config
        self.play_while_loading = play_while_loading
        self.messages: queue.Queue = queue.Queue()
        """Messages for the window (see the module docstring); drain it often."""
        self._inbox: queue.Queue = queue.Queue()
        if isinstance(source, PolicySource):
            self.character = PolicyCharacter(client, source, config.show_reference)
            baseline = None
        else:
            self.character = KinematicCharacter(client, source.motion, config.show_reference,
                                                config.crossfade_seconds)
            baseline = source.motion
        self.mode = self.character.mode
        self._worker = SynthesisWorker(config, baseline, self._inbox, generator_factory, models)
        self._given_models = models
        self._phase = Phase.LOADING
        self._models: Models | None = None
        self.synthesizer_warm = False
        """The worker has analysed the baseline and waits for requests (a first edit takes
        the edit's own time); set by its ``SynthesizerWarm``."""
        self._reader = EmotionReader(config, self.messages)
        self._method = config.method
        self._load_start = time.perf_counter()
        self._play_start: float | None = None     # display clock when playback started
        self._playback = 0.0
        self._fell_at = 0.0
        self._paused_at: float | None = None      # display clock when paused; None: playing
        self._last_now = 0.0
        self._synthesizing: EditRequest | None = None
        self._synthesis_failed = False
        self._next_request = 0
        self._edit: EditSynthesized | None = None  # the kinematic edit applied last
        self._comparing = False
        self._save_thread: threading.Thread | None = None
        self._state: SystemState | None = None
        self._physics_baseline: list[Motion] = []
        self.last_pose: Motion | None = None
        """The main character's pose at the last tick (one frame)."""
        self.last_reference_pose: Motion | None = None
        """The reference character's pose at the last tick (one frame, before its offset;
        None while the reference is hidden)."""
        self.applied: EditApplied | None = None
        """The edit on the character (None: the baseline; :meth:`reset_to_baseline`)."""
        self.num_ticks = 0
        self.num_falls = 0
        """Physics mode: how often the policy character fell (it restarts a second later)."""
        self.load_seconds: float | None = None
        """Seconds from construction to the models being loaded."""
        self.closed = False

    # ------------------------------------------------------------- lifecycle
    def start(self) -> None:
        """Start loading the models in the worker; show the first pose meanwhile."""
        self._worker.start()
        self._show(0.0)
        self._post_state()

    @property
    def phase(self) -> Phase:
        return self._phase

    @property
    def models(self) -> Models | None:
        """The loaded models (for an engine that plays another file); None before."""
        return self._models

    @property
    def ready(self) -> bool:
        """The models are loaded (classification and the controls run)."""
        return self._phase not in (Phase.LOADING, Phase.FAILED)

    @property
    def fatal(self) -> bool:
        """The models could not be loaded: the session cannot go on."""
        return self._phase is Phase.FAILED

    @property
    def finished(self) -> bool:
        """A clip that does not loop has ended and holds its last pose."""
        return self._phase is Phase.FINISHED

    @property
    def fallen(self) -> bool:
        """The policy character lies on the ground (it gets up a second after its fall)."""
        return self._phase in (Phase.FELL_IN_FIRST_PLAY, Phase.FELL_LOOPING)

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    @property
    def playback_seconds(self) -> float:
        """Seconds of animation played: since playback started (kinematic; a replay starts
        again from 0; pauses do not count) or simulated in every episode (physics)."""
        return self._playback

    @property
    def play_start(self) -> float | None:
        """The display-clock time of the tick that started playback (moved on by the length
        of every pause); None before it."""
        return self._play_start

    def close(self, write_recordings: bool = True, timeout: float = 10.0) -> None:
        """Stop the workers (waiting up to ``timeout`` seconds for each: :meth:`join` waits
        again), then write the recordings (atomically) unless told not to (the window
        opened another file)."""
        if self.closed:
            return
        self.closed = True
        self.join(timeout)
        if self.mode == "physics":
            self.character.close()
        if write_recordings:
            self._reader.write_recordings()

    def join(self, timeout: float) -> None:
        """Stop every worker and wait up to ``timeout`` seconds for each."""
        self._worker.stop(timeout)
        self._reader.close(timeout)
        self.join_save(timeout)

    def join_final_prediction(self, timeout: float) -> None:
        """Wait up to ``timeout`` seconds for the whole-animation prediction's worker."""
        self._reader.join_final_prediction(timeout)

    def join_save(self, timeout: float) -> None:
        """Wait up to ``timeout`` seconds for the edit being saved (:meth:`save_edit`)."""
        if self._save_thread is not None:
            self._save_thread.join(timeout)

    # --------------------------------------------------------------- editing
    @property
    def method(self) -> str:
        """The synthesis method of the next edit (:data:`eemc.synthesis.synthesizer.METHODS`)."""
        return self._method

    @property
    def synthesis_available(self) -> bool:
        return self.ready and self._models.methods.available(self._method)

    @property
    def confirm_enabled(self) -> bool:
        if not self.synthesis_available or self.fatal:
            return False
        if self.mode == "physics":
            return self.character.frames is not None
        return self._phase in PLAYED_THROUGH

    @property
    def edit_result(self):
        """The :class:`~eemc.synthesis.synthesizer.SynthesisResult` of the edit on the
        character (kinematic mode; None without one)."""
        return None if self._edit is None or self.applied is None else self._edit.result

    def request_edit(self, pad, intensity: float = 1.0, method: str | None = None) -> int:
        """Ask for the motion performed with emotion ``pad`` at ``intensity`` with ``method``
        (default :attr:`method`); the request id.

        A newer request supersedes an older one.  Raises InputError for a bad PAD,
        intensity or method, RuntimeError before :attr:`confirm_enabled`.
        """
        from eemc.lma import validate_pad
        from eemc.synthesis.config import check_intensity, check_method

        pad = validate_pad(pad)
        intensity = check_intensity(intensity)
        method = self._method if method is None else check_method(method)
        if not self.confirm_enabled:
            raise RuntimeError("edits are possible once the animation has played through once")
        self._next_request += 1
        request = EditRequest(self._next_request, pad, intensity, method, time.perf_counter(),
                              self._reader.baseline_pad)
        if self.mode == "physics":
            self._edit_per_frame(request)
        else:
            self._synthesizing = request
            self._worker.submit(request)
        self._post_state()
        return request.request

    def _edit_per_frame(self, request: EditRequest) -> None:
        # Per-frame mode: the targets change here, between two control steps; the
        # generator and the Powell fit take milliseconds (thesis §4.3.2).
        try:
            self.character.set_target(request.pad, request.method, request.intensity,
                                      request.baseline_pad)
        except InputError as exc:
            self._synthesis_failed = True
            self.messages.put(Failure(str(exc)))
            return
        self._synthesis_failed = False
        self._comparing = False
        self._applied(request, *self.character.target_pace())

    def _applied(self, request: EditRequest, tempo: float = 1.0, stride: float = 1.0) -> None:
        self.applied = EditApplied(request.request, request.pad, request.intensity,
                                   request.method, time.perf_counter() - request.submitted,
                                   tempo, stride)
        self.messages.put(self.applied)

    def set_method(self, method: str) -> int | None:
        """Use ``method`` from now on; an edit on the character is made again with it (its
        request id, else None).  Raises InputError for an unknown method."""
        from eemc.synthesis.config import check_method

        method = check_method(method)
        if method == self._method:
            return None
        self._method = method
        request = None
        if self.ready and not self._models.methods.available(method):
            self.messages.put(Failure(self._models.methods.error(method)))
        elif self.applied is not None and self.confirm_enabled:
            request = self.request_edit(self.applied.pad, self.applied.intensity)
        self._post_state()
        return request

    @property
    def comparing(self) -> bool:
        """The baseline is shown while an edit is held (:meth:`compare`)."""
        return self._comparing

    def compare(self, show_baseline: bool) -> None:
        """Show the baseline on the main character instead of the edit, or the edit again
        (cross-faded; nothing happens without an edit)."""
        if self.applied is None or bool(show_baseline) == self._comparing:
            return
        self._comparing = bool(show_baseline)
        if self.mode == "physics":
            self.character.set_intensity(0.0 if show_baseline else self.applied.intensity)
        else:
            self._apply_kinematic(self.character.baseline if show_baseline else self._edit.motion,
                                  self._last_now)
        self._post_state()

    def reset_to_baseline(self) -> None:
        """Drop the edit (and any being synthesized): the baseline is shown again."""
        self._next_request += 1           # a synthesis in flight is dropped when it arrives
        self._synthesizing = None
        self._synthesis_failed = False
        if self.applied is not None and not self._comparing:
            if self.mode == "physics":
                self.character.set_intensity(0.0)
            else:
                self._apply_kinematic(self.character.baseline, self._last_now)
        self.applied = None
        self._edit = None
        self._comparing = False
        self._post_state()

    def save_edit(self, path) -> None:
        """Write the edit on the character and its record to ``path`` (in a thread; then
        :class:`~eemc.app.messages.EditSaved` or a Failure).  Raises InputError when there is
        nothing to save or ``path`` cannot be written."""
        from eemc.app.saving import save_in_background, saving_refused

        refused = saving_refused(self.mode, self.edit_result is not None)
        if refused:
            raise InputError(refused)
        self._save_thread = save_in_background(self.edit_result, self.source.path, path,
                                               self._models.regressor, self.messages)

    # ---------------------------------------------------------------- display
    @property
    def reference_shown(self) -> bool:
        return self.character.reference_shown

    def show_reference(self, visible: bool) -> None:
        """Show or hide the orange reference character (the unedited baseline)."""
        self.character.show_reference(bool(visible))
        self._post_state()

    def set_paused(self, paused: bool, now: float) -> None:
        """Stop the animation at display-clock time ``now``, or go on from where it stopped
        (the workers keep working; an edit that arrives meanwhile fades in after)."""
        if bool(paused) == self.paused:
            return
        if paused:
            self._paused_at = now
        else:
            held = now - self._paused_at
            if self._play_start is not None:
                self._play_start += held
            self._fell_at += held
            self._paused_at = None
        self._post_state()

    # ------------------------------------------------------------------ tick
    def tick(self, now: float) -> TickInfo:
        """One display frame at display-clock time ``now`` seconds (any monotonic clock)."""
        self._last_now = now
        self._drain_inbox(now)
        self.num_ticks += 1
        if self.paused and self.last_pose is not None:
            return self._info(self.last_pose, self.last_reference_pose)
        waiting = not self.ready or (not self.play_while_loading and not self.synthesizer_warm)
        if waiting and (self.mode == "physics" or self.fatal or not self.play_while_loading):
            return self._info(*self._show(0.0))
        if self._play_start is None:
            self._play_start = now
        if self.mode == "physics":
            return self._tick_physics(now)
        self._playback = now - self._play_start
        pose, reference = self._show(self._playback)
        if not self.ready:
            self._reader.hold(pose, self._playback)  # a motion file plays at once
        else:
            if not self.finished:
                self._reader.feed(pose, self._playback)
            self._check_pass_end()
        return self._info(pose, reference)

    def _tick_physics(self, now: float) -> TickInfo:
        character = self.character
        if not self.fallen and not character.step():
            self._phase = FALL[self._phase]
            self._fell_at = now
        pose, reference = self._show(character.elapsed)
        if not self.fallen:
            self._playback += character.step_seconds  # simulated seconds, all episodes
            self._reader.feed(pose, character.elapsed)
            if self._phase not in PLAYED_THROUGH:
                self._physics_baseline.append(pose)
        elif now - self._fell_at > FALL_SECONDS:
            # A fallen character gets up again: a new episode from the same start.
            character.restart()
            if self._phase not in PLAYED_THROUGH:
                self._physics_baseline = []  # the baseline is one uninterrupted cycle
            self.num_falls += 1
            self._phase = GET_UP[self._phase]
            self._reader.restart()
        self._check_pass_end()
        self._post_state()
        return self._info(pose, reference)

    def _info(self, pose: Motion, reference: Motion | None) -> TickInfo:
        return TickInfo(self._playback, self.character.roots(pose, reference),
                        np.array(pose.root_rotations[0]))

    def _show(self, seconds: float) -> tuple[Motion, Motion | None]:
        if self.mode == "physics":
            pose, reference = self.character.show()
        else:
            pose, reference = self.character.show(seconds)
        self.last_pose, self.last_reference_pose = pose, reference
        return pose, reference

    def _check_pass_end(self) -> None:
        """The end of a play-through: the final prediction (Algorithm 4.2), Confirm enabled."""
        character = self.character
        if self.mode == "physics":
            if character.elapsed >= character.duration and self._phase in PASS_END:
                self._phase = PASS_END[self._phase]
                self._reader.final_prediction()
                if self._physics_baseline:
                    times = [i * character.step_seconds
                             for i in range(len(self._physics_baseline))]
                    self._worker.build_frame_synthesizer(
                        stack_poses(self._physics_baseline, times))
                    self._physics_baseline = []
                self._post_state()
            return
        if character.loop:
            if self._playback >= character.duration and self._phase is Phase.FIRST_PLAY:
                self._phase = Phase.LOOPING
                self._reader.final_prediction()
                self._post_state()
            return
        if character.finished and not self.finished:
            # The end of the first play-through or of a replay (the only phases a clip
            # that does not loop plays in): either is read as a whole.
            self._phase = Phase.FINISHED
            self._reader.final_prediction()
            self._post_state()

    # --------------------------------------------------------------- inbox
    def _drain_inbox(self, now: float) -> None:
        for message in drain(self._inbox):
            self._handle(message, now)

    def _handle(self, message, now: float) -> None:
        """One message of the synthesis worker (:mod:`eemc.app.messages`)."""
        if isinstance(message, ModelsLoaded):
            self._on_ready(message.models)
        elif isinstance(message, SynthesizerWarm):
            self.synthesizer_warm = True
        elif isinstance(message, LoadFailed):
            self._phase = Phase.FAILED
            self.messages.put(Failure(message.message, fatal=True))
            self._post_state()
        elif isinstance(message, EditSynthesized):
            if message.request.request != self._next_request:
                return  # overtaken by a newer request, or dropped by a reset
            self._apply_kinematic(message.motion, now)
            self._edit = message
            self._comparing = False
            self._synthesizing = None
            self._synthesis_failed = False
            pace = message.result.applied_pace
            self._applied(message.request, pace.tempo, pace.stride)
            self._post_state()
        elif isinstance(message, FrameSynthesizerBuilt):
            self.character.use_frame_synthesizer(message.synthesizer)
            self._post_state()
        elif isinstance(message, SynthesisFailed):
            if message.request == self._next_request:
                self._synthesizing = None
                self._synthesis_failed = True
            self.messages.put(Failure(message.message))
            self._post_state()

    def _apply_kinematic(self, edited: Motion, now: float) -> None:
        character = self.character
        if not character.loop and self.finished:
            # A clip that has ended replays from its start with the edit.
            character.replay(edited)
            self._play_start = now if self._paused_at is None else self._paused_at
            self._playback = 0.0
            self._phase = Phase.REPLAYING
            self._reader.restart(forget_readings=True)
            return
        character.apply(edited, self._playback)

    def _on_ready(self, models: Models) -> None:
        self._models = models
        self._phase = Phase.FIRST_PLAY
        self._reader.start(models.regressor)
        if self._given_models is None:
            errors = models.errors
        else:    # said when they were loaded; only the method's own, if it cannot be used
            errors = tuple(filter(None, [models.methods.error(self._method)]))
        for error in errors:
            self.messages.put(Failure(error))
        self.load_seconds = time.perf_counter() - self._load_start
        self.messages.put(ModelsReady(self.load_seconds))
        self._post_state()

    # --------------------------------------------------------------- state
    def state(self) -> SystemState:
        """The state line now (thesis §4.4.2)."""
        showing = (Showing.BASELINE if self.applied is None
                   else Showing.COMPARING if self._comparing else Showing.EDIT)
        return SystemState(self._animation_state(), self._prediction_state(),
                           self._synthesis_state(), self.confirm_enabled, self.mode,
                           self._method, showing, self.reference_shown)

    def _animation_state(self) -> Animation:
        if self.paused:
            return Animation.PAUSED
        if self._phase is Phase.LOADING and self.mode == "kinematic" and self.play_while_loading:
            return Animation.FIRST_PLAY      # a motion file plays while the models load
        return ANIMATION[self._phase]

    def _prediction_state(self) -> Prediction:
        if not self.ready:
            return Prediction.WAITING
        if not self._reader.classifying:
            return Prediction.UNAVAILABLE
        if self.finished or self.fallen or self.paused:
            return Prediction.STOPPED
        return Prediction.PREDICTING

    def _synthesis_state(self) -> Synthesis:
        if self.fatal:
            return Synthesis.FAILED
        if not self.ready:
            return Synthesis.LOADING
        if not self.synthesis_available:
            return Synthesis.UNAVAILABLE
        if self._synthesizing is not None:
            return Synthesis.SYNTHESIZING
        if not self.confirm_enabled:
            return Synthesis.WAITING_FOR_FIRST_LOOP
        if self._synthesis_failed:
            return Synthesis.FAILED
        return Synthesis.STANDBY

    def _post_state(self) -> None:
        state = self.state()
        if state != self._state:
            self._state = state
            self.messages.put(state)

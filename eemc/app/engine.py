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
  push the frame to the streaming :class:`eemc.lma.LMAExtractor`, hand every
  feature set to the :class:`eemc.classifier.EmotionClassifier` (whose own
  worker predicts each batch of 10), pick up finished syntheses and cross-fade
  them in.
- **synthesis worker** (:class:`eemc.app.worker.SynthesisWorker`) -- loads the
  models, then serves edit requests one at a time (newer supersedes older).
- **final-prediction worker** -- waits for the classifier's last batches at the
  end of the first play-through and posts Algorithm 4.2's prediction.

The engine reports to whoever shows it by posting immutable messages
(:mod:`eemc.app.messages`: ``ModelsReady``, ``SystemState``, ``PadReading``,
``EditApplied``, ``Failure``) on :attr:`LiveEngine.messages`, a ``queue.Queue``;
the Tk window drains it with ``root.after``.  Where the session is, is one
:class:`Phase`.

Policy characters (physics mode; DeepMimic and Spacetime Bounds policies,
:func:`eemc.sim.policy_run.make_character`) are edited per frame (thesis
§4.3.2): once the simulated baseline has been recorded for one reference cycle
(§5.5) a :class:`~eemc.synthesis.synthesizer.FrameSynthesizer` edits the
policy's PD targets before every control step through
:class:`eemc.sim.policy_emotion.FrameEditor` (shared with ``python -m eemc play
RUN.json --emotion NAME``), cross-fading between targets.

Units: seconds, metres, radians, Hz; conventions of :mod:`eemc.rotations`.
"""
from __future__ import annotations

import queue
import threading
import time
from enum import Enum
from typing import Callable

import numpy as np

from eemc.app.characters import KinematicCharacter, PolicyCharacter
from eemc.app.config import LiveConfig
from eemc.app.messages import (Animation, EditApplied, EditRequest, EditSynthesized, Failure,
                               FrameSynthesizerBuilt, LoadFailed, ModelsLoaded, ModelsReady,
                               PadReading, Prediction, Synthesis, SynthesisFailed, SystemState,
                               TickInfo)
from eemc.app.sources import KinematicSource, PolicySource
from eemc.app.messages import Models
from eemc.app.worker import SynthesisWorker
from eemc.errors import InputError
from eemc.motion import Motion
from eemc.sim.playback import stack_poses

MAX_EARLY_FRAMES = 3600
"""At most this many frames (two minutes at 30 Hz) are kept for the classifier while the
models load; a longer load classifies from where the buffer ends."""

FALL_SECONDS = 1.0
"""A fallen policy character gets up (a new episode from the same start) after this long."""


class Phase(Enum):
    """Where a session is: the one state the engine keeps about its animation."""

    LOADING = "loading"
    """The models load (a motion file may already play meanwhile)."""
    FAILED = "failed"
    """The models could not be loaded: the character stands in its first pose."""
    FIRST_PLAY = "first play"
    """The first play-through: the baseline the classifier reads as a whole (§5.5)."""
    LOOPING = "looping"
    """Played through once (a loop, or a policy's reference cycle): edits are possible."""
    FINISHED = "finished"
    """A clip that does not loop holds its last pose."""
    REPLAYING = "replaying"
    """That clip plays again from its start, with an edit."""
    FELL_IN_FIRST_PLAY = "fell in first play"
    """The policy character fell before its first cycle ended (it gets up again)."""
    FELL_LOOPING = "fell looping"
    """The policy character fell after its first cycle (it gets up again)."""


_PLAYED_THROUGH = {Phase.LOOPING, Phase.FINISHED, Phase.REPLAYING, Phase.FELL_LOOPING}
_PASS_END = {Phase.FIRST_PLAY: Phase.LOOPING, Phase.FELL_IN_FIRST_PLAY: Phase.FELL_LOOPING}
_FALL = {Phase.FIRST_PLAY: Phase.FELL_IN_FIRST_PLAY, Phase.LOOPING: Phase.FELL_LOOPING}
_GET_UP = {fallen: standing for standing, fallen in _FALL.items()}
_ANIMATION = {Phase.LOADING: Animation.LOADING, Phase.FAILED: Animation.LOADING,
              Phase.FIRST_PLAY: Animation.FIRST_PLAY, Phase.LOOPING: Animation.LOOPING,
              Phase.FINISHED: Animation.FINISHED, Phase.REPLAYING: Animation.REPLAYING,
              Phase.FELL_IN_FIRST_PLAY: Animation.FELL, Phase.FELL_LOOPING: Animation.FELL}


class LiveEngine:
    """The live system on one PyBullet client; call :meth:`tick` from one thread only.

    Args:
        client: a PyBullet client (GUI or DIRECT) from :func:`eemc.sim.scene.connect`.
        source: from :func:`eemc.app.sources.load_source`.
        config: the session's settings.
        generator_factory: tests and benchmarks may replace the shipped PAD -> LMA
            generator (a callable returning an object with ``generate(pad)``).
        play_while_loading: a motion file plays while the models load (its frames are
            classified once the classifier is ready); False waits, as Fig. 4.8 does (the
            headless runner, whose readings must not depend on how long the load took).
    """

    def __init__(self, client: int, source: KinematicSource | PolicySource,
                 config: LiveConfig = LiveConfig(), generator_factory: Callable | None = None,
                 play_while_loading: bool = True):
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
        self._worker = SynthesisWorker(config, baseline, self._inbox, generator_factory)
        self._phase = Phase.LOADING
        self._models: Models | None = None
        self._classifier = None
        self._extractor = None
        self._early: list[tuple[Motion, float]] = []
        """Kinematic frames shown while the models load, fed to the classifier once it is
        ready (the animation does not wait for the models)."""
        self._final_thread: threading.Thread | None = None
        self._load_start = time.perf_counter()
        self._play_start: float | None = None     # display clock when playback started
        self._playback = 0.0
        self._fell_at = 0.0
        self._previous_frame = None               # (positions, orientations, time) not yet pushed
        self._baseline_pad: tuple[float, float, float] | None = None   # first pass's reading
        self._synthesizing: EditRequest | None = None
        self._synthesis_failed = False
        self._next_request = 0
        self._state: SystemState | None = None
        self._recorded_poses: list[Motion] = []
        self._recorded_times: list[float] = []
        self._recorded_records: list = []
        self._physics_baseline: list[Motion] = []
        self.last_pose: Motion | None = None
        """The main character's pose at the last tick (one frame)."""
        self.last_reference_pose: Motion | None = None
        """The reference character's pose at the last tick (one frame, before its offset)."""
        self.applied: EditApplied | None = None
        """The last edit that reached the character."""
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
    def playback_seconds(self) -> float:
        """Seconds of animation played: since playback started (kinematic; a replay starts
        again from 0) or simulated in every episode (physics)."""
        return self._playback

    @property
    def play_start(self) -> float | None:
        """The display-clock time of the tick that started playback; None before it."""
        return self._play_start

    def close(self) -> None:
        """Stop and join every worker, then write the recordings (atomically)."""
        if self.closed:
            return
        self.closed = True
        self._worker.stop()
        if self._classifier is not None:
            self._classifier.close()
        self.join_final_prediction(10.0)
        if self.mode == "physics":
            self.character.close()
        self._write_recordings()

    def join_final_prediction(self, timeout: float) -> None:
        """Wait up to ``timeout`` seconds for the whole-animation prediction's worker."""
        if self._final_thread is not None:
            self._final_thread.join(timeout)

    def _write_recordings(self) -> None:
        from eemc.lma import save_records
        from eemc.motion import save_motion

        if self.config.record_lma:
            save_records(self._recorded_records, self.config.record_lma)
        if self.config.record_mocap and len(self._recorded_poses) >= 2:
            save_motion(stack_poses(self._recorded_poses, self._recorded_times),
                        self.config.record_mocap)

    # --------------------------------------------------------------- editing
    @property
    def synthesis_available(self) -> bool:
        return self.ready and self._models.generator is not None

    @property
    def confirm_enabled(self) -> bool:
        if not self.synthesis_available or self.fatal:
            return False
        if self.mode == "physics":
            return self.character.frames is not None
        return self._phase in _PLAYED_THROUGH

    def request_edit(self, pad, intensity: float = 1.0) -> int:
        """Ask for the motion performed with emotion ``pad`` at ``intensity``; the request id.

        A newer request supersedes an older one.  Raises InputError for a bad PAD or
        intensity, RuntimeError before :attr:`confirm_enabled`.
        """
        from eemc.lma import validate_pad
        from eemc.synthesis.synthesizer import check_intensity

        pad = validate_pad(pad)
        intensity = check_intensity(intensity)
        if not self.confirm_enabled:
            raise RuntimeError("edits are possible once the animation has played through once")
        self._next_request += 1
        request = EditRequest(self._next_request, pad, intensity, self.config.method,
                              time.perf_counter(),
                              self._baseline_pad if self.config.method == "style" else None)
        if self.mode == "physics":
            # Per-frame mode: the targets change here, between two control steps; the
            # generator and the Powell fit take milliseconds (thesis §4.3.2).
            self.character.set_target(pad, request.method, intensity, request.baseline_pad)
            self._applied(request)
        else:
            self._synthesizing = request
            self._worker.submit(request)
        self._post_state()
        return request.request

    def _applied(self, request: EditRequest) -> None:
        self.applied = EditApplied(request.request, request.pad, request.intensity,
                                   request.method, time.perf_counter() - request.submitted)
        self.messages.put(self.applied)

    # ------------------------------------------------------------------ tick
    def tick(self, now: float) -> TickInfo:
        """One display frame at display-clock time ``now`` seconds (any monotonic clock)."""
        self._drain_inbox(now)
        self.num_ticks += 1
        if not self.ready and (self.mode == "physics" or self.fatal
                               or not self.play_while_loading):
            return self._info(*self._show(0.0))
        if self._play_start is None:
            self._play_start = now
        if self.mode == "physics":
            return self._tick_physics(now)
        self._playback = now - self._play_start
        pose, reference = self._show(self._playback)
        if not self.ready:
            # A motion file plays at once; its frames wait here for the classifier.
            if len(self._early) < MAX_EARLY_FRAMES:
                self._early.append((pose, self._playback))
        else:
            if not self.finished:
                self._feed(pose, self._playback)
            self._check_pass_end()
        return self._info(pose, reference)

    def _tick_physics(self, now: float) -> TickInfo:
        character = self.character
        if not self.fallen and not character.step():
            self._phase = _FALL[self._phase]
            self._fell_at = now
        pose, reference = self._show(character.elapsed)
        if not self.fallen:
            self._playback += character.step_seconds  # simulated seconds, all episodes
            self._feed(pose, character.elapsed)
            if self._phase not in _PLAYED_THROUGH:
                self._physics_baseline.append(pose)
        elif now - self._fell_at > FALL_SECONDS:
            # A fallen character gets up again: a new episode from the same start.
            character.restart()
            if self._phase not in _PLAYED_THROUGH:
                self._physics_baseline = []  # the baseline is one uninterrupted cycle
            self.num_falls += 1
            self._phase = _GET_UP[self._phase]
            self._previous_frame = None
            if self._extractor is not None:
                self._extractor.reset()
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

    # ------------------------------------------------------ classification
    def _feed(self, pose: Motion, seconds: float) -> None:
        """Algorithm 4.1: store the frame; at each window end a feature set goes to the classifier.

        A frame's duration is the time until the next one, so each frame is pushed
        one tick late, when its successor's time is known.
        """
        if self.config.record_mocap and (not self._recorded_times
                                         or seconds > self._recorded_times[-1]):
            self._recorded_poses.append(pose)
            self._recorded_times.append(seconds)
        positions, orientations = pose.link_frames
        previous, self._previous_frame = self._previous_frame, (positions[0], orientations[0],
                                                                seconds)
        if previous is None or seconds <= previous[2]:
            return
        record = self._extractor.push(previous[0], previous[1], seconds - previous[2])
        if record is None:
            return
        if self.config.record_lma:
            self._recorded_records.append(record)
        self._extractor.records.clear()  # kept above when recording; memory stays flat
        if self._classifier is not None:
            self._classifier.add(record.lma_features)

    def _on_batch(self, batch) -> None:
        """Classifier worker thread: post the latest batch's PAD."""
        self.messages.put(PadReading.from_pad(batch.pad, batch.num_feature_sets, final=False))

    def _check_pass_end(self) -> None:
        """The end of a play-through: the final prediction (Algorithm 4.2), Confirm enabled."""
        character = self.character
        if self.mode == "physics":
            if character.elapsed >= character.duration and self._phase in _PASS_END:
                self._phase = _PASS_END[self._phase]
                self._final_prediction()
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
                self._final_prediction()
                self._post_state()
            return
        if character.finished and not self.finished:
            # The end of the first play-through or of a replay (the only phases a clip
            # that does not loop plays in): either is read as a whole.
            self._phase = Phase.FINISHED
            self._final_prediction()
            self._post_state()

    def _final_prediction(self) -> None:
        classifier = self._classifier
        if classifier is None:
            return

        def finish() -> None:
            try:
                final = classifier.finish(timeout=60.0)
            except InputError as exc:
                self.messages.put(Failure(f"no whole-animation prediction: {exc}"))
                return
            except (TimeoutError, RuntimeError) as exc:
                self.messages.put(Failure(f"no whole-animation prediction ({exc})"))
                return
            if self._baseline_pad is None:     # the unedited first play-through
                self._baseline_pad = tuple(float(v) for v in np.clip(final.pad, -1.0, 1.0))
            self.messages.put(PadReading.from_pad(final.pad, final.num_feature_sets, final=True))

        if self._final_thread is not None and self._final_thread.is_alive():
            return
        self._final_thread = threading.Thread(target=finish, name="eemc-live-final", daemon=True)
        self._final_thread.start()

    # --------------------------------------------------------------- inbox
    def _drain_inbox(self, now: float) -> None:
        while True:
            try:
                message = self._inbox.get_nowait()
            except queue.Empty:
                return
            self._handle(message, now)

    def _handle(self, message, now: float) -> None:
        """One message of the synthesis worker (:mod:`eemc.app.messages`)."""
        if isinstance(message, ModelsLoaded):
            self._on_ready(message.models)
        elif isinstance(message, LoadFailed):
            self._phase = Phase.FAILED
            self.messages.put(Failure(message.message, fatal=True))
            self._post_state()
        elif isinstance(message, EditSynthesized):
            if message.request.request != self._next_request:
                return  # overtaken by a newer request
            self._apply_kinematic(message.motion, now)
            self._synthesizing = None
            self._synthesis_failed = False
            self._applied(message.request)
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
            self._play_start = now
            self._playback = 0.0
            self._phase = Phase.REPLAYING
            self._previous_frame = None
            self._extractor.reset()
            if self._classifier is not None:
                self._classifier.reset()
            return
        character.apply(edited, self._playback)

    def _on_ready(self, models: Models) -> None:
        from eemc.classifier import EmotionClassifier, lma_config_of
        from eemc.lma import LMAConfig, LMAExtractor

        self._models = models
        self._phase = Phase.FIRST_PLAY
        lma_config = LMAConfig() if models.regressor is None else lma_config_of(models.regressor)
        self._extractor = LMAExtractor(lma_config)
        if models.regressor is not None:
            self._classifier = EmotionClassifier(models.regressor, on_batch=self._on_batch)
        early, self._early = self._early, []
        for pose, seconds in early:          # what played while the models loaded
            self._feed(pose, seconds)
        for error in models.errors:
            self.messages.put(Failure(error))
        self.load_seconds = time.perf_counter() - self._load_start
        self.messages.put(ModelsReady(self.load_seconds))
        self._post_state()

    # --------------------------------------------------------------- state
    def state(self) -> SystemState:
        """The state line now (thesis §4.4.2)."""
        return SystemState(self._animation_state(), self._prediction_state(),
                           self._synthesis_state(), self.confirm_enabled, self.mode)

    def _animation_state(self) -> Animation:
        if self._phase is Phase.LOADING and self.mode == "kinematic" and self.play_while_loading:
            return Animation.FIRST_PLAY      # a motion file plays while the models load
        return _ANIMATION[self._phase]

    def _prediction_state(self) -> Prediction:
        if not self.ready:
            return Prediction.WAITING
        if self._classifier is None:
            return Prediction.UNAVAILABLE
        if self.finished or self.fallen:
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

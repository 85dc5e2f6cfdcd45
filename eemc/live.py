"""The live EEMC system: play a character, read its emotion, edit it on request
(thesis §4.4, Algorithm 4.1, §5.5, §5.7.2).

This is the application's engine, without any window: :mod:`gui.app` drives it
from the Tk main loop with a PyBullet GUI client, ``main.py --headless`` and
the benchmarks drive it with a DIRECT client.  Every call below is made from
one thread (the *display thread*); the work that must not stall the display
runs in workers that never touch the scene:

- **display thread** -- :meth:`LiveEngine.tick`, 30 times a second: advance the
  character (the kinematic controller or the policy character), pose the
  green main and the optional orange reference character, push the frame to
  the streaming :class:`eemc.lma.LMAExtractor`, hand every feature set to the
  :class:`eemc.classifier.EmotionClassifier` (whose own worker predicts each
  batch of 10), pick up finished syntheses and cross-fade them in.
- **synthesis worker** (``eemc-live-synthesis``) -- loads the models (thesis
  Fig. 4.8 waits for them before anything plays; here a motion file plays at once and
  the frames shown meanwhile are classified when the classifier is ready; a policy
  character still waits), then serves edit requests one
  at a time with :class:`eemc.synthesis.synthesizer.Synthesizer` (kinematic
  batch mode).  Requests do not queue: a new one replaces a waiting one, and
  the result of one that was overtaken while it ran is dropped.
- **final-prediction worker** -- waits for the classifier's last batches at the
  end of the first play-through and posts Algorithm 4.2's prediction.

The engine reports to whoever shows it by posting immutable messages
(:class:`ModelsReady`, :class:`SystemState`, :class:`PadReading`,
:class:`EditApplied`, :class:`Failure`) on :attr:`LiveEngine.messages`, a
``queue.Queue``; the Tk window drains it with ``root.after``.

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

import json
import math
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.emotions import closest_emotion
from eemc.errors import InputError
from eemc.motion import Motion

RATE_HZ = 30.0
"""Display frames per second (DeepMimic's control rate; the policy character steps at it)."""

REFERENCE_SPACING = 1.0
"""Metres between the main and the reference character, sideways."""

CROSSFADE_SECONDS = 0.5
"""Time an applied kinematic edit takes to blend in (smoothstep weights)."""

PRESET_BUTTONS: dict[str, str] = {
    "Exhausted/Tired": "Tired", "Confident": "Confident", "Angry": "Angry",
    "Afraid": "Afraid", "Happy": "Happy", "Sad": "Sad",
}
"""The six template buttons of the control window (thesis §4.4.2) -> the emotion whose PAD
(:data:`eemc.emotions.PRESETS`) they put on the sliders."""

ANIMATION_STATES = ("loading", "first play", "looping", "finished", "replaying", "fell")
PREDICTION_STATES = ("waiting", "predicting", "stopped", "unavailable")
SYNTHESIS_STATES = ("loading", "waiting for first loop", "standby", "synthesizing", "failed",
                    "unavailable")


# ====================================================================== inputs
@dataclass(frozen=True, eq=False)
class KinematicSource:
    """A motion for the kinematic controller (a DeepMimic file, or a converted BVH)."""

    path: Path
    motion: Motion


@dataclass(frozen=True, eq=False)
class PolicySource:
    """A policy run file (thesis Listing 5.4) with its policy and reference motion loaded."""

    path: Path
    run: object
    """The :class:`eemc.sim.policy_run.RunFile`."""
    policy: object
    """From :func:`eemc.sim.policy_run.load_policy`: a DeepMimic policy
    (:class:`eemc.sim.deepmimic_policy.DeepMimicPolicy`) or a Spacetime Bounds one
    (:class:`spacetime.character.SpacetimePolicy`)."""
    reference: Motion


def is_policy_run_file(path: Path) -> bool:
    """Whether a ``.json`` file is a policy run file (Listing 5.4) rather than a motion."""
    if path.suffix.lower() != ".json" or not path.is_file():
        return False
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False  # the motion loader reports the problem
    return isinstance(data, dict) and "Frames" not in data and (
        "policy_format" in data or "ckpt" in data or "env_name" in data)


def load_source(path: str | os.PathLike) -> KinematicSource | PolicySource:
    """The baseline of a session: a DeepMimic motion, a BVH (converted) or a policy run file.

    Raises:
        InputError: a missing or malformed file, a run file whose policy or reference
            motion is missing, a policy format the application cannot play.
    """
    from eemc.loading import load_any_motion

    path = Path(path)
    if not is_policy_run_file(path):
        motion = load_any_motion(path)
        if motion.num_frames < 2 or motion.duration <= 0:
            raise InputError("the motion needs at least two frames to play", path)
        from eemc.lma import check_long_enough

        check_long_enough(motion, path=path)        # the synthesizer's baseline needs one window
        return KinematicSource(path, motion)
    from eemc.sim import policy_run

    run = policy_run.load_run_file(path)
    if run.policy_format == "deepmimic_tf_checkpoint":
        _convert_checkpoint_in_subprocess(run)
    policy, reference = policy_run.load_policy(run)
    return PolicySource(path, run, policy, reference)


def _convert_checkpoint_in_subprocess(run) -> None:
    """Fill the npz cache of a TensorFlow checkpoint in a child process.

    TensorFlow and PyBullet's GUI crash when loaded in one process, so the
    application never imports TensorFlow: a checkpoint not yet in the cache is
    read once by a child Python, and this process loads the npz it writes.
    """
    from eemc.sim import policy_run

    code = ("import sys; from eemc.sim import policy_run as p, deepmimic_policy as d; "
            "d.load_checkpoint_cached(sys.argv[1], p.cache_root() / 'policies')")
    from eemc.sim import deepmimic_policy as dmp

    entry, _ = dmp.checkpoint_cache_folder(run.policy_path, policy_run.cache_root() / "policies")
    if (entry / dmp.MANIFEST_NAME).is_file():
        return  # load_checkpoint_cached reads it without TensorFlow
    result = subprocess.run([sys.executable, "-c", code, str(run.policy_path)],
                            cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True)
    if result.returncode != 0:
        last = (result.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise InputError(f"cannot read the policy checkpoint ({last})", run.policy_path)


@dataclass(frozen=True)
class LiveConfig:
    """Settings of a live session (thesis Table 6.1 plus timing)."""

    method: str = "ae"
    """Synthesis method (``--ms``): "ae" or "direct" (the rules driven by that PAD -> LMA
    generator) or "style" (the learned style layers)."""
    show_reference: bool = False
    """Also show the orange reference character (the unedited baseline)."""
    record_lma: str | None = None
    """Listing 5.1 feature records of the session are written here on close."""
    record_mocap: str | None = None
    """The main character's displayed motion is written here (DeepMimic JSON) on close."""
    rate_hz: float = RATE_HZ
    """Display frames per second."""
    crossfade_seconds: float = CROSSFADE_SECONDS
    """Blend time of an applied kinematic edit."""
    classifier_folder: str | None = None
    """The LMA -> PAD model folder (default: the shipped one)."""
    generator_folder: str | None = None
    """The generators folder (default: the shipped ``models/generators``)."""

    def __post_init__(self) -> None:
        from eemc.synthesis.synthesizer import check_method

        check_method(self.method)
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be positive, not {self.rate_hz}")
        if not (math.isfinite(self.crossfade_seconds) and self.crossfade_seconds >= 0):
            raise ValueError(f"crossfade_seconds must be >= 0, not {self.crossfade_seconds}")


MAX_EARLY_FRAMES = 3600
"""At most this many frames (two minutes at 30 Hz) are kept for the classifier while the
models load; a longer load classifies from where the buffer ends."""


# ==================================================================== messages
@dataclass(frozen=True)
class ModelsReady:
    """The classifier and the generator are loaded: classification and the controls start
    (a policy character's animation too; a motion file is already playing)."""

    seconds: float
    """Wall-clock seconds the loading took."""


@dataclass(frozen=True)
class SystemState:
    """The system state line (thesis §4.4.2)."""

    animation: str
    """One of :data:`ANIMATION_STATES`."""
    prediction: str
    """One of :data:`PREDICTION_STATES`."""
    synthesis: str
    """One of :data:`SYNTHESIS_STATES`."""
    confirm_enabled: bool
    """Whether an edit may be requested (after one full play-through, thesis §5.5)."""
    mode: str
    """"kinematic" or "physics"."""

    def line(self) -> str:
        return (f"Animation: {self.animation}  |  Emotion prediction: {self.prediction}  |  "
                f"Motion synthesis: {self.synthesis}")


@dataclass(frozen=True)
class PadReading:
    """A prediction: the latest batch of 10 feature sets, or the whole animation's (Alg. 4.2)."""

    pad: tuple[float, float, float]
    emotion: str
    """The closest preset emotion (thesis §5.7.2)."""
    sse: float
    colour: str
    """"green", "yellow" or "red" (:func:`eemc.emotions.closest_emotion`)."""
    num_feature_sets: int
    final: bool
    """True for the whole-animation prediction at the end of the first play-through."""

    @classmethod
    def of(cls, pad, num_feature_sets: int, final: bool) -> "PadReading":
        values = tuple(float(v) for v in pad)
        closest = closest_emotion(values)
        return cls(values, closest.name, closest.distance, closest.colour, int(num_feature_sets),
                   final)


@dataclass(frozen=True)
class EditApplied:
    """An edit reached the character (kinematic: its cross-fade started)."""

    request: int
    pad: tuple[float, float, float]
    intensity: float
    method: str
    synthesis_seconds: float
    """From the request to the edit being applied, wall-clock seconds."""


@dataclass(frozen=True)
class Failure:
    """Something went wrong in a worker; ``fatal`` when the session cannot go on."""

    message: str
    fatal: bool = False


@dataclass(frozen=True)
class _EditRequest:
    request: int
    pad: tuple[float, float, float]
    intensity: float
    method: str
    submitted: float
    """time.perf_counter() at the request."""
    baseline_pad: tuple[float, float, float] | None = None
    """Style method: what the classifier read the unedited first play-through as (its
    layer is taken away before the target's is added); None: taken as neutral."""


@dataclass(frozen=True)
class TickInfo:
    """What one display tick showed."""

    playback_seconds: float
    roots: np.ndarray
    """(K, 3) world root positions, metres, of the K shown characters, main first."""
    root_rotation: np.ndarray
    """(4,) the main character's root orientation."""


# ================================================================= workers
class _Models:
    """What the loader produces; a model that failed to load is None and its error kept."""

    def __init__(self, regressor, generator, errors: tuple[str, ...], style_model=None):
        self.regressor = regressor
        self.generator = generator
        """The PAD -> LMA generator (rules methods) or, for the style method, its model."""
        self.errors = errors
        self.style_model = style_model

    def generate(self, pad, method: str) -> np.ndarray:
        return self.generator.generate(pad)


class SynthesisWorker:
    """Loads the models, then runs kinematic batch syntheses one at a time.

    ``submit`` never blocks and never queues more than one request: a request
    waiting to start is replaced by a newer one, and a running one's result is
    dropped if a newer request exists when it finishes (newer supersedes older).
    Results go to ``inbox`` as ``("ready", models)``, ``("edit", request, result)``,
    ``("frame_synthesizer", synthesizer)`` or ``("error", request, message)``.
    """

    def __init__(self, config: LiveConfig, baseline: Motion | None, inbox: queue.Queue,
                 generator_factory: Callable | None = None):
        self.config = config
        self.baseline = baseline
        self.inbox = inbox
        self._generator_factory = generator_factory
        self._condition = threading.Condition()
        self._pending: _EditRequest | tuple | None = None
        self._latest_request = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="eemc-live-synthesis", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def submit(self, request: _EditRequest) -> None:
        with self._condition:
            self._latest_request = request.request
            self._pending = request
            self._condition.notify()

    def build_frame_synthesizer(self, baseline: Motion) -> None:
        """Ask for a per-frame synthesizer of a recorded baseline (physics mode)."""
        with self._condition:
            self._pending = ("frame_synthesizer", baseline)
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

    def _load(self) -> _Models:
        from eemc.classifier import DEFAULT_MODEL_DIR, load_pad_regressor
        from eemc.generators import DEFAULT_MODEL_DIR as GENERATORS, load_generator

        regressor = generator = None
        errors = []
        try:
            regressor = load_pad_regressor(self.config.classifier_folder or DEFAULT_MODEL_DIR)
        except InputError as exc:
            errors.append(f"emotion classification unavailable: {exc}")
        style_model = None
        try:
            if self.config.method == "style":
                from eemc.synthesis.style import load_style_model

                generator = style_model = load_style_model()
            elif self._generator_factory is not None:
                generator = self._generator_factory()
            else:
                generator = load_generator(self.config.method,
                                           self.config.generator_folder or GENERATORS)
        except InputError as exc:
            errors.append(f"motion synthesis unavailable: {exc}")
        return _Models(regressor, generator, tuple(errors), style_model)

    def _run(self) -> None:
        from eemc.synthesis.synthesizer import FrameSynthesizer, Synthesizer

        try:
            models = self._load()
            synthesizer = None
            if models.generator is not None:
                synthesizer = Synthesizer(generator=models.generate,
                                          style_model=models.style_model)
                synthesizer.warm_up(self.config.method)
                if self.baseline is not None:
                    synthesizer.baseline(self.baseline, self.config.method)  # before any request
        except Exception as exc:  # noqa: BLE001 - reported in the window, not as a traceback
            self.inbox.put(("fatal", f"cannot load the models ({exc.__class__.__name__}: {exc})"))
            return
        self.inbox.put(("ready", models))
        if synthesizer is None:
            self._stop.wait()
            return
        with synthesizer:
            while True:
                with self._condition:
                    while self._pending is None and not self._stop.is_set():
                        self._condition.wait()
                    if self._stop.is_set():
                        return
                    job, self._pending = self._pending, None
                if isinstance(job, tuple):
                    try:
                        frames = FrameSynthesizer(job[1], synthesizer.config,
                                                  generator=models.generate,
                                                  style_model=models.style_model)
                        self.inbox.put(("frame_synthesizer", frames))
                    except Exception as exc:  # noqa: BLE001
                        self.inbox.put(("error", 0, f"per-frame synthesis unavailable: {exc}"))
                    continue
                try:
                    result = synthesizer.synthesize(self.baseline, job.pad, job.method,
                                                    job.intensity, job.baseline_pad)
                except Exception as exc:  # noqa: BLE001
                    self.inbox.put(("error", job.request, f"synthesis failed: {exc}"))
                    continue
                with self._condition:
                    superseded = job.request != self._latest_request
                if not superseded:
                    self.inbox.put(("edit", job, result))


# ============================================================ pose helpers
def blend_poses(old: Motion, new: Motion, weight: float) -> Motion:
    """One-frame poses blended: ``weight`` 0 gives ``old``, 1 gives ``new`` (lerp / slerp)."""
    if weight <= 0.0:
        return old
    if weight >= 1.0:
        return new
    w = float(weight)
    return Motion(
        frame_durations=old.frame_durations,
        root_positions=old.root_positions + w * (new.root_positions - old.root_positions),
        root_rotations=rot.slerp(old.root_rotations, new.root_rotations, np.array([w])),
        joint_quaternions=rot.slerp(old.joint_quaternions, new.joint_quaternions,
                                    np.full((1, hum.NUM_SPHERICAL), w)),
        hinge_angles=old.hinge_angles + w * (new.hinge_angles - old.hinge_angles),
    )


def stack_poses(poses: list[Motion], times: list[float]) -> Motion:
    """One non-looping Motion from one-frame poses shown at increasing ``times`` seconds."""
    durations = np.append(np.diff(np.asarray(times, dtype=float)), 0.0)
    return Motion(
        frame_durations=durations,
        root_positions=np.concatenate([p.root_positions for p in poses]),
        root_rotations=np.concatenate([p.root_rotations for p in poses]),
        joint_quaternions=np.concatenate([p.joint_quaternions for p in poses]),
        hinge_angles=np.concatenate([p.hinge_angles for p in poses]),
        loop=False,
    )


# ============================================================ characters
class _KinematicCharacter:
    """The kinematic controller with a swappable motion, cross-faded (thesis §4.4.1).

    Edits keep their own clock (the tempo rule plays an edit k times as fast: its
    duration is the baseline's / k).  The character therefore runs a *baseline
    clock*: ``base_time`` advances by each display step times the tempo shown
    (during a cross-fade, the tempos blended by the fade's weight), and every
    motion is sampled at ``base_time / tempo``, so old and new edits are blended
    at the same phase of the gait.  The root's ground position is integrated
    from the shown motion's own steps, so a change of stride (a loop that
    advances further per cycle) never makes the root jump.
    """

    mode = "kinematic"

    def __init__(self, client: int, motion: Motion, show_reference: bool, crossfade: float):
        from eemc.sim import scene
        from eemc.sim.camera import left_of

        self.client = client
        self.baseline = motion
        self.current = motion
        self._previous: Motion | _Fade | None = None
        self._fade_start = 0.0
        self._crossfade = crossfade
        scene.load_ground(client)
        self.main_body = scene.load_character(client, scene.GREEN)
        self.reference_body = scene.load_character(client, scene.ORANGE) if show_reference else None
        self.reference_offset = left_of(motion, REFERENCE_SPACING)
        self.duration = motion.duration
        self.loop = motion.loop
        self.restart_clock()

    def restart_clock(self) -> None:
        """Play from the baseline's start again (a replay, or the display clock went back)."""
        self.base_time = 0.0
        self._last_seconds: float | None = None
        self._root: np.ndarray | None = None
        self._last_sample: tuple[Motion, Motion] | None = None   # (motion shown, its raw pose)

    def tempo_of(self, motion: Motion) -> float:
        """How many times as fast as the baseline ``motion`` plays (its tempo)."""
        from eemc.synthesis.pace import tempo_of

        return tempo_of(self.baseline, motion)

    @property
    def finished(self) -> bool:
        """A clip that does not loop has been played to its end (on the baseline clock)."""
        return not self.loop and self.base_time >= self.duration - 1e-9

    def playback_time(self, seconds: float) -> float:
        return seconds if self.loop else min(seconds, self.duration)

    def apply(self, edited: Motion, now: float) -> None:
        """Cross-fade from what is shown at playback time ``now`` to ``edited``."""
        self._previous = self._shown_motion_at(now)
        self._fade_start = now
        self.current = edited

    def _shown_motion_at(self, now: float) -> "_Fade | Motion":
        if self._previous is None or now >= self._fade_start + self._crossfade:
            return self.current
        return _Fade(self._previous, self.current, self._fade_start, self._crossfade)

    def sample(self, motion, base_time: float, seconds: float) -> Motion:
        """The pose of ``motion`` (a Motion or a fade, weighted at display time ``seconds``) at
        baseline-clock time ``base_time``."""
        if isinstance(motion, _Fade):
            return motion.pose(seconds, lambda m: self.sample(m, base_time, seconds))
        local = base_time / self.tempo_of(motion)
        return motion.sample([local if self.loop else min(local, motion.duration)])

    def _tempo_shown(self, motion, seconds: float) -> float:
        if isinstance(motion, _Fade):
            return motion.blend_tempo(seconds, lambda m: self._tempo_shown(m, seconds))
        return self.tempo_of(motion)

    def show(self, seconds: float) -> tuple[Motion, Motion | None]:
        from eemc.sim import scene

        shown = self._shown_motion_at(seconds)
        if shown is self.current:
            self._previous = None
        if self._last_seconds is not None and seconds < self._last_seconds:
            self.restart_clock()
        previous_base = self.base_time
        if self._last_seconds is not None:
            self.base_time += (seconds - self._last_seconds) * self._tempo_shown(shown, seconds)
        if not self.loop:
            self.base_time = min(self.base_time, self.duration)
        self._last_seconds = seconds
        pose = self.sample(shown, self.base_time, seconds)
        last, self._last_sample = self._last_sample, (shown, pose)
        if self._root is None:
            self._root = np.array(pose.root_positions[0, [0, 2]])
        else:   # the shown motion's own step since the last frame, same blend weights
            before = last[1] if last is not None and last[0] is shown \
                else self.sample(shown, previous_base, seconds)
            self._root = self._root + pose.root_positions[0, [0, 2]] - before.root_positions[0, [0, 2]]
            root = np.array(pose.root_positions)
            root[0, [0, 2]] = self._root
            pose = pose.replace(root_positions=root)
        scene.set_pose(self.client, self.main_body, pose, 0)
        reference = None
        if self.reference_body is not None:
            reference = self.baseline.sample([self.playback_time(seconds)])
            scene.set_pose(self.client, self.reference_body, reference, 0,
                           offset=self.reference_offset)
        return pose, reference


@dataclass(frozen=True, eq=False)
class _Fade:
    """A cross-fade in progress from ``old`` (a Motion or another fade) to ``new``."""

    old: object
    new: Motion
    start: float
    seconds: float

    def weight(self, seconds: float) -> float:
        if self.seconds <= 0:
            return 1.0
        return float(rot.smoothstep((seconds - self.start) / self.seconds))

    def pose(self, seconds: float, sample) -> Motion:
        """The blend at display time ``seconds``; ``sample(motion)`` poses one motion."""
        return blend_poses(sample(self.old), sample(self.new), self.weight(seconds))

    def blend_tempo(self, seconds: float, tempo_of) -> float:
        """The tempos of ``old`` and ``new`` blended geometrically by the fade's weight."""
        old, new = tempo_of(self.old), tempo_of(self.new)
        return float(math.exp(math.log(old) + (math.log(new) - math.log(old)) * self.weight(seconds)))


class _PolicyCharacter:
    """A policy character with the kinematic reference (thesis §4.4.1, §5.7.2).

    DeepMimic and Spacetime Bounds policies alike (:func:`eemc.sim.policy_run.make_character`):
    a DeepMimic character is simulated in the display client, a Spacetime one in its
    environment's own client and posed in the display client after every step.
    """

    mode = "physics"

    def __init__(self, client: int, source: PolicySource, show_reference: bool, seed: int = 0):
        from eemc.sim import physics_character as pc
        from eemc.sim import policy_character as pchar
        from eemc.sim import policy_run, scene
        from eemc.sim.camera import left_of

        self.client = client
        self.reference_motion = source.reference
        ground = scene.load_ground(client)
        self.character = policy_run.make_character(source.run, source.policy, source.reference,
                                                   client, ground)
        self.reference_body = scene.load_character(client, scene.ORANGE) if show_reference else None
        self.reference_offset = left_of(source.reference, REFERENCE_SPACING)
        self.start_time = pchar.start_time_for_seed(seed, source.reference.duration)
        self.character.reset(self.start_time)
        self.duration = source.reference.duration
        self.loop = True
        self.step_seconds = pc.CONTROL_TIME_STEP
        self.frames = None
        """The per-frame PD-target editor (:class:`eemc.sim.policy_emotion.FrameEditor`),
        once the first cycle has been recorded."""

    @property
    def elapsed(self) -> float:
        return self.character.elapsed

    def restart(self) -> None:
        self.character.reset(self.start_time)
        if self.frames is not None:
            self.frames.synthesizer.reset()

    def step(self) -> bool:
        """One control step (with the per-frame edit of the PD targets); False on a fall."""
        edit = None if self.frames is None else self.frames.edit_targets
        return self.character.control_step(edit)

    def show(self) -> tuple[Motion, Motion | None]:
        from eemc.sim import scene

        pose = self.character.pose_state().to_motion()
        reference = None
        if self.reference_body is not None:
            reference = self.reference_motion.sample([self.character.time])
            scene.set_pose(self.client, self.reference_body, reference, 0,
                           offset=self.reference_offset)
        return pose, reference


# ================================================================== engine
class LiveEngine:
    """The live system on one PyBullet client; call :meth:`tick` from one thread only.

    Args:
        client: a PyBullet client (GUI or DIRECT) from :func:`eemc.sim.scene.connect`.
        source: from :func:`load_source`.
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
            self.character = _PolicyCharacter(client, source, config.show_reference)
            baseline = None
        else:
            self.character = _KinematicCharacter(client, source.motion, config.show_reference,
                                                 config.crossfade_seconds)
            baseline = source.motion
        self.mode = self.character.mode
        self._worker = SynthesisWorker(config, baseline, self._inbox, generator_factory)
        self._models: _Models | None = None
        self._classifier = None
        self._extractor = None
        self._early: list[tuple[Motion, float]] = []
        """Kinematic frames shown while the models load, fed to the classifier once it is
        ready (the animation does not wait for the models)."""
        self._final_thread: threading.Thread | None = None
        self._load_start = time.perf_counter()
        self._play_start: float | None = None     # display clock when playback started
        self._playback = 0.0
        self._previous_frame = None               # (positions, orientations, time) not yet pushed
        self._first_pass_done = False
        self._baseline_pad: tuple[float, float, float] | None = None   # first pass's reading
        self._finished = False
        self._fell = False
        self._replaying = False
        self._synthesizing: _EditRequest | None = None
        self._synthesis_failed = False
        self._next_request = 0
        self._fatal = False
        self._state: SystemState | None = None
        self._recorded_poses: list[Motion] = []
        self._recorded_times: list[float] = []
        self._recorded_records: list = []
        self._physics_baseline: list[Motion] = []
        self._frames_pending = False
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
    def ready(self) -> bool:
        return self._models is not None

    @property
    def fatal(self) -> bool:
        return self._fatal

    def close(self) -> None:
        """Stop and join every worker, then write the recordings (atomically)."""
        if self.closed:
            return
        self.closed = True
        self._worker.stop()
        if self._classifier is not None:
            self._classifier.close()
        if self._final_thread is not None:
            self._final_thread.join(10.0)
        if self.mode == "physics":
            if self.character.frames is not None:
                self.character.frames.synthesizer.close()
            self.character.character.close()
        self._write_recordings()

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
        if not self.synthesis_available or self._fatal:
            return False
        if self.mode == "physics":
            return self.character.frames is not None
        return self._first_pass_done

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
        request = _EditRequest(self._next_request, pad, intensity, self.config.method,
                               time.perf_counter(),
                               self._baseline_pad if self.config.method == "style" else None)
        if self.mode == "physics":
            # Per-frame mode: the targets change here, between two control steps; the
            # generator and the Powell fit take milliseconds (thesis §4.3.2).
            frames = self.character.frames.synthesizer
            frames.set_target(pad, request.method, intensity, now=self.character.elapsed,
                              baseline_pad=request.baseline_pad)
            self._applied(request)
        else:
            self._synthesizing = request
            self._worker.submit(request)
        self._post_state()
        return request.request

    def _applied(self, request: _EditRequest) -> None:
        self.applied = EditApplied(request.request, request.pad, request.intensity,
                                   request.method, time.perf_counter() - request.submitted)
        self.messages.put(self.applied)

    # ------------------------------------------------------------------ tick
    def tick(self, now: float) -> TickInfo:
        """One display frame at display-clock time ``now`` seconds (any monotonic clock)."""
        self._drain_inbox(now)
        self.num_ticks += 1
        if not self.ready and (self.mode == "physics" or self._fatal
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
            if not self._finished:
                self._feed(pose, self._playback)
            self._check_pass_end()
        return self._info(pose, reference)

    def _tick_physics(self, now: float) -> TickInfo:
        character = self.character
        if not self._fell:
            if not character.step():
                self._fell = True
                self._fell_at = now
        pose, reference = self._show(character.elapsed)
        if not self._fell:
            self._playback += character.step_seconds  # simulated seconds, all episodes
            self._feed(pose, character.elapsed)
            if not self._first_pass_done:
                self._physics_baseline.append(pose)
        elif now - self._fell_at > 1.0:
            # A fallen character gets up again: a new episode from the same start.
            character.restart()
            if not self._first_pass_done:
                self._physics_baseline = []  # the baseline is one uninterrupted cycle
            self.num_falls += 1
            self._fell = False
            self._previous_frame = None
            if self._extractor is not None:
                self._extractor.reset()
        self._check_pass_end()
        self._post_state()
        return self._info(pose, reference)

    def _info(self, pose: Motion, reference: Motion | None) -> TickInfo:
        roots = [pose.root_positions[0]]
        if reference is not None:
            roots.append(reference.root_positions[0] + self.character.reference_offset)
        return TickInfo(self._playback, np.array(roots), np.array(pose.root_rotations[0]))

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
        self.messages.put(PadReading.of(batch.pad, batch.num_feature_sets, final=False))

    def _check_pass_end(self) -> None:
        """The end of a play-through: the final prediction (Algorithm 4.2), Confirm enabled."""
        if self.mode == "physics":
            ended = self.character.elapsed >= self.character.duration
            if ended and not self._first_pass_done:
                self._first_pass_done = True
                self._final_prediction()
                if self._physics_baseline and not self._frames_pending:
                    self._frames_pending = True
                    times = [i * self.character.step_seconds
                             for i in range(len(self._physics_baseline))]
                    self._worker.build_frame_synthesizer(
                        stack_poses(self._physics_baseline, times))
                    self._physics_baseline = []
                self._post_state()
            return
        duration = self.character.duration
        if self.character.loop:
            if self._playback >= duration and not self._first_pass_done:
                self._first_pass_done = True
                self._final_prediction()
                self._post_state()
            return
        if self.character.finished and not self._finished:
            self._finished = True
            if not self._first_pass_done or self._replaying:
                self._first_pass_done = True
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
            self.messages.put(PadReading.of(final.pad, final.num_feature_sets, final=True))

        if self._final_thread is not None and self._final_thread.is_alive():
            return
        self._final_thread = threading.Thread(target=finish, name="eemc-live-final", daemon=True)
        self._final_thread.start()

    # --------------------------------------------------------------- inbox
    def _drain_inbox(self, now: float) -> None:
        while True:
            try:
                item = self._inbox.get_nowait()
            except queue.Empty:
                return
            kind = item[0]
            if kind == "ready":
                self._on_ready(item[1])
            elif kind == "fatal":
                self._fatal = True
                self.messages.put(Failure(item[1], fatal=True))
                self._post_state()
            elif kind == "edit":
                request, result = item[1], item[2]
                if request.request != self._next_request:
                    continue  # overtaken by a newer request
                self._apply_kinematic(result.motion, now)
                self._synthesizing = None
                self._synthesis_failed = False
                self._applied(request)
                self._post_state()
            elif kind == "frame_synthesizer":
                from eemc.sim.policy_emotion import FrameEditor

                self.character.frames = FrameEditor(item[1], self.character.character)
                self._post_state()
            elif kind == "error":
                if item[1] == self._next_request:
                    self._synthesizing = None
                    self._synthesis_failed = True
                self.messages.put(Failure(item[2]))
                self._post_state()

    def _apply_kinematic(self, edited: Motion, now: float) -> None:
        character = self.character
        if not character.loop and self._finished:
            # A clip that has ended replays from its start with the edit.
            character.current = edited
            character._previous = None
            character.restart_clock()
            self._play_start = now
            self._playback = 0.0
            self._finished = False
            self._replaying = True
            self._previous_frame = None
            self._extractor.reset()
            if self._classifier is not None:
                self._classifier.reset()
            return
        character.apply(edited, self._playback)

    def _on_ready(self, models: _Models) -> None:
        from eemc.classifier import EmotionClassifier, lma_config_of
        from eemc.lma import LMAConfig, LMAExtractor

        self._models = models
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
        if not self.ready:
            animation = ("first play" if self.mode == "kinematic" and self.play_while_loading
                         and not self._fatal else "loading")
        elif self._fell:
            animation = "fell"
        elif self._finished:
            animation = "finished"
        elif self._replaying:
            animation = "replaying"
        elif self._first_pass_done:
            animation = "looping"
        else:
            animation = "first play"
        if not self.ready:
            prediction = "waiting"
        elif self._classifier is None:
            prediction = "unavailable"
        elif self._finished or self._fell:
            prediction = "stopped"
        else:
            prediction = "predicting"
        if self._fatal:
            synthesis = "failed"
        elif not self.ready:
            synthesis = "loading"
        elif not self.synthesis_available:
            synthesis = "unavailable"
        elif self._synthesizing is not None:
            synthesis = "synthesizing"
        elif not self.confirm_enabled:
            synthesis = "waiting for first loop"
        elif self._synthesis_failed:
            synthesis = "failed"
        else:
            synthesis = "standby"
        return SystemState(animation, prediction, synthesis, self.confirm_enabled, self.mode)

    def _post_state(self) -> None:
        state = self.state()
        if state != self._state:
            self._state = state
            self.messages.put(state)


# ================================================================ headless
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
    """Messages of the :class:`Failure` reports during the session."""
    frame_seconds: tuple[float, ...] = field(repr=False, default=())
    """Wall-clock seconds between consecutive ticks after the models loaded."""


def run_headless(source: KinematicSource | PolicySource, config: LiveConfig = LiveConfig(), *,
                 seconds: float | None = None, on_tick: Callable | None = None,
                 generator_factory: Callable | None = None,
                 load_timeout: float = 120.0) -> SessionSummary:
    """A session without windows, paced at ``config.rate_hz`` by the wall clock.

    Plays ``seconds`` of animation after the models load (default: one pass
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
    latest = final = None
    edits = 0
    failures: list[str] = []
    frames = array("d")  # 8 bytes a frame (a list of floats takes 32): long soaks stay flat
    period = 1.0 / config.rate_hz
    try:
        engine.start()
        start = time.perf_counter()
        while not engine.ready:
            if engine.fatal or time.perf_counter() - start > load_timeout:
                break
            engine.tick(time.perf_counter())
            time.sleep(0.02)
        if not engine.ready:
            message = next((m.message for m in _drain(engine.messages) if isinstance(m, Failure)),
                           "the models did not load in time")
            raise InputError(message)
        limit = seconds if seconds is not None else engine.character.duration
        # the first tick after the one that started playback, one period later
        deadline = (engine._play_start + period if engine._play_start is not None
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
            for message in _drain(engine.messages):
                if isinstance(message, PadReading):
                    if message.final:
                        final = message
                    else:
                        latest = message
                elif isinstance(message, EditApplied):
                    edits += 1
                elif isinstance(message, Failure):
                    failures.append(message.message)
            if on_tick is not None:
                on_tick(engine, info, now)
            if info.playback_seconds >= limit - 1e-9:
                break
            deadline += period
            time.sleep(max(0.0, deadline - time.perf_counter()))
        if engine._final_thread is not None:
            engine._final_thread.join(60.0)
        for message in _drain(engine.messages):
            if isinstance(message, PadReading):
                final = message if message.final else final
                latest = message if not message.final else latest
    finally:
        engine.close()
        if pb.isConnected(client):
            pb.disconnect(client)
    duration = engine.character.duration
    playback = float(min(engine._playback, limit))
    cycles = int(math.floor(playback / duration + 1e-9)) if engine.character.loop and duration > 0 \
        else 0
    return SessionSummary(engine.mode, playback, cycles, engine._finished, engine.num_ticks,
                          engine.load_seconds or 0.0, latest, final, edits, tuple(failures),
                          tuple(frames))


def _drain(messages: queue.Queue) -> list:
    items = []
    while True:
        try:
            items.append(messages.get_nowait())
        except queue.Empty:
            return items

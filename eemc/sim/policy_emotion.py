"""Emotion on a physics character: per-frame synthesis edits the PD targets
(thesis §4.3.2, §4.4.1, §5.5).

A policy character's emotion is edited where the policy meets the physics:
before every control step :class:`FrameEditor` passes the policy's stable-PD
targets through a :class:`eemc.synthesis.frame_synthesizer.FrameSynthesizer`, so the
edited pose is what the joint controllers pull towards and the emotion is
physically simulated (the original EEMC changed only the drawn pose).  The
application (:mod:`eemc.app.engine`) and ``python -m eemc play RUN.json --emotion
NAME`` share this editor, for DeepMimic policies
(:class:`eemc.sim.policy_character.PolicyCharacter`) and Spacetime Bounds
policies (:class:`spacetime.character.SpacetimeCharacter`) alike.

:func:`play_emotion` plays one episode with an emotion and lowers the intensity
instead of letting the character fall:

1. **Baseline** (thesis §5.5, "the animation has to have looped at least
   once"): the unedited character from the seed's start for one reference
   cycle, recorded at 30 Hz; the synthesizer is built from it.  If the
   unedited character falls within that cycle, the reference motion is the
   baseline instead.
2. **Attempt**: the episode restarts from the same start with the emotion at
   the requested intensity (faded in over the synthesizer's cross-fade time).
3. **Danger** ends an attempt early: a fall (a link other than the feet
   touches the ground; for a Spacetime policy, a link outside its contact
   file) or the root lower than :attr:`EmotionPlayConfig.danger_height_fraction`
   of the reference's lowest root height.  The episode is then *rewound*:
   it restarts from the same start at the next lower intensity,
   :attr:`EmotionPlayConfig.intensity_fractions` times the requested one
   (1, 0.75, 0.5, 0.25, 0 by default).  Rewinding rather than weakening the
   edit while the character tips over, because a character already falling
   is rarely saved by a weaker edit, and because every attempt is then one
   complete, reproducible episode at one intensity.
4. The first attempt without danger is the result; so is the last level's
   (intensity 0: the unedited policy, where only a fall ends the episode).

Glossary: ``pad`` (3,) Pleasure, Arousal, Dominance in [-1, 1]; ``intensity``
in [0, 1] (0 = the baseline, 1 = the full edit); PD targets are joint
quaternions (8, 4) (x, y, z, w; ``humanoid.SPHERICAL_JOINTS`` order) and hinge
angles (4,) radians (``humanoid.HINGE_JOINTS``).  Times in seconds, lengths in
metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from eemc import humanoid as hum
from eemc.emotions import USER_TEST_EMOTIONS, preset_emotion  # noqa: F401 (re-exported)
from eemc.errors import InputError
from eemc.motion import Motion
from eemc.sim import physics_character as pc
from eemc.sim import policy_character as pchar

UPPER_BODY_SPHERICAL = np.array([hum.SPHERICAL_INDEX[name] for name in
                                 ("chest", "neck", "left_shoulder", "right_shoulder")])
"""Spherical joints whose PD targets come from the edit (indices into SPHERICAL_JOINTS)."""
UPPER_BODY_HINGES = np.array([hum.HINGE_INDEX[name] for name in ("left_elbow", "right_elbow")])
"""Hinges whose PD targets come from the edit (indices into HINGE_JOINTS)."""

# ------------------------------------------------------------------ the editor
class FrameEditor:
    """Per-frame synthesis of a policy character's PD targets (thesis §4.3.2).

    ``character`` has ``pose_state()`` (a :class:`physics_character.PoseState`)
    and ``elapsed`` (seconds since its episode started, the synthesizer's
    stream time); ``synthesizer`` has ``edit(pose, now) -> pose`` (one-frame
    Motions), as :class:`eemc.synthesis.frame_synthesizer.FrameSynthesizer`.

    Only the upper body's targets (chest, neck, shoulders, elbows) are taken from
    the edit; the legs keep the policy's.  The policy balances the body with its
    legs, and was never trained on the edit's leg targets (lowered pelvis, moved
    feet): with them the DeepMimic walk falls within about a second.
    """

    def __init__(self, synthesizer, character, follow_tempo: bool = True):
        self.synthesizer = synthesizer
        self.character = character
        self.follow_tempo = follow_tempo

    def edit_targets(self, joint_quaternions: np.ndarray,
                     hinge_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The edited PD targets: joint quaternions (8, 4) and hinge angles (4,) radians.

        The pose the synthesizer edits is the targets placed at the character's
        current root position and orientation.
        """
        state = self.character.pose_state()
        pose = Motion(np.zeros(1), state.root_position[None], state.root_rotation[None],
                      np.asarray(joint_quaternions)[None], np.asarray(hinge_angles)[None])
        edited = self.synthesizer.edit(pose, self.character.elapsed)
        rate = getattr(self.synthesizer, "playback_rate", None)
        if self.follow_tempo and rate is not None and hasattr(self.character, "clock_rate"):
            # the policy's phase runs at the edit's tempo (a DeepMimic character; a
            # Spacetime character's environment keeps its own clock)
            self.character.clock_rate = float(rate(self.character.elapsed))
        joints = np.array(joint_quaternions, dtype=float)
        hinges = np.array(hinge_angles, dtype=float)
        joints[UPPER_BODY_SPHERICAL] = edited.joint_quaternions[0, UPPER_BODY_SPHERICAL]
        hinges[UPPER_BODY_HINGES] = edited.hinge_angles[0, UPPER_BODY_HINGES]
        return joints, hinges


# ------------------------------------------------------------------ episodes
@dataclass(frozen=True)
class EmotionPlayConfig:
    """How :func:`play_emotion` avoids falls (see the module docstring)."""

    intensity_fractions: tuple[float, ...] = (1.0, 0.75, 0.5, 0.25, 0.0)
    """Intensities tried in turn, as fractions of the requested one: strictly decreasing,
    in [0, 1]."""
    danger_height_fraction: float = 0.75
    """Danger when the root is lower than this fraction of the reference's lowest root
    height (the walks' lowest root is about 0.8 m: danger below about 0.6 m)."""
    follow_tempo: bool = True
    """Run a DeepMimic policy's reference clock (its phase) at the edit's tempo, so a sad
    walk steps slower; False keeps the policy's own clock (``play --keep-clock``)."""

    def __post_init__(self) -> None:
        fractions = tuple(float(f) for f in self.intensity_fractions)
        if (not fractions or not all(math.isfinite(f) and 0.0 <= f <= 1.0 for f in fractions)
                or any(b >= a for a, b in zip(fractions, fractions[1:]))):
            raise ValueError("intensity_fractions must be a non-empty, strictly decreasing "
                             f"sequence in [0, 1], not {self.intensity_fractions}")
        object.__setattr__(self, "intensity_fractions", fractions)
        fraction = self.danger_height_fraction
        if not (math.isfinite(fraction) and 0.0 <= fraction < 1.0):
            raise ValueError(f"danger_height_fraction must be in [0, 1), not "
                             f"{self.danger_height_fraction}")


@dataclass(frozen=True)
class Attempt:
    """One episode of :func:`play_emotion` at one intensity."""

    intensity: float
    survived_seconds: float
    """Simulated seconds until the fall, the danger or the end."""
    fell: bool
    danger: str | None
    """Why the danger check stopped it early (None: it did not)."""

    @property
    def failed(self) -> bool:
        return self.fell or self.danger is not None

    def to_dict(self) -> dict:
        return {"intensity": self.intensity, "survived_seconds": self.survived_seconds,
                "fell": self.fell, "danger": self.danger}


@dataclass(frozen=True, eq=False)
class EmotionEpisode:
    """What :func:`play_emotion` did: the final attempt's episode and every attempt."""

    result: pchar.EpisodeResult
    """The final attempt (its summary and its simulated motion at 30 Hz)."""
    target_pad: tuple[float, float, float]
    method: str
    requested_intensity: float
    attempts: tuple[Attempt, ...]
    baseline_source: str
    """"simulated first cycle" or "reference motion" (step 1 of the module docstring)."""

    @property
    def intensity(self) -> float:
        """The intensity finally used (the last attempt's)."""
        return self.attempts[-1].intensity

    @property
    def intensity_reduced(self) -> bool:
        return self.intensity < self.requested_intensity


def intensity_levels(requested: float, fractions=EmotionPlayConfig().intensity_fractions
                     ) -> tuple[float, ...]:
    """The intensities to try for a request: ``requested * fraction``, duplicates dropped.

    ``intensity_levels(1.0)`` is (1, 0.75, 0.5, 0.25, 0); ``intensity_levels(0.0)`` is (0,).
    """
    levels: list[float] = []
    for fraction in fractions:
        level = float(requested) * float(fraction)
        if not levels or level < levels[-1]:
            levels.append(level)
    return tuple(levels)


def record_baseline(character, start_time: float) -> tuple[Motion, str]:
    """The unedited character from ``start_time`` for one reference cycle, at 30 Hz.

    Returns the motion and its source, "simulated first cycle"; if the character
    falls within the cycle, the reference motion and "reference motion" instead.
    """
    character.reset(start_time)
    frames = [character.pose_state()]
    for _ in range(int(round(character.reference.duration * pc.CONTROL_HZ))):
        if not character.control_step():
            return character.reference, "reference motion"
        frames.append(character.pose_state())
    return pchar.stack_pose_states(frames), "simulated first cycle"


def low_root_danger(reference: Motion,
                    fraction: float) -> Callable[[object], str | None]:
    """A danger check: "root below H m" when the character's root is lower than
    ``fraction`` times the reference's lowest root height H' (H = fraction * H')."""
    threshold = float(fraction) * float(np.min(reference.root_positions[:, 1]))

    def check(character) -> str | None:
        height = float(character.pose_state().root_position[1])
        return f"root below {threshold:.2f} m" if height < threshold else None

    return check


def play_emotion(character, target_pad, *, make_synthesizer: Callable[[Motion], object],
                 seconds: float, seed: int = 0, method: str = "ae", intensity: float = 1.0,
                 config: EmotionPlayConfig = EmotionPlayConfig(), gui: bool = False,
                 reference_body: int | None = None,
                 on_attempt: Callable[[Attempt], None] | None = None) -> EmotionEpisode:
    """One episode of ``character`` performing emotion ``target_pad``, the intensity lowered
    (episode rewound) on danger; see the module docstring.

    Args:
        character: a policy character (:func:`eemc.sim.policy_character.run_episode`'s interface).
        target_pad: (3,) PAD in [-1, 1].
        make_synthesizer: builds the per-frame synthesizer from the baseline Motion
            (e.g. ``lambda baseline: FrameSynthesizer(baseline)``); it needs ``reset()``,
            ``set_target(pad, method, intensity, now)`` and ``edit(pose, now)``, and is
            closed (``close()``, if it has one) at the end.
        seconds, seed, gui, reference_body: as for :func:`run_episode`; every attempt
            starts at the seed's RSI start time.
        method: the PAD -> LMA generator, "ae" or "direct".
        intensity: the requested intensity in [0, 1].
        on_attempt: called with each finished :class:`Attempt` (a window reports restarts).

    Raises:
        InputError: a bad PAD, method, intensity or ``seconds``.
    """
    from eemc.lma import validate_pad
    from eemc.synthesis.config import check_intensity, check_method

    pad = validate_pad(target_pad)
    method = check_method(method)
    requested = check_intensity(intensity)
    if not seconds > 0:
        raise InputError(f"--seconds must be positive for a policy run, got {seconds}")
    start_time = pchar.start_time_for_seed(seed, character.reference.duration)
    baseline, baseline_source = record_baseline(character, start_time)
    synthesizer = make_synthesizer(baseline)
    editor = FrameEditor(synthesizer, character, config.follow_tempo)
    danger = low_root_danger(character.reference, config.danger_height_fraction)
    levels = intensity_levels(requested, config.intensity_fractions)
    attempts: list[Attempt] = []
    try:
        for number, level in enumerate(levels):
            last = number == len(levels) - 1
            synthesizer.reset()
            synthesizer.set_target(pad, method, level, now=0.0)
            result = pchar.run_episode(character, seconds=seconds, seed=seed, gui=gui,
                                       reference_body=reference_body,
                                       edit_targets=editor.edit_targets,
                                       danger=None if last else danger)
            attempt = Attempt(level, result.summary.survived_seconds, result.summary.fell,
                              result.danger)
            attempts.append(attempt)
            if on_attempt is not None:
                on_attempt(attempt)
            if not attempt.failed or (gui and not _window_open(character)):
                break
    finally:
        close = getattr(synthesizer, "close", None)
        if close is not None:
            close()
    return EmotionEpisode(result, pad, method, requested, tuple(attempts), baseline_source)


def _window_open(character) -> bool:
    from eemc.sim import scene

    return bool(scene.import_pybullet().isConnected(character.client))


def classify_recording(motion: Motion, regressor=None):
    """The classifier's whole-motion prediction (:class:`eemc.classifier.PadPrediction`,
    Algorithm 4.2) for a recorded motion, or None if it is shorter than one LMA window.

    ``regressor`` defaults to the shipped classifier (loaded here).

    Raises:
        InputError: the classifier cannot be loaded.
    """
    from eemc.classifier import classify_motion, load_pad_regressor

    if regressor is None:
        regressor = load_pad_regressor()
    try:
        return classify_motion(regressor, motion).final
    except InputError:  # shorter than one feature window
        return None

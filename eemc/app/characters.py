"""The characters the live engine shows (thesis §4.4.1, §5.7.2).

- :class:`KinematicCharacter` -- the kinematic controller with a swappable,
  cross-faded motion, on :class:`eemc.sim.playback.KinematicScene` (ground,
  green main character, optional orange reference).
- :class:`PolicyCharacter` -- a DeepMimic or Spacetime Bounds policy character
  with the kinematic reference (:class:`eemc.sim.playback.ReferenceCharacter`).

Both are called from the display thread only.  Either can show or hide its reference
at run time (:func:`switch_reference`).  Units: seconds, metres, radians; conventions of
:mod:`eemc.rotations`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.motion import Motion
from eemc.sim.playback import (REFERENCE_SPACING, KinematicController, KinematicScene,
                               ReferenceCharacter, world_roots)

PARKED_AT = (0.0, -50.0, 0.0)
"""Where a hidden reference character waits, metres: under the ground, out of sight (moving
it there is one PyBullet command; loading a character again is about 30)."""


SWITCH_PHASE = 0.5
"""Phase of the reference cycle (0 to 1) at which a physics character switches between its
run's policy and an emotion policy (``docs/app.md``, "Emotion policies in physics mode")."""
SWITCH_FADE_SECONDS = 0.3
"""Seconds the PD targets cross-fade from the run's policy to an emotion policy at a switch
(a switch back starts from the reference state, with nothing to fade from; ``docs/app.md``)."""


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


@dataclass(frozen=True, eq=False)
class CrossFade:
    """A cross-fade in progress from ``old`` (a Motion or another fade) to ``new``."""

    old: object
    new: Motion
    start: float
    """Display time the fade started, seconds."""
    seconds: float
    """How long it takes."""

    def weight(self, seconds: float) -> float:
        """The weight of ``new`` at display time ``seconds``, in [0, 1] (smoothstep)."""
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


def switch_reference(shown: ReferenceCharacter | None, parked: ReferenceCharacter | None,
                     visible: bool, make) -> tuple[ReferenceCharacter | None,
                                                   ReferenceCharacter | None]:
    """Show or hide the orange reference: the (shown, parked) pair afterwards.

    A hidden reference is parked under the ground (:data:`PARKED_AT`) and not posed; the
    first one to be shown is built by ``make()``.
    """
    if visible and shown is None:
        return (parked if parked is not None else make()), None
    if not visible and shown is not None:
        from eemc.sim.scene import move_root

        move_root(shown.client, shown.body, PARKED_AT)
        return None, shown
    return shown, parked


# ============================================================ characters
class KinematicCharacter:
    """The kinematic controller with a swappable motion, cross-faded (thesis §4.4.1).

    Edits keep their own clock (the tempo rule plays an edit k times as fast: its
    duration is the baseline's / k).  The character therefore runs a *baseline
    clock*: ``base_time`` advances by each display step times the tempo shown
    (during a cross-fade, the tempos blended by the fade's weight), and every
    motion is sampled at ``base_time / tempo``, so old and new edits are blended
    at the same phase of the gait.  The root's ground position is integrated
    from the shown motion's own steps, so a change of stride (a loop that
    advances further per cycle) never makes the root jump.  The reference, when
    shown, plays the baseline itself.
    """

    mode = "kinematic"

    def __init__(self, client: int, motion: Motion, show_reference: bool, crossfade: float):
        self.client = client
        self.baseline = motion
        self.current = motion
        """The motion shown once any cross-fade has ended (the baseline or the last edit)."""
        self._previous: Motion | CrossFade | None = None
        self._fade_start = 0.0
        self._crossfade = crossfade
        self.scene = KinematicScene(client, motion, motion if show_reference else None,
                                    REFERENCE_SPACING)
        self._parked_reference: ReferenceCharacter | None = None
        self.duration = motion.duration
        self.loop = motion.loop
        self.restart_clock()

    def restart_clock(self) -> None:
        """Play from the baseline's start again (a replay, or the display clock went back)."""
        self.base_time = 0.0
        self._last_seconds: float | None = None
        self._root: np.ndarray | None = None
        self._last_sample: tuple[Motion, Motion] | None = None   # (motion shown, its raw pose)

    @property
    def reference_shown(self) -> bool:
        return self.scene.reference is not None

    def show_reference(self, visible: bool) -> None:
        """Show the orange reference (the baseline) beside the main character, or hide it."""
        self.scene.reference, self._parked_reference = switch_reference(
            self.scene.reference, self._parked_reference, visible,
            lambda: ReferenceCharacter(self.client, self.baseline, self.baseline,
                                       REFERENCE_SPACING))

    def tempo_of(self, motion: Motion) -> float:
        """How many times as fast as the baseline ``motion`` plays (its tempo)."""
        from eemc.synthesis.pace import tempo_of

        return tempo_of(self.baseline, motion)

    @property
    def finished(self) -> bool:
        """A clip that does not loop has been played to its end (on the baseline clock)."""
        return not self.loop and self.base_time >= self.duration - 1e-9

    def playback_time(self, seconds: float) -> float:
        """The baseline's time at playback time ``seconds`` (clamped to a clip's end)."""
        return self.scene.main.playback_time(seconds)

    def apply(self, edited: Motion, now: float) -> None:
        """Cross-fade from what is shown at playback time ``now`` to ``edited``."""
        self._previous = self._shown_motion_at(now)
        self._fade_start = now
        self.current = edited

    def replay(self, edited: Motion) -> None:
        """Show ``edited`` from the start, without a cross-fade (a clip that has ended)."""
        self.current = edited
        self._previous = None
        self.restart_clock()

    def _shown_motion_at(self, now: float) -> CrossFade | Motion:
        if self._previous is None or now >= self._fade_start + self._crossfade:
            return self.current
        return CrossFade(self._previous, self.current, self._fade_start, self._crossfade)

    def sample(self, motion, base_time: float, seconds: float) -> Motion:
        """The pose of ``motion`` (a Motion or a fade, weighted at display time ``seconds``) at
        baseline-clock time ``base_time``."""
        if isinstance(motion, CrossFade):
            return motion.pose(seconds, lambda m: self.sample(m, base_time, seconds))
        local = base_time / self.tempo_of(motion)
        return motion.sample([local if self.loop else min(local, motion.duration)])

    def _tempo_shown(self, motion, seconds: float) -> float:
        if isinstance(motion, CrossFade):
            return motion.blend_tempo(seconds, lambda m: self._tempo_shown(m, seconds))
        return self.tempo_of(motion)

    def show(self, seconds: float) -> tuple[Motion, Motion | None]:
        """Pose the characters at playback time ``seconds``; the main and reference poses
        (one frame each; the reference's before its offset, None when not shown)."""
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
        return pose, self.scene.show_pose(pose, seconds)

    def roots(self, pose: Motion, reference: Motion | None) -> np.ndarray:
        """(K, 3) world root positions, metres, of the K shown characters, main first."""
        return self.scene.roots(pose, reference)


class PolicyCharacter:
    """A policy character with the kinematic reference (thesis §4.4.1, §5.7.2).

    DeepMimic and Spacetime Bounds policies alike (:func:`eemc.sim.policy_run.make_character`):
    a DeepMimic character is simulated in the display client, a Spacetime one in its
    environment's own client and posed in the display client after every step.
    """

    mode = "physics"

    def __init__(self, client: int, source, show_reference: bool, seed: int = 0):
        """``source`` is an :class:`eemc.app.sources.PolicySource`."""
        from eemc.sim import physics_character as pc
        from eemc.sim import policy_character as pchar
        from eemc.sim import policy_run, scene

        self.client = client
        ground = scene.load_ground(client)
        self.character = policy_run.make_character(source.run, source.policy, source.reference,
                                                   client, ground)
        self._reference_motion = self._reference_motion_base = source.reference
        self.reference: ReferenceCharacter | None = None
        self._parked_reference: ReferenceCharacter | None = None
        self.show_reference(show_reference)
        self.start_time = pchar.start_time_for_seed(seed, source.reference.duration)
        self.character.reset(self.start_time)
        self.duration = source.reference.duration
        self.loop = True
        self.step_seconds = pc.CONTROL_TIME_STEP
        self.frames = None
        """The per-frame PD-target editor (:class:`eemc.sim.policy_emotion.FrameEditor`),
        once the first cycle has been recorded."""
        self._run, self._base_policy = source.run, source.policy
        self._emotion_policies: dict[str, object] = {}   # emotion -> loaded policy
        self._start_fresh: set[str] = set()   # emotions whose policy cannot take over a state
        self.emotion_policy: str | None = None
        """The preset whose emotion policy (the run file's ``emotion_policies``) drives the
        character now; None: the run's own policy."""
        self._chosen: tuple[str, object] | None = None   # the last target's emotion policy
        self._pending: tuple[str | None, object] | None = None   # waiting for SWITCH_PHASE
        self._last_phase: float | None = None

    @property
    def elapsed(self) -> float:
        """Simulated seconds since the current episode started."""
        return self.character.elapsed

    @property
    def reference_shown(self) -> bool:
        return self.reference is not None

    def show_reference(self, visible: bool) -> None:
        """Show the orange reference (the motion the policy imitates), or hide it."""
        motion = self._reference_motion
        self.reference, self._parked_reference = switch_reference(
            self.reference, self._parked_reference, visible,
            lambda: ReferenceCharacter(self.client, motion, motion, REFERENCE_SPACING))

    def use_frame_synthesizer(self, synthesizer) -> None:
        """Edit the PD targets with ``synthesizer`` (a ``FrameSynthesizer``) from now on."""
        from eemc.sim.policy_emotion import FrameEditor

        self.frames = FrameEditor(synthesizer, self.character)

    def set_target(self, pad, method: str, intensity: float, baseline_pad) -> None:
        """The emotion the per-frame editor cross-fades to, from now (thesis §4.3.2).

        A preset at full intensity whose emotion policy the run file lists
        (``emotion_policies``, as ``play RUN.json --emotion NAME``) is performed by that
        policy instead, unedited: the character switches to it at the next
        :data:`SWITCH_PHASE` of its gait (:meth:`spacetime.character.SpacetimeCharacter.
        switch_policy`).  Any other target goes back to the run's own policy and edits its
        PD targets.  Raises InputError for a bad target or an emotion policy that does not
        load."""
        chosen = self._emotion_policy_for(pad, intensity)
        # The editor holds the target either way (at intensity 0 under an emotion policy),
        # so a later set_intensity below 1 fades the PD edit in on the run's own policy.
        self.frames.synthesizer.set_target(pad, method, 0.0 if chosen else intensity,
                                           now=self.elapsed, baseline_pad=baseline_pad)
        self._chosen = chosen
        self._drive(*(chosen or (None, self._base_policy)))

    def set_intensity(self, intensity: float) -> None:
        """Fade the edit to ``intensity`` (0: the policy's own targets) from now; a target
        performed by an emotion policy goes back to the run's own policy below 1 (the
        baseline, to compare) and to the emotion policy again at 1."""
        if self._chosen is not None and intensity >= 1.0:
            self.frames.synthesizer.set_intensity(0.0, now=self.elapsed)
            self._drive(*self._chosen)
            return
        self._drive(None, self._base_policy)
        self.frames.synthesizer.set_intensity(intensity, now=self.elapsed)

    def target_pace(self) -> tuple[float, float]:
        """(tempo, stride) factors of the edit being faded to, at its intensity; under an
        emotion policy, its reference cycle's against the run's (cycle duration, ground
        distance per cycle)."""
        goal = self._pending[0] if self._pending is not None else self.emotion_policy
        if goal is not None:
            reference, base = self._emotion_policies[goal].reference, self._reference_motion_base
            distance = lambda cycle: cycle.root_speed() * cycle.duration   # ground metres per cycle
            return base.duration / reference.duration, distance(reference) / max(distance(base),
                                                                                  1e-9)
        pace = self.frames.synthesizer.target_pace
        return pace.tempo, pace.stride

    def restart(self) -> None:
        """A new episode from the same start (after a fall), with the policy driving now."""
        self.character.reset(self.start_time)
        self._last_phase = None
        if self.frames is not None:
            self.frames.synthesizer.reset()

    def step(self) -> bool:
        """One control step (with the per-frame edit of the PD targets); False on a fall.
        A policy switch waiting for its phase happens first."""
        self._switch_at_phase()
        edit = None if self.frames is None else self.frames.edit_targets
        return self.character.control_step(edit)

    # ------------------------------------------------------------ emotion policies
    def _emotion_policy_for(self, pad, intensity: float) -> tuple[str, object] | None:
        """(preset, loaded policy) when ``pad`` is a preset at full intensity with an emotion
        policy of this run's format; None otherwise."""
        from eemc.emotions import PRESETS
        from eemc.sim import policy_run

        if intensity < 1.0 or not hasattr(self.character, "switch_policy"):
            return None
        emotion = next((name for name, preset in PRESETS.items()
                        if max(abs(a - b) for a, b in zip(pad, preset)) < 1e-6), None)
        path = None if emotion is None else self._run.emotion_policy(emotion)
        if path is None:
            return None
        if emotion not in self._emotion_policies:
            run = policy_run.load_run_file(path)
            if not policy_run.same_character(run, self._run):
                return None
            self._emotion_policies[emotion] = policy_run.load_policy(run)[0]
            if not run.takes_over_state:
                self._start_fresh.add(emotion)
        return emotion, self._emotion_policies[emotion]

    def _drive(self, emotion: str | None, policy) -> None:
        """Have ``policy`` (``emotion``'s, or the run's own for None) drive from the next
        :data:`SWITCH_PHASE`; nothing when it already does."""
        if self._pending is None and emotion == self.emotion_policy:
            return
        self._pending = None if emotion == self.emotion_policy else (emotion, policy)

    def _switch_at_phase(self) -> None:
        if self._pending is None:
            return
        phase = self.character.phase
        last, self._last_phase = self._last_phase, phase
        if last is None or not (last < SWITCH_PHASE <= phase
                                or (phase < last and (SWITCH_PHASE <= phase or last < SWITCH_PHASE))):
            return
        emotion, policy = self._pending
        self._pending = None
        # The character carries its state over to a policy whose run file does not say it
        # cannot ("takes_over_state": false: an emotion policy trained on another gait, or
        # our walk, which falls when it takes over the tired walk's state, docs/app.md);
        # otherwise that policy starts from its reference state where the character is.
        carry = (emotion not in self._start_fresh if emotion is not None
                 else self._run.takes_over_state)
        self.character.switch_policy(policy, SWITCH_FADE_SECONDS if carry else 0.0,
                                     carry_state=carry)
        self.emotion_policy = emotion
        self._last_phase = None
        self._reference_motion = self.character.reference
        if self.reference is not None:
            self.reference.controller = KinematicController(self.character.reference)

    def show(self) -> tuple[Motion, Motion | None]:
        """The main and reference poses (one frame each; the reference's before its offset,
        None when not shown); the reference is posed in the display client."""
        pose = self.character.pose_state().to_motion()
        reference = None if self.reference is None else self.reference.show(self.character.time)
        return pose, reference

    def roots(self, pose: Motion, reference: Motion | None) -> np.ndarray:
        """(K, 3) world root positions, metres, of the K shown characters, main first."""
        return world_roots(pose, self.reference, reference)

    def close(self) -> None:
        """Close the per-frame synthesizer and the character (its environment, for Spacetime)."""
        if self.frames is not None:
            self.frames.synthesizer.close()
        self.character.close()

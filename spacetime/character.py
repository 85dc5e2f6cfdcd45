"""A Spacetime Bounds policy as a stepping character (thesis §4.4.1, §5.7.3).

:class:`SpacetimeCharacter` offers the interface of
:class:`eemc.sim.policy_character.PolicyCharacter` -- ``reset(start_time)``,
``control_step(edit_targets=None) -> bool``, ``pose_state()``, ``time``,
``elapsed``, ``fell``, ``reference``, ``client``, ``close()`` -- so that
:func:`eemc.sim.policy_character.run_episode`, per-frame emotion synthesis
(:mod:`eemc.sim.policy_emotion`) and the application (:mod:`eemc.app.engine`) drive
both policy formats alike.

The physics runs in the policy's own :class:`spacetime.env.SpacetimeEnv`: test
mode (the episode fails when a link outside the contact file touches the
ground, checked every sub-step), its own DIRECT PyBullet client, no time limit
(the caller decides how long to run).  The PD targets a step applies are the
policy's action plus the feed-forward reference, passed through
``edit_targets`` first (:meth:`spacetime.env.SpacetimeEnv.step`).  With a
``display_client`` a green kinematic copy of the simulated character is posed
there after every reset and step: the application's PyBullet window, or a play
window with the orange reference beside it.

Units: seconds, metres, radians; conventions of :mod:`eemc.rotations`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eemc import rotations as rot
from eemc.errors import InputError
from eemc.motion import Motion, load_motion
from eemc.sim import physics_character as pc
from eemc.sim import scene
from spacetime.checkpoints import PolicySnapshot
from spacetime.env import (ACTION_LIMIT, CONTROL_HZ, ReferenceClip, SpacetimeEnv,
                           io_observation, io_targets, reference_motion_path)
from spacetime.runner import run_environment


@dataclass(frozen=True, eq=False)
class SpacetimePolicy:
    """A loaded ``spacetime_ppo`` policy with the environment it was trained in."""

    snapshot: PolicySnapshot
    env_args: dict
    """The environment's keyword arguments (the checkpoint's, updated by the run file's)."""
    with_ffc: bool
    """Whether the PD target is the feed-forward reference plus the action (thesis §3.2)."""
    reference: Motion
    """The motion the policy imitates."""

    def character(self, display_client: int | None = None) -> "SpacetimeCharacter":
        """A new character, with its own environment (:class:`SpacetimeCharacter`)."""
        return SpacetimeCharacter(self, display_client)


def load_spacetime_policy(run) -> SpacetimePolicy:
    """The policy of a ``spacetime_ppo`` run file (an :class:`eemc.sim.policy_run.RunFile`).

    Raises:
        InputError: an unreadable checkpoint, a bad environment argument, a missing
            or malformed reference motion.
    """
    snapshot, env_args, with_ffc = run_environment(run)
    path = reference_motion_path(env_args.get("task", "walk"), env_args.get("model", "humanoid3d"),
                                 env_args.get("motion"))
    if not path.is_file():
        raise InputError("the reference motion of the policy was not found", path)
    return SpacetimePolicy(snapshot, env_args, with_ffc, load_motion(path))


class SpacetimeCharacter:
    """A Spacetime Bounds policy stepping its environment (see the module docstring).

    Args:
        policy: from :func:`load_spacetime_policy`.
        display_client: a PyBullet client to show the simulated character in (green,
            kinematic); None shows nothing.
    """

    def __init__(self, policy: SpacetimePolicy, display_client: int | None = None):
        self.policy = policy
        self.env = _test_env(policy)
        self.reference: Motion = self.env.clip.motion
        self.display_client = display_client
        self.display_body = (None if display_client is None
                             else scene.load_character(display_client, scene.GREEN))
        self.client = self.env.client if display_client is None else display_client
        """Where the character is seen (the camera of a play window follows it there)."""
        self.fell = False
        self.num_steps = 0
        self._observation: np.ndarray | None = None
        self._fade: _PolicyFade | None = None
        self.reset(0.0)

    @property
    def elapsed(self) -> float:
        """Simulated seconds since :meth:`reset`: control steps / 30 Hz (as the runner counts)."""
        return self.num_steps / CONTROL_HZ

    @property
    def time(self) -> float:
        """Reference time, seconds: the start time plus :attr:`elapsed`."""
        return self.env.time

    def reset(self, start_time: float) -> None:
        """Start an episode in the reference's pose and velocities at ``start_time`` seconds."""
        phase = float(start_time) / self.env.clip.duration
        self._observation, _ = self.env.reset(options={"phase": phase, "mode": "test"})
        self.num_steps = 0
        self.fell = False
        self._fade = None
        self._show()

    @property
    def phase(self) -> float:
        """Where in its reference's cycle the character is, [0, 1)."""
        return float(self.env.clip.phase(self.env.time))

    def switch_policy(self, policy: SpacetimePolicy, fade_seconds: float = 0.5,
                      carry_state: bool = True) -> None:
        """Drive the character with ``policy`` from now on, without stopping it: the
        simulated state (pose and velocities) is carried into the new policy's environment
        at the same phase of its reference (a sad walk's cycle is longer: the same point of
        the step, not the same second), and over ``fade_seconds`` the PD targets cross-fade
        from the old policy's to the new one's (smoothstep; the old policy keeps reading
        the character on its own reference clock meanwhile).  Used to switch between a
        walk and its emotion policies (``emotion_policies`` of a run file).

        ``carry_state`` False: the new policy starts from its own reference's pose and
        velocities at that phase instead (a reference state, as an episode starts), moved
        and turned to where the character stands and heads: the pose jumps, but a policy
        that cannot take over another gait's state does not fall."""
        phase = self.env.clip.phase(self.env.time)
        state = self.env.simulated_pose()
        env = _test_env(policy)
        try:
            env.reset(options={"phase": phase, "mode": "test"})
            observation = env.place(state if carry_state else
                                    pc.moved_to(env.simulated_pose(), state))
        except BaseException:
            env.close()
            raise
        old = _PolicyFade(self.policy, self.env.clip, self.env.time, self.elapsed,
                          max(float(fade_seconds), 0.0), self.env.use_global_root_ori,
                          self.env.condition, self.env.io, self.env.offset)
        self.env.close()
        self.env, self.policy, self.reference = env, policy, env.clip.motion
        self._observation = observation
        self._fade = old if old.seconds > 0.0 and not self.fell else None
        self._show()

    def control_step(self, edit_targets=None) -> bool:
        """One policy decision and its sub-steps; False once the character has fallen.

        ``edit_targets`` maps the PD targets (joint quaternions (8, 4), hinge angles
        (4,) radians) to the targets actually used, as for
        :meth:`eemc.sim.policy_character.PolicyCharacter.control_step`.
        """
        if self.fell:
            return False
        action = self.policy.snapshot.act(self._observation)[0].astype(np.float32)
        edit = edit_targets
        fade = self._fade
        if fade is not None:
            weight = float(rot.smoothstep((self.elapsed - fade.start) / fade.seconds))
            if weight >= 1.0:
                self._fade = None
            else:
                edit = fade.blend(self.env.character.link_states(), weight, edit_targets)
        self._observation, _, terminated, _, _ = self.env.step(action, edit_targets=edit)
        self.num_steps += 1
        self._show()
        if terminated:
            self.fell = True
            return False
        return True

    def pose_state(self) -> pc.PoseState:
        """The simulated character's pose and velocities now."""
        return self.env.simulated_pose()

    def close(self) -> None:
        """Close the environment's PyBullet client (the display client is the caller's)."""
        self.env.close()

    def _show(self) -> None:
        if self.display_body is not None:
            scene.set_pose(self.display_client, self.display_body,
                           self.env.simulated_pose().to_motion(), 0)


def _test_env(policy: SpacetimePolicy) -> SpacetimeEnv:
    """The policy's environment in test mode, on its reference, with no time limit."""
    env_args = dict(policy.env_args)
    env_args["motion"] = policy.reference
    with scene.native_stdout_silenced():  # PyBullet printf()s on connect: keep stdout clean
        return SpacetimeEnv(**env_args, with_ffc=policy.with_ffc, mode="test",
                            enable_draw=False, max_episode_seconds=math.inf)


@dataclass(eq=False)
class _PolicyFade:
    """The policy a switch fades from (:meth:`SpacetimeCharacter.switch_policy`): it goes
    on reading the character on its own reference clock, and its PD targets are blended
    into the new policy's."""

    policy: SpacetimePolicy
    clip: ReferenceClip
    time: float
    """Its reference clock, seconds (one control step further after every :meth:`blend`)."""
    start: float
    """The character's elapsed seconds at the switch."""
    seconds: float
    global_root: bool
    condition: np.ndarray | None = None
    """Its PAD, for a conditioned policy (appended to its observation)."""
    io: str = "spacetime"
    """Its environment's state and action layout (:data:`spacetime.env.IO_LAYOUTS`)."""
    offset: object = None
    """Its environment's DeepMimic target offset (``SpacetimeEnv.offset``), or None."""

    def blend(self, links, weight: float, edit_targets=None):
        """An ``edit_targets`` for :meth:`SpacetimeEnv.step`: the old policy's PD targets for
        the character's ``links`` now, slerped towards the new policy's by ``weight``, then
        ``edit_targets`` (the caller's own edit) if given."""
        observation = io_observation(self.io, self.clip.phase(self.time), links, self.global_root,
                                     self.condition)
        action = np.clip(self.policy.snapshot.act(observation)[0].astype(np.float64),
                         -ACTION_LIMIT, ACTION_LIMIT)
        old_quaternions, old_hinges = io_targets(
            self.io, action, self.clip.feed_forward(self.time) if self.policy.with_ffc else None,
            self.offset, self.clip.phase(self.time))
        self.time += 1.0 / CONTROL_HZ

        def blended(quaternions, hinges):
            quaternions = rot.slerp(old_quaternions, quaternions,
                                    np.full(quaternions.shape[:-1], weight))
            hinges = old_hinges + (np.asarray(hinges) - old_hinges) * weight
            return (quaternions, hinges) if edit_targets is None else edit_targets(quaternions, hinges)

        return blended

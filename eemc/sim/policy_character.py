"""The policy character: a simulated humanoid3d driven by a learned policy (thesis §4.4.1, §5.7.3).

A :class:`PolicyCharacter` ties a :class:`~eemc.sim.deepmimic_policy.DeepMimicPolicy`
to a :class:`~eemc.sim.physics_character.PhysicsCharacter` in a PyBullet
scene and runs DeepMimic's control loop: every control step (1/30 s) it reads
the character's state, asks the policy for stable-PD targets and simulates
8 steps at 240 Hz, checking for a fall after each.  Episodes start with
reference state initialisation (RSI): the character is put in the reference
motion's pose and velocities at a start time drawn from the seed.

:func:`run_episode` runs one episode headless or in a window (the green
policy character with the orange kinematic reference beside it) and returns
what happened plus the simulated motion sampled at 30 Hz.

Units: seconds, metres, radians; conventions of :mod:`eemc.rotations`.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.motion import Motion
from eemc.sim import physics_character as pc
from eemc.sim import scene
from eemc.blas import single_threaded_blas
from eemc.sim.deepmimic_policy import DeepMimicPolicy, phase

REFERENCE_SPACING = 1.0
"""Metres between the policy character and the kinematic reference in the window."""


def start_time_for_seed(seed: int, cycle_duration: float) -> float:
    """RSI start time, seconds in [0, cycle_duration), drawn from ``seed``."""
    return float(np.random.default_rng(seed).uniform(0.0, cycle_duration))


class PolicyCharacter:
    """A physics character, its policy and its reference motion in one PyBullet scene.

    Args:
        client, ground: a scene from :func:`scene.connect` and :func:`scene.load_ground`
            (this constructor applies :func:`physics_character.configure_world`).
        policy: maps the character's state to PD targets.
        reference: the motion the policy imitates (RSI poses, the error measure).
        self_collision: whether the character's links collide with each other.
        fall_contact_links: link indices whose ground contact ends the episode.
    """

    def __init__(self, client: int, ground: int, policy: DeepMimicPolicy, reference: Motion,
                 self_collision: bool = pc.SELF_COLLISION,
                 fall_contact_links: frozenset[int] = pc.FALL_CONTACT_LINKS):
        pc.configure_world(client, ground)
        self.client = client
        self.ground = ground
        self.policy = policy
        self.reference = reference
        self.fall_contact_links = frozenset(fall_contact_links)
        self.character = pc.PhysicsCharacter(client, scene.GREEN, self_collision=self_collision)
        self.start_time = 0.0
        self.num_steps = 0
        self.fell = False
        self.clock_rate = 1.0
        """How fast the reference clock (the policy's phase) runs against simulated time:
        an edit's tempo (:class:`eemc.sim.policy_emotion.FrameEditor` sets it)."""
        self._reference_elapsed = 0.0
        self._fade: _PolicyFade | None = None

    @property
    def elapsed(self) -> float:
        """Simulated seconds since :meth:`reset`."""
        return self.num_steps * pc.SIM_TIME_STEP

    @property
    def time(self) -> float:
        """Reference time, seconds: the start time plus the reference clock's run since
        :meth:`reset` (:attr:`elapsed` times :attr:`clock_rate`, integrated)."""
        return self.start_time + self._reference_elapsed

    @property
    def phase(self) -> float:
        """Where in its reference's cycle the character is, [0, 1)."""
        return phase(self.time, self.policy.cycle_duration)

    def reset(self, start_time: float) -> None:
        """Start an episode in the reference's pose and velocities at ``start_time`` seconds."""
        self.character.reset(pc.reference_state(self.reference, start_time))
        self.start_time = float(start_time)
        self.num_steps = 0
        self.fell = False
        self.clock_rate = 1.0
        self._reference_elapsed = 0.0
        self._fade = None

    def switch_policy(self, policy: DeepMimicPolicy, fade_seconds: float = 0.5,
                      carry_state: bool = True) -> None:
        """Drive the character with ``policy`` (one with its ``reference``) from now on,
        without stopping it: the reference clock jumps to the same phase of the new
        reference (the same point of the step), and over ``fade_seconds`` the PD targets
        cross-fade from the old policy's (on its own clock) to the new one's (smoothstep).
        ``carry_state`` False: the character is put in the new reference's pose and
        velocities at that phase, moved and turned to where it stands, with no fade (as
        :meth:`spacetime.character.SpacetimeCharacter.switch_policy`).

        Raises:
            ValueError: ``policy`` has no reference motion.
        """
        if policy.reference is None:
            raise ValueError("a policy to switch to needs its reference motion")
        start = self.phase * policy.reference.duration
        fade = _PolicyFade(self.policy, self.time, self.elapsed, max(float(fade_seconds), 0.0))
        if not carry_state:
            state = pc.reference_state(policy.reference, start)
            self.character.reset(pc.moved_to(state, self.character.pose_state()))
        self.policy, self.reference = policy, policy.reference
        self.start_time, self._reference_elapsed = start, 0.0
        self._fade = fade if carry_state and fade.seconds > 0.0 and not self.fell else None

    def control_step(self, edit_targets=None) -> bool:
        """One policy decision and up to 8 simulation steps; False once the character has fallen.

        ``edit_targets``, if given, maps the policy's PD targets (joint quaternions
        (8, 4), hinge angles (4,) radians) to the targets actually used: the
        application's per-frame motion synthesis (thesis §4.3.2) edits them there.
        """
        if self.fell:
            return False
        # The state is read at the time the step starts, as in pybullet's port.
        links = self.character.link_states()
        targets = self.policy.act(self.time, links)
        if self._fade is not None:
            weight = float(rot.smoothstep((self.elapsed - self._fade.start) / self._fade.seconds))
            if weight >= 1.0:
                self._fade = None
            else:
                targets = self._fade.blend(links, targets, weight, self.clock_rate)
        if edit_targets is not None:
            targets = edit_targets(*targets)
        self.character.set_pd_targets(*targets)
        for _ in range(pc.SUBSTEPS_PER_CONTROL):
            self.character.step()
            self.num_steps += 1
            self._reference_elapsed += pc.SIM_TIME_STEP * self.clock_rate
            if not self.character.ground_contacts(self.ground).isdisjoint(self.fall_contact_links):
                self.fell = True
                return False
        return True

    def pose_state(self) -> pc.PoseState:
        """The simulated character's pose and velocities now."""
        return self.character.pose_state()

    def close(self) -> None:
        """Nothing to release: the scene (client) belongs to the caller."""


@dataclass(eq=False)
class _PolicyFade:
    """The policy a switch fades from (:meth:`PolicyCharacter.switch_policy`): it goes on
    reading the character on its own reference clock, its targets blended into the new
    policy's."""

    policy: DeepMimicPolicy
    time: float
    """Its reference clock, seconds (one control step further after every :meth:`blend`)."""
    start: float
    """The character's elapsed seconds at the switch."""
    seconds: float

    def blend(self, links, targets, weight: float, clock_rate: float):
        """The new policy's ``targets`` (joint quaternions (8, 4), hinge angles (4,)) with
        the old policy's for ``links`` slerped in by ``1 - weight``."""
        old_quaternions, old_hinges = self.policy.act(self.time, links)
        self.time += pc.SUBSTEPS_PER_CONTROL * pc.SIM_TIME_STEP * clock_rate
        quaternions, hinges = targets
        quaternions = rot.slerp(old_quaternions, quaternions, np.full(quaternions.shape[:-1], weight))
        return quaternions, old_hinges + (np.asarray(hinges) - old_hinges) * weight


# ------------------------------------------------------------------ episodes
@dataclass(frozen=True)
class EpisodeSummary:
    """What one episode did; ``to_dict`` gives the ``--json`` object's fields."""

    mode: str
    """"gui" or "headless"."""
    seed: int
    start_time: float
    """RSI start time in the reference, seconds."""
    seconds: float
    """Episode length asked for, seconds."""
    survived_seconds: float
    """Simulated seconds until the fall or the end of the episode."""
    fell: bool
    """A link other than the feet touched the ground."""
    distance_m: float
    """Horizontal root displacement from the start to the end, metres."""
    root_speed_mps: float
    """distance_m / survived_seconds."""
    reference_speed_mps: float
    """Horizontal root speed of the reference motion over one cycle."""
    mean_joint_error_rad: float
    """Mean rotation angle between the simulated and the reference joints at the same
    reference time, over the 12 moving joints and the 30 Hz frames."""
    root_tilt_deg: float
    """Median angle, degrees, between the simulated root's up axis and the vertical: how far
    the pelvis leans or rolls (a policy that balances by swaying rolls it at every step)."""
    reference_root_tilt_deg: float
    """The same of the reference at the same reference times."""
    control_steps: int
    wall_seconds: float
    """Wall-clock time of the simulation loop (loading excluded)."""
    real_time_factor: float
    """survived_seconds / wall_seconds (about 1 in a window, paced by the clock)."""

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class EpisodeResult:
    summary: EpisodeSummary
    motion: Motion
    """The simulated character at 30 Hz (every control step), non-looping."""
    danger: str | None = None
    """Why ``run_episode``'s ``danger`` check ended the episode early, if it did."""


def joint_errors(simulated: Motion, reference: Motion) -> np.ndarray:
    """Per-frame, per-joint rotation errors (F, 12), radians, in ``MOTION_JOINTS`` order.

    Spherical joints: the angle of the relative rotation; hinges: |angle difference|.
    Both motions must have the same number of frames.
    """
    errors = np.empty((simulated.num_frames, len(hum.MOTION_JOINTS)))
    for column, name in enumerate(hum.MOTION_JOINTS):
        if name in hum.HINGE_INDEX:
            i = hum.HINGE_INDEX[name]
            errors[:, column] = np.abs(simulated.hinge_angles[:, i] - reference.hinge_angles[:, i])
        else:
            i = hum.SPHERICAL_INDEX[name]
            errors[:, column] = rot.angle_between(simulated.joint_quaternions[:, i],
                                                  reference.joint_quaternions[:, i])
    return errors


def root_tilt_degrees(motion: Motion) -> float:
    """Median angle, degrees, between the root's up axis and the world's (Y up) over the frames."""
    up = rot.rotate(motion.root_rotations, rot.UP)
    return float(np.degrees(np.median(np.arccos(np.clip(up[:, 1], -1.0, 1.0)))))


def sample_times(motion: Motion, times: np.ndarray) -> Motion:
    """``motion`` at increasing ``times`` (N,) seconds that may span several loops.

    :meth:`Motion.sample` checks that the gaps between the *wrapped* times are
    positive, which fails as soon as the times cross a loop boundary; sampling
    one loop at a time keeps each call's times increasing.
    """
    times = np.asarray(times, dtype=float)
    if not motion.loop or motion.duration <= 0:
        return motion.sample(times)
    cycles = np.floor(times / motion.duration)
    parts = [motion.sample(times[cycles == c]) for c in np.unique(cycles)]
    return Motion(
        frame_durations=np.append(np.diff(times), 0.0),
        root_positions=np.concatenate([p.root_positions for p in parts]),
        root_rotations=np.concatenate([p.root_rotations for p in parts]),
        joint_quaternions=np.concatenate([p.joint_quaternions for p in parts]),
        hinge_angles=np.concatenate([p.hinge_angles for p in parts]),
        loop=False,
    )


def run_episode(character: PolicyCharacter, *, seconds: float, seed: int, gui: bool = False,
                reference_body: int | None = None, edit_targets=None,
                danger=None) -> EpisodeResult:
    """Run one episode of at most ``seconds`` simulated seconds from the seed's RSI start.

    In a window (``gui``) the loop is paced by the wall clock, the camera
    follows the character and ``reference_body`` (a kinematic character) shows
    the reference motion beside it; it stops early when the window is closed.

    ``character`` is a :class:`PolicyCharacter` or anything with its interface
    (``reset``, ``control_step``, ``pose_state``, ``time``, ``elapsed``, ``fell``,
    ``reference``, ``client``; e.g. :class:`spacetime.character.SpacetimeCharacter`).
    ``edit_targets`` is passed to every :meth:`PolicyCharacter.control_step`.
    ``danger(character) -> str | None``, if given, is asked after every control
    step; a reason (a string) ends the episode there and is the result's ``danger``.
    """
    if not seconds > 0:
        raise InputError(f"--seconds must be positive for a policy run, got {seconds}")
    pb = scene.import_pybullet()
    start_time = start_time_for_seed(seed, character.reference.duration)
    character.reset(start_time)
    num_control = int(math.floor(seconds * pc.CONTROL_HZ + 1e-9))
    frames = [character.pose_state()]
    camera = offset = None
    if gui:
        from eemc.sim.camera import FollowCamera, left_of

        camera = FollowCamera()
        offset = left_of(character.reference, REFERENCE_SPACING)
    wall_start = time.perf_counter()
    stopped: list[str] = []
    try:
        with single_threaded_blas():
            _loop(pb, character, num_control, frames, gui, camera, reference_body, offset,
                  wall_start, edit_targets, danger, stopped)
    except pb.error:
        if not gui:
            raise
        # the window was closed during a PyBullet call
    except KeyboardInterrupt:
        pass
    wall = time.perf_counter() - wall_start
    times = start_time + np.arange(len(frames)) * pc.CONTROL_TIME_STEP
    simulated = stack_pose_states(frames)
    survived = character.elapsed
    distance = float(np.linalg.norm((simulated.root_positions[-1] - simulated.root_positions[0])[[0, 2]]))
    reference = sample_times(character.reference, times)
    errors = joint_errors(simulated, reference)
    summary = EpisodeSummary(
        mode="gui" if gui else "headless",
        seed=int(seed),
        start_time=start_time,
        seconds=float(seconds),
        survived_seconds=survived,
        fell=character.fell,
        distance_m=distance,
        root_speed_mps=distance / survived if survived > 0 else 0.0,
        reference_speed_mps=_cycle_speed(character.reference),
        mean_joint_error_rad=float(errors.mean()),
        root_tilt_deg=root_tilt_degrees(simulated),
        reference_root_tilt_deg=root_tilt_degrees(reference),
        control_steps=len(frames) - 1,
        wall_seconds=wall,
        real_time_factor=survived / wall if wall > 0 else 0.0,
    )
    return EpisodeResult(summary, simulated, stopped[0] if stopped else None)


def _loop(pb, character: PolicyCharacter, num_control: int, frames: list, gui: bool, camera,
          reference_body: int | None, offset, wall_start: float, edit_targets, danger,
          stopped: list[str]) -> None:
    for step in range(num_control):
        if gui:
            if not pb.isConnected(character.client):
                return
            _show(pb, character, camera, reference_body, offset, frames[-1])
        if not character.control_step(edit_targets):
            return
        frames.append(character.pose_state())
        reason = None if danger is None else danger(character)
        if reason is not None:
            stopped.append(reason)
            return
        if gui:
            time.sleep(max(0.0, wall_start + (step + 1) * pc.CONTROL_TIME_STEP
                           - time.perf_counter()))


def _show(pb, character: PolicyCharacter, camera, reference_body: int | None,
          offset: np.ndarray, pose: pc.PoseState) -> None:
    roots = [pose.root_position]
    if reference_body is not None:
        reference_pose = character.reference.sample([character.time])
        scene.set_pose(character.client, reference_body, reference_pose, 0, offset=offset)
        roots.append(reference_pose.root_positions[0] + offset)
    camera.update(np.array(roots), pose.root_rotation, pc.CONTROL_TIME_STEP)
    yaw, pitch = camera.debug_visualizer_angles()
    pb.resetDebugVisualizerCamera(camera.distance, yaw, pitch, camera.target.tolist(),
                                  physicsClientId=character.client)


def stack_pose_states(frames: list[pc.PoseState]) -> Motion:
    """One non-looping 30 Hz Motion from poses taken one control step apart."""
    durations = np.full(len(frames), pc.CONTROL_TIME_STEP)
    durations[-1] = 0.0
    return Motion(
        frame_durations=durations,
        root_positions=np.array([f.root_position for f in frames]),
        root_rotations=np.array([f.root_rotation for f in frames]),
        joint_quaternions=np.array([f.joint_quaternions for f in frames]),
        hinge_angles=np.array([f.hinge_angles for f in frames]),
        loop=False,
    )


def _cycle_speed(motion: Motion) -> float:
    if motion.duration <= 0:
        return 0.0
    shift = (motion.root_positions[-1] - motion.root_positions[0])[[0, 2]]
    return float(np.linalg.norm(shift) / motion.duration)

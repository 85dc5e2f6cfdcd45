"""The Spacetime Bounds environment: the simulated humanoid3d imitating a reference motion (thesis §3.2, §5.7.3).

A :class:`gymnasium.Env` built on :mod:`eemc.sim.physics_character` (DeepMimic's
gains, torque limits, stable PD, friction, Y-up ground).

Timing
------
Control at :data:`CONTROL_HZ` = 30 Hz.  Simulation at ``sim_hz`` (default
:data:`DEFAULT_SIM_HZ` = 240 Hz, 8 sub-steps per control step), with the
stable-PD targets re-issued before every sub-step.  Why 240 Hz: it is the rate
pybullet's DeepMimic port simulates this character with these gains (stable PD
stays stable at it), and it samples 2.2 times faster than Spacetime Bounds'
600 Hz on this machine (``benchmarks/ppo_throughput.py``); ``sim_hz`` accepts
any multiple of 30 from 240 to 600.

Observation (197 float32, Spacetime Bounds' ``build_state``)
-------------------------------------------------------------
``[0]`` phase in [0, 1) (reference time / cycle duration, wrapped); ``[1]``
root height, metres; then for each of the 15 links (``humanoid.LINK_NAMES``)
its centre of mass relative to the root (3, metres) and orientation (4,
quaternion x, y, z, w with w >= 0) in the heading frame; then each link's
linear (3, m/s) and angular (3, rad/s) velocity in the heading frame.  With
``use_global_root_ori`` (Spacetime Bounds' default) the root link's
orientation and velocities are in the world frame instead.

Action (28 float32, radians)
----------------------------
Joint-target offsets in exponential map, joints in ``humanoid.MOTION_JOINTS``
order: 3 numbers per spherical joint, 1 per hinge.  The stable-PD target of a
spherical joint is ``exp(e_ref(phase) + a)`` and of a hinge ``theta_ref(phase) + a``,
where ``e_ref``/``theta_ref`` is the feed-forward controller (FFC): the
reference's joint angles (exponential maps) at its key frames, interpolated
linearly by phase.  The policy is the feedback controller (FBC).
``with_ffc=False`` removes the reference term (the action is the whole target).
Actions are clipped to [-pi, pi].

``io="deepmimic"`` gives the environment a DeepMimic policy's state and action instead
(:mod:`eemc.sim.deepmimic_policy`: 197 numbers with the link rotations as w, x, y, z and
the root in the heading frame; 36 numbers, an angle and an axis per spherical joint, the
whole PD target with no FFC), so a DeepMimic policy trained by others can be trained on
further here (a warm start, :mod:`spacetime.deepmimic_warm_start`) and played again as a
DeepMimic policy.  It needs ``with_ffc=False`` and the default ``use_global_root_ori``
has no effect on it.  ``offset_from`` (a task, e.g. "walk": the reference the DeepMimic
policy was trained on) is its feed-forward term: every target is moved by how this
environment's reference differs from that one at the same phase
(:class:`eemc.sim.deepmimic_policy.TargetOffset`), so the policy starts out walking this
reference's poses and learns the feedback that keeps them upright.
``step(action, edit_targets=f)`` passes those targets (joint quaternions
(8, 4), hinge angles (4,) radians) through ``f`` before the character gets
them: per-frame emotion synthesis edits the simulated character's PD targets
there (thesis §4.3.2; :mod:`eemc.sim.policy_emotion`).

Reward, termination, modes
--------------------------
Binary survival reward: 1 per control step, 0 on the step that fails.  With
``tracking`` (a mapping: weight, scale, links) a surviving step earns
``(1 - w) + w · exp(-k · mean θ² - k_h · Δh²)`` instead, θ the tracked links' tilt
from the reference's and Δh the root's height above its (:mod:`spacetime.tracking`).
``mode="train"``: the episode terminates when the state leaves the spacetime
bounds (:mod:`spacetime.bounds`; without ``use_spacetime_bounds``, when a
link not in the contact file touches the ground, DeepMimic's early
termination).  ``mode="test"``: bounds off; the episode terminates when a
link not in the contact file touches the ground (checked every sub-step), as
Spacetime Bounds tests.  Both modes truncate after ``max_episode_seconds``
(20 s) and, for non-looping references, at the end of the reference.

Reset: reference state initialisation (pose and velocities of the reference at
the start phase; lifted clear of the ground if a foot would penetrate it).
The start phase is uniform, or in training mode drawn per segment from the
weights given to :meth:`SpacetimeEnv.set_start_phase_weights` (importance
sampling), or set with ``reset(options={"phase": p})``.  ``reset(options={"mode": "test"})`` switches
the mode (it stays until changed).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import gymnasium
import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.motion import Motion, load_motion
from eemc.sim import deepmimic_policy as dmp
from eemc.sim import physics_character as pc
from eemc.sim import scene
from spacetime import bounds as stb
from spacetime import conditioning as stc
from spacetime import tracking as stt

CONTROL_HZ = 30
DEFAULT_SIM_HZ = 240
MAX_EPISODE_SECONDS = 20.0
OBS_SIZE = 1 + 1 + hum.NUM_LINKS * 7 + hum.NUM_LINKS * 6
ACTION_SIZE = 3 * hum.NUM_SPHERICAL + hum.NUM_HINGE
ACTION_LIMIT = math.pi
"""Actions are clipped to ±this, radians."""
MODES = ("train", "test")
IO_LAYOUTS = ("spacetime", "deepmimic")
"""``io``: whose state and action the environment speaks (module docstring)."""

PROJECT_ROOT = Path(__file__).resolve().parents[1]

# Where each joint's numbers sit in the 28-number action (MOTION_JOINTS order).
_ACTION_SLICES: dict[str, slice] = {}
_offset = 0
for _name in hum.MOTION_JOINTS:
    _width = 1 if _name in hum.HINGE_INDEX else 3
    _ACTION_SLICES[_name] = slice(_offset, _offset + _width)
    _offset += _width
SPHERICAL_ACTION_INDEX = np.concatenate(
    [np.arange(_ACTION_SLICES[n].start, _ACTION_SLICES[n].stop) for n in hum.SPHERICAL_JOINTS])
"""(24,) action indices of the spherical joints' exponential maps, SPHERICAL_JOINTS order."""
HINGE_ACTION_INDEX = np.array([_ACTION_SLICES[n].start for n in hum.HINGE_JOINTS])
"""(4,) action indices of the hinge angles, HINGE_JOINTS order."""
del _offset, _name, _width


def resolve_data_path(path: str | os.PathLike) -> Path:
    """A data file path as given, or relative to the project root (how run files name them)."""
    path = Path(path)
    if path.is_absolute() or path.exists():
        return path
    return PROJECT_ROOT / path


def motion_file_for(task: str, model: str = "humanoid3d") -> Path:
    """The reference motion of a task, named ``{model}_{task}.txt`` (thesis §5.7.3).

    Looked up in the project's ``data/motions/`` first, then pybullet_data's.
    """
    import pybullet_data

    name = f"{model}_{task}.txt"
    for folder in (PROJECT_ROOT / "data" / "motions",
                   Path(pybullet_data.getDataPath()) / "data" / "motions"):
        if (folder / name).is_file():
            return folder / name
    raise InputError(f"no reference motion {name} in data/motions/ or pybullet_data", name)


def reference_motion_path(task: str = "walk", model: str = "humanoid3d",
                          motion: str | os.PathLike | None = None) -> Path:
    """The reference motion file an environment with these arguments imitates:
    ``motion`` if given (:func:`resolve_data_path`), else the task's (:func:`motion_file_for`)."""
    return resolve_data_path(motion) if motion is not None else motion_file_for(task, model)


def contact_file_for(contact: str, model: str = "humanoid3d") -> Path:
    """The allowed-contact file of a contact set name, ``data/contacts/{model}_{contact}.txt``."""
    path = Path(contact)
    if path.suffix == ".txt":
        return resolve_data_path(path)
    return PROJECT_ROOT / "data" / "contacts" / f"{model}_{contact}.txt"


def action_to_targets(action: np.ndarray, feed_forward: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """PD targets from an action (28,): joint quaternions (8, 4) and hinge angles (4,).

    ``feed_forward`` (28,) is the FFC term (reference exponential maps and hinge
    angles); None means no FFC.
    """
    total = np.asarray(action, dtype=np.float64)
    if feed_forward is not None:
        total = total + feed_forward
    quaternions = rot.from_exp_map(total[SPHERICAL_ACTION_INDEX].reshape(hum.NUM_SPHERICAL, 3))
    return quaternions, total[HINGE_ACTION_INDEX]


def yaw_inverse_matrix(heading: float) -> np.ndarray:
    """(3, 3) rotation by ``-heading`` about +Y: world vectors (as rows, ``v @ M.T``) into the heading frame.

    The same rotation as ``rotations.from_axis_angle(UP, -heading)``, as a matrix:
    one small matmul is much cheaper than quaternion rotation of a few vectors.
    """
    c, s = math.cos(heading), math.sin(heading)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def build_observation(phase: float, links: pc.LinkStates, global_root: bool,
                      condition: np.ndarray | None = None) -> np.ndarray:
    """The 197-number state (layout in the module docstring) from PyBullet link states,
    followed by ``condition`` (a conditioned policy's PAD, 3 numbers) where given."""
    heading = stb.heading_of(links.base_rotation)
    to_heading_t = yaw_inverse_matrix(heading).T
    positions = (links.com_positions - links.base_position) @ to_heading_t
    rotations = rot.normalize(rot.multiply(rot.from_axis_angle(rot.UP, -heading), links.com_rotations))
    linear = links.linear_velocities @ to_heading_t
    angular = links.angular_velocities @ to_heading_t
    if global_root:
        rotations[0] = rot.normalize(links.com_rotations[0])
        linear[0] = links.linear_velocities[0]
        angular[0] = links.angular_velocities[0]
    return np.concatenate([
        [phase, links.base_position[1]],
        np.concatenate([positions, rotations], axis=1).ravel(),
        np.concatenate([linear, angular], axis=1).ravel(),
        () if condition is None else condition,
    ]).astype(np.float32)


def io_observation(io: str, phase: float, links: pc.LinkStates, global_root: bool,
                   condition: np.ndarray | None = None) -> np.ndarray:
    """The observation (float32) an environment with ``io`` (:data:`IO_LAYOUTS`) gives:
    :func:`build_observation`, or a DeepMimic policy's state followed by ``condition``."""
    if io == "deepmimic":
        state = dmp.build_state(phase, links)
        return np.concatenate([state, () if condition is None else condition]).astype(np.float32)
    return build_observation(phase, links, global_root, condition)


def io_targets(io: str, action: np.ndarray, feed_forward: np.ndarray | None,
               offset: "dmp.TargetOffset | None" = None, phase: float = 0.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """PD targets (joint quaternions (8, 4), hinge angles (4,) radians) of an action of an
    environment with ``io``: :func:`action_to_targets`, or a DeepMimic action decoded and
    moved by ``offset`` at ``phase`` where given."""
    if io == "deepmimic":
        targets = dmp.decode_action(action)
        return targets if offset is None else offset.apply(phase, *targets)
    return action_to_targets(action, feed_forward)


REFERENCE_TABLE_HZ = 600
"""Rate at which the reference's bounded quantities are tabulated (interpolated linearly between)."""


class ReferenceClip:
    """The reference motion as the environment needs it: FFC table, bounded quantities, phase.

    Forward kinematics of the reference at every control step would cost more
    than the physics, so the quantities the bounds compare (root, joint
    rotations, centre of mass, end effectors) are tabulated once at
    :data:`REFERENCE_TABLE_HZ` over one pass of the clip and interpolated
    (positions linearly, quaternions by normalised lerp; at 600 Hz the error
    is far below a millimetre, against bounds of 0.2 m and more).
    """

    def __init__(self, motion: Motion):
        if motion.num_frames < 2 or motion.duration <= 0:
            raise ValueError("a reference motion needs at least two frames and a positive duration")
        self.motion = motion
        self.duration = motion.duration
        self.loop = motion.loop
        table = np.zeros((motion.num_frames, ACTION_SIZE))
        table[:, SPHERICAL_ACTION_INDEX] = rot.to_exp_map(motion.joint_quaternions).reshape(
            motion.num_frames, -1)
        table[:, HINGE_ACTION_INDEX] = motion.hinge_angles
        self._ffc_table = table
        num = int(math.ceil(self.duration * REFERENCE_TABLE_HZ)) + 1
        self._table_times = np.linspace(0.0, self.duration, num)
        dense = motion.replace(loop=False).sample(self._table_times)
        positions, orientations = hum.forward_kinematics(
            dense.root_positions, dense.root_rotations, dense.joint_quaternions, dense.hinge_angles)
        coms = positions + rot.rotate(orientations, hum.link_mass_centres())
        self._root_positions = dense.root_positions
        self._root_rotations = _sign_continuous(dense.root_rotations)
        self._joint_quaternions = _sign_continuous(dense.joint_quaternions)
        self._hinge_angles = dense.hinge_angles
        self._coms = stb.centre_of_mass(coms)
        self._end_effectors = positions[:, stb.END_EFFECTOR_LINKS]
        self._link_up_axes = stt.up_axes(orientations)
        shift = motion.root_positions[-1] - motion.root_positions[0]
        shift[1] = 0.0
        self.cycle_shift = shift
        """(3,) metres the root advances per cycle of a looping clip."""

    def local_time(self, time: float) -> float:
        """Seconds into the clip: wrapped for looping clips, clamped otherwise."""
        if self.loop:
            return float(time - math.floor(time / self.duration) * self.duration)
        return float(np.clip(time, 0.0, self.duration))

    def cycles(self, time: float) -> int:
        """Completed cycles of a looping clip at ``time`` (0 for non-looping clips)."""
        return int(math.floor(time / self.duration)) if self.loop else 0

    def phase(self, time: float) -> float:
        """Phase in [0, 1) (1.0 at the end of a non-looping clip)."""
        return self.local_time(time) / self.duration if not self.loop else (time / self.duration) % 1.0

    def feed_forward(self, time: float) -> np.ndarray:
        """(28,) FFC: key-frame exponential maps / hinge angles interpolated linearly in time."""
        local = self.local_time(time)
        times = self.motion.frame_times
        index = int(np.clip(np.searchsorted(times, local, side="right") - 1, 0, len(times) - 2))
        frac = (local - times[index]) / (times[index + 1] - times[index])
        return (1.0 - frac) * self._ffc_table[index] + frac * self._ffc_table[index + 1]

    def pose(self, time: float) -> Motion:
        """The one-frame reference pose at ``time`` (root displaced by completed cycles)."""
        return self.motion.sample(np.array([time]))

    def _table_position(self, time: float) -> tuple[int, float]:
        position = self.local_time(time) / self.duration * (len(self._table_times) - 1)
        index = min(int(position), len(self._table_times) - 2)
        return index, position - index

    def link_up_axes(self, time: float) -> np.ndarray:
        """(15, 3) unit up axes (+Y) of the reference's links at ``time`` (world frame)."""
        index, frac = self._table_position(time)
        axes = (1.0 - frac) * self._link_up_axes[index] + frac * self._link_up_axes[index + 1]
        return axes / np.linalg.norm(axes, axis=-1, keepdims=True)

    def root_height(self, time: float) -> float:
        """Metres, the reference root's height at ``time``."""
        index, frac = self._table_position(time)
        return float((1.0 - frac) * self._root_positions[index, 1]
                     + frac * self._root_positions[index + 1, 1])

    def bounded_pose(self, time: float) -> stb.BoundedPose:
        """The reference's bounded quantities at ``time`` (world frame, cycles included)."""
        index, frac = self._table_position(time)
        lerp = lambda table: (1.0 - frac) * table[index] + frac * table[index + 1]  # noqa: E731
        shift = self.cycles(time) * self.cycle_shift
        root_rotation = lerp(self._root_rotations)
        joints = lerp(self._joint_quaternions)
        return stb.BoundedPose(
            root_position=lerp(self._root_positions) + shift,
            root_rotation=root_rotation / np.linalg.norm(root_rotation),
            joint_quaternions=joints / np.linalg.norm(joints, axis=-1, keepdims=True),
            hinge_angles=lerp(self._hinge_angles),
            com=lerp(self._coms) + shift,
            end_effectors=lerp(self._end_effectors) + shift)


def _sign_continuous(quaternions: np.ndarray) -> np.ndarray:
    """Quaternions (M, ..., 4) with signs flipped so neighbours are in the same hemisphere (for lerp)."""
    out = np.array(quaternions, dtype=float)
    for i in range(1, out.shape[0]):
        flip = np.sum(out[i] * out[i - 1], axis=-1) < 0
        out[i][flip] *= -1.0
    return out


_SPHERICAL_LINKS = np.array([hum.LINK_INDEX[name] for name in hum.SPHERICAL_JOINTS])
_HINGE_LINKS = np.array([hum.LINK_INDEX[name] for name in hum.HINGE_JOINTS])
_JOINT_LINKS = np.concatenate([_SPHERICAL_LINKS, _HINGE_LINKS])


def simulated_bounded_pose(links: pc.LinkStates) -> stb.BoundedPose:
    """The bounded quantities of the simulated character, from its link states alone.

    Link inertial frames have no rotation in humanoid.urdf, so the link
    orientations PyBullet reports are the link-frame orientations; local joint
    rotations are parent⁻¹ · child (hinges: the angle about +Z), which saves
    reading joint states every step.
    """
    parents = hum.skeleton().parents[_JOINT_LINKS]
    local = rot.multiply(rot.conjugate(links.com_rotations[parents]),
                         links.com_rotations[_JOINT_LINKS])
    quaternions = local[:hum.NUM_SPHERICAL]
    hinge = local[hum.NUM_SPHERICAL:]
    hinges = 2.0 * np.arctan2(hinge[:, 2], hinge[:, 3])
    hinges = (hinges + np.pi) % (2.0 * np.pi) - np.pi
    ee = stb.END_EFFECTOR_LINKS
    frames = links.com_positions[ee] - rot.rotate(links.com_rotations[ee], hum.link_mass_centres()[ee])
    return stb.BoundedPose(links.base_position, links.base_rotation, quaternions, hinges,
                           stb.centre_of_mass(links.com_positions), frames)


class SpacetimeEnv(gymnasium.Env):
    """humanoid3d imitating a reference motion under spacetime bounds (see the module docstring).

    The keyword arguments are Spacetime Bounds' ``env_args`` (thesis Table 5.5,
    Listing 5.3) plus ``with_ffc`` (``model_args``), ``motion`` (a motion file
    overriding ``task``'s), ``sim_hz``, ``max_episode_seconds``, ``mode`` and
    ``tracking`` (:mod:`spacetime.tracking`; None: survival reward alone), ``pad`` (a PAD
    appended to the observation: a conditioned policy played on one reference) and
    ``references`` (a list of {"motion", "pad"}: conditioned training, one drawn per
    episode; :mod:`spacetime.conditioning`), ``io`` (:data:`IO_LAYOUTS`: "deepmimic"
    for a DeepMimic policy's state and action) and ``offset_from`` (with it: the task whose
    reference a DeepMimic policy's targets are moved from, module docstring).
    """

    metadata = {"render_modes": [], "render_fps": CONTROL_HZ}

    def __init__(self, task: str = "walk", model: str = "humanoid3d", engine: str = "pybullet",
                 contact: str = "walk", self_collision: bool = True, enable_draw: bool = False,
                 record_contact: bool = False, record_torques: bool = False,
                 use_global_root_ori: bool = True, heading_vec=(1, 0, 0),
                 use_spacetime_bounds: bool = True, bound: str = "data/bounds/default.txt",
                 rel_root_pos: bool = False, rel_root_ori: bool = False,
                 rel_endeffector: bool = True, with_ffc: bool = True,
                 motion: str | os.PathLike | Motion | None = None,
                 sim_hz: int = DEFAULT_SIM_HZ, max_episode_seconds: float = MAX_EPISODE_SECONDS,
                 mode: str = "train", record_contacts: bool | None = None,
                 tracking: dict | None = None, pad=None, references=None, io: str = "spacetime",
                 offset_from: str | None = None):
        super().__init__()
        if io not in IO_LAYOUTS:
            raise InputError(f"io must be one of {IO_LAYOUTS}, got {io!r}")
        if io == "deepmimic" and with_ffc:
            raise InputError('io "deepmimic" acts with whole PD targets: give with_ffc false')
        if offset_from is not None and io != "deepmimic":
            raise InputError('offset_from moves a DeepMimic policy\'s targets: it needs io "deepmimic"')
        if model != "humanoid3d":
            raise InputError(f"model {model!r} is not supported; only humanoid3d is")
        if engine != "pybullet":
            raise InputError(f"engine {engine!r} is not supported; only pybullet is")
        if not np.allclose(np.asarray(heading_vec, dtype=float), rot.FORWARD):
            raise InputError(f"heading_vec {list(heading_vec)} is not supported: humanoid3d faces +X, "
                             "use [1, 0, 0]")
        if sim_hz % CONTROL_HZ or not 240 <= sim_hz <= 600:
            raise InputError(f"sim_hz must be a multiple of {CONTROL_HZ} in [240, 600], got {sim_hz}")
        if mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, got {mode!r}")
        if references is not None and (motion is not None or pad is not None):
            raise InputError("references replace motion and pad: give one or the other")
        entries = stc.reference_entries(references) if references is not None else [(motion, pad)]
        self.clips: list[ReferenceClip] = []
        self.motion_sources: list[str] = []
        for entry_motion, _ in entries:
            if isinstance(entry_motion, Motion):
                self.motion_sources.append("(in memory)")
                reference = entry_motion
            else:
                path = reference_motion_path(task, model, entry_motion)
                self.motion_sources.append(str(path))
                reference = load_motion(path)
            self.clips.append(ReferenceClip(reference))
        self.conditions = [None if entry_pad is None else stc.checked_pad(entry_pad)
                           for _, entry_pad in entries]
        base = None if offset_from is None else load_motion(motion_file_for(offset_from, model))
        self.offsets = [None if base is None else dmp.TargetOffset.between(base, clip.motion)
                        for clip in self.clips]
        self.clip = self.clips[0]
        self.motion_source = self.motion_sources[0]
        self.condition = self.conditions[0]
        """The PAD (3,) appended to every observation (a conditioned policy's), or None."""
        self.offset = self.offsets[0]
        """The feed-forward offset of a DeepMimic policy's targets (``offset_from``), or None."""
        self.reference_index = 0
        self.tracking = stt.TrackingConfig.from_arguments(tracking)
        self.bounds = stb.load_bounds(resolve_data_path(bound))
        self.allowed_contacts = stb.load_contacts(contact_file_for(contact, model))
        self.use_spacetime_bounds = bool(use_spacetime_bounds)
        self.rel_root_pos, self.rel_root_ori = bool(rel_root_pos), bool(rel_root_ori)
        self.rel_endeffector = bool(rel_endeffector)
        self.use_global_root_ori = bool(use_global_root_ori)
        self.with_ffc = bool(with_ffc)
        self.io = io
        self.record_contact = bool(record_contact if record_contacts is None else record_contacts)
        self.record_torques = bool(record_torques)
        self.enable_draw = bool(enable_draw)
        self.mode = mode
        self.sim_hz = int(sim_hz)
        self.substeps = self.sim_hz // CONTROL_HZ
        self.control_dt = 1.0 / CONTROL_HZ
        self.max_episode_seconds = float(max_episode_seconds)

        obs_size = OBS_SIZE + (0 if self.condition is None else stc.CONDITION_SIZE)
        self.action_size = dmp.ACTION_SIZE if io == "deepmimic" else ACTION_SIZE
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (obs_size,), np.float32)
        self.action_space = gymnasium.spaces.Box(-ACTION_LIMIT, ACTION_LIMIT, (self.action_size,),
                                                 np.float32)

        self._pb = scene.import_pybullet()
        self.client = scene.connect(gui=self.enable_draw)
        self.ground = scene.load_ground(self.client)
        pc.configure_world(self.client, self.ground)
        self._pb.setPhysicsEngineParameter(fixedTimeStep=1.0 / self.sim_hz, physicsClientId=self.client)
        self.character = pc.PhysicsCharacter(self.client, self_collision=self_collision)
        self.reference_body = None
        if self.enable_draw:
            self.reference_body = scene.load_character(self.client, scene.ORANGE)
        self._phase_weights: np.ndarray | None = None
        self.start_time = 0.0
        self.elapsed = 0.0
        self._feed_forward = np.zeros(ACTION_SIZE)

    # ------------------------------------------------------------ control
    def set_start_phase_weights(self, weights) -> None:
        """Probabilities (K,) of starting in each of K equal phase segments (None: uniform)."""
        if weights is None:
            self._phase_weights = None
            return
        weights = np.asarray(weights, dtype=float)
        if weights.ndim != 1 or np.any(weights < 0) or weights.sum() <= 0:
            raise ValueError("start-phase weights must be a non-empty, non-negative vector")
        self._phase_weights = weights / weights.sum()

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.mode = mode

    @property
    def time(self) -> float:
        """Reference time, seconds, of the current state."""
        return self.start_time + self.elapsed

    def _sample_start_phase(self) -> float:
        # Importance sampling shapes training only: tests start uniformly.
        if self._phase_weights is None or self.mode == "test":
            return float(self.np_random.random())
        segments = len(self._phase_weights)
        segment = int(self.np_random.choice(segments, p=self._phase_weights))
        return float((segment + self.np_random.random()) / segments)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "mode" in options:
            self.set_mode(options["mode"])
        if len(self.clips) > 1:          # conditioned training: one reference per episode
            index = options.get("reference")
            index = int(self.np_random.integers(len(self.clips))) if index is None else int(index)
            if not 0 <= index < len(self.clips):
                raise ValueError(f"reference {index} is not one of the {len(self.clips)}")
            self.reference_index = index
            self.clip, self.condition = self.clips[index], self.conditions[index]
            self.offset = self.offsets[index]
            self.motion_source = self.motion_sources[index]
        phase = options.get("phase")
        phase = self._sample_start_phase() if phase is None else float(phase) % 1.0
        self.start_time = phase * self.clip.duration
        self.elapsed = 0.0
        state = pc.reference_state(self.clip.motion, self.start_time)
        self.character.reset(state)
        lowest = min(self._pb.getAABB(self.character.body, link, physicsClientId=self.client)[0][1]
                     for link in range(-1, hum.NUM_LINKS))
        if lowest < 0.0:  # lift a penetrating pose clear of the ground (Spacetime Bounds does too)
            lifted = state.root_position + np.array([0.0, 0.001 - lowest, 0.0])
            state = pc.PoseState(lifted, *[getattr(state, f) for f in (
                "root_rotation", "joint_quaternions", "hinge_angles", "root_linear_velocity",
                "root_angular_velocity", "joint_angular_velocities", "hinge_velocities")])
            self.character.reset(state)
        self._feed_forward = self.clip.feed_forward(self.time)
        self._draw()
        links = self.character.link_states()
        return self._observe(self.time, links), {
            "start_phase": phase, "mode": self.mode, "reference": self.reference_index}

    def step(self, action, edit_targets=None):
        """One control step with ``action`` (28,; 36, with ``io="deepmimic"``); the gymnasium 5-tuple.

        ``edit_targets``, if given, maps the PD targets (FFC + action: joint
        quaternions (8, 4), hinge angles (4,) radians) to the targets the
        character actually gets (module docstring).
        """
        action = np.clip(np.asarray(action, dtype=np.float64), -ACTION_LIMIT, ACTION_LIMIT)
        if action.shape != (self.action_size,):
            raise ValueError(f"action has shape {action.shape}, expected ({self.action_size},)")
        quaternions, hinges = io_targets(self.io, action,
                                         self._feed_forward if self.with_ffc else None,
                                         self.offset, self.clip.phase(self.time))
        if edit_targets is not None:
            quaternions, hinges = edit_targets(quaternions, hinges)
        self.character.set_pd_targets(quaternions, hinges)
        check_contacts = self.mode == "test" or not self.use_spacetime_bounds
        fell = False
        contacts: set[int] = set()
        for _ in range(self.substeps):
            self.character.step(1)
            if check_contacts or self.record_contact:
                touching = self.character.ground_contacts(self.ground)
                contacts |= touching
                if check_contacts and not touching <= self.allowed_contacts:
                    fell = True
                    break
        self.elapsed += self.control_dt
        time = self.time
        self._feed_forward = self.clip.feed_forward(time)
        links = self.character.link_states()
        obs = self._observe(time, links)
        info: dict = {"phase": self.clip.phase(time), "time": time, "fell": fell}
        terminated = fell or not np.all(np.isfinite(obs))
        if self.mode == "train" and self.use_spacetime_bounds and not terminated:
            difference = stb.state_difference(
                simulated_bounded_pose(links), self.clip.bounded_pose(time),
                self.rel_root_pos, self.rel_root_ori, self.rel_endeffector)
            violated = stb.violated_channels(difference, self.bounds.at(self.clip.phase(time)))
            if violated.size:
                terminated = True
                info["bound_violations"] = [stb.CHANNELS[i] for i in violated]
        truncated = not terminated and (
            self.elapsed >= self.max_episode_seconds - 1e-9
            or (not self.clip.loop and time >= self.clip.duration - 1e-9))
        if self.record_contact:
            info["ground_contacts"] = sorted(contacts)
        if self.record_torques:
            joints = self._pb.getJointStatesMultiDof(self.character.body, list(pc.MOVING_LINKS),
                                                    physicsClientId=self.client)
            info["joint_torques"] = [list(j[3]) for j in joints]
        self._draw()
        if not np.all(np.isfinite(obs)):
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        reward = 0.0 if terminated else 1.0
        if self.tracking is not None and not terminated:
            indices = self.tracking.link_indices
            height = 0.0
            if self.tracking.height_scale:
                height = float(links.base_position[1]) - self.clip.root_height(time)
            reward = stt.tracking_reward(self.tracking, stt.up_axes(links.com_rotations[indices]),
                                         self.clip.link_up_axes(time)[indices], height)
        return obs, reward, bool(terminated), bool(truncated), info

    def place(self, state: pc.PoseState) -> np.ndarray:
        """Put the simulated character in ``state`` (pose and velocities, world frame) at
        the current reference time, the clock kept; the observation.  A policy switch
        (:meth:`spacetime.character.SpacetimeCharacter.switch_policy`) carries the character
        over from another environment this way."""
        self.character.reset(state)
        self._feed_forward = self.clip.feed_forward(self.time)
        self._draw()
        return self._observe(self.time, self.character.link_states())

    def _observe(self, time: float, links: pc.LinkStates) -> np.ndarray:
        return io_observation(self.io, self.clip.phase(time), links, self.use_global_root_ori,
                              self.condition)

    # ------------------------------------------------------------ queries
    def simulated_pose(self) -> pc.PoseState:
        """The simulated character's current pose and velocities."""
        return self.character.pose_state()

    def reference_pose(self) -> Motion:
        """The reference pose (one frame) at the current time."""
        return self.clip.pose(self.time)

    def _draw(self) -> None:
        if self.reference_body is None:
            return
        pose = self.clip.pose(self.time)
        heading = float(rot.heading_angle(pose.root_rotations[0]))
        left = -np.array([math.sin(heading), 0.0, math.cos(heading)])
        scene.set_pose(self.client, self.reference_body, pose, 0, offset=1.0 * left)

    def close(self) -> None:
        if getattr(self, "client", None) is not None:
            try:
                self._pb.disconnect(physicsClientId=self.client)
            except self._pb.error:
                pass
            self.client = None


def make_env(env_args: dict | None = None, with_ffc: bool = True, **overrides) -> SpacetimeEnv:
    """A :class:`SpacetimeEnv` from Spacetime Bounds-style ``env_args`` (a module-level, picklable factory)."""
    kwargs = dict(env_args or {})
    kwargs.update(overrides)
    return SpacetimeEnv(with_ffc=with_ffc, **kwargs)

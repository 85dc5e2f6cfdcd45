"""The simulated humanoid3d: a physics character driven by stable-PD joint targets (thesis §4.4.1).

This module owns the simulation conventions every policy-driven character in
EEMC uses, taken from the DeepMimic humanoid that pybullet ships
(``pybullet_envs/deep_mimic/env/humanoid_stable_pd.py`` and
``pybullet_deep_mimic_env.py``), because the policies we run were trained
with exactly these settings:

- Simulation at :data:`SIM_HZ` = 240 Hz, one solver sub-step per step,
  :data:`SOLVER_ITERATIONS` = 10, gravity :data:`GRAVITY` = -9.8 m/s² along Y
  (DeepMimic's value; :mod:`eemc.sim.scene` uses -9.81 for kinematic scenes),
  Coulomb friction :data:`FRICTION` = 0.9 on the ground and on every link,
  no linear or angular damping.
- Control at :data:`CONTROL_HZ` = 30 Hz: a controller sets new targets every
  :data:`SUBSTEPS_PER_CONTROL` = 8 simulation steps.
- Actuation by PyBullet's ``STABLE_PD_CONTROL`` (stable PD, Tan et al. 2011),
  re-issued before every simulation step, with the per-joint gains and torque
  limits :data:`DEEPMIMIC_GAINS`; target velocities are zero.
- Self-collision off by default (:data:`SELF_COLLISION`, see below); an
  episode fails when a link of :data:`FALL_CONTACT_LINKS` touches the ground
  (everything but the feet, ``fall_contact_bodies`` of DeepMimic's walk).

Self-collision: pybullet 3.2.7's port loads the character with
``URDF_USE_SELF_COLLISION | URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS``;
the port as it was when the pretrained policies were added loaded it with
``URDF_MAINTAIN_LINK_ORDER`` only.  With self-collision the shipped walk
policy falls from about half of the start phases (the swing leg catches the
stance leg); without it, it walks from all we tried (docs/policies.md has
the figures).  We therefore default to the setting the policies were
evidently trained with and keep self-collision as an option (the Spacetime
Bounds ``self_collision`` argument, thesis Table 5.5).

States follow :mod:`eemc.rotations`: metres, seconds, radians, quaternions
(x, y, z, w), Y up, the character faces +X.  Joint angular velocities of
spherical joints are in the child link's frame (PyBullet's convention for
``resetJointStatesMultiDof``), root velocities in the world frame.

The module is shared by every physics backend (DeepMimic policies, the
Spacetime Bounds environment): it knows nothing about policies.
"""
from __future__ import annotations

import types
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.motion import Motion
from eemc.sim import scene

SIM_HZ = 240
"""Simulation steps per second."""
CONTROL_HZ = 30
"""Controller decisions per second."""
SUBSTEPS_PER_CONTROL = SIM_HZ // CONTROL_HZ
"""Simulation steps between two controller decisions (8)."""
SIM_TIME_STEP = 1.0 / SIM_HZ
"""Seconds per simulation step."""
CONTROL_TIME_STEP = 1.0 / CONTROL_HZ
"""Seconds per control step."""

GRAVITY = -9.8
"""m/s² along Y, as DeepMimic and pybullet's port simulate."""
FRICTION = 0.9
"""Lateral (Coulomb) friction coefficient of the ground and of every link."""
SOLVER_ITERATIONS = 10
"""Constraint-solver iterations per step (PyBullet's default is 50)."""
SELF_COLLISION = False
"""Default for whether the character's links collide with each other (module docstring)."""


class JointGain(NamedTuple):
    """Stable-PD parameters of one joint."""

    kp: float
    """Position gain, N·m/rad (one value for all axes of a spherical joint)."""
    kd: float
    """Velocity gain, N·m·s/rad."""
    max_force: float
    """Torque limit, N·m, per axis."""


DEEPMIMIC_GAINS: types.MappingProxyType = types.MappingProxyType({
    "chest": JointGain(1000.0, 100.0, 200.0),
    "neck": JointGain(100.0, 10.0, 50.0),
    "right_hip": JointGain(500.0, 50.0, 200.0),
    "right_knee": JointGain(500.0, 50.0, 150.0),
    "right_ankle": JointGain(400.0, 40.0, 90.0),
    "right_shoulder": JointGain(400.0, 40.0, 100.0),
    "right_elbow": JointGain(300.0, 30.0, 60.0),
    "left_hip": JointGain(500.0, 50.0, 200.0),
    "left_knee": JointGain(500.0, 50.0, 150.0),
    "left_ankle": JointGain(400.0, 40.0, 90.0),
    "left_shoulder": JointGain(400.0, 40.0, 100.0),
    "left_elbow": JointGain(300.0, 30.0, 60.0),
})
"""Gains and torque limits per moving joint (humanoid_stable_pd.py ``_kpOrg``,
``_kdOrg``, pybullet_deep_mimic_env.py ``maxForces``)."""

FALL_CONTACT_LINKS: frozenset[int] = frozenset(
    hum.LINK_INDEX[name] for name in hum.LINK_NAMES
    if name not in ("right_ankle", "left_ankle"))
"""Links whose contact with the ground ends an episode (all but the feet)."""

MOVING_LINKS: tuple[int, ...] = tuple(hum.LINK_INDEX[name] for name in hum.MOTION_JOINTS)
"""PyBullet joint indices of the moving joints, in DeepMimic motion-file order."""
_MOVING_LINK_LIST = list(MOVING_LINKS)


def configure_world(client: int, ground: int) -> None:
    """Apply DeepMimic's simulation settings to a scene made by :func:`scene.connect`.

    Args:
        client: PyBullet client id.
        ground: body id of the ground plane (:func:`scene.load_ground`).
    """
    pb = scene.import_pybullet()
    pb.setGravity(0.0, GRAVITY, 0.0, physicsClientId=client)
    pb.setPhysicsEngineParameter(fixedTimeStep=SIM_TIME_STEP, numSubSteps=1,
                                 numSolverIterations=SOLVER_ITERATIONS, physicsClientId=client)
    pb.changeDynamics(ground, -1, lateralFriction=FRICTION, physicsClientId=client)


# --------------------------------------------------------------------- states
@dataclass(frozen=True, eq=False)
class PoseState:
    """A humanoid3d pose with velocities (the full simulation state of the character).

    Attributes:
        root_position: (3,) metres, world frame.
        root_rotation: (4,) unit quaternion, root in world.
        joint_quaternions: (8, 4) local rotations, ``humanoid.SPHERICAL_JOINTS`` order.
        hinge_angles: (4,) radians, ``humanoid.HINGE_JOINTS`` order.
        root_linear_velocity: (3,) m/s, world frame.
        root_angular_velocity: (3,) rad/s, world frame.
        joint_angular_velocities: (8, 3) rad/s, each in its child link's frame.
        hinge_velocities: (4,) rad/s.
    """

    root_position: np.ndarray
    root_rotation: np.ndarray
    joint_quaternions: np.ndarray
    hinge_angles: np.ndarray
    root_linear_velocity: np.ndarray
    root_angular_velocity: np.ndarray
    joint_angular_velocities: np.ndarray
    hinge_velocities: np.ndarray

    def __post_init__(self) -> None:
        shapes = {
            "root_position": (3,), "root_rotation": (4,),
            "joint_quaternions": (hum.NUM_SPHERICAL, 4), "hinge_angles": (hum.NUM_HINGE,),
            "root_linear_velocity": (3,), "root_angular_velocity": (3,),
            "joint_angular_velocities": (hum.NUM_SPHERICAL, 3), "hinge_velocities": (hum.NUM_HINGE,),
        }
        for name, shape in shapes.items():
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != shape:
                raise ValueError(f"{name} has shape {value.shape}, expected {shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} has a NaN or infinite value")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def to_motion(self) -> Motion:
        """The pose as a one-frame :class:`Motion` (velocities dropped)."""
        return Motion(np.zeros(1), self.root_position[None], self.root_rotation[None],
                      self.joint_quaternions[None], self.hinge_angles[None])


def reference_state(motion: Motion, time: float) -> PoseState:
    """The pose and velocities of a reference motion at ``time`` seconds.

    This is DeepMimic's reference state initialisation: the pose is
    interpolated (:meth:`Motion.sample`, which wraps looping motions and adds
    the root displacement of completed cycles); velocities are finite
    differences over the key-frame interval that contains ``time``, constant
    within the interval, as pybullet's ``HumanoidPoseInterpolator.Slerp``
    computes them.  Rotation differences take the shorter way round (pybullet's
    port does not, which matters only for clips whose stored quaternions flip
    sign between frames, e.g. its backflip).
    """
    pose = motion.sample(np.array([time]))
    if motion.num_frames < 2:
        zeros3 = np.zeros(3)
        return PoseState(pose.root_positions[0], pose.root_rotations[0], pose.joint_quaternions[0],
                         pose.hinge_angles[0], zeros3, zeros3, np.zeros((hum.NUM_SPHERICAL, 3)),
                         np.zeros(hum.NUM_HINGE))
    local_time = time
    if motion.loop and motion.duration > 0:
        local_time = time - np.floor(time / motion.duration) * motion.duration
    local_time = float(np.clip(local_time, 0.0, motion.duration))
    start = int(np.clip(np.searchsorted(motion.frame_times, local_time, side="right") - 1,
                        0, motion.num_frames - 2))
    end = start + 1
    span = float(motion.frame_times[end] - motion.frame_times[start])
    root_delta = rot.multiply(motion.root_rotations[end], rot.conjugate(motion.root_rotations[start]))
    joint_delta = rot.multiply(rot.conjugate(motion.joint_quaternions[start]),
                               motion.joint_quaternions[end])
    return PoseState(
        root_position=pose.root_positions[0],
        root_rotation=pose.root_rotations[0],
        joint_quaternions=pose.joint_quaternions[0],
        hinge_angles=pose.hinge_angles[0],
        root_linear_velocity=(motion.root_positions[end] - motion.root_positions[start]) / span,
        root_angular_velocity=rot.to_exp_map(root_delta) / span,
        joint_angular_velocities=rot.to_exp_map(joint_delta) / span,
        hinge_velocities=(motion.hinge_angles[end] - motion.hinge_angles[start]) / span,
    )


@dataclass(frozen=True, eq=False)
class LinkStates:
    """What PyBullet reports about the character's bodies, world frame.

    Attributes:
        base_position: (3,) metres, the root frame (base link, no inertial offset).
        base_rotation: (4,) quaternion of the root frame.
        com_positions: (15, 3) metres, centre of mass of each link (``humanoid.LINK_NAMES``).
        com_rotations: (15, 4) orientation of each link's inertial frame.
        linear_velocities: (15, 3) m/s of each link's centre of mass.
        angular_velocities: (15, 3) rad/s of each link.
    """

    base_position: np.ndarray
    base_rotation: np.ndarray
    com_positions: np.ndarray
    com_rotations: np.ndarray
    linear_velocities: np.ndarray
    angular_velocities: np.ndarray


# ------------------------------------------------------------------ character
class PhysicsCharacter:
    """A simulated humanoid3d in a PyBullet scene, actuated by stable PD.

    The scene must come from :func:`scene.connect` + :func:`scene.load_ground`
    and be set up with :func:`configure_world`.  :meth:`step` advances the
    whole PyBullet world (every body in it), re-issuing this character's PD
    targets before each simulation step.
    """

    def __init__(self, client: int, color: tuple[float, float, float, float] = scene.GREEN,
                 gains: types.MappingProxyType = DEEPMIMIC_GAINS,
                 self_collision: bool = SELF_COLLISION):
        pb = scene.import_pybullet()
        self.client = client
        self.body = scene.load_character(client, color, fixed_base=False, collisions=True,
                                         self_collision=self_collision)
        joint_gains = [gains[name] for name in hum.MOTION_JOINTS]
        dofs = [1 if name in hum.HINGE_INDEX else 3 for name in hum.MOTION_JOINTS]
        # Constant arguments of the PD command, built once (it is issued 240 times a second).
        self._pd_arguments = {
            "targetVelocities": [[0.0] * n for n in dofs],
            "forces": [[gain.max_force] * n for gain, n in zip(joint_gains, dofs)],
            "positionGains": [gain.kp for gain in joint_gains],
            "velocityGains": [gain.kd for gain in joint_gains],
        }
        for link in range(-1, hum.NUM_LINKS):
            pb.changeDynamics(self.body, link, lateralFriction=FRICTION, physicsClientId=client)
        pb.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0,
                          physicsClientId=client)
        # PyBullet drives every joint with a velocity motor by default; switch them off
        # so only the PD torques act.
        for link in MOVING_LINKS:
            pb.setJointMotorControl2(self.body, link, pb.POSITION_CONTROL, targetPosition=0.0,
                                     positionGain=0.0, targetVelocity=0.0, force=0.0,
                                     physicsClientId=client)
            pb.setJointMotorControlMultiDof(self.body, link, pb.POSITION_CONTROL,
                                            targetPosition=[0.0, 0.0, 0.0, 1.0],
                                            targetVelocity=[0.0, 0.0, 0.0], positionGain=0.0,
                                            velocityGain=1.0, force=[0.0, 0.0, 0.0],
                                            physicsClientId=client)
        self._targets: list[list[float]] | None = None

    # ---------------------------------------------------------------- state
    def reset(self, state: PoseState) -> None:
        """Teleport the character to ``state`` (pose and velocities); clears PD targets."""
        pb = scene.import_pybullet()
        pb.resetBasePositionAndOrientation(self.body, state.root_position.tolist(),
                                           state.root_rotation.tolist(), physicsClientId=self.client)
        pb.resetBaseVelocity(self.body, state.root_linear_velocity.tolist(),
                             state.root_angular_velocity.tolist(), physicsClientId=self.client)
        positions, velocities = [], []
        for name in hum.MOTION_JOINTS:
            if name in hum.HINGE_INDEX:
                i = hum.HINGE_INDEX[name]
                positions.append([float(state.hinge_angles[i])])
                velocities.append([float(state.hinge_velocities[i])])
            else:
                i = hum.SPHERICAL_INDEX[name]
                positions.append(state.joint_quaternions[i].tolist())
                velocities.append(state.joint_angular_velocities[i].tolist())
        pb.resetJointStatesMultiDof(self.body, list(MOVING_LINKS), positions, velocities,
                                    physicsClientId=self.client)
        self._targets = None

    def pose_state(self) -> PoseState:
        """The character's current pose and velocities, read from PyBullet."""
        pb = scene.import_pybullet()
        position, orientation = pb.getBasePositionAndOrientation(self.body,
                                                                 physicsClientId=self.client)
        linear, angular = pb.getBaseVelocity(self.body, physicsClientId=self.client)
        joints = pb.getJointStatesMultiDof(self.body, list(MOVING_LINKS), physicsClientId=self.client)
        quats = np.empty((hum.NUM_SPHERICAL, 4))
        quat_vels = np.empty((hum.NUM_SPHERICAL, 3))
        hinges = np.empty(hum.NUM_HINGE)
        hinge_vels = np.empty(hum.NUM_HINGE)
        for name, (joint_position, joint_velocity, *_rest) in zip(hum.MOTION_JOINTS, joints):
            if name in hum.HINGE_INDEX:
                hinges[hum.HINGE_INDEX[name]] = joint_position[0]
                hinge_vels[hum.HINGE_INDEX[name]] = joint_velocity[0]
            else:
                quats[hum.SPHERICAL_INDEX[name]] = joint_position
                quat_vels[hum.SPHERICAL_INDEX[name]] = joint_velocity
        return PoseState(np.array(position), rot.normalize(np.array(orientation)),
                         rot.normalize(quats), hinges, np.array(linear), np.array(angular),
                         quat_vels, hinge_vels)

    def link_states(self) -> LinkStates:
        """Positions, orientations and velocities of every link (see :class:`LinkStates`)."""
        pb = scene.import_pybullet()
        position, orientation = pb.getBasePositionAndOrientation(self.body,
                                                                 physicsClientId=self.client)
        states = pb.getLinkStates(self.body, list(range(hum.NUM_LINKS)), computeLinkVelocity=1,
                                  computeForwardKinematics=1, physicsClientId=self.client)
        return LinkStates(
            base_position=np.array(position),
            base_rotation=np.array(orientation),
            com_positions=np.array([s[0] for s in states]),
            com_rotations=np.array([s[1] for s in states]),
            linear_velocities=np.array([s[6] for s in states]),
            angular_velocities=np.array([s[7] for s in states]),
        )

    def ground_contacts(self, ground: int) -> frozenset[int]:
        """Link indices (-1 = base) of the character that touch body ``ground`` now."""
        pb = scene.import_pybullet()
        points = pb.getContactPoints(bodyA=self.body, bodyB=ground, physicsClientId=self.client)
        return frozenset(point[3] for point in points)

    def has_fallen(self, ground: int) -> bool:
        """Whether a link of :data:`FALL_CONTACT_LINKS` touches the ground."""
        return not self.ground_contacts(ground).isdisjoint(FALL_CONTACT_LINKS)

    # -------------------------------------------------------------- control
    def set_pd_targets(self, joint_quaternions: np.ndarray, hinge_angles: np.ndarray) -> None:
        """Set the stable-PD target pose used by the following :meth:`step` calls.

        Args:
            joint_quaternions: (8, 4) target local rotations, ``SPHERICAL_JOINTS`` order.
            hinge_angles: (4,) target angles in radians, ``HINGE_JOINTS`` order.
        """
        joint_quaternions = np.asarray(joint_quaternions, dtype=float)
        hinge_angles = np.asarray(hinge_angles, dtype=float)
        if joint_quaternions.shape != (hum.NUM_SPHERICAL, 4) or hinge_angles.shape != (hum.NUM_HINGE,):
            raise ValueError(f"PD targets have shapes {joint_quaternions.shape} and "
                             f"{hinge_angles.shape}, expected (8, 4) and (4,)")
        if not (np.all(np.isfinite(joint_quaternions)) and np.all(np.isfinite(hinge_angles))):
            raise ValueError("PD targets contain a NaN or infinite value")
        targets = []
        for name in hum.MOTION_JOINTS:
            if name in hum.HINGE_INDEX:
                targets.append([float(hinge_angles[hum.HINGE_INDEX[name]])])
            else:
                targets.append(joint_quaternions[hum.SPHERICAL_INDEX[name]].tolist())
        self._targets = targets

    def set_pd_targets_from_motion(self, motion: Motion, frame: int) -> None:
        """Set the PD targets to the joint rotations of ``motion`` at ``frame``."""
        self.set_pd_targets(motion.joint_quaternions[frame], motion.hinge_angles[frame])

    def _apply_pd(self) -> None:
        pb = scene.import_pybullet()
        pb.setJointMotorControlMultiDofArray(
            self.body, _MOVING_LINK_LIST, pb.STABLE_PD_CONTROL, targetPositions=self._targets,
            physicsClientId=self.client, **self._pd_arguments)

    def step(self, num_steps: int = 1) -> None:
        """Advance the world ``num_steps`` simulation steps of :data:`SIM_TIME_STEP` seconds.

        PyBullet's ``STABLE_PD_CONTROL`` acts for one simulation step only
        (issuing it once per control step instead moves the root by metres
        within 3 s), so the targets are re-issued before each step, as
        pybullet's port does.  Without targets the joints are passive.
        """
        pb = scene.import_pybullet()
        for _ in range(num_steps):
            if self._targets is not None:
                self._apply_pd()
            pb.stepSimulation(physicsClientId=self.client)


def moved_to(state: "PoseState", where: "PoseState") -> "PoseState":
    """``state`` turned about the vertical and moved on the ground so that its root stands
    where ``where``'s does, heading the same way (its height and joints kept; the root's
    velocities turned with it)."""
    turn = rot.from_axis_angle(rot.UP, rot.heading_angle(where.root_rotation)
                               - rot.heading_angle(state.root_rotation))
    position = np.array(state.root_position, dtype=float)
    position[[0, 2]] = np.asarray(where.root_position)[[0, 2]]
    return PoseState(position, rot.normalize(rot.multiply(turn, state.root_rotation)),
                     state.joint_quaternions, state.hinge_angles,
                     rot.rotate(turn, state.root_linear_velocity),
                     rot.rotate(turn, state.root_angular_velocity),
                     state.joint_angular_velocities, state.hinge_velocities)

"""A PyBullet scene with the humanoid3d character: the one place that talks to PyBullet
about loading the ground, the character and setting its pose.

The scene is Y up (gravity -9.81 m/s² along Y), as the humanoid3d URDF and
DeepMimic motions are; the ground plane is pybullet_data's ``plane_implicit.urdf``
turned so that its normal is +Y.  Characters are loaded with
``URDF_MAINTAIN_LINK_ORDER`` so that PyBullet link indices equal
:data:`eemc.humanoid.LINK_NAMES` indices.

``scene.import_pybullet`` and ``scene.native_stdout_silenced`` are the PyBullet
process helpers of :mod:`eemc.bullet` (the bottom layer, which the inverse
kinematics uses too), re-exported for the simulation and the application.
"""
from __future__ import annotations

import math

import numpy as np

from eemc import humanoid as hum
from eemc.bullet import import_pybullet, native_stdout_silenced  # also re-exported (see above)
from eemc.motion import Motion

GREEN = (0.30, 0.80, 0.35, 1.0)
"""Colour of the main (edited / policy) character (thesis §5.7.2)."""
ORANGE = (1.00, 0.55, 0.10, 1.0)
"""Colour of the reference character showing the unedited baseline."""

GRAVITY = -9.81
"""m/s² along Y."""


def connect(gui: bool = False, options: str = "") -> int:
    """Start a PyBullet instance (GUI window or DIRECT) set up Y-up; return its client id.

    ``options`` is PyBullet's connect option string, e.g. ``"--width=640 --height=480"``
    for the size of the GUI window.
    """
    pb = import_pybullet()
    client = pb.connect(pb.GUI if gui else pb.DIRECT, options=options)
    if client < 0:
        raise RuntimeError("PyBullet could not open a GUI window (is there a display?)")
    if gui:
        pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=client)
        pb.configureDebugVisualizer(pb.COV_ENABLE_Y_AXIS_UP, 1, physicsClientId=client)
    pb.setGravity(0.0, GRAVITY, 0.0, physicsClientId=client)
    return client


def remove_bodies(client: int) -> None:
    """Take every body out of the client (the ground too): an empty scene for another motion."""
    pb = import_pybullet()
    bodies = [pb.getBodyUniqueId(index, physicsClientId=client)
              for index in range(pb.getNumBodies(physicsClientId=client))]
    for body in bodies:
        pb.removeBody(body, physicsClientId=client)


def load_ground(client: int) -> int:
    """Add the ground plane y = 0; return its body id."""
    import pybullet_data

    pb = import_pybullet()
    z_to_y = pb.getQuaternionFromEuler([-math.pi / 2, 0.0, 0.0])
    pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    with native_stdout_silenced():
        return pb.loadURDF("plane_implicit.urdf", [0, 0, 0], z_to_y, useMaximalCoordinates=True,
                           physicsClientId=client)


def load_character(client: int, color: tuple[float, float, float, float] = GREEN,
                   fixed_base: bool = True, collisions: bool = False,
                   self_collision: bool = False) -> int:
    """Load the humanoid3d at scale 0.25; return its body id.

    A kinematic display character uses ``fixed_base=True, collisions=False``;
    a simulated one ``fixed_base=False, collisions=True``.
    """
    pb = import_pybullet()
    flags = pb.URDF_MAINTAIN_LINK_ORDER
    if self_collision:
        flags |= pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
    with native_stdout_silenced():
        body = pb.loadURDF(hum.urdf_path(), [0, 0.9, 0], globalScaling=hum.SCALE,
                           useFixedBase=fixed_base, flags=flags, physicsClientId=client)
    for link in range(-1, hum.NUM_LINKS):
        pb.changeVisualShape(body, link, rgbaColor=color, physicsClientId=client)
        if not collisions:
            pb.setCollisionFilterGroupMask(body, link, collisionFilterGroup=0,
                                           collisionFilterMask=0, physicsClientId=client)
    return body


MOVING_LINKS = [hum.LINK_INDEX[name] for name in hum.MOTION_JOINTS]


def pose_targets(motion: Motion, frame: int) -> list[list[float]]:
    """PyBullet joint positions for ``MOVING_LINKS`` at one frame (quaternions x, y, z, w)."""
    targets = []
    for name in hum.MOTION_JOINTS:
        if name in hum.HINGE_INDEX:
            targets.append([float(motion.hinge_angles[frame, hum.HINGE_INDEX[name]])])
        else:
            targets.append(list(motion.joint_quaternions[frame, hum.SPHERICAL_INDEX[name]]))
    return targets


def set_pose(client: int, body: int, motion: Motion, frame: int,
             offset: np.ndarray | None = None) -> None:
    """Put a character in the pose of ``motion`` at ``frame`` (velocities zero).

    ``offset`` (3,) metres shifts the root, e.g. to stand a reference character beside another.
    """
    pb = import_pybullet()
    position = np.asarray(motion.root_positions[frame], dtype=float)
    if offset is not None:
        position = position + offset
    pb.resetBasePositionAndOrientation(body, position.tolist(),
                                       motion.root_rotations[frame].tolist(),
                                       physicsClientId=client)
    pb.resetJointStatesMultiDof(body, MOVING_LINKS, pose_targets(motion, frame),
                                physicsClientId=client)


def link_frame_positions(client: int, body: int) -> np.ndarray:
    """(15, 3) world positions, metres, of the character's link frames, as PyBullet sees them."""
    pb = import_pybullet()
    states = pb.getLinkStates(body, list(range(hum.NUM_LINKS)), computeForwardKinematics=True,
                              physicsClientId=client)
    return np.array([state[4] for state in states])

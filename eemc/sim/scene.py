"""A PyBullet scene with the humanoid3d character: the one place that talks to PyBullet
about loading the ground, the character and setting its pose.

The scene is Y up (gravity -9.81 m/s² along Y), as the humanoid3d URDF and
DeepMimic motions are; the ground plane is pybullet_data's ``plane_implicit.urdf``
turned so that its normal is +Y.  Characters are loaded with
``URDF_MAINTAIN_LINK_ORDER`` so that PyBullet link indices equal
:data:`eemc.humanoid.LINK_NAMES` indices; a *posable* display character
(:func:`load_character` with ``posable=True``) has :data:`POSE_CHAIN` more joints ahead of them,
so that one command poses it (:func:`set_pose`).

``scene.import_pybullet`` and ``scene.native_stdout_silenced`` are the PyBullet
process helpers of :mod:`eemc.bullet` (the bottom layer, which the inverse
kinematics uses too), re-exported for the simulation and the application.
"""
from __future__ import annotations

import atexit
import functools
import math
import re
import shutil
import tempfile
from pathlib import Path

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
        _POSABLE.discard((client, body))


def load_ground(client: int) -> int:
    """Add the ground plane y = 0; return its body id."""
    import pybullet_data

    pb = import_pybullet()
    z_to_y = pb.getQuaternionFromEuler([-math.pi / 2, 0.0, 0.0])
    pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    with native_stdout_silenced():
        return pb.loadURDF("plane_implicit.urdf", [0, 0, 0], z_to_y, useMaximalCoordinates=True,
                           physicsClientId=client)


POSE_CHAIN = 3
"""Joints a posable character has ahead of the humanoid's own: sliding along world x, y and z
(its root position, metres); the humanoid's fixed ``root`` joint becomes a ball joint (its root
orientation).  So its link ``i`` of :data:`eemc.humanoid.LINK_NAMES` is PyBullet link
``i + POSE_CHAIN``, and its base is an anchor at the world's origin."""

_POSABLE: set[tuple[int, int]] = set()
"""(client, body) of the posable characters loaded (:func:`load_character` keeps it)."""


@functools.cache
def posable_urdf_path() -> str:
    """A copy of the humanoid3d URDF whose root slides and turns freely on a fixed anchor
    (:data:`POSE_CHAIN`), written once per process to a temporary folder."""
    text = Path(hum.urdf_path()).read_text()
    fixed = re.search(r'<joint name="root" type="fixed"\s*>.*?</joint>', text, re.S)
    if fixed is None:
        raise RuntimeError(f"{hum.urdf_path()}: no fixed root joint to make posable")
    tiny = ('<inertial><origin rpy="0 0 0" xyz="0 0 0"/><mass value="0.0001"/>'
            '<inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>')
    chain, parent = [], "base"
    for index, axis in enumerate(("1 0 0", "0 1 0", "0 0 1")):
        name = f"root_slide_{index}"
        chain.append(f'<link name="{name}">{tiny}</link>'
                     f'<joint name="{name}" type="prismatic"><parent link="{parent}"/>'
                     f'<child link="{name}"/><origin rpy="0 0 0" xyz="0 0 0"/>'
                     f'<axis xyz="{axis}"/><limit lower="-1e6" upper="1e6" effort="0" '
                     'velocity="0"/></joint>')
        parent = name
    ball = (f'<joint name="root" type="spherical"><parent link="{parent}"/>'
            '<child link="root"/><origin rpy="0 0 0" xyz="0 0 0"/></joint>')
    root = text.index('<link name="root"')
    if root > fixed.start():
        raise RuntimeError(f"{hum.urdf_path()}: the root link comes after its joint")
    # The slides go before the root link: URDF_MAINTAIN_LINK_ORDER numbers links as they appear.
    path = Path(tempfile.mkdtemp(prefix="eemc-posable-")) / "humanoid_posable.urdf"
    atexit.register(shutil.rmtree, str(path.parent), True)
    path.write_text(text[:root] + "\n".join(chain) + "\n" + text[root:fixed.start()] + ball
                    + text[fixed.end():])
    return str(path)


def load_character(client: int, color: tuple[float, float, float, float] = GREEN,
                   fixed_base: bool = True, collisions: bool = False,
                   self_collision: bool = False, posable: bool = False) -> int:
    """Load the humanoid3d at scale 0.25; return its body id.

    A kinematic display character uses ``fixed_base=True, collisions=False``;
    a simulated one ``fixed_base=False, collisions=True``.  ``posable`` (a display character
    only): the root is posed by joints (:data:`POSE_CHAIN`), so :func:`set_pose` is one
    PyBullet command instead of two.  In a GUI window every command waits for the window's
    render loop (``docs/app.md``), so the application's display characters are posable.
    """
    pb = import_pybullet()
    if posable and not (fixed_base and not collisions and not self_collision):
        raise ValueError("a posable character is a display character: fixed base, no collisions")
    flags = pb.URDF_MAINTAIN_LINK_ORDER
    if self_collision:
        flags |= pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
    with native_stdout_silenced():
        body = pb.loadURDF(posable_urdf_path() if posable else hum.urdf_path(),
                           [0, 0, 0] if posable else [0, 0.9, 0], globalScaling=hum.SCALE,
                           useFixedBase=fixed_base, flags=flags, physicsClientId=client)
    if posable:
        _POSABLE.add((client, body))
    else:
        _POSABLE.discard((client, body))
    for link in [-1] + _links(client, body):
        pb.changeVisualShape(body, link, rgbaColor=color, physicsClientId=client)
        if not collisions:
            pb.setCollisionFilterGroupMask(body, link, collisionFilterGroup=0,
                                           collisionFilterMask=0, physicsClientId=client)
    return body


def is_posable(client: int, body: int) -> bool:
    """Whether ``body`` was loaded posable (:func:`load_character`)."""
    return (client, body) in _POSABLE


def _links(client: int, body: int) -> list[int]:
    """PyBullet link indices of the character's :data:`eemc.humanoid.LINK_NAMES`."""
    shift = POSE_CHAIN if is_posable(client, body) else 0
    return [index + shift for index in range(hum.NUM_LINKS)]


MOVING_LINKS = [hum.LINK_INDEX[name] for name in hum.MOTION_JOINTS]
_POSABLE_LINKS = (list(range(POSE_CHAIN + 1))
                  + [index + POSE_CHAIN for index in MOVING_LINKS])
"""A posable character's joints in :func:`set_pose`'s order: the slides, the root's ball
joint (its PyBullet link ``POSE_CHAIN``), then :data:`MOVING_LINKS` shifted."""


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
    if is_posable(client, body):
        root = [[float(v)] for v in position] + [motion.root_rotations[frame].tolist()]
        pb.resetJointStatesMultiDof(body, _POSABLE_LINKS, root + pose_targets(motion, frame),
                                    physicsClientId=client)
        return
    pb.resetBasePositionAndOrientation(body, position.tolist(),
                                       motion.root_rotations[frame].tolist(),
                                       physicsClientId=client)
    pb.resetJointStatesMultiDof(body, MOVING_LINKS, pose_targets(motion, frame),
                                physicsClientId=client)


def move_root(client: int, body: int, position) -> None:
    """Put a character's root at ``position`` (3,) metres, upright, its joints as they are
    (e.g. a hidden reference parked under the ground)."""
    pb = import_pybullet()
    position = [float(v) for v in position]
    if is_posable(client, body):
        pb.resetJointStatesMultiDof(body, _POSABLE_LINKS[:POSE_CHAIN + 1],
                                    [[v] for v in position] + [[0.0, 0.0, 0.0, 1.0]],
                                    physicsClientId=client)
    else:
        pb.resetBasePositionAndOrientation(body, position, (0.0, 0.0, 0.0, 1.0),
                                           physicsClientId=client)


def link_frame_positions(client: int, body: int) -> np.ndarray:
    """(15, 3) world positions, metres, of the character's link frames, as PyBullet sees them."""
    pb = import_pybullet()
    states = pb.getLinkStates(body, _links(client, body), computeForwardKinematics=True,
                              physicsClientId=client)
    return np.array([state[4] for state in states])

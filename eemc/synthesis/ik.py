"""Inverse kinematics for the humanoid3d in a second, headless PyBullet instance
(thesis §4.3.3, §5.6).

PyBullet's IK solver does not handle spherical joints, so the solver runs on
a copy of the humanoid in which every spherical joint is three revolute
joints about the joint frame's Z (yaw), Y (pitch) and X (roll) axes, in this
order from parent to child, joined by massless links (thesis §5.6).  The copy
is generated from pybullet_data's ``humanoid.urdf`` by
:mod:`eemc.synthesis.ik_urdf`, which also holds the Euler-angle conversions; no
hand-edited file exists.  A spherical joint's quaternion and its three angles are
related by ``q = qz(z) * qy(y) * qx(x)``: the intrinsic Z-Y'-X'' (Tait-Bryan) angles
of :func:`~eemc.synthesis.ik_urdf.quaternion_to_euler_zyx`, which is exactly the
rotation the three revolute joints compose.  The conversion happens only at
the boundary of this module; poses come in and go out as humanoid3d motions.

Conventions (see :mod:`eemc.rotations`): metres, radians, quaternions
(x, y, z, w), Y up; the character faces +X and its right side is +Z.  In a
joint's own frame Z is therefore the sideways axis (flexion and extension),
Y the bone's long axis for limbs (twist) and X the forward axis (abduction,
side bending).

A pose is a one-frame :class:`~eemc.motion.Motion`; targets are world
positions of the body points in :data:`TARGET_NAMES`::

    with IKSolver() as solver:
        lowered = solver.solve_motion(walk, {"pelvis": walk.root_positions[keys] - [0, 0.04, 0]},
                                      keys)
        pose = solver.solve(walk.slice(f, f + 1), {"left_hand": hand_target})

Glossary: ``q`` is the IK body's joint-angle vector (``num_dofs``,) radians,
one entry per revolute joint in PyBullet's joint order; K is the number of
keyframes being solved.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Self

import numpy as np

from eemc import bullet
from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.motion import Motion
from eemc.synthesis.ik_urdf import (CENTRE_LINKS, EULER_AXES, euler_joint_name,
                                    euler_zyx_to_quaternion, ik_urdf_path, quaternion_to_euler_zyx)


# --------------------------------------------------------------- IK targets
class Effector(NamedTuple):
    """A body point the solver can place (one row of :data:`EFFECTORS`)."""

    link: str
    """The humanoid link that carries the point: its frame's origin (the joint), or its
    centre of mass for the names in :data:`CENTRE_LINKS`."""
    chain: tuple[str, ...]
    """The joints a target of this point may move (thesis §5.6: "core joints"); none for
    the pelvis, which the solver moves directly."""


EFFECTORS: dict[str, Effector] = {
    "pelvis": Effector("root", ()),
    "chest": Effector("chest", ("chest",)),
    "neck": Effector("neck", ("neck",)),
    "left_hand": Effector("left_wrist", ("left_shoulder", "left_elbow")),
    "right_hand": Effector("right_wrist", ("right_shoulder", "right_elbow")),
    "left_elbow": Effector("left_elbow", ("left_shoulder",)),
    "right_elbow": Effector("right_elbow", ("right_shoulder",)),
    "left_foot": Effector("left_ankle", ("left_hip", "left_knee")),
    "right_foot": Effector("right_ankle", ("right_hip", "right_knee")),
}
"""The body points the solver can place, named as in :mod:`eemc.lma`: pelvis = root,
hands = wrists, feet = ankles (link frame origins, i.e. the joints), chest and neck =
the centres of the chest and head (see :data:`CENTRE_LINKS`).  A new point is one row."""

TARGET_NAMES: tuple[str, ...] = tuple(EFFECTORS)
"""The names of :data:`EFFECTORS`, in its order (the order of :func:`target_points`)."""

TARGET_ALIASES: dict[str, str] = {
    "root": "pelvis", "left_wrist": "left_hand", "right_wrist": "right_hand",
    "left_ankle": "left_foot", "right_ankle": "right_foot",
}
"""Humanoid link names accepted for the same targets."""

_TARGET_IK_LINKS = {name: CENTRE_LINKS.get(name, effector.link)
                    for name, effector in EFFECTORS.items()}

FEET: dict[str, str] = {"left_foot": "left_ankle", "right_foot": "right_ankle"}

_ONE_FRAME = np.array([0])
"""The frames of a one-frame solve (:meth:`IKSolver.solve`)."""


def target_points(motion: Motion) -> np.ndarray:
    """(F, len(TARGET_NAMES), 3) world positions, metres, of the IK target points of a motion."""
    positions, orientations = motion.link_frames
    centres = hum.link_mass_centres()
    points = []
    for name in TARGET_NAMES:
        link = hum.LINK_INDEX[EFFECTORS[name].link]
        point = positions[:, link]
        if name in CENTRE_LINKS:
            point = point + rot.rotate(orientations[:, link], centres[link])
        points.append(point)
    return np.stack(points, axis=1)


def _canonical_targets(targets, num_frames: int) -> dict[str, np.ndarray]:
    """Validate targets: {name or alias: (num_frames, 3) metres} -> {name: array}."""
    canonical: dict[str, np.ndarray] = {}
    for key, value in targets.items():
        name = TARGET_ALIASES.get(key, key)
        if name not in TARGET_NAMES:
            raise ValueError(f"unknown IK target {key!r}; expected one of {', '.join(TARGET_NAMES)}")
        if name in canonical:
            raise ValueError(f"IK target {name!r} given twice (as {key!r})")
        array = np.asarray(value, dtype=float)
        if array.shape != (num_frames, 3):
            raise ValueError(f"IK target {key!r} has shape {array.shape}, expected ({num_frames}, 3)")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"IK target {key!r} has a NaN or infinite value")
        canonical[name] = array
    return canonical


# ------------------------------------------------------------------- solver
@dataclass(frozen=True)
class IKConfig:
    """Settings of :class:`IKSolver`."""

    max_iterations: int = 10
    """Damped-least-squares steps per keyframe at most (each one PyBullet IK iteration)."""
    active_damping: float = 3e-3
    """Damped-least-squares damping of the joints a solve may move (``jointDamping``).

    Added to the diagonal of J^T J, whose entries are about 0.01-0.1 m^2 for
    this character: small enough that reachable targets are met to about a
    millimetre in 10 steps, large enough that steps stay tame near straight
    limbs, where J^T J is singular (targets out of reach)."""
    locked_damping: float = 1e3
    """Damping of every other joint; so large that they do not move (and their
    angles are restored exactly afterwards)."""
    warm_iterations: int = 3
    """Steps at most when a solve starts from a given guess (:meth:`IKSolver.solve`'s
    ``start``: per-frame mode starts each frame from the previous frame's solution, which is
    a few millimetres from this frame's, so the solve follows its targets over frames)."""
    convergence_angle: float = 1e-4
    """Steps stop once no joint angle changes by more than this, radians (a limb
    tip then moves less than about 0.05 mm a step)."""
    foot_contact_height: float = 0.02
    """A foot whose lowest sole corner is at most this high, metres, is planted."""
    max_leg_extension: float = 0.995
    """Largest hip-ankle distance as a fraction of the leg length, for planted feet:
    the pelvis is moved only as far as planted feet can still reach the ground."""

    def __post_init__(self) -> None:
        if self.max_iterations < 1 or self.warm_iterations < 1:
            raise ValueError("IKConfig.max_iterations and warm_iterations must be at least 1")
        for name in ("active_damping", "locked_damping", "convergence_angle",
                     "foot_contact_height", "max_leg_extension"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"IKConfig.{name} must be positive")
        if self.max_leg_extension > 1.0:
            raise ValueError("IKConfig.max_leg_extension must be at most 1")


@functools.cache
def _foot_corners() -> np.ndarray:
    """(8, 3) corners, metres, of the foot's collision box in the ankle link frame (scaled)."""
    centre, size = hum.collision_box("right_ankle")
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = centre + 0.5 * signs * size
    corners.setflags(write=False)
    return corners


def lowest_sole_heights(foot_positions: np.ndarray, foot_orientations: np.ndarray) -> np.ndarray:
    """Height (...), metres above y = 0, of the lowest corner of each foot's box.

    Args:
        foot_positions: (..., 3) ankle link frame positions, metres.
        foot_orientations: (..., 4) ankle link frame orientations.
    """
    corners = rot.rotate(np.asarray(foot_orientations)[..., None, :], _foot_corners())
    return np.asarray(foot_positions)[..., 1] + corners[..., 1].min(axis=-1)


class IKSolver:
    """Moves humanoid3d body points to world targets with PyBullet's IK (thesis §5.6).

    The solver owns a headless PyBullet instance (``DIRECT``, never the
    display's) holding the IK character of :func:`~eemc.synthesis.ik_urdf.build_ik_urdf`
    with a fixed base.  For each pose it

    1. moves the root to the ``pelvis`` target (the pelvis is placed directly,
       not by IK), as far as planted feet can still reach the ground;
    2. puts the IK character in the pose, converting each spherical joint's
       quaternion to its Z, Y, X angles, so the solution starts from, and stays
       close to, the baseline;
    3. makes the feet targets of their own: a foot without a target keeps its
       baseline world position; a planted foot never goes below its baseline
       height and no foot goes below the floor;
    4. solves every target at once with ``calculateInverseKinematics2``
       (damped least squares over all end effectors together), one step at a
       time.  Only the joints of the chains that lead to a target may move
       (:attr:`Effector.chain`); the others are held by a very large per-joint
       damping and restored exactly;
    5. after each step clamps the moved joints to their limits
       (:data:`~eemc.synthesis.ik_urdf.SPHERICAL_LIMITS_DEG`, the URDF's hinge limits, widened to
       include the baseline angle so that the solver never pushes a joint
       further out than the baseline had it); a step that hit a limit is
       taken again with those joints held;
    6. turns each moved foot back to its baseline world orientation (the
       ankle joint absorbs the change of the shin's direction), so a planted
       sole stays flat where it was;
    7. converts the angles back to quaternions.

    Not thread-safe: use one solver per thread.  Close it (or use it as a
    context manager) to end its PyBullet instance.
    """

    def __init__(self, config: IKConfig = IKConfig()):
        self.config = config
        self._pb = pb = bullet.import_pybullet()
        with bullet.native_stdout_silenced():
            self._client = pb.connect(pb.DIRECT)
            self._body = pb.loadURDF(str(ik_urdf_path()), [0.0, 0.0, 0.0], useFixedBase=True,
                                     globalScaling=hum.SCALE, flags=pb.URDF_MAINTAIN_LINK_ORDER,
                                     physicsClientId=self._client)
        infos = [pb.getJointInfo(self._body, j, physicsClientId=self._client)
                 for j in range(pb.getNumJoints(self._body, physicsClientId=self._client))]
        link_index = {info[12].decode(): j for j, info in enumerate(infos)}
        movable = [j for j, info in enumerate(infos) if info[2] != pb.JOINT_FIXED]
        dof_of = {infos[j][1].decode(): k for k, j in enumerate(movable)}
        self._joints = movable
        self.dof_names: tuple[str, ...] = tuple(infos[j][1].decode() for j in movable)
        """The IK body's revolute joints, in PyBullet's order (the order of ``q``)."""
        self.num_dofs = len(movable)
        lower = np.array([infos[j][8] for j in movable])
        upper = np.array([infos[j][9] for j in movable])
        # A full-circle range is no limit at all: leave such angles free to wrap.
        full = upper - lower >= 2.0 * math.pi - 1e-3
        self._lower = np.where(full, -np.inf, lower)
        self._upper = np.where(full, np.inf, upper)
        self._spherical_dofs = np.array(
            [[dof_of[euler_joint_name(j, a)] for a in EULER_AXES] for j in hum.SPHERICAL_JOINTS])
        self._hinge_dofs = np.array([dof_of[j] for j in hum.HINGE_JOINTS])
        self._joint_dofs = {j: list(self._spherical_dofs[i]) for j, i in hum.SPHERICAL_INDEX.items()}
        self._joint_dofs.update({j: [self._hinge_dofs[i]] for j, i in hum.HINGE_INDEX.items()})
        self._target_links = {name: link_index[link] for name, link in _TARGET_IK_LINKS.items()}
        self._target_slots: dict[int, list[list[float]]] = {}
        self._link_lists: dict[tuple[str, ...], list[int]] = {}
        self._target_sets: dict[tuple[str, ...], tuple] = {}     # :meth:`_target_set`'s, cached
        # The last one-frame solve: (pose, its solution, their joint angles (num_dofs,) each),
        # so the next frame's warm start from it needs no conversion (solve).
        self._last_solve: tuple[Motion, Motion, np.ndarray, np.ndarray] | None = None
        self._last_angles: tuple[np.ndarray, np.ndarray] | None = None
        self._humanoid_links = {name: link_index[name] for name in hum.LINK_NAMES}
        skel = hum.skeleton()
        self._leg_length = skel.bone_length("right_knee") + skel.bone_length("right_ankle")

    # ----------------------------------------------------------- lifecycle
    def close(self) -> None:
        """End the solver's PyBullet instance (idempotent)."""
        if self._client is not None:
            self._pb.disconnect(physicsClientId=self._client)
            self._client = None

    def __enter__(self) -> "IKSolver":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    # ----------------------------------------------------------- public API
    def solve(self, pose: Motion, targets: Mapping[str, np.ndarray],
              start: tuple[Motion, Motion] | None = None, place_feet: bool = True) -> Motion:
        """The one-frame pose ``pose`` with body points moved to ``targets``.

        Args:
            pose: a one-frame :class:`~eemc.motion.Motion` (e.g. ``motion.slice(f, f + 1)``).
            targets: {target name (:data:`TARGET_NAMES` or an alias): (3,) world
                position, metres}.  Missing targets keep their baseline.
            start: (an earlier one-frame pose, its solution): the steps start from ``pose``
                changed as that solution changed its pose (the joint angles' difference),
                for at most ``config.warm_iterations`` steps; None: from ``pose`` itself, for
                at most ``config.max_iterations``.
            place_feet: False for a caller that locks the legs itself afterwards (per-frame
                synthesis: :func:`eemc.synthesis.baseline.finish_feet`): no foot targets
                (they are refused), no bound on the root from the planted feet, the legs'
                joints as in ``pose``.
        Returns:
            A one-frame motion: the new pose.
        Raises:
            ValueError: a pose with more than one frame, an unknown target name,
                a target of the wrong shape or not finite.
        """
        if pose.num_frames != 1:
            raise ValueError(f"solve takes a one-frame pose, got {pose.num_frames} frames; "
                             "use solve_motion")
        per_frame = _canonical_targets(
            {name: np.asarray(value, dtype=float)[None] for name, value in targets.items()}, 1)
        if not place_feet and any(foot in per_frame for foot in FEET):
            raise ValueError("foot targets need place_feet=True")
        guess = None
        if start is not None:
            before, after = start
            last = self._last_solve
            if last is not None and last[0] is before and last[1] is after:
                guess = last[3] - last[2]          # the angles the last solve started and ended at
            else:
                guess = (self._pose_to_q(after.joint_quaternions, after.hinge_angles)
                         - self._pose_to_q(before.joint_quaternions, before.hinge_angles))
        solved = self._solve_frames(pose, per_frame, _ONE_FRAME, guess, place_feet)
        self._last_solve = (pose, solved) + self._last_angles       # (1, num_dofs) each
        return solved

    def solve_motion(self, motion: Motion, targets: Mapping[str, np.ndarray],
                     frames: Sequence[int] | np.ndarray | None = None) -> Motion:
        """``motion`` with the poses of some frames (keyframes) solved for targets.

        Args:
            motion: the baseline.
            targets: {target name or alias: (K, 3) world positions, metres, one
                per keyframe}.  Targets are world positions: when the pelvis
                moves, targets meant to move with the body must include the
                pelvis displacement.
            frames: (K,) indices of the keyframes; every frame when None.
        Returns:
            A new motion; frames not in ``frames`` are unchanged.
        """
        frames = np.arange(motion.num_frames) if frames is None else np.asarray(frames)
        if (frames.ndim != 1 or frames.shape[0] == 0 or not np.issubdtype(frames.dtype, np.integer)
                or np.any(frames < 0) or np.any(frames >= motion.num_frames)):
            raise ValueError(f"frames must be a non-empty 1-D list of frame indices in "
                             f"[0, {motion.num_frames})")
        if np.unique(frames).shape[0] != frames.shape[0]:
            raise ValueError("frames must not repeat")
        return self._solve_frames(motion, _canonical_targets(targets, frames.shape[0]), frames)

    def _solve_frames(self, motion: Motion, targets: dict[str, np.ndarray], frames: np.ndarray,
                      guess: np.ndarray | None = None, place_feet: bool = True) -> Motion:
        """:meth:`solve_motion` on checked arguments (canonical targets, valid frames);
        ``guess`` (K, num_dofs) as in :meth:`_solve_joints`, ``place_feet`` as in :meth:`solve`."""
        if self._client is None:
            raise RuntimeError("the IK solver is closed")
        root_positions = motion.root_positions[frames]
        root_rotations = motion.root_rotations[frames]
        q0 = self._pose_to_q(motion.joint_quaternions[frames], motion.hinge_angles[frames])
        effector_targets = {name: value for name, value in targets.items() if name != "pelvis"}
        feet = [foot for foot in FEET
                if place_feet and (foot in effector_targets or "pelvis" in targets)]
        new_roots = targets.get("pelvis", root_positions)
        foot_orientations = None
        if feet:
            new_roots, foot_orientations = self._place_feet(
                effector_targets, feet, motion, frames, root_positions, new_roots)
        solved = self._solve_joints(motion.joint_quaternions[frames], motion.hinge_angles[frames],
                                    q0, new_roots, root_rotations, effector_targets,
                                    feet, foot_orientations, guess)

        all_roots = np.array(motion.root_positions)
        all_quats = np.array(motion.joint_quaternions)
        all_hinges = np.array(motion.hinge_angles)
        all_roots[frames] = new_roots
        all_quats[frames], all_hinges[frames] = solved
        return motion.replace(root_positions=all_roots, joint_quaternions=all_quats,
                              hinge_angles=all_hinges)

    def link_frames(self, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
        """FK by the IK character: link positions (F, 15, 3) metres and orientations (F, 15, 4).

        The motion's spherical joints go through :func:`quaternion_to_euler_zyx`
        onto the Z, Y, X revolute joints, so this equals the humanoid's own FK
        (:attr:`Motion.link_frames`) exactly when the conversion is right.
        Links in :data:`humanoid.LINK_NAMES` order.
        """
        if self._client is None:
            raise RuntimeError("the IK solver is closed")
        q = self._pose_to_q(motion.joint_quaternions, motion.hinge_angles)
        return self._link_frames(motion.root_positions, motion.root_rotations, q, hum.LINK_NAMES)

    # ------------------------------------------------------------ internals
    def _pose_to_q(self, joint_quaternions: np.ndarray, hinge_angles: np.ndarray) -> np.ndarray:
        """(K, num_dofs) IK joint angles, radians, of (K, 8, 4) quaternions and (K, 4) hinges."""
        q = np.empty((joint_quaternions.shape[0], self.num_dofs))
        q[:, self._spherical_dofs] = quaternion_to_euler_zyx(joint_quaternions)
        q[:, self._hinge_dofs] = hinge_angles
        return q

    def _set_state(self, root_position, root_rotation, q) -> None:
        """Put the IK body in a pose: root (3,) metres, (4,) quaternion, joint angles (num_dofs,)."""
        self._pb.resetBasePositionAndOrientation(self._body, root_position.tolist(),
                                                 root_rotation.tolist(), physicsClientId=self._client)
        self._set_joints(q)

    def _set_joints(self, q: np.ndarray) -> None:
        self._pb.resetJointStatesMultiDof(self._body, self._joints, q[:, None].tolist(),
                                          physicsClientId=self._client)

    def _link_frames(self, root_positions, root_rotations, q, links):
        """World positions (K, L, 3) and orientations (K, L, 4) of humanoid ``links`` (PyBullet FK)."""
        pb = self._pb
        indices = [self._humanoid_links[name] for name in links]
        positions = np.empty((q.shape[0], len(links), 3))
        orientations = np.empty((q.shape[0], len(links), 4))
        for k in range(q.shape[0]):
            self._set_state(root_positions[k], root_rotations[k], q[k])
            states = pb.getLinkStates(self._body, indices, computeForwardKinematics=True,
                                      physicsClientId=self._client)
            positions[k] = [state[4] for state in states]
            orientations[k] = [state[5] for state in states]
        return positions, orientations

    def _place_feet(self, effector_targets, feet, motion, frames, root_positions, new_roots):
        """Fill in and bound the feet targets (edits ``effector_targets``).

        Per keyframe the root moves by a fraction of its requested displacement:
        the largest, up to all of it, at which every planted foot's hip stays
        within ``max_leg_extension`` leg lengths of the foot's target.
        Returns the (K, 3) root positions and the (K, len(feet), 4) baseline
        world orientations of the feet.  The baseline's ankles and hips are the motion's
        own FK (:attr:`Motion.link_frames`, which the IK body reproduces: ``link_frames``).
        """
        config = self.config
        ankles = [hum.LINK_INDEX[FEET[foot]] for foot in feet]
        hips = [hum.LINK_INDEX[FEET[foot].replace("ankle", "hip")] for foot in feet]
        all_positions, all_orientations = motion.link_frames
        positions = all_positions[frames][:, ankles]                   # (K, len(feet), 3)
        orientations = all_orientations[frames][:, ankles]
        lowest = lowest_sole_heights(positions, orientations)          # (K, len(feet))
        planted = lowest <= config.foot_contact_height
        targets = np.stack([np.asarray(effector_targets.get(foot, positions[:, i]), dtype=float)
                            for i, foot in enumerate(feet)], axis=1)
        # A planted sole stays at least as high as it was; a lifted one stays above the floor.
        targets[..., 1] = np.maximum(targets[..., 1], np.where(planted, positions[..., 1],
                                                               positions[..., 1] - lowest))
        for i, foot in enumerate(feet):
            effector_targets[foot] = targets[:, i]
        displacement = new_roots - root_positions
        reach = _reachable_fraction(all_positions[frames][:, hips] - targets,
                                    displacement[:, None], config.max_leg_extension * self._leg_length)
        fraction = np.where(planted, reach, 1.0).min(axis=1)
        return root_positions + fraction[:, None] * displacement, orientations

    def _solve_joints(self, joint_quaternions, hinge_angles, q0, roots, root_rotations,
                      effector_targets, feet, foot_orientations, guess=None):
        """New (K, 8, 4) quaternions and (K, 4) hinge angles; see the class docstring.
        ``guess`` (K, num_dofs): joint-angle changes the steps start from (a warm start)."""
        quats = np.array(joint_quaternions)
        hinges = np.array(hinge_angles)
        self._last_angles = (q0, q0)
        if not effector_targets:
            return quats, hinges
        names = tuple(effector_targets)
        if names not in self._target_sets:
            self._target_sets[names] = self._target_set(names)
        active, spherical, hinge = self._target_sets[names]
        # The same list objects every call: see the note on the target lists below.
        links = self._link_lists.setdefault(names, [self._target_links[name] for name in names])
        points = np.stack(list(effector_targets.values()), axis=1)  # (K, E, 3)
        lower = np.minimum(self._lower, q0)
        upper = np.maximum(self._upper, q0)
        q = np.array(q0)
        # PyBullet 3.2.7's calculateInverseKinematics2 keeps a reference to the link list and
        # every target sequence it is given, so fresh lists are never freed (per-frame synthesis
        # makes dozens of calls a second); the same lists are reused, targets refilled in place.
        slots = self._target_slots.setdefault(len(links), [[0.0, 0.0, 0.0] for _ in links])
        for k in range(q0.shape[0]):
            for slot, point in zip(slots, points[k].tolist()):
                slot[:] = point
            start = None if guess is None else np.clip(
                np.where(active, q0[k] + guess[k], q0[k]), lower[k], upper[k])
            q[k] = self._solve_keyframe(roots[k], root_rotations[k], q0[k], lower[k], upper[k],
                                        active, links, slots, start)
        # The moved joints' angles before their quaternions (the next one-frame solve's warm
        # start reads them: solve); the others are q0's.
        self._last_angles = (q0, q)
        quats[:, spherical] = euler_zyx_to_quaternion(q[:, self._spherical_dofs[spherical]])
        hinges[:, hinge] = q[:, self._hinge_dofs[hinge]]
        if feet:
            self._keep_foot_orientations(feet, root_rotations, quats, hinges, foot_orientations,
                                         lower, upper)
        return quats, hinges

    def _target_set(self, names: tuple[str, ...]) -> tuple[np.ndarray, list[int], list[int]]:
        """What a set of effectors moves: the (num_dofs,) mask of the IK angles on their
        chains, and the indices of those chains' spherical and hinge joints."""
        moved_joints = sorted({joint for name in names for joint in EFFECTORS[name].chain})
        active = np.zeros(self.num_dofs, dtype=bool)
        for joint in moved_joints:
            active[self._joint_dofs[joint]] = True
        spherical = [hum.SPHERICAL_INDEX[j] for j in moved_joints if j in hum.SPHERICAL_INDEX]
        hinge = [hum.HINGE_INDEX[j] for j in moved_joints if j in hum.HINGE_INDEX]
        active.setflags(write=False)
        return active, spherical, hinge

    def _solve_keyframe(self, root, root_rotation, q0, lower, upper, active, links, points,
                        start=None):
        """(num_dofs,) joint angles placing ``links`` at ``points`` [[x, y, z], ...], metres,
        stepping from ``start`` (``config.warm_iterations`` steps at most) or from ``q0``.

        Projected damped least squares: PyBullet takes one DLS step at a time
        (it knows nothing of joint limits), and after each step the moved
        joints are clamped to their limits.  A step that pushed joints past a
        limit is taken again with those joints held, so that the other joints
        make up for them (an active set that is rebuilt at every step).
        """
        config = self.config
        free = np.where(active, config.active_damping, config.locked_damping)
        free_list = free.tolist()
        q = q0 if start is None else start
        self._set_state(root, root_rotation, q)
        steps = config.max_iterations if start is None else config.warm_iterations
        for step_number in range(steps):
            start, damping = q, free_list
            if step_number:
                self._set_joints(start)
            for attempt in range(2):
                step = self._pb.calculateInverseKinematics2(
                    self._body, links, points, jointDamping=damping, maxNumIterations=1,
                    physicsClientId=self._client)
                unclamped = np.where(active, step, start)
                new = np.clip(unclamped, lower, upper)
                clamped = active & (new != unclamped)
                if attempt or not clamped.any():
                    break
                # Put the clamped joints at their limits, hold them there and step again.
                start = np.where(clamped, new, q)
                damping = np.where(clamped, config.locked_damping, free).tolist()
                self._set_joints(start)
            if not np.isfinite(new).all():
                break  # PyBullet's step broke down: keep the last finite angles
            change = np.abs(new - q).max()
            q = new
            if change < config.convergence_angle:
                break
        return q

    def _keep_foot_orientations(self, feet, root_rotations, quats, hinges, foot_orientations,
                                lower, upper) -> None:
        """Set the ankle joints so the feet keep their world orientations (edits ``quats``).

        ``foot_orientations`` (K, len(feet), 4) are the baseline world
        orientations; the hips and knees in ``quats``/``hinges`` are the solved ones.
        """
        sides = [foot.split("_")[0] for foot in feet]
        hips = [hum.SPHERICAL_INDEX[f"{side}_hip"] for side in sides]
        knees = [hum.HINGE_INDEX[f"{side}_knee"] for side in sides]
        ankles = [hum.SPHERICAL_INDEX[FEET[foot]] for foot in feet]
        knee_rotations = rot.from_axis_angle(hum.HINGE_AXIS, hinges[:, knees])
        shins = rot.multiply(root_rotations[:, None], rot.multiply(quats[:, hips], knee_rotations))
        local = rot.multiply(rot.conjugate(shins), foot_orientations)
        dofs = self._spherical_dofs[ankles]
        angles = np.clip(quaternion_to_euler_zyx(local), lower[:, dofs], upper[:, dofs])
        quats[:, ankles] = euler_zyx_to_quaternion(angles)


def _reachable_fraction(offset: np.ndarray, displacement: np.ndarray, reach: float) -> np.ndarray:
    """Largest a (...) in [0, 1] with |offset + a * displacement| <= max(reach, |offset|).

    ``offset`` (..., 3) is hip minus foot target, metres; ``displacement`` (..., 3)
    the root's requested move.  A leg already longer than ``reach`` may not get longer.
    """
    reach = np.maximum(reach, np.linalg.norm(offset, axis=-1))
    a = np.sum(displacement * displacement, axis=-1)
    b = np.sum(offset * displacement, axis=-1)
    c = np.sum(offset * offset, axis=-1) - reach * reach
    safe_a = np.where(a > 0.0, a, 1.0)
    root = (-b + np.sqrt(np.maximum(b * b - a * c, 0.0))) / safe_a
    return np.where(a > 0.0, np.clip(root, 0.0, 1.0), 1.0)


class SolverOwner:
    """Base of the synthesizers: holds an :class:`IKSolver` in ``_solver`` and closes it
    on :meth:`close` (or leaving a ``with`` block) when it made it itself
    (``_owns_solver``); a solver passed in is the caller's to close."""

    _solver: IKSolver | None
    _owns_solver: bool

    def close(self) -> None:
        if self._owns_solver and self._solver is not None:
            self._solver.close()
            self._solver = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

"""The chest's two rules of ours, each scaled in every frame (RuleSet.every_frame): the twist
(c8), its turn about its own long axis (eemc.synthesis.rules.twist_chest), and the sway (c9),
its sideways bend over the pelvis (eemc.synthesis.rules.sway_chest)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.motion import load_motion
from eemc.synthesis.pose_offsets import PoseArrays
from eemc.synthesis.rules import RULES, RuleCoefficients, RuleConfig, sway_chest, twist_chest

WALK = (Path(__file__).resolve().parents[1] / "fixtures" / "bandai" / "converted"
        / "dataset-1_walk_normal_001.json")
CHEST = hum.SPHERICAL_INDEX["chest"]
SIDEWAYS = np.array([0.0, 0.0, 1.0])


def _with_chest(pose: PoseArrays, chest: np.ndarray) -> PoseArrays:
    quats = np.array(pose.joint_quaternions)
    quats[:, CHEST] = chest
    return pose._replace(joint_quaternions=quats)


@pytest.fixture(scope="module")
def pose():
    return PoseArrays.of(load_motion(WALK).slice(0, 4))


def _same_rotation(a: np.ndarray, b: np.ndarray) -> None:
    """Quaternions (..., 4) equal up to sign."""
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0.0, -1.0, 1.0)
    np.testing.assert_allclose(a * sign, b, atol=1e-12)


def test_a_turn_about_the_long_axis_is_multiplied_and_a_lean_is_kept(pose):
    # Frame by frame: a lean forward (about the sideways axis) of 0.3 rad after a twist of
    # 0, 0.1, -0.2 and 2.5 rad about the chest's own up axis (chest = lean * twist).
    angles = np.array([0.0, 0.1, -0.2, 2.5])
    lean = rot.from_axis_angle(SIDEWAYS, np.full(4, 0.3))
    chest = rot.multiply(lean, rot.from_axis_angle(rot.UP, angles))
    edited = twist_chest(_with_chest(pose, chest), 1.5)
    _same_rotation(edited.joint_quaternions[:, CHEST],
                   rot.multiply(lean, rot.from_axis_angle(rot.UP, 1.5 * angles)))
    square = twist_chest(_with_chest(pose, chest), 0.0)
    _same_rotation(square.joint_quaternions[:, CHEST], lean)
    # Everything else is the pose's own: the root, the other joints, the hinges.
    others = [i for i in range(pose.joint_quaternions.shape[1]) if i != CHEST]
    np.testing.assert_array_equal(edited.joint_quaternions[:, others],
                                  pose.joint_quaternions[:, others])
    np.testing.assert_array_equal(edited.root_positions, pose.root_positions)
    np.testing.assert_array_equal(edited.hinge_angles, pose.hinge_angles)


def test_a_factor_of_one_leaves_the_pose_and_a_quaternion_sign_changes_nothing(pose):
    assert twist_chest(pose, 1.0) is pose
    chest = rot.from_axis_angle(rot.UP, np.full(4, 0.4))
    flipped = twist_chest(_with_chest(pose, -chest), 2.0)
    _same_rotation(flipped.joint_quaternions[:, CHEST], rot.from_axis_angle(rot.UP, np.full(4, 0.8)))


def test_every_frame_follows_c8_its_gain_and_the_intensity(pose):
    chest = rot.from_axis_angle(rot.UP, np.full(4, 0.2))
    twisted = _with_chest(pose, chest)

    def angle(coefficients, config=RuleConfig(), intensity=1.0):
        q = RULES.every_frame(twisted, coefficients, config, intensity).joint_quaternions[:, CHEST]
        return 2.0 * np.arctan2(q[:, 1], q[:, 3])

    np.testing.assert_allclose(angle(RuleCoefficients()), 0.2, atol=1e-12)
    np.testing.assert_allclose(angle(RuleCoefficients(c8=1.5)), 0.2 * 2.0, atol=1e-12)  # gain 2
    np.testing.assert_allclose(angle(RuleCoefficients(c8=1.5), intensity=0.5), 0.2 * 1.5,
                               atol=1e-12)
    np.testing.assert_allclose(angle(RuleCoefficients(c8=1.2), RuleConfig(twist_gain=1.0)),
                               0.2 * 1.2, atol=1e-12)
    np.testing.assert_allclose(angle(RuleCoefficients(c8=0.2)), 0.0, atol=1e-12)  # not below 0


def test_a_sideways_bend_is_multiplied_and_the_twist_is_kept(pose):
    # Frame by frame: a bend about the chest's forward axis of 0.1, -0.2, 0.3 and 0 rad after
    # a twist of 0.25 rad about its own up axis (chest = bend * twist).
    angles = np.array([0.1, -0.2, 0.3, 0.0])
    twist = rot.from_axis_angle(rot.UP, np.full(4, 0.25))
    chest = rot.multiply(rot.from_axis_angle(rot.FORWARD, angles), twist)
    edited = sway_chest(_with_chest(pose, chest), 2.0)
    _same_rotation(edited.joint_quaternions[:, CHEST],
                   rot.multiply(rot.from_axis_angle(rot.FORWARD, 2.0 * angles), twist))
    upright = sway_chest(_with_chest(pose, chest), 0.0)
    _same_rotation(upright.joint_quaternions[:, CHEST], twist)
    others = [i for i in range(pose.joint_quaternions.shape[1]) if i != CHEST]
    np.testing.assert_array_equal(edited.joint_quaternions[:, others],
                                  pose.joint_quaternions[:, others])
    np.testing.assert_array_equal(edited.root_positions, pose.root_positions)
    np.testing.assert_array_equal(edited.hinge_angles, pose.hinge_angles)


def test_a_forward_lean_is_not_a_sway(pose):
    lean = rot.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.full(4, 0.4))
    assert sway_chest(pose, 1.0) is pose
    _same_rotation(sway_chest(_with_chest(pose, lean), 2.0).joint_quaternions[:, CHEST], lean)
    _same_rotation(sway_chest(_with_chest(pose, -lean), 0.0).joint_quaternions[:, CHEST], lean)


def test_every_frame_follows_c9_its_gain_and_the_intensity(pose):
    bent = _with_chest(pose, rot.from_axis_angle(rot.FORWARD, np.full(4, 0.2)))

    def angle(coefficients, config=RuleConfig(), intensity=1.0):
        q = RULES.every_frame(bent, coefficients, config, intensity).joint_quaternions[:, CHEST]
        return 2.0 * np.arctan2(q[:, 0], q[:, 3])

    np.testing.assert_allclose(angle(RuleCoefficients()), 0.2, atol=1e-12)
    np.testing.assert_allclose(angle(RuleCoefficients(c9=1.5)), 0.2 * 1.5, atol=1e-12)  # gain 1
    np.testing.assert_allclose(angle(RuleCoefficients(c9=1.5), intensity=0.5), 0.2 * 1.25,
                               atol=1e-12)
    np.testing.assert_allclose(angle(RuleCoefficients(c9=1.2), RuleConfig(sway_gain=2.0)),
                               0.2 * 1.4, atol=1e-12)
    np.testing.assert_allclose(angle(RuleCoefficients(c9=0.2), RuleConfig(sway_gain=2.0)), 0.0,
                               atol=1e-12)                                   # not below 0

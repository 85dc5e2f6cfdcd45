"""Bandai -> humanoid3d retargeting on the shipped real clips: quality figures and independent checks."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.bvh import read_bvh
from eemc.conversion_quality import measure
from eemc.errors import InputError
from eemc.motion import load_motion
from eemc.retarget import (bandai_pose, bvh_file_to_motion, bvh_to_motion, frame_from_axes,
                           leg_length_ratio)

BANDAI = Path(__file__).parent / "fixtures" / "bandai"
CLIPS = sorted(p.stem for p in BANDAI.glob("*.bvh"))
WALKS = [c for c in CLIPS if "_walk_" in c]


@pytest.fixture(scope="module")
def converted():
    """clip name -> (Bvh, Motion)."""
    out = {}
    for name in CLIPS:
        bvh = read_bvh(BANDAI / f"{name}.bvh")
        out[name] = (bvh, bvh_to_motion(bvh, name))
    return out


def test_fixtures_present():
    expected = {"dataset-1_walk_normal_001", "dataset-1_run_normal_001", "dataset-1_walk_sad_001"}
    assert expected <= set(CLIPS)


@pytest.mark.parametrize("name", CLIPS)
def test_quality_figures_meet_the_issue_criteria(converted, name):
    bvh, motion = converted[name]
    quality = measure(bvh, motion)
    assert quality.failures() == []
    # Far inside the 10 degree criterion: a regression shows up here first.
    assert max(quality.bone_error_degrees.values()) < 2.0
    assert 0.0 <= quality.min_ankle_height <= 0.12
    assert quality.lowest_sole_point > -0.04  # feet barely tip into the floor
    assert motion.duration == pytest.approx((bvh.num_frames - 1) * bvh.frame_time)


@pytest.mark.parametrize("name", CLIPS)
def test_left_stays_left(converted, name):
    """Left of the direction of travel (up x travel) for the actor's _L and humanoid3d's left_*."""
    bvh, motion = converted[name]
    pose = bandai_pose(bvh)
    travel = motion.root_positions[-1] - motion.root_positions[0]
    travel[1] = 0.0
    left_dir = np.cross(rot.UP, travel / np.linalg.norm(travel))
    positions = motion.link_positions
    for bandai, link in (("UpperLeg", "hip"), ("UpperArm", "shoulder"), ("Foot", "ankle"),
                         ("Hand", "wrist")):
        actor = (pose.position(f"{bandai}_L") - pose.position(f"{bandai}_R")) @ left_dir
        character = (positions[:, hum.LINK_INDEX[f"left_{link}"]]
                     - positions[:, hum.LINK_INDEX[f"right_{link}"]]) @ left_dir
        # Walkers put their feet almost on one line, so only the means are clear for feet and hands.
        assert actor.mean() > 0.0 and character.mean() > 0.0, link
        if link in ("hip", "shoulder"):
            assert np.all(actor > 0.05) and np.all(character > 0.05), link


@pytest.mark.parametrize("name", WALKS)
def test_character_faces_where_it_walks(converted, name):
    _, motion = converted[name]
    travel = motion.root_positions[-1] - motion.root_positions[0]
    facing = rot.rotate(motion.root_rotations, rot.FORWARD)
    cosine = (facing[:, [0, 2]] @ travel[[0, 2]]) / (
        np.linalg.norm(facing[:, [0, 2]], axis=1) * np.linalg.norm(travel[[0, 2]]))
    assert np.mean(cosine) > 0.95


def test_speeds_scale_with_the_leg_length_ratio(converted):
    """No frame-time bug: the neutral walk keeps the actor's ~1.25 m/s times ~1.04."""
    bvh, motion = converted["dataset-1_walk_normal_001"]
    pose = bandai_pose(bvh)
    ratio = leg_length_ratio(pose)
    assert ratio == pytest.approx(1.038, abs=0.01)
    hips = pose.position("Hips")
    actor_speed = np.linalg.norm(hips[-1, [0, 2]] - hips[0, [0, 2]]) / motion.duration
    character_speed = np.linalg.norm(
        motion.root_positions[-1, [0, 2]] - motion.root_positions[0, [0, 2]]) / motion.duration
    assert 1.1 < actor_speed < 1.4
    assert character_speed == pytest.approx(actor_speed * ratio, rel=0.02)


@pytest.mark.parametrize("name", CLIPS)
def test_hinges_follow_deepmimic_signs_and_the_actors_bend(converted, name):
    bvh, motion = converted[name]
    pose = bandai_pose(bvh)
    for side, bandai in (("right", "R"), ("left", "L")):
        knee = motion.hinge_angles[:, hum.HINGE_INDEX[f"{side}_knee"]]
        elbow = motion.hinge_angles[:, hum.HINGE_INDEX[f"{side}_elbow"]]
        assert np.all(knee <= 0.0) and np.all(elbow >= 0.0)
        thigh = pose.position(f"LowerLeg_{bandai}") - pose.position(f"UpperLeg_{bandai}")
        shin = pose.position(f"Foot_{bandai}") - pose.position(f"LowerLeg_{bandai}")
        actor_bend = np.arccos(np.sum(thigh * shin, -1) / np.linalg.norm(thigh, axis=-1)
                               / np.linalg.norm(shin, axis=-1))
        assert np.degrees(np.abs(-knee - actor_bend)).mean() < 2.0
    max_flexion = np.degrees(-motion.hinge_angles[:, hum.HINGE_INDEX["right_knee"]].min())
    assert 40.0 < max_flexion < 130.0  # a walk or run swings the knee well past 40 deg


def test_turning_the_actor_turns_only_the_character(converted):
    """Rotating the whole clip 90 deg about the vertical leaves every joint rotation unchanged."""
    bvh, motion = converted["dataset-1_walk_sad_001"]
    column = bvh.channel_columns(bvh.joint_index("joint_Root"))["Yrotation"]
    turned_motion = np.array(bvh.motion)
    turned_motion[:, column] += 90.0
    turned = bvh_to_motion(dataclasses.replace(bvh, motion=turned_motion))
    assert np.allclose(rot.angle_between(turned.joint_quaternions, motion.joint_quaternions), 0.0,
                       atol=1e-5)
    assert np.allclose(turned.hinge_angles, motion.hinge_angles, atol=1e-6)
    quarter = rot.from_axis_angle(rot.UP, np.pi / 2)
    assert np.allclose(turned.root_positions, rot.rotate(quarter, motion.root_positions), atol=1e-6)
    assert np.allclose(rot.angle_between(turned.root_rotations,
                                         rot.multiply(quarter, motion.root_rotations)), 0, atol=1e-5)


@pytest.mark.parametrize("name", CLIPS)
def test_shipped_converted_fixtures_match_the_converter(name):
    """tests/fixtures/bandai/converted/*.json are this converter's output (regenerate if not)."""
    shipped = load_motion(BANDAI / "converted" / f"{name}.json")
    fresh = bvh_file_to_motion(BANDAI / f"{name}.bvh")
    assert np.allclose(shipped.to_frame_vectors(), fresh.to_frame_vectors(), atol=2e-6)


def test_a_skeleton_without_bandai_joints_is_refused():
    tiny = Path(__file__).parent / "fixtures" / "tiny.bvh"
    with pytest.raises(InputError, match=r"tiny\.bvh: no skeleton map fits this BVH \(bandai: "
                                         r"no .*cmu: no .*--skeleton-map"):
        bvh_file_to_motion(tiny)


def test_frame_from_axes_builds_rotations():
    rng = np.random.default_rng(1)
    primary, secondary = rng.normal(size=(2, 20, 3))
    for first, second in ((1, 2), (0, 2), (2, 1), (1, 0)):
        frame = frame_from_axes(primary, first, secondary, second)
        assert np.allclose(frame.transpose(0, 2, 1) @ frame, np.eye(3), atol=1e-9)
        assert np.allclose(np.linalg.det(frame), 1.0)
        direction = primary / np.linalg.norm(primary, axis=1, keepdims=True)
        assert np.allclose(frame[:, :, first], direction)
        assert np.all(np.sum(frame[:, :, second] * secondary, axis=1) > 0)

"""The IK solver (eemc.synthesis.ik, thesis §5.6) on pybullet_data's humanoid3d walk."""
import glob
import os
import xml.etree.ElementTree as ET

import numpy as np
import pybullet_data
import pytest
from scipy.spatial.transform import Rotation

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.motion import load_motion
from eemc.synthesis import ik, ik_urdf


@pytest.fixture(scope="module")
def solver():
    with ik.IKSolver() as instance:
        yield instance


def _point(motion, name, frame=0):
    return ik.target_points(motion)[frame, ik.TARGET_NAMES.index(name)]


# ------------------------------------------------------------------ the URDF
def test_generated_urdf_replaces_each_spherical_joint_by_z_y_x_revolute_joints():
    robot = ET.fromstring(ik_urdf.build_ik_urdf())
    joints = {joint.get("name"): joint for joint in robot.findall("joint")}
    assert not [name for name, joint in joints.items() if joint.get("type") == "spherical"]
    skel = hum.skeleton()
    for name in hum.SPHERICAL_JOINTS:
        chain = [joints[f"{name}_{axis}"] for axis in ("z", "y", "x")]
        assert [j.get("type") for j in chain] == ["revolute"] * 3
        assert [j.find("axis").get("xyz") for j in chain] == ["0 0 1", "0 1 0", "1 0 0"]
        # parent -> z -> y -> x -> the original child link, all at the original joint's origin
        parent = hum.LINK_NAMES[skel.parents[hum.LINK_INDEX[name]]]
        assert chain[0].find("parent").get("link") == parent
        assert chain[0].find("child").get("link") == chain[1].find("parent").get("link")
        assert chain[1].find("child").get("link") == chain[2].find("parent").get("link")
        assert chain[2].find("child").get("link") == name
        origin = np.array([float(v) for v in chain[0].find("origin").get("xyz").split()])
        np.testing.assert_allclose(origin * hum.SCALE, skel.offsets[hum.LINK_INDEX[name]])
        for joint, (lower, upper) in zip(chain, ik_urdf.SPHERICAL_LIMITS_DEG[name]):
            limit = joint.find("limit")
            assert float(limit.get("lower")) == pytest.approx(np.radians(lower))
            assert float(limit.get("upper")) == pytest.approx(np.radians(upper))
    for name in hum.HINGE_JOINTS:
        assert joints[name].get("type") == "revolute"
        limit = joints[name].find("limit")
        assert (float(limit.get("lower")), float(limit.get("upper"))) == (
            skel.lower_limits[hum.LINK_INDEX[name]], skel.upper_limits[hum.LINK_INDEX[name]])


def test_generated_urdf_loads_in_pybullet_with_three_dofs_per_spherical_joint(solver):
    names = list(solver.dof_names)
    assert solver.num_dofs == len(names) == 3 * hum.NUM_SPHERICAL + hum.NUM_HINGE
    assert set(hum.HINGE_JOINTS) <= set(names)
    for name in hum.SPHERICAL_JOINTS:
        z, y, x = (names.index(f"{name}_{axis}") for axis in ("z", "y", "x"))
        assert z + 1 == y and y + 1 == x  # consecutive, Z first (nearest the parent)


def test_ik_urdf_file_is_cached_and_holds_the_generated_text():
    path = ik_urdf.ik_urdf_path()
    assert path.read_text() == ik_urdf.build_ik_urdf()
    assert ik_urdf.ik_urdf_path() == path


def test_joint_limits_hold_the_locomotion_clips():
    """The limits cover the locomotion the system edits (acrobatics such as backflip or
    roll go past them; the solver widens each keyframe's limits to its baseline)."""
    data = os.path.join(pybullet_data.getDataPath(), "data", "motions")
    fixtures = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                            "fixtures", "bandai", "converted")
    paths = [os.path.join(data, "humanoid3d_walk.txt"), os.path.join(data, "humanoid3d_run.txt")]
    paths += sorted(glob.glob(os.path.join(fixtures, "*.json")))
    for path in paths:
        motion = load_motion(path)
        angles = np.degrees(ik_urdf.quaternion_to_euler_zyx(motion.joint_quaternions))
        for name, i in hum.SPHERICAL_INDEX.items():
            lower, upper = np.array(ik_urdf.SPHERICAL_LIMITS_DEG[name]).T
            assert np.all((angles[:, i] >= lower) & (angles[:, i] <= upper)), (path, name)
    assert len(paths) >= 5


# ---------------------------------------------------------------- Euler angles
def test_euler_round_trip_and_scipy_agreement():
    quats = rot.normalize(np.random.default_rng(0).normal(size=(500, 4)))
    angles = ik_urdf.quaternion_to_euler_zyx(quats)
    assert np.all(np.abs(angles[:, 1]) <= np.pi / 2 + 1e-12)
    back = ik_urdf.euler_zyx_to_quaternion(angles)
    np.testing.assert_allclose(rot.angle_between(back, quats), 0.0, atol=1e-7)
    # intrinsic Z-Y'-X'': SciPy's upper-case "ZYX", both ways
    scipy_quats = Rotation.from_euler("ZYX", angles).as_quat()
    np.testing.assert_allclose(rot.angle_between(back, scipy_quats), 0.0, atol=1e-7)
    np.testing.assert_allclose(angles, Rotation.from_quat(quats).as_euler("ZYX"), atol=1e-9)


def test_euler_of_single_axis_rotations_and_gimbal_lock():
    for axis, column in (([0, 0, 1], 0), ([0, 1, 0], 1), ([1, 0, 0], 2)):
        angles = ik_urdf.quaternion_to_euler_zyx(rot.from_axis_angle(np.array(axis, float), 0.3))
        expected = np.zeros(3)
        expected[column] = 0.3
        np.testing.assert_allclose(angles, expected, atol=1e-12)
    # pitch of exactly +-90 degrees: z and x turn about the same axis; the rotation survives
    for pitch in (np.pi / 2, -np.pi / 2):
        q = ik_urdf.euler_zyx_to_quaternion(np.array([0.4, pitch, -0.2]))
        angles = ik_urdf.quaternion_to_euler_zyx(q)
        assert np.all(np.isfinite(angles))
        assert rot.angle_between(ik_urdf.euler_zyx_to_quaternion(angles), q) < 1e-6


def test_euler_angles_on_the_ik_body_reproduce_the_humanoid_fk(solver, deepmimic_walk):
    """Random spherical-joint quaternions -> Euler -> PyBullet revolute chains = numpy FK."""
    rng = np.random.default_rng(1)
    num = 20
    pose = deepmimic_walk.slice(0, num).replace(
        root_rotations=rot.normalize(rng.normal(size=(num, 4))),
        joint_quaternions=rot.normalize(rng.normal(size=(num, hum.NUM_SPHERICAL, 4))),
        hinge_angles=rng.uniform(-3.0, 3.0, (num, hum.NUM_HINGE)))
    positions, orientations = solver.link_frames(pose)
    np.testing.assert_allclose(positions, pose.link_positions, atol=1e-6)
    assert np.degrees(rot.angle_between(orientations, pose.link_frames[1])).max() < 1e-3


# ------------------------------------------------------------------- solving
def test_no_op_targets_return_the_pose(solver, deepmimic_walk):
    frames = np.arange(0, deepmimic_walk.num_frames, 4)
    points = ik.target_points(deepmimic_walk)[frames]
    targets = {name: points[:, i] for i, name in enumerate(ik.TARGET_NAMES)}
    result = solver.solve_motion(deepmimic_walk, targets, frames)
    np.testing.assert_allclose(result.link_positions, deepmimic_walk.link_positions, atol=1e-3)
    np.testing.assert_allclose(result.root_positions, deepmimic_walk.root_positions)


def test_moving_a_wrist_moves_only_that_arm(solver, deepmimic_walk):
    offset = np.array([0.04, 0.03, 0.02])
    for frame in (0, 13, 27):
        pose = deepmimic_walk.slice(frame, frame + 1)
        target = _point(pose, "right_hand") + offset
        result = solver.solve(pose, {"right_wrist": target})
        assert np.linalg.norm(_point(result, "right_hand") - target) < 0.01
        moved = np.linalg.norm(result.link_positions[0] - pose.link_positions[0], axis=-1)
        arm = [hum.LINK_INDEX["right_elbow"], hum.LINK_INDEX["right_wrist"]]
        assert np.all(np.delete(moved, arm) < 1e-6)  # only the right shoulder and elbow turned
        # the nearly straight arm of a walk swings at the shoulder as well as bending
        assert moved[hum.LINK_INDEX["right_elbow"]] < 2.0 * np.linalg.norm(offset)


def test_a_warm_start_follows_a_moving_target_in_fewer_steps(solver, deepmimic_walk):
    """Per-frame mode: each frame starts from the last frame's solution (three steps at most,
    not ten) and still reaches a target that moves with the hand."""
    offset = np.array([0.04, 0.03, 0.02])
    start, errors = None, []
    for frame in range(0, 12):
        pose = deepmimic_walk.slice(frame, frame + 1)
        target = _point(pose, "right_hand") + offset
        result = solver.solve(pose, {"right_wrist": target}, start=start)
        start = (pose, result)
        errors.append(np.linalg.norm(_point(result, "right_hand") - target))
        moved = np.linalg.norm(result.link_positions[0] - pose.link_positions[0], axis=-1)
        arm = [hum.LINK_INDEX["right_elbow"], hum.LINK_INDEX["right_wrist"]]
        assert np.all(np.delete(moved, arm) < 1e-6)  # the warm start moves only what the solve may
    assert solver.config.warm_iterations < solver.config.max_iterations
    assert max(errors[1:]) < 0.01 and errors[-1] < 0.005


def test_the_warm_start_from_the_last_solve_is_the_one_read_from_its_poses(solver, deepmimic_walk):
    """The solver remembers its last one-frame solve, so the next frame's warm start needs no
    angle conversion; a start given as copies of the same poses (not remembered) is converted
    from them, and both give the same answer."""
    offsets = {"right_hand": np.array([0.04, 0.03, 0.02]), "left_foot": np.array([0.0, 0.02, 0.03])}
    first = deepmimic_walk.slice(3, 4)
    solved = solver.solve(first, {n: _point(first, n) + o for n, o in offsets.items()})
    copies = (first.replace(root_positions=np.array(first.root_positions)),
              solved.replace(root_positions=np.array(solved.root_positions)))
    pose = deepmimic_walk.slice(4, 5)
    targets = {n: _point(pose, n) + o for n, o in offsets.items()}
    remembered = solver.solve(pose, targets, start=(first, solved))
    solver.solve(first, {n: _point(first, n) + o for n, o in offsets.items()})  # forget it
    converted = solver.solve(pose, targets, start=copies)
    np.testing.assert_allclose(remembered.link_positions, converted.link_positions, atol=1e-9)


def test_chest_and_neck_targets(solver, deepmimic_walk):
    pose = deepmimic_walk.slice(5, 6)
    forward = rot.rotate(pose.root_rotations[0], rot.FORWARD)
    chest = _point(pose, "chest") + 0.02 * forward
    neck = _point(pose, "neck") + 0.03 * forward
    result = solver.solve(pose, {"chest": chest, "neck": neck})
    assert np.linalg.norm(_point(result, "chest") - chest) < 0.005
    assert np.linalg.norm(_point(result, "neck") - neck) < 0.005
    legs = [hum.LINK_INDEX[n] for n in ("right_knee", "right_ankle", "left_knee", "left_ankle")]
    np.testing.assert_allclose(result.link_positions[0, legs], pose.link_positions[0, legs])


def test_lowered_pelvis_keeps_planted_feet(solver, deepmimic_walk):
    drop = np.array([0.0, -0.05, 0.0])
    result = solver.solve_motion(deepmimic_walk, {"pelvis": deepmimic_walk.root_positions + drop})
    np.testing.assert_allclose(result.root_positions, deepmimic_walk.root_positions + drop)
    positions, orientations = deepmimic_walk.link_frames
    new_positions, new_orientations = result.link_frames
    for ankle in ("left_ankle", "right_ankle"):
        link = hum.LINK_INDEX[ankle]
        before = ik.lowest_sole_heights(positions[:, link], orientations[:, link])
        after = ik.lowest_sole_heights(new_positions[:, link], new_orientations[:, link])
        np.testing.assert_allclose(new_positions[:, link], positions[:, link], atol=0.01)
        assert np.all(after >= np.minimum(before, 0.0) - 1e-4)  # no new floor penetration
        planted = before <= ik.IKConfig.foot_contact_height
        assert planted.any()
        assert np.all(new_positions[planted, link, 1] >= positions[planted, link, 1] - 1e-4)
        # the sole keeps its world orientation, so it stays flat where it was
        turned = rot.angle_between(new_orientations[:, link], orientations[:, link])
        assert np.degrees(turned).max() < 0.5
    knees = [hum.HINGE_INDEX["left_knee"], hum.HINGE_INDEX["right_knee"]]
    assert np.all(result.hinge_angles[:, knees] <= deepmimic_walk.hinge_angles[:, knees] + 1e-9)


def test_raised_pelvis_stops_where_planted_feet_can_still_reach_the_ground(solver, deepmimic_walk):
    result = solver.solve_motion(deepmimic_walk,
                                 {"pelvis": deepmimic_walk.root_positions + [0.0, 0.2, 0.0]})
    rise = result.root_positions[:, 1] - deepmimic_walk.root_positions[:, 1]
    assert np.all(rise >= -1e-9) and np.all(rise < 0.2)
    positions, orientations = deepmimic_walk.link_frames
    for ankle in ("left_ankle", "right_ankle"):
        link = hum.LINK_INDEX[ankle]
        planted = ik.lowest_sole_heights(positions[:, link], orientations[:, link]) <= 0.02
        drift = np.linalg.norm(result.link_positions[planted, link] - positions[planted, link], axis=-1)
        assert drift.max() < 0.01


def test_a_solve_without_the_feet_leaves_the_legs_and_the_raised_root_to_the_caller(
        solver, deepmimic_walk):
    pose = deepmimic_walk.slice(5, 6)
    raised = pose.root_positions[0] + [0.0, 0.2, 0.0]
    hand = _point(pose, "right_hand") + [0.03, 0.2, 0.0]      # carried up with the root
    result = solver.solve(pose, {"pelvis": raised, "right_wrist": hand}, place_feet=False)
    # the root goes all the way (no planted foot bounds it) and the legs keep their angles
    assert np.allclose(result.root_positions[0], raised)
    legs = [hum.SPHERICAL_INDEX[j] for j in ("left_hip", "right_hip", "left_ankle", "right_ankle")]
    assert np.allclose(result.joint_quaternions[0, legs], pose.joint_quaternions[0, legs])
    knees = [hum.HINGE_INDEX["left_knee"], hum.HINGE_INDEX["right_knee"]]
    assert np.allclose(result.hinge_angles[0, knees], pose.hinge_angles[0, knees])
    assert np.linalg.norm(_point(result, "right_hand") - hand) < 0.01
    with_feet = solver.solve(pose, {"pelvis": raised})
    assert with_feet.root_positions[0, 1] < raised[1]          # the default bounds it
    with pytest.raises(ValueError, match="place_feet"):
        solver.solve(pose, {"left_foot": _point(pose, "left_foot")}, place_feet=False)


def test_joint_limits_are_respected(solver, deepmimic_walk):
    points = ik.target_points(deepmimic_walk)
    knee_clamped = False
    for frame in range(0, deepmimic_walk.num_frames, 3):
        pose = deepmimic_walk.slice(frame, frame + 1)
        shoulder = pose.link_positions[0, hum.LINK_INDEX["right_shoulder"]]
        hand = points[frame, ik.TARGET_NAMES.index("right_hand")]
        # beyond the arm's reach and the leg's: straightening would overshoot past the limits
        outwards = (hand - shoulder) / np.linalg.norm(hand - shoulder)
        reach_out = shoulder + 0.5 * outwards + [0.1, 0.0, 0.3]
        kick = points[frame, ik.TARGET_NAMES.index("right_foot")] + [0.6, -0.3, 0.0]
        result = solver.solve(pose, {"right_hand": reach_out, "left_hand": reach_out - [0, 0, 0.6],
                                     "right_foot": kick, "neck": _point(pose, "neck") + [0.3, -0.3, 0]})
        knees = result.hinge_angles[0, [hum.HINGE_INDEX["left_knee"], hum.HINGE_INDEX["right_knee"]]]
        elbows = result.hinge_angles[0, [hum.HINGE_INDEX["left_elbow"], hum.HINGE_INDEX["right_elbow"]]]
        assert np.all(knees <= 0.0) and np.all(elbows >= 0.0)
        knee_clamped |= bool(knees[1] == 0.0)
        angles = ik_urdf.quaternion_to_euler_zyx(result.joint_quaternions[0])
        baseline = ik_urdf.quaternion_to_euler_zyx(pose.joint_quaternions[0])
        for name, i in hum.SPHERICAL_INDEX.items():
            lower, upper = np.radians(np.array(ik_urdf.SPHERICAL_LIMITS_DEG[name]).T)
            full = upper - lower >= 2 * np.pi - 1e-3
            assert np.all(full | (angles[i] >= np.minimum(lower, baseline[i]) - 1e-6)), name
            assert np.all(full | (angles[i] <= np.maximum(upper, baseline[i]) + 1e-6)), name
    assert knee_clamped  # the limit was reached, not merely left alone


def test_solve_motion_changes_only_the_keyframes(solver, deepmimic_walk):
    frames = np.array([3, 10, 20])
    points = ik.target_points(deepmimic_walk)[frames]
    targets = {"left_hand": points[:, ik.TARGET_NAMES.index("left_hand")] + [0.0, 0.05, 0.0]}
    result = solver.solve_motion(deepmimic_walk, targets, frames)
    others = np.setdiff1d(np.arange(deepmimic_walk.num_frames), frames)
    # (Motion renormalises quaternions, so "unchanged" is to the last bit or two)
    np.testing.assert_allclose(result.joint_quaternions[others],
                               deepmimic_walk.joint_quaternions[others], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(result.hinge_angles[others], deepmimic_walk.hinge_angles[others])
    error = np.linalg.norm(ik.target_points(result)[frames, ik.TARGET_NAMES.index("left_hand")]
                           - targets["left_hand"], axis=-1)
    assert error.max() < 0.01


def test_target_points_match_the_lma_body_points(deepmimic_walk):
    lma = pytest.importorskip("eemc.lma")
    points, _ = lma.lma_points(*(np.array(a) for a in deepmimic_walk.link_frames))
    ours = ik.target_points(deepmimic_walk)
    for i, name in enumerate(ik.TARGET_NAMES):
        np.testing.assert_allclose(ours[:, i], points[:, lma.POINT_INDEX[name]], atol=1e-12)


# -------------------------------------------------------------------- errors
@pytest.mark.parametrize("targets, message", [
    ({"left_knee": np.zeros(3)}, "unknown IK target"),
    ({"left_hand": np.zeros(2)}, "shape"),
    ({"left_hand": np.array([0.0, np.nan, 0.0])}, "NaN"),
    ({"left_hand": np.zeros(3), "left_wrist": np.zeros(3)}, "given twice"),
])
def test_bad_targets_are_refused(solver, deepmimic_walk, targets, message):
    with pytest.raises(ValueError, match=message):
        solver.solve(deepmimic_walk.slice(0, 1), targets)


def test_bad_poses_and_frames_are_refused(solver, deepmimic_walk):
    with pytest.raises(ValueError, match="one-frame pose"):
        solver.solve(deepmimic_walk, {})
    with pytest.raises(ValueError, match="frame indices"):
        solver.solve_motion(deepmimic_walk, {"pelvis": np.zeros((1, 3))}, [deepmimic_walk.num_frames])
    with pytest.raises(ValueError, match="repeat"):
        solver.solve_motion(deepmimic_walk, {"pelvis": np.zeros((2, 3))}, [1, 1])


def test_closed_solver_refuses_work(deepmimic_walk):
    instance = ik.IKSolver()
    instance.close()
    instance.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        instance.solve(deepmimic_walk.slice(0, 1), {})


def test_config_is_validated():
    with pytest.raises(ValueError):
        ik.IKConfig(max_iterations=0)
    with pytest.raises(ValueError):
        ik.IKConfig(max_leg_extension=1.5)


def test_repeated_solves_do_not_grow_memory(solver, deepmimic_walk):
    """PyBullet keeps every target list it is given; the solver reuses its own (ik.py).

    With fresh lists these 200 two-hand solves leaked about 90 kB (now under 2 kB); a soak
    of the application grew by it."""
    import gc
    import tracemalloc

    pose = deepmimic_walk.slice(13, 14)
    right, left = _point(pose, "right_hand"), _point(pose, "left_hand")

    def solve(i):
        offset = np.array([0.03, 0.02, 0.0001 * i])
        solver.solve(pose, {"right_wrist": right + offset, "left_wrist": left - offset})
    for i in range(5):
        solve(i)  # warm caches
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for i in range(200):
        solve(i)
    gc.collect()
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    assert grown < 20_000, grown

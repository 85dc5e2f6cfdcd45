import json

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc.errors import InputError
from eemc.motion import Motion, load_motion, save_motion


def still_motion(num_frames=4, dt=1 / 30):
    return Motion(
        frame_durations=np.full(num_frames, dt),
        root_positions=np.tile([0.0, 0.9, 0.0], (num_frames, 1)),
        root_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (num_frames, 1)),
        joint_quaternions=np.tile([0.0, 0.0, 0.0, 1.0], (num_frames, hum.NUM_SPHERICAL, 1)),
        hinge_angles=np.zeros((num_frames, hum.NUM_HINGE)),
    )


def test_deepmimic_file_reads(deepmimic_walk):
    assert deepmimic_walk.num_frames == 39
    assert deepmimic_walk.loop
    assert deepmimic_walk.fps == pytest.approx(30.0, rel=1e-3)
    assert deepmimic_walk.duration == pytest.approx(38 * 0.033332, rel=1e-6)


def test_save_load_round_trip_is_exact_in_file_layout(deepmimic_walk, tmp_path):
    out = tmp_path / "walk.json"
    save_motion(deepmimic_walk, out)
    again = load_motion(out)
    assert again.loop == deepmimic_walk.loop
    assert np.allclose(again.to_frame_vectors(), deepmimic_walk.to_frame_vectors(), atol=1e-7)
    data = json.loads(out.read_text())
    assert data["Loop"] == "wrap" and len(data["Frames"][0]) == 44


def test_file_quaternions_are_w_first(deepmimic_walk_path, deepmimic_walk):
    raw = json.loads(deepmimic_walk_path.read_text())["Frames"][0]
    w, x, y, z = raw[4:8]
    assert np.allclose(deepmimic_walk.root_rotations[0], np.array([x, y, z, w]) / np.linalg.norm(raw[4:8]))


def test_fk_of_rest_pose_is_urdf_offsets():
    motion = still_motion(1)
    positions = motion.link_positions[0]
    skel = hum.skeleton()
    # Rest pose: each link sits at its parent plus the scaled URDF offset.
    knee = hum.LINK_INDEX["right_knee"]
    assert np.allclose(positions[knee], [0.0, 0.9 - 1.686184 * 0.25, 0.339548 * 0.25])
    assert skel.bone_length("right_knee") == pytest.approx(1.686184 * 0.25)


def test_hinge_rotates_about_z():
    motion = still_motion(1).replace(hinge_angles=np.array([[-np.pi / 2, 0, 0, 0]]))
    pos = motion.link_positions[0]
    shin = pos[hum.LINK_INDEX["right_ankle"]] - pos[hum.LINK_INDEX["right_knee"]]
    # Knee flexion (negative angle) swings the shin backwards (-X) for a character facing +X.
    assert np.allclose(shin, [-1.63948 * 0.25, 0.0, 0.0], atol=1e-9)


def test_sample_interpolates_and_wraps(deepmimic_walk):
    mid = deepmimic_walk.sample([0.5 * deepmimic_walk.frame_times[1]])
    assert np.allclose(mid.root_positions[0],
                       0.5 * (deepmimic_walk.root_positions[0] + deepmimic_walk.root_positions[1]))
    later = deepmimic_walk.sample([deepmimic_walk.duration + 1e-9])
    shift = deepmimic_walk.root_positions[-1, 0] - deepmimic_walk.root_positions[0, 0]
    assert later.root_positions[0, 0] == pytest.approx(deepmimic_walk.root_positions[0, 0] + shift)


def test_resample_keeps_duration(deepmimic_walk):
    res = deepmimic_walk.resample(60.0)
    assert res.num_frames == int(np.floor(deepmimic_walk.duration * 60 + 1e-9)) + 1
    assert res.loop


def test_arrays_are_read_only(deepmimic_walk):
    with pytest.raises(ValueError):
        deepmimic_walk.root_positions[0, 0] = 1.0


@pytest.mark.parametrize("change, message", [
    (dict(root_positions=np.zeros((4, 2))), "shape"),
    (dict(hinge_angles=np.full((4, 4), np.nan)), "NaN"),
    (dict(root_rotations=np.tile([0.0, 0.0, 0.0, 2.0], (4, 1))), "non-unit"),
    (dict(frame_durations=np.array([0.1, 0.0, 0.1, 0.0])), "positive"),
])
def test_constructor_validates(change, message):
    with pytest.raises(ValueError, match=message):
        still_motion().replace(**change)


def _write_frames(path, frames, loop="wrap"):
    path.write_text(json.dumps({"Loop": loop, "Frames": frames}))
    return path


@pytest.mark.parametrize("mutate, message", [
    (lambda f: [row[:-1] for row in f], "expected 44"),
    (lambda f: [row[:9] + [float("nan")] + row[10:] for row in f], "NaN"),
    (lambda f: [row[:4] + [2.0] + row[5:] for row in f], "non-unit"),
])
def test_bad_motion_files_name_file_and_problem(tmp_path, deepmimic_walk_path, mutate, message):
    frames = json.loads(deepmimic_walk_path.read_text())["Frames"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"Loop": "wrap", "Frames": mutate(frames)}).replace("NaN", "NaN"))
    with pytest.raises(InputError, match=message) as info:
        load_motion(bad)
    assert str(bad) in str(info.value)


def test_bad_loop_and_not_json(tmp_path):
    with pytest.raises(InputError, match="Loop"):
        load_motion(_write_frames(tmp_path / "a.json", [[0.0] * 44], loop="forever"))
    (tmp_path / "b.json").write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_motion(tmp_path / "b.json")
    with pytest.raises(InputError, match="not found"):
        load_motion(tmp_path / "missing.json")


def test_sample_across_several_cycles(deepmimic_walk):
    times = np.arange(0.0, 3.5 * deepmimic_walk.duration, 1 / 30)
    played = deepmimic_walk.sample(times)
    assert played.num_frames == times.shape[0]
    assert np.allclose(played.frame_durations[:-1], 1 / 30)
    # The root keeps advancing: no jump back at cycle boundaries.
    assert np.all(np.diff(played.root_positions[:, 0]) > -1e-3)


def test_every_pybullet_humanoid3d_motion_loads(deepmimic_walk_path):
    # Hand-keyed pybullet_data files hold slightly non-unit quaternions (DeepMimic normalises them).
    for path in sorted(deepmimic_walk_path.parent.glob("humanoid3d_*.txt")):
        motion = load_motion(path)
        assert np.allclose(np.linalg.norm(motion.joint_quaternions, axis=-1), 1.0)


def test_zero_quaternion_in_file_is_rejected(tmp_path, deepmimic_walk_path):
    frames = json.loads(deepmimic_walk_path.read_text())["Frames"]
    frames[3][8:12] = [0.0, 0.0, 0.0, 0.0]
    bad = _write_frames(tmp_path / "zero.json", frames)
    with pytest.raises(InputError, match="non-unit quaternion at frame 3"):
        load_motion(bad)


def test_a_loop_sampled_at_its_end_is_its_last_frame_not_the_next_cycles_first():
    motion = still_motion(num_frames=3).replace(loop=True)
    roots = np.array(motion.root_positions)
    roots[:, 0] = [0.0, 1.0, 3.0]             # the last frame is not the first moved on by 3
    motion = motion.replace(root_positions=roots)
    end = motion.duration
    sampled = motion.sample([0.0, end, 1.5 * end, 2 * end])
    # t = end: the last frame (x = 3); 1.5 end: cycle 2's middle frame (3 + 1);
    # 2 end: cycle 2's last frame (3 + 3)
    assert np.allclose(sampled.root_positions[:, 0], [0.0, 3.0, 4.0, 6.0])


def test_a_slice_shares_the_checked_arrays_and_stays_read_only(deepmimic_walk):
    part = deepmimic_walk.slice(3, 5)
    assert part.num_frames == 2 and part.loop is False
    np.testing.assert_array_equal(part.joint_quaternions, deepmimic_walk.joint_quaternions[3:5])
    with pytest.raises(ValueError):
        part.root_positions[0, 0] = 1.0
    with pytest.raises(ValueError, match="at least one frame"):
        deepmimic_walk.slice(5, 5)

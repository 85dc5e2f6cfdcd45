"""Spacetime bounds: file format, interpolation over phase, the state difference."""
from pathlib import Path

import numpy as np
import pytest

from eemc.errors import InputError
from spacetime import bounds as stb

ROOT = stb.CHANNELS.index("root")
DATA = Path(__file__).resolve().parents[2] / "data"


def _pose(**changes):
    values = dict(root_position=np.array([0.0, 0.9, 0.0]), root_rotation=np.array([0.0, 0.0, 0.0, 1.0]),
                  joint_quaternions=np.tile([0.0, 0.0, 0.0, 1.0], (8, 1)), hinge_angles=np.zeros(4),
                  com=np.array([0.0, 0.8, 0.0]), end_effectors=np.zeros((4, 3)))
    values.update(changes)
    return stb.BoundedPose(**values)


def test_channel_layout_matches_spacetime_bounds_readme():
    assert stb.NUM_CHANNELS == 22
    assert stb.CHANNELS[:4] == ("com_x", "com_y", "com_z", "root")
    assert stb.CHANNELS[4] == "chest" and stb.CHANNELS[17] == "left_wrist"
    assert stb.CHANNELS[18:] == ("right_ankle_position", "right_wrist_position",
                                 "left_ankle_position", "left_wrist_position")


def test_interpolation_over_phase(tmp_path):
    rows = np.zeros((3, 22))
    rows[1] = 1.0           # phase 0.5
    rows[2] = 0.5           # phase 1.0
    path = tmp_path / "b.txt"
    stb.save_bounds(stb.SpacetimeBounds(rows), path)
    bounds = stb.load_bounds(path)
    assert bounds.at(0.0)[0] == pytest.approx(0.0)
    assert bounds.at(0.25)[0] == pytest.approx(0.5)
    assert bounds.at(0.75)[5] == pytest.approx(0.75)
    assert bounds.at(1.25)[0] == pytest.approx(0.5)   # phase wraps


def test_one_row_is_a_constant_bound():
    bounds = stb.SpacetimeBounds(np.full((1, 22), 0.3))
    assert bounds.at(0.9)[7] == pytest.approx(0.3)


def test_default_file_parses():
    bounds = stb.load_bounds(DATA / "bounds" / "default.txt")
    assert bounds.at(0.3)[1] == pytest.approx(0.2)  # CoM height 0.2 m


@pytest.mark.parametrize("text, message", [
    ("0.1 0.2\n", "expected 22"),
    ("x " * 22 + "\n", "not a number"),
    ("", "no rows"),
])
def test_bad_bounds_files_name_the_file(tmp_path, text, message):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        stb.load_bounds(path)
    assert "bad.txt" in str(info.value)


def test_contact_file(tmp_path):
    assert stb.load_contacts(DATA / "contacts" / "humanoid3d_walk.txt") == frozenset({5, 11})
    bad = tmp_path / "c.txt"
    bad.write_text("5 99")
    with pytest.raises(InputError):
        stb.load_contacts(bad)


def test_identical_poses_differ_by_nothing():
    assert np.all(stb.state_difference(_pose(), _pose(), False, False, True) == 0)


def test_centre_of_mass_channels_and_rel_root_pos():
    moved = _pose(com=np.array([0.1, 0.75, -0.2]))
    diff = stb.state_difference(moved, _pose(), False, False, True)
    np.testing.assert_allclose(diff[:3], [0.1, 0.05, 0.2])
    rel = stb.state_difference(moved, _pose(), True, False, True)
    np.testing.assert_allclose(rel[:3], [0.0, 0.05, 0.0])


def test_joint_and_root_angles():
    half_pi_about_x = np.array([np.sin(np.pi / 8), 0, 0, np.cos(np.pi / 8)])  # 45 degrees
    joints = np.tile([0.0, 0.0, 0.0, 1.0], (8, 1))
    joints[0] = half_pi_about_x                       # chest
    hinges = np.array([-0.3, 0, 0, 0])                # right knee
    yawed = np.array([0.0, np.sin(0.25), 0.0, np.cos(0.25)])  # 0.5 rad heading
    diff = stb.state_difference(_pose(joint_quaternions=joints, hinge_angles=hinges,
                                      root_rotation=yawed), _pose(), False, False, False)
    assert diff[stb.CHANNELS.index("chest")] == pytest.approx(np.pi / 4)
    assert diff[stb.CHANNELS.index("right_knee")] == pytest.approx(0.3)
    assert diff[ROOT] == pytest.approx(0.5)
    # rel_root_ori compares orientations in each one's heading frame: a pure yaw vanishes
    rel = stb.state_difference(_pose(root_rotation=yawed), _pose(), False, True, False)
    assert rel[ROOT] == pytest.approx(0.0, abs=1e-6)  # arccos near 1 keeps ~1e-8 rad


def test_end_effectors_relative_to_the_root():
    # both characters' hands 0.4 m in front of their roots, roots 1 m apart: no difference
    sim = _pose(root_position=np.array([1.0, 0.9, 0.0]), end_effectors=np.tile([1.4, 0.5, 0.0], (4, 1)))
    ref = _pose(end_effectors=np.tile([0.4, 0.5, 0.0], (4, 1)))
    assert np.allclose(stb.state_difference(sim, ref, False, False, True)[18:], 0.0)
    assert np.allclose(stb.state_difference(sim, ref, False, False, False)[18:], 1.0)


def test_heading_of_matches_rotations():
    from eemc import rotations as rot

    q = rot.normalize(np.random.default_rng(0).standard_normal((10, 4)))
    np.testing.assert_allclose([stb.heading_of(x) for x in q], rot.heading_angle(q), atol=1e-12)

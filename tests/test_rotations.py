import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eemc import rotations as rot

RNG = np.random.default_rng(0)
QS = rot.normalize(RNG.normal(size=(50, 4)))


def test_multiply_and_rotate_match_scipy():
    other = rot.normalize(RNG.normal(size=(50, 4)))
    vectors = RNG.normal(size=(50, 3))
    expected = (Rotation.from_quat(QS) * Rotation.from_quat(other)).as_quat()
    got = rot.multiply(QS, other)
    assert np.allclose(np.abs(np.sum(got * expected, axis=-1)), 1.0)
    assert np.allclose(rot.rotate(QS, vectors), Rotation.from_quat(QS).apply(vectors))
    assert np.allclose(rot.to_matrix(QS), Rotation.from_quat(QS).as_matrix())


def test_exp_map_round_trip_and_known_value():
    assert np.allclose(rot.to_exp_map(rot.from_exp_map([0.0, 0.0, np.pi / 2])), [0, 0, np.pi / 2])
    back = rot.from_exp_map(rot.to_exp_map(QS))
    assert np.allclose(np.abs(np.sum(back * QS, axis=-1)), 1.0)
    assert np.allclose(rot.from_exp_map(np.zeros(3)), rot.IDENTITY_Q)


def test_heading_of_yaw_quaternion():
    # 90° about +Y turns the forward axis +X into -Z; heading angle is +90°.
    q = rot.from_axis_angle(rot.UP, np.pi / 2)
    assert np.allclose(rot.rotate(q, rot.FORWARD), [0, 0, -1])
    assert rot.heading_angle(q) == pytest.approx(np.pi / 2)
    # Pitching the body does not change its heading.
    pitched = rot.multiply(q, rot.from_axis_angle([0, 0, 1.0], 0.4))
    assert rot.heading_angle(pitched) == pytest.approx(np.pi / 2)


def test_slerp_halfway():
    a = rot.IDENTITY_Q
    b = rot.from_axis_angle(rot.UP, 1.0)
    assert rot.angle_between(rot.slerp(a, b, 0.5), a) == pytest.approx(0.5)


def test_to_heading_frame_keeps_height():
    points = np.array([[1.0, 2.0, 0.0]])
    local = rot.to_heading_frame(points, np.array([1.0, 5.0, 0.0]), np.array(np.pi / 2))
    assert np.allclose(local, [[0.0, 2.0, 0.0]])
    local = rot.to_heading_frame(np.array([[0.0, 1.0, -1.0]]), np.zeros(3), np.array(np.pi / 2))
    assert np.allclose(local, [[1.0, 1.0, 0.0]])  # -Z is forward for heading 90°


def test_small_and_large_array_paths_of_the_kernels_agree(monkeypatch):
    a = rot.normalize(RNG.normal(size=(6, 5, 4)))
    b = rot.normalize(RNG.normal(size=(5, 4)))           # broadcast against a
    v = RNG.normal(size=(6, 1, 3))
    results = []
    for small in (0, 10 ** 9):                            # every call large, every call small
        monkeypatch.setattr(rot, "SMALL", small)
        results.append((rot.multiply(a, b), rot.to_matrix(a), rot.rotate(a, v), rot.rotate(a[0, 0], v)))
    for large, small in zip(*results):
        assert large.shape == small.shape and np.allclose(large, small, atol=1e-12)


def test_turns_about_a_coordinate_axis_are_the_quaternion_turns():
    # Known answers: a quarter turn about +z takes +x to +y, about +x takes +y to +z,
    # about +y takes +z to +x (right-handed).
    assert np.allclose(rot.rotate_about_axis([1.0, 0.0, 0.0], 2, np.pi / 2), [0.0, 1.0, 0.0])
    assert np.allclose(rot.rotate_about_axis([0.0, 1.0, 0.0], 0, np.pi / 2), [0.0, 0.0, 1.0])
    assert np.allclose(rot.rotate_about_axis([0.0, 0.0, 1.0], 1, np.pi / 2), [1.0, 0.0, 0.0])
    vectors = RNG.normal(size=(7, 2, 3))
    angles = RNG.normal(size=(7, 2))
    for axis in range(3):
        unit = np.eye(3)[axis]
        expected = rot.rotate(rot.from_axis_angle(np.broadcast_to(unit, (7, 2, 3)), angles), vectors)
        assert np.allclose(rot.rotate_about_axis(vectors, axis, angles), expected)
        # one angle for many vectors, many angles for one vector: they broadcast
        assert rot.rotate_about_axis(vectors, axis, 0.3).shape == (7, 2, 3)
        assert rot.rotate_about_axis(unit, axis, angles).shape == (7, 2, 3)

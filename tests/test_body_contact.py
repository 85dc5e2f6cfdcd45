"""The humanoid's self-penetration from its collision shapes (eemc/body_contact.py)."""
from __future__ import annotations

import numpy as np
import pytest

from eemc import body_contact as bc
from eemc import humanoid as hum


def _segment_distances(p1, q1, p2, q2) -> np.ndarray:
    first, second = bc.closest_points(p1, q1, p2, q2)
    return np.linalg.norm(first - second, axis=-1)


def _distance(p1, q1, p2, q2) -> float:
    return float(_segment_distances(*(np.asarray(v, dtype=float) for v in (p1, q1, p2, q2))))


def test_segment_distances_known_by_hand():
    # parallel, one above the other
    assert _distance([0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]) == pytest.approx(1.0)
    # crossing at right angles, 2 apart in z
    assert _distance([-1, 0, 0], [1, 0, 0], [0, -1, 2], [0, 1, 2]) == pytest.approx(2.0)
    # the closest points are the ends: (1, 0, 0) and (2, 0, 0)
    assert _distance([0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]) == pytest.approx(1.0)
    # a point against a segment, beyond its end and beside it
    assert _distance([3, 4, 0], [3, 4, 0], [0, 0, 0], [0, 0, 0]) == pytest.approx(5.0)
    assert _distance([0.5, 2, 0], [0.5, 2, 0], [0, 0, 0], [1, 0, 0]) == pytest.approx(2.0)
    assert _distance([0, 0, 0], [1, 0, 0], [3, 0, 0], [3, 0, 0]) == pytest.approx(2.0)


def test_segment_distances_match_a_dense_search():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(300, 4, 3))
    points[::3, 3] = points[::3, 2]                          # some second segments are points
    ours = _segment_distances(*(points[:, i] for i in range(4)))
    s = np.linspace(0.0, 1.0, 401)
    for k in range(0, 300, 7):
        p1, q1, p2, q2 = points[k]
        first, second = p1 + s[:, None] * (q1 - p1), p2 + s[:, None] * (q2 - p2)
        dense = np.linalg.norm(first[:, None] - second[None], axis=-1).min()
        assert dense - 5e-3 <= ours[k] <= dense + 1e-9


def test_shapes_are_the_urdfs_at_scale():
    shapes = bc.capsules()
    hand, forearm, chest = shapes["right_wrist"], shapes["right_elbow"], shapes["chest"]
    assert hand.radius == pytest.approx(0.16 * hum.SCALE)
    np.testing.assert_allclose(hand.start, hand.end)
    # the forearm: radius 0.16, length 0.54 along -Y about y = -0.48, all times 0.25
    assert forearm.radius == pytest.approx(0.04)
    np.testing.assert_allclose(sorted([forearm.start[1], forearm.end[1]]),
                               [(-0.48 - 0.27) * 0.25, (-0.48 + 0.27) * 0.25], atol=1e-9)
    np.testing.assert_allclose(chest.start, [0.0, 0.12, 0.0], atol=1e-9)
    assert "right_ankle" not in shapes                         # the foot boxes are left out
    assert all(a in shapes and b in shapes for a, b in bc.PAIRS)


def test_no_pair_is_a_parent_and_its_child():
    skeleton = hum.skeleton()
    for a, b in bc.PAIRS:
        ia, ib = hum.LINK_INDEX[a], hum.LINK_INDEX[b]
        assert skeleton.parents[ia] != ib and skeleton.parents[ib] != ia, (a, b)


def _arm_across(motion):
    """``motion`` with the right upper arm swung 1.2 rad in towards the body and the elbow
    bent 1.5 rad more: the forearm goes into the chest."""
    from eemc import rotations as rot

    joints = np.array(motion.joint_quaternions)
    shoulder = hum.SPHERICAL_INDEX["right_shoulder"]
    joints[:, shoulder] = rot.multiply(joints[:, shoulder], rot.from_exp_map(np.array([1.2, 0, 0])))
    hinges = np.array(motion.hinge_angles)
    hinges[:, hum.HINGE_INDEX["right_elbow"]] += 1.5
    return motion.replace(joint_quaternions=joints, hinge_angles=hinges)


def test_depths_agree_with_pybullet(deepmimic_walk):
    """The same overlaps as PyBullet's own closest points between the character's links,
    on poses of a walk whose arms are swung into the body."""
    from eemc.sim import scene

    pb = scene.import_pybullet()
    client = scene.connect()
    try:
        body = scene.load_character(client, collisions=True, self_collision=True)
        swung = _arm_across(deepmimic_walk)
        worst, deepest = 0.0, 0.0
        for frame in range(0, swung.num_frames, 6):
            scene.set_pose(client, body, swung, frame)
            links = [pb.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=client)
                     for i in range(hum.NUM_LINKS)]
            positions = np.array([link[4] for link in links])[None]
            orientations = np.array([link[5] for link in links])[None]
            ours = bc.penetration_depths(positions, orientations)[0]
            for j, (a, b) in enumerate(bc.PAIRS):
                points = pb.getClosestPoints(body, body, 0.05, linkIndexA=hum.LINK_INDEX[a],
                                             linkIndexB=hum.LINK_INDEX[b], physicsClientId=client)
                theirs = max(-min((p[8] for p in points), default=0.05), 0.0)
                worst = max(worst, abs(theirs - ours[j]))
                deepest = max(deepest, theirs)
    finally:
        pb.disconnect(client)
    assert deepest > 0.05                      # the swung arm goes into the body
    assert worst < 1e-5


def test_new_penetration_is_against_the_baseline(deepmimic_walk):
    assert bc.new_penetration(deepmimic_walk, deepmimic_walk) == (0.0, None)
    depth, pair = bc.new_penetration(deepmimic_walk, _arm_across(deepmimic_walk))
    assert depth > 0.05 and pair == "right_elbow/chest"
    with pytest.raises(ValueError, match="frames"):
        bc.new_penetration(deepmimic_walk, deepmimic_walk.slice(0, 5))

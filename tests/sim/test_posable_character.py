"""Posable display characters (eemc.sim.scene.load_character(..., posable=True)): the root
posed by joints, so that one PyBullet command poses the whole character."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc.motion import load_motion
from eemc.sim import scene

WALK = (Path(__file__).resolve().parents[1] / "fixtures" / "bandai" / "converted"
        / "dataset-1_walk_normal_001.json")


@pytest.fixture()
def client():
    client = scene.connect()
    yield client
    scene.import_pybullet().disconnect(client)


def test_a_posable_character_stands_where_the_plain_one_does(client):
    walk = load_motion(WALK)
    plain = scene.load_character(client)
    posable = scene.load_character(client, scene.ORANGE, posable=True)
    pb = scene.import_pybullet()
    assert pb.getNumJoints(posable, physicsClientId=client) == hum.NUM_LINKS + scene.POSE_CHAIN
    assert scene.is_posable(client, posable) and not scene.is_posable(client, plain)
    for frame in (0, 17, walk.num_frames - 1):
        for body in (plain, posable):
            scene.set_pose(client, body, walk, frame, offset=np.array([0.4, 0.0, -1.5]))
        np.testing.assert_allclose(scene.link_frame_positions(client, posable),
                                   scene.link_frame_positions(client, plain), atol=1e-9)
        # the link frames' orientations too (PyBullet's link world orientations)
        shift = scene.POSE_CHAIN
        for link in range(hum.NUM_LINKS):
            a = pb.getLinkState(plain, link, computeForwardKinematics=True, physicsClientId=client)[5]
            b = pb.getLinkState(posable, link + shift, computeForwardKinematics=True,
                                physicsClientId=client)[5]
            assert abs(abs(float(np.dot(a, b))) - 1.0) < 1e-6      # PyBullet returns float32s


def test_one_command_poses_it_and_moving_the_root_keeps_it_upright(client, monkeypatch):
    walk = load_motion(WALK)
    posable = scene.load_character(client, posable=True)
    pb = scene.import_pybullet()
    calls = []
    for name in ("resetBasePositionAndOrientation", "resetJointStatesMultiDof"):
        original = getattr(pb, name)
        monkeypatch.setattr(pb, name, lambda *a, _o=original, _n=name, **k: calls.append(_n) or _o(*a, **k))
    scene.set_pose(client, posable, walk, 5)
    assert calls == ["resetJointStatesMultiDof"]
    scene.move_root(client, posable, (1.0, -10.0, 2.0))
    monkeypatch.undo()
    np.testing.assert_allclose(scene.link_frame_positions(client, posable)[hum.LINK_INDEX["root"]],
                               [1.0, -10.0, 2.0], atol=1e-9)


def test_only_a_display_character_is_posable_and_removal_forgets_it(client):
    with pytest.raises(ValueError, match="display character"):
        scene.load_character(client, fixed_base=False, collisions=True, posable=True)
    posable = scene.load_character(client, posable=True)
    scene.remove_bodies(client)
    assert not scene.is_posable(client, posable)
    plain = scene.load_character(client)              # may get the same id: it is not posable
    assert not scene.is_posable(client, plain)

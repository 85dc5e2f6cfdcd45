"""Our numpy FK against PyBullet's own link states (an independent implementation)."""
import numpy as np

from eemc import humanoid as hum
from eemc.sim import scene


def test_fk_matches_pybullet_on_deepmimic_walk(deepmimic_walk):
    client = scene.connect()
    try:
        body = scene.load_character(client)
        worst = 0.0
        for frame in range(deepmimic_walk.num_frames):
            scene.set_pose(client, body, deepmimic_walk, frame)
            pybullet_positions = scene.link_frame_positions(client, body)
            worst = max(worst, np.abs(pybullet_positions - deepmimic_walk.link_positions[frame]).max())
        assert worst < 1e-3  # 1 mm
    finally:
        scene.import_pybullet().disconnect(client)


def test_skeleton_read_from_urdf():
    skel = hum.skeleton()
    assert skel.parents[hum.LINK_INDEX["right_wrist"]] == hum.LINK_INDEX["right_elbow"]
    assert skel.joint_types[hum.LINK_INDEX["right_knee"]] == "revolute"
    assert skel.upper_limits[hum.LINK_INDEX["right_knee"]] == 0.0
    assert skel.lower_limits[hum.LINK_INDEX["left_elbow"]] == 0.0

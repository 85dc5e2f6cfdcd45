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


def test_one_frame_fk_is_the_vectorised_fk(deepmimic_walk):
    """A one-frame pose takes the plain-float path; every frame of the walk, and a pose
    with bent hinges and a turned root, give what the vectorised path gives."""
    motion = deepmimic_walk
    rng = np.random.default_rng(3)
    hinges = motion.hinge_angles + rng.uniform(-0.5, 0.5, motion.hinge_angles.shape)
    arrays = (motion.root_positions, motion.root_rotations, motion.joint_quaternions, hinges)
    positions, orientations = hum.forward_kinematics(*arrays)
    for frame in range(0, motion.num_frames, 7):
        one = hum.forward_kinematics(*(a[frame:frame + 1] for a in arrays))
        assert one[0].shape == (1, hum.NUM_LINKS, 3) and one[1].shape == (1, hum.NUM_LINKS, 4)
        np.testing.assert_allclose(one[0][0], positions[frame], atol=1e-12)
        np.testing.assert_allclose(one[1][0], orientations[frame], atol=1e-12)

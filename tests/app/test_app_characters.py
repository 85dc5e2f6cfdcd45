"""The application's characters (eemc.app.characters): pose blends, cross-fades, and the kinematic
character on the playback scene (eemc.sim.playback)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eemc.app.characters import CrossFade, KinematicCharacter, blend_poses
from eemc.motion import load_motion
from eemc.sim import scene
from eemc.sim.playback import KinematicScene

REPO = Path(__file__).resolve().parents[2]
WALK = REPO / "data" / "motions" / "bandai_walk_neutral.json"


@pytest.fixture(scope="module")
def walk():
    return load_motion(WALK)


def test_blend_poses_ends_and_middle(walk):
    a, b = walk.sample([0.0]), walk.sample([0.5])
    assert blend_poses(a, b, 0.0) is a and blend_poses(a, b, 1.0) is b
    middle = blend_poses(a, b, 0.5)
    assert np.allclose(middle.root_positions, 0.5 * (a.root_positions + b.root_positions))
    assert np.allclose(middle.hinge_angles, 0.5 * (a.hinge_angles + b.hinge_angles))


def test_cross_fade_weight_runs_from_old_to_new(walk):
    fade = CrossFade(walk, walk, start=2.0, seconds=0.5)
    assert fade.weight(2.0) == 0.0 and fade.weight(2.25) == pytest.approx(0.5)
    assert fade.weight(2.5) == 1.0 and fade.weight(9.0) == 1.0
    assert CrossFade(walk, walk, start=2.0, seconds=0.0).weight(2.0) == 1.0


def test_unedited_kinematic_character_poses_as_the_playback_scene(walk):
    """Without an edit the character is the playback scene: same bodies, poses and roots."""
    client_a, client_b = scene.connect(gui=False), scene.connect(gui=False)
    try:
        character = KinematicCharacter(client_a, walk, show_reference=True, crossfade=0.5)
        playback = KinematicScene(client_b, walk, walk)
        for seconds in (0.0, 0.4, 1.3):
            pose, reference = character.show(seconds)
            expected, expected_roots = playback.show(seconds)
            np.testing.assert_allclose(pose.link_positions, expected.link_positions, atol=1e-9)
            np.testing.assert_allclose(character.roots(pose, reference), expected_roots,
                                       atol=1e-9)
            np.testing.assert_allclose(
                scene.link_frame_positions(client_a, character.scene.reference.body),
                scene.link_frame_positions(client_b, playback.reference.body), atol=1e-9)
    finally:
        scene.import_pybullet().disconnect(client_a)
        scene.import_pybullet().disconnect(client_b)

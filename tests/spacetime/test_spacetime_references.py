"""spacetime.references: a clip turned along +X from the origin, soles on the floor."""
import math

import numpy as np
import pytest

from eemc import rotations as rot
from eemc.conversion_quality import lowest_sole_point
from eemc.errors import InputError
from eemc.motion import load_motion
from spacetime.env import motion_file_for
from spacetime.references import placed_reference, travel_heading


def _turned_and_moved(motion, angle, shift):
    turn = rot.from_axis_angle(rot.UP, angle)
    return motion.replace(root_positions=rot.rotate(turn, motion.root_positions) + shift,
                          root_rotations=rot.multiply(turn, motion.root_rotations))


def test_a_walk_turned_moved_and_sunk_is_put_back():
    walk = load_motion(motion_file_for("walk"))
    assert abs(travel_heading(walk)) < 0.02            # DeepMimic's walk travels along +X
    # turned to travel along +Z (heading -90 degrees), moved away and sunk 3 cm into the floor
    moved = _turned_and_moved(walk, -math.pi / 2, np.array([2.0, -0.03, -1.0]))
    assert travel_heading(moved) == pytest.approx(travel_heading(walk) - math.pi / 2, abs=1e-9)
    placed = placed_reference(moved)
    assert travel_heading(placed) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(placed.root_positions[0, [0, 2]], 0.0, atol=1e-12)
    assert lowest_sole_point(placed) == pytest.approx(0.0, abs=1e-9)
    # the body's motion is kept: joints, timing, loop, the path's shape
    np.testing.assert_allclose(placed.joint_quaternions, walk.joint_quaternions, atol=1e-12)
    np.testing.assert_array_equal(placed.frame_durations, walk.frame_durations)
    assert placed.loop
    steps = np.linalg.norm(np.diff(placed.root_positions, axis=0), axis=1)
    np.testing.assert_allclose(steps, np.linalg.norm(np.diff(walk.root_positions, axis=0), axis=1),
                               atol=1e-9)


def test_a_clip_that_does_not_travel_has_no_heading():
    walk = load_motion(motion_file_for("walk"))
    still = walk.replace(root_positions=np.repeat(walk.root_positions[:1], walk.num_frames, axis=0))
    with pytest.raises(InputError, match="moves 0.000 m"):
        placed_reference(still)

"""Planted feet: which frames are still, pinning a stance, and the report's slide and route."""
import numpy as np
import pytest

from eemc.synthesis import feet
from eemc.synthesis.evaluation import root_path_error, route_error

DT = 1 / 30


def test_a_foot_grazing_the_floor_as_it_swings_is_not_still():
    positions = np.zeros((6, 2, 3))
    positions[:, 0, 0] = [0.0, 0.0, 0.001, 0.002, 0.1, 0.2]     # rolls, then swings 3 m/s
    contact = np.ones((6, 2), dtype=bool)
    still = feet.still_feet(positions, contact, np.full(6, DT))
    # 1-2 mm a frame is 0.03-0.06 m/s; the step into frame 4 is 3 m/s
    assert still[:, 0].tolist() == [True, True, True, False, False, False]
    assert still[:, 1].all()
    assert not feet.still_feet(positions, ~contact, np.full(6, DT)).any()


def test_a_pinned_stance_moves_as_the_reference_and_the_swing_carries_the_correction():
    frames = 12
    still = np.zeros((frames, 2), dtype=bool)
    still[0:4, 0] = still[8:12, 0] = True                  # stance, swing 4-7, stance
    targets = np.zeros((frames, 2, 2))
    targets[:, 0, 0] = np.arange(frames) * 0.01            # targets that drift 1 cm a frame
    reference = np.zeros((frames, 2, 2))
    reference[:, 0, 1] = np.arange(frames) * 0.001         # the baseline's roll: 1 mm a frame
    pinned = feet.pin_stances(targets, reference, still, still)
    # each stance stays where the targets put it at its middle frame (1, 9), rolling as the reference
    assert np.allclose(pinned[0:4, 0, 0], 0.01) and np.allclose(pinned[8:12, 0, 0], 0.09)
    assert np.allclose(np.diff(pinned[0:4, 0, 1]), 0.001)
    assert np.all(np.diff(pinned[3:9, 0, 0]) >= 0)          # the swing hands over smoothly
    assert np.allclose(pinned[:, 1], targets[:, 1])        # a foot never still is untouched


def test_contact_frames_around_a_still_stance_keep_its_correction():
    frames = 6
    contact = np.ones((frames, 1), dtype=bool)
    still = np.zeros((frames, 1), dtype=bool)
    still[2:4] = True                                      # landing 0-1, still 2-3, push-off 4-5
    targets = np.zeros((frames, 1, 2))
    targets[:, 0, 0] = np.arange(frames) * 0.01
    pinned = feet.pin_stances(targets, np.zeros_like(targets), still, contact)
    correction = pinned[:, 0, 0] - targets[:, 0, 0]
    assert np.allclose(correction, [0.0, 0.0, 0.0, -0.01, -0.01, -0.01])


def _walker(stride_sway_period: float, frames: int = 121):
    """A looping straight walk along +z at 1 m/s (4 s a cycle) whose root sways sideways (x)
    2 cm with the given period (a loop: a route has no truncated window at its ends)."""
    from tests.test_motion import still_motion

    motion = still_motion(frames)
    times = motion.frame_times
    roots = np.array(motion.root_positions)
    roots[:, 2] = times
    roots[:, 0] = 0.02 * np.sin(2 * np.pi * times / stride_sway_period)
    return motion.replace(root_positions=roots, loop=True)


def test_shorter_steps_sway_off_the_root_path_but_keep_the_route():
    baseline = _walker(1.0)
    edited = _walker(0.5)              # the same route, swaying twice as often
    assert root_path_error(baseline, edited) > 0.02
    assert route_error(baseline, edited) < 2e-3
    moved = edited.replace(root_positions=edited.root_positions + [0.1, 0.0, 0.0])
    assert route_error(baseline, moved) == pytest.approx(0.1, abs=3e-3)


def test_the_one_frame_foot_lock_is_the_vectorised_one(deepmimic_walk):
    """Per-frame synthesis locks one frame at a time in plain floats: every frame gives the
    joints the vectorised lock gives, targets within and beyond the leg's reach alike."""
    motion = deepmimic_walk
    positions, orientations = feet.foot_frames(motion)
    rng = np.random.default_rng(1)
    targets = positions + rng.normal(0.0, 0.05, positions.shape)
    targets[::5, 0, 1] -= 0.5                      # out of reach: the leg straightens towards it
    arrays = (motion.root_positions, motion.root_rotations, motion.joint_quaternions,
              motion.hinge_angles, targets, orientations)
    quats, hinges = feet.lock_leg_joints(*arrays)
    for frame in range(motion.num_frames):
        one_quats, one_hinges = feet.lock_leg_joints(*(a[frame:frame + 1] for a in arrays))
        np.testing.assert_allclose(one_quats[0], quats[frame], atol=1e-12)
        np.testing.assert_allclose(one_hinges[0], hinges[frame], atol=1e-12)

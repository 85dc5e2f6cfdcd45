"""Seamless loops of whole gait cycles (eemc.cycles)."""
from pathlib import Path

import numpy as np
import pytest

from eemc import rotations as rot
from eemc.cycles import LoopConfig, find_loop, loop_motion, make_loop
from eemc.errors import InputError
from eemc.motion import Motion, load_motion

CONVERTED = Path(__file__).parent / "fixtures" / "bandai" / "converted"


def wrapped_link_positions(motion: Motion) -> np.ndarray:
    """(2F-1, 15, 3) link positions over two passes of a loop, the second shifted by the
    per-cycle root displacement (how a "wrap" motion plays)."""
    shift = motion.root_positions[-1] - motion.root_positions[0]
    shift[1] = 0.0
    positions = motion.link_positions
    return np.concatenate([positions[:-1], positions + shift], axis=0)


def test_a_synthetic_periodic_motion_loops_at_its_period(deepmimic_walk):
    """Three copies of DeepMimic's looping walk: the loop found is a whole number of cycles."""
    period = deepmimic_walk.num_frames - 1
    shift = deepmimic_walk.root_positions[-1] - deepmimic_walk.root_positions[0]
    pieces = [deepmimic_walk.slice(0, period)]
    for k in (1, 2):
        piece = deepmimic_walk.slice(0, period if k == 1 else None)
        pieces.append(piece.replace(root_positions=piece.root_positions + k * shift))
    three = Motion(*(np.concatenate([getattr(p, f) for p in pieces]) for f in
                     ("frame_durations", "root_positions", "root_rotations",
                      "joint_quaternions", "hinge_angles")))
    cut = find_loop(three, LoopConfig(min_duration=0.5))
    assert (cut.stop - cut.start) % period == 0
    assert cut.cost < 1e-3


@pytest.mark.parametrize("name", ["dataset-1_walk_normal_001", "dataset-1_walk_sad_001"])
def test_bandai_walk_loop_has_no_pop(name):
    motion = load_motion(CONVERTED / f"{name}.json")
    looped, cut = loop_motion(motion, LoopConfig(min_duration=0.8))
    assert looped.loop and looped.num_frames == cut.stop - cut.start + 1
    assert looped.duration >= 0.8
    # Last frame = first frame moved by the per-cycle displacement.
    positions = wrapped_link_positions(looped)
    last = looped.num_frames - 1
    assert np.abs(looped.link_positions[-1] - looped.link_positions[0]
                  - (looped.root_positions[-1] - looped.root_positions[0])
                  * np.array([1, 0, 1])).max() < 1e-6
    # Accelerations across the seam look like the rest of the loop.
    acceleration = np.linalg.norm(np.diff(positions, 2, axis=0), axis=-1).max(axis=-1)
    seam = acceleration[last - 3:last + 2].max()
    assert seam < 1.5 * np.percentile(acceleration, 95)


def test_make_loop_spreads_the_end_difference_over_the_loop(deepmimic_walk):
    """DeepMimic's walk ends a few degrees off its start pose: frame 0 stays, the last frame
    becomes the first pose (moved), and no frame changes by more than that end difference."""
    cut_whole = find_loop(deepmimic_walk, LoopConfig(min_duration=deepmimic_walk.duration - 1e-6))
    assert (cut_whole.start, cut_whole.stop) == (0, deepmimic_walk.num_frames - 1)
    looped = make_loop(deepmimic_walk, cut_whole)
    assert np.array_equal(looped.link_positions[0], deepmimic_walk.link_positions[0])
    assert np.allclose(rot.angle_between(looped.root_rotations[-1], looped.root_rotations[0]), 0,
                       atol=1e-6)
    assert np.allclose(rot.angle_between(looped.joint_quaternions[-1], looped.joint_quaternions[0]),
                       0, atol=1e-6)
    assert np.allclose(looped.hinge_angles[-1], looped.hinge_angles[0])
    end_difference = rot.angle_between(deepmimic_walk.joint_quaternions[-1],
                                       deepmimic_walk.joint_quaternions[0])
    change = rot.angle_between(looped.joint_quaternions, deepmimic_walk.joint_quaternions)
    assert np.all(change <= end_difference[None] + 1e-6)


def test_too_short_a_motion_is_refused(deepmimic_walk):
    with pytest.raises(InputError, match="too short for a loop"):
        find_loop(deepmimic_walk.slice(0, 5), LoopConfig(min_duration=0.5))

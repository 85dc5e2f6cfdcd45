"""The bounce rule (c7, ours): the pelvis's rise and fall about its gait-cycle mean, scaled
per frame by the foot lock (eemc.synthesis.baseline.finish_feet)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eemc.motion import load_motion
from eemc.synthesis import feet as feet_ik
from eemc.synthesis.baseline import analyse_baseline, finish_feet, pelvis_rise
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.pose_offsets import PoseArrays
from eemc.synthesis.rules import RULES, RuleCoefficients, RuleConfig

WALK = (Path(__file__).resolve().parents[1] / "fixtures" / "bandai" / "converted"
        / "dataset-1_walk_normal_001.json")


def test_the_rise_of_a_sine_about_its_cycle_mean_is_the_sine():
    # Two bounces per 1 s gait cycle at 30 Hz: a one-cycle mean of the sine is 0.
    t = np.arange(61) / 30.0
    heights = 0.9 + 0.02 * np.sin(2 * np.pi * 2.0 * t)
    rise = pelvis_rise(heights, np.diff(t), 1.0, loop=True)
    np.testing.assert_allclose(rise, heights - 0.9, atol=1e-12)
    held = pelvis_rise(heights, np.diff(t), 1.0, loop=False)
    np.testing.assert_allclose(held[15:46], heights[15:46] - 0.9, atol=1e-12)   # a cycle in
    np.testing.assert_array_equal(pelvis_rise(heights, np.diff(t), 0.01, loop=True), 0.0)


def test_the_scale_follows_c7_its_gain_and_the_intensity():
    assert RULES.bounce_scale(RuleCoefficients(), RuleConfig()) == 1.0
    assert RULES.bounce_scale(RuleCoefficients(c7=1.4), RuleConfig()) == pytest.approx(1.4)
    assert RULES.bounce_scale(RuleCoefficients(c7=1.4), RuleConfig(), 0.5) == pytest.approx(1.2)
    assert RULES.bounce_scale(RuleCoefficients(c7=0.7), RuleConfig(bounce_gain=2.0)) == pytest.approx(0.4)
    assert RULES.bounce_scale(RuleCoefficients(c7=0.2), RuleConfig(bounce_gain=2.0)) == 0.0


@pytest.fixture(scope="module")
def walk():
    motion = load_motion(WALK)
    return analyse_baseline(motion, SynthesisConfig(), measure_pace=False)


def _finished(walk, bounce):
    pose = PoseArrays.of(walk.motion)
    offsets = np.zeros((walk.motion.num_frames, 2, 3))
    return finish_feet(walk, pose, offsets, SynthesisConfig(), bounce=bounce)


def test_the_foot_lock_scales_the_bounce_and_keeps_the_feet(walk):
    assert walk.pelvis_rise is not None and np.ptp(walk.pelvis_rise) > 0.01
    same = _finished(walk, 1.0)
    np.testing.assert_array_equal(same.root_positions, _finished(walk, 1.0).root_positions)
    base = walk.motion.root_positions[:, 1]
    flat, springy = _finished(walk, 0.0), _finished(walk, 1.6)
    # Lower where it fell, higher where planted feet let it: a flatter and a springier gait.
    assert np.ptp(flat.root_positions[:, 1]) < 0.7 * np.ptp(base)
    assert np.ptp(springy.root_positions[:, 1]) > 1.2 * np.ptp(base)
    troughs = walk.pelvis_rise < -0.005
    np.testing.assert_allclose(springy.root_positions[troughs, 1] - same.root_positions[troughs, 1],
                               0.6 * walk.pelvis_rise[troughs], atol=1e-9)
    np.testing.assert_array_equal(springy.root_positions[:, [0, 2]], same.root_positions[:, [0, 2]])
    # Every ankle stays where the foot lock puts it (the baseline's): planted feet do not slide.
    for finished in (flat, springy):
        motion = finished.to_motion(walk.motion)
        ankles, _ = feet_ik.foot_frames(motion)
        planted = walk.planted
        assert np.abs(np.asarray(ankles) - walk.foot_positions)[planted].max() < 2e-3


def test_a_clip_that_does_not_step_has_no_bounce():
    still = load_motion(WALK).slice(0, 1)
    still = still.sample(np.arange(40) / 30.0)          # one pose held: no steps, no cycle
    analysed = analyse_baseline(still, SynthesisConfig(), measure_pace=False)
    assert analysed.pelvis_rise is None
    pose = PoseArrays.of(still)
    finished = finish_feet(analysed, pose, np.zeros((still.num_frames, 2, 3)), SynthesisConfig(),
                           bounce=1.6)
    np.testing.assert_allclose(finished.root_positions, still.root_positions)


def test_per_frame_mode_measures_the_rise_from_a_running_mean(walk):
    import math

    from eemc.synthesis.frame_synthesizer import FrameSynthesizer

    with FrameSynthesizer(walk.motion) as frames:
        cycle = frames._cycle_seconds
        assert cycle is not None and 0.5 < cycle < 2.0
        assert frames._pelvis_rise(0.9, 0.0) == 0.0            # the first frame is its own mean
        assert frames._pelvis_rise(0.9, 1 / 30) == pytest.approx(0.0)
        keep = math.exp(-(1 / 30) / (0.5 * cycle))
        assert frames._pelvis_rise(0.95, 1 / 30) == pytest.approx(0.05 * keep)

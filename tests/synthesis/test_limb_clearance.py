"""Arms kept out of the body and hinges inside their range (eemc/synthesis/limb_clearance.py)."""
from __future__ import annotations

import numpy as np
import pytest

from eemc import body_contact as bc
from eemc.synthesis import limb_clearance as lc
from eemc.synthesis.pose_offsets import PoseArrays
from eemc.synthesis.style import StyleLayer
from eemc.synthesis.style_edit import style_pose


def test_hinge_offsets_are_kept_in_range():
    base = np.array([[-0.5, 0.3, -1.0, 2.4]])
    assert np.array_equal(lc.bounded_hinges(base, np.zeros((1, 4))), base)
    small = lc.bounded_hinges(base, np.full((1, 4), 0.01))
    np.testing.assert_allclose(small[0, :3], base[0, :3] + 0.01, atol=2e-4)   # a small offset stays
    huge = lc.bounded_hinges(base, np.array([[-5.0, 5.0, 5.0, 5.0]]))
    # towards a limit: ever closer, never past it (knees >= -2.6 and <= 0, elbows <= 2.6)
    np.testing.assert_allclose(huge[0, :2], [-0.5 - 2.1 * (1 - np.exp(-5 / 2.1)),
                                             0.3 + 2.3 * (1 - np.exp(-5 / 2.3))])
    assert -2.6 < huge[0, 0] and huge[0, 1] < 2.6
    assert huge[0, 2] < 0.0 and huge[0, 3] < 2.6
    # room 0.2 rad to the elbow's limit, offset 0.2: 0.2 (1 - e^-1)
    assert lc.bounded_hinges(base, np.array([[0, 0, 0, 0.2]]))[0, 3] == pytest.approx(
        2.4 + 0.2 * (1 - np.exp(-1.0)))


def test_spread_by_hand():
    give = np.zeros((7, 2))
    give[3, 0] = 0.5
    spread = lc.spread(give, 1, loop=False)
    # give-way 0.5 at frame 3, widened to frames 2-4, averaged over three frames
    np.testing.assert_allclose(spread[:, 0], [0, 0.5 / 3, 1 / 3, 0.5, 1 / 3, 0.5 / 3, 0])
    np.testing.assert_array_equal(spread[:, 1], 0.0)
    assert np.all(spread >= give - 1e-12)                  # never gives way less than asked
    looped = lc.spread(np.roll(give, 3, axis=0), 1, loop=True)   # the peak at frame 6
    assert looped[0, 0] == pytest.approx(1 / 3)


def _arm_into_chest() -> StyleLayer:
    """A layer that swings the right upper arm 1.2 rad in and bends the elbow 1.5 rad:
    the forearm goes about 9 cm into the chest of the DeepMimic walk."""
    layer = StyleLayer.identity(1)
    rotations, hinges = layer.rotations.copy(), layer.hinges.copy()
    rotations[0, 5] = [1.2, 0.0, 0.0]           # right shoulder (root tilt is channel 0)
    hinges[0, 1] = 1.5                          # right elbow
    return StyleLayer(rotations, hinges)


def test_an_arm_swung_into_the_body_gives_way(deepmimic_walk):
    pose = PoseArrays.of(deepmimic_walk)
    layer = _arm_into_chest()
    through = style_pose(pose, layer, None, clear=False).to_motion(deepmimic_walk)
    kept = style_pose(pose, layer, None).to_motion(deepmimic_walk)
    assert bc.new_penetration(deepmimic_walk, through)[0] > 0.05
    assert bc.new_penetration(deepmimic_walk, kept)[0] <= lc.TOLERANCE + 1e-9
    # the left arm, which was clear, is the baseline's; the right is turned out of the chest
    # and keeps its bend
    np.testing.assert_allclose(kept.joint_quaternions[:, 7], deepmimic_walk.joint_quaternions[:, 7])
    bent = lc.bounded_hinges(deepmimic_walk.hinge_angles, np.broadcast_to(layer.hinges[0],
                                                                          (kept.num_frames, 4)))
    kept_bend = np.isclose(kept.hinge_angles[:, 1], bent[:, 1])
    assert kept_bend.mean() > 0.5
    assert not np.allclose(kept.joint_quaternions[:, 4], through.joint_quaternions[:, 4])


def test_an_arm_that_cannot_turn_clear_is_scaled_back(deepmimic_walk, monkeypatch):
    monkeypatch.setattr(lc, "MAX_TURN", 0.02)
    pose = PoseArrays.of(deepmimic_walk)
    kept = style_pose(pose, _arm_into_chest(), None).to_motion(deepmimic_walk)
    assert bc.new_penetration(deepmimic_walk, kept)[0] <= lc.TOLERANCE + 1e-9
    bend = kept.hinge_angles[:, 1] - deepmimic_walk.hinge_angles[:, 1]
    assert bend.min() < 1.4                                 # less than the layer's 1.5 rad


def test_a_clear_layer_is_unchanged(deepmimic_walk):
    pose = PoseArrays.of(deepmimic_walk)
    layer = StyleLayer.identity(1)
    rotations = layer.rotations.copy()
    rotations[0, 5] = [-0.3, 0.0, 0.0]          # the right arm a little out, away from the body
    layer = StyleLayer(rotations, layer.hinges)
    free = style_pose(pose, layer, None, clear=False)
    guarded = style_pose(pose, layer, None)
    np.testing.assert_array_equal(free.joint_quaternions, guarded.joint_quaternions)


def test_a_stream_eases_the_give_way_back():
    easing = lc.StreamEasing(0.1)
    easing.advance(0.0)
    np.testing.assert_array_equal(easing.give(np.array([[0.8, 0.0]]), "turn"), [[0.8, 0.0]])
    # back down at 1 / (2 * 0.1 s) per second: by 0.4 after 0.08 s
    easing.advance(0.08)
    np.testing.assert_allclose(easing.give(np.zeros((1, 2)), "turn"), [[0.4, 0.0]])
    # up again at once, and each kind keeps its own
    np.testing.assert_array_equal(easing.give(np.array([[0.9, 0.1]]), "turn"), [[0.9, 0.1]])
    np.testing.assert_array_equal(easing.give(np.zeros((1, 1)), "legs"), [[0.0]])
    # a turn easing back keeps its last contact's axis
    first = easing.axes(np.array([[[0, 0, 1.0], [1.0, 0, 0]]]), np.array([[True, True]]))
    later = easing.axes(np.zeros((1, 2, 3)), np.array([[False, True]]))
    np.testing.assert_array_equal(later, [[[0, 0, 1.0], [0, 0, 0]]])
    assert first.shape == later.shape


def test_a_clip_turns_the_frames_around_a_contact_about_its_axis():
    axes = np.zeros((5, 2, 3))
    axes[1, 0] = [0, 0, 1.0]
    axes[4, 0] = [1.0, 0, 0]
    inside = np.zeros((5, 2), dtype=bool)
    inside[[1, 4], 0] = True
    eased = lc.ClipEasing(1, loop=False).axes(axes, inside)
    # before the first contact its axis; between the two, a third and two thirds of the way
    # from the first's axis to the second's (normalised)
    third = np.array([1.0, 0.0, 2.0]) / np.sqrt(5.0)
    two_thirds = np.array([2.0, 0.0, 1.0]) / np.sqrt(5.0)
    np.testing.assert_allclose(eased[:, 0], [[0, 0, 1], [0, 0, 1], third, two_thirds, [1, 0, 0]])
    np.testing.assert_array_equal(eased[:, 1], 0.0)
    # a loop: frame 0 lies between the contact at frame 4 (one frame before it, across the
    # wrap) and the one at frame 1 (one after), half way
    looped = lc.ClipEasing(1, loop=True).axes(axes, inside)
    np.testing.assert_allclose(looped[0, 0], np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0))
    np.testing.assert_allclose(looped[2:4, 0], [third, two_thirds])


def test_feet_fraction_by_hand():
    excess = np.array([0.01, -0.02, 0.02, 0.03])
    narrowing = np.array([0.04, 0.05, 0.03, -0.01])
    # frame 0: 1 - 0.01 / 0.04; frame 2: 1 - 0.02 / 0.03; frame 3 widened, so it does not count
    assert lc.feet_fraction(excess, narrowing) == pytest.approx(1.0 - 0.02 / 0.03)
    assert lc.feet_fraction(np.array([-0.01, 0.0]), np.array([0.05, 0.05])) == 1.0
    assert lc.feet_fraction(np.array([0.02]), np.array([-0.03])) == 1.0
    assert lc.feet_fraction(np.array([0.05]), np.array([0.02])) == 0.0


def test_a_narrower_stance_does_not_put_one_shin_into_the_other(monkeypatch):
    """The shipped angry run layer narrows the run's stance until one shin passes through
    the other (4.7 cm); the feet's sideways offsets are scaled back and the knees turned
    out, and the planted feet stay planted."""
    from pathlib import Path

    from eemc.emotions import PRESETS
    from eemc.motion import load_motion
    from eemc.synthesis import style_edit
    from eemc.synthesis.evaluation import evaluate_edit
    from eemc.synthesis.synthesizer import Synthesizer

    run = load_motion(Path(__file__).resolve().parents[2] / "data" / "motions" / "bandai_run_neutral.json")
    with Synthesizer() as synthesizer:
        kept = synthesizer.synthesize(run, PRESETS["Angry"], "style").motion
        with monkeypatch.context() as patch:
            patch.setattr(style_edit, "keep_legs_apart",
                          lambda baseline, styled, offsets, finished, *rest: finished)
            through = synthesizer.synthesize(run, PRESETS["Angry"], "style").motion
    crossed, apart = evaluate_edit(run, through, PRESETS["Angry"]), evaluate_edit(run, kept, PRESETS["Angry"])
    assert crossed.body_penetration > 0.04 and crossed.body_penetration_pair == "right_knee/left_knee"
    assert apart.body_penetration < 0.01
    assert apart.feet.planted_slide < 0.005 and apart.contact_order_kept


def test_a_swivel_turns_the_knees_out_and_keeps_the_feet(deepmimic_walk):
    from eemc import humanoid as hum
    from eemc import rotations as rot

    pose = PoseArrays.of(deepmimic_walk)
    look = lc.look_at(pose)
    headings = rot.heading_angle(deepmimic_walk.root_rotations)
    turned = lc._swivelled(pose, look, headings, np.full(deepmimic_walk.num_frames, 0.3))
    positions, orientations = hum.forward_kinematics(turned.root_positions, turned.root_rotations,
                                                     turned.joint_quaternions, turned.hinge_angles)
    for side in ("left", "right"):
        ankle = hum.LINK_INDEX[f"{side}_ankle"]
        np.testing.assert_allclose(positions[:, ankle], look.positions[:, ankle], atol=1e-9)
        assert rot.angle_between(orientations[:, ankle], look.orientations[:, ankle]).max() < 1e-6
    np.testing.assert_array_equal(turned.hinge_angles, pose.hinge_angles)

    def knee_gap(points):
        local = rot.to_heading_frame(points, deepmimic_walk.root_positions, headings)
        return local[:, hum.LINK_INDEX["right_knee"], 2] - local[:, hum.LINK_INDEX["left_knee"], 2]

    # each knee moved out on its own side: the gap between them (right minus left) widens
    assert np.all(knee_gap(positions) > knee_gap(look.positions) + 0.01)


def test_swivel_knees_leaves_clear_legs_alone(deepmimic_walk):
    pose = PoseArrays.of(deepmimic_walk)
    headings = np.zeros(deepmimic_walk.num_frames)
    assert lc.swivel_knees(pose, lc.allowance(pose), headings) is pose


def test_an_arm_that_gives_way_does_not_jump_between_frames(deepmimic_walk):
    """The shipped afraid layer on the DeepMimic walk raises the arms into the chest: the
    guard turns them out and scales them back.  A frame where easing a neighbour's
    scale-back would put the arm back in the body gives way further (not back to its own,
    much smaller, give-way), and the turn axes between contacts blend, so no hand jumps:
    the fastest hand stays under 7 m/s (13 m/s before; the actors' fastest fists are about
    6 m/s)."""
    from eemc.emotions import PRESETS
    from eemc.synthesis.synthesizer import Synthesizer

    from repo_scripts import load_script

    script = load_script("scripts/limb_contacts.py")
    with Synthesizer() as synthesizer:
        edited = synthesizer.synthesize(deepmimic_walk, PRESETS["Afraid"], "style").motion
    assert script.peak_hand_speed(edited) < 7.0

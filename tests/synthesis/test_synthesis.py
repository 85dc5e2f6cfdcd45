"""Motion synthesis (eemc.synthesis: rules, coefficients, synthesizer, feet; thesis §4.3, §5.5).

The PAD -> LMA generator is replaced by stubs whose answer is known (scaled
copies of the baseline's own features), and the classifier, where the CLI needs
one, by a tiny XGBoost model trained here in a second; so the tests do not
depend on the trained models and stay quick.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.cli import main
from eemc.emotions import pad_of
from eemc.errors import InputError
from eemc.lma import FEATURE_INDEX, FEATURE_NAMES, NUM_FEATURES, extract_lma_features
from eemc.motion import Motion, load_motion
from eemc.synthesis import coefficients as coef
from eemc.synthesis import lma_target
from eemc.synthesis import rule_pose
from eemc.synthesis import rules
from eemc.synthesis.baseline import analyse_baseline
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.frame_synthesizer import FrameSynthesizer, crossfade
from eemc.synthesis.lma_target import generator_lma_config
from eemc.synthesis import synthesizer as synth
from eemc.synthesis.evaluation import evaluate_edit, foot_report, landing_order, same_landing_order
from eemc.synthesis.feet import foot_frames, lock_feet, lowest_sole_heights
from eemc.synthesis.ik import IKSolver
from eemc.synthesis import pace
from eemc.synthesis.pace import PaceConfig
from eemc.synthesis.response import ResponseConfig

WALK = (Path(__file__).resolve().parents[1] / "fixtures" / "bandai" / "converted"
        / "dataset-1_walk_normal_001.json")
THESIS_FIT = ResponseConfig(fit="eq_4_1")
"""The thesis's open-loop fit, whose coefficients for a scaled target are known by hand."""
POSTURE_ONLY = SynthesisConfig(pace=PaceConfig(enabled=False), response=THESIS_FIT)
"""The six posture rules alone (the baseline's clock and steps kept), fitted by Eq. 4.1:
what the rule tests check."""


# --------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def walk() -> Motion:
    """Two seconds of a Bandai neutral walk (61 frames at 30 fps)."""
    return load_motion(WALK).slice(0, 61)


class StubGenerator:
    """A generator whose features are the baseline's mean features (default 5-frame LMA
    windows) times ``factor(pad)``: every relative coefficient of Eq. 4.1 is then that
    factor.  For Table 5.1's Neutral it gives the baseline's mean itself (``neutral``), so
    the response fit's target (the baseline plus the change from Neutral) is the scaled
    mean too."""

    def __init__(self, motion: Motion, factor):
        self.mean = self.neutral = extract_lma_features(motion).mean(axis=0)
        self.factor = factor

    def __call__(self, pad, method):
        if tuple(pad) == pad_of("Neutral"):
            return self.neutral
        return self.mean * self.factor(pad)

    def lma_config(self, method):
        from eemc.lma import LMAConfig

        return LMAConfig()


def scaled_generator(motion: Motion, factor: float) -> StubGenerator:
    return StubGenerator(motion, lambda pad: factor)


def mixed_generator(motion: Motion) -> StubGenerator:
    """Features of a sad-looking target for negative pleasure, an expansive one otherwise."""
    return StubGenerator(motion, lambda pad: 0.75 if pad[0] < 0 else 1.25)


@pytest.fixture(scope="module")
def solver():
    with IKSolver() as instance:
        yield instance


@pytest.fixture(scope="module")
def sad_result(walk, solver):
    """An edit that lowers the hips, slumps the chest, narrows the arms and feet, tilts the head."""
    synthesizer = synth.Synthesizer(POSTURE_ONLY, generator=scaled_generator(walk, 0.75), solver=solver)
    return synthesizer.synthesize(walk, (-0.6, -0.4, -0.3))


@pytest.fixture(scope="module")
def proud_result(walk, solver):
    """An edit that raises the hips (as far as the legs reach) and widens arms and feet."""
    synthesizer = synth.Synthesizer(POSTURE_ONLY, generator=scaled_generator(walk, 1.3), solver=solver)
    return synthesizer.synthesize(walk, (0.4, 0.2, 0.35))


@pytest.fixture(scope="module")
def tiny_classifier(tmp_path_factory) -> Path:
    """A 3-booster PAD regressor trained on random features in well under a second."""
    import xgboost

    from eemc.classifier import PadRegressor, Standardizer, save_pad_regressor

    rng = np.random.default_rng(0)
    features = rng.uniform(0.1, 2.0, (200, NUM_FEATURES))
    pad = np.tanh(features[:, :3] - 1.0)
    scaler = Standardizer.fit(features)
    boosters = tuple(
        xgboost.train({"max_depth": 2, "nthread": 1}, xgboost.DMatrix(scaler.transform(features),
                                                                      label=pad[:, c]), 5)
        for c in range(3))
    regressor = PadRegressor(feature_names=FEATURE_NAMES, scaler=scaler, boosters=boosters,
                             feature_indices=(tuple(range(NUM_FEATURES)),) * 3)
    folder = tmp_path_factory.mktemp("classifier") / "model"
    save_pad_regressor(regressor, folder, config={}, metrics={})
    return folder


# ----------------------------------------------------------------- coefficients
def test_eq_4_1_fit_recovers_a_known_scale():
    """Generated features = 1.23 x every baseline set: Eq. 4.1 is 0 at c = 1.23 for every rule."""
    rng = np.random.default_rng(1)
    row = rng.uniform(0.05, 3.0, NUM_FEATURES)
    baseline = np.tile(row, (12, 1))
    fitted = coef.fit_coefficients(1.23 * row, baseline)
    np.testing.assert_allclose(fitted.as_array(), 1.23, atol=1e-5)


def test_powell_agrees_with_the_closed_form_and_respects_the_bounds():
    rng = np.random.default_rng(2)
    baseline = rng.uniform(0.05, 3.0, (20, NUM_FEATURES))
    generated = baseline.mean(axis=0) * rng.uniform(0.7, 1.3, NUM_FEATURES)
    for relative in (True, False):
        powell = coef.fit_coefficients(generated, baseline, relative=relative).as_array()
        exact = coef.closed_form_coefficients(generated, baseline, relative=relative).as_array()
        np.testing.assert_allclose(powell, exact, atol=1e-5)
    # Eq. 4.1 itself: the objective at Powell's answer is no worse than at nearby values.
    raw = coef.fit_coefficients(generated, baseline, relative=False).as_array()
    scales = coef.feature_scales(baseline)
    subset = np.array([FEATURE_INDEX[n] for n in rules.RULE_FEATURES["c1"]])
    best = coef.eq_4_1(raw[0], generated, baseline, subset, scales)
    for c in (raw[0] - 1e-3, raw[0] + 1e-3):
        assert coef.eq_4_1(c, generated, baseline, subset, scales) >= best - 1e-12


def test_a_target_equal_to_the_baseline_asks_for_no_change():
    """Eq. 4.1's own minimiser shrinks it (the windows' spread); the relative coefficients do not."""
    rng = np.random.default_rng(5)
    baseline = rng.uniform(0.2, 2.0, (15, NUM_FEATURES))
    same = baseline.mean(axis=0)
    np.testing.assert_allclose(coef.fit_coefficients(same, baseline).as_array(), 1.0, atol=1e-5)
    assert np.all(coef.fit_coefficients(same, baseline, relative=False).as_array() < 0.99)
    np.testing.assert_allclose(coef.fit_coefficients(1.2 * same, baseline).as_array(), 1.2,
                               atol=1e-5)
    # Far-off targets stop at the bounds.
    np.testing.assert_allclose(coef.fit_coefficients(baseline.mean(0) * 5, baseline).as_array(),
                               1.5, atol=1e-5)
    np.testing.assert_allclose(coef.fit_coefficients(baseline.mean(0) * 0.1, baseline).as_array(),
                               0.5, atol=1e-5)


def test_coefficients_use_only_their_own_features():
    """Changing a feature outside c6's subset does not move c6."""
    rng = np.random.default_rng(3)
    baseline = rng.uniform(0.5, 1.5, (8, NUM_FEATURES))
    generated = baseline.mean(axis=0)
    changed = generated.copy()
    changed[FEATURE_INDEX["l_foot_speed"]] *= 3.0
    a = coef.fit_coefficients(generated, baseline)
    b = coef.fit_coefficients(changed, baseline)
    assert a.c6 == pytest.approx(b.c6, abs=1e-6)
    for names in rules.RULE_FEATURES.values():
        assert set(names) <= set(FEATURE_NAMES)


# ------------------------------------------------------------------------ rules
def _rule_inputs(motion: Motion):
    analysed = analyse_baseline(motion)
    return analysed.pose, analysed.planted, analysed.stats


class _Targets(NamedTuple):
    """The rules' targets as the tests read them: (K, 3) pelvis and chest, (K, 2, 3) elbows,
    hands and feet (left, right), and the arm angles used."""

    pelvis: np.ndarray
    chest: np.ndarray
    elbows: np.ndarray
    hands: np.ndarray
    feet: np.ndarray
    arms: rules.ArmAngles


def _targets(pose, planted, stats, calibration=None, **changes) -> _Targets:
    edit = rules.RULES.apply(pose, rules.RuleCoefficients(**changes), planted, stats,
                             calibration=calibration)
    return _Targets(edit.point("pelvis"), edit.point("chest"), edit.groups["elbows"],
                    edit.groups["hands"], edit.groups["feet"], edit.calibration["arms"])


def test_neutral_coefficients_ask_for_no_change(walk):
    pose, planted, stats = _rule_inputs(walk)
    targets = rules.RULES.apply(pose, rules.RuleCoefficients(), planted, stats)
    p = rule_pose.POINT
    np.testing.assert_allclose(targets.point("pelvis"), pose.points[:, p["pelvis"]], atol=1e-12)
    np.testing.assert_allclose(targets.point("chest"), pose.points[:, p["chest"]], atol=1e-9)
    np.testing.assert_allclose(targets.point("left_hand"), pose.points[:, p["left_hand"]], atol=1e-9)
    np.testing.assert_allclose(targets.point("right_elbow"), pose.points[:, p["right_elbow"]],
                               atol=1e-9)
    np.testing.assert_allclose(targets.point("right_foot"), pose.points[:, p["right_foot"]],
                               atol=1e-12)
    assert rules.g6_neck(1.0, rules.RuleConfig()) == rules.NeckEdit(0.0, 0.0)


def test_each_rule_moves_its_joint_the_way_its_features_ask(walk):
    """c > 1 makes the rule's features larger; c < 1 smaller (heading frame)."""
    pose, planted, stats = _rule_inputs(walk)
    p = rule_pose.POINT

    def targets(**changes):
        return _targets(pose, planted, stats, **changes)

    lower = targets(c1=0.8)
    assert np.allclose(lower.pelvis[:, 1] - pose.points[:, p["pelvis"], 1], -0.2 * 0.08)
    # Slumped chest: its centre goes forward and down; the head bows (g6).
    slump = targets(c2=0.7)
    assert np.all(slump.chest[:, 0] > pose.points[:, p["chest"], 0])
    assert np.all(slump.chest[:, 1] < pose.points[:, p["chest"], 1])
    config = rules.RuleConfig()
    assert rules.g6_neck(0.8, config).tilt < 0 < rules.g6_neck(1.2, config).straighten
    # A straighter back: the chest centre never comes closer to the pelvis.
    straight = targets(c2=1.3)
    distance = lambda chest: np.linalg.norm(chest - pose.points[:, p["pelvis"]], axis=-1)
    assert np.all(distance(straight.chest) >= distance(pose.points[:, p["chest"]]) - 1e-9)
    assert np.all(distance(slump.chest) < distance(pose.points[:, p["chest"]]))
    # Elbows out: further from the pelvis sideways.
    out = targets(c4=1.2)
    base_elbows = pose.points[:, [p["left_elbow"], p["right_elbow"]]]
    assert np.all(np.abs(out.elbows[..., 2]) > np.abs(base_elbows[..., 2]))
    # Wider arm swing (arm angles held at 0): the hands' forward spread grows by c3.1.
    swing = _targets(pose, planted, stats, calibration={"arms": rules.ArmAngles(0.0, 0.0)},
                     c3_1=1.3)
    base_hands = pose.points[:, [p["left_hand"], p["right_hand"]]]
    assert np.ptp(swing.hands[:, 0, 0]) > 1.2 * np.ptp(base_hands[:, 0, 0])
    # The arms carried forward (c3.3, arm angles held at 0): each arm turned 0.2 rad forward
    # about the sideways axis through its shoulder in every frame, bones' lengths kept.
    shoulders = pose.points[:, [p["left_shoulder"], p["right_shoulder"]]]
    carried = _targets(pose, planted, stats, calibration={"arms": rules.ArmAngles(0.0, 0.0)},
                       c3_3=1.4)
    np.testing.assert_allclose(rule_pose.swing_angles(carried.hands, shoulders),
                               rule_pose.swing_angles(base_hands, shoulders) + 0.4 * 0.5, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(carried.hands - shoulders, axis=-1),
                               np.linalg.norm(base_hands - shoulders, axis=-1), atol=1e-12)
    # Hands raised towards the chest: closer to it in every frame.
    raised = targets(c3_2=0.7)
    chest = pose.points[:, None, p["chest"]]
    assert np.all(np.linalg.norm(raised.hands - chest, axis=-1)
                  < np.linalg.norm(base_hands - chest, axis=-1))
    assert raised.arms.flexion > 0.0 and out.arms.abduction > 0.0
    # The arm angles are calibrated so the mean distances follow c4 and c3.2.
    pelvis = pose.points[:, None, p["pelvis"]]
    mean = lambda a, b: np.linalg.norm(a - b, axis=-1).mean()
    both = targets(c3_2=0.8, c4=1.1)
    assert mean(both.elbows, pelvis) == pytest.approx(1.1 * mean(base_elbows, pelvis), rel=1e-3)
    assert mean(both.hands, chest) == pytest.approx(0.8 * mean(base_hands, chest), rel=1e-3)
    # Feet apart sideways; never crossed when narrowed a lot.
    wide = targets(c5=1.2)
    assert np.allclose(wide.feet[:, 1, 2] - wide.feet[:, 0, 2],
                       pose.points[:, p["right_foot"], 2] - pose.points[:, p["left_foot"], 2] + 0.08)
    narrow = rules.g5_feet_offsets(0.5, stats.foot_separation, config)
    assert stats.foot_separation + narrow[1, 2] - narrow[0, 2] >= min(
        rules.RuleConfig().min_foot_separation, stats.foot_separation) - 1e-12
    # Arm targets keep the bones' lengths, so one pose meets them all.
    upper_arm = hum.skeleton().bone_length("left_elbow")
    forearm = hum.skeleton().bone_length("left_wrist")
    t = targets(c3_1=1.4, c3_2=0.6, c4=0.6)
    shoulders = pose.points[:, [p["left_shoulder"], p["right_shoulder"]]]
    np.testing.assert_allclose(np.linalg.norm(t.elbows - shoulders, axis=-1), upper_arm, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(t.hands - t.elbows, axis=-1), forearm, atol=1e-9)
    assert rules.RuleCoefficients().to_dict()["c3.1"] == 1.0


def test_smoothed_heading_removes_the_stride_wobble(walk):
    raw = rot.heading_angle(walk.root_rotations)
    smooth = rot.smoothed_headings(walk.root_rotations, walk.frame_times, 1.0)
    wobble = lambda a: np.ptp(np.unwrap(a))
    assert wobble(smooth) < 0.5 * wobble(raw)
    turned = rot.multiply(rot.from_axis_angle(rot.UP, np.array(1.0)), walk.root_rotations)
    np.testing.assert_allclose(
        np.unwrap(rot.smoothed_headings(turned, walk.frame_times, 1.0) - smooth), 1.0, atol=1e-9)


# ------------------------------------------------------------------ synthesizer
def test_intensity_zero_returns_the_baseline_exactly(walk, solver):
    synthesizer = synth.Synthesizer(POSTURE_ONLY, generator=scaled_generator(walk, 0.75), solver=solver)
    result = synthesizer.synthesize(walk, (-0.6, -0.4, -0.3), intensity=0.0)
    for name in ("frame_durations", "root_positions", "root_rotations", "joint_quaternions",
                 "hinge_angles"):
        np.testing.assert_array_equal(getattr(result.motion, name), getattr(walk, name))
    assert result.coefficients.c1 == pytest.approx(0.75, abs=1e-5)   # still fitted


def test_intensity_scales_the_edit(walk, solver, sad_result):
    synthesizer = synth.Synthesizer(POSTURE_ONLY, generator=scaled_generator(walk, 0.75), solver=solver)
    half = synthesizer.synthesize(walk, (-0.6, -0.4, -0.3), intensity=0.5).motion
    full = sad_result.motion
    full_move = evaluate_edit(walk, full, (0, 0, 0)).mean_joint_displacement
    half_move = evaluate_edit(walk, half, (0, 0, 0)).mean_joint_displacement
    assert 0.3 * full_move < half_move < 0.7 * full_move


def test_edit_keeps_root_path_duration_and_is_visible(walk, sad_result, proud_result):
    for result in (sad_result, proud_result):
        edited = result.motion
        assert edited.num_frames == walk.num_frames
        np.testing.assert_array_equal(edited.frame_durations, walk.frame_durations)
        np.testing.assert_array_equal(edited.root_positions[:, [0, 2]], walk.root_positions[:, [0, 2]])
        np.testing.assert_array_equal(edited.root_rotations, walk.root_rotations)
        report = evaluate_edit(walk, edited, result.target_pad)
        assert report.root_path_error == 0.0 and report.duration_error == 0.0
        assert report.mean_joint_displacement > 0.02      # visible: 2 cm on average
    assert np.all(sad_result.motion.root_positions[:, 1] < walk.root_positions[:, 1])


def test_planted_feet_stay_planted_and_above_the_floor(walk, sad_result, proud_result):
    for result in (sad_result, proud_result):
        feet = foot_report(walk, result.motion)
        assert feet.new_penetration < 1e-6            # no sole goes lower than floor and baseline
        assert feet.planted_slide < 1e-3              # planted ankles slide < 1 mm a frame more
        assert feet.planted_lift < 2e-3               # and stay on the floor
        assert feet.min_sole_height >= feet.baseline_min_sole_height - 1e-6


def test_keyframes_meet_their_arm_targets(walk, sad_result):
    """The IK puts the hands where the rules ask at the keyframes (the rules' targets are reachable)."""
    analysed = analyse_baseline(walk, POSTURE_ONLY)
    keys = sad_result.keyframes
    pose = rule_pose.RulePose(*(v[keys] for v in analysed.pose))
    targets = rules.RULES.apply(pose, sad_result.coefficients, analysed.planted[keys],
                                analysed.stats)
    positions, orientations = sad_result.motion.link_frames
    local = rot.to_heading_frame(rule_pose.rule_points(positions, orientations)[keys],
                                 walk.root_positions[keys], analysed.headings[keys])
    hands = local[:, [rule_pose.POINT["left_hand"], rule_pose.POINT["right_hand"]]]
    assert np.median(np.linalg.norm(hands - targets.groups["hands"], axis=-1)) < 0.01


def test_the_same_walk_turned_90_degrees_gets_the_same_edit(walk, solver, sad_result):
    turn = rot.from_axis_angle(rot.UP, np.array(np.pi / 2))
    turned = walk.replace(root_positions=rot.rotate(turn, walk.root_positions),
                          root_rotations=rot.normalize(rot.multiply(turn, walk.root_rotations)))
    synthesizer = synth.Synthesizer(POSTURE_ONLY, generator=scaled_generator(walk, 0.75), solver=solver)
    result = synthesizer.synthesize(turned, (-0.6, -0.4, -0.3))
    np.testing.assert_allclose(result.coefficients.as_array(), sad_result.coefficients.as_array(),
                               atol=1e-9)
    expected = rot.rotate(turn, sad_result.motion.link_positions)
    assert np.abs(result.motion.link_positions - expected).max() < 1e-6     # 2e-10 m measured


def test_motion_too_short_for_one_window_is_an_input_error(walk, solver):
    synthesizer = synth.Synthesizer(generator=scaled_generator(walk, 1.0), solver=solver)
    with pytest.raises(InputError, match="too short"):
        synthesizer.synthesize(walk.slice(0, 3), (0.0, 0.0, 0.0))
    with pytest.raises(InputError):
        synthesizer.synthesize(walk, (0.0, 1.5, 0.0))
    with pytest.raises(InputError):
        synthesizer.synthesize(walk, (0.0, 0.0, 0.0), intensity=1.2)
    with pytest.raises(InputError):
        synthesizer.synthesize(walk, (0.0, 0.0, 0.0), method="gan")


def test_config_round_trips_through_json():
    config = SynthesisConfig(keyframe_step=3, coefficient_bounds=(0.6, 1.4))
    again = SynthesisConfig.from_dict(json.loads(json.dumps(config.to_dict())))
    assert again == config
    with pytest.raises(ValueError):
        SynthesisConfig(coefficient_bounds=(1.1, 1.5))


def test_lock_feet_puts_ankles_on_reachable_targets(walk):
    positions, orientations = foot_frames(walk)
    targets = positions + np.array([0.0, 0.02, 0.03])        # up 2 cm, 3 cm to the side
    locked = lock_feet(walk, targets, orientations)
    new_positions, new_orientations = foot_frames(locked)
    np.testing.assert_allclose(new_positions, targets, atol=1e-6)
    assert np.max(rot.angle_between(new_orientations, orientations)) < 1e-6


# ------------------------------------------------------------------- cross-fade
def test_kinematic_crossfade_blends_without_a_pop(walk, sad_result, proud_result):
    start = 0.6
    config = SynthesisConfig(crossfade_seconds=0.5, pace=PaceConfig(enabled=False))
    faded = crossfade(walk, sad_result.motion, proud_result.motion, start, config)
    times = walk.frame_times
    np.testing.assert_allclose(faded.link_positions[times < start],
                               sad_result.motion.link_positions[times < start], atol=1e-6)
    # A foot planted when the fade ends keeps its place until it lifts, then catches up;
    # in this clip both feet have lifted by 1.65 s.
    late = times > 1.65
    np.testing.assert_allclose(faded.link_positions[late], proud_result.motion.link_positions[late],
                               atol=2e-3)
    step = lambda m: np.abs(np.diff(m.link_positions, axis=0)).max()
    assert step(faded) < 1.3 * max(step(sad_result.motion), step(proud_result.motion))
    assert foot_report(walk, faded).planted_slide < 1e-3


def test_frame_synthesizer_edits_one_pose_at_a_time_and_crossfades(walk, solver):
    config = SynthesisConfig(crossfade_seconds=0.4, pace=PaceConfig(enabled=False),
                             response=THESIS_FIT)
    with FrameSynthesizer(walk, config, generator=mixed_generator(walk),
                                solver=solver) as frames:
        first = walk.slice(0, 1)
        assert frames.edit(first, 0.0) is first        # no target yet: the pose as it came
        sad = frames.set_target((-0.6, -0.4, -0.3), now=0.0)
        assert sad.c1 == pytest.approx(0.75, abs=1e-5)
        edited = [frames.edit(walk.slice(f, f + 1), t) for f, t in
                  zip(range(walk.num_frames), walk.frame_times)]
        halfway = frames.state(0.2)
        assert sad.c1 < halfway.coefficients.c1 < 1.0 and 0.0 < halfway.intensity < 1.0
        assert (0.0 < halfway.calibration["arms"].flexion
                < frames.state(0.4).calibration["arms"].flexion)  # elbows bend in
        assert frames.state(0.4).coefficients.c1 == pytest.approx(sad.c1)
        # A new target mid-stream starts from where the edit is: no jump.
        proud = frames.set_target((0.4, 0.2, 0.35), now=1.0)
        assert frames.state(1.0).coefficients.c1 == pytest.approx(sad.c1)
        assert frames.state(1.4).coefficients.c1 == pytest.approx(proud.c1) and proud.c1 > 1.1
    stacked = np.concatenate([m.link_positions for m in edited])
    assert np.abs(np.diff(stacked, axis=0)).max() < 1.3 * np.abs(np.diff(walk.link_positions, axis=0)).max()
    # Late frames carry the full sad edit: the pelvis is lower.
    assert np.all(stacked[30:, 0, 1] < walk.link_positions[30:, 0, 1])
    # The per-frame edit of a late frame is close to the batch edit of that frame.
    batch = synth.Synthesizer(config, generator=mixed_generator(walk), solver=solver).synthesize(
        walk, (-0.6, -0.4, -0.3)).motion
    assert np.abs(stacked[40] - batch.link_positions[40]).max() < 0.03


# ---------------------------------------------------------------------------- CLI
@pytest.fixture
def cli_env(monkeypatch, walk, tiny_classifier, tmp_path):
    monkeypatch.setattr(lma_target, "default_generator", mixed_generator(walk))
    source = tmp_path / "walk.json"
    from eemc.motion import save_motion

    save_motion(walk, source)
    return source, tiny_classifier, tmp_path


def test_cli_writes_motion_record_and_prints_json(cli_env, capsys):
    source, classifier, folder = cli_env
    out = folder / "sad.json"
    code = main(["synthesize", str(source), "--emotion", "sAd", "-o", str(out), "--json",
                 "--classifier", str(classifier)])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    for key in ("output", "target_pad", "method", "intensity", "coefficients",
                "synthesis_seconds", "predicted_pad"):
        assert key in printed
    assert printed["target_pad"] == [-0.6, -0.4, -0.3] and printed["emotion"] == "Sad"
    assert set(printed["coefficients"]) == set(rules.COEFFICIENT_NAMES)
    edited = load_motion(out)
    # Sad is slower: the file plays at the edit's own tempo, its duration the baseline's / tempo.
    assert 0.0 < printed["tempo"] < 1.0 and printed["stride_scale"] > 0.0
    assert edited.duration == pytest.approx(printed["duration_seconds"], abs=1e-4)   # file precision
    assert printed["duration_seconds"] == pytest.approx(load_motion(source).duration / printed["tempo"],
                                                        abs=1e-9)
    assert printed["pace_note"] is None
    record = json.loads((folder / "sad.synthesis.json").read_text())
    assert SynthesisConfig.from_dict(record["config"]) == SynthesisConfig()
    code = main(["synthesize", str(source), "--pad", "0.3", "0.3", "0.9", "--intensity", "0.5",
                 "--method", "direct", "-o", str(folder / "c.bvh"), "--classifier", str(classifier)])
    assert code == 0 and (folder / "c.bvh").exists()


@pytest.mark.parametrize("args, message", [
    (["--emotion", "Bored"], "unknown emotion"),
    (["--pad", "0", "1.2", "0"], "[-1, 1]"),
    (["--emotion", "happy", "--intensity", "1.5"], "intensity"),
    (["--emotion", "happy", "--intensity", "-0.1"], "intensity"),
])
def test_cli_bad_input_is_one_line_exit_2_and_writes_nothing(cli_env, capsys, args, message):
    source, classifier, folder = cli_env
    out = folder / "out.json"
    code = main(["synthesize", str(source), *args, "-o", str(out), "--render",
                 str(folder / "out.gif"), "--classifier", str(classifier)])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.count("\n") == 1
    assert sorted(p.name for p in folder.iterdir()) == ["walk.json"]


def test_cli_motion_too_short_is_exit_2(cli_env, capsys, walk):
    source, classifier, folder = cli_env
    from eemc.motion import save_motion

    save_motion(walk.slice(0, 4), folder / "short.json")
    code = main(["synthesize", str(folder / "short.json"), "--emotion", "Tired", "-o",
                 str(folder / "out.json"), "--classifier", str(classifier)])
    err = capsys.readouterr().err
    assert code == 2 and "too short" in err and err.count("\n") == 1
    assert not (folder / "out.json").exists()


# ------------------------------------------------------------------------ report
def test_report_writes_tables_for_each_emotion(walk, tiny_classifier, tmp_path):
    from eemc.classifier import load_pad_regressor
    from eemc.motion import save_motion
    from eemc.pose_reader import load_reader
    from eemc.results.synthesis_report import ReportConfig, synthesis_report

    save_motion(walk, tmp_path / "walk.json")
    record = synthesis_report(tmp_path / "docs", load_pad_regressor(tiny_classifier),
                              baselines={"walk": tmp_path / "walk.json"},
                              config=ReportConfig(emotions=("Sad", "Happy")),
                              generator=mixed_generator(walk), render=False, command="test",
                              log=lambda line: None, reader=load_reader())
    assert [row["emotion"] for row in record["rows"]] == ["Sad", "Happy"]
    text = (tmp_path / "docs" / "synthesis_results.md").read_text()
    assert "| Sad |" in text and "Nearest-emotion hits" in text
    # the independent reader's column: its reading of each edit, and its record
    for row in record["rows"]:
        assert row["reader_hit"] == (row["reader_nearest"] == row["emotion"])
        assert f"| {row['reader_nearest']} ({'**hit**' if row['reader_hit'] else 'miss'}) |" in text
    assert record["reader"]["take_out_clips"] > 0 and "*Independent reader*" in text
    assert "The classifier's largest features" in text
    for ranked in record["classifier_gain_shares"].values():
        shares = [share for _, share in ranked]
        assert shares == sorted(shares, reverse=True) and 0.0 < sum(shares) <= 1.0 + 1e-9
    saved = json.loads((tmp_path / "docs" / "synthesis_results.json").read_text())
    assert saved["rows"][0]["feet"]["new_penetration"] < 1e-4     # a tenth of a millimetre


def test_fast_geometry_helpers_match_the_reference_ones(walk):
    points = np.random.default_rng(4).normal(size=(5, 7, 3))
    origins, headings = walk.root_positions[:5], walk.headings[:5]
    local = rule_pose.to_heading_frame(points, origins, headings)
    np.testing.assert_allclose(local, rot.to_heading_frame(points, origins, headings), atol=1e-12)
    np.testing.assert_allclose(rule_pose.from_heading_frame(local, origins, headings), points, atol=1e-12)
    np.testing.assert_allclose(rot.from_heading_frame(local, origins, headings), points, atol=1e-12)
    positions, orientations = rule_pose.link_frames(walk)
    np.testing.assert_allclose(positions, walk.link_positions, atol=1e-12)
    assert rot.angle_between(orientations, walk.link_frames[1]).max() < 1e-6


@pytest.mark.parametrize("name", ["dataset-1_run_normal_001", "dataset-1_walk_angry_001"])
def test_any_locomotion_clip_can_be_edited(name, solver):
    """Not only the neutral walk: a run and an angry walk, with feet kept planted."""
    clip = load_motion(WALK.parent / f"{name}.json")
    for factor in (0.75, 1.3):
        synthesizer = synth.Synthesizer(POSTURE_ONLY, generator=scaled_generator(clip, factor), solver=solver)
        edited = synthesizer.synthesize(clip, (0.0, 0.0, 0.0)).motion
        report = evaluate_edit(clip, edited, (0.0, 0.0, 0.0))
        assert report.mean_joint_displacement > 0.01
        assert report.feet.new_penetration < 1e-6 and report.feet.planted_slide < 1e-3
        assert report.feet.planted_lift < 2e-3
        # With the pace free too: the clock changes, the route stays, nothing sinks a millimetre.
        synthesizer = synth.Synthesizer(generator=scaled_generator(clip, factor), solver=solver)
        result = synthesizer.synthesize(clip, (0.0, 0.0, 0.0))
        report = evaluate_edit(clip, result.motion, (0.0, 0.0, 0.0))
        # The route (the root path over a gait cycle) is kept; the pelvis's sway about it
        # may change with the posture and the stride.
        assert (result.pace.tempo < 1.0) == (factor < 1.0) and report.route_error < 0.05
        assert report.root_path_error < 0.08
        assert report.feet.new_penetration < 1e-3 and report.feet.planted_lift < 3e-3


def test_baseline_features_are_extracted_as_the_generator_was_trained(walk, solver):
    """A generator trained on 15-frame windows gets the baseline's 15-frame feature sets."""
    from eemc.lma import LMAConfig

    class FifteenFrameGenerator:
        def __init__(self):
            self.mean = extract_lma_features(walk, LMAConfig(pool_rate=-2)).mean(axis=0)

        def __call__(self, pad, method):
            return self.mean

        def lma_config(self, method):
            return LMAConfig(pool_rate=-2)

    result = synth.Synthesizer(generator=FifteenFrameGenerator(), solver=solver).synthesize(
        walk, (0.0, 0.0, 0.0))
    assert result.lma_config.pool_rate == -2
    assert result.baseline_features.shape[0] == 61 // 15
    np.testing.assert_allclose(result.coefficients.as_array(), 1.0, atol=1e-5)


def test_generator_lma_config_is_read_from_a_model_manifest():
    from eemc.lma import LMAConfig

    class Loaded:        # like eemc.generators.Generator: a manifest, no lma_config method
        manifest = {"extra": {"lma_config": LMAConfig(pool_rate=-2).to_dict()}}

        def __call__(self, pad, method):
            return np.ones(NUM_FEATURES)

    assert generator_lma_config(Loaded(), "ae") == LMAConfig(pool_rate=-2)
    stub = StubGenerator(load_motion(WALK).slice(0, 20), lambda pad: 1.0)
    assert generator_lma_config(stub, "ae") == LMAConfig()


def test_shifted_reading_moves_only_the_columns_given(tiny_classifier):
    from eemc.classifier import final_pad_prediction, load_pad_regressor
    from eemc.results.synthesis_report import shifted_reading

    regressor = load_pad_regressor(tiny_classifier)
    sets = np.random.default_rng(5).uniform(0.5, 1.5, (12, NUM_FEATURES))
    own = np.asarray(final_pad_prediction(np.clip(regressor.predict(sets), -1, 1)))
    np.testing.assert_allclose(shifted_reading(regressor, sets, np.zeros(3), [0, 1, 2]), own)
    # The tiny classifier reads f1-f3: a change elsewhere reads as the baseline.
    np.testing.assert_allclose(shifted_reading(regressor, sets, np.full(4, 0.4), [5, 6, 7, 8]), own)
    np.testing.assert_allclose(shifted_reading(regressor, sets, np.full(3, 0.4), [0, 1, 2]),
                               final_pad_prediction(np.clip(regressor.predict(
                                   np.column_stack([sets[:, :3] + 0.4, sets[:, 3:]])), -1, 1)))


# ------------------------------------------------------------------------- pace
def test_fit_pace_recovers_known_tempo_and_stride():
    """Features that follow f k^a s^b exactly: Powell finds the (k, s) that made them."""
    rng = np.random.default_rng(3)
    baseline = rng.uniform(0.5, 2.0, (6, NUM_FEATURES))
    sensitivities = pace.Sensitivities(tempo=rng.uniform(0.5, 2.0, NUM_FEATURES),
                                       stride=rng.uniform(0.0, 1.0, NUM_FEATURES))
    wanted = pace.PaceFactors(0.8, 1.15)
    generated = sensitivities.scale(baseline.mean(axis=0), wanted)
    found = pace.fit_pace(generated, baseline, sensitivities)
    assert found.tempo == pytest.approx(0.8, rel=2e-3) and found.stride == pytest.approx(1.15, rel=2e-3)
    assert pace.fit_pace(baseline.mean(axis=0), baseline, sensitivities) == pace.PaceFactors()
    # Beyond the bounds: clamped to them.
    too_fast = sensitivities.scale(baseline.mean(axis=0), pace.PaceFactors(3.0, 1.0))
    assert pace.fit_pace(too_fast, baseline, sensitivities).tempo == pytest.approx(1.6)


def test_retime_keeps_first_and_last_frame_and_divides_the_duration(walk):
    for tempo in (0.6, 1.45):
        fast = pace.retime(walk, tempo)
        assert fast.duration == pytest.approx(walk.duration / tempo, abs=1e-9) and not fast.loop
        np.testing.assert_allclose(fast.root_positions[[0, -1]], walk.root_positions[[0, -1]], atol=1e-12)
        assert np.ptp(fast.frame_durations[:-1]) < 1e-12                    # a constant frame rate
        assert abs(fast.fps - walk.fps) < 0.5
    assert pace.retime(walk, 1.0) is walk


def test_stride_one_is_the_baseline_and_longer_strides_keep_planted_feet(walk):
    analysed = analyse_baseline(walk)
    same = pace.stride_layout(analysed.gait, 1.0)
    np.testing.assert_allclose(same.root, walk.root_positions[:, [0, 2]], atol=1e-9)
    np.testing.assert_allclose(same.feet, analysed.foot_positions[..., [0, 2]], atol=1e-9)
    np.testing.assert_allclose(same.turn, 0.0, atol=1e-9)
    longer = pace.stride_layout(analysed.gait, 1.2)
    travel = lambda xz: np.linalg.norm(np.diff(xz, axis=0), axis=-1).sum()
    assert travel(longer.root) / travel(same.root) == pytest.approx(1.2, rel=0.05)
    # A foot that does not move in the baseline does not move in the longer stride either
    # (the root goes 1.2 times as far and the foot's offset shrinks 1.2 times as fast).
    still = np.linalg.norm(np.diff(analysed.foot_positions[..., [0, 2]], axis=0), axis=-1) < 1e-3
    moved = np.linalg.norm(np.diff(longer.feet, axis=0), axis=-1)
    assert still.sum() > 10 and moved[still].max() < 5e-3


@pytest.fixture(scope="module")
def brisk_result(walk, solver):
    """The default synthesizer (pace rules on) asked for a faster, longer-striding walk."""
    def factor(pad):
        scale = np.ones(NUM_FEATURES)
        for name in pace.PACE_FEATURES:
            scale[FEATURE_INDEX[name]] = 1.3 if "speed" in name or "stride" in name else 1.6
        return scale
    return synth.Synthesizer(generator=StubGenerator(walk, factor), solver=solver).synthesize(
        walk, (0.8, 0.5, 0.15))


def test_pace_edit_keeps_the_route_and_the_contacts(walk, brisk_result):
    result = brisk_result
    assert result.pace.tempo > 1.05 and result.pace.stride > 1.02
    report = evaluate_edit(walk, result.motion, result.target_pad)
    assert report.tempo == pytest.approx(result.pace.tempo, rel=1e-6)
    assert report.duration_error < 1e-9
    assert report.stride == pytest.approx(result.pace.stride, rel=0.05)
    assert report.root_path_error < 0.05                 # lateral deviation from the route
    assert report.contact_order_kept
    assert report.feet.new_penetration < 2e-3
    record = result.to_json()
    assert record["tempo"] == pytest.approx(result.pace.tempo)
    assert record["duration_seconds"] == pytest.approx(walk.duration / result.pace.tempo)


def test_pace_edit_is_the_same_for_a_walk_facing_another_way(walk, solver, brisk_result):
    turn = rot.from_axis_angle(rot.UP, np.array(np.pi / 2))
    turned = walk.replace(root_positions=rot.rotate(turn, walk.root_positions),
                          root_rotations=rot.normalize(rot.multiply(turn, walk.root_rotations)))
    generator = StubGenerator(walk, lambda pad: 1.0)
    generator.mean = brisk_result.generated_features
    result = synth.Synthesizer(generator=generator, solver=solver).synthesize(turned, (0.8, 0.5, 0.15))
    assert result.pace.tempo == pytest.approx(brisk_result.pace.tempo, abs=1e-6)
    assert result.pace.stride == pytest.approx(brisk_result.pace.stride, abs=1e-6)
    expected = rot.rotate(turn, brisk_result.motion.link_positions)
    assert np.abs(result.motion.link_positions - expected).max() < 1e-5


def test_half_intensity_takes_the_pace_half_way(walk, solver, brisk_result):
    generator = StubGenerator(walk, lambda pad: 1.0)
    generator.mean = brisk_result.generated_features
    half = synth.Synthesizer(generator=generator, solver=solver).synthesize(walk, (0.8, 0.5, 0.15),
                                                                           intensity=0.5)
    assert half.applied_pace.tempo == pytest.approx(brisk_result.pace.tempo ** 0.5)
    assert half.motion.duration == pytest.approx(walk.duration / half.applied_pace.tempo, abs=1e-9)


def test_a_clip_without_steps_keeps_its_pace_and_says_so(walk, solver):
    still = walk.replace(root_positions=np.repeat(walk.root_positions[:1], walk.num_frames, 0),
                         root_rotations=np.repeat(walk.root_rotations[:1], walk.num_frames, 0),
                         joint_quaternions=np.repeat(walk.joint_quaternions[:1], walk.num_frames, 0),
                         hinge_angles=np.repeat(walk.hinge_angles[:1], walk.num_frames, 0))
    result = synth.Synthesizer(generator=scaled_generator(still, 0.75), solver=solver).synthesize(
        still, (-0.6, -0.4, -0.3))
    assert result.pace == pace.PaceFactors() and "tempo and stride kept" in result.pace_note
    assert result.motion.num_frames == still.num_frames
    assert result.to_json()["pace_note"] == result.pace_note


def test_frame_synthesizer_tells_the_caller_its_playback_rate(walk, solver):
    """Per-frame mode: the tempo of the target, cross-faded, at the intensity, for the caller's clock."""
    config = SynthesisConfig(crossfade_seconds=0.4)
    with FrameSynthesizer(walk, config, generator=scaled_generator(walk, 0.75),
                                solver=solver) as frames:
        assert frames.playback_rate(0.0) == 1.0
        frames.set_target((-0.6, -0.4, -0.3), now=0.0)
        slow = frames.playback_rate(0.4)
        assert slow < 0.95
        assert slow < frames.playback_rate(0.2) < 1.0           # cross-faded, no jump
        frames.set_intensity(0.5, now=1.0)
        assert frames.playback_rate(1.4) == pytest.approx(frames.state(1.4).pace.tempo ** 0.5)


def test_a_shuffling_walk_lands_its_steps_in_turn():
    # The fixture's sad walk shuffles: both soles are within 2 cm of the floor in 96 % of its
    # frames, so by height alone hardly a step would land.  A foot is down where it is
    # planted (near the floor and still): the three landings of its 2.5 s alternate.
    sad = load_motion(WALK.with_name("dataset-1_walk_sad_001.json"))
    positions, orientations = foot_frames(sad)
    assert (lowest_sole_heights(positions, orientations) <= 0.02).all(axis=1).mean() > 0.9
    assert landing_order(sad) == [0, 1, 0]


def test_loops_compare_their_landings_as_cycles():
    assert same_landing_order([0, 1, 0], [0, 1, 0], loop=False)
    assert not same_landing_order([1, 0, 1], [0, 1, 0], loop=False)     # the other foot first
    assert same_landing_order([0, 1], [1, 0], loop=True)                # one cycle, another start
    assert not same_landing_order([0, 1, 0, 1], [1, 0], loop=True)      # a step more per loop
    walk = load_motion(WALK)                                            # 2.5 s, not a loop
    order = landing_order(walk)
    assert order == [0, 1, 0, 1]
    # The same frames as a loop: the right foot is down in the last frame and in the first,
    # so nothing lands across the wrap, and the order stays.
    assert landing_order(walk.replace(loop=True)) == [0, 1, 0, 1]

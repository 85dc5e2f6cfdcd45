"""The style method (eemc.synthesis.style, style_training; the learned style layers).

Phase, Fourier fits and the kernel regression are checked on hand-made inputs
whose answers are known; training runs on the Bandai fixture clips (a neutral
and an angry walk of one actor: the angry walk is faster, Bandai's own labels
say so and the clips show it), and the synthesizer applies the result.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc.cli import main
from eemc.errors import InputError
from eemc.motion import load_motion, save_motion
from eemc.synthesis import style
from eemc.synthesis import style_calibration as calibration
from eemc.synthesis import style_training as training
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.frame_synthesizer import FrameSynthesizer
from eemc.synthesis.style_edit import apply_style
from eemc.synthesis import synthesizer as synth
from eemc.synthesis.evaluation import foot_report
from eemc.synthesis.ik import IKSolver
from eemc.synthesis.pace import PaceFactors

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "bandai"
WALK = FIXTURES / "converted" / "dataset-1_walk_normal_001.json"
ANGRY = (-0.5, 0.8, 0.9)


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("style") / "model"
    config = training.StyleTrainingConfig(
        calibration=calibration.CalibrationConfig(enabled=False))
    training.train_style_model(FIXTURES, folder, config, jobs=1, log=lambda message: None,
                               command="test")
    return folder


@pytest.fixture(scope="module")
def model(model_dir) -> style.StyleModel:
    return style.load_style_model(model_dir)


@pytest.fixture(scope="module")
def walk():
    return load_motion(WALK)


@pytest.fixture(scope="module")
def solver():
    with IKSolver() as instance:
        yield instance


# ------------------------------------------------------------------ phase
def test_gait_phase_runs_from_left_landing_through_right_landing():
    frames = 45
    planted = np.zeros((frames, 2), dtype=bool)
    planted[10:16, 0] = planted[30:36, 0] = True      # left lands at 10 and 30
    planted[20:26, 1] = True                          # right lands at 20
    times = np.arange(frames) / 30.0
    phase = style.gait_phase(planted, times)
    assert phase[10] == pytest.approx(0.0) and phase[15] == pytest.approx(0.25)
    assert phase[20] == pytest.approx(0.5) and phase[25] == pytest.approx(0.75)
    assert phase[30] == pytest.approx(0.0, abs=1e-12) or phase[30] == pytest.approx(1.0)
    assert phase[5] == pytest.approx(0.75)            # before the first landing, at the same pace
    assert phase[35] == pytest.approx(0.25)
    assert np.all((phase >= 0) & (phase < 1))


def test_no_alternating_landings_no_phase():
    planted = np.zeros((30, 2), dtype=bool)
    assert style.gait_phase(planted, np.arange(30) / 30.0) is None
    planted[5:10, 0] = planted[20:25, 0] = True       # one foot only: no step
    assert style.gait_phase(planted, np.arange(30) / 30.0) is None


def test_fourier_fit_recovers_known_coefficients():
    phase = (np.arange(24) + 0.5) / 24
    values = 1.0 + 2.0 * np.cos(2 * np.pi * phase) + 0.5 * np.sin(4 * np.pi * phase)
    coefficients = style.fit_fourier(values, phase, 3)
    np.testing.assert_allclose(coefficients, [1.0, 2.0, 0.0, 0.0, 0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(style.fourier_basis(phase, 3) @ coefficients, values, atol=1e-12)


# ------------------------------------------------------------------ layers
def test_layer_vector_round_trip_and_intensity():
    rng = np.random.default_rng(0)
    layer = style.StyleLayer(rng.normal(size=(5, 9, 3)), rng.normal(size=(5, 4)), 0.02, 0.8, 1.2)
    back = style.StyleLayer.from_vector(layer.to_vector(), 2)
    np.testing.assert_allclose(back.rotations, layer.rotations)
    np.testing.assert_allclose(back.hinges, layer.hinges)
    assert (back.height, back.tempo, back.stride) == pytest.approx((0.02, 0.8, 1.2))
    none = layer.scaled(0.0)
    assert not np.any(none.rotations) and (none.tempo, none.stride, none.height) == (1.0, 1.0, 0.0)
    half = layer.scaled(0.5)
    assert half.tempo == pytest.approx(math.sqrt(0.8)) and half.height == pytest.approx(0.01)
    rotations, hinges = layer.offsets(None, 7)           # no phase: the constant term only
    assert rotations.shape == (7, 9, 3) and np.allclose(rotations, layer.rotations[0])
    rotations, _ = layer.offsets(np.array([0.0, 0.25]))
    assert rotations.shape == (2, 9, 3)


def test_layer_between_a_profile_and_itself_is_no_change(walk):
    profile = training.clip_profile(walk)
    layer = training.layer_between(profile, profile, 3)
    assert np.allclose(layer.rotations, 0, atol=1e-9) and np.allclose(layer.hinges, 0)
    assert (layer.tempo, layer.stride, layer.height) == pytest.approx((1.0, 1.0, 0.0))


def test_kernel_ridge_reproduces_labels_and_fades_far_away():
    pads = np.array([[0.0, 0.0, 0.0], [0.8, 0.5, 0.1], [-0.6, -0.4, -0.3]])
    layers = np.array([[0.0, 0.0], [1.0, 2.0], [-1.0, 0.5]])
    weights = training.fit_kernel_ridge(pads, layers, 8.0, 1e-9)
    np.testing.assert_allclose(training.kernel(pads, pads, 8.0) @ weights, layers, atol=1e-6)
    far = training.kernel(np.array([[1.0, -1.0, 1.0]]), pads, 8.0) @ weights
    assert np.all(np.abs(far) < 1e-3)


def test_a_trend_carries_neighbouring_labels_between_them_and_keeps_each_label(tmp_path):
    """Two labels 0.6 apart with the same layer, Neutral's zero further off.  Halfway between
    them the narrow detail kernel alone has faded to no change (0.006); with a wide trend the
    layer there is nearly theirs (0.94), each label still gets its own, and a label left out is
    predicted from its neighbour (the generalisation test: 0.39 instead of nothing)."""
    pads = np.array([[0.0, 0.0, 0.0], [0.6, 0.6, 0.0], [0.6, 0.0, 0.6]])
    layers = np.array([[0.0], [1.0], [1.0]])
    bounds, names = (np.zeros(1), np.ones(1)), ("Neutral", "B", "C")
    detail = style.ContentModel.fit(pads, layers, 32.0, 0.01, *bounds, 1.0, names)
    both = style.ContentModel.fit(pads, layers, 32.0, 0.01, *bounds, 1.0, names, 0.5, 0.1)
    assert detail.trend_weights is None and both.trend_gamma == 0.5
    halfway = [0.6, 0.3, 0.3]
    assert detail.predict(halfway)[0] < 0.01 and both.predict(halfway)[0] > 0.9
    for model in (detail, both):
        np.testing.assert_allclose([model.predict(p)[0] for p in pads], layers[:, 0], atol=0.011)
    assert detail.without("C").predict(pads[2])[0] < 1e-6
    assert 0.3 < both.without("C").predict(pads[2])[0] < 0.5
    assert both.without("C").trend_gamma == 0.5          # refitted in both stages
    # Saved and loaded, the trend stage comes back (a model without one loads without one).
    size = style.StyleLayer.vector_size(0)
    wide = lambda m: style.ContentModel.fit(pads, np.repeat(layers, size, 1), 32.0, 0.01,
                                            np.zeros(size), np.ones(size), 1.0, names,
                                            m.trend_gamma, m.trend_alpha)
    style.save_style_model(tmp_path / "m", 0, {"walk": wide(both), "run": wide(detail)},
                           config={}, metrics={}, data={})
    loaded = style.load_style_model(tmp_path / "m")
    assert loaded.contents["walk"].trend_gamma == 0.5 and loaded.contents["run"].trend_weights is None
    np.testing.assert_allclose(loaded.contents["walk"].predict(halfway), wide(both).predict(halfway))


def test_model_clamps_beyond_the_labels_and_blends_contents_by_speed():
    pads = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]])
    size = style.StyleLayer.vector_size(0)
    layers = np.zeros((2, size))
    layers[1, -2] = math.log(1.5)                      # tempo 1.5 at (0.5, 0.5, 0.5)
    weights = np.linalg.solve(training.kernel(pads, pads, 1.0), layers) * 3.0   # overshoots
    names = ("Neutral", "Mid")
    walk = style.ContentModel(pads, weights, 1.0, np.minimum(layers.min(0), 0),
                              np.maximum(layers.max(0), 0), 1.3, layers, 0.0, names)
    run = style.ContentModel(pads, np.zeros_like(weights), 1.0, np.zeros(size), np.zeros(size), 2.9,
                             np.zeros_like(layers), 0.0, names)
    model = style.StyleModel(0, {"walk": walk, "run": run}, {})
    layer, note = model.layer((0.5, 0.5, 0.5), 1.3)
    assert layer.tempo == pytest.approx(1.5) and "clamped" in note
    assert model.content_weights(2.1) == pytest.approx({"walk": 0.5, "run": 0.5})
    assert model.content_weights(5.0) == {"walk": 0.0, "run": 1.0}
    layer, _ = model.layer((0.5, 0.5, 0.5), 2.1)
    assert layer.tempo == pytest.approx(math.sqrt(1.5))
    alone = model.without("Mid")                      # only Neutral left: no layer anywhere
    assert alone.contents["walk"].names == ("Neutral",)
    assert alone.layer((0.5, 0.5, 0.5), 1.3)[0].tempo == pytest.approx(1.0)


# ------------------------------------------------------------------ training
def test_training_on_the_fixtures_learns_the_angry_walk(model, model_dir):
    manifest = json.loads((model_dir / "manifest.json").read_text())
    assert manifest["kind"] == style.MODEL_KIND and manifest["data"]["licence"] == "CC BY-NC 4.0"
    assert list(model.contents) == ["walk"]              # the fixture run is one pre-cut cycle
    assert "dataset-1_run_normal_001" in manifest["extra"]["skipped_clips"]
    assert manifest["metrics"]["walk"]["chosen"].startswith("kernel")
    angry = manifest["extra"]["per_emotion"]["walk"]["Angry"]
    assert angry["tempo"] > 1.1 and angry["stride"] > 1.0    # the angry walk is faster (wide margin)
    layer, note = model.layer(ANGRY, 1.3)
    assert note is None and layer.tempo == pytest.approx(angry["tempo"], rel=0.02)
    neutral, _ = model.layer((0.05, -0.05, 0.0), 1.3)
    assert neutral.tempo == pytest.approx(1.0, abs=0.02)


def test_a_corrupted_model_file_is_an_input_error(model_dir, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(model_dir, copy)
    path = copy / style.MODEL_FILE
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="sha256|style"):
        style.load_style_model(copy)


# ------------------------------------------------------------------ synthesis
def test_style_edit_follows_its_own_clock_and_keeps_the_feet(walk, model, solver):
    synthesizer = synth.Synthesizer(solver=solver, style_model=model)
    result = synthesizer.synthesize(walk, ANGRY, "style")
    assert result.method == "style" and result.generated_features is None
    assert result.pace.tempo > 1.1
    assert result.motion.duration == pytest.approx(walk.duration / result.pace.tempo, rel=0.02)
    feet = foot_report(walk, result.motion)
    assert feet.new_penetration < 0.002
    assert json.loads(json.dumps(result.to_json()))["method"] == "style"
    untouched = synthesizer.synthesize(walk, ANGRY, "style", intensity=0.0)
    assert untouched.motion is walk


def test_identity_layer_leaves_the_pose(walk, solver):
    synthesizer = synth.Synthesizer(solver=solver)
    baseline = synthesizer.baseline(walk, "style")
    edited = apply_style(baseline, style.StyleLayer.identity(3), PaceFactors(), SynthesisConfig())
    from eemc import humanoid as hum

    difference = np.abs(edited.link_positions - walk.link_positions).max(axis=(0, 2))
    knees = [hum.LINK_INDEX["left_knee"], hum.LINK_INDEX["right_knee"]]
    ankles = [hum.LINK_INDEX["left_ankle"], hum.LINK_INDEX["right_ankle"]]
    others = [i for i in range(hum.NUM_LINKS) if i not in knees + ankles]
    assert np.all(difference[others] < 1e-9)
    assert np.all(difference[ankles] < 0.001)         # the feet re-locked on their own footprints
    assert np.all(difference[knees] < 0.01)           # the leg IK's own knee plane


def test_cli_synthesize_with_the_style_method(model_dir, walk, tmp_path, capsys):
    source = tmp_path / "walk.json"
    save_motion(walk, source)
    out = tmp_path / "angry.bvh"
    code = main(["synthesize", str(source), "--emotion", "angry", "--method", "style",
                 "--style-model", str(model_dir), "-o", str(out), "--json"])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["method"] == "style" and printed["tempo"] > 1.1 and out.exists()
    code = main(["synthesize", str(source), "--emotion", "angry", "--method", "style",
                 "--style-model", str(tmp_path / "missing"), "-o", str(tmp_path / "x.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and not (tmp_path / "x.json").exists()


# ------------------------------------------------------------------ per-frame mode
def test_phase_tracker_snaps_to_landings_and_learns_the_cadence():
    tracker = style.PhaseTracker(cycle_seconds=2.0)
    dt = 0.1
    planted = {0: (False, True), 5: (True, True), 8: (True, False), 10: (True, True),
               13: (False, True), 15: (True, True)}
    state, phases = (False, True), []
    for frame in range(18):
        state = planted.get(frame, state)
        phases.append(tracker.update(np.array(state), dt))
    assert phases[5] == pytest.approx(0.0)            # left landed
    assert phases[10] == pytest.approx(0.5)           # right landed half a second later
    assert tracker.cycle_seconds == pytest.approx(1.0)
    assert phases[12] == pytest.approx(0.7)           # 0.2 s on at the learnt 1 s cycle
    assert phases[15] == pytest.approx(0.0)


def test_frame_synthesizer_applies_the_style_layer_pose_by_pose(walk, model, solver):
    frames = FrameSynthesizer(walk, solver=solver, style_model=model)
    frames.set_target(ANGRY, "style", now=0.0)
    times = walk.frame_times
    edited = [frames.edit(walk.slice(i, i + 1), float(times[i])) for i in range(walk.num_frames)]
    assert frames.playback_rate(float(times[-1])) > 1.1          # the angry walk's tempo
    late = range(walk.num_frames // 2, walk.num_frames)           # after the cross-fade
    moved = np.mean([np.linalg.norm(edited[i].link_positions[0] - walk.link_positions[i], axis=-1).mean()
                     for i in late])
    assert moved > 0.01                                           # a visible change
    frames.set_intensity(0.0, now=float(times[-1]))
    later = float(times[-1]) + 10.0
    pose = walk.slice(3, 4)
    assert frames.edit(pose, later) is pose


def test_held_per_stance_holds_planted_feet_and_moves_during_the_swing():
    planted = np.zeros((10, 2), dtype=bool)
    planted[0:3, 0] = planted[7:10, 0] = True          # left: stance, swing (3-6), stance
    wanted = np.zeros((10, 2, 3))
    wanted[:, 0, 2] = np.arange(10) * 0.01             # a sideways offset that keeps growing
    from eemc.synthesis.feet import held_per_stance

    held = held_per_stance(wanted, planted)
    assert np.allclose(held[0:3, 0, 2], 0.01)          # the first stance's middle frame
    assert np.allclose(held[7:10, 0, 2], 0.08)         # the second's
    swing = held[2:8, 0, 2]
    assert np.all(np.diff(swing) >= 0)                 # monotonic, smooth hand-over
    assert np.allclose(held[:, 1], wanted[:, 1])       # a foot never planted follows


def test_a_baseline_that_shows_the_target_is_left_alone(walk, model, solver):
    layer, _ = model.layer(ANGRY, 1.3, baseline_pad=ANGRY)
    assert np.allclose(layer.to_vector(), 0.0)
    synthesizer = synth.Synthesizer(solver=solver, style_model=model)
    result = synthesizer.synthesize(walk, ANGRY, "style", baseline_pad=ANGRY)
    assert result.pace.tempo == pytest.approx(1.0) and result.baseline_pad == ANGRY
    assert result.motion.duration == pytest.approx(walk.duration)


# ------------------------------------------------------------------ calibration
def test_gains_scale_their_own_parts_of_a_layer():
    layer = style.StyleLayer.identity(1)
    rotations = np.zeros_like(layer.rotations)
    rotations[:, style.ROTATION_CHANNELS.index("right_shoulder")] = 0.1   # arms
    rotations[:, style.ROTATION_CHANNELS.index("chest")] = 0.2            # trunk
    hinges = np.zeros_like(layer.hinges)
    hinges[:, 0] = 0.3                                                    # right knee: legs
    vector = style.StyleLayer(rotations, hinges, 0.01, math.exp(0.2), math.exp(-0.1)).to_vector()
    scaled = style.StyleLayer.from_vector(
        calibration.scale_layer(vector, (2.0, 3.0, 0.5, 2.0, 0.5), 1), 1)
    assert np.allclose(scaled.rotations[:, style.ROTATION_CHANNELS.index("right_shoulder")], 0.3)
    assert np.allclose(scaled.rotations[:, style.ROTATION_CHANNELS.index("chest")], 0.4)
    assert np.allclose(scaled.hinges[:, 0], 0.15) and scaled.height == pytest.approx(0.02)
    assert math.log(scaled.tempo) == pytest.approx(0.4)
    assert math.log(scaled.stride) == pytest.approx(-0.05)


def test_split_gains_scale_a_limbs_posture_and_swing_apart():
    rotations = np.zeros((3, len(style.ROTATION_CHANNELS), 3))
    rotations[:, style.ROTATION_CHANNELS.index("left_shoulder")] = 0.1   # posture, cos, sin
    hinges = np.full((3, 4), 0.2)
    vector = style.StyleLayer(rotations, hinges, 0.01, math.exp(0.2), math.exp(-0.1)).to_vector()
    gains = (1.0, 2.0, 1.0, 1.0, 0.5, 3.0, 2.0, 1.0)     # arms posture 2, arms swing 0.5, legs swing 3
    scaled = style.StyleLayer.from_vector(calibration.scale_layer(vector, gains, 1), 1)
    shoulder = scaled.rotations[:, style.ROTATION_CHANNELS.index("left_shoulder")]
    assert np.allclose(shoulder[0], 0.2) and np.allclose(shoulder[1:], 0.05)
    knee = hum.HINGE_JOINTS.index("left_knee")
    assert np.allclose(scaled.hinges[0, knee], 0.2) and np.allclose(scaled.hinges[1:, knee], 0.6)
    assert math.log(scaled.tempo) == pytest.approx(0.4) and scaled.height == pytest.approx(0.01)


def test_calibration_clips_spread_over_each_datasets_neutrals():
    from eemc.dataset import Clip

    clips = [Clip(Path(f"{d}_{i}.bvh"), f"dataset-{d}_walk_normal_{i:03d}", d, "walk", "normal",
                  "Neutral") for d in (1, 2) for i in range(1, 11 if d == 2 else 2)]
    clips.append(Clip(Path("x.bvh"), "dataset-2_walk_angry_001", 2, "walk", "angry", "Angry"))
    chosen = calibration.calibration_clips(
        clips, "walk", calibration.CalibrationConfig(exclude=("dataset-2_walk_normal_010",)))
    assert [c.clip_id for c in chosen] == ["dataset-1_walk_normal_001", "dataset-2_walk_normal_001",
                                           "dataset-2_walk_normal_005", "dataset-2_walk_normal_009"]
    assert calibration.calibration_clips(clips, "run", calibration.CalibrationConfig()) == []


def test_fit_gains_finds_the_bottom_of_a_known_bowl():
    bottom = np.array([0.3, 0.0, -0.2, 0.1, 0.5])

    class Bowl:
        best = (np.inf, np.zeros(5))

        def __call__(self, x):
            value = float(np.sum((np.asarray(x) - bottom) ** 2))
            if value < self.best[0]:
                self.best = (value, np.array(x, dtype=float))
            return value

    gains, before, after = calibration.fit_gains(
        Bowl(), calibration.CalibrationConfig(split_swing=False))
    assert before == pytest.approx(np.sum(bottom ** 2))
    assert np.allclose(np.log(gains), bottom, atol=0.03) and after < 1e-3


def test_training_calibrates_the_layers_against_the_classifier(tmp_path):
    config = training.StyleTrainingConfig(calibration=calibration.CalibrationConfig(
        clips_per_dataset=1, starts=4, evaluations=6))
    manifest = training.train_style_model(FIXTURES, tmp_path / "model", config, jobs=1,
                                          log=lambda message: None, command="test")
    record = manifest["extra"]["calibration"]
    assert record["clips"] == {"walk": ["dataset-1_walk_normal_001"]}
    assert set(record["emotions"]["walk"]) == {"Angry"}
    for entry in record["emotions"]["walk"].values():
        assert entry["cost_after"] <= entry["cost_before"]
        assert all(0.5 <= g <= 3.0 for g in entry["gains"].values())
    model = style.load_style_model(tmp_path / "model")
    gains = record["emotions"]["walk"]["Angry"]["gains"]
    angry_tempo = manifest["extra"]["per_emotion"]["walk"]["Angry"]["tempo"]
    assert model.layer(ANGRY, 1.3)[0].tempo == pytest.approx(angry_tempo, rel=0.02)
    assert manifest["config"]["calibration"]["starts"] == 4 and gains.keys() == set(
        calibration.SPLIT_GAIN_NAMES)

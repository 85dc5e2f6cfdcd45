"""Emotion on a physics character (eemc.sim.policy_emotion, ``play RUN.json --emotion NAME``):
argument errors, the edited PD targets reaching the simulation, and the intensity reduction
on fake characters whose failures are known in advance."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.cli import main as cli_main
from eemc.emotions import PRESETS
from eemc.lma import extract_lma_features
from eemc.motion import Motion, load_motion
from eemc.sim import physics_character as pc
from eemc.sim import policy_character as pchar
from eemc.sim import policy_emotion as pe
from eemc.sim import policy_run, scene

REPO = Path(__file__).resolve().parents[2]
DEEPMIMIC_RUN = REPO / "data" / "policies" / "deepmimic_walk.json"
SPACETIME_RUN = REPO / "data" / "policies" / "walk.json"
WALK_MOTION = REPO / "data" / "motions" / "bandai_walk_neutral.json"
LEG_SPHERICAL = [hum.SPHERICAL_INDEX[name] for name in
                 ("right_hip", "right_ankle", "left_hip", "left_ankle")]
LEG_HINGES = [hum.HINGE_INDEX[name] for name in ("right_knee", "left_knee")]


# ------------------------------------------------------------------ arguments
@pytest.mark.parametrize("arguments, message", [
    ([str(DEEPMIMIC_RUN), "--emotion", "grumpy"], "unknown emotion 'grumpy'"),
    ([str(DEEPMIMIC_RUN), "--emotion", "sad", "--intensity", "1.5"], "--intensity must be in [0, 1]"),
    ([str(DEEPMIMIC_RUN), "--emotion", "sad", "--intensity", "-0.1"], "--intensity must be in [0, 1]"),
    ([str(DEEPMIMIC_RUN), "--emotion", "sad", "--intensity", "nan"], "--intensity must be in [0, 1]"),
    ([str(DEEPMIMIC_RUN), "--emotion", "sad", "--intensity", "lots"], "must be a number"),
    ([str(DEEPMIMIC_RUN), "--emotion", "sad", "--method", "vae"], "--method must be ae, direct or style"),
    ([str(DEEPMIMIC_RUN), "--intensity", "0.5"], "need --emotion"),
    ([str(WALK_MOTION), "--emotion", "sad"], "--emotion applies to policy run files"),
])
def test_bad_emotion_arguments_exit_2_with_one_line(arguments, message, capsys):
    assert cli_main(["play", *arguments, "--headless", "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and message in captured.err


def test_emotion_names_are_the_ten_presets_in_any_case():
    assert pe.preset_emotion("aFrAiD") == ("Afraid", PRESETS["Afraid"])
    assert pe.preset_emotion(" tired ") == ("Tired", PRESETS["Tired"])
    assert set(pe.USER_TEST_EMOTIONS) <= set(PRESETS)


# ------------------------------------------------------------------ the reduction
def test_intensity_levels_by_hand():
    assert pe.intensity_levels(1.0) == (1.0, 0.75, 0.5, 0.25, 0.0)
    assert pe.intensity_levels(0.6) == pytest.approx((0.6, 0.45, 0.3, 0.15, 0.0))
    assert pe.intensity_levels(0.0) == (0.0,)
    assert pe.intensity_levels(1.0, (1.0, 0.5)) == (1.0, 0.5)
    for bad in ((), (1.0, 1.0), (0.5, 0.75), (1.5, 0.0)):
        with pytest.raises(ValueError):
            pe.EmotionPlayConfig(intensity_fractions=bad)
    with pytest.raises(ValueError):
        pe.EmotionPlayConfig(danger_height_fraction=1.0)


ROOT_HEIGHT = 0.9
"""Root height of the fake character and its reference, metres."""


class FakeCharacter:
    """Walks along +X at 0.9 m/s with the identity pose at a root height of 0.9 m; the
    policy's PD targets are the identity pose.  When the elbow targets it receives exceed
    0.5 rad it fails from its third control step on: by falling (``failure="fall"``), or by
    sinking to a root height of 0.3 m without falling (``failure="sink"``).  With
    ``falls_unedited`` it also falls without any edit, on its third step."""

    def __init__(self, failure: str = "fall", falls_unedited: bool = False):
        self.failure = failure
        self.falls_unedited = falls_unedited
        times = np.array([0.0, 1.0])
        self.reference = Motion(
            frame_durations=np.array([1.0, 0.0]),
            root_positions=np.stack([0.9 * times, np.full(2, ROOT_HEIGHT), np.zeros(2)], axis=1),
            root_rotations=np.tile(rot.IDENTITY_Q, (2, 1)),
            joint_quaternions=np.tile(rot.IDENTITY_Q, (2, hum.NUM_SPHERICAL, 1)),
            hinge_angles=np.zeros((2, hum.NUM_HINGE)), loop=True)
        self.client = None
        self.reset(0.0)

    @property
    def elapsed(self) -> float:
        return self.num_steps * pc.CONTROL_TIME_STEP

    @property
    def time(self) -> float:
        return self.start_time + self.elapsed

    def reset(self, start_time: float) -> None:
        self.start_time = start_time
        self.num_steps = 0
        self.fell = False
        self.height = ROOT_HEIGHT

    def control_step(self, edit_targets=None) -> bool:
        if self.fell:
            return False
        joints = np.tile(rot.IDENTITY_Q, (hum.NUM_SPHERICAL, 1))
        hinges = np.zeros(hum.NUM_HINGE)
        if edit_targets is not None:
            joints, hinges = edit_targets(joints, hinges)
        self.num_steps += 1
        failing = (self.falls_unedited or hinges[pe.UPPER_BODY_HINGES].max() > 0.5 + 1e-12)
        if failing and self.num_steps >= 3:
            if self.failure == "fall" or self.falls_unedited:
                self.fell = True
                return False
            self.height = 0.3
        return True

    def pose_state(self) -> pc.PoseState:
        zeros3 = np.zeros(3)
        return pc.PoseState(np.array([0.9 * self.elapsed, self.height, 0.0]), rot.IDENTITY_Q,
                            np.tile(rot.IDENTITY_Q, (hum.NUM_SPHERICAL, 1)),
                            np.zeros(hum.NUM_HINGE), zeros3, zeros3,
                            np.zeros((hum.NUM_SPHERICAL, 3)), np.zeros(hum.NUM_HINGE))


class FakeSynthesizer:
    """Sets every hinge of the edited pose to the current intensity (radians)."""

    def __init__(self, baseline: Motion):
        self.baseline = baseline
        self.targets: list[tuple] = []
        self.closed = False

    def reset(self) -> None:
        pass

    def set_target(self, pad, method, intensity, now=None):
        self.targets.append((pad, method, intensity, now))

    def edit(self, pose: Motion, now: float) -> Motion:
        return pose.replace(hinge_angles=np.full((1, hum.NUM_HINGE), self.targets[-1][2]))

    def close(self) -> None:
        self.closed = True


def _play_fake(character, intensity=1.0, seconds=1.0):
    made = []

    def make(baseline):
        made.append(FakeSynthesizer(baseline))
        return made[0]

    episode = pe.play_emotion(character, PRESETS["Angry"], make_synthesizer=make,
                              seconds=seconds, seed=0, method="direct", intensity=intensity)
    return episode, made[0]


class PacedSynthesizer(FakeSynthesizer):
    """A fake synthesizer whose edit plays at 0.7 times the baseline's tempo."""

    def playback_rate(self, now: float) -> float:
        return 0.7


@pytest.mark.parametrize("follow", [True, False])
def test_the_editor_runs_the_policy_clock_at_the_edit_tempo(follow):
    character = FakeCharacter()
    character.clock_rate = 1.0
    synthesizer = PacedSynthesizer(character.reference)
    synthesizer.set_target(PRESETS["Sad"], "style", 1.0, now=0.0)
    editor = pe.FrameEditor(synthesizer, character, follow_tempo=follow)
    editor.edit_targets(np.tile(rot.IDENTITY_Q, (hum.NUM_SPHERICAL, 1)), np.zeros(hum.NUM_HINGE))
    assert character.clock_rate == (0.7 if follow else 1.0)


@pytest.mark.parametrize("failure", ["fall", "sink"])
def test_a_character_failing_above_half_intensity_ends_at_half(failure):
    episode, synthesizer = _play_fake(FakeCharacter(failure))
    assert [a.intensity for a in episode.attempts] == [1.0, 0.75, 0.5]
    assert episode.intensity == 0.5 and episode.requested_intensity == 1.0
    assert episode.intensity_reduced
    for attempt in episode.attempts[:2]:
        assert attempt.survived_seconds == pytest.approx(3 / 30)   # failed on the third step
        if failure == "fall":
            assert attempt.fell and attempt.danger is None
        else:
            assert not attempt.fell and attempt.danger == "root below 0.68 m"  # 0.75 * 0.9 m
    final = episode.attempts[-1]
    assert not final.failed and final.survived_seconds == pytest.approx(1.0)
    assert not episode.result.summary.fell and episode.result.motion.num_frames == 31
    assert episode.baseline_source == "simulated first cycle"
    assert synthesizer.baseline.num_frames == 31                    # one 1 s cycle at 30 Hz
    assert [t[2] for t in synthesizer.targets] == [1.0, 0.75, 0.5]
    assert all(t[:2] == (PRESETS["Angry"], "direct") and t[3] == 0.0 for t in synthesizer.targets)
    assert synthesizer.closed


def test_a_safe_request_is_kept():
    episode, _ = _play_fake(FakeCharacter(), intensity=0.4)
    assert [a.intensity for a in episode.attempts] == [0.4]
    assert episode.intensity == 0.4 and not episode.intensity_reduced


def test_a_policy_that_falls_anyway_tries_every_level_and_uses_the_reference_baseline():
    character = FakeCharacter(falls_unedited=True)
    episode, synthesizer = _play_fake(character)
    assert [a.intensity for a in episode.attempts] == [1.0, 0.75, 0.5, 0.25, 0.0]
    assert all(a.fell for a in episode.attempts) and episode.result.summary.fell
    assert episode.intensity == 0.0 and episode.intensity_reduced
    assert episode.baseline_source == "reference motion"
    assert synthesizer.baseline is character.reference


# ------------------------------------------------------------------ real policies
def _stub_generator(baseline: Motion):
    """PAD -> the baseline's mean LMA features (the shipped generators' settings, which a
    plain function is read with) scaled by 1 + 0.5 * arousal."""
    from eemc.synthesis.lma_target import generator_lma_config

    mean = extract_lma_features(baseline, generator_lma_config(lambda p, m: None, "ae")).mean(axis=0)
    return lambda pad, method: mean * (1.0 + 0.5 * float(pad[1]))


def _physics_of(character) -> pc.PhysicsCharacter:
    return character.env.character if hasattr(character, "env") else character.character


@pytest.mark.parametrize("run_file", [DEEPMIMIC_RUN, SPACETIME_RUN], ids=["deepmimic", "spacetime"])
def test_an_emotion_changes_the_pd_targets_the_simulation_gets(run_file):
    from eemc.synthesis.config import SynthesisConfig
    from eemc.synthesis.frame_synthesizer import FrameSynthesizer
    from eemc.synthesis.response import ResponseConfig

    run = policy_run.load_run_file(run_file)
    policy, reference = policy_run.load_policy(run)
    pb = scene.import_pybullet()
    with scene.native_stdout_silenced():
        client = scene.connect()
    character = None
    try:
        ground = scene.load_ground(client)
        character = policy_run.make_character(run, policy, reference, client, ground, show=False)
        start = pchar.start_time_for_seed(0, reference.duration)
        baseline, source = pe.record_baseline(character, start)
        assert source == "simulated first cycle"

        physics = _physics_of(character)
        applied, proposed = [], []
        set_pd_targets = physics.set_pd_targets

        def spy(joints, hinges):
            applied.append((np.array(joints), np.array(hinges)))
            set_pd_targets(joints, hinges)

        physics.set_pd_targets = spy
        # The thesis's fit, whose edit of a 1.4 times larger target is known to be large
        # (every coefficient at its bound): the plumbing to the PD targets is under test.
        thesis_fit = SynthesisConfig(response=ResponseConfig(fit="eq_4_1"))
        with FrameSynthesizer(baseline, thesis_fit,
                              generator=_stub_generator(baseline)) as synthesizer:
            synthesizer.set_target(PRESETS["Angry"], "ae", 1.0, now=0.0)
            editor = pe.FrameEditor(synthesizer, character)

            def edit(joints, hinges):
                proposed.append((np.array(joints), np.array(hinges)))
                return editor.edit_targets(joints, hinges)

            character.reset(start)
            edited_poses = []
            for _ in range(30):
                assert character.control_step(edit)
                edited_poses.append(character.pose_state())
        physics.set_pd_targets = set_pd_targets
        assert len(applied) == len(proposed) == 30
        upper = []
        for (joints, hinges), (policy_joints, policy_hinges) in zip(applied, proposed):
            # the legs keep the policy's targets, the upper body gets the edit's
            np.testing.assert_array_equal(joints[LEG_SPHERICAL], policy_joints[LEG_SPHERICAL])
            np.testing.assert_array_equal(hinges[LEG_HINGES], policy_hinges[LEG_HINGES])
            upper.append(max(rot.angle_between(joints[pe.UPPER_BODY_SPHERICAL],
                                               policy_joints[pe.UPPER_BODY_SPHERICAL]).max(),
                             np.abs(hinges - policy_hinges).max()))
        assert upper[0] < 1e-3            # the edit fades in from nothing (0.5 s)
        assert max(upper[15:]) > 0.2      # then the targets the physics gets are edited

        # ... and the simulated body moves differently from the unedited policy's
        character.reset(start)
        plain_poses = []
        for _ in range(30):
            assert character.control_step()
            plain_poses.append(character.pose_state())
        shoulders = [hum.SPHERICAL_INDEX["left_shoulder"], hum.SPHERICAL_INDEX["right_shoulder"]]
        difference = max(rot.angle_between(a.joint_quaternions[shoulders],
                                           b.joint_quaternions[shoulders]).max()
                         for a, b in zip(edited_poses, plain_poses))
        assert difference > 0.1

        # a DeepMimic policy's reference clock (its phase) runs at the rate it is given
        # (a Spacetime character's environment keeps its own)
        if hasattr(character, "clock_rate"):
            character.reset(start)
            character.clock_rate = 2.0
            for _ in range(3):
                assert character.control_step()
            assert character.time - start == pytest.approx(2.0 * character.elapsed)
    finally:
        if character is not None:
            character.close()
        pb.disconnect(client)


def test_play_with_an_emotion_reports_intensity_and_the_classifiers_reading(tmp_path, capsys):
    record = tmp_path / "sad.json"
    assert cli_main(["play", str(DEEPMIMIC_RUN), "--headless", "--seconds", "1.5",
                     "--emotion", "SAD", "--intensity", "0.5", "--method", "direct",
                     "--record", str(record), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["emotion"] == "Sad" and report["target_pad"] == list(PRESETS["Sad"])
    assert report["method"] == "direct" and report["requested_intensity"] == 0.5
    assert report["attempts"][-1]["intensity"] == report["intensity"] <= 0.5
    assert report["intensity_reduced"] == (report["intensity"] < 0.5)
    assert report["baseline"] == "simulated first cycle"
    assert {"survived_seconds", "fell", "mean_joint_error_rad"} <= set(report)
    assert len(report["predicted_pad"]) == 3
    assert all(-1.0 <= value <= 1.0 for value in report["predicted_pad"])
    assert report["predicted_emotion"] in PRESETS
    recorded = load_motion(record)
    assert recorded.num_frames == report["control_steps"] + 1

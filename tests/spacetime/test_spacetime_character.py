"""The Spacetime Bounds policy as a stepping character (spacetime.character) and the env's
PD-target hook: the same episode as spacetime.runner, edits reaching the physics."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc.sim import policy_character as pchar
from eemc.sim import policy_run, scene
from spacetime import runner

REPO = Path(__file__).resolve().parents[2]
RUN_FILE = REPO / "data" / "policies" / "walk.json"


@pytest.fixture(scope="module")
def run():
    return policy_run.load_run_file(RUN_FILE)


@pytest.fixture(scope="module")
def policy(run):
    return policy_run.load_policy(run)[0]


def test_the_character_plays_the_runners_episode(run, policy):
    snapshot, env_args, with_ffc = runner.run_environment(run)
    expected_summary, expected = runner.run_episode(snapshot, env_args, with_ffc, seconds=1.0,
                                                    seed=1)
    character = policy.character()
    try:
        result = pchar.run_episode(character, seconds=1.0, seed=1)
    finally:
        character.close()
    np.testing.assert_array_equal(result.motion.root_positions, expected.root_positions)
    np.testing.assert_array_equal(result.motion.joint_quaternions, expected.joint_quaternions)
    assert result.summary.fell == expected_summary.fell is False
    assert result.summary.survived_seconds == pytest.approx(expected_summary.survived_seconds)
    assert result.summary.mean_joint_error_rad == pytest.approx(
        expected_summary.mean_joint_error_rad, abs=1e-12)
    assert character.reference.duration == pytest.approx(1.266616, abs=1e-6)


def test_edited_targets_reach_the_physics_and_the_display_follows(policy):
    pb = scene.import_pybullet()
    with scene.native_stdout_silenced():
        display = scene.connect()
    character = policy.character(display_client=display)
    try:
        physics = character.env.character
        applied = []
        set_pd_targets = physics.set_pd_targets
        physics.set_pd_targets = lambda q, h: (applied.append((np.array(q), np.array(h))),
                                               set_pd_targets(q, h))
        elbow = hum.HINGE_INDEX["left_elbow"]
        proposed = []

        def bend_the_elbow(joints, hinges):
            proposed.append(np.array(hinges))
            hinges = np.array(hinges)
            hinges[elbow] += 0.3
            return joints, hinges

        character.reset(0.5)
        assert character.control_step(bend_the_elbow)
        assert applied[0][1][elbow] == pytest.approx(proposed[0][elbow] + 0.3)
        others = [i for i in range(hum.NUM_HINGE) if i != elbow]
        np.testing.assert_array_equal(applied[0][1][others], proposed[0][others])
        assert character.elapsed == pytest.approx(1 / 30)
        assert character.time == pytest.approx(0.5 + 1 / 30)
        shown, _ = pb.getBasePositionAndOrientation(character.display_body, physicsClientId=display)
        np.testing.assert_allclose(shown, character.pose_state().root_position, atol=1e-9)
        assert character.client == display
    finally:
        character.close()
        pb.disconnect(display)


def test_a_policy_switch_keeps_the_state_and_the_phase_or_starts_from_the_reference_there(run, policy):
    """switch_policy carries the simulated pose and velocities into the new policy's
    environment at the same phase of its reference (a slower cycle: another reference time);
    with carry_state False the new reference's state at that phase, moved to where the
    character stands and heads.  The character walks on after either."""
    from eemc import rotations as rot

    tired = policy_run.load_policy(policy_run.load_run_file(run.emotion_policy("Tired")))[0]
    character = policy.character()
    try:
        character.reset(0.3)
        assert all(character.control_step() for _ in range(20))
        before, phase = character.pose_state(), character.env.clip.phase(character.time)
        steps = character.num_steps
        character.switch_policy(tired, 0.3)
        after = character.pose_state()
        assert character.policy is tired and character.reference is character.env.clip.motion
        assert character.env.clip.phase(character.time) == pytest.approx(phase, abs=1e-9)
        assert character.time != pytest.approx(phase * policy.reference.duration)   # its own clock
        np.testing.assert_allclose(after.root_position, before.root_position, atol=1e-6)
        np.testing.assert_allclose(after.joint_quaternions, before.joint_quaternions, atol=1e-6)
        np.testing.assert_allclose(after.root_linear_velocity, before.root_linear_velocity, atol=1e-6)
        assert character.num_steps == steps                                # the same episode
        assert all(character.control_step() for _ in range(15))          # through the fade

        here = character.pose_state()
        character.switch_policy(policy, carry_state=False)
        started = character.pose_state()
        np.testing.assert_allclose(started.root_position[[0, 2]], here.root_position[[0, 2]],
                                   atol=1e-6)
        assert float(rot.heading_angle(started.root_rotation)) == pytest.approx(
            float(rot.heading_angle(here.root_rotation)), abs=1e-6)
        reference = character.env.clip.pose(character.time)
        np.testing.assert_allclose(started.joint_quaternions, reference.joint_quaternions[0],
                                   atol=1e-6)
        assert all(character.control_step() for _ in range(15))
    finally:
        character.close()

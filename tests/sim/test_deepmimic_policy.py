"""DeepMimic policies from pybullet_data run in our own scene (eemc.sim.deepmimic_policy,
physics_character, policy_character, policy_run), compared with pybullet's own port."""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.cli import main as cli_main
from eemc.errors import InputError
from eemc.motion import load_motion
from eemc.sim import deepmimic_policy as dmp
from eemc.sim import physics_character as pc
from eemc.sim import policy_character as pchar
from eemc.sim import policy_run
from eemc.sim import scene

REPOSITORY = Path(__file__).resolve().parents[2]
WALK_RUN_FILE = REPOSITORY / "data" / "policies" / "deepmimic_walk.json"


def walk_checkpoint() -> Path:
    return policy_run.pybullet_data_path() / "data" / "policies" / "humanoid3d" / "humanoid3d_walk.ckpt"


@pytest.fixture(scope="session")
def walk_actor_dir(tmp_path_factory) -> Path:
    """The walk checkpoint converted once (TensorFlow) to actor.npz + manifest.json."""
    folder = tmp_path_factory.mktemp("policies") / "deepmimic_walk"
    dmp.convert_checkpoint(walk_checkpoint(), folder, command="tests")
    return folder


@pytest.fixture(scope="session")
def walk_actor(walk_actor_dir) -> dmp.DeepMimicActor:
    return dmp.load_actor(walk_actor_dir)


@pytest.fixture(scope="session")
def walk_policy(walk_actor, deepmimic_walk) -> dmp.DeepMimicPolicy:
    return dmp.DeepMimicPolicy(walk_actor, deepmimic_walk.duration)


@pytest.fixture()
def world():
    pb = scene.import_pybullet()
    client = scene.connect()
    ground = scene.load_ground(client)
    pc.configure_world(client, ground)
    yield client, ground
    pb.disconnect(client)


@pytest.fixture(scope="module")
def port():
    from deepmimic_port import PortEpisode

    episode = PortEpisode()
    yield episode
    episode.close()


# ------------------------------------------------------------- weights I/O
def test_converted_actor_has_deepmimic_shapes_and_the_ports_normalisers(walk_actor):
    assert walk_actor.layer_sizes == [197, 1024, 512, 36]
    # The phase normaliser is the port's build_state_offset/scale (-0.5, x2), and the
    # action normaliser is -build_action_offset, 1/build_action_scale: chest angle
    # offset 0 scale 1/4.8, right-knee angle offset -1.57 (index 12) ...
    assert walk_actor.state_mean[0] == pytest.approx(0.5)
    assert walk_actor.state_std[0] == pytest.approx(0.5)
    assert walk_actor.action_std[0] == pytest.approx(4.8)
    assert walk_actor.action_mean[3] == pytest.approx(0.2)   # chest axis z offset
    assert walk_actor.action_mean[12] == pytest.approx(-1.57)  # right knee (hinge)
    assert walk_actor.action_mean[21] == pytest.approx(1.57)   # right elbow (hinge)


def test_npz_round_trip_and_manifest(walk_actor_dir, walk_actor):
    manifest = json.loads((walk_actor_dir / "manifest.json").read_text())
    assert manifest["kind"] == "deepmimic_actor"
    assert set(manifest["source"]["files_sha256"]) == {"humanoid3d_walk.ckpt.index",
                                                       "humanoid3d_walk.ckpt.data-00000-of-00001"}
    again = dmp.load_actor(walk_actor_dir)
    state = np.random.default_rng(0).normal(size=(3, dmp.STATE_SIZE))
    np.testing.assert_array_equal(again.act(state), walk_actor.act(state))


def test_a_folder_written_before_eemc_artifacts_loads(walk_actor, tmp_path):
    """The converter used to write actor.npz and manifest.json one by one; such a folder
    (a user's npz cache) loads as it is."""
    import hashlib

    folder = tmp_path / "old"
    folder.mkdir()
    np.savez(folder / "actor.npz", **walk_actor.arrays())
    digest = hashlib.sha256((folder / "actor.npz").read_bytes()).hexdigest()
    (folder / "manifest.json").write_text(json.dumps({
        "format_version": 1, "kind": "deepmimic_actor",
        "architecture": {"layer_sizes": walk_actor.layer_sizes},
        "arrays": {name: list(a.shape) for name, a in walk_actor.arrays().items()},
        "payload": {"file": "actor.npz", "sha256": digest},
        "source": {"checkpoint": "humanoid3d_walk.ckpt"}, "command": "tests"}, indent=2) + "\n")
    state = np.random.default_rng(2).normal(size=(2, dmp.STATE_SIZE))
    np.testing.assert_array_equal(dmp.load_actor(folder).act(state), walk_actor.act(state))


def test_tampered_or_incomplete_policy_folders_are_refused(walk_actor_dir, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(walk_actor_dir, copy)
    payload = copy / "actor.npz"
    payload.write_bytes(payload.read_bytes()[:-10] + b"0123456789")
    with pytest.raises(InputError, match="sha256"):
        dmp.load_actor(copy)
    (copy / "manifest.json").unlink()
    with pytest.raises(InputError, match="manifest"):
        dmp.load_actor(copy)
    with pytest.raises(InputError, match="not found"):
        dmp.read_checkpoint(tmp_path / "missing.ckpt")


def test_actor_is_two_relu_layers_and_a_linear_output(walk_actor):
    state = np.random.default_rng(1).normal(size=dmp.STATE_SIZE)
    x = (state - walk_actor.state_mean) / walk_actor.state_std
    for kernel, bias in zip(walk_actor.kernels[:2], walk_actor.biases[:2]):
        x = np.array([max(v, 0.0) for v in x @ kernel + bias])
    expected = (x @ walk_actor.kernels[2] + walk_actor.biases[2]) * walk_actor.action_std \
        + walk_actor.action_mean
    np.testing.assert_allclose(walk_actor.act(state), expected, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------ action, state
def test_decode_action_by_hand():
    action = np.zeros(dmp.ACTION_SIZE)
    action[0:4] = [math.pi / 2, 0.0, 0.0, 2.0]   # chest: 90 deg about +Z (axis not unit)
    action[4:8] = [0.3, 0.0, 0.0, 0.0]           # neck: zero axis means +X
    action[12] = -1.2                            # right knee
    action[35] = 0.7                             # left elbow
    quats, hinges = dmp.decode_action(action)
    s = math.sqrt(0.5)
    np.testing.assert_allclose(quats[hum.SPHERICAL_INDEX["chest"]], [0, 0, s, s], atol=1e-12)
    np.testing.assert_allclose(quats[hum.SPHERICAL_INDEX["neck"]],
                               [math.sin(0.15), 0, 0, math.cos(0.15)], atol=1e-12)
    assert hinges[hum.HINGE_INDEX["right_knee"]] == -1.2
    assert hinges[hum.HINGE_INDEX["left_elbow"]] == 0.7
    np.testing.assert_allclose(quats[hum.SPHERICAL_INDEX["left_hip"]], rot.IDENTITY_Q)


def test_state_is_invariant_to_heading_and_ground_position(world, deepmimic_walk):
    client, ground = world
    character = pc.PhysicsCharacter(client)
    state = pc.reference_state(deepmimic_walk, 0.4)
    character.reset(state)
    original = dmp.build_state(0.25, character.link_states())
    turn = rot.from_axis_angle(rot.UP, 1.0)
    moved = pc.PoseState(
        rot.rotate(turn, state.root_position) + np.array([3.0, 0.0, -2.0]),
        rot.multiply(turn, state.root_rotation), state.joint_quaternions, state.hinge_angles,
        rot.rotate(turn, state.root_linear_velocity), rot.rotate(turn, state.root_angular_velocity),
        state.joint_angular_velocities, state.hinge_velocities)
    character.reset(moved)
    np.testing.assert_allclose(dmp.build_state(0.25, character.link_states()), original, atol=2e-6)
    assert original[0] == 0.25 and original[1] == pytest.approx(state.root_position[1])


# ----------------------------------------------------- against pybullet's port
# PyBullet's quaternion helpers (getQuaternionSlerp, multiplyTransforms, ...)
# return float32 values, while we compute in float64: the same state agrees to
# float32 resolution (~1e-6 for values of order 1..10), reference velocities,
# which divide a rotation difference by a 1/30 s key-frame interval, to ~1e-4.
@pytest.mark.parametrize("start_time", [0.0, 0.648, 1.2])
def test_rsi_and_state_match_the_port(port, world, deepmimic_walk, start_time):
    client, _ = world
    port.reset(start_time)
    ours = pc.reference_state(deepmimic_walk, start_time)
    theirs = port.pose_state()
    for field in ("root_position", "joint_quaternions", "hinge_angles", "root_linear_velocity",
                  "root_angular_velocity", "joint_angular_velocities", "hinge_velocities"):
        np.testing.assert_allclose(getattr(ours, field), getattr(theirs, field), atol=1e-4,
                                   err_msg=field)
    assert rot.angle_between(ours.root_rotation, theirs.root_rotation) < 1e-5
    character = pc.PhysicsCharacter(client)
    character.reset(theirs)
    state = dmp.build_state(dmp.phase(start_time, deepmimic_walk.duration), character.link_states())
    np.testing.assert_allclose(state, port.state(), atol=1e-5)


# From the same start state, with the same numpy actor, our scene and the port
# (driven with exactly 8 substeps per decision) give root positions within
# 1.1e-6 m and orientations within 3e-6 rad over the first second (measured at
# 8 start times).  Tolerances 2e-5 m / 1e-4 rad leave a 15x margin for other
# platforms' rounding, yet the smallest change of convention we tried is caught:
# gravity -9.81 instead of -9.8 already moves the root 4.4e-4 m in that second,
# friction 1.0 instead of 0.9 1.4e-3 m, 50 solver iterations 1.3e-2 m, 9 substeps 0.12 m.
@pytest.mark.parametrize("start_time", [0.3, 0.648, 1.0])
def test_root_trajectory_matches_the_port_for_one_second(port, world, walk_actor, walk_policy,
                                                         start_time):
    client, ground = world
    character = pc.PhysicsCharacter(client, self_collision=True)  # the port's setting
    port.reset(start_time)
    character.reset(port.pose_state())
    position_error = angle_error = 0.0
    for step in range(pc.CONTROL_HZ):
        port.control_step(walk_actor.act)
        character.set_pd_targets(*walk_policy.act(start_time + step / pc.CONTROL_HZ,
                                                  character.link_states()))
        character.step(pc.SUBSTEPS_PER_CONTROL)
        port_position, port_rotation = port.root()
        links = character.link_states()
        position_error = max(position_error, np.abs(port_position - links.base_position).max())
        angle_error = max(angle_error, rot.angle_between(port_rotation, links.base_rotation))
    assert position_error < 2e-5
    assert angle_error < 1e-4
    assert not port.fell() and not character.has_fallen(ground)


def test_walks_twenty_seconds_without_falling(world, walk_policy, deepmimic_walk):
    # Seed 1 starts at 0.648 s, a phase from which the walk falls within 2 s once
    # self-collision is on (as in pybullet 3.2.7's port); the run file turns it off.
    client, ground = world
    character = pchar.PolicyCharacter(client, ground, walk_policy, deepmimic_walk)
    result = pchar.run_episode(character, seconds=20.0, seed=1)
    summary = result.summary
    assert summary.start_time == pytest.approx(0.648, abs=1e-3)
    assert summary.survived_seconds == pytest.approx(20.0)
    assert not summary.fell
    assert 0.8 <= summary.root_speed_mps <= 1.0
    assert summary.mean_joint_error_rad < 0.3
    assert result.motion.num_frames == 601
    assert result.motion.fps == pytest.approx(30.0)


def test_switch_policy_keeps_the_phase_and_the_state_and_walks_on(world, walk_actor, deepmimic_walk):
    """A switch to another policy (here the same actor on its reference slowed by a quarter) carries
    the character over at the same phase; with carry_state False it takes the new
    reference's pose where it stands."""
    client, ground = world
    slow = deepmimic_walk.replace(frame_durations=deepmimic_walk.frame_durations * 1.25)
    character = pchar.PolicyCharacter(client, ground, dmp.DeepMimicPolicy(
        walk_actor, deepmimic_walk.duration, deepmimic_walk), deepmimic_walk, self_collision=False)
    character.reset(0.3)
    for _ in range(20):
        assert character.control_step()
    phase, before = character.phase, character.pose_state()
    with pytest.raises(ValueError, match="reference"):
        character.switch_policy(dmp.DeepMimicPolicy(walk_actor, slow.duration))
    character.switch_policy(dmp.DeepMimicPolicy(walk_actor, slow.duration, slow))
    assert character.reference is slow
    assert character.phase == pytest.approx(phase, abs=1e-9)
    assert character.time == pytest.approx(phase * slow.duration)
    np.testing.assert_allclose(character.pose_state().root_position, before.root_position)
    for _ in range(45):      # the 0.5 s fade and a second beyond it
        assert character.control_step()
    assert character._fade is None
    assert character.phase == pytest.approx((phase + 45 / 30 / slow.duration) % 1.0, abs=1e-6)

    where = character.pose_state()
    character.switch_policy(dmp.DeepMimicPolicy(walk_actor, deepmimic_walk.duration, deepmimic_walk),
                            carry_state=False)
    expected = pc.reference_state(deepmimic_walk, character.time)
    now = character.pose_state()
    np.testing.assert_allclose(now.root_position[[0, 2]], where.root_position[[0, 2]], atol=1e-6)
    assert rot.angle_between(now.joint_quaternions, expected.joint_quaternions).max() < 1e-3
    assert character._fade is None


def test_target_offset_takes_one_references_poses_to_the_others(deepmimic_walk):
    """Known by construction: the base reference's pose at a phase, moved by the offset,
    is the other reference's pose at that phase; a reference's offset from itself is none."""
    other = deepmimic_walk.replace(
        frame_durations=deepmimic_walk.frame_durations * 1.25,
        joint_quaternions=rot.normalize(rot.multiply(
            deepmimic_walk.joint_quaternions, rot.from_axis_angle(rot.FORWARD, 0.3))),
        hinge_angles=deepmimic_walk.hinge_angles + 0.2)
    offset = dmp.TargetOffset.between(deepmimic_walk, other)
    for phase_value in (0.0, 0.37, 0.9999):
        base = deepmimic_walk.sample(np.array([phase_value * deepmimic_walk.duration]))
        moved = offset.apply(phase_value, base.joint_quaternions[0], base.hinge_angles[0])
        wanted = other.sample(np.array([phase_value * other.duration]))
        assert rot.angle_between(moved[0], wanted.joint_quaternions[0]).max() < 0.02
        np.testing.assert_allclose(moved[1], wanted.hinge_angles[0], atol=1e-9)
    joints, hinges = dmp.TargetOffset.between(deepmimic_walk, deepmimic_walk).at(0.42)
    assert rot.angle_between(joints, np.tile([0.0, 0.0, 0.0, 1.0], (hum.NUM_SPHERICAL, 1))).max() < 1e-6
    np.testing.assert_allclose(hinges, 0.0, atol=1e-12)


# ------------------------------------------------------------------ run files
def test_shipped_run_file_resolves_to_pybullet_data():
    run = policy_run.load_run_file(WALK_RUN_FILE)
    assert run.policy_format == "deepmimic_tf_checkpoint"
    assert run.policy_path == walk_checkpoint().resolve()
    assert run.motion_path.name == "humanoid3d_walk.txt"
    assert run.self_collision is False
    assert run.fall_contact_links == pc.FALL_CONTACT_LINKS


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize("content, message", [
    ('{"env_name": "deepmimic", ', "not valid JSON"),
    ('[1, 2]', "JSON object"),
    ('{"env_name": "deepmimic", "env_args": {"task": "walk"}, "policy_format": "spacetime_tar", '
     '"ckpt": "x"}', "unknown \"policy_format\""),
    ('{"env_name": "deepmimic", "env_args": {"task": "walk"}, "ckpt": "x"}', "no \"policy_format\""),
    ('{"env_name": "deepmimic", "env_args": {"task": "walk"}, '
     '"policy_format": "deepmimic_tf_checkpoint", "ckpt": "nowhere/missing.ckpt"}', "not found"),
    ('{"env_name": "deepmimic", "env_args": {"task": "moonwalk"}, '
     '"policy_format": "deepmimic_tf_checkpoint", '
     '"ckpt": "data/policies/humanoid3d/humanoid3d_walk.ckpt"}', "humanoid3d_moonwalk.txt"),
    ('{"env_name": "deepmimic", "env_args": {"task": "walk", "offset_from": "moonwalk"}, '
     '"policy_format": "deepmimic_tf_checkpoint", '
     '"ckpt": "data/policies/humanoid3d/humanoid3d_walk.ckpt"}', "offset_from"),
    ('{"env_name": "deepmimic", "env_args": {"task": "walk", "offset_from": 3}, '
     '"policy_format": "deepmimic_tf_checkpoint", '
     '"ckpt": "data/policies/humanoid3d/humanoid3d_walk.ckpt"}', "offset_from"),
])
def test_bad_run_files_give_one_clear_error(tmp_path, content, message):
    path = _write(tmp_path / "run.json", content)
    with pytest.raises(InputError, match=message) as error:
        policy_run.load_run_file(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def test_a_run_file_with_offset_from_moves_the_policys_targets(tmp_path, walk_actor_dir):
    """offset_from names the reference the policy started from: its targets are moved by how
    the run's reference differs from it (here a reference twice as slow: no joint moves)."""
    reference = load_motion(policy_run.pybullet_data_path() / "data" / "motions" / "humanoid3d_walk.txt")
    from eemc.motion import save_motion

    save_motion(reference.replace(frame_durations=reference.frame_durations * 2.0), tmp_path / "slow.txt")
    path = _write(tmp_path / "run.json", json.dumps({
        "env_name": "deepmimic", "env_args": {"task": "walk", "offset_from": "walk",
                                              "motion_file": "slow.txt"},
        "policy_format": "deepmimic_npz", "ckpt": str(walk_actor_dir)}))
    run = policy_run.load_run_file(path)
    assert run.offset_motion_path.name == "humanoid3d_walk.txt"
    policy, loaded = policy_run.load_policy(run)
    assert policy.reference is loaded and policy.offset is not None
    joints, hinges = policy.offset.at(0.3)
    assert rot.angle_between(joints, np.tile([0.0, 0.0, 0.0, 1.0], (hum.NUM_SPHERICAL, 1))).max() < 0.02
    np.testing.assert_allclose(hinges, 0.0, atol=0.02)


def test_cli_exits_2_with_one_line_for_a_missing_checkpoint(tmp_path, capsys):
    path = _write(tmp_path / "run.json",
                  '{"env_name": "deepmimic", "env_args": {"task": "walk"}, '
                  '"policy_format": "deepmimic_tf_checkpoint", "ckpt": "gone.ckpt"}')
    assert cli_main(["play", str(path), "--headless", "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "gone.ckpt" in captured.err


def test_play_records_a_loadable_30_hz_motion(tmp_path, capsys, walk_actor_dir):
    # A converted (npz) policy: no TensorFlow at run time.
    run = _write(tmp_path / "walk_npz.json", json.dumps({
        "env_name": "deepmimic", "env_args": {"task": "walk", "model": "humanoid3d"},
        "policy_format": "deepmimic_npz", "ckpt": str(walk_actor_dir)}))
    out = tmp_path / "walk_sim.json"
    assert cli_main(["play", str(run), "--headless", "--seconds", "2", "--seed", "2",
                     "--record", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("survived_seconds", "fell", "mean_joint_error_rad", "root_speed_mps",
                "real_time_factor", "root_tilt_deg", "reference_root_tilt_deg"):
        assert key in summary
    assert summary["survived_seconds"] == pytest.approx(2.0) and summary["fell"] is False
    # DeepMimic's walk policy carries its pelvis about as upright as its reference does
    assert 0.0 < summary["reference_root_tilt_deg"] < 15.0
    assert abs(summary["root_tilt_deg"] - summary["reference_root_tilt_deg"]) < 5.0
    recorded = load_motion(out)
    assert recorded.num_frames == 61 and recorded.fps == pytest.approx(30.0)
    assert not recorded.loop
    assert recorded.root_positions[-1, 0] - recorded.root_positions[0, 0] > 1.0


def test_checkpoint_cache_is_reused_without_tensorflow(tmp_path, walk_actor_dir, monkeypatch):
    cache = tmp_path / "cache"
    hashes = dmp.checkpoint_sha256(walk_checkpoint())
    first = dmp.load_checkpoint_cached(walk_checkpoint(), cache)  # converts (TensorFlow)
    digest_folder = next(cache.iterdir())
    assert json.loads((digest_folder / "manifest.json").read_text())["source"]["files_sha256"] \
        == hashes

    def no_tensorflow(prefix):
        raise AssertionError("the cache should have been used")

    monkeypatch.setattr(dmp, "read_checkpoint", no_tensorflow)
    second = dmp.load_checkpoint_cached(walk_checkpoint(), cache)
    state = np.zeros(dmp.STATE_SIZE)
    np.testing.assert_array_equal(first.act(state), second.act(state))


def test_root_tilt_is_the_median_angle_of_the_root_from_upright():
    from eemc.motion import Motion
    from eemc.sim.policy_character import root_tilt_degrees

    angles = np.radians([0.0, 10.0, 30.0, 30.0, 50.0])       # median 30 degrees
    about_x = rot.from_axis_angle(np.array([1.0, 0.0, 0.0]), angles)
    about_y = rot.from_axis_angle(rot.UP, np.full(5, 1.2))   # a turn of the heading tilts nothing
    frames = len(angles)
    motion = Motion(np.full(frames, 1 / 30), np.zeros((frames, 3)), rot.multiply(about_y, about_x),
                    np.tile(rot.IDENTITY_Q, (frames, hum.NUM_SPHERICAL, 1)),
                    np.zeros((frames, hum.NUM_HINGE)))
    assert root_tilt_degrees(motion) == pytest.approx(30.0)

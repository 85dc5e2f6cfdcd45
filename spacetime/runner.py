"""Playing a trained Spacetime Bounds policy (thesis Listing 5.4, §5.7.3).

A run file in Listing 5.4's format names the task and the checkpoint::

    {"env_name": "spacetime",
     "env_args": {"task": "walk"},
     "policy_format": "spacetime_ppo",
     "ckpt": "models/policies/walk/checkpoints/best"}

The environment is rebuilt with the ``env_args`` the policy was trained with
(stored in the checkpoint's manifest), updated by the run file's
``env_args``, in test mode: the episode ends when a body other than the
allowed contacts touches the ground, or after the requested seconds.
``python -m eemc play RUN.json`` reaches :func:`play_policy_run` through
:func:`eemc.sim.policy_run.play_policy` and the format that
:mod:`spacetime.policy_format` registers.

The start phase comes from the seed exactly as for the DeepMimic policies
(:func:`eemc.sim.policy_character.start_time_for_seed`), so seeds 0, 1, 2
mean the same start times for every policy character.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from eemc.errors import InputError
from eemc.motion import Motion
from spacetime.checkpoints import PolicySnapshot, load_policy

GUI_SECONDS = 1e9
"""A window plays until it is closed."""
DEFAULT_HEADLESS_SECONDS = 20.0


IGNORED_RUN_ARGS = ("fall_contact_bodies", "motion_file", "enable_draw", "mode",
                    "max_episode_seconds")
"""Run-file ``env_args`` that do not configure the environment (other formats' keys, or set here)."""


def environment_arguments(snapshot: PolicySnapshot, overrides: dict) -> tuple[dict, bool]:
    """The training ``env_args`` of a checkpoint updated by ``overrides``, and ``with_ffc``.

    Raises:
        InputError: an override that :class:`spacetime.env.SpacetimeEnv` does not take.
    """
    import inspect

    from spacetime.env import SpacetimeEnv

    metadata = snapshot.manifest.get("metadata", {})
    env_args = dict(metadata.get("env_args", {}))
    conditioned = "references" in env_args
    if conditioned and ("motion" in overrides or "pad" in overrides):
        env_args.pop("references")   # a conditioned policy played on one of its references
    env_args.update(overrides)
    if "references" in env_args or (conditioned and "pad" not in env_args):
        raise InputError("a PAD-conditioned policy plays one reference at a time: give its run "
                         "file env_args motion_file and pad (spacetime/conditioning.py)",
                         snapshot.folder)
    for key in IGNORED_RUN_ARGS:
        env_args.pop(key, None)
    accepted = set(inspect.signature(SpacetimeEnv.__init__).parameters) - {"self"}
    unknown = sorted(set(env_args) - accepted)
    if unknown:
        raise InputError(f"env_args {', '.join(unknown)} are not Spacetime Bounds environment "
                         "arguments", snapshot.folder)
    with_ffc = bool(metadata.get("model_args", {}).get("with_ffc", True))
    return env_args, with_ffc


def run_episode(snapshot: PolicySnapshot, env_args: dict, with_ffc: bool, *, seconds: float,
                seed: int, gui: bool = False):
    """One test-mode episode of at most ``seconds``; returns (EpisodeSummary, simulated Motion at 30 Hz)."""
    from eemc.sim.camera import FollowCamera
    from eemc.sim.policy_character import (EpisodeSummary, joint_errors, root_tilt_degrees,
                                           sample_times, start_time_for_seed)
    from spacetime.env import CONTROL_HZ, SpacetimeEnv
    from eemc.blas import single_threaded_blas

    if not seconds > 0:
        raise InputError(f"--seconds must be positive for a policy run, got {seconds}")
    env = SpacetimeEnv(**env_args, with_ffc=with_ffc, mode="test", enable_draw=gui,
                       max_episode_seconds=seconds)
    pb = env._pb
    wall_start = time.perf_counter()
    try:
        duration = env.clip.duration
        start_time = start_time_for_seed(seed, duration)
        obs, _ = env.reset(seed=seed, options={"phase": start_time / duration, "mode": "test"})
        frames = [env.simulated_pose()]
        camera = FollowCamera() if gui else None
        fell = False
        wall_start = time.perf_counter()
        steps = 0
        with single_threaded_blas():
            while True:
                if gui:
                    if not pb.isConnected(env.client):
                        break
                    _show(pb, env, camera, frames[-1])
                obs, _, terminated, truncated, info = env.step(snapshot.act(obs)[0].astype(np.float32))
                steps += 1
                frames.append(env.simulated_pose())
                if terminated or truncated:
                    fell = bool(info.get("fell", terminated))
                    break
                if gui:
                    time.sleep(max(0.0, wall_start + steps / CONTROL_HZ - time.perf_counter()))
        wall = time.perf_counter() - wall_start
    except pb.error:
        if not gui:
            raise
        wall = time.perf_counter() - wall_start  # the window was closed during a call
    finally:
        env.close()
    simulated = _stack(frames, 1.0 / CONTROL_HZ)
    survived = steps / CONTROL_HZ
    times = start_time + np.arange(len(frames)) / CONTROL_HZ
    reference = sample_times(env.clip.motion, times)
    errors = joint_errors(simulated, reference)
    distance = float(np.linalg.norm((simulated.root_positions[-1] - simulated.root_positions[0])[[0, 2]]))
    shift = env.clip.cycle_shift
    summary = EpisodeSummary(
        mode="gui" if gui else "headless", seed=int(seed), start_time=float(start_time),
        seconds=float(seconds), survived_seconds=float(survived), fell=fell,
        distance_m=distance, root_speed_mps=distance / survived if survived > 0 else 0.0,
        reference_speed_mps=float(np.linalg.norm(shift[[0, 2]]) / duration),
        mean_joint_error_rad=float(errors.mean()), root_tilt_deg=root_tilt_degrees(simulated),
        reference_root_tilt_deg=root_tilt_degrees(reference), control_steps=steps, wall_seconds=wall,
        real_time_factor=survived / wall if wall > 0 else 0.0)
    return summary, simulated


def _show(pb, env, camera, pose) -> None:
    roots = [pose.root_position]
    if env.reference_body is not None:
        position, _ = pb.getBasePositionAndOrientation(env.reference_body, physicsClientId=env.client)
        roots.append(np.array(position))
    camera.update(np.array(roots), pose.root_rotation, 1.0 / 30.0)
    yaw, pitch = camera.debug_visualizer_angles()
    pb.resetDebugVisualizerCamera(camera.distance, yaw, pitch, camera.target.tolist(),
                                  physicsClientId=env.client)


def _stack(frames, frame_time: float) -> Motion:
    durations = np.full(len(frames), frame_time)
    durations[-1] = 0.0
    return Motion(durations, np.array([f.root_position for f in frames]),
                  np.array([f.root_rotation for f in frames]),
                  np.array([f.joint_quaternions for f in frames]),
                  np.array([f.hinge_angles for f in frames]), loop=False)


def evaluate_seeds(checkpoint: str | Path, seeds=(0, 1, 2), seconds: float = 20.0,
                   env_overrides: dict | None = None) -> list[dict]:
    """Headless test episodes from each seed's start phase; their summaries as dicts."""
    snapshot = load_policy(checkpoint)
    env_args, with_ffc = environment_arguments(snapshot, env_overrides or {})
    return [run_episode(snapshot, env_args, with_ffc, seconds=seconds, seed=seed)[0].to_dict()
            for seed in seeds]


def run_environment(run) -> tuple[PolicySnapshot, dict, bool]:
    """The policy of a ``spacetime_ppo`` run file, its environment arguments and ``with_ffc``.

    ``run`` is an :class:`eemc.sim.policy_run.RunFile`.  The checkpoint's training
    ``env_args`` are updated by the run file's (its ``motion_file``, resolved, becomes
    the environment's ``motion``).

    Raises:
        InputError: an unreadable checkpoint or an argument the environment does not take.
    """
    data = json.loads(Path(run.path).read_text())
    run_env_args = dict(data.get("env_args", {}))
    overrides = {k: v for k, v in run_env_args.items() if k not in ("motion_file",)}
    if run_env_args.get("motion_file"):
        overrides["motion"] = str(run.motion_path)
    snapshot = load_policy(run.policy_path)
    env_args, with_ffc = environment_arguments(snapshot, overrides)
    return snapshot, env_args, with_ffc


def play_policy_run(run, *, gui: bool, seconds: float | None = None, seed: int = 0):
    """One episode of a ``spacetime_ppo`` run file; an :class:`eemc.sim.policy_character.EpisodeResult`.

    ``run`` is an :class:`eemc.sim.policy_run.RunFile` (validated, paths
    resolved).  ``seconds`` None: 20 s headless, until the window closes in a
    window.  This is what :func:`eemc.sim.policy_run.play_policy` (and so
    ``python -m eemc play RUN.json``) calls for this policy format
    (:mod:`spacetime.policy_format`).
    """
    from eemc.sim import scene
    from eemc.sim.policy_character import EpisodeResult

    if seconds is None:
        seconds = GUI_SECONDS if gui else DEFAULT_HEADLESS_SECONDS
    snapshot, env_args, with_ffc = run_environment(run)
    with scene.native_stdout_silenced():
        summary, motion = run_episode(snapshot, env_args, with_ffc, seconds=seconds, seed=seed,
                                      gui=gui)
    return EpisodeResult(summary, motion)

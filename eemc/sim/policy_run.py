"""Policy run files (thesis Listing 5.4) and ``python -m eemc play RUN.json``.

A run file names a trained policy and the reference motion it imitates::

    {
      "env_name": "deepmimic",
      "env_args": {"task": "walk", "model": "humanoid3d", "self_collision": false},
      "policy_format": "deepmimic_tf_checkpoint",
      "ckpt": "data/policies/humanoid3d/humanoid3d_walk.ckpt"
    }

Fields
    ``env_name``       the environment the policy was trained in (informative; any string).
    ``env_args.task``, ``env_args.model``
                       the reference motion is ``<model>_<task>.txt`` (thesis §5.7.3
                       naming), unless ``env_args.motion_file`` names it.
    ``env_args.self_collision``
                       optional, default false (see :mod:`eemc.sim.physics_character`).
    ``env_args.fall_contact_bodies``
                       optional list of link indices whose ground contact is a fall;
                       default all links but the feet.
    ``policy_format``  how ``ckpt`` is stored (:data:`POLICY_FORMATS`):
                       ``"deepmimic_tf_checkpoint"`` a DeepMimic TensorFlow checkpoint
                       prefix (read once with TensorFlow, then cached as .npz), or
                       ``"deepmimic_npz"`` a folder written by
                       :func:`eemc.sim.deepmimic_policy.save_actor` (no TensorFlow), or
                       ``"spacetime_ppo"`` a checkpoint folder of the Spacetime Bounds
                       trainer (:mod:`spacetime.checkpoints`), played by
                       :func:`spacetime.runner.play_policy_run`.
    ``ckpt``           the policy.

Relative paths are looked up, in order, beside the run file, in the
repository, and in ``pybullet_data`` (where pybullet's own policies and
DeepMimic motions live).  Bad run files raise :class:`InputError` naming the
file and the problem (exit code 2 from the CLI).
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from eemc import humanoid as hum
from eemc.errors import InputError

POLICY_FORMATS: tuple[str, ...] = ("deepmimic_tf_checkpoint", "deepmimic_npz", "spacetime_ppo")
DEFAULT_SECONDS = 20.0
"""Episode length of a headless run without --seconds (DeepMimic's episode limit)."""
REPOSITORY = Path(__file__).resolve().parents[2]
CACHE_ENV_VAR = "EEMC_CACHE_DIR"


@dataclass(frozen=True)
class RunFile:
    """A validated run file with its paths resolved."""

    path: Path
    env_name: str
    task: str
    model: str
    policy_format: str
    policy_path: Path
    """Checkpoint prefix or converted-policy folder."""
    motion_path: Path
    """The reference motion."""
    self_collision: bool
    fall_contact_links: frozenset[int]


def pybullet_data_path() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath())


def cache_root() -> Path:
    """Where converted checkpoints are cached: $EEMC_CACHE_DIR, else ~/.cache/eemc (XDG)."""
    if os.environ.get(CACHE_ENV_VAR):
        return Path(os.environ[CACHE_ENV_VAR])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "eemc"


def _candidates(run_dir: Path, name: str, extra_dirs: tuple[Path, ...] = ()) -> list[Path]:
    path = Path(name).expanduser()
    if path.is_absolute():
        return [path]
    roots = (run_dir, REPOSITORY, pybullet_data_path()) + extra_dirs
    return [root / path for root in roots]


def _policy_exists(path: Path, policy_format: str) -> bool:
    if policy_format == "deepmimic_tf_checkpoint":
        return path.with_name(path.name + ".index").is_file()
    return (path / "manifest.json").is_file()


def load_run_file(path: str | os.PathLike) -> RunFile:
    """Read and validate a run file (see the module docstring)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file ({exc.__class__.__name__})", path) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON (line {exc.lineno}: {exc.msg})", path) from None
    if not isinstance(data, dict):
        raise InputError("a run file is a JSON object", path)
    env_name = data.get("env_name")
    if not isinstance(env_name, str) or not env_name:
        raise InputError('"env_name" must be a non-empty string', path)
    env_args = data.get("env_args", {})
    if not isinstance(env_args, dict):
        raise InputError('"env_args" must be an object', path)
    policy_format = data.get("policy_format")
    if policy_format is None:
        raise InputError(f'no "policy_format"; expected one of {", ".join(POLICY_FORMATS)}', path)
    if policy_format not in POLICY_FORMATS:
        raise InputError(f'unknown "policy_format" {policy_format!r}; expected one of '
                         f'{", ".join(POLICY_FORMATS)}', path)
    ckpt = data.get("ckpt")
    if not isinstance(ckpt, str) or not ckpt:
        raise InputError('"ckpt" must name the policy (a path)', path)
    task = env_args.get("task")
    model = env_args.get("model", "humanoid3d")
    if not isinstance(task, str) or not task:
        raise InputError('"env_args.task" must name the task (e.g. "walk")', path)
    if model != "humanoid3d":
        raise InputError(f'"env_args.model" is {model!r}; only "humanoid3d" is supported', path)
    self_collision = env_args.get("self_collision", False)
    if not isinstance(self_collision, bool):
        raise InputError('"env_args.self_collision" must be true or false', path)
    fall_links = env_args.get("fall_contact_bodies")
    if fall_links is None:
        from eemc.sim.physics_character import FALL_CONTACT_LINKS

        fall_contact_links = FALL_CONTACT_LINKS
    else:
        if (not isinstance(fall_links, list)
                or not all(isinstance(i, int) and 0 <= i < hum.NUM_LINKS for i in fall_links)):
            raise InputError(f'"env_args.fall_contact_bodies" must be a list of link indices '
                             f"0..{hum.NUM_LINKS - 1}", path)
        fall_contact_links = frozenset(fall_links)

    run_dir = path.resolve().parent
    policy_candidates = _candidates(run_dir, ckpt)
    policy_path = next((p for p in policy_candidates if _policy_exists(p, policy_format)), None)
    if policy_path is None:
        what = "TensorFlow checkpoint" if policy_format == "deepmimic_tf_checkpoint" else \
            "converted policy folder (with manifest.json)"
        raise InputError(f'the {what} "ckpt": {ckpt!r} was not found beside the run file, in '
                         "the repository or in pybullet_data", path)
    motion_name = env_args.get("motion_file") or f"{model}_{task}.txt"
    if not isinstance(motion_name, str):
        raise InputError('"env_args.motion_file" must be a path', path)
    motion_dirs = (REPOSITORY / "data" / "motions", pybullet_data_path() / "data" / "motions")
    motion_candidates = _candidates(run_dir, motion_name, motion_dirs)
    motion_path = next((p for p in motion_candidates if p.is_file()), None)
    if motion_path is None:
        raise InputError(f"reference motion {motion_name!r} not found beside the run file, in the "
                         "repository, data/motions or pybullet_data", path)
    return RunFile(path=path, env_name=env_name, task=task, model=model,
                   policy_format=policy_format, policy_path=policy_path.resolve(),
                   motion_path=motion_path.resolve(), self_collision=self_collision,
                   fall_contact_links=fall_contact_links)


def load_policy(run: RunFile):
    """The run's :class:`DeepMimicPolicy` and its reference :class:`Motion`."""
    from eemc.motion import load_motion
    from eemc.sim import deepmimic_policy as dmp

    reference = load_motion(run.motion_path)
    if not reference.loop:
        raise InputError("the reference motion of a policy must loop (\"Loop\": \"wrap\")",
                         run.motion_path)
    if run.policy_format == "deepmimic_tf_checkpoint":
        actor = dmp.load_checkpoint_cached(run.policy_path, cache_root() / "policies")
    else:
        actor = dmp.load_actor(run.policy_path)
    return dmp.DeepMimicPolicy(actor, reference.duration), reference


def play_policy(run_file: str | os.PathLike, *, gui: bool, seconds: float | None = None,
                seed: int = 0):
    """Run one episode of a run file's policy; return the :class:`EpisodeResult`.

    ``seconds`` None means :data:`DEFAULT_SECONDS` headless and until the
    window closes (or the character falls) in a window, where the orange
    kinematic reference walks beside the green policy character.  This is
    what ``python -m eemc play RUN.json`` and the application call.

    Raises:
        InputError: a bad run file, a missing policy or motion, or ``gui`` without a display.
    """
    from eemc.sim import policy_character as pchar
    from eemc.sim import scene
    from eemc.sim.playback import NO_DISPLAY_MESSAGE, display_available

    run = load_run_file(run_file)
    if gui and not display_available():
        raise InputError(NO_DISPLAY_MESSAGE)
    if run.policy_format == "spacetime_ppo":
        from spacetime.runner import play_policy_run

        return play_policy_run(run, gui=gui, seconds=seconds, seed=seed)
    policy, reference = load_policy(run)
    limit = seconds if seconds is not None else (DEFAULT_SECONDS if not gui else 1e9)
    pb = scene.import_pybullet()
    with scene.native_stdout_silenced():
        # PyBullet's GUI printf()s while it runs: keep stdout clean for --json.
        client = scene.connect(gui=gui)
        try:
            ground = scene.load_ground(client)
            character = pchar.PolicyCharacter(client, ground, policy, reference,
                                              self_collision=run.self_collision,
                                              fall_contact_links=run.fall_contact_links)
            reference_body = scene.load_character(client, scene.ORANGE) if gui else None
            return pchar.run_episode(character, seconds=limit, seed=seed, gui=gui,
                                     reference_body=reference_body)
        finally:
            if pb.isConnected(client):
                pb.disconnect(client)


def play_run_file(args) -> int:
    """``python -m eemc play RUN.json``: :func:`play_policy`, then record and report.

    ``args`` has ``input`` (the run file), ``headless``, ``seconds``, ``seed``,
    ``record`` (a DeepMimic motion file to write: the simulated character at
    30 Hz) and ``json`` (print one JSON object on stdout).
    """
    from eemc.motion import save_motion

    record = getattr(args, "record", None)
    if record and Path(record).suffix.lower() not in (".json", ".txt"):
        raise InputError("a recording is a DeepMimic motion file: use a .json or .txt suffix",
                         record)
    seed = getattr(args, "seed", None)
    seed = 0 if seed is None else int(seed)
    run = load_run_file(args.input)
    result = play_policy(args.input, gui=not getattr(args, "headless", False),
                         seconds=getattr(args, "seconds", None), seed=seed)
    if record:
        save_motion(result.motion, record)
    summary = result.summary
    if getattr(args, "json", False):
        print(json.dumps({"file": str(args.input), "kind": "policy",
                          "policy": str(run.policy_path), "reference": str(run.motion_path),
                          "self_collision": run.self_collision, **summary.to_dict(),
                          "record": record}, indent=2))
    else:
        state = (f"fell after {summary.survived_seconds:.2f} s" if summary.fell
                 else f"walked {summary.survived_seconds:.2f} s without falling")
        print(f"played {args.input} (seed {seed}, start {summary.start_time:.3f} s, "
              f"{summary.mode}): {state}, {summary.distance_m:.2f} m at "
              f"{summary.root_speed_mps:.2f} m/s, joint error {summary.mean_joint_error_rad:.3f} "
              f"rad, {summary.real_time_factor:.1f}x real time")
    sys.stdout.flush()
    return 0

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

Both formats give a stepping character (:func:`load_policy`, then
:func:`make_character`), which the application drives and
:func:`play_policy_emotion` (``play RUN.json --emotion NAME``) edits per
frame (:mod:`eemc.sim.policy_emotion`).  :mod:`spacetime` is imported only
inside the functions that meet a ``"spacetime_ppo"`` run file.
"""
from __future__ import annotations

import json
import os
import sys
from contextlib import contextmanager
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
    """The run's policy and its reference :class:`Motion` (which must loop).

    The policy is a :class:`~eemc.sim.deepmimic_policy.DeepMimicPolicy`, or for
    ``"spacetime_ppo"`` a :class:`spacetime.character.SpacetimePolicy` (imported
    here only: :mod:`eemc` does not depend on :mod:`spacetime`).  Either goes to
    :func:`make_character`.
    """
    from eemc.motion import load_motion
    from eemc.sim import deepmimic_policy as dmp

    if run.policy_format == "spacetime_ppo":
        from spacetime.character import load_spacetime_policy

        policy = load_spacetime_policy(run)
        _check_loops(policy.reference, run.motion_path)
        return policy, policy.reference
    reference = load_motion(run.motion_path)
    _check_loops(reference, run.motion_path)
    if run.policy_format == "deepmimic_tf_checkpoint":
        actor = dmp.load_checkpoint_cached(run.policy_path, cache_root() / "policies")
    else:
        actor = dmp.load_actor(run.policy_path)
    return dmp.DeepMimicPolicy(actor, reference.duration), reference


def _check_loops(reference, path: Path) -> None:
    if not reference.loop:
        raise InputError("the reference motion of a policy must loop (\"Loop\": \"wrap\")", path)


def make_character(run: RunFile, policy, reference, client: int, ground: int, *,
                   show: bool = True):
    """A stepping character for a loaded policy, seen in the scene ``client``/``ground``.

    The interface is :class:`~eemc.sim.policy_character.PolicyCharacter`'s (``reset``,
    ``control_step(edit_targets)``, ``pose_state``, ``time``, ``elapsed``, ``fell``,
    ``reference``, ``client``, ``close``).  A DeepMimic policy's character is
    simulated in ``client`` itself (which this configures with DeepMimic's world
    settings); a Spacetime policy's in its own environment, and with ``show`` a
    kinematic copy is posed in ``client`` after every step.
    """
    from eemc.sim import policy_character as pchar

    if run.policy_format == "spacetime_ppo":
        return policy.character(display_client=client if show else None)
    return pchar.PolicyCharacter(client, ground, policy, reference,
                                 self_collision=run.self_collision,
                                 fall_contact_links=run.fall_contact_links)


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

    run = _open_run(run_file, gui)
    if run.policy_format == "spacetime_ppo":
        from spacetime.runner import play_policy_run

        return play_policy_run(run, gui=gui, seconds=seconds, seed=seed)
    with _policy_scene(run, gui) as (character, reference_body):
        return pchar.run_episode(character, seconds=_episode_seconds(seconds, gui), seed=seed,
                                 gui=gui, reference_body=reference_body)


def _open_run(run_file: str | os.PathLike, gui: bool) -> RunFile:
    """The validated run file; InputError for a window without a display."""
    from eemc.sim.playback import NO_DISPLAY_MESSAGE, display_available

    run = load_run_file(run_file)
    if gui and not display_available():
        raise InputError(NO_DISPLAY_MESSAGE)
    return run


def _episode_seconds(seconds: float | None, gui: bool) -> float:
    """``seconds``, or by default :data:`DEFAULT_SECONDS` headless and no limit in a window."""
    if seconds is not None:
        return seconds
    return 1e9 if gui else DEFAULT_SECONDS


@contextmanager
def _policy_scene(run: RunFile, gui: bool):
    """A scene (ground, the run's character, in a window the orange reference) on a new
    client: yields (character, reference body or None); closes both afterwards."""
    from eemc.sim import scene

    policy, reference = load_policy(run)
    pb = scene.import_pybullet()
    with scene.native_stdout_silenced():
        # PyBullet's GUI printf()s while it runs: keep stdout clean for --json.
        client = scene.connect(gui=gui)
        character = None
        try:
            ground = scene.load_ground(client)
            character = make_character(run, policy, reference, client, ground, show=gui)
            yield character, scene.load_character(client, scene.ORANGE) if gui else None
        finally:
            if character is not None:
                character.close()
            if pb.isConnected(client):
                pb.disconnect(client)


def play_policy_emotion(run_file: str | os.PathLike, target_pad, *, gui: bool,
                        seconds: float | None = None, seed: int = 0, method: str = "ae",
                        intensity: float = 1.0, generator=None, config=None, on_attempt=None):
    """One episode of a run file's policy performing an emotion, physically simulated
    (per-frame synthesis of the PD targets, intensity lowered instead of falling):
    :func:`eemc.sim.policy_emotion.play_emotion` on the run's character.

    ``seconds`` as for :func:`play_policy`; ``generator`` (``generator(pad, method)
    -> (25,)`` LMA features) defaults to the shipped PAD -> LMA generators;
    ``config`` is an :class:`~eemc.sim.policy_emotion.EmotionPlayConfig`.
    Returns the :class:`~eemc.sim.policy_emotion.EmotionEpisode`.

    Raises:
        InputError: a bad run file, PAD, method or intensity, missing models, or
            ``gui`` without a display.
    """
    from eemc.lma import validate_pad
    from eemc.sim import policy_emotion as pe
    from eemc.synthesis.synthesizer import FrameSynthesizer, check_intensity, check_method

    pad = validate_pad(target_pad)
    check_method(method)
    check_intensity(intensity)
    run = _open_run(run_file, gui)
    with _policy_scene(run, gui) as (character, reference_body):
        return pe.play_emotion(
            character, pad, seconds=_episode_seconds(seconds, gui), seed=seed, method=method,
            intensity=intensity,
            make_synthesizer=lambda baseline: FrameSynthesizer(baseline, generator=generator),
            config=config or pe.EmotionPlayConfig(), gui=gui, reference_body=reference_body,
            on_attempt=on_attempt)


def play_run_file(args) -> int:
    """``python -m eemc play RUN.json``: :func:`play_policy`, then record and report.

    ``args`` has ``input`` (the run file), ``headless``, ``seconds``, ``seed``,
    ``record`` (a DeepMimic motion file to write: the simulated character at
    30 Hz) and ``json`` (print one JSON object on stdout); optionally ``emotion``
    (a preset name: :func:`play_policy_emotion`, then the classifier's reading of
    the recorded motion), ``intensity`` and ``method``.
    """
    from eemc.motion import save_motion

    record = getattr(args, "record", None)
    if record and Path(record).suffix.lower() not in (".json", ".txt"):
        raise InputError("a recording is a DeepMimic motion file: use a .json or .txt suffix",
                         record)
    if record:
        from eemc.files import check_output

        from eemc.commands import guarded_inputs

        check_output(record, "--record", (), guarded_inputs(args, args.input))
    seed = getattr(args, "seed", None)
    seed = 0 if seed is None else int(seed)
    emotion = getattr(args, "emotion", None)
    run = load_run_file(args.input)
    gui = not getattr(args, "headless", False)
    extra: dict = {}
    if emotion is None:
        result = play_policy(args.input, gui=gui, seconds=getattr(args, "seconds", None),
                             seed=seed)
    else:
        result, extra = _play_emotion(args, emotion, gui, seed)
    if record:
        save_motion(result.motion, record)
    summary = result.summary
    if getattr(args, "json", False):
        print(json.dumps({"file": str(args.input), "kind": "policy",
                          "policy": str(run.policy_path), "reference": str(run.motion_path),
                          "self_collision": run.self_collision, **summary.to_dict(),
                          "record": record, **extra}, indent=2))
    else:
        state = (f"fell after {summary.survived_seconds:.2f} s" if summary.fell
                 else f"walked {summary.survived_seconds:.2f} s without falling")
        print(f"played {args.input} (seed {seed}, start {summary.start_time:.3f} s, "
              f"{summary.mode}): {state}, {summary.distance_m:.2f} m at "
              f"{summary.root_speed_mps:.2f} m/s, joint error {summary.mean_joint_error_rad:.3f} "
              f"rad, {summary.real_time_factor:.1f}x real time")
        if extra:
            for line in _emotion_lines(extra):
                print(line)
    sys.stdout.flush()
    return 0


def _play_emotion(args, emotion: str, gui: bool, seed: int):
    """``play RUN.json --emotion NAME``: the final attempt's EpisodeResult and the
    emotion fields of the report (``--json`` keys)."""
    from eemc.emotions import preset_emotion
    from eemc.sim import policy_emotion as pe

    name, pad = preset_emotion(emotion)
    intensity = getattr(args, "intensity", None)
    method = getattr(args, "method", None) or "ae"

    def report_restart(attempt: pe.Attempt) -> None:
        if gui and attempt.failed:  # in a window the restart is visible: say why
            why = attempt.danger or "fell"
            print(f"intensity {attempt.intensity:.2f}: {why} after "
                  f"{attempt.survived_seconds:.2f} s, restarting at a lower intensity",
                  file=sys.stderr, flush=True)

    config = pe.EmotionPlayConfig(follow_tempo=not getattr(args, "keep_clock", False))
    episode = play_policy_emotion(args.input, pad, gui=gui, seconds=getattr(args, "seconds", None),
                                  seed=seed, method=method,
                                  intensity=1.0 if intensity is None else intensity,
                                  config=config, on_attempt=report_restart)
    prediction = pe.classify_recording(episode.result.motion)
    extra = {
        "emotion": name, "target_pad": list(episode.target_pad), "method": episode.method,
        "requested_intensity": episode.requested_intensity, "intensity": episode.intensity,
        "intensity_reduced": episode.intensity_reduced,
        "attempts": [attempt.to_dict() for attempt in episode.attempts],
        "follow_tempo": config.follow_tempo,
        "baseline": episode.baseline_source,
        "predicted_pad": None if prediction is None else list(prediction.pad),
        "predicted_emotion": None if prediction is None else prediction.emotion,
        "predicted_sse": None if prediction is None else prediction.distance,
    }
    return episode.result, extra


def _emotion_lines(extra: dict) -> list[str]:
    pad = " ".join(f"{axis} {value:+.2f}" for axis, value in zip("PAD", extra["target_pad"]))
    lines = [f"emotion {extra['emotion']} ({pad}, {extra['method']}, baseline: "
             f"{extra['baseline']})"]
    if extra["intensity_reduced"]:
        failed = ", ".join(f"{a['intensity']:.2f} ({a['danger'] or 'fell'} after "
                           f"{a['survived_seconds']:.2f} s)"
                           for a in extra["attempts"] if a["fell"] or a["danger"])
        lines.append(f"intensity reduced from {extra['requested_intensity']:.2f} to "
                     f"{extra['intensity']:.2f} to avoid a fall; tried {failed}")
    else:
        lines.append(f"intensity {extra['intensity']:.2f} (as requested)")
    if extra["predicted_pad"] is None:
        lines.append("classifier: the recorded motion is shorter than one LMA feature window")
    else:
        pad = " ".join(f"{axis} {value:+.2f}" for axis, value in zip("PAD", extra["predicted_pad"]))
        lines.append(f"classifier on the recorded motion: {pad} -> {extra['predicted_emotion']} "
                     f"(SSE {extra['predicted_sse']:.3f})")
    return lines

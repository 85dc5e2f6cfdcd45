"""Policy run files (thesis Listing 5.4): reading them, loading and playing their policies.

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
    ``policy_format``  how ``ckpt`` is stored, a :class:`PolicyFormat` of the registry
                       (:func:`policy_format_names`):
                       ``"deepmimic_tf_checkpoint"`` a DeepMimic TensorFlow checkpoint
                       prefix (read once with TensorFlow, then cached as .npz), or
                       ``"deepmimic_npz"`` a folder written by
                       :func:`eemc.sim.deepmimic_policy.save_actor` (no TensorFlow), or
                       ``"spacetime_ppo"`` a checkpoint folder of the Spacetime Bounds
                       trainer (:mod:`spacetime.checkpoints`), registered by
                       :mod:`spacetime.policy_format`.
    ``ckpt``           the policy.
    ``emotion_policies``
                       optional: {emotion: run file} of policies trained to walk in a preset
                       emotion (on an emotion reference, ``scripts/emotion_references.py``),
                       which ``play RUN.json --emotion NAME`` plays instead of editing this
                       policy's PD targets.
    ``takes_over_state``
                       optional, default true: whether this (emotion) policy, switched to
                       mid-walk in the application, takes over the character's simulated
                       state; false for one trained on another gait, which then starts from
                       its own reference state where the character stands.

Relative paths are looked up, in order, beside the run file, in the
repository, and in ``pybullet_data`` (where pybullet's own policies and
DeepMimic motions live).  Bad run files raise :class:`InputError` naming the
file and the problem (exit code 2 from the CLI).

Every format gives a stepping character (:func:`load_policy`, then
:func:`make_character`), which the application drives and
:func:`play_policy_emotion` (``play RUN.json --emotion NAME``) edits per
frame (:mod:`eemc.sim.policy_emotion`).  ``python -m eemc play RUN.json`` is
:func:`eemc.commands.play.play_run_file`.

The formats are a registry keyed by the run file's ``policy_format``
(:func:`register_policy_format`).  This module registers DeepMimic's two; a package
above :mod:`eemc` registers its own, and :data:`PLUGINS` names the module that does
so, entry-point style: the first run file naming such a format imports that module,
wherever the file is played (the command line, the application, the study).  So
:mod:`spacetime` imports this module and never the other way round
(docs/architecture.md).
"""
from __future__ import annotations

import importlib
import json
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from eemc import humanoid as hum
from eemc.errors import InputError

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
    emotion_policies: tuple[tuple[str, Path], ...] = ()
    """(preset emotion name, run file) of the policies trained on that emotion's walk."""
    offset_motion_path: Path | None = None
    """``env_args.offset_from``'s reference (``<model>_<task>.txt``): a DeepMimic policy
    trained further on ``motion_path`` from this one moves its targets by how the two
    differ (:class:`eemc.sim.deepmimic_policy.TargetOffset`); None: no offset."""
    takes_over_state: bool = True
    """Whether this policy, switched to mid-walk, can take over the character's simulated
    state (``"takes_over_state"``; false for one trained on another gait than the walk it
    is switched from: it then starts from its own reference state where the character is)."""

    def emotion_policy(self, emotion: str) -> Path | None:
        """The run file of the policy trained to walk in ``emotion`` (a preset name), or None."""
        return dict(self.emotion_policies).get(emotion)


def reference_intensity(motion_path: Path) -> float:
    """The intensity of the edit an emotion reference was made at: its row in the
    ``manifest.json`` beside it (``scripts/emotion_references.py``); 1 for a reference
    without one (every motion that is not such an edit)."""
    import json

    try:
        rows = json.loads((Path(motion_path).parent / "manifest.json").read_text())["references"]
    except (OSError, ValueError, KeyError, TypeError):
        return 1.0
    for row in rows.values() if isinstance(rows, dict) else ():
        if isinstance(row, dict) and row.get("file") == Path(motion_path).name:
            try:
                return float(row.get("intensity", 1.0))
            except (TypeError, ValueError):
                return 1.0
    return 1.0


@dataclass(frozen=True)
class PolicyFormat:
    """How the policies of one ``policy_format`` are found, loaded and played."""

    name: str
    """The run file's ``"policy_format"``."""
    what: str
    """What ``ckpt`` names, for the message when it is not found ("TensorFlow checkpoint")."""
    exists: Callable[[Path], bool]
    """Whether a candidate ``ckpt`` path holds a policy of this format."""
    load: Callable[[RunFile], tuple[Any, Any]]
    """``load(run) -> (policy, reference Motion)`` (:func:`load_policy`); raises
    :class:`InputError` for an unreadable policy or a reference that does not loop
    (:func:`check_reference_loops`)."""
    make_character: Callable[..., Any]
    """``make_character(run, policy, reference, client, ground, show=...)``: a stepping
    character (:func:`make_character`)."""
    play: Callable[..., Any] | None = None
    """``play(run, gui=, seconds=, seed=) -> EpisodeResult`` for a format that plays an
    episode its own way; None: :func:`play_policy` steps :attr:`make_character`'s
    character in a scene of its own."""


_FORMATS: dict[str, PolicyFormat] = {}

PLUGINS: dict[str, str] = {"spacetime_ppo": "spacetime.policy_format"}
"""Policy formats that a package above :mod:`eemc` registers: format name -> the module
that registers it when imported (entry-point style).  :func:`find_policy_format` imports
it the first time a run file names the format; nothing here imports its code."""


def register_policy_format(policy_format: PolicyFormat) -> None:
    """Add (or replace) a format of the registry, under ``policy_format.name``."""
    _FORMATS[policy_format.name] = policy_format


def policy_format_names() -> tuple[str, ...]:
    """Every format a run file may name: the registered ones, then :data:`PLUGINS`'s others."""
    return tuple(_FORMATS) + tuple(name for name in PLUGINS if name not in _FORMATS)


def find_policy_format(name, path: str | os.PathLike | None = None) -> PolicyFormat:
    """The registered format ``name``, importing its :data:`PLUGINS` module first if need be.

    Raises:
        InputError: an unknown format (naming ``path``, the run file).
    """
    is_name = isinstance(name, str)   # a run file may hold any JSON value here
    if is_name and name not in _FORMATS and name in PLUGINS:
        importlib.import_module(PLUGINS[name])
    if not is_name or name not in _FORMATS:
        raise InputError(f'unknown "policy_format" {name!r}; expected one of '
                         f'{", ".join(policy_format_names())}', path)
    return _FORMATS[name]


def has_manifest(path: Path) -> bool:
    """Whether ``path`` is a policy folder with its ``manifest.json``."""
    return (path / "manifest.json").is_file()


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
        raise InputError(f'no "policy_format"; expected one of '
                         f'{", ".join(policy_format_names())}', path)
    stored = find_policy_format(policy_format, path)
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

    takes_over_state = data.get("takes_over_state", True)
    if not isinstance(takes_over_state, bool):
        raise InputError('"takes_over_state" must be true or false', path)

    run_dir = path.resolve().parent
    policy_candidates = _candidates(run_dir, ckpt)
    policy_path = next((p for p in policy_candidates if stored.exists(p)), None)
    if policy_path is None:
        raise InputError(f'the {stored.what} "ckpt": {ckpt!r} was not found beside the run file, '
                         "in the repository or in pybullet_data", path)
    motion_name = env_args.get("motion_file") or f"{model}_{task}.txt"
    if not isinstance(motion_name, str):
        raise InputError('"env_args.motion_file" must be a path', path)
    motion_dirs = (REPOSITORY / "data" / "motions", pybullet_data_path() / "data" / "motions")
    motion_candidates = _candidates(run_dir, motion_name, motion_dirs)
    motion_path = next((p for p in motion_candidates if p.is_file()), None)
    if motion_path is None:
        raise InputError(f"reference motion {motion_name!r} not found beside the run file, in the "
                         "repository, data/motions or pybullet_data", path)
    offset_path = None
    offset_from = env_args.get("offset_from")
    if offset_from is not None:
        if not isinstance(offset_from, str) or not offset_from:
            raise InputError('"env_args.offset_from" must name a task (e.g. "walk")', path)
        offset_path = next((p for p in _candidates(run_dir, f"{model}_{offset_from}.txt", motion_dirs)
                            if p.is_file()), None)
        if offset_path is None:
            raise InputError(f'the reference of "offset_from": {offset_from!r} was not found', path)
        offset_path = offset_path.resolve()
    return RunFile(path=path, env_name=env_name, task=task, model=model,
                   policy_format=policy_format, policy_path=policy_path.resolve(),
                   motion_path=motion_path.resolve(), self_collision=self_collision,
                   fall_contact_links=fall_contact_links,
                   emotion_policies=_emotion_policies(data.get("emotion_policies", {}), run_dir,
                                                      path),
                   offset_motion_path=offset_path, takes_over_state=takes_over_state)


def _emotion_policies(entries, run_dir: Path, path: Path) -> tuple[tuple[str, Path], ...]:
    """The run file's ``emotion_policies``: each a preset emotion and an existing run file."""
    from eemc.emotions import preset_emotion

    if not isinstance(entries, dict):
        raise InputError('"emotion_policies" must be an object {emotion: run file}', path)
    found = []
    for emotion, name in entries.items():
        try:
            emotion = preset_emotion(emotion)[0]
        except InputError as exc:
            raise InputError(f'"emotion_policies": {exc}', path) from None
        if not isinstance(name, str) or not name:
            raise InputError(f'"emotion_policies.{emotion}" must name a run file', path)
        candidate = next((p for p in _candidates(run_dir, name) if p.is_file()), None)
        if candidate is None:
            raise InputError(f'the run file of "emotion_policies.{emotion}" ({name!r}) was not '
                             "found beside the run file or in the repository", path)
        found.append((emotion, candidate.resolve()))
    return tuple(found)


def load_policy(run: RunFile):
    """The run's policy and its reference :class:`Motion` (which must loop).

    The policy is its format's (:attr:`PolicyFormat.load`): a
    :class:`~eemc.sim.deepmimic_policy.DeepMimicPolicy`, or for ``"spacetime_ppo"`` a
    :class:`spacetime.character.SpacetimePolicy`.  Either goes to :func:`make_character`.
    """
    return find_policy_format(run.policy_format, run.path).load(run)


def check_reference_loops(reference, path: Path) -> None:
    """Refuse a policy's reference motion that does not loop (InputError naming ``path``)."""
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
    return find_policy_format(run.policy_format, run.path).make_character(
        run, policy, reference, client, ground, show=show)


def same_character(run: RunFile, other: RunFile) -> bool:
    """Whether the two run files' policies step the same kind of character (their formats
    make it alike: DeepMimic's two formats one, ``spacetime_ppo`` another), so that one
    can take over from the other (``emotion_policies`` in the application)."""
    return (find_policy_format(run.policy_format, run.path).make_character
            is find_policy_format(other.policy_format, other.path).make_character)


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
    stored = find_policy_format(run.policy_format, run.path)
    if stored.play is not None:
        return stored.play(run, gui=gui, seconds=seconds, seed=seed)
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
            yield character, scene.load_character(client, scene.ORANGE, posable=True) if gui else None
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
    from eemc.synthesis.config import check_intensity, check_method
    from eemc.synthesis.frame_synthesizer import FrameSynthesizer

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


# ------------------------------------------------------------------ DeepMimic's formats
def _deepmimic_format(name: str, what: str, exists: Callable[[Path], bool],
                      read_actor: Callable[[Path], Any]) -> PolicyFormat:
    """A DeepMimic policy format whose actor ``read_actor(policy_path)`` reads."""

    def load(run: RunFile):
        from eemc.motion import load_motion
        from eemc.sim import deepmimic_policy as dmp

        reference = load_motion(run.motion_path)
        check_reference_loops(reference, run.motion_path)
        offset = None
        if run.offset_motion_path is not None:
            offset = dmp.TargetOffset.between(load_motion(run.offset_motion_path), reference)
        policy = dmp.DeepMimicPolicy(read_actor(run.policy_path), reference.duration, reference, offset)
        return policy, reference

    return PolicyFormat(name, what, exists, load, _deepmimic_character)


def _deepmimic_character(run: RunFile, policy, reference, client: int, ground: int, *,
                         show: bool):
    """DeepMimic's character, simulated in ``client`` itself (seen there whatever ``show``)."""
    from eemc.sim import policy_character as pchar

    return pchar.PolicyCharacter(client, ground, policy, reference,
                                 self_collision=run.self_collision,
                                 fall_contact_links=run.fall_contact_links)


def _read_checkpoint(path: Path):
    from eemc.sim import deepmimic_policy as dmp

    return dmp.load_checkpoint_cached(path, cache_root() / "policies")


def _read_converted(path: Path):
    from eemc.sim import deepmimic_policy as dmp

    return dmp.load_actor(path)


register_policy_format(_deepmimic_format(
    "deepmimic_tf_checkpoint", "TensorFlow checkpoint",
    lambda path: path.with_name(path.name + ".index").is_file(), _read_checkpoint))
register_policy_format(_deepmimic_format(
    "deepmimic_npz", "converted policy folder (with manifest.json)", has_manifest,
    _read_converted))

"""The clip set of the thesis's user study (§6.2): ``python -m eemc study make``.

For each study emotion:

- ``reference``: Bandai mocap of that emotion (a walk where there is one),
  converted to humanoid3d (thesis §5.7.1).  The Bandai data does not ship with
  EEMC: pass its BVH folder (or converted DeepMimic JSON files) as
  ``data_dir``; without it only the test fixtures' clips are found, where the
  checkout has them, and emotions without a clip get no reference clip (the key
  says so).
- ``kinematic_direct`` / ``kinematic_ae``: the baseline (default the bundled
  neutral Bandai walk) edited to the emotion by the kinematic batch synthesizer
  with the Direct / AutoEncoder generator (thesis §4.3).
- ``physics_direct`` / ``physics_ae``: the policy character (a policy run
  file, default ``data/policies/deepmimic_walk.json``) simulated headless for
  the clip's length; its poses recorded at 30 Hz and edited one frame at a time
  by :class:`~eemc.synthesis.synthesizer.FrameSynthesizer` (per-frame mode,
  thesis §4.3.2), the recorded episode being the baseline ("recorded during
  its first playback", §5.5).  The edit is applied to the poses shown; it is
  not fed back into the policy's PD targets.

Every clip is rendered alone (green character, no reference beside it) to
``clips/clip_NN.mp4``; the numbering is a seeded shuffle, so names say nothing
of the clip.  ``key.json`` (keep it from participants) maps names to clip type
and emotion; ``identification_sheet.csv`` and ``agreement_sheet.csv`` are the
answer-sheet templates (formats in :mod:`eemc.study.sheets`);
``study_config.json`` records the settings.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from eemc.emotions import EMOTIONS, STYLE_EMOTIONS
from eemc.errors import InputError
from eemc.files import atomic_write
from eemc.motion import Motion
from eemc.study.sheets import (STUDY_EMOTIONS, ClipInfo, StudyKey, default_answer_options,
                               save_key, write_templates)

REPOSITORY = Path(__file__).resolve().parents[2]
DEFAULT_BASELINE = REPOSITORY / "data" / "motions" / "bandai_walk_neutral.json"
DEFAULT_POLICY = REPOSITORY / "data" / "policies" / "deepmimic_walk.json"
FALLBACK_REFERENCE_DIRS = (REPOSITORY / "data" / "motions", REPOSITORY / "tests" / "fixtures" / "bandai")
"""Searched for reference mocap when no data folder is given (where they exist)."""
METHOD_OF_TYPE = {"kinematic_direct": "direct", "kinematic_ae": "ae",
                  "physics_direct": "direct", "physics_ae": "ae"}


@dataclass(frozen=True)
class StudyConfig:
    """Settings of one clip set; saved as ``study_config.json`` beside it."""

    emotions: tuple[str, ...] = STUDY_EMOTIONS
    """Emotion names of :data:`eemc.emotions.EMOTIONS` (any case)."""
    seconds: float = 6.0
    """Length of each clip; a non-looping reference shorter than this plays once."""
    width: int = 480
    height: int = 360
    fps: float = 30.0
    video_format: str = "mp4"
    """"mp4" or "gif"."""
    seed: int = 0
    """Seed of the shuffled clip names and of the policy episode's start phase."""
    renderer: str = "tiny"
    physics: bool = True
    """Whether to make the policy-character clips."""
    intensity: float = 1.0

    def __post_init__(self) -> None:
        names = {name.lower(): name for name in EMOTIONS}
        canonical = []
        for emotion in self.emotions:
            name = names.get(str(emotion).strip().lower())
            if name is None:
                raise ValueError(f"unknown emotion {emotion!r}; expected names from "
                                 f"{', '.join(EMOTIONS)}")
            if name not in canonical:
                canonical.append(name)
        if not canonical:
            raise ValueError("a study needs at least one emotion")
        object.__setattr__(self, "emotions", tuple(canonical))
        if not (math.isfinite(self.seconds) and self.seconds > 0):
            raise ValueError(f"seconds must be positive, not {self.seconds}")
        if self.video_format not in ("mp4", "gif"):
            raise ValueError(f"video_format must be mp4 or gif, not {self.video_format!r}")
        if self.video_format == "mp4" and (self.width % 2 or self.height % 2):
            raise ValueError(f"MP4 needs an even width and height, not {self.width}x{self.height}")

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["emotions"] = list(self.emotions)
        return data


@dataclass(frozen=True)
class StudyResult:
    key: StudyKey
    key_path: Path
    clips_dir: Path
    templates: tuple[Path, Path]


# ----------------------------------------------------------- reference clips
def _styles_of(emotion: str) -> set[tuple[int, str]]:
    return {(dataset, style) for dataset, styles in STYLE_EMOTIONS.items()
            for style, name in styles.items() if name == emotion}


def _is_motion_json(path: Path) -> bool:
    """A DeepMimic motion file, not a Bandai label sidecar (which sits beside its BVH)."""
    try:
        with open(path, encoding="utf-8") as handle:
            return '"Frames"' in handle.read(4096)
    except (OSError, UnicodeDecodeError):
        return False


def find_reference_clips(emotions: tuple[str, ...], folders: list[Path]) -> dict[str, Path]:
    """Emotion -> the Bandai clip to show as its reference mocap.

    Files named like Bandai's (``dataset-N_content_style_NNN``), ``.bvh`` or
    converted ``.json``, searched recursively; per emotion a walk is preferred,
    then the lowest clip number, then a converted file over a BVH.
    """
    from eemc.dataset import parse_clip_name

    candidates: dict[str, list[tuple]] = {}
    for folder in folders:
        for path in sorted(folder.rglob("dataset-*")):
            suffix = path.suffix.lower()
            if suffix not in (".bvh", ".json") or (suffix == ".json" and not _is_motion_json(path)):
                continue
            try:
                clip = parse_clip_name(path)
            except InputError:
                continue
            if clip.emotion in emotions:
                rank = (clip.content != "walk", clip.content, clip.clip_id, suffix != ".json")
                candidates.setdefault(clip.emotion, []).append((rank, path))
    return {emotion: min(found)[1] for emotion, found in candidates.items()}


# ------------------------------------------------------------ physics clips
def stack_poses(poses: list[Motion], durations: np.ndarray) -> Motion:
    """One-frame motions in order -> one non-looping motion with ``durations`` (F,) s."""
    return Motion(frame_durations=np.asarray(durations, dtype=float),
                  root_positions=np.concatenate([p.root_positions for p in poses]),
                  root_rotations=np.concatenate([p.root_rotations for p in poses]),
                  joint_quaternions=np.concatenate([p.joint_quaternions for p in poses]),
                  hinge_angles=np.concatenate([p.hinge_angles for p in poses]), loop=False)


def edit_per_frame(recorded: Motion, target_pad, method: str, intensity: float = 1.0,
                   generator=None) -> Motion:
    """Edit a policy character's recorded poses one frame at a time (thesis §4.3.2).

    The recording is also the baseline (its features give the coefficients).
    Cross-fade time is 0: the clip shows the full edit from its first frame.
    """
    from eemc.synthesis.synthesizer import FrameSynthesizer, SynthesisConfig

    config = SynthesisConfig(crossfade_seconds=0.0)
    with FrameSynthesizer(recorded, config, generator=generator) as frames:
        frames.set_target(target_pad, method, intensity, now=0.0)
        times = recorded.frame_times
        poses = [frames.edit(recorded.slice(i, i + 1), float(times[i]))
                 for i in range(recorded.num_frames)]
    return stack_poses(poses, recorded.frame_durations)


def record_policy(run_file: Path, seconds: float, seed: int) -> tuple[Motion, str | None]:
    """The policy character's poses over ``seconds`` (30 Hz) and a note if it fell."""
    from eemc.sim.policy_run import play_policy

    result = play_policy(run_file, gui=False, seconds=seconds, seed=seed)
    note = None
    if result.summary.fell:
        note = (f"the policy character fell after {result.summary.survived_seconds:.1f} s "
                f"(seed {seed}); its clips are that long")
    return result.motion, note


# ----------------------------------------------------------------- the set
def make_study(out_dir: str | os.PathLike, config: StudyConfig = StudyConfig(), *,
               baseline: str | os.PathLike | None = None,
               data_dir: str | os.PathLike | None = None,
               policy: str | os.PathLike | None = None,
               generator=None, render: Callable | None = None,
               progress: Callable[[str], None] | None = None) -> StudyResult:
    """Make the clip set, key and templates in ``out_dir`` (see the module docstring).

    ``generator`` (pad, method) -> (25,) LMA features replaces the shipped
    generators (tests use a stub); ``render`` replaces
    :func:`eemc.render.render_motion` (same signature).

    Raises:
        InputError: an unknown emotion, a missing baseline, data folder or
            explicitly named policy, ``out_dir`` already holding a study, or
            missing generator models.
    """
    from eemc.emotions import pad_of
    from eemc.loading import load_any_motion
    from eemc.render import RenderConfig, render_motion
    from eemc.synthesis.synthesizer import SynthesisConfig, Synthesizer, check_intensity

    say = progress or (lambda message: None)
    render = render or render_motion
    out = Path(out_dir)
    if (out / "key.json").exists():
        raise InputError("already holds a study (key.json); choose another folder", out)
    intensity = check_intensity(config.intensity)
    baseline_path = Path(baseline) if baseline is not None else DEFAULT_BASELINE
    baseline_motion = load_any_motion(baseline_path)
    if data_dir is not None:
        if not Path(data_dir).is_dir():
            raise InputError("reference data folder not found", data_dir)
        folders = [Path(data_dir)]
    else:
        folders = [folder for folder in FALLBACK_REFERENCE_DIRS if folder.is_dir()]
    if policy is not None and not Path(policy).exists():
        raise InputError("policy run file not found", policy)
    render_config = RenderConfig(width=config.width, height=config.height, fps=config.fps,
                                 renderer=config.renderer, seconds=config.seconds)
    render_config.validate()
    notes: list[str] = []
    clips: list[tuple[str, str, Motion, str]] = []  # clip type, emotion, motion, source

    # Reference mocap.
    references = find_reference_clips(config.emotions, folders)
    for emotion in config.emotions:
        path = references.get(emotion)
        if path is None:
            styles = ", ".join(f"dataset {d} {s}" for d, s in sorted(_styles_of(emotion))) or "none"
            notes.append(f"no reference mocap of {emotion} (Bandai style: {styles}) under "
                         f"{', '.join(str(f) for f in folders) or '(no folder)'}; pass --data-dir "
                         "with the Bandai BVH files")
            continue
        say(f"reference {emotion}: {path}")
        clips.append(("reference", emotion, load_any_motion(path), str(path)))

    # Kinematic character.
    with Synthesizer(SynthesisConfig(), generator) as synthesizer:
        for emotion in config.emotions:
            for clip_type in ("kinematic_direct", "kinematic_ae"):
                method = METHOD_OF_TYPE[clip_type]
                say(f"{clip_type} {emotion}")
                edited = synthesizer.synthesize(baseline_motion, pad_of(emotion), method,
                                                intensity).motion
                clips.append((clip_type, emotion, edited,
                              f"{baseline_path} edited by the {method} generator"))

    # Physics (policy) character.
    if not config.physics:
        notes.append("physics clips skipped: turned off (--no-physics)")
    else:
        run_file = Path(policy) if policy is not None else DEFAULT_POLICY
        recorded = None
        if not run_file.exists():
            notes.append(f"physics clips skipped: no policy run file at {run_file}")
        else:
            try:
                say(f"policy episode: {run_file}")
                recorded, note = record_policy(run_file, config.seconds, config.seed)
                if note:
                    notes.append(note)
            except InputError as exc:
                if policy is not None:
                    raise
                notes.append(f"physics clips skipped: the policy could not run ({exc})")
        if recorded is not None:
            for emotion in config.emotions:
                for clip_type in ("physics_direct", "physics_ae"):
                    method = METHOD_OF_TYPE[clip_type]
                    say(f"{clip_type} {emotion}")
                    edited = edit_per_frame(recorded, pad_of(emotion), method, intensity, generator)
                    clips.append((clip_type, emotion, edited,
                                  f"policy {run_file} (seed {config.seed}) edited per frame by "
                                  f"the {method} generator"))

    # Shuffled neutral names, then render.
    order = np.random.default_rng(config.seed).permutation(len(clips))
    width = max(2, len(str(len(clips))))
    clips_dir = out / "clips"
    entries: dict[str, ClipInfo] = {}
    for number, index in enumerate(order, start=1):
        clip_type, emotion, motion, source = clips[index]
        name = f"clip_{number:0{width}d}"
        file = f"{name}.{config.video_format}"
        seconds = config.seconds if motion.loop else min(config.seconds, motion.duration)
        say(f"render {file}")
        render(motion, clips_dir / file, dataclasses.replace(render_config, seconds=seconds))
        entries[name] = ClipInfo(name, file, clip_type, emotion, source)

    key = StudyKey(emotions=config.emotions, answer_options=default_answer_options(config.emotions),
                   clips=entries, seed=config.seed, notes=tuple(notes))
    key_path = out / "key.json"
    templates = write_templates(out, key)
    with atomic_write(out / "study_config.json") as handle:
        json.dump({**config.to_dict(), "baseline": str(baseline_path),
                   "data_dirs": [str(f) for f in folders],
                   "policy": None if not config.physics else str(policy or DEFAULT_POLICY)},
                  handle, indent=2)
        handle.write("\n")
    save_key(key, key_path)  # last: a folder with key.json holds a complete study
    return StudyResult(key, key_path, clips_dir, templates)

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
- ``kinematic_style``: the same baseline edited by the learned style layers
  (``--method style``, the application's default; ``docs/style.md``).
- ``physics_direct`` / ``physics_ae``: the policy character (a policy run
  file, default ``data/policies/deepmimic_walk.json``) simulated headless for
  the clip's length with the emotion physically simulated: per-frame synthesis
  edits the PD targets the joint controllers pull towards
  (:func:`eemc.sim.policy_run.play_policy_emotion`, the same path as
  ``python -m eemc play RUN.json --emotion NAME``), its poses recorded at 30 Hz.
  Where the character would fall at the requested intensity, the episode is
  rewound at a lower one and the key's notes say which intensity was used.
- ``emotion_policy``: for each emotion with a policy trained on it (the
  ``emotion_policies`` of a run file, default ``data/policies/walk.json``), that
  policy simulated unedited, as ``python -m eemc play RUN.json --emotion NAME`` plays
  it; the key's notes name the emotions without one.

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
DEFAULT_EMOTION_POLICIES = REPOSITORY / "data" / "policies" / "walk.json"
"""The run file whose ``emotion_policies`` give the ``emotion_policy`` clips by default."""
METHOD_OF_TYPE = {"kinematic_direct": "direct", "kinematic_ae": "ae", "kinematic_style": "style",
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
    """Whether to make the policy-character clips (the emotion policies' too)."""
    emotion_policies: str | None = None
    """The run file whose ``emotion_policies`` give the ``emotion_policy`` clips (None:
    :data:`DEFAULT_EMOTION_POLICIES`)."""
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
def simulate_emotion(run_file: Path, emotion: str, method: str, intensity: float,
                     seconds: float, seed: int, generator=None) -> tuple[Motion, str | None]:
    """The policy character performing ``emotion`` (PD targets edited) for ``seconds``,
    recorded at 30 Hz, and a note when the intensity had to be lowered or it fell."""
    from eemc.emotions import pad_of
    from eemc.sim.policy_run import play_policy_emotion

    episode = play_policy_emotion(run_file, pad_of(emotion), gui=False, seconds=seconds,
                                  seed=seed, method=method, intensity=intensity,
                                  generator=generator)
    summary = episode.result.summary
    notes = []
    if episode.intensity_reduced:
        notes.append(f"intensity lowered from {episode.requested_intensity:g} to "
                     f"{episode.intensity:g} so that the character does not fall")
    if summary.fell:
        notes.append(f"the character fell after {summary.survived_seconds:.1f} s; the clip is "
                     "that long")
    note = (f"{run_file.name} {emotion} ({method}): " + "; ".join(notes)) if notes else None
    return episode.result.motion, note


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
    from eemc.loading import load_any_motion
    from eemc.render import RenderConfig, render_motion
    from eemc.synthesis.config import check_intensity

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

    clips = (_reference_clips(config.emotions, folders, say, notes)
             + _kinematic_clips(config.emotions, baseline_motion, baseline_path, intensity,
                                generator, say)
             + _physics_clips(config, policy, intensity, generator, say, notes))
    clips_dir = out / "clips"
    entries = _render_clips(clips, clips_dir, config, render_config, render, say)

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


Clip = tuple[str, str, Motion, str]
"""A clip before rendering: clip type, emotion, motion, where it came from."""


def _reference_clips(emotions, folders: list[Path], say: Callable[[str], None],
                     notes: list[str]) -> list[Clip]:
    """The Bandai mocap of each emotion (a note for each one not found)."""
    from eemc.loading import load_any_motion

    clips = []
    references = find_reference_clips(emotions, folders)
    for emotion in emotions:
        path = references.get(emotion)
        if path is None:
            styles = ", ".join(f"dataset {d} {s}" for d, s in sorted(_styles_of(emotion))) or "none"
            notes.append(f"no reference mocap of {emotion} (Bandai style: {styles}) under "
                         f"{', '.join(str(f) for f in folders) or '(no folder)'}; pass --data-dir "
                         "with the Bandai BVH files")
            continue
        say(f"reference {emotion}: {path}")
        clips.append(("reference", emotion, load_any_motion(path), str(path)))
    return clips


def _kinematic_clips(emotions, baseline_motion: Motion, baseline_path: Path, intensity: float,
                     generator, say: Callable[[str], None]) -> list[Clip]:
    """The kinematic character: the baseline edited by each generator to each emotion."""
    from eemc.emotions import pad_of
    from eemc.synthesis.config import SynthesisConfig
    from eemc.synthesis.synthesizer import Synthesizer

    clips = []
    with Synthesizer(SynthesisConfig(), generator) as synthesizer:
        for emotion in emotions:
            for clip_type in ("kinematic_direct", "kinematic_ae", "kinematic_style"):
                method = METHOD_OF_TYPE[clip_type]
                say(f"{clip_type} {emotion}")
                edited = synthesizer.synthesize(baseline_motion, pad_of(emotion), method,
                                                intensity).motion
                clips.append((clip_type, emotion, edited,
                              f"{baseline_path} edited by the {method} "
                              + ("method" if method == "style" else "generator")))
    return clips


def _physics_clips(config: StudyConfig, policy, intensity: float, generator,
                   say: Callable[[str], None], notes: list[str]) -> list[Clip]:
    """The physics (policy) character's clips; none, with a note, when they are turned off,
    the default policy is missing or cannot run (an explicitly named one that cannot run
    raises InputError)."""
    if not config.physics:
        notes.append("physics clips skipped: turned off (--no-physics)")
        return []
    run_file = Path(policy) if policy is not None else DEFAULT_POLICY
    if not run_file.exists():
        notes.append(f"physics clips skipped: no policy run file at {run_file}")
        return []
    clips = []
    try:
        for emotion in config.emotions:
            for clip_type in ("physics_direct", "physics_ae"):
                method = METHOD_OF_TYPE[clip_type]
                say(f"{clip_type} {emotion}: {run_file}")
                motion, note = simulate_emotion(run_file, emotion, method, intensity,
                                                config.seconds, config.seed, generator)
                if note:
                    notes.append(note)
                clips.append((clip_type, emotion, motion,
                              f"policy {run_file} (seed {config.seed}), PD targets edited "
                              f"per frame by the {method} generator"))
    except InputError as exc:
        if policy is not None:
            raise
        notes.append(f"physics clips skipped: the policy could not run ({exc})")
        return []
    return clips + _emotion_policy_clips(config, say, notes)


def _emotion_policy_clips(config: StudyConfig, say: Callable[[str], None],
                          notes: list[str]) -> list[Clip]:
    """The ``emotion_policy`` clips: each study emotion's policy in
    ``config.emotion_policies``'s run file, unedited (a note for each one it lacks)."""
    from eemc.sim.policy_run import load_run_file, play_policy

    run_file = Path(config.emotion_policies or DEFAULT_EMOTION_POLICIES)
    if not run_file.exists():
        if config.emotion_policies is not None:
            raise InputError("emotion-policy run file not found", run_file)
        notes.append(f"emotion-policy clips skipped: no run file at {run_file}")
        return []
    run = load_run_file(run_file)
    clips = []
    for emotion in config.emotions:
        path = run.emotion_policy(emotion)
        if path is None:
            notes.append(f"no emotion policy of {emotion} in {run_file}")
            continue
        say(f"emotion_policy {emotion}: {path}")
        result = play_policy(path, gui=False, seconds=config.seconds, seed=config.seed)
        if result.summary.fell:
            notes.append(f"{path.name} ({emotion}): the character fell after "
                         f"{result.summary.survived_seconds:.1f} s; the clip is that long")
        clips.append(("emotion_policy", emotion, result.motion,
                      f"policy {path} (seed {config.seed}), trained on {emotion}, unedited"))
    return clips


def _render_clips(clips: list[Clip], clips_dir: Path, config: StudyConfig, render_config,
                  render: Callable, say: Callable[[str], None]) -> dict[str, ClipInfo]:
    """Render the clips under shuffled neutral names (``clip_01`` ...) into ``clips_dir``."""
    order = np.random.default_rng(config.seed).permutation(len(clips))
    width = max(2, len(str(len(clips))))
    entries: dict[str, ClipInfo] = {}
    for number, index in enumerate(order, start=1):
        clip_type, emotion, motion, source = clips[index]
        name = f"clip_{number:0{width}d}"
        file = f"{name}.{config.video_format}"
        seconds = config.seconds if motion.loop else min(config.seconds, motion.duration)
        say(f"render {file}")
        render(motion, clips_dir / file, dataclasses.replace(render_config, seconds=seconds))
        entries[name] = ClipInfo(name, file, clip_type, emotion, source)
    return entries


"""Answer keys and answer sheets of a user study (thesis §6.2).

Clip types (thesis §6.2, Fig. 6.3): :data:`CLIP_TYPES`.

Key (``key.json``, written by ``study make``; kept away from participants)::

    {
      "format": "eemc-study-key", "version": 1,
      "seed": 0,
      "emotions": ["Sad", "Confident", ...],          # the emotions shown
      "answer_options": ["Sad", ..., "Neutral"],     # the identification list
      "likert": [1, 5],                              # agreement scale
      "clips": {
        "clip_07": {"file": "clip_07.mp4", "clip_type": "reference",
                    "emotion": "Sad", "source": "..."},
        ...
      }
    }

Answer sheet (CSV, long format: one answer a row; extra columns are ignored)::

    participant,clip,task,answer
    P01,clip_07,identification,Sad
    P01,clip_07,agreement,4

- ``participant``: any non-empty identifier.
- ``clip``: the neutral clip name (``clip_07``) or its file name (``clip_07.mp4``).
- ``task``: ``identification`` (pick one emotion from ``answer_options``; any
  case) or ``agreement`` (primed with the clip's emotion: a whole number on the
  Likert scale, 1 = completely disagree, 5 = completely agree).
- ``answer``: empty means unanswered; such rows are counted and skipped.

The two templates ``study make`` writes (``identification_sheet.csv``,
``agreement_sheet.csv``) are this format with ``participant`` and ``answer``
left empty, plus a ``prompt`` column for the form (the analysis ignores it).
"""
from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from eemc.emotions import USER_TEST_EMOTIONS
from eemc.errors import InputError
from eemc.files import atomic_write

CLIP_TYPES: tuple[str, ...] = ("reference", "kinematic_direct", "kinematic_ae",
                               "kinematic_style", "physics_direct", "physics_ae",
                               "emotion_policy")
"""Reference mocap; Direct or AutoEncoder generator on the kinematic or the policy
(physics) character (thesis §6.2, Fig. 6.3 a-e); beyond the thesis, the learned style
method on the kinematic character and a policy trained on the emotion (its run file's
``emotion_policies``)."""
CLIP_TYPE_LABELS: dict[str, str] = {
    "reference": "Reference mocap",
    "kinematic_direct": "Direct (kinematic)",
    "kinematic_ae": "AutoEncoder (kinematic)",
    "kinematic_style": "Style layers (kinematic)",
    "physics_direct": "Direct (policy)",
    "physics_ae": "AutoEncoder (policy)",
    "emotion_policy": "Emotion policy (physics)",
}
STUDY_EMOTIONS: tuple[str, ...] = USER_TEST_EMOTIONS
"""The emotions of the thesis's study (§6.2)."""
TASKS: tuple[str, ...] = ("identification", "agreement")
KEY_FORMAT = "eemc-study-key"
KEY_VERSION = 1
LIKERT = (1, 5)
SHEET_COLUMNS: tuple[str, ...] = ("participant", "clip", "task", "answer")


@dataclass(frozen=True)
class ClipInfo:
    """What the key says of one clip."""

    clip: str
    """Neutral name, e.g. ``clip_07``."""
    file: str
    clip_type: str
    emotion: str
    source: str = ""
    """Where the clip came from (mocap file, baseline and method); for the researcher."""


@dataclass(frozen=True)
class StudyKey:
    emotions: tuple[str, ...]
    answer_options: tuple[str, ...]
    clips: dict[str, ClipInfo]
    seed: int | None = None
    likert: tuple[int, int] = LIKERT
    notes: tuple[str, ...] = ()
    """Free text for the researcher, e.g. why the physics clips were skipped."""

    @property
    def clip_types(self) -> tuple[str, ...]:
        """The clip types present, in :data:`CLIP_TYPES` order."""
        present = {info.clip_type for info in self.clips.values()}
        return tuple(t for t in CLIP_TYPES if t in present)

    def to_json(self) -> dict:
        return {
            "format": KEY_FORMAT, "version": KEY_VERSION, "seed": self.seed,
            "emotions": list(self.emotions), "answer_options": list(self.answer_options),
            "likert": list(self.likert), "notes": list(self.notes),
            "clips": {name: {"file": c.file, "clip_type": c.clip_type, "emotion": c.emotion,
                             "source": c.source}
                      for name, c in sorted(self.clips.items())},
        }


def default_answer_options(emotions: Sequence[str]) -> tuple[str, ...]:
    """The identification list: the study's emotions and "Neutral" (thesis §6.2.1:
    participants could answer that a clip looked neutral)."""
    return tuple(emotions) + (() if "Neutral" in emotions else ("Neutral",))


def save_key(key: StudyKey, path: str | os.PathLike) -> None:
    with atomic_write(path) as handle:
        json.dump(key.to_json(), handle, indent=2)
        handle.write("\n")


def load_key(path: str | os.PathLike) -> StudyKey:
    """Read and check a key file.

    Raises:
        InputError: a missing or malformed file, an unknown clip type, a clip
            whose emotion is not one of the study's.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("key file not found", path) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a readable JSON key file ({exc})", path) from None
    if not isinstance(data, dict) or data.get("format") != KEY_FORMAT:
        raise InputError(f"not a study key (expected \"format\": \"{KEY_FORMAT}\")", path)
    if data.get("version") != KEY_VERSION:
        raise InputError(f"unsupported key version {data.get('version')!r}; this EEMC reads "
                         f"version {KEY_VERSION}", path)
    try:
        emotions = tuple(str(e) for e in data["emotions"])
        options = tuple(str(e) for e in data.get("answer_options") or default_answer_options(emotions))
        likert = tuple(int(v) for v in data.get("likert", LIKERT))
        clips_obj = data["clips"]
        if not isinstance(clips_obj, dict) or not clips_obj:
            raise InputError("\"clips\" must be a non-empty object", path)
        clips = {}
        for name, entry in clips_obj.items():
            info = ClipInfo(clip=str(name), file=str(entry.get("file", name)),
                            clip_type=str(entry["clip_type"]), emotion=str(entry["emotion"]),
                            source=str(entry.get("source", "")))
            if info.clip_type not in CLIP_TYPES:
                raise InputError(f"clip {name}: unknown clip type {info.clip_type!r}; expected "
                                 f"one of {', '.join(CLIP_TYPES)}", path)
            if info.emotion not in emotions:
                raise InputError(f"clip {name}: emotion {info.emotion!r} is not one of the "
                                 f"key's emotions", path)
            clips[info.clip] = info
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"malformed key file ({type(exc).__name__}: {exc})", path) from None
    if len(likert) != 2 or likert[0] >= likert[1]:
        raise InputError(f"\"likert\" must be [lowest, highest], not {data.get('likert')}", path)
    if not set(emotions) <= set(options):
        raise InputError("every study emotion must be one of the answer options", path)
    return StudyKey(emotions=emotions, answer_options=options, clips=clips,
                    seed=data.get("seed"), likert=likert,
                    notes=tuple(str(n) for n in data.get("notes", ())))


@dataclass(frozen=True)
class Answer:
    participant: str
    clip: str
    task: str
    value: str | int
    """The chosen emotion (canonical spelling) or the Likert score."""


@dataclass(frozen=True)
class AnswerSheet:
    answers: tuple[Answer, ...]
    num_unanswered: int

    def of_task(self, task: str) -> list[Answer]:
        return [a for a in self.answers if a.task == task]


def load_answers(path: str | os.PathLike, key: StudyKey) -> AnswerSheet:
    """Read a long-format answer sheet (see the module docstring) against its key.

    Raises:
        InputError: a missing column, an unknown clip or task, an answer not in
            the options or off the Likert scale, or the same participant
            answering the same clip and task twice; the message names the row.
    """
    path = Path(path)
    by_file = {Path(info.file).name: name for name, info in key.clips.items()}
    options = {option.lower(): option for option in key.answer_options}
    low, high = key.likert
    try:
        handle = open(path, newline="", encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError("answer sheet not found", path) from None
    except OSError as exc:
        raise InputError(f"cannot read the answer sheet ({exc})", path) from None
    answers: list[Answer] = []
    seen: set[tuple[str, str, str]] = set()
    unanswered = 0
    with handle:
        reader = csv.DictReader(handle)
        try:                                   # the header is read here
            fields = [f.strip().lower() for f in (reader.fieldnames or [])]
        except csv.Error as exc:
            raise InputError(f"malformed CSV ({exc})", path) from None
        except UnicodeDecodeError:
            raise InputError("not a UTF-8 text file", path) from None
        missing = [c for c in SHEET_COLUMNS if c not in fields]
        if missing:
            raise InputError(f"missing column(s) {', '.join(missing)}; an answer sheet has "
                             f"columns {', '.join(SHEET_COLUMNS)}", path)
        reader.fieldnames = fields
        try:
            for line, row in enumerate(reader, start=2):
                where = f"row {line}"
                participant = (row.get("participant") or "").strip()
                clip = (row.get("clip") or "").strip()
                task = (row.get("task") or "").strip().lower()
                text = (row.get("answer") or "").strip()
                if not text:
                    unanswered += 1
                    continue
                if not participant:
                    raise InputError(f"{where}: an answer without a participant", path)
                name = clip if clip in key.clips else by_file.get(clip)
                if name is None:
                    raise InputError(f"{where}: clip {clip!r} is not in the key", path)
                if task not in TASKS:
                    raise InputError(f"{where}: unknown task {task!r}; expected "
                                     f"{' or '.join(TASKS)}", path)
                if task == "identification":
                    value: str | int | None = options.get(text.lower())
                    if value is None:
                        raise InputError(f"{where}: answer {text!r} is not one of "
                                         f"{', '.join(key.answer_options)}", path)
                else:
                    try:
                        number = float(text)
                    except ValueError:
                        number = math.nan
                    if not (number.is_integer() and low <= number <= high):
                        raise InputError(f"{where}: agreement {text!r} must be a whole number "
                                         f"from {low} to {high}", path)
                    value = int(number)
                ident = (participant, name, task)
                if ident in seen:
                    raise InputError(f"{where}: participant {participant} answered {name} "
                                     f"({task}) twice", path)
                seen.add(ident)
                answers.append(Answer(participant, name, task, value))
        except csv.Error as exc:
            raise InputError(f"malformed CSV ({exc})", path) from None
        except UnicodeDecodeError:
            raise InputError("not a UTF-8 text file", path) from None
    if not answers:
        raise InputError("the answer sheet has no answers", path)
    return AnswerSheet(tuple(answers), unanswered)


def write_answers(path: str | os.PathLike, answers: Sequence[Answer]) -> None:
    """Write answers in the sheet format (used for synthetic sheets and tests)."""
    with atomic_write(path, newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(SHEET_COLUMNS)
        for a in answers:
            writer.writerow([a.participant, a.clip, a.task, a.value])


def write_templates(folder: str | os.PathLike, key: StudyKey, order: Sequence[str] | None = None
                    ) -> tuple[Path, Path]:
    """The identification and primed-agreement sheets for participants to fill in.

    Rows follow ``order`` (clip names; default sorted by name, which is the
    shuffled order).  The ``prompt`` column is the question the form shows.
    """
    folder = Path(folder)
    names = list(order) if order is not None else sorted(key.clips)
    options = " / ".join(key.answer_options)
    low, high = key.likert
    paths = (folder / "identification_sheet.csv", folder / "agreement_sheet.csv")
    for path, task in zip(paths, TASKS):
        with atomic_write(path, newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(SHEET_COLUMNS + ("prompt",))
            for name in names:
                info = key.clips[name]
                if task == "identification":
                    prompt = f"Which emotion is the character expressing? ({options})"
                else:
                    prompt = (f"The character is feeling {info.emotion}. How much do you agree? "
                              f"({low} = completely disagree ... {high} = completely agree)")
                writer.writerow(["", info.file, task, "", prompt])
    return paths

"""Emotions as PAD coordinates (thesis §2.6, Table 5.1, §5.7.2).

PAD = (Pleasure, Arousal, Dominance), each in [-1, 1].

- :data:`EMOTIONS`: the 14 training emotions of thesis Table 5.1 and their PAD.
- :data:`STYLE_EMOTIONS`: Bandai dataset style -> emotion, per sub-dataset
  (``/work/shared/datasets/bandai/README.md`` repeats Table 5.1 with the
  dataset's own style names).  Styles feminine, childish, chimpira and musical
  have no emotion: :func:`emotion_of_style` returns None for them.
- :data:`PRESETS`: the ten emotions the user interface names (§5.7.2);
  :func:`preset_emotion` finds one by name, in any case.
- :data:`USER_TEST_EMOTIONS`: the six emotions of the thesis's user test (§6).
- :func:`closest_emotion`: the preset with the smallest sum of squared errors
  (SSE) to a PAD point, with the interface's colour: green for SSE < 0.03,
  yellow for SSE < 0.05, red otherwise.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from eemc.errors import InputError

EMOTIONS: dict[str, tuple[float, float, float]] = {
    "Neutral": (0.05, -0.05, 0.0),
    "Tired": (0.1, -0.7, -0.2),
    "Tired 2": (-0.1, -0.75, -0.15),
    "Exhausted": (-0.1, -0.6, -0.15),
    "Angry": (-0.5, 0.8, 0.9),
    "Happy": (0.8, 0.5, 0.15),
    "Happy 2": (0.6, 0.4, 0.1),
    "Sad": (-0.6, -0.4, -0.3),
    "Proud": (0.4, 0.2, 0.35),
    "Confident": (0.3, 0.3, 0.9),
    "Confident 2": (0.25, 0.15, 0.4),
    "Confident 3": (0.3, 0.4, 0.6),
    "Afraid": (-0.6, 0.7, -0.8),
    "Active": (0.1, 0.6, 0.4),
}
"""Emotion name -> PAD, thesis Table 5.1 (the training labels)."""

THESIS_SAMPLE_COUNTS: dict[str, int] = {
    "Neutral": 28324, "Tired": 1749, "Tired 2": 28457, "Exhausted": 31651, "Angry": 1371,
    "Happy": 1531, "Happy 2": 25939, "Sad": 2406, "Proud": 2174, "Confident": 1430,
    "Confident 2": 1239, "Confident 3": 26089, "Afraid": 2200, "Active": 28564,
}
"""Feature sets per emotion reported in thesis Table 5.1 (78551 in all, §5.1).

The column does not add up to 78551 (it sums to 183124); it is kept only to
compare our dataset's proportions with the thesis's."""

STYLE_EMOTIONS: dict[int, dict[str, str | None]] = {
    1: {
        "normal": "Neutral", "tired": "Tired", "old": "Exhausted", "angry": "Angry",
        "happy": "Happy", "sad": "Sad", "proud": "Proud", "giant": "Confident",
        "masculinity": "Confident 2", "not-confident": "Afraid", "active": "Active",
        "feminine": None, "childish": None, "chimpira": None, "musical": None,
    },
    2: {
        "normal": "Neutral", "exhausted": "Tired 2", "elderly": "Exhausted",
        "youthful": "Happy 2", "masculine": "Confident 3", "active": "Active",
        "feminine": None,
    },
}
"""Bandai sub-dataset (1 or 2) -> style name -> emotion, or None for unlabelled styles."""

PRESET_NAMES: tuple[str, ...] = (
    "Neutral", "Tired", "Exhausted", "Angry", "Happy", "Sad", "Proud", "Confident",
    "Afraid", "Active")
PRESETS: dict[str, tuple[float, float, float]] = {name: EMOTIONS[name] for name in PRESET_NAMES}
"""The ten emotions the user interface offers and names (thesis §5.7.2), PAD from Table 5.1."""

USER_TEST_EMOTIONS: tuple[str, ...] = ("Sad", "Confident", "Tired", "Afraid", "Angry", "Happy")
"""The emotions of the thesis's user test (§6), in its order."""

GREEN_BELOW = 0.03
YELLOW_BELOW = 0.05


class ClosestEmotion(NamedTuple):
    name: str
    distance: float
    """Sum of squared errors (SSE) between the point and the emotion's PAD."""
    colour: str
    """"green" (distance < 0.03), "yellow" (< 0.05) or "red"."""

    @property
    def sse(self) -> float:
        return self.distance


def emotion_of_style(dataset: int, style: str) -> str | None:
    """The emotion of a Bandai style, or None for a style without one.

    Raises:
        KeyError: an unknown dataset or style (not a Bandai style at all).
    """
    return STYLE_EMOTIONS[dataset][style]


def pad_of(emotion: str) -> tuple[float, float, float]:
    """PAD of an emotion in :data:`EMOTIONS`."""
    return EMOTIONS[emotion]


def preset_emotion(name: str) -> tuple[str, tuple[float, float, float]]:
    """A preset emotion (:data:`PRESETS`) by name, case-insensitive: (name, pad).

    Raises:
        InputError: not one of the ten presets.
    """
    by_key = {preset.lower(): preset for preset in PRESETS}
    preset = by_key.get(str(name).strip().lower())
    if preset is None:
        raise InputError(f"unknown emotion {name!r}; expected one of {', '.join(PRESETS)}")
    return preset, PRESETS[preset]


def sse_colour(sse: float) -> str:
    """The interface colour of a closest-emotion error (§5.7.2)."""
    if sse < GREEN_BELOW:
        return "green"
    if sse < YELLOW_BELOW:
        return "yellow"
    return "red"


def closest_emotion(pad, presets: dict[str, tuple[float, float, float]] = PRESETS
                    ) -> ClosestEmotion:
    """The preset closest to a PAD point by sum of squared errors (thesis §5.7.2).

    ``pad`` is any 3 finite numbers: predictions may stray a little outside
    [-1, 1], so the range is not checked here.  Ties go to the earlier preset.
    """
    point = np.asarray(pad, dtype=float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise ValueError(f"a PAD point must be 3 finite numbers, not {pad!r}")
    names = list(presets)
    table = np.array([presets[name] for name in names], dtype=float)
    errors = np.sum((table - point) ** 2, axis=1)
    best = int(np.argmin(errors))
    sse = float(errors[best])
    return ClosestEmotion(names[best], sse, sse_colour(sse))


def _check_tables() -> None:
    for name, pad in EMOTIONS.items():
        if len(pad) != 3 or not all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in pad):
            raise ValueError(f"bad PAD for {name}: {pad}")
    for styles in STYLE_EMOTIONS.values():
        for emotion in styles.values():
            if emotion is not None and emotion not in EMOTIONS:
                raise ValueError(f"unknown emotion {emotion}")


_check_tables()

"""Synthetic answer sheets with a known effect, for testing the analysis and for
trying the kit before running a study.

Each simulated participant answers every clip of the key:

- identification: the intended emotion with probability
  ``identification_accuracy[clip_type]``, otherwise an option drawn uniformly
  from all the others;
- agreement: ``round(mean[clip_type] + participant offset + noise)`` clipped to
  the Likert scale, noise ~ N(0, ``agreement_noise``), offset ~ N(0, 0.5) (people
  differ in how generous they are; the Friedman and Wilcoxon tests block on it).

With every clip type given the same accuracy and mean there is no effect.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from eemc.study.sheets import Answer, StudyKey


def synthetic_answers(key: StudyKey, *, num_participants: int = 40,
                      identification_accuracy: Mapping[str, float] | float | None = None,
                      agreement_mean: Mapping[str, float] | float = 3.0,
                      agreement_noise: float = 0.8, seed: int = 0) -> list[Answer]:
    """Answers of ``num_participants`` simulated participants to both tasks.

    ``identification_accuracy`` defaults to chance (1 / number of options);
    a float applies to every clip type, a mapping gives each its own.
    """
    rng = np.random.default_rng(seed)
    options = list(key.answer_options)
    chance = 1.0 / len(options)

    def per_type(value, default):
        if value is None:
            value = default
        return (lambda t: float(value[t])) if isinstance(value, Mapping) else (lambda t: float(value))

    accuracy = per_type(identification_accuracy, chance)
    mean = per_type(agreement_mean, 3.0)
    low, high = key.likert
    answers: list[Answer] = []
    names = sorted(key.clips)
    for index in range(num_participants):
        participant = f"P{index + 1:02d}"
        generosity = rng.normal(0.0, 0.5)
        for name in names:
            info = key.clips[name]
            if rng.random() < accuracy(info.clip_type):
                choice = info.emotion
            else:
                others = [o for o in options if o != info.emotion]
                choice = others[int(rng.integers(len(others)))]
            answers.append(Answer(participant, name, "identification", choice))
            score = mean(info.clip_type) + generosity + rng.normal(0.0, agreement_noise)
            answers.append(Answer(participant, name, "agreement",
                                  int(np.clip(np.rint(score), low, high))))
    return answers

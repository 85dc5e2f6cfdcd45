"""A PAD-conditioned policy: one network for several emotion references (issue 21's moonshot).

The observation of a conditioned environment is the usual 197 numbers followed by the
target PAD (3 numbers, each in [-1, 1]).  For training, ``env_args.references`` lists the
references, each a motion and its PAD::

    "references": [{"motion": "data/motions/emotions/humanoid3d_walk_sad.txt", "emotion": "Sad"},
                   {"motion": "data/motions/emotions/humanoid3d_walk_tired.txt",
                    "pad": [0.1, -0.7, -0.2]}, ...]

(``emotion`` names a preset of Table 5.1, whose PAD is used; ``pad`` gives one).  Every
episode draws one reference uniformly (``reset(options={"reference": i})`` picks one), and
the policy sees which by its PAD; the importance sampler's start-phase weights are shared
by the references (phases, not seconds: each reference's cycle has its own length).  Playing, a run file gives one reference and its PAD
(``env_args``: ``motion_file`` and ``pad``), so the same checkpoint plays each emotion.

A conditioned run warm-starts from an unconditioned checkpoint (``--init``) by growing the
networks' inputs (:func:`grown_inputs`): the first layer's weights for the three new
inputs start at zero, so the grown policy acts exactly as the one it started from until
training teaches it to read the PAD; the observation normaliser passes the PAD through
unscaled (mean 0, standard deviation 1: it is already in [-1, 1]).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from eemc.emotions import PRESETS, preset_emotion
from eemc.errors import InputError

CONDITION_SIZE = 3
"""Numbers appended to a conditioned observation: pleasure, arousal, dominance."""


def checked_pad(value) -> np.ndarray:
    """(3,) float PAD from three numbers in [-1, 1]; InputError otherwise."""
    try:
        pad = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"pad must be three numbers in [-1, 1], got {value!r}") from None
    if pad.shape != (CONDITION_SIZE,) or not all(math.isfinite(v) and -1.0 <= v <= 1.0
                                                 for v in pad.tolist()):
        raise InputError(f"pad must be three numbers in [-1, 1], got {value!r}")
    return pad


def reference_entries(references) -> list[tuple[str, np.ndarray]]:
    """[(motion, pad (3,))] from ``env_args.references`` (module docstring).

    Raises:
        InputError: not a non-empty list of mappings each with a motion and one of pad or
            emotion, an unknown emotion, a PAD out of range.
    """
    if isinstance(references, (str, bytes)) or not isinstance(references, Sequence) or not references:
        raise InputError("references must be a non-empty list of {motion, pad or emotion}")
    entries = []
    for number, entry in enumerate(references):
        if not isinstance(entry, Mapping) or "motion" not in entry:
            raise InputError(f"reference {number} must be a mapping with a motion, got {entry!r}")
        unknown = sorted(set(entry) - {"motion", "pad", "emotion"})
        if unknown:
            raise InputError(f"reference {number} has unknown keys {', '.join(unknown)}")
        if ("pad" in entry) == ("emotion" in entry):
            raise InputError(f"reference {number} needs one of pad and emotion")
        pad = (checked_pad(entry["pad"]) if "pad" in entry
               else np.array(PRESETS[preset_emotion(entry["emotion"])[0]], dtype=float))
        entries.append((entry["motion"], pad))
    return entries


def grown_inputs(weights: list[np.ndarray], extra: int) -> list[np.ndarray]:
    """Keras dense-network weights (kernel (in, out), bias, ...) with ``extra`` more inputs
    whose first-layer weights are zero: the network's outputs do not change."""
    kernel = np.asarray(weights[0])
    grown = np.concatenate([kernel, np.zeros((extra, kernel.shape[1]), dtype=kernel.dtype)])
    return [grown] + [np.asarray(w) for w in weights[1:]]


def grown_normalizer_state(state: Mapping[str, np.ndarray], extra: int) -> dict[str, np.ndarray]:
    """A running normaliser's saved state (``mean``, ``var`` (size,), the rest scalars or
    the skipped indices) with ``extra`` more inputs passed through: mean 0, variance 1."""
    grown = dict(state)
    grown["mean"] = np.concatenate([np.asarray(state["mean"], dtype=float), np.zeros(extra)])
    grown["var"] = np.concatenate([np.asarray(state["var"], dtype=float), np.ones(extra)])
    return grown

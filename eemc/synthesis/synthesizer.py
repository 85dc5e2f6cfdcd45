"""The motion synthesizer: a baseline motion and a target emotion in, the same motion
performed with that emotion out (thesis §4.3.2-4.3.3, §5.5-5.6, Fig. 4.5).

Pipeline of one request (:meth:`Synthesizer.synthesize`, kinematic batch mode)::

    baseline LMA feature sets (recorded once per baseline, eemc.lma)
    target PAD --generator--> 25 LMA features                    (thesis §4.3.1)
    Powell on the Effort features -> tempo k and stride s         (pace.py)
    Eq. 4.1 by Powell -> rule coefficients c1 ... c6, against the
        baseline's features as they will be after k and s         (coefficients.py)
    rules g1-g6 on every keyframe, in its heading frame           (rules.py)
    PyBullet IK of all keyframes as one batch, then neck tilt     (ik.py)
    edit offsets interpolated (slerp) to the frames in between    (thesis §4.3.2)
    intensity: offsets scaled towards the baseline                (thesis §7.2)
    stride: root s times as far along the same route, steps wider (pace.py)
    feet: each ankle put on its rule target in every frame        (feet.py)
    tempo: the whole edit played k times as fast                  (pace.py)

In-between frames get the *offsets* of their neighbouring keyframes (the
rotation taking the baseline joint to the edited one, and the root's move),
not the keyframes' absolute poses, so they keep the baseline's own detail.

Per-frame mode (:class:`~eemc.synthesis.frame_synthesizer.FrameSynthesizer`) runs the
same rules and IK on one pose at a time, for characters whose poses come from a policy,
and cross-fades between targets.  :func:`~eemc.synthesis.frame_synthesizer.crossfade`
does the same between two edited clips of one baseline in kinematic mode.

The pieces live in modules of their own: settings and input checks in
:mod:`~eemc.synthesis.config`, the generator and the pace and coefficient fit in
:mod:`~eemc.synthesis.lma_target`, the baseline's analysis in
:mod:`~eemc.synthesis.baseline`, edit offsets and the feet in
:mod:`~eemc.synthesis.pose_offsets`, the style method's edit in
:mod:`~eemc.synthesis.style_edit`; this module holds the batch :class:`Synthesizer` and
its :class:`SynthesisResult`.

Glossary: F frames, K keyframes; heading frame as in :mod:`eemc.rotations`;
``pad`` (3,) Pleasure, Arousal, Dominance in [-1, 1]; ``intensity`` in [0, 1]
(0 = the baseline, 1 = the full edit).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from eemc.files import atomic_write
from eemc.lma import LMAConfig, validate_pad
from eemc.motion import Motion
from eemc.synthesis import lma_target
from eemc.synthesis import style as style_layers
from eemc.synthesis.baseline import (Baseline, analyse_baseline, keyframe_indices,
                                     with_pace_sensitivities)
from eemc.synthesis.config import (STYLE_METHOD, Generator, SynthesisConfig, check_intensity,
                                   check_method)
from eemc.synthesis.ik import IKSolver, SolverOwner
from eemc.synthesis.batch_edit import edit_baseline, with_response
from eemc.synthesis.lma_target import (fit_pace_and_coefficients, generator_units,
                                       generator_lma_config, target_features)
from eemc.synthesis.pace import PaceFactors
from eemc.synthesis.rules import RuleCoefficients
from eemc.synthesis.style_edit import apply_style, style_pace, style_pace_note


@dataclass(frozen=True, eq=False)
class SynthesisResult:
    """An edited motion and how it was made."""

    motion: Motion
    """The edited motion: the baseline's route and steps, at its own tempo and stride
    (duration = the baseline's / tempo)."""
    target_pad: tuple[float, float, float]
    method: str
    intensity: float
    coefficients: RuleCoefficients
    lma_config: LMAConfig
    """How the baseline's feature sets were extracted (the generator's settings)."""
    generated_features: np.ndarray | None
    """(25,) the generator's features for ``target_pad``; None for the style method."""
    baseline_features: np.ndarray
    """(N, 25) the baseline's recorded feature sets."""
    keyframes: np.ndarray
    """(K,) indices of the frames solved by IK."""
    timings: dict[str, float]
    """Seconds per stage ("baseline", "generate", "coefficients", "rules", "ik",
    "interpolate", "feet", "tempo") and their "total"."""
    config: SynthesisConfig
    pace: PaceFactors = PaceFactors()
    """Tempo and stride of the full edit (before ``intensity`` scales them)."""
    pace_note: str | None = None
    """Why tempo and stride were kept (a motion without steps), or None."""
    style_note: str | None = None
    """The style method's remark on its layer (parameters clamped), or None."""
    baseline_pad: tuple[float, float, float] | None = None
    """The emotion the style method took the baseline to show (None: neutral)."""

    @property
    def applied_pace(self) -> PaceFactors:
        """Tempo and stride as applied (at :attr:`intensity`)."""
        return self.pace.scaled(self.intensity)

    @property
    def synthesis_seconds(self) -> float:
        return self.timings["total"]

    def to_json(self) -> dict:
        """A JSON-ready record (what the CLI saves as ``NAME.synthesis.json``)."""
        return {
            "target_pad": list(self.target_pad),
            "method": self.method,
            "intensity": self.intensity,
            "coefficients": self.coefficients.to_dict(),
            "lma_config": self.lma_config.to_dict(),
            "generated_features": (None if self.generated_features is None
                                   else [float(v) for v in self.generated_features]),
            "num_baseline_feature_sets": int(self.baseline_features.shape[0]),
            "keyframes": [int(k) for k in self.keyframes],
            "tempo": self.applied_pace.tempo,
            "stride_scale": self.applied_pace.stride,
            "duration_seconds": self.motion.duration,
            "pace_note": self.pace_note,
            "style_note": self.style_note,
            "baseline_pad": None if self.baseline_pad is None else list(self.baseline_pad),
            "timings": dict(self.timings),
            "config": self.config.to_dict(),
        }


def synthesis_record_path(output: str | os.PathLike) -> Path:
    """Where a result's record is saved: ``NAME.synthesis.json`` beside the output."""
    output = Path(output)
    return output.with_name(output.name.split(".")[0] + ".synthesis.json")


def save_synthesis_record(result: SynthesisResult, path: str | os.PathLike,
                          extra: Mapping | None = None) -> None:
    with atomic_write(path) as handle:
        json.dump({**result.to_json(), **(extra or {})}, handle, indent=2)
        handle.write("\n")


# ------------------------------------------------------------ synthesizer
class Synthesizer(SolverOwner):
    """Kinematic batch synthesis with one IK solver (thesis §4.3.2: "for all keyframes as
    a batch when the controller is Kinematic").

    Not thread-safe (it owns a PyBullet instance): use one per worker thread and
    close it, or use it as a context manager.  Baselines are analysed once and
    kept for the next request on the same motion.
    """

    def __init__(self, config: SynthesisConfig = SynthesisConfig(),
                 generator: Generator | None = None, solver: IKSolver | None = None,
                 style_model: "style_layers.StyleModel | str | os.PathLike | None" = None):
        self.config = config
        self.generator = generator if generator is not None else lma_target.default_generator
        self._solver = solver
        self._owns_solver = solver is None
        self._baseline: Baseline | None = None
        self._references: dict = {}          # the generator's reference features (lma_target)
        self._style_model = style_model

    @property
    def style_model(self) -> "style_layers.StyleModel":
        """The style method's layers (``models/style`` unless given), loaded on first use."""
        self._style_model = style_layers.as_style_model(self._style_model)
        return self._style_model

    @property
    def solver(self) -> IKSolver:
        if self._solver is None:
            self._solver = IKSolver(self.config.ik)
        return self._solver

    def warm_up(self, method: str = "ae") -> None:
        """Start the IK solver and let the generator load its models (start-up costs that
        :attr:`SynthesisResult.timings` should not count)."""
        self.solver
        if check_method(method) == STYLE_METHOD:
            self.style_model
            return
        self.generator(validate_pad((0.0, 0.0, 0.0)), method)
        generator_lma_config(self.generator, method)

    def baseline(self, motion: Motion, method: str = "ae") -> Baseline:
        """The analysed baseline, its features extracted as ``method``'s generator's were
        (cached for the last motion object and settings)."""
        lma_config = generator_lma_config(self.generator, method)
        cached = self._baseline
        if cached is None or cached.motion is not motion or cached.lma_config != lma_config:
            cached = analyse_baseline(motion, self.config, lma_config, measure_pace=False)
        if method != STYLE_METHOD:      # the rules' fit needs the response (or sensitivities)
            cached = with_response(with_pace_sensitivities(cached, self.config), self.solver,
                                   self.config)
        self._baseline = cached
        return cached

    def synthesize(self, motion: Motion, target_pad, method: str = "ae",
                   intensity: float = 1.0, baseline_pad=None) -> SynthesisResult:
        """The baseline ``motion`` performed with the emotion ``target_pad``.

        ``baseline_pad``: the emotion the baseline already shows (None: neutral).  The
        style method takes that layer away (:meth:`style.StyleModel.layer`); the rules aim
        at the generator's change from it to the target (:func:`lma_target.target_features`).

        Raises:
            InputError: PAD outside [-1, 1], intensity outside [0, 1], an unknown
                method, or a motion too short for one LMA feature window.
        """
        pad = validate_pad(target_pad)
        method = check_method(method)
        intensity = check_intensity(intensity)
        config = self.config
        self.solver  # start-up, not part of the edit's time
        timings: dict[str, float] = {}
        start = clock = time.perf_counter()

        def lap(name: str) -> None:
            nonlocal clock
            now = time.perf_counter()
            timings[name] = now - clock
            clock = now

        baseline = self.baseline(motion, method)
        lap("baseline")
        if method == STYLE_METHOD:
            source = None if baseline_pad is None else validate_pad(baseline_pad)
            return self._synthesize_style(baseline, pad, intensity, timings, start, lap, source)
        generated, reference = target_features(self.generator, pad, method, baseline_pad,
                                               baseline.features.shape[1], self._references)
        lap("generate")
        pace, coefficients = fit_pace_and_coefficients(
            generated, baseline, config, reference, generator_units(self.generator, method))
        lap("coefficients")
        keys = keyframe_indices(motion.num_frames, config.keyframe_step)
        if intensity == 0.0:
            edited = motion
            for name in ("rules", "ik", "interpolate", "feet", "tempo"):
                timings[name] = 0.0
        else:
            edited = self._edit(baseline, coefficients, pace.scaled(intensity), keys, intensity, lap)
        timings["total"] = time.perf_counter() - start
        return SynthesisResult(motion=edited, target_pad=pad, method=method, intensity=intensity,
                               coefficients=coefficients, lma_config=baseline.lma_config,
                               generated_features=generated,
                               baseline_features=baseline.features, keyframes=keys,
                               timings=timings, config=config, pace=pace,
                               pace_note=baseline.pace_note)

    def _synthesize_style(self, baseline: Baseline, pad, intensity: float, timings: dict,
                          start: float, lap, baseline_pad) -> SynthesisResult:
        motion, config = baseline.motion, self.config
        layer, note = self.style_model.layer(pad, motion.root_speed(), baseline_pad)
        pace = style_pace(layer, config, baseline.phase is not None)
        lap("generate")
        edited = motion if intensity == 0.0 else apply_style(
            baseline, layer.scaled(intensity), pace.scaled(intensity), config)
        lap("feet")
        timings["total"] = time.perf_counter() - start
        return SynthesisResult(motion=edited, target_pad=pad, method=STYLE_METHOD,
                               intensity=intensity,
                               coefficients=config.rules.rule_set.Coefficients(),
                               lma_config=baseline.lma_config, generated_features=None,
                               baseline_features=baseline.features,
                               keyframes=np.zeros(0, dtype=int), timings=timings, config=config,
                               pace=pace, pace_note=style_pace_note(baseline, config),
                               style_note=note, baseline_pad=baseline_pad)

    def _edit(self, baseline: Baseline, coefficients: RuleCoefficients, pace: PaceFactors,
              keys: np.ndarray, intensity: float, lap) -> Motion:
        return edit_baseline(baseline, coefficients, pace, keys, intensity, self.solver,
                             self.config, lap)


def synthesize(motion: Motion, target_pad, method: str = "ae", intensity: float = 1.0,
               config: SynthesisConfig = SynthesisConfig(),
               generator: Generator | None = None) -> SynthesisResult:
    """One-off :meth:`Synthesizer.synthesize` (starts and closes its own IK solver)."""
    with Synthesizer(config, generator) as synthesizer:
        return synthesizer.synthesize(motion, target_pad, method, intensity)

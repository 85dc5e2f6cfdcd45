"""The LMA target of an emotion: the PAD -> LMA generator a synthesizer uses (thesis
§4.3.1), the LMA extraction settings that match it, and the tempo, stride and rule
coefficients fitted to its features against a baseline's (Eq. 4.1, pace.py).

:data:`default_generator` is looked up when a synthesizer is built, so a test may
replace it here with a stub.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from eemc import generators
from eemc.lma import NUM_FEATURES, LMAConfig
from eemc.synthesis import pace as pace_rules
from eemc.synthesis.coefficients import fit_coefficients
from eemc.synthesis.config import STYLE_METHOD, Generator, SynthesisConfig
from eemc.synthesis.pace import PaceFactors
from eemc.synthesis.response import fit_response, relative_target
from eemc.synthesis.rules import RuleCoefficients

if TYPE_CHECKING:
    from eemc.synthesis.baseline import Baseline


class ModelGenerator:
    """The trained PAD -> LMA generators (:mod:`eemc.generators`) as a synthesizer generator.

    ``generator(pad, method)`` gives the 25 features; :meth:`lma_config` the
    :class:`eemc.lma.LMAConfig` the generator's training features were extracted with
    (its manifest's ``extra.lma_config``): the baseline's feature sets must be extracted
    the same way for Eq. 4.1 to compare like with like (a 15-frame window's maximum
    hand distance is larger than a 5-frame window's).  Models load on first use.
    """

    def __init__(self, folder: str | os.PathLike | None = None):
        self.folder = folder
        self._models: dict = {}

    def _model(self, method: str):
        if method not in self._models:
            from eemc import generators

            folder = generators.DEFAULT_MODEL_DIR if self.folder is None else self.folder
            self._models[method] = generators.load_generator(method, folder)
        return self._models[method]

    def __call__(self, pad: tuple[float, float, float], method: str) -> np.ndarray:
        return np.asarray(self._model(method).generate(np.asarray(pad, dtype=float)), dtype=float)

    def lma_config(self, method: str) -> LMAConfig:
        return LMAConfig.from_manifest(self._model(method).manifest, f"the {method} generator")

    def feature_units(self, method: str) -> tuple[np.ndarray, np.ndarray]:
        """(mean (F,), scale (F,)) of the generator's standardisation (its scaler), raw units."""
        scaler = self._model(method).scaler
        return np.asarray(scaler.mean, dtype=float), np.asarray(scaler.scale, dtype=float)


_SHIPPED = ModelGenerator()


def _shipped_generator(pad: tuple[float, float, float], method: str) -> np.ndarray:
    """The shipped PAD -> LMA generators (``models/generators_gait``)."""
    return _SHIPPED(pad, method)


default_generator: Generator = _shipped_generator
"""What a synthesizer built without a generator uses (looked up when it is built, so a
test may replace it with a stub)."""


def _resolved(generator: Generator):
    """The object that answers for ``generator``: the shipped function's :class:`ModelGenerator`."""
    return _SHIPPED if generator is _shipped_generator else generator


def generator_lma_config(generator: Generator, method: str) -> LMAConfig:
    """The LMA extraction settings that match ``generator``'s features.

    In order: the generator's own ``lma_config(method)`` (:class:`ModelGenerator`);
    the ``extra.lma_config`` of its ``manifest`` (an :class:`eemc.generators.Generator`);
    for a plain function, that of the shipped generator of ``method``
    (``models/generators_gait/<method>/manifest.json``), which such a function most
    likely wraps; the default :class:`LMAConfig` when there is none.
    """
    if method == STYLE_METHOD:
        return LMAConfig()          # no generated target to compare with; the default windows
    generator = _resolved(generator)
    config_of = getattr(generator, "lma_config", None)
    if callable(config_of):
        return config_of(method)
    manifest = getattr(generator, "manifest", None)
    if manifest is None:
        path = Path(generators.DEFAULT_MODEL_DIR) / method / "manifest.json"
        try:
            manifest = json.loads(path.read_text())
        except (OSError, ValueError):
            manifest = {}
    return LMAConfig.from_manifest(manifest, f"the {method} generator")


def generator_units(generator: Generator, method: str
                    ) -> tuple[np.ndarray, np.ndarray] | None:
    """(centre (F,), scale (F,)): the units the response fit measures feature errors in,
    the generator's own standardisation (:class:`ModelGenerator`, or an
    :class:`eemc.generators.Generator`'s scaler); None for a plain function without one."""
    generator = _resolved(generator)
    units_of = getattr(generator, "feature_units", None)
    if callable(units_of):
        return units_of(method)
    scaler = getattr(generator, "scaler", None)
    if scaler is None:
        return None
    return np.asarray(scaler.mean, dtype=float), np.asarray(scaler.scale, dtype=float)


def target_features(generator: Generator, pad: tuple[float, float, float], method: str,
                    baseline_pad=None, num_features: int | None = None,
                    references: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The generator's features (F,) for ``pad`` and for the emotion the baseline shows
    (``baseline_pad``; None: Table 5.1's Neutral), checked to be ``num_features`` finite
    values (the width of the baseline's feature sets).

    ``references``: a dict the caller keeps for one generator, where the reference's
    features are remembered by (method, PAD): every request on a baseline asks for the
    same one, and a generator call costs tens of milliseconds (49 boosters)."""
    from eemc.emotions import pad_of
    from eemc.lma import validate_pad

    source = pad_of("Neutral") if baseline_pad is None else validate_pad(baseline_pad)

    def generate(point) -> np.ndarray:
        features = np.asarray(generator(point, method), dtype=float).reshape(-1)
        if (num_features is not None and features.shape != (num_features,)) \
                or not np.all(np.isfinite(features)):
            raise ValueError(f"the generator returned {features.shape} features, expected "
                             f"{num_features} finite values (the baseline's feature sets)")
        return features

    wanted = generate(pad)
    if references is None:
        return wanted, generate(source)
    key = (method, tuple(float(v) for v in source))
    if key not in references:
        references[key] = generate(source)
    return wanted, references[key]


def fit_pace_and_coefficients(generated: np.ndarray, baseline: Baseline, config: SynthesisConfig,
                              reference: np.ndarray | None = None,
                              units: tuple[np.ndarray, np.ndarray] | None = None
                              ) -> tuple[PaceFactors, RuleCoefficients]:
    """Tempo, stride and the rule coefficients for the generated features (F,).

    With ``config.response.fit == "response"`` and the baseline's measured response,
    closed-loop (:func:`fit_by_response`): ``reference`` (F,) are the generator's features
    for the emotion the baseline shows (None: the target is compared with the baseline
    itself, as Eq. 4.1 does), ``units`` the generator's standardisation (centre, scale).  Otherwise
    the thesis's open-loop fit (:func:`fit_open_loop`)."""
    if config.response.fit == "response" and baseline.response is not None:
        return fit_by_response(generated, baseline, config, reference, units)
    return fit_open_loop(generated, baseline, config)


def fit_by_response(generated: np.ndarray, baseline: Baseline, config: SynthesisConfig,
                    reference: np.ndarray | None = None,
                    units: tuple[np.ndarray, np.ndarray] | None = None
                    ) -> tuple[PaceFactors, RuleCoefficients]:
    """Closed-loop fit through ``baseline.response`` (:mod:`eemc.synthesis.response`): the
    edit aims at the baseline's features plus the generator's change from ``reference``
    to ``generated``, in the generator's standard scores ``units`` = (centre, scale)
    (default: relative to the baseline's own mean feature magnitudes, as Eq. 4.1's
    scaling, without saturation)."""
    response = baseline.response
    generated = np.asarray(generated, dtype=float)
    target = generated if reference is None else relative_target(response.base, generated,
                                                                 reference)
    centre, scale = (None, np.maximum(np.abs(response.base), 1e-6)) if units is None else units
    lower, upper = parameter_bounds(config, response.with_pace)
    theta = fit_response(target, response, scale, lower, upper, config.response, centre)
    return pace_rules.split_parameters(theta, config.rules.rule_set.Coefficients, response.with_pace)


def parameter_bounds(config: SynthesisConfig, with_pace: bool) -> tuple[list[float], list[float]]:
    """(P,), (P,) the bounds of the response fit's parameters: log tempo and log stride
    (``config.pace``) when ``with_pace``, then every rule coefficient
    (``config.response.coefficient_bounds``)."""
    count = len(config.rules.rule_set.coefficient_names)
    low, high = config.response.coefficient_bounds
    lower, upper = [low] * count, [high] * count
    if with_pace:
        (k_low, k_high), (s_low, s_high) = config.pace.tempo_bounds, config.pace.stride_bounds
        lower = [math.log(k_low), math.log(s_low)] + lower
        upper = [math.log(k_high), math.log(s_high)] + upper
    return lower, upper


def fit_open_loop(generated: np.ndarray, baseline: Baseline,
                  config: SynthesisConfig) -> tuple[PaceFactors, RuleCoefficients]:
    """Tempo and stride (Powell on the Effort features, :func:`pace.fit_pace`), then the
    posture coefficients (Eq. 4.1 by Powell) against the baseline's feature sets as the
    measured sensitivities predict them after that tempo and stride: the hands' speeds
    a faster tempo already raises are not asked of the arm swing a second time.  The rules
    are those of ``config.rules`` (its ``rule_set``)."""
    # Eq. 4.1 and the rules' feature subsets speak the thesis's 25 features, which lead
    # every feature set (eemc.lma.FEATURE_SETS).
    generated = np.asarray(generated, dtype=float)[:NUM_FEATURES]
    features = baseline.features[:, :NUM_FEATURES]
    if baseline.sensitivities is None:
        pace = PaceFactors()
    else:
        sensitivities = pace_rules.Sensitivities(*(v[:NUM_FEATURES] for v in baseline.sensitivities))
        pace = pace_rules.fit_pace(generated, features, sensitivities, config.pace)
        features = sensitivities.scale(features, pace)
    coefficients = fit_coefficients(generated, features, config.coefficient_bounds,
                                    config.relative_coefficients, config.rules.rule_set)
    return pace, coefficients

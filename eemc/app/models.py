"""The models of a live session: the classifier's regressor and every synthesis method's model
(thesis §4.2.2, §4.3.1).

The synthesis worker loads the regressor and the session's starting method at start-up
(:meth:`eemc.app.worker.SynthesisWorker`); the other methods of
:data:`eemc.synthesis.synthesizer.METHODS` load the first time they are asked for, so the
method can change while the application runs (the control window's method selector).
One :class:`Models` serves the engines of every source the window opens.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from eemc.errors import InputError


class MethodModels:
    """Each synthesis method's model, loaded on first use; thread-safe.

    The rules methods ("ae", "direct") have a PAD -> LMA generator (``generate(pad)``),
    the style method its layers (:class:`eemc.synthesis.style.StyleModel`).
    ``generator_factory`` (tests, benchmarks) replaces both generators; the style model
    is always the shipped one.  A method that failed to load keeps its error and is not
    tried again.
    """

    def __init__(self, generator_folder: str | None = None,
                 generator_factory: Callable | None = None):
        self._folder = generator_folder
        self._factory = generator_factory
        self._lock = threading.Lock()
        self._loaded: dict[str, object] = {}
        self._errors: dict[str, str] = {}

    def load(self, method: str) -> object:
        """``method``'s model, loading it if need be.

        Raises:
            InputError: it cannot be loaded (the message names the folder and the problem).
        """
        with self._lock:
            if method in self._loaded:
                return self._loaded[method]
            if method in self._errors:
                raise InputError(self._errors[method])
            try:
                model = self._load(method)
            except InputError as exc:
                self._errors[method] = f"motion synthesis unavailable ({method}): {exc}"
                raise InputError(self._errors[method]) from None
            self._loaded[method] = model
            return model

    def _load(self, method: str) -> object:
        from eemc.synthesis.config import STYLE_METHOD, check_method

        check_method(method)
        if method == STYLE_METHOD:
            from eemc.synthesis.style import load_style_model

            return load_style_model()
        if self._factory is not None:
            return self._factory()
        from eemc.generators import DEFAULT_MODEL_DIR, load_generator

        return load_generator(method, self._folder or DEFAULT_MODEL_DIR)

    def available(self, method: str) -> bool:
        """False once ``method`` has failed to load (True before it has been tried)."""
        with self._lock:
            return method not in self._errors

    def error(self, method: str) -> str | None:
        """Why ``method`` is unavailable, or None."""
        with self._lock:
            return self._errors.get(method)

    def generate(self, pad, method: str) -> np.ndarray:
        """(F,) LMA features for ``pad`` (3,) from ``method``'s generator."""
        return self.load(method).generate(pad)

    def lma_config(self, method: str):
        """The LMA settings ``method``'s generator was trained with (the synthesizer reads the
        baseline the same way; :func:`eemc.synthesis.lma_target.generator_lma_config`)."""
        from eemc.synthesis.config import STYLE_METHOD
        from eemc.synthesis.lma_target import generator_lma_config

        model = None if method == STYLE_METHOD else self.load(method)
        return generator_lma_config(model, method)

    def feature_units(self, method: str) -> tuple[np.ndarray, np.ndarray] | None:
        """(centre (F,), scale (F,)) of ``method``'s generator's standardisation, the units
        the rules' fit measures feature errors in (None for a generator without a scaler;
        :func:`eemc.synthesis.lma_target.generator_units`)."""
        from eemc.synthesis.lma_target import generator_units

        return generator_units(self.load(method), method)

    def style_model(self):
        """The style method's layers (loaded now if need be); None when they cannot be."""
        from eemc.synthesis.config import STYLE_METHOD

        try:
            return self.load(STYLE_METHOD)
        except InputError:
            return None


@dataclass(frozen=True, eq=False)
class Models:
    """What the loader produces; a regressor that failed to load is None and its error kept."""

    regressor: object | None
    """The LMA -> PAD regressor (:func:`eemc.classifier.load_pad_regressor`)."""
    methods: MethodModels
    """Every synthesis method's model (the starting one already loaded, or failed)."""
    errors: tuple[str, ...] = field(default=())
    """What failed to load at start-up (shown once in the window)."""

    def generate(self, pad, method: str) -> np.ndarray:
        """(F,) LMA features for ``pad`` (3,) from ``method``'s generator."""
        return self.methods.generate(pad, method)

    # The synthesizer's generator (eemc.synthesis.config.Generator): called with (pad,
    # method), asked for the generator's LMA settings and feature units, so that a session
    # started with --generator-folder fits its rules as the command line does.
    __call__ = generate

    def lma_config(self, method: str):
        return self.methods.lma_config(method)

    def feature_units(self, method: str) -> tuple[np.ndarray, np.ndarray] | None:
        return self.methods.feature_units(method)

"""PAD -> LMA feature generation, Direct and AutoEncoder (thesis §4.3.1, §5.4, Figures 5.6-5.8).

Given a desired emotion as PAD coordinates, a generator returns the F LMA
features a motion with that emotion would have; the synthesis rules then move
the body towards them (thesis §4.3.2).  F is the generator's own feature set
(:data:`eemc.lma.FEATURE_SETS`), the one its classifier's dataset has: the thesis's
25 (the shipped ``models/generators``) or the 49 of the ``gait`` set.

Glossary (as in :mod:`eemc.classifier`):

- ``pad`` (3,) or (N, 3) -- Pleasure, Arousal, Dominance, each in [-1, 1]
  (:data:`eemc.classifier.PAD_NAMES` order).  Values outside are refused
  (:func:`check_pad`), never clipped.
- ``features`` (F,) or (N, F) -- raw LMA features in the generator's ``feature_names``
  order (for the thesis's 25, :data:`eemc.lma.FEATURE_NAMES`, thesis Listing 5.1) and
  :data:`eemc.lma.FEATURE_SET_UNITS` (metres, m^2, m^3, m/s, m/s^2; the gait extras in
  leg lengths ``L``, ``L/s``, ``1/s``).
- *standardised* -- ``(features - mean) / scale`` with the generator's own scaler
  (``scaler.json`` in each generator folder, fit on the generators' training
  clips).  It is a separate artifact from the classifier's scaler, although both
  are fit on the same clips.  Generators work in standardised space and
  de-standardise at the end.
- ``latent`` (N, 5) -- the AutoEncoder's latent features l1..l5 (thesis §5.4.2).

Methods (:data:`METHODS`):

- ``"direct"`` (Fig. 5.6): F XGBoost regressors, regressor f maps PAD to
  standardised feature f.
- ``"ae"`` (Figs. 5.7, 5.8): 5 XGBoost regressors map PAD to the latent features;
  the autoencoder's decoder (a stack of Dense layers) maps them to the standardised
  features.  The default method, as in thesis Table 6.1.

Both return the thesis's 25 features (:data:`eemc.lma.FEATURE_NAMES`) clipped below
at 0: each is a distance, area, volume, speed or acceleration magnitude, and the
decoder's linear output layer (or, rarely, a sum of tree leaves) can undershoot 0 for
PADs far from the data.  The gait set's extras are left unclipped: several are signed
offsets (``trunk_lean``, ``head_forward``, ``l/r_hand_forward``, ``l/r_hand_height``,
``l/r_knee_lift`` can be negative).  The PAD input is never clipped.

Model folders (written by :func:`save_direct_generator` /
:func:`save_autoencoder_generator` through :mod:`eemc.artifacts`, one manifest each)::

    models/generators/direct/   manifest.json, scaler.json, f01_<feature>.ubj ... f25_<feature>.ubj (... f49 for gait)
    models/generators/ae/       manifest.json, scaler.json, latent_1.ubj ... latent_5.ubj,
                                decoder.keras, encoder.keras, decoder.npz

In both manifests ``feature_names`` are the F *generated* LMA features (the
outputs; the inputs are always P, A, D).  :func:`load_generator` accepts them when
they are a known feature set and agree with the manifest's ``extra.lma_config``
(or equal the caller's ``feature_names``); other features are refused at load time.

Runtime: :func:`load_generator` once at start-up, then :meth:`Generator.generate`
(or the module-level :func:`generate`, which caches one generator per method and
folder).  The decoder runs as a numpy forward pass (a few small matrix products)
instead of a Keras call.  Its weights come either from ``decoder.npz`` (default:
no TensorFlow import, start-up in well under a second) or from ``decoder.keras``
loaded with ``safe_mode=True`` (``decoder_source="keras"``: imports TensorFlow,
seconds).  Both hold the same numbers: training writes the npz from the Keras
model and checks the two agree; ``tests/test_generators.py`` checks it too.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from eemc import artifacts
from eemc.classifier import PAD_NAMES, Standardizer
from eemc.errors import InputError

METHODS: tuple[str, str] = ("ae", "direct")
"""Generation methods: the AutoEncoder (thesis §5.4.2) and the Direct approach (§5.4.1)."""

DEFAULT_METHOD = "ae"
"""The AutoEncoder is the default, as in thesis Table 6.1."""

METHOD_NAMES: dict[str, str] = {"ae": "AutoEncoder", "direct": "Direct"}

DEFAULT_MODEL_DIR = Path(__file__).resolve().parent.parent / "models" / "generators_gait"
"""Parent of the default generator folders ``direct/`` and ``ae/``: the 49 features of the
gait set, relabelled with ``models/classifier_gait`` (``python -m eemc train generators``
rewrites them).  The synthesis rules aim at every feature they give, and the default
classifier reads the same set (``docs/synthesis.md``, "Fitting")."""
THESIS_MODEL_DIR = Path(__file__).resolve().parent.parent / "models" / "generators"
"""The thesis's generators of its 25 features, relabelled with ``models/classifier``
(``python -m eemc train generators --classifier models/classifier --out models/generators``)."""

MODEL_KINDS: dict[str, str] = {"direct": "pad_to_lma_direct", "ae": "pad_to_lma_autoencoder"}
"""``kind`` in each generator's manifest (see :mod:`eemc.artifacts`)."""

DECODER_SOURCES: tuple[str, str] = ("npz", "keras")

SCALER_FILE = "scaler.json"
DECODER_KERAS_FILE = "decoder.keras"
ENCODER_KERAS_FILE = "encoder.keras"
DECODER_NPZ_FILE = "decoder.npz"

ACTIVATIONS = {
    "linear": lambda x: x,
    "relu": lambda x: np.maximum(x, 0.0),
    "elu": lambda x: np.where(x > 0.0, x, np.expm1(np.minimum(x, 0.0))),
    "tanh": np.tanh,
}
"""Activations the numpy decoder supports (Keras names); a decoder with any other is refused."""


def direct_model_file(index: int, feature_name: str) -> str:
    """Payload name of the Direct regressor of feature ``index`` (0-based)."""
    return f"f{index + 1:02d}_{feature_name}.ubj"


def latent_model_file(index: int) -> str:
    """Payload name of the regressor of latent feature ``index`` (0-based): latent_1.ubj ..."""
    return f"latent_{index + 1}.ubj"


def method_folder(folder: str | os.PathLike, method: str) -> Path:
    """The model folder of ``method`` under a generators folder (``folder/direct``, ``folder/ae``).

    A folder that is itself a generator folder (has a manifest) is returned as is.
    """
    check_method(method)
    folder = Path(folder)
    if (folder / artifacts.MANIFEST_NAME).is_file():
        return folder
    return folder / method


def check_method(method: str, choices: Sequence[str] = METHODS,
                 what: str = "generation method") -> str:
    """``method`` if it is one of ``choices``; else InputError naming them."""
    if method not in choices:
        raise InputError(f"unknown {what} {method!r}; choose one of {', '.join(choices)}")
    return method


# ---------------------------------------------------------------------------
# Input checks
# ---------------------------------------------------------------------------

def check_pad(pad) -> np.ndarray:
    """PAD as a float array (N, 3) after checking it; (3,) input gives N = 1.

    Raises:
        InputError: not 3 numbers per row, a NaN or infinite value, or a value outside
            [-1, 1] (the PAD model's range, thesis §2.6).  Nothing is clipped.
    """
    try:
        values = np.array(pad, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"a PAD point must be 3 numbers, not {pad!r}") from None
    if values.ndim == 1:
        values = values[None, :]
    if values.ndim != 2 or values.shape[1] != 3:
        raise InputError(f"a PAD point must be 3 numbers (pleasure, arousal, dominance), got shape "
                         f"{np.shape(pad)}")
    if not np.all(np.isfinite(values)):
        raise InputError("PAD contains a NaN or infinite value")
    outside = np.abs(values) > 1.0
    if np.any(outside):
        row, column = np.argwhere(outside)[0]
        raise InputError(f"PAD {PAD_NAMES[column]} {values[row, column]:g} is outside [-1, 1]; "
                         "PAD coordinates must lie in [-1, 1] (they are not clipped)")
    return values


# ---------------------------------------------------------------------------
# The numpy decoder
# ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class DenseStack:
    """A stack of Dense layers in numpy: ``x -> act_k(x @ kernel_k + bias_k)`` for k = 1..K.

    ``kernels[k]`` (in_k, out_k) and ``biases[k]`` (out_k,) float32, read-only;
    ``activations[k]`` a name in :data:`ACTIVATIONS`.
    """

    kernels: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    activations: tuple[str, ...]

    def __post_init__(self) -> None:
        if not (len(self.kernels) == len(self.biases) == len(self.activations) >= 1):
            raise ValueError("a DenseStack needs one kernel, bias and activation per layer")
        kernels, biases = [], []
        previous = None
        for kernel, bias, activation in zip(self.kernels, self.biases, self.activations):
            kernel = np.array(kernel, dtype=np.float32)
            bias = np.array(bias, dtype=np.float32)
            if kernel.ndim != 2 or bias.shape != (kernel.shape[1],):
                raise ValueError(f"kernel {kernel.shape} and bias {bias.shape} do not form a Dense layer")
            if previous is not None and kernel.shape[0] != previous:
                raise ValueError(f"layer input {kernel.shape[0]} does not match the previous output {previous}")
            if activation not in ACTIVATIONS:
                raise ValueError(f"unsupported activation {activation!r}; supported: {', '.join(ACTIVATIONS)}")
            if not (np.all(np.isfinite(kernel)) and np.all(np.isfinite(bias))):
                raise ValueError("decoder weights contain a NaN or infinite value")
            kernel.setflags(write=False)
            bias.setflags(write=False)
            kernels.append(kernel)
            biases.append(bias)
            previous = kernel.shape[1]
        object.__setattr__(self, "kernels", tuple(kernels))
        object.__setattr__(self, "biases", tuple(biases))
        object.__setattr__(self, "activations", tuple(self.activations))

    @property
    def input_dim(self) -> int:
        return int(self.kernels[0].shape[0])

    @property
    def output_dim(self) -> int:
        return int(self.kernels[-1].shape[1])

    def __call__(self, inputs: np.ndarray) -> np.ndarray:
        """(N, input_dim) -> (N, output_dim), float32 arithmetic as in Keras."""
        layer = np.asarray(inputs, dtype=np.float32)
        for kernel, bias, activation in zip(self.kernels, self.biases, self.activations):
            layer = ACTIVATIONS[activation](layer @ kernel + bias)
        return layer

    # -- conversions -----------------------------------------------------------
    def to_npz_arrays(self) -> dict[str, np.ndarray]:
        arrays = {}
        for k, (kernel, bias) in enumerate(zip(self.kernels, self.biases)):
            arrays[f"kernel_{k}"] = kernel
            arrays[f"bias_{k}"] = bias
        return arrays

    @classmethod
    def from_npz_arrays(cls, arrays: Mapping[str, np.ndarray], activations: Sequence[str],
                        source: str | os.PathLike | None = None) -> "DenseStack":
        try:
            return cls(kernels=tuple(arrays[f"kernel_{k}"] for k in range(len(activations))),
                       biases=tuple(arrays[f"bias_{k}"] for k in range(len(activations))),
                       activations=tuple(activations))
        except (KeyError, ValueError) as exc:
            raise InputError(f"not a valid decoder weight file ({exc})", source) from None

    @classmethod
    def from_keras(cls, model, source: str | os.PathLike | None = None) -> "DenseStack":
        """The Dense layers of a sequential Keras model (InputLayer and Dense only)."""
        kernels, biases, activations = [], [], []
        for layer in model.layers:
            kind = layer.__class__.__name__
            if kind == "InputLayer":
                continue
            if kind != "Dense":
                raise InputError(f"decoder has a {kind} layer; only Dense layers are supported", source)
            config = layer.get_config()
            if not config.get("use_bias", True):
                raise InputError("decoder Dense layers must have a bias", source)
            activation = config.get("activation")
            if not isinstance(activation, str) or activation not in ACTIVATIONS:
                raise InputError(f"decoder activation {activation!r} is not supported", source)
            kernel, bias = layer.get_weights()
            kernels.append(kernel)
            biases.append(bias)
            activations.append(activation)
        if not kernels:
            raise InputError("decoder has no Dense layers", source)
        try:
            return cls(tuple(kernels), tuple(biases), tuple(activations))
        except ValueError as exc:
            raise InputError(f"decoder layers are inconsistent ({exc})", source) from None


# ---------------------------------------------------------------------------
# Generators
# ---------------------------------------------------------------------------

def _check_inplace_input(pad: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(pad, dtype=np.float32)


@dataclass(frozen=True, eq=False)
class Generator:
    """PAD -> F raw LMA features (``feature_names``); the one interface of both methods.

    ``method`` is "direct" or "ae"; ``scaler`` de-standardises the generated
    features; ``boosters`` are the PAD -> standardised-feature regressors (Direct,
    F) or PAD -> latent regressors (AutoEncoder, 5); ``decoder`` is the
    AutoEncoder's latent -> standardised-feature network (None for Direct).
    """

    method: str
    feature_names: tuple[str, ...]
    scaler: Standardizer
    boosters: tuple
    decoder: DenseStack | None = None
    manifest: dict = field(default_factory=dict, repr=False)
    magnitudes: np.ndarray = field(init=False, repr=False)
    """(F,) bool, read-only: the features clipped at 0 (the thesis's 25, see :meth:`destandardise`)."""

    def __post_init__(self) -> None:
        from eemc.lma import FEATURE_INDEX

        check_method(self.method)
        object.__setattr__(self, "feature_names", tuple(self.feature_names))
        magnitudes = np.array([name in FEATURE_INDEX for name in self.feature_names], dtype=bool)
        magnitudes.setflags(write=False)
        object.__setattr__(self, "magnitudes", magnitudes)
        num_features = len(self.feature_names)
        if self.scaler.num_features != num_features:
            raise ValueError(f"scaler has {self.scaler.num_features} features, expected {num_features}")
        if self.method == "direct":
            if self.decoder is not None or len(self.boosters) != num_features:
                raise ValueError(f"a Direct generator needs {num_features} regressors and no decoder")
        else:
            if self.decoder is None:
                raise ValueError("an AutoEncoder generator needs a decoder")
            if self.decoder.input_dim != len(self.boosters):
                raise ValueError(f"decoder reads {self.decoder.input_dim} latent features, "
                                 f"there are {len(self.boosters)} latent regressors")
            if self.decoder.output_dim != num_features:
                raise ValueError(f"decoder outputs {self.decoder.output_dim} features, expected {num_features}")

    @property
    def num_features(self) -> int:
        return len(self.feature_names)

    def predict_boosters(self, pad: np.ndarray) -> np.ndarray:
        """Checked PAD (N, 3) -> booster outputs (N, len(boosters)) (standardised features or latent)."""
        inputs = _check_inplace_input(pad)
        outputs = np.empty((inputs.shape[0], len(self.boosters)), dtype=np.float32)
        for column, booster in enumerate(self.boosters):
            outputs[:, column] = booster.inplace_predict(inputs)
        return outputs

    def generate_standardised(self, pad) -> np.ndarray:
        """Standardised features (N, F) for PAD (3,) or (N, 3) (checked, see :func:`check_pad`)."""
        pad = check_pad(pad)
        outputs = self.predict_boosters(pad)
        return outputs if self.decoder is None else self.decoder(outputs)

    def destandardise(self, standardised: np.ndarray) -> np.ndarray:
        """Raw features (N, F) of standardised ones (N, F).

        The thesis's 25 (:data:`eemc.lma.FEATURE_NAMES`, :attr:`magnitudes`) are clipped
        below at 0: they are distances, areas, volumes, speeds and acceleration magnitudes.
        The gait set's extras are not clipped: several are signed offsets (a trunk leaning
        back, a hand behind the pelvis or below it, a knee below the pelvis's level).
        """
        raw = self.scaler.mean + np.asarray(standardised, dtype=float) * self.scaler.scale
        return np.where(self.magnitudes, np.maximum(raw, 0.0), raw)

    def generate(self, pad) -> np.ndarray:
        """Raw LMA features: (F,) for one PAD (3,), (N, F) for PAD (N, 3).

        Raises:
            InputError: a PAD value outside [-1, 1], NaN, or the wrong shape.
        """
        single = np.ndim(pad) == 1
        features = self.destandardise(self.generate_standardised(pad))
        return features[0] if single else features


# ---------------------------------------------------------------------------
# Saving
# ---------------------------------------------------------------------------

def _labels(method: str, feature_names: Sequence[str], models: Mapping) -> dict:
    from eemc.lma import FEATURE_NAMES, FEATURE_SET_UNITS

    if tuple(feature_names) == FEATURE_NAMES:
        outputs = "the 25 LMA features in feature_names order (thesis Listing 5.1), raw units"
    else:
        outputs = (f"the {len(feature_names)} LMA features in feature_names order (the thesis's 25 of "
                   "Listing 5.1 first), raw units; only the thesis's 25 are clipped at 0")
    return {
        "inputs": list(PAD_NAMES),
        "input_range": [-1.0, 1.0],
        "input_meaning": "desired Pleasure, Arousal, Dominance (PAD model, thesis §2.6); values "
                         "outside the range are refused",
        "outputs": outputs,
        "units": {name: FEATURE_SET_UNITS.get(name, "") for name in feature_names},
        "method": method,
        "scaler": SCALER_FILE,
        "models": dict(models),
    }


def save_direct_generator(folder: str | os.PathLike, *, scaler: Standardizer, boosters: Sequence,
                          feature_names: Sequence[str], config: Mapping, metrics: Mapping,
                          data: Mapping, extra: Mapping | None = None) -> dict:
    """Write a Direct generator folder (F boosters ``.ubj``, scaler JSON, manifest); returns the manifest."""
    if len(boosters) != len(feature_names):
        raise ValueError(f"{len(boosters)} regressors for {len(feature_names)} features")
    models = {name: direct_model_file(i, name) for i, name in enumerate(feature_names)}
    with artifacts.ArtifactWriter(folder) as writer:
        for name, booster in zip(feature_names, boosters):
            writer.save_xgboost(models[name], booster)
        writer.save_json(SCALER_FILE, scaler.to_json())
        return writer.write_manifest(kind=MODEL_KINDS["direct"], feature_names=feature_names,
                                     labels=_labels("direct", feature_names, models), config=config,
                                     data=data, metrics=metrics, extra=extra)


def save_autoencoder_generator(folder: str | os.PathLike, *, scaler: Standardizer, latent_boosters: Sequence,
                               encoder, decoder, feature_names: Sequence[str], config: Mapping,
                               metrics: Mapping, data: Mapping, extra: Mapping | None = None) -> dict:
    """Write an AutoEncoder generator folder; returns the manifest.

    ``encoder`` and ``decoder`` are Keras models of built-in layers; the decoder must be
    Dense layers only (it is also written as ``decoder.npz`` for the numpy runtime).
    """
    stack = DenseStack.from_keras(decoder)
    if stack.input_dim != len(latent_boosters) or stack.output_dim != len(feature_names):
        raise ValueError(f"decoder maps {stack.input_dim} -> {stack.output_dim}, expected "
                         f"{len(latent_boosters)} -> {len(feature_names)}")
    latent_files = [latent_model_file(i) for i in range(len(latent_boosters))]
    models = {"latent": latent_files, "decoder": DECODER_KERAS_FILE, "decoder_weights": DECODER_NPZ_FILE,
              "decoder_activations": list(stack.activations), "encoder": ENCODER_KERAS_FILE,
              "latent_dim": len(latent_boosters)}
    with artifacts.ArtifactWriter(folder) as writer:
        for name, booster in zip(latent_files, latent_boosters):
            writer.save_xgboost(name, booster)
        writer.save_keras(DECODER_KERAS_FILE, decoder)
        writer.save_keras(ENCODER_KERAS_FILE, encoder)
        writer.save_npz(DECODER_NPZ_FILE, **stack.to_npz_arrays())
        writer.save_json(SCALER_FILE, scaler.to_json())
        return writer.write_manifest(kind=MODEL_KINDS["ae"], feature_names=feature_names,
                                     labels=_labels("ae", feature_names, models), config=config,
                                     data=data, metrics=metrics, extra=extra)


# ---------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------

def _load_boosters(artifact: artifacts.Artifact, names: Sequence[str], nthread: int) -> tuple:
    boosters = tuple(artifact.load_xgboost(name, nthread=nthread) for name in names)
    for name, booster in zip(names, boosters):
        if booster.num_features() != 3:
            raise InputError(f"model reads {booster.num_features()} inputs, expected 3 (P, A, D)",
                             artifact.folder / name)
    return boosters


def load_generator(method: str = DEFAULT_METHOD, folder: str | os.PathLike = DEFAULT_MODEL_DIR, *,
                   decoder_source: str = "npz", feature_names: Sequence[str] | None = None,
                   nthread: int = 1) -> Generator:
    """Load and verify a generator.

    Args:
        method: "ae" or "direct".
        folder: a generators folder holding ``ae/`` and ``direct/`` (default: the shipped
            ones), or one generator folder.
        decoder_source: AutoEncoder only: "npz" reads the decoder weights from
            ``decoder.npz`` (no TensorFlow); "keras" loads ``decoder.keras`` with
            ``safe_mode=True`` (imports TensorFlow) and copies its Dense weights.
        feature_names: expected ordered feature names; by default the manifest's when they
            are a known feature set (:data:`eemc.lma.FEATURE_SETS`: the thesis's 25 or the
            gait set's 49) and the one its ``extra.lma_config`` names (the thesis's 25 when
            it names none, as the shipped generators' do).
        nthread: XGBoost threads for prediction (one PAD at a time gains nothing from more).

    Raises:
        InputError: a missing, mismatching or corrupted model folder (any payload whose
            sha256 differs from the manifest's is refused before it is parsed).
    """
    check_method(method)
    if decoder_source not in DECODER_SOURCES:
        raise InputError(f"unknown decoder source {decoder_source!r}; choose one of {', '.join(DECODER_SOURCES)}")
    path = method_folder(folder, method)
    if feature_names is None:
        feature_names = _default_feature_names(path)
    artifact = artifacts.load_artifact(path, kind=MODEL_KINDS[method], feature_names=feature_names)
    manifest_path = artifact.folder / artifacts.MANIFEST_NAME
    models = artifact.manifest["labels"].get("models")
    scaler = Standardizer.from_json(artifact.load_json(SCALER_FILE), artifact.path(SCALER_FILE))
    decoder = None
    try:
        if method == "direct":
            booster_files = [models[name] for name in artifact.feature_names]
        else:
            booster_files = list(models["latent"])
            activations = list(models["decoder_activations"])
    except (KeyError, TypeError):
        raise InputError("corrupted manifest: labels.models does not name every regressor", manifest_path) from None
    boosters = _load_boosters(artifact, booster_files, nthread)
    if method == "ae":
        if decoder_source == "npz":
            decoder = DenseStack.from_npz_arrays(artifact.load_npz(DECODER_NPZ_FILE), activations,
                                                 artifact.path(DECODER_NPZ_FILE))
        else:
            configure_tensorflow()
            keras_path = artifact.path(DECODER_KERAS_FILE)
            decoder = DenseStack.from_keras(artifact.load_keras(DECODER_KERAS_FILE), keras_path)
    try:
        return Generator(method=method, feature_names=artifact.feature_names, scaler=scaler,
                         boosters=boosters, decoder=decoder, manifest=artifact.manifest)
    except ValueError as exc:
        raise InputError(f"inconsistent model folder ({exc})", artifact.folder) from None


def _default_feature_names(folder: Path) -> tuple[str, ...]:
    """The feature names a generator folder may hold without the caller naming them: the
    feature set its manifest's ``extra.lma_config`` names (the thesis's 25 by default), when the
    manifest's ``feature_names`` are a known feature set; the thesis's 25 otherwise (so that
    :func:`eemc.artifacts.load_artifact` says which feature differs)."""
    from eemc.lma import FEATURE_NAMES, FEATURE_SETS, LMAConfig

    manifest = artifacts.read_manifest_json(folder)   # a missing folder or manifest is said here
    names = manifest.get("feature_names")
    if not isinstance(names, list) or tuple(names) not in FEATURE_SETS.values():
        return FEATURE_NAMES
    configured = LMAConfig.from_manifest(manifest, "the generator")
    if tuple(names) != configured.feature_names:
        raise InputError(f"corrupted manifest: its {len(names)} feature_names are not the "
                         f"{configured.feature_set!r} feature set its extra.lma_config names "
                         f"({configured.num_features} features)", folder / artifacts.MANIFEST_NAME)
    return tuple(names)


_CACHE: dict[tuple[str, str, str], Generator] = {}


def generate(pad, method: str = DEFAULT_METHOD, folder: str | os.PathLike = DEFAULT_MODEL_DIR) -> np.ndarray:
    """Raw LMA features for ``pad`` with ``method``: (F,) for (3,), (N, F) for (N, 3).

    Loads the generator on first use and keeps it (one per method and folder); call
    :func:`load_generator` at start-up to pay the loading time there instead.
    """
    check_method(method)
    key = (method, str(Path(folder).resolve()), "npz")
    generator = _CACHE.get(key)
    if generator is None:
        generator = _CACHE[key] = load_generator(method, folder)
    return generator.generate(pad)


# ---------------------------------------------------------------------------
# TensorFlow set-up (only where Keras is needed)
# ---------------------------------------------------------------------------

def configure_tensorflow(threads: int = 1) -> None:
    """Import TensorFlow quietly and fix its thread pools (the machine is shared; STYLE.md).

    Thread pools can only be set before TensorFlow runs its first operation; later
    calls leave them as they are.
    """
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    try:
        import tensorflow as tf
    except ImportError:
        raise ImportError("the AutoEncoder's Keras model needs TensorFlow and Keras: "
                          "pip install tensorflow-cpu keras") from None
    try:
        tf.config.threading.set_intra_op_parallelism_threads(int(threads))
        tf.config.threading.set_inter_op_parallelism_threads(int(threads))
    except RuntimeError:
        pass  # TensorFlow already initialised: its pools are fixed

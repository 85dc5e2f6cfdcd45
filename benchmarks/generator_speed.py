"""Start-up and per-call cost of the PAD -> LMA generators (targets: a few seconds; <= 20 ms a call).

    python benchmarks/generator_speed.py [--model models/generators] [--repeats 5] [--calls 2000]

Start-up is measured in fresh processes (imports are part of it: XGBoost, and
TensorFlow when the decoder comes from ``decoder.keras``), ``--repeats`` times each:

- ``import``: ``import eemc.generators`` (numpy, XGBoost is imported by loading);
- ``load``: :func:`eemc.generators.load_generator` (XGBoost import, manifest and sha256
  checks, boosters, scaler, decoder);
- ``process``: the whole child process, interpreter start to exit, as the parent sees it.

Per call: :meth:`Generator.generate` for one random PAD at a time, after loading,
``--calls`` times; and for comparison the Keras decoder called directly
(``model(x)`` and ``model.predict(x)``) on one latent vector.  Medians (and the
99th percentile of the calls) are printed.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CHILD = r"""
import json, sys, time
start = time.perf_counter()
sys.path.insert(0, {root!r})
import eemc.generators as gen
imported = time.perf_counter()
generator = gen.load_generator({method!r}, {model!r}, decoder_source={source!r})
loaded = time.perf_counter()
generator.generate((0.1, 0.6, 0.4))
first = time.perf_counter()
print(json.dumps({{"import": imported - start, "load": loaded - imported, "first_call": first - loaded}}))
"""

CASES = (("direct", "npz"), ("ae", "npz"), ("ae", "keras"))
"""(method, decoder source); the decoder source only matters for the AutoEncoder."""


def startup(method: str, model: Path, source: str, repeats: int) -> dict[str, float]:
    """Median seconds of each start-up phase over ``repeats`` fresh processes."""
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        output = subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT), method=method, model=str(model),
                                                                    source=source)],
                                check=True, capture_output=True, text=True,
                                env={"TF_CPP_MIN_LOG_LEVEL": "3", "PATH": "/usr/bin:/bin"}).stdout
        total = time.perf_counter() - start
        runs.append({**json.loads(output.strip().splitlines()[-1]), "process": total})
    return {key: statistics.median(run[key] for run in runs) for key in runs[0]}


def per_call(method: str, model: Path, calls: int, seed: int = 0) -> dict[str, float]:
    from eemc.generators import load_generator

    generator = load_generator(method, model)
    pads = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(calls, 3))
    generator.generate(pads[0])
    costs = np.empty(calls)
    clock = time.perf_counter
    for i, pad in enumerate(pads):
        start = clock()
        generator.generate(pad)
        costs[i] = clock() - start
    return {"median_ms": 1000 * float(np.median(costs)), "p99_ms": 1000 * float(np.percentile(costs, 99))}


def keras_calls(model: Path, calls: int) -> dict[str, float]:
    """The decoder as a Keras model: ``model(x)`` and ``model.predict(x)`` on one latent vector."""
    from eemc import artifacts, generators

    generators.configure_tensorflow(1)
    decoder = artifacts.load_artifact(generators.method_folder(model, "ae"),
                                      kind=generators.MODEL_KINDS["ae"]).load_keras(generators.DECODER_KERAS_FILE)
    latent = np.zeros((1, decoder.input_shape[-1]), dtype=np.float32)
    decoder(latent)
    decoder.predict(latent, verbose=0)
    result = {}
    for name, function, count in (("model(x)", lambda: decoder(latent), calls),
                                  ("model.predict(x)", lambda: decoder.predict(latent, verbose=0), max(10, calls // 20))):
        costs = []
        for _ in range(count):
            start = time.perf_counter()
            function()
            costs.append(time.perf_counter() - start)
        result[name] = 1000 * statistics.median(costs)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=ROOT / "models" / "generators")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--no-keras", action="store_true", help="skip the Keras decoder comparison")
    args = parser.parse_args(argv)

    print(f"start-up, median of {args.repeats} fresh processes (seconds)")
    print(f"{'method':8s} {'decoder':8s} {'import':>8s} {'load':>8s} {'1st call':>9s} {'process':>8s}")
    for method, source in CASES:
        times = startup(method, args.model, source, args.repeats)
        decoder = source if method == "ae" else "-"
        print(f"{method:8s} {decoder:8s} {times['import']:8.3f} {times['load']:8.3f} {times['first_call']:9.4f} "
              f"{times['process']:8.3f}", flush=True)
    print(f"\nper generate() call, one PAD, {args.calls} calls after loading (milliseconds)")
    for method in ("direct", "ae"):
        costs = per_call(method, args.model, args.calls)
        print(f"{method:8s} median {costs['median_ms']:.3f}  p99 {costs['p99_ms']:.3f}", flush=True)
    if not args.no_keras:
        print("\nfor comparison, the AutoEncoder's decoder as a Keras model, one latent vector (milliseconds)")
        for name, cost in keras_calls(args.model, min(args.calls, 500)).items():
            print(f"{name:18s} median {cost:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

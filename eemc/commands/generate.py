"""``python -m eemc generate --pad P A D [--pad P A D ...] [--method ae|direct] [--json]``.

The LMA features a motion with each desired emotion would have (thesis §4.3.1),
from the trained generators (:mod:`eemc.generators`).  With ``--json``, one line
per PAD::

    {"pad": [p, a, d], "method": "ae", "lma_features": [F numbers]}

features in the generator's ``feature_names`` order (the shipped generators: the 25 of thesis
Listing 5.1; a ``gait`` generator: those 25, then the 24 gait features) and
:data:`eemc.lma.FEATURE_SET_UNITS`.  Saved as ``.jsonl`` these lines are Listing 5.1 records
(``lma_features``) that ``python -m eemc classify`` reads with a classifier of the same feature set.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from eemc.generators import DECODER_SOURCES, DEFAULT_METHOD, DEFAULT_MODEL_DIR, METHODS

HELP = "Generate the LMA features of desired emotions (PAD -> LMA, Direct or AutoEncoder)."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--pad", nargs=3, type=float, action="append", required=True,
                        metavar=("P", "A", "D"),
                        help="desired Pleasure, Arousal, Dominance, each in [-1, 1]; repeat for more")
    parser.add_argument("--method", "--ms", dest="method", choices=METHODS, default=DEFAULT_METHOD,
                        help="generation method: ae (AutoEncoder, default; --ms as in thesis Table 6.1) or direct")
    parser.add_argument("--json", action="store_true",
                        help="one JSON line per PAD: {\"pad\", \"method\", \"lma_features\"}")
    parser.add_argument("--model", type=Path, default=DEFAULT_MODEL_DIR,
                        help=f"generators folder holding ae/ and direct/ (default {DEFAULT_MODEL_DIR})")
    parser.add_argument("--decoder", choices=DECODER_SOURCES, default="npz",
                        help="AutoEncoder decoder weights: npz (default, no TensorFlow) or keras "
                             "(decoder.keras, loaded with safe_mode=True)")


def run(args: argparse.Namespace) -> int:
    from eemc.generators import check_pad, load_generator
    from eemc.lma import FEATURE_SET_UNITS

    pads = check_pad(args.pad)  # every PAD is checked before anything is printed
    generator = load_generator(args.method, args.model, decoder_source=args.decoder)
    features = generator.generate(pads)
    for pad, row in zip(pads, features):
        if args.json:
            print(json.dumps({"pad": pad.tolist(), "method": args.method,
                              "lma_features": [float(value) for value in row]}), flush=True)
            continue
        print(f"PAD ({pad[0]:+.3f}, {pad[1]:+.3f}, {pad[2]:+.3f}) via {args.method}:")
        for number, (name, value) in enumerate(zip(generator.feature_names, row), start=1):
            print(f"  f{number:<2d} {name:32s} {value:10.5f} {FEATURE_SET_UNITS.get(name, '')}".rstrip())
    return 0

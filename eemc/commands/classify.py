"""``python -m eemc classify FILE... [--json] [--plot OUT.png]``: the emotion of motions or
LMA feature files.

Each FILE is a DeepMimic motion (.json/.txt), a BVH file, or LMA feature sets in
thesis Listing 5.1 format (.json list or .jsonl lines).  The runtime classifier
(:class:`eemc.classifier.EmotionClassifier`) predicts batches of feature sets and
a final PAD by Algorithm 4.2, with the closest of the ten preset emotions.  A FILE
that cannot be read is reported on stderr and the rest are read; the exit code is then 2.
``--plot`` (one FILE) also draws the reading: P, A and D per batch, and the PAD plane the
control window shows (:mod:`eemc.pad_plot`), written without a display (Agg).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from eemc.classifier import DEFAULT_BATCH_SIZE, DEFAULT_MODEL_DIR

HELP = "Read the emotion (PAD and closest preset) of motions or LMA feature files."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", type=Path, metavar="FILE",
                        help="motion (.json/.txt DeepMimic, .bvh) or LMA feature file (.json/.jsonl)")
    parser.add_argument("--json", action="store_true",
                        help="one JSON object per input file and line, in input order")
    parser.add_argument("--model", type=Path, default=DEFAULT_MODEL_DIR,
                        help=f"classifier model folder (default {DEFAULT_MODEL_DIR})")
    parser.add_argument("--batch-size", type=int, default=DEFAULT_BATCH_SIZE,
                        help=f"feature sets per prediction batch (default {DEFAULT_BATCH_SIZE})")
    parser.add_argument("--plot", type=Path, default=None, metavar="OUT.png",
                        help="also draw the reading of the (one) FILE: P, A, D per batch and "
                             "the PAD plane (.png, .svg or .pdf)")


def _format_pad(pad) -> str:
    return "  ".join(f"{name} {value:+.3f}" for name, value in zip("PAD", pad))


def run(args: argparse.Namespace) -> int:
    from eemc.classifier import classify_file, load_pad_regressor
    from eemc.errors import InputError

    if args.batch_size < 1:
        raise InputError(f"--batch-size must be at least 1, not {args.batch_size}")
    if args.plot is not None:
        from eemc.files import check_output
        from eemc.pad_plot import PLOT_SUFFIXES

        if len(args.files) != 1:
            raise InputError(f"--plot draws one FILE, not {len(args.files)}")
        check_output(args.plot, "--plot", PLOT_SUFFIXES, tuple(args.files))
    regressor = load_pad_regressor(args.model)
    failed = 0
    for path in args.files:
        try:
            result = classify_file(regressor, path, batch_size=args.batch_size)
        except InputError as exc:      # report it and read the rest (as grep and linters do)
            print(f"error: {exc}", file=sys.stderr, flush=True)
            failed += 1
            continue
        if args.plot is not None:
            from eemc.pad_plot import save_classification_plot

            save_classification_plot(result, args.plot, path.name)
        if args.json:
            print(json.dumps({"file": str(path), **result.to_json()}), flush=True)
            continue
        print(f"{path}")
        start = 0
        for batch in result.batches:
            end = start + batch.num_feature_sets
            print(f"  batch {batch.index + 1:3d}  sets {start + 1:4d}-{end:<4d}  {_format_pad(batch.pad)}"
                  f"  {batch.emotion} ({batch.distance:.3f}, {batch.colour})")
            start = end
        final = result.final
        print(f"  final      {final.num_feature_sets:4d} sets  {_format_pad(final.pad)}"
              f"  -> {final.emotion} (SSE {final.distance:.3f}, {final.colour})", flush=True)
    return 2 if failed else 0

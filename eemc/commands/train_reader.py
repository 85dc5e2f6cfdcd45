"""``python -m eemc train reader --data-dir DIR``: the independent emotion reader.

Runs :func:`eemc.pose_reader.train_reader` on the Bandai walks and runs under DIR and
writes the reader's folder (default ``models/reader``): a check the reports read edits
with beside the classifier (``docs/evaluation.md``).
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

HELP = "Train the independent emotion reader (pose and rhythm, not LMA) on the Bandai walks and runs."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from eemc.pose_reader import DEFAULT_READER_DIR, ReaderConfig

    defaults = ReaderConfig()
    parser.add_argument("--data-dir", type=Path, required=True,
                        help="the Bandai dataset folder (searched for walk and run BVH clips)")
    parser.add_argument("--out", type=Path, default=DEFAULT_READER_DIR,
                        help=f"folder to write (default {DEFAULT_READER_DIR})")
    parser.add_argument("--segment-seconds", type=float, default=defaults.segment_seconds,
                        help=f"length of the stretches the reader reads (default {defaults.segment_seconds})")
    parser.add_argument("--seed", type=int, default=defaults.seed,
                        help="seed of the take-out folds (default 0)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")


def run(args: argparse.Namespace) -> int:
    from eemc.commands.train import make_config
    from eemc.pose_reader import ReaderConfig, train_reader

    config = make_config(ReaderConfig, {"segment_seconds": args.segment_seconds,
                                        "hop_seconds": 0.5 * args.segment_seconds,
                                        "seed": args.seed})
    command = "python -m eemc " + " ".join(shlex.quote(arg) for arg in sys.argv[1:])
    train_reader(args.data_dir, args.out, config, jobs=args.jobs,
                 log=lambda message: print(message, flush=True), command=command)
    print(f"wrote {args.out}")
    return 0

"""``python -m eemc dataset build|analyse``: the training dataset (thesis §5.1, Fig. 5.2)."""
from __future__ import annotations

import argparse
import shlex
import sys

from eemc.commands import add_backend_arguments

HELP = "build the LMA training dataset from the Bandai clips, or analyse it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    build = actions.add_parser("build", help="convert every Bandai locomotion clip, extract "
                                             "and label its LMA feature sets")
    build.add_argument("--data-dir", required=True, metavar="DIR",
                       help="the Bandai dataset folder (searched recursively for .bvh)")
    build.add_argument("-o", "--output", default="data/lma_dataset.csv.gz",
                       metavar="FILE.csv.gz", help="dataset table (manifest goes beside it)")
    build.add_argument("--jobs", type=int, default=None,
                       help="worker processes (default: all CPU cores)")
    add_backend_arguments(build, "the clips' extraction")
    build.add_argument("--pool-rate", type=float, default=-1.0, metavar="S",
                       help="seconds per feature set; -1: every 5 frames (default), -2: 15")
    build.add_argument("--feature-set", choices=("thesis", "gait"), default="thesis",
                       help="thesis: the 25 LMA features (default); gait: those and 24 gait "
                            "and posture features (docs/lma_features.md)")
    build.add_argument("--core-only", action="store_true",
                       help="only walk, run and dash (no walk-back/left/right, turns)")
    build.add_argument("--include-unlabelled", action="store_true",
                       help="also styles without an emotion (feminine, childish, chimpira, "
                            "musical), with an empty emotion and no PAD")
    build.add_argument("--limit", type=int, default=None, metavar="N",
                       help="only the first N clips (a quick check)")
    build.add_argument("--quiet", action="store_true", help="no progress bar")

    analyse = actions.add_parser("analyse", aliases=["analyze"],
                                 help="correlation of features with P, A, D (table + heat map; "
                                      "`analyze` works too, as in `study analyze`)")
    analyse.add_argument("dataset", nargs="?", default="data/lma_dataset.csv.gz")
    analyse.add_argument("--table", default="docs/feature_correlation.csv")
    analyse.add_argument("--image", default="docs/feature_correlation.png")
    analyse.add_argument("--core-only", action="store_true")


def run(args: argparse.Namespace) -> int:
    if args.action == "build":
        return _build(args)
    return _analyse(args)


def _build(args) -> int:
    from eemc import dataset
    from eemc.errors import InputError
    from eemc.lma import LMAConfig

    try:
        config = LMAConfig(pool_rate=args.pool_rate, feature_set=args.feature_set)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    contents = dataset.CORE_CONTENTS if args.core_only else dataset.LOCOMOTION_CONTENTS
    command = _command_line(args)
    summary = dataset.build_dataset(
        args.data_dir, args.output, config, jobs=args.jobs, contents=contents,
        include_unlabelled=args.include_unlabelled, limit=args.limit,
        progress=not args.quiet, command=command, backend=args.backend, address=args.address)
    print(f"{summary.num_rows} feature sets from {summary.num_clips} clips in "
          f"{summary.seconds:.1f} s -> {summary.output} (+ {summary.manifest.name})")
    for emotion, count in summary.rows_per_emotion.items():
        print(f"  {emotion:12s} {count:6d}")
    for skipped in summary.skipped:
        print(f"  skipped {skipped['clip_id']}: {skipped['reason']}", file=sys.stderr)
    return 0


def _command_line(args) -> str:
    """The command that rebuilds this dataset (recorded in its manifest)."""
    words = ["python", "-m", "eemc", "dataset", "build", "--data-dir", args.data_dir,
             "-o", args.output]
    if args.pool_rate != -1.0:
        words += ["--pool-rate", repr(args.pool_rate)]
    if args.feature_set != "thesis":
        words += ["--feature-set", args.feature_set]
    for flag in ("core_only", "include_unlabelled"):
        if getattr(args, flag):
            words.append("--" + flag.replace("_", "-"))
    if args.limit is not None:
        words += ["--limit", str(args.limit)]
    return shlex.join(words)


def _analyse(args) -> int:
    from eemc.dataset import CORE_CONTENTS
    from eemc.feature_analysis import analyse_dataset_file, format_summary

    analysis = analyse_dataset_file(args.dataset, args.table, args.image,
                                    contents=CORE_CONTENTS if args.core_only else None)
    print(format_summary(analysis))
    print(f"wrote {args.table} and {args.image}")
    return 0

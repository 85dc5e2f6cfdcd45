"""Correlation of the LMA features with P, A, D and with each other (thesis §4.2.1, §5.3).

    python scripts/feature_analysis.py [--dataset data/lma_dataset.csv.gz]
        [--table docs/feature_correlation.csv] [--image docs/feature_correlation.png]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from eemc.dataset import CORE_CONTENTS  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.feature_analysis import analyse_dataset_file, format_summary  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/lma_dataset.csv.gz")
    parser.add_argument("--table", default="docs/feature_correlation.csv")
    parser.add_argument("--image", default="docs/feature_correlation.png")
    parser.add_argument("--core-only", action="store_true",
                        help=f"only {', '.join(CORE_CONTENTS)} clips")
    args = parser.parse_args(argv)
    try:
        analysis = analyse_dataset_file(args.dataset, args.table, args.image,
                                        contents=CORE_CONTENTS if args.core_only else None)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_summary(analysis))
    print(f"wrote {args.table} and {args.image}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

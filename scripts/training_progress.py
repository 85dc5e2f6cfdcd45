"""Print where a training run stands: ``python scripts/training_progress.py models/policies/walk``.

Iterations, samples, wall-clock hours, the last and best evaluation survival
(seconds, test mode) and the first iteration/samples/hours at which the
evaluation survived 5, 10 and 20 s (:func:`spacetime.launch.progress_summary`).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a run folder (with log.csv)")
    args = parser.parse_args(argv)
    from eemc.errors import InputError
    from spacetime.launch import progress_summary

    try:
        print(json.dumps(progress_summary(args.run_dir), indent=2))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

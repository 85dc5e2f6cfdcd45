"""Regenerate docs/evaluation.md and docs/evaluation/*.png (thin wrapper around
:func:`eemc.study.evaluation.write_evaluation`).

    python scripts/evaluate.py [--data-dir /work/shared/datasets/bandai] [--per-emotion 5]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.errors import InputError  # noqa: E402
from eemc.study.evaluation import BANDAI_DIR, REPOSITORY, write_evaluation  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPOSITORY / "docs" / "evaluation.md")
    parser.add_argument("--data-dir", type=Path, default=BANDAI_DIR if BANDAI_DIR.is_dir() else None,
                        help="Bandai BVH folder for the reference mocap (default: the shared "
                             "copy where it exists, else the test fixtures)")
    parser.add_argument("--per-emotion", type=int, default=5,
                        help="reference mocap clips per emotion (default 5)")
    parser.add_argument("--policy-seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    try:
        sections = write_evaluation(args.out, data_dir=args.data_dir, per_emotion=args.per_emotion,
                                    policy_seconds=args.policy_seconds,
                                    say=lambda m: print(m, file=sys.stderr, flush=True))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    missing = sum(len(s.missing) for s in sections)
    print(f"wrote {args.out} ({missing} missing figure(s) listed in it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

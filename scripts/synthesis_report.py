"""Neutral walk and run x six emotions, judged by the classifier; writes docs/synthesis_results.md
and docs/synthesis_<emotion>.gif.

    python scripts/synthesis_report.py [--methods ae direct] [--no-render]

A thin wrapper around :func:`eemc.results.synthesis_report.synthesis_report`.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.results.synthesis_report import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())

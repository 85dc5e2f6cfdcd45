"""The style method's generalisation test and DeepMimic baselines; writes docs/style_results.md
and docs/style_vs_rules_<emotion>.png.

    python scripts/style_report.py [--no-render] [--style-model FOLDER]

A thin wrapper around :func:`eemc.results.style_report.style_report`.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.results.style_report import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())

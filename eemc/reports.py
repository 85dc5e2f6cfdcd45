"""What a training run writes beside its models: figures, a JSON report and a Markdown results table.

Shared by the results reports (:mod:`eemc.results`): the synthesis and style reports
and the reports of the classifier's and the generators' training.
Every file is written to a temporary name and renamed (STYLE.md §9), so a
failed run leaves the previous figures and report in place.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Callable, Mapping

from eemc import artifacts
from eemc.files import atomic_path, atomic_write


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no window, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure, path: str | os.PathLike, dpi: int = 110) -> None:
    """Write ``figure`` to ``path`` (its suffix picks the format), then close it."""
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=dpi)
    pyplot().close(figure)


def write_report(docs_dir: Path, report: Mapping, report_file: str, results_file: str,
                 results_markdown: Callable[[Mapping], str],
                 log: Callable[[str], None] | None = None, *, indent: int = 1) -> None:
    """``docs_dir/report_file`` (the report as JSON, ``indent`` spaces a level) and
    ``docs_dir/results_file`` (``results_markdown(report)``); then say so in ``log``."""
    with atomic_write(docs_dir / report_file, encoding="utf-8") as handle:
        json.dump(artifacts.jsonable(report), handle, indent=indent)
        handle.write("\n")
    with atomic_write(docs_dir / results_file, encoding="utf-8") as handle:
        handle.write(results_markdown(report))
    if log is not None:
        log(f"report, results table and figures written under {docs_dir}")

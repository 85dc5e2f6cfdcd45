"""``python -m eemc train TARGET ...``: train one of EEMC's models.

Each target is a module with the same shape as a verb (``HELP``,
``add_arguments(parser)``, ``run(args) -> int``), listed in :data:`TARGETS`.
The helpers below are what the targets share: the ``--docs`` option, the
configuration's input check, and the call of the training function, then of its
report (:mod:`eemc.results`).
"""
from __future__ import annotations

import argparse
import importlib
import shlex
import sys
from pathlib import Path
from typing import Any, Callable

HELP = ("Train a model: `train classifier`, `train softmax-classifier`, `train generators`, "
        "`train style` or `train reader`.")

TARGETS: dict[str, str] = {
    "classifier": "eemc.commands.train_classifier",
    "generators": "eemc.commands.train_generators",
    "style": "eemc.commands.train_style",
    "softmax-classifier": "eemc.commands.train_softmax",
    "reader": "eemc.commands.train_reader",
}
"""Target name -> module implementing it."""

DEFAULT_DOCS_DIR = Path(__file__).resolve().parents[2] / "docs"
"""Where a training run's report, results table and figures go by default."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    targets = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    for target, module_name in TARGETS.items():
        module = importlib.import_module(module_name)
        sub = targets.add_parser(target, help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(_run_target=module.run)


def run(args: argparse.Namespace) -> int:
    return int(args._run_target(args) or 0)


# ---------------------------------------------------------------------------
# Shared by the targets
# ---------------------------------------------------------------------------

def add_docs_argument(parser: argparse.ArgumentParser) -> None:
    """``--docs``: the folder for the report, results table and figures, or 'none'."""
    parser.add_argument("--docs", type=Path, default=DEFAULT_DOCS_DIR,
                        help="folder for the report, results table and figures; 'none' to skip")


def make_config(config_class: type, values: dict):
    """``config_class(**values)``; a value it refuses is an InputError naming the problem."""
    try:
        return config_class(**values)
    except ValueError as exc:
        from eemc.errors import InputError

        raise InputError(f"bad training option: {exc}") from None


def run_training(train: Callable[..., Any], write_report: Callable[..., None], source: Path,
                 args: argparse.Namespace, config, **options):
    """``train(source, args.out, config, **options)``, logging to stdout, then
    ``write_report(result, args.docs)`` unless ``--docs none``; the training's result.

    The result's report records the command line that started the run.
    """
    def log(message: str) -> None:
        print(message, flush=True)

    command = "python -m eemc " + " ".join(shlex.quote(arg) for arg in sys.argv[1:])
    result = train(source, args.out, config, log=log, command=command, **options)
    if str(args.docs).lower() != "none":
        write_report(result, args.docs, log)
    return result

"""``python -m eemc train TARGET ...``: train one of EEMC's models.

Each target is a module with the same shape as a verb (``HELP``,
``add_arguments(parser)``, ``run(args) -> int``), listed in :data:`TARGETS`.
"""
from __future__ import annotations

import argparse
import importlib

HELP = "Train a model: `train classifier` (LMA -> PAD regressors)."

TARGETS: dict[str, str] = {
    "classifier": "eemc.commands.train_classifier",
    "generators": "eemc.commands.train_generators",
}
"""Target name -> module implementing it."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    targets = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    for target, module_name in TARGETS.items():
        module = importlib.import_module(module_name)
        sub = targets.add_parser(target, help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(_run_target=module.run)


def run(args: argparse.Namespace) -> int:
    return int(args._run_target(args) or 0)

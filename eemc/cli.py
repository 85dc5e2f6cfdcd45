"""``python -m eemc VERB``: the command line.

Each verb lives in its own module under :mod:`eemc.commands` with ``HELP`` (one
line), ``add_arguments(parser)`` and ``run(args) -> int``.  Verbs call the same
library functions the GUI calls.  Bad input (:class:`eemc.errors.InputError`)
is printed as one line on stderr with exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from eemc.errors import InputError

VERBS: dict[str, str] = {
    "convert": "eemc.commands.convert",
    "export": "eemc.commands.export",
    "info": "eemc.commands.info",
    "render": "eemc.commands.render",
    "play": "eemc.commands.play",
    "train": "eemc.commands.train",
    "classify": "eemc.commands.classify",
    "extract": "eemc.commands.extract",
    "dataset": "eemc.commands.dataset",
}
"""Verb name -> module implementing it."""

EXIT_BAD_INPUT = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m eemc",
        description="EEMC, the Emotionally Expressive Motion Controller.")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for verb, module_name in VERBS.items():
        module = importlib.import_module(module_name)
        sub = verbs.add_parser(verb, help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130

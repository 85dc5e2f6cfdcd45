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
    "generate": "eemc.commands.generate",
    "extract": "eemc.commands.extract",
    "dataset": "eemc.commands.dataset",
    "synthesize": "eemc.commands.synthesize",
    "study": "eemc.commands.study",
}
"""Verb name -> module implementing it."""

EXIT_BAD_INPUT = 2


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; with ``selected``, only that verb's module is imported.

    Verb modules can be heavy (TensorFlow, XGBoost); importing only the verb
    being run keeps every other verb fast and independent of them.
    """
    parser = argparse.ArgumentParser(
        prog="python -m eemc",
        description="EEMC, the Emotionally Expressive Motion Controller.")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for verb, module_name in VERBS.items():
        if selected is not None and verb != selected:
            verbs.add_parser(verb, help=f"see `python -m eemc {verb} --help`")
            continue
        module = importlib.import_module(module_name)
        sub = verbs.add_parser(verb, help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(_run=module.run)
    return parser


def _selected_verb(argv: list[str]) -> str | None:
    """The verb named on the command line (the first non-option word), if it is one of ours."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in VERBS else None
    return None


def _terminated(signum, frame) -> None:
    """SIGTERM as an exception, so that every ``finally`` and atomic writer in flight
    removes its temporary files on the way out (exit 143, as a shell reports it)."""
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_selected_verb(argv))
    args = parser.parse_args(argv)
    import signal
    import threading

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        return int(args._run(args) or 0)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        # a disk that fills up or a file that vanishes while a verb writes (everything that
        # can be checked beforehand is: eemc.files.check_output)
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)

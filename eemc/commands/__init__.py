"""One module per ``python -m eemc`` verb (see :mod:`eemc.cli`), and what the verbs share."""
from __future__ import annotations

import argparse


def add_overwrite_input(parser: argparse.ArgumentParser) -> None:
    """``--overwrite-input``: let the output be the input file (refused otherwise, as
    ffmpeg refuses without ``-y``: writing it destroys the input)."""
    parser.add_argument("--overwrite-input", action="store_true",
                        help="allow the output to be the input file (it is replaced)")


def guarded_inputs(args: argparse.Namespace, *paths) -> tuple:
    """The input paths an output must differ from: none with ``--overwrite-input``."""
    return () if getattr(args, "overwrite_input", False) else tuple(paths)


def add_backend_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    """``--backend local|ray`` and ``--address``: where ``what`` run
    (:func:`eemc.parallel.process_map`)."""
    from eemc.parallel import BACKENDS

    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help=f"run {what} on local worker processes (default) or as Ray tasks "
                             "(pip install -e .[ray])")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="with --backend ray: a running Ray to join (e.g. ray://head:10001); "
                             "default: start one on this machine")

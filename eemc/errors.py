"""Error types shared by the library and the command line."""
from __future__ import annotations


class InputError(ValueError):
    """Bad user input: a malformed file, a wrong skeleton, NaN, an out-of-range value.

    The message is one sentence naming the file (when there is one) and the
    problem; the CLI prints it without a traceback and exits with code 2.
    """

    def __init__(self, message: str, path: str | None = None):
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path else message)

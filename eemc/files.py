"""Output files: checked before any work (:func:`check_output`), written atomically
(:func:`atomic_write`), so they appear complete or not at all."""
from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path
from typing import Iterator, IO


def _default_mode() -> int:
    """The permission bits a plain ``open(path, "w")`` would give (0666 minus the umask)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def sha256_of_file(path: str | os.PathLike) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", **open_kwargs) -> Iterator[IO]:
    """Open a temporary file beside ``path``; rename it over ``path`` on success.

    On any exception the temporary file is removed and ``path`` is untouched.
    Parent folders are created.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    with _replacing(tmp, target):
        with os.fdopen(fd, mode, **open_kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for libraries that write files themselves.

    The temporary keeps ``path``'s suffix (writers choose formats by it) and is
    renamed over ``path`` when the block succeeds, removed otherwise.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    with _replacing(tmp, target):
        yield Path(tmp)


@contextlib.contextmanager
def _replacing(tmp: str, target: Path) -> Iterator[None]:
    """Rename ``tmp`` over ``target`` (with the default file mode) when the block succeeds;
    remove ``tmp`` when it raises."""
    try:
        yield
        os.chmod(tmp, _default_mode())  # mkstemp creates 0600 files
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def check_output(path: str | os.PathLike, what: str, suffixes: tuple[str, ...] = (),
                 inputs: tuple = ()) -> Path:
    """``path`` if the file can be written there, checked before any work.

    Refuses a suffix not in ``suffixes`` (when given), a folder as the path, a missing
    or unwritable folder (probed by creating and removing a temporary file, which also
    works for root, for whom ``os.access`` says yes to everything), and a path that is
    one of the ``inputs`` (writing it would destroy the input).

    Raises:
        InputError: naming ``path`` and the problem.
    """
    from eemc.errors import InputError

    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(f"{what} must end in {' or '.join(suffixes)}", path)
    if path.is_dir():
        raise InputError(f"{what} is a folder, not a file", path)
    for source in inputs:
        if source is not None and _same_file(path, Path(source)):
            raise InputError(f"{what} is the input file; writing it would destroy the input", path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"cannot write {what}: the folder {folder} does not exist", path)
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise InputError(f"cannot write {what} there ({exc.strerror or exc})", path) from None
    os.close(fd)
    os.unlink(probe)
    return path


def _same_file(a: Path, b: Path) -> bool:
    if a.exists() and b.exists():
        return os.path.samefile(a, b)
    return a.resolve() == b.resolve()


def read_text_file(path: str | os.PathLike) -> str:
    """The text of a UTF-8 file; InputError naming it when it is missing, unreadable or not
    text (every reader of user files starts here)."""
    from eemc.errors import InputError

    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", path) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not a text file (byte {exc.start} is not UTF-8)", path) from None
    except OSError as exc:
        raise InputError(f"cannot read the file ({exc.strerror or exc.__class__.__name__})",
                         path) from None


def shown_path(path: str | os.PathLike, root: str | os.PathLike) -> str:
    """``path`` resolved, relative to ``root`` where it is inside it (as files written for
    the repository name their inputs), else absolute."""
    resolved, root = Path(path).resolve(), Path(root).resolve()
    return str(resolved.relative_to(root)) if resolved.is_relative_to(root) else str(resolved)

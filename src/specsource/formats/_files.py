"""File-system helpers of the ray-file writers, the sidecars and the readers (internal).

Everything specsource writes goes first to a temporary file beside its target,
``.<name>.<pid>.<n>.tmp``, created exclusively, and is renamed onto the final name only
once it is complete (see :class:`~specsource.formats.writer.RayWriter`).
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import BinaryIO

from specsource.errors import RayFileError

__all__ = ["check_target", "create_temp", "os_reason", "unlink_quietly", "write_temp_text"]

_TEMP_COUNTER = itertools.count()


def os_reason(exc: OSError) -> str:
    """The operating system's words for ``exc``, e.g. ``"Permission denied"``."""
    return exc.strerror or str(exc)


def unlink_quietly(path: Path) -> None:
    """Remove ``path`` if it exists; errors are ignored (this runs while cleaning up)."""
    try:
        path.unlink()
    except FileNotFoundError:
        pass
    except OSError:  # pragma: no cover - nothing better to do while cleaning up
        pass


def check_target(path: Path) -> Path:
    """The directory to write ``path`` in; RayFileError if it cannot be written there."""
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise RayFileError(path, f"output directory {directory} does not exist")
    if path.is_dir():
        raise RayFileError(path, "is a directory; expected a file name to write")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise RayFileError(path, f"output directory {directory} is not writable")
    return directory


def create_temp(path: Path) -> tuple[Path, BinaryIO]:
    """Create ``.<name>.<pid>.<n>.tmp`` beside ``path``, exclusively, opened for writing.

    RayFileError if ``path`` cannot be written (:func:`check_target`) or the file cannot
    be created.
    """
    directory = check_target(path)
    for _ in range(1000):
        tmp = directory / f".{path.name}.{os.getpid()}.{next(_TEMP_COUNTER)}.tmp"
        try:
            fd = os.open(
                tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666
            )
        except FileExistsError:
            continue
        except OSError as exc:
            raise RayFileError(
                path, f"cannot create a file in {directory}: {os_reason(exc)}"
            ) from exc
        return tmp, os.fdopen(fd, "wb")
    raise RayFileError(path, f"cannot create a temporary file in {directory}")  # pragma: no cover


def write_temp_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8, flushed to disk) to a new temporary file beside ``path``.

    Returns the temporary file, for the caller to rename onto ``path``; an OSError while
    writing removes it.
    """
    tmp, fh = create_temp(path)
    try:
        with fh:
            fh.write(text.encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        unlink_quietly(tmp)
        raise
    return tmp

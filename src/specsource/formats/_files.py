"""File-system helpers of the ray-file writers, the sidecars and the readers (internal).

Everything specsource writes goes first to a temporary file beside its target,
``.<name>.<pid>.<n>.tmp``, created exclusively, and is renamed onto the final name only
once it is complete (see :class:`~specsource.formats.writer.RayWriter`).
"""

from __future__ import annotations

import hashlib
import itertools
import os
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

from specsource.errors import OptionError, RayFileError

__all__ = [
    "check_output",
    "check_target",
    "create_temp",
    "file_sha256",
    "fsync_directory",
    "link_temp",
    "non_regular_kind",
    "os_reason",
    "same_file",
    "unlink_quietly",
    "write_temp_text",
]

#: Bytes read at a time when hashing a file.
_HASH_BLOCK = 1 << 20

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


def non_regular_kind(mode: int) -> str | None:
    """What a file of mode ``mode`` (an ``os.lstat`` ``st_mode``) is, unless a regular file.

    Parameters
    ----------
    mode
        ``st_mode`` from :func:`os.lstat` (so a symbolic link is seen as one).

    Returns
    -------
    str or None
        None for a regular file; else ``"directory"``, ``"symbolic link"``, ``"FIFO
        (named pipe)"``, ``"character device"``, ``"block device"``, ``"socket"`` or
        ``"special file"``.
    """
    if stat.S_ISREG(mode):
        return None
    for test, kind in (
        (stat.S_ISDIR, "directory"),
        (stat.S_ISLNK, "symbolic link"),
        (stat.S_ISFIFO, "FIFO (named pipe)"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
        (stat.S_ISSOCK, "socket"),
    ):
        if test(mode):
            return kind
    return "special file"


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether ``a`` and ``b`` name the same file: the same resolved path, or the same inode.

    Parameters
    ----------
    a, b
        Paths; either may not exist.

    Returns
    -------
    bool
        True when the resolved paths are equal, or both exist and share ``(st_dev,
        st_ino)`` (hard links, bind mounts, symbolic links).
    """
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _refuse_kind(path: Path, what: str, option: str) -> None:
    """OptionError when ``path`` exists and is not a regular file (links are not followed)."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OptionError(option, f"{what}: cannot check it: {os_reason(exc)}") from exc
    kind = non_regular_kind(mode)
    if kind is None:
        return
    if kind == "symbolic link":
        try:
            kind += f" to {os.readlink(path)}"
        except OSError:  # pragma: no cover - it was a link a moment ago
            pass
        raise OptionError(
            option,
            f"{what} is a {kind}; expected a regular file or a new name (give the target itself)",
        )
    raise OptionError(option, f"{what} is a {kind}; expected a regular file or a new name")


def check_output(
    path: str | os.PathLike[str],
    *,
    sidecar: str | os.PathLike[str] | None = None,
    protect: Iterable[str | os.PathLike[str] | None] = (),
    option: str = "--output",
) -> None:
    """Refuse an output path that writing (temporary file + rename) would make a mess of.

    An output, and its sidecar, must each be a regular file or absent: a directory, a
    symbolic link (replacing it would not write through it, and writing through it is
    not done), a FIFO, a device, a socket or another special file is refused, as is an
    output that is one of ``protect`` (the input) — by resolved path or by
    ``(st_dev, st_ino)`` — and a sidecar that is the output or one of ``protect``.

    Parameters
    ----------
    path
        The ray file to write.
    sidecar
        Its JSON sidecar, when one will be written.
    protect
        Files that must not be replaced (the input image); None entries are skipped.
    option
        The option to name in errors.

    Raises
    ------
    OptionError
        (``option``) naming the path, what it is and what was expected.
    """
    out = Path(os.fspath(path))
    _refuse_kind(out, str(out), option)
    guarded = [Path(os.fspath(p)) for p in protect if p is not None and os.fspath(p) != ""]
    for p in guarded:
        if same_file(out, p):
            raise OptionError(
                option, f"{out} is the input file {p}; expected a different output name"
            )
    if sidecar is None:
        return
    side = Path(os.fspath(sidecar))
    _refuse_kind(side, f"{out}: its sidecar {side}", option)
    if same_file(side, out):
        raise OptionError(
            option, f"{out}: its sidecar {side} is the output itself; expected another name"
        )
    for p in guarded:
        if same_file(side, p):
            raise OptionError(
                option, f"{out}: its sidecar {side} is the input file {p}; expected another name"
            )


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a whole file, as lower-case hex (what ``sha256sum`` prints).

    Parameters
    ----------
    path
        A readable file.

    Returns
    -------
    str
        64 hex digits.

    Raises
    ------
    OSError
        If the file cannot be read.
    """
    digest = hashlib.sha256()
    with open(path, "rb", buffering=0) as fh:
        buffer = bytearray(_HASH_BLOCK)
        view = memoryview(buffer)
        while n := fh.readinto(buffer):
            digest.update(view[:n])
    return digest.hexdigest()


def fsync_directory(directory: Path) -> None:
    """Flush a directory's entries (the renames in it) to disk; best effort, never raises."""
    flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)
    try:
        fd = os.open(directory, flags)
    except OSError:  # e.g. Windows, where directories cannot be opened
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - some file systems refuse
        pass
    finally:
        os.close(fd)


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


def link_temp(path: Path) -> Path | None:
    """Hard-link an existing ``path`` to a new temporary name beside it (a backup).

    Returns
    -------
    Path or None
        The new name, or None when ``path`` does not exist or cannot be linked.
    """
    for _ in range(1000):
        tmp = path.parent / f".{path.name}.{os.getpid()}.{next(_TEMP_COUNTER)}.tmp"
        try:
            os.link(path, tmp, follow_symlinks=False)
        except FileExistsError:
            continue
        except (OSError, NotImplementedError):
            return None
        return tmp
    return None  # pragma: no cover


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

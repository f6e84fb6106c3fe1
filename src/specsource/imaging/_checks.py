"""Checks shared by the still-image and video decoders (:mod:`.decode`, :mod:`.video`).

Everything a decoder verifies before it opens a file: that the path is a readable,
non-empty regular file, that the budgets are positive integers, that a frame size fits
them, and that a requested time is a number of seconds.  Every failure is an
:class:`~specsource.errors.ImageError` (about the file) or an
:class:`~specsource.errors.OptionError` (about an option) with a one-line message.
"""

from __future__ import annotations

import math
import operator
import os
import stat

from specsource.errors import ImageError, OptionError

__all__ = [
    "EXPECTED_FORMATS",
    "JOB_BYTES_PER_PIXEL",
    "VIDEO_SUFFIXES",
    "available_memory",
    "check_budget",
    "check_file",
    "check_integer",
    "check_memory",
    "check_size",
    "check_time",
    "is_video",
]

#: The formats named in messages (OpenImageIO reads a few more).
EXPECTED_FORMATS = "PNG, JPEG, BMP, GIF, TIFF, HDR, EXR"

#: Suffixes of video containers, decoded with PyAV (:mod:`specsource.imaging.video`).
VIDEO_SUFFIXES = frozenset(
    {".mov", ".mp4", ".m4v", ".avi", ".mkv", ".webm", ".mpg", ".mpeg", ".mxf", ".wmv", ".flv",
     ".ts", ".mts", ".m2ts", ".y4m"}
)  # fmt: skip


#: Memory a conversion holds at its peak per decoded pixel, besides the decoded samples:
#: the linear working-space copies (float32 and float64), the mask, the spectral model's
#: coefficients and the allocation's per-pixel power, counts and XYZ.  Measured with
#: ``/usr/bin/time -v specsource convert`` on 1024² and 2048² images (spectral: 184 bytes a
#: pixel for 8-bit PNG and float EXR alike; rgb3: about 90) and rounded up.
JOB_BYTES_PER_PIXEL = 192


def available_memory() -> tuple[int, str] | None:
    """Bytes this process may still allocate, and where the limit comes from; None if unknown.

    The smaller of the address-space limit (``RLIMIT_AS``, as ``ulimit -v`` and ``prlimit
    --as`` set it) less the address space already mapped, and the system's available
    memory (``MemAvailable`` of ``/proc/meminfo``).
    """
    found: list[tuple[int, str]] = []
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY and soft > 0:
            found.append(
                (max(0, soft - _mapped_bytes()), f"the address-space limit of {soft} bytes")
            )
    except (ImportError, OSError, ValueError):  # pragma: no cover - not POSIX
        pass
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    kb = int(line.split()[1])
                    found.append((kb * 1024, "the memory available on this machine"))
                    break
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        pass
    return min(found) if found else None


def _mapped_bytes() -> int:
    """The process's mapped address space (``VmSize``), 0 if unknown."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        pass
    return 0


def check_memory(p: str, w: int, h: int, c: int, itemsize: int) -> None:
    """Refuse a ``w`` x ``h`` image whose conversion would not fit in the available memory.

    The job's peak is estimated as ``w·h·(c·itemsize + JOB_BYTES_PER_PIXEL)`` bytes (the
    decoded samples plus the later stages' per-pixel arrays, :data:`JOB_BYTES_PER_PIXEL`)
    and compared with :func:`available_memory`.

    Raises
    ------
    ImageError
        The estimate exceeds the available memory.
    """
    avail = available_memory()
    if avail is None:
        return
    n = w * h
    need = n * (c * itemsize + JOB_BYTES_PER_PIXEL)
    if need > avail[0]:
        raise ImageError(
            p,
            f"image is {w}x{h} = {n} pixels; converting it needs about {need / 1e9:.2f} GB "
            f"({c * itemsize + JOB_BYTES_PER_PIXEL} bytes a pixel) but {avail[0] / 1e9:.2f} GB "
            f"is left under {avail[1]}; refused before decoding",
        )


def is_video(p: str) -> bool:
    """Whether the file name ``p`` has a video container's suffix (:data:`VIDEO_SUFFIXES`)."""
    return os.path.splitext(p)[1].lower() in VIDEO_SUFFIXES


def check_file(path: str | os.PathLike[str]) -> tuple[str, bytes]:
    """The path as a string and the file's first 16 bytes, after checking it is a readable file.

    Parameters
    ----------
    path
        The file to decode.

    Returns
    -------
    tuple of (str, bytes)
        The path and the file's first bytes (for format sniffing).

    Raises
    ------
    ImageError
        Not a path, missing, not accessible, a directory or another non-regular file,
        unreadable, or empty.
    """
    try:
        p = os.fspath(path)
    except TypeError:
        raise ImageError(path, "expected a file path (str or os.PathLike)") from None
    if not isinstance(p, str):
        p = os.fsdecode(p)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise ImageError(p, "no such file; expected an image file") from None
    except OSError as exc:
        raise ImageError(p, f"cannot access the file: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ImageError(p, "is a directory; expected an image file")
    if not stat.S_ISREG(st.st_mode):
        raise ImageError(p, "is not a regular file; expected an image file")
    try:
        with open(p, "rb") as fh:
            head = fh.read(16)
    except OSError as exc:
        raise ImageError(p, f"cannot read the file: {exc.strerror or exc}") from None
    if st.st_size == 0:
        raise ImageError(p, f"empty file (0 bytes); expected an image ({EXPECTED_FORMATS})")
    return p, head


def check_integer(p: str, name: str, value: int) -> int:
    """``value`` as an int (``operator.index``): a frame index or a budget called ``name``.

    Raises
    ------
    ImageError
        ``value`` is not an integer.
    """
    try:
        return operator.index(value)
    except TypeError:
        raise ImageError(p, f"{name} must be an integer, got {value!r}") from None


def check_budget(p: str, name: str, value: int) -> int:
    """``value`` as an int of at least 1 (``name`` is ``"max_pixels"`` or ``"max_bytes"``).

    Raises
    ------
    ImageError
        ``value`` is not an integer, or is below 1.
    """
    v = check_integer(p, name, value)
    if v < 1:
        raise ImageError(p, f"{name} must be at least 1, got {v}")
    return v


def check_size(
    p: str, w: int, h: int, c: int, itemsize: int, *, max_pixels: int, max_bytes: int
) -> None:
    """Refuse a ``w`` x ``h`` image of ``c`` channels of ``itemsize`` bytes over the budget.

    Then :func:`check_memory`: the conversion's estimated peak must fit in the memory
    left to the process.

    Raises
    ------
    ImageError
        More than ``max_pixels`` pixels, more than ``max_bytes`` bytes decoded, or more
        memory than is available.
    """
    n = w * h
    if n > max_pixels:
        raise ImageError(
            p,
            f"image is {w}x{h} = {n} pixels, over the pixel budget of {max_pixels} pixels "
            "(max_pixels); refused before decoding",
        )
    nbytes = n * c * itemsize
    if nbytes > max_bytes:
        raise ImageError(
            p,
            f"image is {w}x{h} with {c} channels = {nbytes} bytes decoded, over the memory "
            f"budget of {max_bytes} bytes (max_bytes); refused before decoding",
        )
    check_memory(p, w, h, c, itemsize)


def check_time(time_s: float) -> float:
    """``time_s`` (``--time``) as a finite number of seconds, 0 or more.

    Raises
    ------
    OptionError
        ``--time``: not a number, not finite, or negative.
    """
    try:
        t = float(time_s)
    except (TypeError, ValueError):
        raise OptionError("--time", f"expected seconds (a number), got {time_s!r}") from None
    if not math.isfinite(t) or t < 0:
        raise OptionError("--time", f"expected a time of 0 s or more, got {time_s!r}")
    return t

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
    "VIDEO_SUFFIXES",
    "check_budget",
    "check_file",
    "check_integer",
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

    Raises
    ------
    ImageError
        More than ``max_pixels`` pixels, or more than ``max_bytes`` bytes decoded.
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

"""Frame ranges for ``convert --frames A:B`` and the output names of per-frame files.

``--frames`` takes Python slice syntax over 0-based frame indices: ``A:B`` is
frames ``A`` to ``B - 1``; either end may be left out (``:B``, ``A:``, ``:``) or
negative (counted from the end, ``-10:`` is the last ten); ``A:B:S`` takes every
``S``-th frame; a single ``N`` is one frame.

One source file is written per frame, named by :func:`frame_output_path`:
``out.sdf`` with frames 0–99 gives ``out_0000.sdf`` … ``out_0099.sdf`` (the
*source* frame index, zero-padded to at least 4 digits, or more for long videos);
an output name holding a printf field (``out_%04d.sdf``, ``shot%d.dat``) or a
``{frame}`` field (``out_{frame:05d}.sdf``) is formatted with the frame index
instead.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from specsource.errors import OptionError

__all__ = ["count_frames", "frame_output_path", "frame_range", "parse_frame_range"]

_RANGE = re.compile(r"^\s*(-?\d+)?\s*(?::\s*(-?\d+)?\s*(?::\s*(-?\d+)?\s*)?)?$")
_PRINTF = re.compile(r"%(0?\d*)d")


def count_frames(path: str | os.PathLike[str]) -> int:
    """Number of frames of a video, animation or multi-page image (1 for a still)."""
    from specsource.imaging.decode import probe_image

    return probe_image(path).frames


def parse_frame_range(spec: str, frames: int, *, option: str = "--frames") -> list[int]:
    """Frame indices selected by ``spec`` among ``frames`` frames.

    Parameters
    ----------
    spec
        ``"A:B"``, ``"A:B:S"``, ``"A:"``, ``":B"``, ``":"`` or ``"N"`` (see the module).
    frames
        How many frames there are.
    option
        The option named in errors.

    Raises
    ------
    OptionError
        Bad syntax, a zero step, or a range that selects no frame.
    """
    m = _RANGE.match(str(spec)) if isinstance(spec, str) else None
    if m is None or not str(spec).strip():
        raise OptionError(
            option,
            f"expected A:B (frames A to B-1, 0-based), A:B:STEP, A:, :B or N; got {spec!r}",
        )
    a, b, s = (int(g) if g is not None else None for g in m.groups())
    if ":" not in spec:
        assert a is not None
        n = a + frames if a < 0 else a
        if not 0 <= n < frames:
            raise OptionError(
                option,
                f"frame {a} is out of range; the file has {frames} frames (0 to {frames - 1})",
            )
        return [n]
    if s == 0:
        raise OptionError(option, f"step must not be 0 in {spec!r}")
    selected = list(range(frames))[slice(a, b, s)]
    if not selected:
        raise OptionError(
            option,
            f"{spec!r} selects no frame; the file has {frames} frame"
            f"{'s' if frames != 1 else ''} (0 to {frames - 1})",
        )
    return selected


def frame_range(path: str | os.PathLike[str], spec: str) -> list[int]:
    """Frame indices of the file at ``path`` selected by ``spec`` (``"A:B"``...).

    Raises
    ------
    OptionError
        Bad syntax or an empty selection (``--frames``).
    ImageError
        The file cannot be read.
    """
    return parse_frame_range(spec, count_frames(path))


def frame_output_path(output: str | os.PathLike[str], frame: int, frames: int) -> Path:
    """The file written for ``frame`` (of ``frames``) when ``output`` is the requested name.

    ``out.sdf`` → ``out_0007.sdf``; ``out_%04d.sdf`` → ``out_0007.sdf``;
    ``out_{frame:03d}.sdf`` → ``out_007.sdf``.  Digits: at least 4, more when
    ``frames - 1`` needs them.
    """
    text = os.fspath(output)
    if "{frame" in text:
        try:
            return Path(text.format(frame=frame))
        except (KeyError, IndexError, ValueError) as exc:
            raise OptionError("--output", f"bad {{frame}} field in {text!r}: {exc}") from None
    if _PRINTF.search(text):
        return Path(_PRINTF.sub(lambda m: ("%" + m.group(1) + "d") % frame, text, count=1))
    p = Path(text)
    digits = max(4, len(str(max(frames - 1, 0))))
    suffix = "".join(p.suffixes[-1:])
    stem = p.name[: len(p.name) - len(suffix)] if suffix else p.name
    return p.with_name(f"{stem}_{frame:0{digits}d}{suffix}")

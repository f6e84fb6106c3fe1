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

An *image sequence* is an input named by a printf pattern (``render.%04d.exr``: the files
whose names have a number in that place; each frame's number is that number) or a glob
(``'frames/*.exr'``, quoted so that the shell does not expand it: the matching files in
sorted order; each frame's number is its 0-based position).  :func:`expand_sequence`
lists its frames; ``--frames`` then selects by position in that list (``0:10`` the first
ten files), and outputs are named by the frame's number.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from specsource.errors import OptionError

__all__ = [
    "count_frames",
    "expand_sequence",
    "frame_output_path",
    "frame_range",
    "is_sequence",
    "parse_frame_range",
]

_RANGE = re.compile(r"^\s*(-?\d+)?\s*(?::\s*(-?\d+)?\s*(?::\s*(-?\d+)?\s*)?)?$")
_PRINTF = re.compile(r"%(0?\d*)d")
_GLOB = re.compile(r"[*?\[]")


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


def is_sequence(source: str | os.PathLike[str]) -> bool:
    """True when ``source`` names an image sequence (a printf field or glob characters)
    rather than an existing file."""
    text = os.fspath(source)
    if Path(text).exists():
        return False
    name = Path(text).name
    return bool(_PRINTF.search(name) or _GLOB.search(text))


def expand_sequence(pattern: str | os.PathLike[str]) -> list[tuple[int, Path]]:
    """The frames of an image sequence: ``(number, path)`` in order.

    Parameters
    ----------
    pattern
        ``dir/render.%04d.exr`` (a printf field in the file name: the files with a number
        there — padded to the width when the field has one; the number is the frame's) or
        a glob ``dir/*.exr`` (the matching files sorted by name; the number is the position,
        0-based).

    Raises
    ------
    OptionError
        No file matches, or two files of a printf pattern have the same number.
    """
    import glob

    text = os.fspath(pattern)
    p = Path(text)
    m = _PRINTF.search(p.name)
    if m is not None and not _GLOB.search(text):
        width = m.group(1)
        digits = r"\d+" if not width else rf"\d{{{int(width)},}}"
        rx = re.compile(
            re.escape(p.name[: m.start()]) + f"({digits})" + re.escape(p.name[m.end() :]) + "$"
        )
        directory = p.parent
        found: dict[int, Path] = {}
        if directory.is_dir():
            for entry in sorted(directory.iterdir()):
                if (hit := rx.match(entry.name)) and entry.is_file():
                    n = int(hit.group(1))
                    if n in found:
                        raise OptionError(
                            "IMAGE",
                            f"{found[n].name} and {entry.name} are both frame {n} of {text}",
                        )
                    found[n] = entry
        if not found:
            raise OptionError("IMAGE", f"no file matches the sequence {text}")
        return sorted(found.items())
    paths = sorted(Path(f) for f in glob.glob(text) if Path(f).is_file())
    if not paths:
        raise OptionError("IMAGE", f"no file matches {text!r}")
    return list(enumerate(paths))

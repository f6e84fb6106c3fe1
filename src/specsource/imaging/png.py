"""PNG colour chunks read straight from the file: ``cICP``, ``iCCP``, ``sRGB``, ``cHRM``, ``gAMA``.

OpenImageIO reports ``gAMA`` (``oiio:Gamma``), ``cICP`` and ``iCCP`` but ignores
``cHRM`` and does not say whether an ``sRGB`` chunk is present (it tags every PNG
``srgb_rec709_scene``), so the chunks before the first ``IDAT`` are read here.
Only chunk headers and the small colour chunks are read; CRCs are checked and a
chunk with a bad CRC is ignored (reported in :attr:`PNGColour.problems`).
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass, field

__all__ = ["PNGColour", "read_png_colour"]

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOUR_CHUNKS = {b"cICP", b"iCCP", b"sRGB", b"cHRM", b"gAMA", b"mDCV", b"cLLI", b"mDCv", b"cLLi"}
_MAX_CHUNKS = 10_000
_MAX_ICC = 16 << 20


@dataclass(frozen=True)
class PNGColour:
    """The colour chunks of a PNG file (``None`` where absent).

    Parameters
    ----------
    cicp
        ``(primaries, transfer, matrix, full_range)`` from ``cICP`` (ITU-T H.273 codes).
    icc
        The decompressed ``iCCP`` profile and its name.
    srgb_intent
        Rendering intent of the ``sRGB`` chunk (0–3).
    chrm
        ``cHRM``: white x, y, red x, y, green x, y, blue x, y.
    gama
        ``gAMA``: the file gamma (encoding exponent, e.g. 0.45455).
    max_luminance_cd_m2
        ``cLLI`` maximum content light level, cd/m².
    problems
        Chunks that were present but unreadable, as short phrases.
    """

    cicp: tuple[int, int, int, int] | None = None
    icc: tuple[bytes, str] | None = None
    srgb_intent: int | None = None
    chrm: tuple[float, ...] | None = None
    gama: float | None = None
    max_luminance_cd_m2: float | None = None
    problems: tuple[str, ...] = field(default=())

    @property
    def chrm_primaries(self) -> tuple[tuple[float, float], ...] | None:
        """``cHRM`` red, green and blue xy."""
        if self.chrm is None:
            return None
        c = self.chrm
        return ((c[2], c[3]), (c[4], c[5]), (c[6], c[7]))

    @property
    def chrm_white(self) -> tuple[float, float] | None:
        """``cHRM`` white xy."""
        return None if self.chrm is None else (self.chrm[0], self.chrm[1])


def read_png_colour(path: str | os.PathLike[str]) -> PNGColour | None:
    """The colour chunks of a PNG file, or ``None`` when the file is not a PNG.

    Never raises for bad chunk data (it is listed in ``problems``); raises
    ``OSError`` only when the file cannot be read at all.
    """
    with open(path, "rb") as fh:
        if fh.read(8) != _SIGNATURE:
            return None
        found: dict[bytes, bytes] = {}
        problems: list[str] = []
        for _ in range(_MAX_CHUNKS):
            head = fh.read(8)
            if len(head) < 8:
                break
            length, kind = struct.unpack(">I4s", head)
            if kind in (b"IDAT", b"IEND"):
                break
            if kind in _COLOUR_CHUNKS and length <= _MAX_ICC:
                data = fh.read(length)
                crc = fh.read(4)
                if len(data) < length or len(crc) < 4:
                    problems.append(f"{kind.decode('latin-1')} chunk truncated")
                    break
                if struct.unpack(">I", crc)[0] != zlib.crc32(kind + data):
                    problems.append(f"{kind.decode('latin-1')} chunk has a bad CRC")
                    continue
                found.setdefault(kind, data)
            else:
                fh.seek(length + 4, os.SEEK_CUR)
    return _interpret(found, problems)


def _interpret(found: dict[bytes, bytes], problems: list[str]) -> PNGColour:
    cicp = srgb = None
    chrm = None
    gama = None
    icc = None
    lum = None
    data = found.get(b"cICP")
    if data is not None:
        if len(data) == 4:
            cicp = (data[0], data[1], data[2], data[3])
        else:
            problems.append(f"cICP chunk is {len(data)} bytes; expected 4")
    data = found.get(b"sRGB")
    if data is not None:
        if len(data) == 1 and data[0] <= 3:
            srgb = data[0]
        else:
            problems.append("sRGB chunk is malformed")
    data = found.get(b"cHRM")
    if data is not None:
        if len(data) == 32:
            values = tuple(v / 100000.0 for v in struct.unpack(">8I", data))
            if all(0.0 < v < 1.0 for v in (values[1], values[3], values[5])):
                chrm = values
            else:
                problems.append("cHRM chunk has a zero or out-of-range y")
        else:
            problems.append(f"cHRM chunk is {len(data)} bytes; expected 32")
    data = found.get(b"gAMA")
    if data is not None:
        if len(data) == 4 and struct.unpack(">I", data)[0] > 0:
            gama = struct.unpack(">I", data)[0] / 100000.0
        else:
            problems.append("gAMA chunk is malformed or zero")
    data = found.get(b"iCCP")
    if data is not None:
        name, sep, rest = data.partition(b"\x00")
        if sep and rest[:1] == b"\x00":
            try:
                d = zlib.decompressobj()
                profile = d.decompress(rest[1:], _MAX_ICC)
                if d.unconsumed_tail:
                    raise zlib.error("profile too large")
                icc = (profile, name.decode("latin-1"))
            except zlib.error:
                problems.append("iCCP chunk does not decompress")
        else:
            problems.append("iCCP chunk is malformed")
    data = found.get(b"cLLI") or found.get(b"cLLi")
    if data is not None and len(data) == 8:
        lum = struct.unpack(">I", data[:4])[0] / 10000.0
    return PNGColour(
        cicp=cicp,
        icc=icc,
        srgb_intent=srgb,
        chrm=chrm,
        gama=gama,
        max_luminance_cd_m2=lum,
        problems=tuple(problems),
    )

"""Generated fixtures of the report tests: small PNGs and EXRs written byte by byte."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

#: (x, y) → 8-bit sRGB code values of the ``colours_png`` fixture (4 wide, 3 high); the rest is black.
COLOURS = {
    (0, 0): (255, 0, 0),
    (1, 0): (0, 255, 0),
    (2, 0): (0, 0, 255),
    (0, 1): (255, 255, 255),
    (1, 1): (128, 64, 32),
    (3, 2): (10, 200, 90),
}


def _write_png(path, pixels: np.ndarray, chunks=()) -> None:
    """An 8-bit RGB(A) PNG with the given extra chunks before the image data."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    h, w, c = pixels.shape
    raw = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))
    body = chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, {3: 2, 4: 6}[c], 0, 0, 0))
    body += b"".join(chunk(k, d) for k, d in chunks)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + body + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    )


@pytest.fixture
def write_png():
    """``write_png(path, pixels, chunks=())``: an 8-bit RGB(A) PNG, extra chunks before IDAT."""
    return _write_png


@pytest.fixture
def colours():
    """(x, y) → sRGB code values of ``colours_png``."""
    return dict(COLOURS)


@pytest.fixture
def colours_png(tmp_path):
    """4 × 3 pixels of :data:`COLOURS`, tagged sRGB."""
    px = np.zeros((3, 4, 3), np.uint8)
    for (x, y), code in COLOURS.items():
        px[y, x] = code
    path = tmp_path / "colours.png"
    _write_png(path, px, [(b"sRGB", b"\x00")])
    return path


@pytest.fixture
def layered_exr(tmp_path):
    """A 5 × 4 OpenEXR with an unnamed RGBA layer, ``diffuse`` (RGBA), ``spec`` (RGB) and ``Z``."""
    import OpenEXR

    names = ["R", "G", "B", "A", "diffuse.R", "diffuse.G", "diffuse.B", "diffuse.A",
             "spec.R", "spec.G", "spec.B", "Z"]  # fmt: skip
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    channels = {n: np.full((4, 5), 0.1 * (i + 1), np.float32) for i, n in enumerate(names)}
    path = tmp_path / "layers.exr"
    OpenEXR.File(header, channels).write(str(path))
    return path

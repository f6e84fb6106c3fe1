"""Writers for the image fixtures of ``tests/imaging`` (all made in ``tmp_path``)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest


def _write_oiio(path: Path, pixels: np.ndarray, fmt: str | None = None, **attrs: object) -> Path:
    """Write ``pixels`` (H, W, C) with OpenImageIO, sample type ``fmt`` (default: the dtype's)."""
    import OpenImageIO as oiio

    assert pixels.ndim == 3, "OIIO writes 2-D arrays wrongly; pass (H, W, C)"
    pixels = np.ascontiguousarray(pixels)
    out = oiio.ImageOutput.create(str(path))
    assert out is not None, oiio.geterror()
    fmt = fmt or {"float32": "float", "float16": "half"}.get(pixels.dtype.name, pixels.dtype.name)
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    for key, value in attrs.items():
        spec.attribute(key, value)
    assert out.open(str(path), spec), out.geterror()
    assert out.write_image(pixels), out.geterror()
    assert out.close()
    return path


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk with its CRC."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _png_bytes(width: int, height: int, idat: bytes, colour_type: int = 2) -> bytes:
    """A hand-made 8-bit PNG with the given IHDR size and compressed IDAT payload."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, colour_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + _png_chunk(b"IHDR", ihdr)
        + _png_chunk(b"IDAT", idat)
        + _png_chunk(b"IEND", b"")
    )


@pytest.fixture
def gradient() -> np.ndarray:
    """A 48 x 64 RGB uint8 image with distinct values in each channel."""
    y, x = np.mgrid[0:48, 0:64]
    return np.stack([x * 4, y * 5, (x + y) * 2], axis=-1).astype(np.uint8)


@pytest.fixture
def write_oiio():
    """``write_oiio(path, pixels, fmt=None, **attrs)``: write an image with OpenImageIO."""
    return _write_oiio


@pytest.fixture
def png_bytes():
    """``png_bytes(width, height, idat, colour_type=2)``: a hand-made PNG's bytes."""
    return _png_bytes


def _write_fichet(
    path: Path,
    layers: dict[str, tuple[list[float], np.ndarray]],
    *,
    rgb: np.ndarray | None = None,
    extra: dict[str, np.ndarray] | None = None,
    fmt: str = "float",
    tile: int = 0,
    **attrs: object,
) -> Path:
    """A spectral OpenEXR in the Fichet 2021 layout, channels named by hand.

    ``layers``: layer (``"S0"``, ``"T"``...) → (wavelengths in nm, values ``(H, W, K)``);
    channel names ``<layer>.<λ with a decimal comma>nm``.  ``rgb``: ``(H, W, 3)`` preview
    written as R, G, B.  ``extra``: more channels by name (``(H, W)`` each).
    """
    import OpenImageIO as oiio

    names: list[str] = []
    planes: list[np.ndarray] = []
    if rgb is not None:
        names += ["R", "G", "B"]
        planes += [rgb[..., i] for i in range(3)]
    for layer, (wl, values) in layers.items():
        for k, w in enumerate(wl):
            names.append(f"{layer}.{str(float(w)).replace('.', ',')}nm")
            planes.append(values[..., k])
    for name, plane in (extra or {}).items():
        names.append(name)
        planes.append(plane)
    data = np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32)
    h, w, c = data.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.channelnames = tuple(names)
    if tile:
        spec.tile_width = spec.tile_height = tile
    for key, value in attrs.items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(path))
    assert out is not None and out.open(str(path), spec), oiio.geterror()
    assert out.write_image(data), out.geterror()
    assert out.close()
    return path


@pytest.fixture
def write_fichet():
    """``write_fichet(path, {layer: (wavelengths, values)}, rgb=None, extra=None, **attrs)``."""
    return _write_fichet


@pytest.fixture
def envi():
    """Spectral Python's ENVI module (tests skip without the ``envi`` extra)."""
    return pytest.importorskip("spectral.io.envi")

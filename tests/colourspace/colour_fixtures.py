"""Fixture writers for the colour-management tests: all files are made by the tests.

- PNG files written byte by byte, with any colour chunks (cHRM, gAMA, sRGB, cICP, iCCP);
- images written with OpenImageIO, optionally with an embedded ICC profile;
- ICC lookup-table profiles (``mft2``/lut16Type, RGB or CMYK → XYZ) for LittleCMS.
"""

from __future__ import annotations

import struct
import warnings
import zlib
from pathlib import Path

import numpy as np

from specsource.colourspace.icc import ICC_D50, assemble_profile, bradford


def colour():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r'.*"Matplotlib" related API')
        import colour as c
    return c


# --------------------------------------------------------------------------- PNG


def chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def chrm(white, red, green, blue) -> tuple[bytes, bytes]:
    values = [*white, *red, *green, *blue]
    return b"cHRM", struct.pack(">8I", *(round(v * 100000) for v in values))


def gama(file_gamma: float) -> tuple[bytes, bytes]:
    return b"gAMA", struct.pack(">I", round(file_gamma * 100000))


def srgb(intent: int = 0) -> tuple[bytes, bytes]:
    return b"sRGB", bytes([intent])


def cicp(primaries: int, transfer: int, matrix: int = 0, full: int = 1) -> tuple[bytes, bytes]:
    return b"cICP", bytes([primaries, transfer, matrix, full])


def iccp(profile: bytes, name: bytes = b"icc") -> tuple[bytes, bytes]:
    return b"iCCP", name + b"\x00\x00" + zlib.compress(profile)


def write_png(
    path: Path,
    pixels: np.ndarray,
    chunks: list[tuple[bytes, bytes]] = (),  # type: ignore[assignment]
    *,
    palette: np.ndarray | None = None,
    trns: bytes | None = None,
) -> Path:
    """A PNG with the given (H, W, C) uint8/uint16 pixels (or palette indices) and chunks."""
    if palette is not None:
        colour_type, depth = 3, 8
        rows = pixels.astype(np.uint8)
        if rows.ndim == 3:
            rows = rows[..., 0]
        data = rows
    else:
        c = pixels.shape[2]
        colour_type = {1: 0, 2: 4, 3: 2, 4: 6}[c]
        depth = 16 if pixels.dtype == np.uint16 else 8
        data = pixels.astype(">u2") if depth == 16 else pixels.astype(np.uint8)
    h, w = pixels.shape[:2]
    raw = b"".join(b"\x00" + data[y].tobytes() for y in range(h))
    out = b"\x89PNG\r\n\x1a\n" + chunk(
        b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour_type, 0, 0, 0)
    )
    for kind, body in chunks:
        out += chunk(kind, body)
    if palette is not None:
        out += chunk(b"PLTE", np.asarray(palette, np.uint8).tobytes())
        if trns is not None:
            out += chunk(b"tRNS", trns)
    out += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    path.write_bytes(out)
    return path


# --------------------------------------------------------------------------- OpenImageIO


def write_oiio(
    path: Path, pixels: np.ndarray, *, icc: bytes | None = None, fmt: str | None = None, **attrs
) -> Path:
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels)
    out = oiio.ImageOutput.create(str(path))
    assert out is not None, oiio.geterror()
    fmt = fmt or {"float32": "float", "float16": "half"}.get(pixels.dtype.name, pixels.dtype.name)
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    if icc is not None:
        spec.attribute(
            "ICCProfile", oiio.TypeDesc(f"uint8[{len(icc)}]"), np.frombuffer(icc, np.uint8)
        )
    for key, value in attrs.items():
        if isinstance(value, tuple):
            spec.attribute(key, oiio.TypeDesc(f"float[{len(value)}]"), value)
        else:
            spec.attribute(key, value)
    if pixels.shape[2] in (2, 4):
        spec.alpha_channel = pixels.shape[2] - 1
    assert out.open(str(path), spec), out.geterror()
    assert out.write_image(pixels), out.geterror()
    assert out.close()
    return path


# --------------------------------------------------------------------------- ICC LUT profiles


def _u16(values: np.ndarray) -> bytes:
    return np.clip(np.round(np.asarray(values) * 65535), 0, 65535).astype(">u2").tobytes()


def lut_profile(
    device_to_xyz_d50,
    *,
    inputs: int = 3,
    grid: int = 17,
    input_curve=None,
    colour_space: bytes = b"RGB ",
    description: str = "LUT test profile",
) -> bytes:
    """A v2 profile whose A2B0 is a lut16Type (``mft2``) table to PCS XYZ.

    ``device_to_xyz_d50(values (N, inputs))`` gives XYZ relative to the D50 PCS;
    ``input_curve`` (vectorised, 0–1 → 0–1) is applied first through the input
    tables, so the CLUT itself may be linear.
    """
    n_in_entries = 4096
    x = np.linspace(0, 1, n_in_entries)
    curve = x if input_curve is None else input_curve(x)
    nodes = np.linspace(0, 1, grid)
    mesh = np.stack(np.meshgrid(*([nodes] * inputs), indexing="ij"), axis=-1).reshape(-1, inputs)
    xyz = device_to_xyz_d50(mesh)
    clut = np.clip(np.asarray(xyz) * 32768.0, 0, 65535).round().astype(">u2")  # u1Fixed15
    body = (
        b"mft2\x00\x00\x00\x00"
        + bytes([inputs, 3, grid, 0])
        + struct.pack(">9i", 65536, 0, 0, 0, 65536, 0, 0, 0, 65536)
        + struct.pack(">HH", n_in_entries, 2)
        + b"".join(_u16(curve) for _ in range(inputs))
        + clut.tobytes()
        + b"".join(_u16(np.array([0.0, 1.0])) for _ in range(3))
    )
    desc = description.encode() + b"\x00"
    desc_tag = (
        b"desc\x00\x00\x00\x00"
        + struct.pack(">I", len(desc))
        + desc
        + bytes(8)
        + bytes(3)
        + bytes(67)
    )
    wtpt = b"XYZ \x00\x00\x00\x00" + struct.pack(">3i", *(round(v * 65536) for v in ICC_D50))
    tags = [(b"desc", desc_tag), (b"wtpt", wtpt), (b"A2B0", body)]
    device_class = b"prtr" if inputs == 4 else b"scnr"
    return assemble_profile(tags, colour_space, b"XYZ ", 2, device_class=device_class)


def srgb_linear_to_xyz_d50(rgb_linear: np.ndarray) -> np.ndarray:
    """Linear sRGB → XYZ under the ICC D50 white (Bradford), as a profile would encode it."""
    c = colour()
    m = np.asarray(c.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ)
    w = m.sum(axis=1)
    cat = bradford(w / w[1], ICC_D50)
    return np.asarray(rgb_linear) @ (cat @ m).T


def srgb_lut_profile() -> bytes:
    """sRGB as a LUT profile: the sRGB EOTF in the input tables, a linear CLUT."""
    c = colour()
    return lut_profile(
        srgb_linear_to_xyz_d50, input_curve=c.models.eotf_sRGB, description="sRGB as a LUT"
    )


def cmyk_model(cmyk: np.ndarray) -> np.ndarray:
    """The test printer, linear in each ink (so any table interpolation is exact):
    linear sRGB = 1 - (C, M, Y)/2 - K/2."""
    return 1.0 - 0.5 * cmyk[:, :3] - 0.5 * cmyk[:, 3:4]


def cmyk_profile() -> bytes:
    return lut_profile(
        lambda v: srgb_linear_to_xyz_d50(cmyk_model(v)),
        inputs=4,
        grid=9,
        colour_space=b"CMYK",
        description="test CMYK",
    )

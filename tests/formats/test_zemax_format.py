"""Zemax OpticStudio binary source files: byte layout against research/formats.md §2."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from raysamples import example_batch, random_batch

from specsource.errors import OptionError, RayFileError, SpecsourceWarning
from specsource.formats import open_writer, probe_rays, read_rays
from specsource.formats.zemax import ZemaxWriter
from specsource.rays import RayBatch


def f32(value: float) -> bytes:
    return struct.pack("<f", value)


def i32(value: int) -> bytes:
    return struct.pack("<i", value)


def unit(l: float, m: float, n: float) -> tuple[float, float, float]:  # noqa: E741
    """The float32 renormalisation the writer applies, computed independently."""
    v = np.array([l, m, n], np.float32)
    norm = np.float32(np.sqrt(np.float32(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])))
    return tuple(float(c) for c in (v / norm).astype(np.float32))


def write(path: Path, batch: RayBatch, **kwargs: object) -> bytes:
    with open_writer(path, **kwargs) as writer:
        writer.write(batch)
    return path.read_bytes()


def test_spectral_example_bytes(tmp_path: Path) -> None:
    """The 3-ray ``test.SDF`` of formats.md §2, byte by byte."""
    data = write(tmp_path / "test.SDF", example_batch(), description="specsource test")
    assert len(data) == 304
    assert data[0:4] == bytes.fromhex("f2 03 00 00")  # 1010
    assert data[4:8] == bytes.fromhex("03 00 00 00")  # 3 rays
    assert data[8:108] == b"specsource test".ljust(100, b"\0")
    assert data[108:112] == bytes.fromhex("00 00 80 3f")  # SourceFlux 1.0
    assert data[112:116] == bytes.fromhex("00 00 80 3f")  # RaySetFlux 1.0
    assert data[116:120] == f32(0.0)  # Wavelength: 0 for spectral files
    assert data[120:136] == bytes(16)  # angular ranges
    assert data[136:140] == i32(4)  # DimensionUnits mm
    assert data[140:164] == bytes(24)  # location, rotation
    assert data[164:176] == f32(1.0) * 3  # scale
    assert data[176:192] == bytes(16)  # unused
    assert data[192:196] == i32(2)  # ray_format_type: spectral colour
    assert data[196:200] == i32(0)  # flux_type: watts
    assert data[200:208] == bytes(8)  # reserved
    # ray 0 at 208: (0,0,0, 0,0,1, 0.25, 0.45 µm)
    assert data[208:236] == b"".join(f32(v) for v in (0, 0, 0, 0, 0, 1, 0.25))
    assert data[236:240] == bytes.fromhex("66 66 e6 3e")
    # rays 1 and 2 at 240 and 272, directions renormalised in float32
    ray1 = (1, 0, 0, *unit(0, 0.0998, 0.9950), 0.5, 0.55)
    ray2 = (0, 1, 0, *unit(0.0998, 0, 0.9950), 0.25, 0.65)
    assert data[240:272] == b"".join(f32(v) for v in ray1)
    assert data[272:304] == b"".join(f32(v) for v in ray2)


def test_flux_only_dat_layout(tmp_path: Path) -> None:
    """``.dat``: format 0, 28-byte records, header wavelength = flux-weighted mean in µm."""
    batch = random_batch(5, wavelengths_nm=(532.0,))
    data = write(tmp_path / "mono.dat", batch)
    assert len(data) == 208 + 5 * 28
    assert struct.unpack_from("<i", data, 192)[0] == 0
    assert struct.unpack_from("<i", data, 196)[0] == 0
    assert struct.unpack_from("<f", data, 116)[0] == np.float32(0.532)
    records = np.frombuffer(data, "<f4", offset=208).reshape(5, 7)
    np.testing.assert_array_equal(records[:, 6], batch.flux)
    np.testing.assert_array_equal(records[:, 0:3], batch.positions_mm())
    total = np.float32(np.sum(records[:, 6], dtype=np.float64))
    assert struct.unpack_from("<2f", data, 108) == (total, total)


def test_flux_only_warns_and_stores_weighted_mean(tmp_path: Path) -> None:
    batch = RayBatch(
        x_mm=[0, 0], y_mm=[0, 0], z_mm=[0, 0], l=[0, 0], m=[0, 0], n=[1, 1],
        flux=[1.0, 3.0], wavelength_nm=[450.0, 650.0],
    )  # fmt: skip
    with pytest.warns(SpecsourceWarning, match=r"flux-only format .* 600 nm"):
        data = write(tmp_path / "rgb.dat", batch)
    assert struct.unpack_from("<f", data, 116)[0] == pytest.approx(0.6, rel=1e-7)
    assert read_rays(tmp_path / "rgb.dat").wavelength_nm.tolist() == pytest.approx([600, 600])


def test_photometric_flux_only(tmp_path: Path) -> None:
    data = write(tmp_path / "lm.dat", random_batch(3), units="photometric")
    assert struct.unpack_from("<i", data, 196)[0] == 1
    assert probe_rays(tmp_path / "lm.dat").units == "photometric"


def test_photometric_spectral_is_refused(tmp_path: Path) -> None:
    with pytest.raises(OptionError, match=r"^--units: photometric"):
        open_writer(tmp_path / "lm.sdf", units="photometric")
    assert list(tmp_path.iterdir()) == []


def test_explicit_ray_format(tmp_path: Path) -> None:
    data = write(tmp_path / "x.sdf", random_batch(2), ray_format=0)
    assert len(data) == 208 + 2 * 28
    with pytest.raises(OptionError, match="ray_format"):
        ZemaxWriter(tmp_path / "y.sdf", ray_format=1)


def test_spectral_needs_wavelengths(tmp_path: Path) -> None:
    batch = RayBatch.from_records(
        random_batch(2).to_records()[["x_mm", "y_mm", "z_mm", "l", "m", "n", "flux"]]
    )
    with pytest.raises(RayFileError, match="wavelength 0 nm"):
        write(tmp_path / "x.sdf", batch)
    assert list(tmp_path.iterdir()) == []


def test_description_is_truncated_and_nul_terminated(tmp_path: Path) -> None:
    data = write(tmp_path / "d.sdf", random_batch(1), description="é" + "x" * 200)
    assert data[8:107] == b"?" + b"x" * 98
    assert data[107] == 0


def test_round_trip(tmp_path: Path) -> None:
    batch = random_batch(1000, wavelengths_nm=(450.0, 550.0, 650.0))
    write(tmp_path / "r.sdf", batch)
    back = read_rays(tmp_path / "r.sdf")
    for name in ("x_mm", "y_mm", "z_mm", "flux"):
        np.testing.assert_array_equal(getattr(back, name), getattr(batch, name))
    np.testing.assert_allclose(back.directions(), batch.directions(), atol=2e-7)
    np.testing.assert_allclose(back.wavelength_nm, batch.wavelength_nm, rtol=1e-7)
    info = probe_rays(tmp_path / "r.sdf")
    assert info.n_rays == 1000
    assert info.header["ray_format_type"] == 2
    assert info.has_wavelengths


def _header(n_rays: int, *, identifier: int = 1010, units: int = 4, fmt: int = 2) -> bytes:
    return struct.pack(
        "<iI100s3f4fi3f3f3f4f2i2i",
        identifier, n_rays, b"hand made", 1.0, 1.0, 0.0, 0, 0, 0, 0, units,
        0, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, fmt, 0, 0, 0,
    )  # fmt: skip


def test_reader_accepts_8675309_and_converts_units(tmp_path: Path) -> None:
    """A third-party file: identifier 8675309, DimensionUnits 0 (metres)."""
    ray = struct.pack("<8f", 0.001, 0.002, 0.0, 0, 0, 1, 1.0, 0.55)
    path = tmp_path / "third_party.sdf"
    path.write_bytes(_header(1, identifier=8675309, units=0) + ray)
    back = read_rays(path)
    assert back.x_mm.tolist() == pytest.approx([1.0])
    assert back.y_mm.tolist() == pytest.approx([2.0])
    assert back.wavelength_nm.tolist() == pytest.approx([550.0])


def test_truncated_file(tmp_path: Path) -> None:
    path = tmp_path / "cut.sdf"
    path.write_bytes(_header(3) + bytes(1000 - 208))
    with pytest.raises(RayFileError) as err:
        read_rays(path)
    assert str(err.value) == (
        f"{path}: file size 1000 does not match 208 + 3 × 32 bytes = 304 "
        "(NbrRays 3, ray format 2); truncated or not a Zemax source file"
    )


def test_wrong_identifier(tmp_path: Path) -> None:
    path = tmp_path / "bad.sdf"
    path.write_bytes(_header(0, identifier=1234))
    with pytest.raises(RayFileError, match=r"bad\.sdf: identifier 1234 at offset 0; expected 1010"):
        probe_rays(path)


def test_bad_ray_format_and_short_header(tmp_path: Path) -> None:
    path = tmp_path / "fmt.sdf"
    path.write_bytes(_header(0, fmt=1))
    with pytest.raises(RayFileError, match="ray_format_type 1 at offset 192"):
        read_rays(path)
    path.write_bytes(_header(0)[:100])
    with pytest.raises(RayFileError, match="smaller than the 208-byte Zemax header"):
        read_rays(path)

"""LightTools binary ray data: byte layout against research/formats.md §4a, rules, reader."""

from __future__ import annotations

import itertools
import struct
from pathlib import Path

import numpy as np
import pytest
from raysamples import example_batch, random_batch

from specsource.errors import OptionError, RayFileError, SpecsourceWarning
from specsource.formats import (
    LightToolsWriter,
    infer_format,
    iter_rays,
    open_writer,
    probe_rays,
    read_rays,
)
from specsource.rays import RayBatch


def f32(*values: float) -> bytes:
    return struct.pack(f"<{len(values)}f", *values)


def u32(*values: int) -> bytes:
    return struct.pack(f"<{len(values)}I", *values)


def unit(l: float, m: float, n: float) -> tuple[float, float, float]:  # noqa: E741
    """The float32 renormalisation the writer applies, computed independently."""
    v = np.array([l, m, n], np.float32)
    norm = np.float32(np.sqrt(np.float32(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])))
    return tuple(float(c) for c in (v / norm).astype(np.float32))


def write(path: Path, batch: RayBatch, **kwargs: object) -> bytes:
    with open_writer(path, **kwargs) as writer:
        writer.write(batch)
    return path.read_bytes()


def hand_made(
    rays: np.ndarray,
    *,
    major: int = 2,
    data_type: int = 0,
    far_field: int = 0,
    colour: int = 2,
    units: int = 1,
    trailer: bytes = b"LTRFEND",
) -> bytes:
    """A LightTools file built from the spec table (not the writer's code)."""
    header = b"LTRF" + u32(major, 0, data_type, far_field, colour, units)
    header += f32(1.0, 2.0, 3.0) + f32(float(np.sum(rays[:, 6])) if len(rays) else 0.0)
    return header + np.asarray(rays, "<f4").tobytes() + trailer


def test_wavelength_example_bytes(tmp_path: Path) -> None:
    """The 3-ray wavelength file: 147 bytes like the LightTools-written sample."""
    data = write(tmp_path / "three.ray", example_batch())
    assert len(data) == 147
    assert data[0:4] == b"LTRF"
    assert data[4:8] == u32(2)  # major version
    assert data[8:12] == u32(0)  # minor version
    assert data[12:16] == u32(0)  # data type: radiometric (W)
    assert data[16:20] == u32(0)  # far field: positions present
    assert data[20:24] == u32(2)  # colour info: wavelength
    assert data[24:28] == u32(1)  # length units: mm
    assert data[28:40] == bytes(12)  # origin
    assert data[40:44] == f32(1.0)  # total flux
    assert data[44:76] == f32(0, 0, 0, 0, 0, 1, 0.25, 450)
    assert data[76:108] == f32(1, 0, 0, *unit(0, 0.0998, 0.9950), 0.5, 550)
    assert data[108:140] == f32(0, 1, 0, *unit(0.0998, 0, 0.9950), 0.25, 650)
    assert data[140:147] == b"LTRFEND"
    info = probe_rays(tmp_path / "three.ray")
    assert (info.format, info.n_rays, info.units, info.has_wavelengths) == (
        "lighttools",
        3,
        "radiometric",
        True,
    )
    assert read_rays(tmp_path / "three.ray").wavelength_nm.tolist() == [450, 550, 650]


def test_photometric(tmp_path: Path) -> None:
    data = write(tmp_path / "lm.ray", random_batch(4), units="photometric")
    assert data[12:16] == u32(1)
    assert data[20:24] == u32(2)  # wavelengths are kept
    assert probe_rays(tmp_path / "lm.ray").units == "photometric"


def test_without_wavelength_column(tmp_path: Path) -> None:
    batch = random_batch(5, wavelengths_nm=(532.0,))
    data = write(tmp_path / "flux.ray", batch, wavelength_column=False)
    assert len(data) == 44 + 5 * 28 + 7
    assert data[20:24] == u32(0)
    records = np.frombuffer(data[44:-7], "<f4").reshape(5, 7)
    np.testing.assert_array_equal(records[:, 6], batch.flux)
    back = read_rays(tmp_path / "flux.ray")
    assert back.wavelength_nm.tolist() == [0.0] * 5
    assert not probe_rays(tmp_path / "flux.ray").has_wavelengths
    with pytest.warns(SpecsourceWarning, match=r"3 distinct wavelengths \(450-650 nm\)"):
        write(tmp_path / "rgb.ray", random_batch(30, wavelengths_nm=(450.0, 550.0, 650.0)),
              wavelength_column=False)  # fmt: skip


def test_wavelengths_are_required_with_colour_info(tmp_path: Path) -> None:
    records = random_batch(3).to_records()
    records["wavelength_nm"] = 0.0
    with pytest.raises(RayFileError, match=r"wavelength 0 nm \(unknown\) cannot go in a LightT"):
        write(tmp_path / "x.ray", RayBatch.from_records(records))
    assert list(tmp_path.iterdir()) == []


def test_zero_flux_dropped_and_total_flux(tmp_path: Path) -> None:
    records = random_batch(400, wavelengths_nm=(450.0, 650.0)).to_records()
    records["flux"][1::3] = 0.0
    path = tmp_path / "z.ray"
    with open_writer(path) as writer:
        writer.write(RayBatch.from_records(records[:100]))
        writer.write(RayBatch.from_records(records[100:]))
    kept = records[records["flux"] > 0]
    data = path.read_bytes()
    assert len(data) == 44 + len(kept) * 32 + 7
    rays = np.frombuffer(data[44:-7], "<f4").reshape(-1, 8)
    np.testing.assert_array_equal(rays[:, 6], kept["flux"])
    np.testing.assert_array_equal(rays[:, 7], kept["wavelength_nm"])
    assert data[40:44] == f32(np.float32(np.sum(rays[:, 6], dtype=np.float64)))
    norm = np.sqrt(np.sum(rays[:, 3:6] * rays[:, 3:6], axis=1, dtype=np.float32))
    assert np.max(np.abs(norm - 1)) <= 1e-6
    assert writer.summary.n_dropped == 400 - len(kept)


@pytest.mark.parametrize("wavelength_column", [True, False])
def test_one_batch_or_many_gives_identical_bytes(tmp_path: Path, wavelength_column: bool) -> None:
    records = random_batch(3000).to_records()
    records["flux"][::7] = 0.0
    with open_writer(tmp_path / "one.ray", wavelength_column=wavelength_column) as writer:
        writer.write(RayBatch.from_records(records))
    with open_writer(tmp_path / "many.ray", wavelength_column=wavelength_column) as writer:
        for start, stop in itertools.pairwise([0, 1, 2, 500, 501, 1777, 2999, 3000]):
            writer.write(RayBatch.from_records(records[start:stop]))
    assert (tmp_path / "one.ray").read_bytes() == (tmp_path / "many.ray").read_bytes()


def test_streams_and_appends_the_trailer_at_close(tmp_path: Path) -> None:
    sizes = []
    with open_writer(tmp_path / "s.ray") as writer:
        for seed in range(3):
            writer.write(random_batch(1000, seed))
            writer._fh.flush()  # type: ignore[union-attr]
            (tmp,) = tmp_path.iterdir()
            assert tmp.name.endswith(".tmp")
            sizes.append(tmp.stat().st_size)
    assert sizes == [44 + 32000, 44 + 64000, 44 + 96000]
    assert (tmp_path / "s.ray").stat().st_size == 44 + 96000 + 7


def test_exception_leaves_nothing_and_keeps_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "x.ray"
    path.write_bytes(b"precious")
    with pytest.raises(ZeroDivisionError), open_writer(path) as writer:
        writer.write(random_batch(10))
        _ = 1 / 0
    assert [p.name for p in tmp_path.iterdir()] == ["x.ray"]
    assert path.read_bytes() == b"precious"


def test_empty_file(tmp_path: Path) -> None:
    with open_writer(tmp_path / "e.ray"):
        pass
    data = (tmp_path / "e.ray").read_bytes()
    assert len(data) == 51 and data[40:44] == f32(0.0) and data[44:] == b"LTRFEND"
    assert len(read_rays(tmp_path / "e.ray")) == 0


def test_round_trip_and_chunks(tmp_path: Path) -> None:
    batch = random_batch(2345, wavelengths_nm=(450.0, 550.0, 650.0))
    write(tmp_path / "r.ray", batch)
    back = read_rays(tmp_path / "r.ray")
    for name in ("x_mm", "y_mm", "z_mm", "flux", "wavelength_nm"):
        np.testing.assert_array_equal(getattr(back, name), getattr(batch, name))
    np.testing.assert_allclose(back.directions(), batch.directions(), atol=2e-7)
    assert [len(c) for c in iter_rays(tmp_path / "r.ray", chunk_rays=1000)] == [1000, 1000, 345]


def test_suffix_and_format_name(tmp_path: Path) -> None:
    assert infer_format("scene.ray") == infer_format("SCENE.RAY") == "lighttools"
    writer = open_writer(tmp_path / "scene.bin", "lighttools")
    assert isinstance(writer, LightToolsWriter)
    writer.abort()
    with pytest.raises(OptionError, match=r"^--units: unknown units"):
        LightToolsWriter(tmp_path / "x.ray", units="lux")  # type: ignore[arg-type]
    write(tmp_path / "t.ray", random_batch(5))
    (tmp_path / "t.ray").rename(tmp_path / "t.txt")  # content wins over the suffix
    assert probe_rays(tmp_path / "t.txt").format == "lighttools"


# --------------------------------------------------------------------------- reader


def test_reader_converts_length_units(tmp_path: Path) -> None:
    rays = np.array([[0.001, 0.002, 0.0, 0, 0, 1, 1.0, 555.0]])
    path = tmp_path / "metres.ray"
    path.write_bytes(hand_made(rays, units=3, data_type=1))
    back = read_rays(path)
    assert back.x_mm.tolist() == pytest.approx([1.0])
    assert back.y_mm.tolist() == pytest.approx([2.0])
    info = probe_rays(path)
    assert (info.units, info.header["length_unit_name"], info.header["origin"]) == (
        "photometric",
        "m",
        (1.0, 2.0, 3.0),
    )
    path.write_bytes(hand_made(rays, units=0))
    with pytest.warns(SpecsourceWarning, match="system units"):
        assert read_rays(path).x_mm.tolist() == pytest.approx([0.001])


def test_truncated_files(tmp_path: Path) -> None:
    path = tmp_path / "cut.ray"
    write(path, random_batch(3))
    data = path.read_bytes()
    path.write_bytes(data[:-1])
    with pytest.raises(RayFileError) as err:
        read_rays(path)
    assert str(err.value) == (
        f"{path}: no LTRFEND trailer at the end of the file (last 7 bytes "
        f"{data[-8:-1].hex(' ')}); truncated file"
    )
    path.write_bytes(data[:-12] + b"LTRFEND")  # trailer kept, records cut
    with pytest.raises(RayFileError) as err:
        probe_rays(path)
    assert str(err.value) == (
        f"{path}: file size 142 is not 44 + n × 32 + 7 bytes for any ray count n "
        "(91 bytes of records, colour info 2); truncated or not a LightTools ray file"
    )
    for size in (50, 20, 4):
        path.write_bytes(data[:size])
        for call in (read_rays, probe_rays, iter_rays):
            with pytest.raises(RayFileError, match=rf"^{path}: file size {size} is smaller than"):
                call(path)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"major": 3}, r"major version 3 \(with polarisation\) at offset 4 is not supported"),
        ({"data_type": 2}, r"data type 2 at offset 12; expected 0 \(W\) or 1 \(lm\)"),
        ({"far_field": 1}, r"far field 1 at offset 16 \(rays without positions\)"),
        ({"colour": 1}, r"colour info 1 \(CIE tristimulus, not supported\) at offset 20"),
        ({"units": 9}, r"length units 9 at offset 24; expected 0 to 7"),
        ({"trailer": b"LTRFENX"}, r"no LTRFEND trailer at the end of the file"),
    ],
)
def test_reader_rejects_bad_headers(tmp_path: Path, kwargs: dict, message: str) -> None:
    path = tmp_path / "bad.ray"
    path.write_bytes(hand_made(np.ones((2, 8)), **kwargs))
    with pytest.raises(RayFileError, match=r"bad\.ray: " + message) as err:
        read_rays(path)
    assert "\n" not in str(err.value)


def test_garbage_and_speos_files(tmp_path: Path) -> None:
    """A .ray file without the signature (e.g. SPEOS) is read by suffix and reported."""
    path = tmp_path / "speos.ray"
    path.write_bytes(f32(1.0, 2.0, 2.0, 2.0, 2.0, 2.0, 0.0) + f32(0, 0, 0, 0, 0, 1, 550, 1))
    with pytest.raises(RayFileError) as err:
        probe_rays(path)
    assert str(err.value).startswith(f"{path}: signature b'\\x00\\x00\\x80?' at offset 0; ")
    assert "SPEOS .ray files are not read" in str(err.value)
    junk = bytes(np.random.default_rng(2).integers(0, 256, 4000, dtype=np.uint8))
    path.write_bytes(b"LTRF" + junk)
    with pytest.raises(RayFileError, match=r"speos\.ray: ") as err:
        iter_rays(path)
    assert "\n" not in str(err.value)

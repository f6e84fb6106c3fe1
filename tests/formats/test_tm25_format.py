"""IES TM-25 ray files: byte layout against research/formats.md §3, rules, reader."""

from __future__ import annotations

import itertools
import math
import struct
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pytest
from raysamples import example_batch, random_batch

from specsource import __version__
from specsource.errors import OptionError, RayFileError
from specsource.formats import (
    TM25Writer,
    infer_format,
    iter_rays,
    open_writer,
    probe_rays,
    read_rays,
    read_sidecar,
)
from specsource.rays import RayBatch

DATE = "2025-01-01T12:00:00Z"
START = 36288  # 256 header + 32 flags + 9 × 4000 description


def f32(value: float) -> bytes:
    return struct.pack("<f", value)


def i32(*values: int) -> bytes:
    return struct.pack(f"<{len(values)}i", *values)


def utf32_field(text: str) -> bytes:
    return text.encode("utf-32-le").ljust(4000, b"\0")


def field(data: bytes, index: int) -> bytes:
    """The 4000 bytes of description field ``index`` (0-8)."""
    offset = 288 + 4000 * index
    return data[offset : offset + 4000]


def unit(l: float, m: float, n: float) -> tuple[float, float, float]:  # noqa: E741
    """The float32 renormalisation the writer applies, computed independently."""
    v = np.array([l, m, n], np.float32)
    norm = np.float32(np.sqrt(np.float32(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])))
    return tuple(float(c) for c in (v / norm).astype(np.float32))


def is_nan_at(data: bytes, offset: int) -> bool:
    return math.isnan(struct.unpack_from("<f", data, offset)[0])


def with_wavelength(batch: RayBatch, wavelength_nm: float) -> RayBatch:
    records = batch.to_records()
    records["wavelength_nm"] = wavelength_nm
    return RayBatch.from_records(records)


def write(path: Path, batch: RayBatch, **kwargs: object) -> bytes:
    kwargs.setdefault("creation_date", DATE)
    with open_writer(path, **kwargs) as writer:
        writer.write(batch)
    return path.read_bytes()


# --------------------------------------------------------------------------- layout


def test_per_ray_wavelength_example_bytes(tmp_path: Path) -> None:
    """The 3-ray per-ray-wavelength example of formats.md §3 (36 384 bytes), field by field."""
    data = write(tmp_path / "test.tm25ray", example_batch(), description="specsource test image")
    assert len(data) == 36384
    assert data[0:4] == b"TM25"
    assert data[4:8] == i32(2013)
    assert data[8:12] == i32(0)  # creation method: simulation
    assert is_nan_at(data, 12)  # Φv unknown
    assert data[16:20] == f32(1.0)  # Φ, W
    assert data[20:28] == struct.pack("<Q", 3)
    assert data[28:56] == DATE.encode("ascii") + bytes(8)
    assert data[56:60] == i32(0)  # ray start position
    assert data[60:64] == i32(2)  # wavelength per ray
    assert is_nan_at(data, 64)  # single wavelength: none
    assert data[68:76] == f32(450.0) + f32(650.0)
    assert data[76:88] == bytes(12)  # no tables, items, text
    assert data[88:256] == bytes(168)
    assert data[256:288] == i32(1, 1, 1, 1, 0, 0, 0, 0)
    assert field(data, 0) == utf32_field("specsource test image")
    assert data[288:292] == b"s\0\0\0"
    assert field(data, 4) == utf32_field(f"specsource {__version__}")
    for empty in (1, 2, 3, 5, 6, 7, 8):
        assert field(data, empty) == bytes(4000)
    ray0 = (0, 0, 0, 0, 0, 1, 0.25, 450)
    ray1 = (1, 0, 0, *unit(0, 0.0998, 0.9950), 0.5, 550)
    ray2 = (0, 1, 0, *unit(0.0998, 0, 0.9950), 0.25, 650)
    assert data[START:] == b"".join(f32(v) for v in (*ray0, *ray1, *ray2))


def test_single_wavelength_example_bytes(tmp_path: Path) -> None:
    """The single-wavelength variant: id 1, λ = 550 in the header, 7 columns (36 372 bytes)."""
    batch = with_wavelength(example_batch(), 550.0)
    data = write(tmp_path / "mono.tm25ray", batch, wavelengths_nm=[550.0])
    assert len(data) == 36372
    assert data[60:64] == i32(1)
    assert data[64:76] == f32(550.0) * 3  # single, min, max
    assert data[16:20] == f32(1.0)
    assert is_nan_at(data, 12)
    assert data[256:288] == i32(1, 1, 1, 0, 0, 0, 0, 0)
    ray1 = (1, 0, 0, *unit(0, 0.0998, 0.9950), 0.5)
    assert data[START + 28 : START + 56] == b"".join(f32(v) for v in ray1)
    back = read_rays(tmp_path / "mono.tm25ray")
    assert back.wavelength_nm.tolist() == [550.0] * 3
    info = probe_rays(tmp_path / "mono.tm25ray")
    assert (info.header["spectral_data_id"], info.header["single_wavelength_nm"]) == (1, 550.0)
    assert info.header["columns"] == ("x", "y", "z", "kx", "ky", "kz", "radiant_flux")
    assert not info.has_wavelengths


def test_wavelength_hint_selects_the_variant(tmp_path: Path) -> None:
    batch = with_wavelength(random_batch(4), 532.0)
    cases = [(None, 2), ([], 2), ([532.0, 532], 1), (np.array([532.0]), 1), ([450, 532], 2)]
    for i, (hint, spectral_id) in enumerate(cases):
        path = tmp_path / f"{i}.tm25ray"
        data = write(path, batch, wavelengths_nm=hint)
        assert data[60:64] == i32(spectral_id)
        assert len(data) == START + 4 * 4 * (8 if spectral_id == 2 else 7)
        assert read_rays(path).wavelength_nm.tolist() == [532.0] * 4  # all one λ: still valid


def test_text_fields(tmp_path: Path) -> None:
    options = {"mode": "spectral", "bands": 31, "seed": np.int64(7)}
    data = write(
        tmp_path / "t.tm25ray",
        random_batch(2),
        light_source_name="Café 😀 scene",
        manufacturer="ACME",
        model_creator="model",
        creator="Ada",
        software="custom 1.0",
        camera="none",
        operating_conditions="drive 350 mA",
        additional_info=options,
        data_reference=Path("images/scene.png"),
    )
    expected = [
        "Café 😀 scene", "ACME", "model", "Ada", "custom 1.0", "none", "drive 350 mA",
        '{"mode":"spectral","bands":31,"seed":7}', "images/scene.png",
    ]  # fmt: skip
    for i, text in enumerate(expected):
        assert field(data, i) == utf32_field(text)
    assert field(data, 0)[20:24] == bytes.fromhex("00 f6 01 00")  # U+1F600 as one code point
    header = probe_rays(tmp_path / "t.tm25ray").header
    names = ("light_source_name", "manufacturer", "model_creator", "creator", "software",
             "camera", "operating_conditions", "additional_info", "data_reference")  # fmt: skip
    assert [header[name] for name in names] == expected


def test_text_fields_are_truncated_to_1000_code_points(tmp_path: Path) -> None:
    data = write(
        tmp_path / "t.tm25ray",
        random_batch(1),
        light_source_name="é" * 1500,
        creator="a\0b\ud800c",  # NUL dropped, lone surrogate replaced
    )
    assert field(data, 0) == ("é" * 1000).encode("utf-32-le")  # full field, no NUL
    assert field(data, 3) == utf32_field("ab\ufffdc")
    header = probe_rays(tmp_path / "t.tm25ray").header
    assert header["light_source_name"] == "é" * 1000
    assert header["creator"] == "ab\ufffdc"


def test_text_fields_default_from_metadata(tmp_path: Path) -> None:
    metadata = {"image": {"path": "data/scene.png", "width": 4}, "options": {"bands": 3}}
    data = write(tmp_path / "m.tm25ray", random_batch(1), metadata=metadata, description="d")
    assert field(data, 0) == utf32_field("d")
    assert field(data, 7) == utf32_field('{"bands":3}')
    assert field(data, 8) == utf32_field("data/scene.png")
    record = read_sidecar(tmp_path / "m.tm25ray")
    assert record is not None
    assert {k: v for k, v in record.items() if not k.startswith("file")} == metadata
    data = write(tmp_path / "n.tm25ray", random_batch(1), metadata=metadata, data_reference="x")
    assert field(data, 8) == utf32_field("x")  # an explicit value wins


def test_creation_date(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    later = datetime(2025, 1, 1, 14, 0, tzinfo=timezone(timedelta(hours=2)))
    data = write(tmp_path / "a.tm25ray", random_batch(1), creation_date=later)
    assert data[28:56] == DATE.encode() + bytes(8)  # converted to UTC
    data = write(tmp_path / "b.tm25ray", random_batch(1), creation_date=datetime(2024, 5, 6))
    assert data[28:56] == b"2024-05-06T00:00:00".ljust(28, b"\0")  # naive: no zone
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1735732800")
    data = write(tmp_path / "c.tm25ray", random_batch(1), creation_date=None)
    assert data[28:56] == DATE.encode() + bytes(8)
    monkeypatch.delenv("SOURCE_DATE_EPOCH")
    before = datetime.now(UTC).replace(microsecond=0)
    writer = TM25Writer(tmp_path / "d.tm25ray")
    writer.abort()
    stamped = datetime.strptime(writer.creation_date, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=UTC)
    assert before <= stamped <= datetime.now(UTC)
    for bad in ("x" * 29, "2025-01-01 é", 20250101):
        with pytest.raises(OptionError, match=r"^creation_date: "):
            TM25Writer(tmp_path / "e.tm25ray", creation_date=bad)  # type: ignore[arg-type]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.tm25ray", "b.tm25ray", "c.tm25ray"]


def test_bad_options(tmp_path: Path) -> None:
    for hint in ([0.0], [550, float("nan")], ["red"]):
        with pytest.raises(OptionError, match=r"^wavelengths_nm: expected"):
            TM25Writer(tmp_path / "x.tm25ray", wavelengths_nm=hint)  # type: ignore[arg-type]
    with pytest.raises(OptionError, match=r"^creation_method: expected 0"):
        TM25Writer(tmp_path / "x.tm25ray", creation_method=2)
    with pytest.raises(OptionError, match=r"^additional_info: cannot be written as JSON"):
        TM25Writer(tmp_path / "x.tm25ray", additional_info={"x": float("nan")})
    with pytest.raises(OptionError, match=r"^camera: expected text, got int"):
        TM25Writer(tmp_path / "x.tm25ray", camera=5)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- units


@pytest.mark.parametrize("hint", [None, [450.0, 550.0]])
def test_photometric_with_per_ray_wavelength_is_refused(tmp_path: Path, hint: object) -> None:
    with pytest.raises(OptionError) as err:
        open_writer(tmp_path / "lm.tm25ray", units="photometric", wavelengths_nm=hint)
    message = str(err.value)
    assert message.startswith("--units: photometric (lm) rays cannot go in a TM-25 file")
    assert "\n" not in message
    assert list(tmp_path.iterdir()) == []


def test_photometric_single_wavelength(tmp_path: Path) -> None:
    batch = with_wavelength(random_batch(50), 555.0)
    data = write(tmp_path / "lm.tm25ray", batch, units="photometric", wavelengths_nm=[555])
    records = np.frombuffer(data, "<f4", offset=START).reshape(50, 7)
    total = np.float32(np.sum(records[:, 6], dtype=np.float64))
    assert data[12:16] == f32(total)  # Φv, lm
    assert is_nan_at(data, 16)  # Φ unknown
    assert data[256:288] == i32(1, 1, 0, 0, 1, 0, 0, 0)  # luminous flag, not radiant
    info = probe_rays(tmp_path / "lm.tm25ray")
    assert info.units == "photometric"
    assert info.header["columns"][6] == "luminous_flux"
    back = read_rays(tmp_path / "lm.tm25ray")
    np.testing.assert_array_equal(back.flux, batch.flux)
    assert back.wavelength_nm.tolist() == [555.0] * 50


# --------------------------------------------------------------------------- ray rules


def test_single_wavelength_refuses_other_wavelengths(tmp_path: Path) -> None:
    path = tmp_path / "mono.tm25ray"
    good = with_wavelength(random_batch(3), 550.0)
    with TM25Writer(path, wavelengths_nm=[550], creation_date=DATE) as writer:
        writer.write(good)
        with pytest.raises(RayFileError) as err:
            writer.write(random_batch(3, wavelengths_nm=(450.0,)))
        assert str(err.value) == (
            f"{path}: 3 rays have other wavelengths than the single wavelength 550 nm the "
            "file was opened for (e.g. 450 nm); give every wavelength in wavelengths_nm, or "
            "none, to write a wavelength per ray"
        )
        writer.write(good)  # the writer stays usable
    assert probe_rays(path).n_rays == 6


def test_per_ray_wavelength_needs_wavelengths(tmp_path: Path) -> None:
    batch = with_wavelength(random_batch(2), 0.0)
    with pytest.raises(RayFileError, match=r"wavelength 0 nm \(unknown\) cannot go in a TM-25"):
        write(tmp_path / "x.tm25ray", batch)
    assert list(tmp_path.iterdir()) == []


def test_zero_flux_dropped_and_header_totals(tmp_path: Path) -> None:
    batch = random_batch(300, wavelengths_nm=(450.0, 550.0, 650.0))
    records = batch.to_records()
    records["flux"][::4] = 0.0
    path = tmp_path / "z.tm25ray"
    with open_writer(path, creation_date=DATE) as writer:
        assert writer.write(RayBatch.from_records(records)) == 225
    assert writer.summary.n_dropped == 75
    data = path.read_bytes()
    assert len(data) == START + 225 * 32
    assert struct.unpack_from("<Q", data, 20)[0] == 225
    rays = np.frombuffer(data, "<f4", offset=START).reshape(225, 8)
    assert (rays[:, 6] > 0).all()
    np.testing.assert_array_equal(rays[:, 6], records["flux"][records["flux"] > 0])
    assert data[16:20] == f32(np.float32(np.sum(rays[:, 6], dtype=np.float64)))
    assert data[68:76] == f32(rays[:, 7].min()) + f32(rays[:, 7].max())
    norm = np.sqrt(np.sum(rays[:, 3:6] * rays[:, 3:6], axis=1, dtype=np.float32))
    assert np.max(np.abs(norm - 1)) <= 1e-6


@pytest.mark.parametrize("hint", [None, [550.0]])
def test_one_batch_or_many_gives_identical_bytes(tmp_path: Path, hint: object) -> None:
    records = random_batch(3000).to_records()
    records["flux"][::7] = 0.0
    with open_writer(tmp_path / "one.tm25ray", wavelengths_nm=hint, creation_date=DATE) as w:
        w.write(RayBatch.from_records(records))
    cuts = [0, 1, 2, 500, 501, 1777, 2999, 3000]
    with open_writer(tmp_path / "many.tm25ray", wavelengths_nm=hint, creation_date=DATE) as w:
        for start, stop in itertools.pairwise(cuts):
            w.write(RayBatch.from_records(records[start:stop]))
    one = (tmp_path / "one.tm25ray").read_bytes()
    assert one == (tmp_path / "many.tm25ray").read_bytes()


def test_without_a_pinned_date_only_the_date_differs(tmp_path: Path) -> None:
    batch = random_batch(20)
    paths = [tmp_path / "a.tm25ray", tmp_path / "b.tm25ray"]
    for path, date in zip(paths, ["2025-01-01T00:00:00Z", None], strict=True):
        with TM25Writer(path, creation_date=date) as writer:
            writer.write(batch)
    a, b = (p.read_bytes() for p in paths)
    assert a[:28] == b[:28] and a[56:] == b[56:]


def test_streams_to_the_temporary_file(tmp_path: Path) -> None:
    sizes = []
    with open_writer(tmp_path / "s.tm25ray") as writer:
        for seed in range(3):
            writer.write(random_batch(1000, seed))
            writer._fh.flush()  # type: ignore[union-attr]
            (tmp,) = tmp_path.iterdir()
            assert tmp.name.endswith(".tmp")
            sizes.append(tmp.stat().st_size)
    assert sizes == [START + 32000, START + 64000, START + 96000]


def test_exception_leaves_nothing_and_keeps_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "x.tm25ray"
    path.write_bytes(b"precious")
    with pytest.raises(ZeroDivisionError), open_writer(path) as writer:
        writer.write(random_batch(10))
        _ = 1 / 0
    assert [p.name for p in tmp_path.iterdir()] == ["x.tm25ray"]
    assert path.read_bytes() == b"precious"


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "e.tm25ray"
    with open_writer(path, creation_date=DATE):
        pass
    data = path.read_bytes()
    assert len(data) == START
    assert data[16:20] == f32(0.0)
    assert struct.unpack_from("<Q", data, 20)[0] == 0
    assert is_nan_at(data, 68) and is_nan_at(data, 72)
    assert len(read_rays(path)) == 0
    with open_writer(tmp_path / "h.tm25ray", wavelengths_nm=[450, 650], creation_date=DATE):
        pass
    assert (tmp_path / "h.tm25ray").read_bytes()[68:76] == f32(450) + f32(650)


def test_round_trip_and_chunks(tmp_path: Path) -> None:
    batch = random_batch(2345, wavelengths_nm=(450.0, 550.0, 650.0))
    path = tmp_path / "r.tm25ray"
    write(path, batch)
    back = read_rays(path)
    for name in ("x_mm", "y_mm", "z_mm", "flux", "wavelength_nm"):
        np.testing.assert_array_equal(getattr(back, name), getattr(batch, name))
    np.testing.assert_allclose(back.directions(), batch.directions(), atol=2e-7)
    chunks = list(iter_rays(path, chunk_rays=1000))
    assert [len(c) for c in chunks] == [1000, 1000, 345]
    info = probe_rays(path)
    assert (info.format, info.n_rays, info.units, info.has_wavelengths) == (
        "tm25",
        2345,
        "radiometric",
        True,
    )


# --------------------------------------------------------------------------- registry


def test_suffix_and_format_name(tmp_path: Path) -> None:
    assert infer_format("scene.tm25ray") == infer_format("SCENE.TM25RAY") == "tm25"
    writer = open_writer(tmp_path / "scene.bin", "tm25")
    assert isinstance(writer, TM25Writer)
    writer.abort()
    write(tmp_path / "t.tm25ray", random_batch(5))
    (tmp_path / "t.tm25ray").rename(tmp_path / "t.sdf")  # content wins over the suffix
    assert probe_rays(tmp_path / "t.sdf").format == "tm25"


# --------------------------------------------------------------------------- reader


def test_truncated_files(tmp_path: Path) -> None:
    path = tmp_path / "cut.tm25ray"
    write(path, random_batch(3))
    data = path.read_bytes()
    path.write_bytes(data[:-1])
    with pytest.raises(RayFileError) as err:
        read_rays(path)
    assert str(err.value) == (
        f"{path}: file size {START + 95} does not match {START} + 3 × 32 bytes = {START + 96} "
        "(header: 3 rays, 8 columns per ray); truncated or not a TM-25 ray file"
    )
    for size in (START - 1, 100, 4):
        path.write_bytes(data[:size])
        for call in (read_rays, probe_rays, iter_rays):
            with pytest.raises(RayFileError) as err:
                call(path)
            message = str(err.value)
            assert message.startswith(f"{path}: file size {size} is smaller than the 36288-byte")
            assert "\n" not in message


def test_garbage_files(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    junk = bytes(rng.integers(0, 256, 40000, dtype=np.uint8))
    path = tmp_path / "junk.tm25ray"
    path.write_bytes(junk)  # no magic: read as TM-25 because of the suffix
    with pytest.raises(RayFileError, match=r"junk\.tm25ray: file type b'.*' at offset 0; expected"):
        read_rays(path)
    path.write_bytes(b"TM25" + junk[4:])
    with pytest.raises(RayFileError, match=r"junk\.tm25ray: version -?\d+ at offset 4; expected"):
        probe_rays(path)
    path.write_bytes(b"TM25" + i32(2013) + junk[8:])
    with pytest.raises(RayFileError) as err:
        iter_rays(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)


def header_bytes(
    *,
    n_rays: int = 0,
    spectral_id: int = 0,
    single: float = float("nan"),
    n_tables: int = 0,
    n_items: int = 0,
    text_bytes: int = 0,
    flags: tuple[int, ...] = (1, 1, 1, 0, 0, 0, 0, 0),
    version: int = 2013,
) -> bytes:
    """A hand-made 36 288-byte TM-25 header (not the writer's code)."""
    head = (
        b"TM25" + i32(version, 1) + f32(2.0) + f32(float("nan")) + struct.pack("<Q", n_rays)
        + b"2020-02-02 02:02:02".ljust(28, b"\0") + i32(0, spectral_id) + f32(single)
        + f32(400) + f32(700) + i32(n_tables, n_items, text_bytes) + bytes(168)
    )  # fmt: skip
    return head + i32(*flags) + utf32_field("LED") + bytes(32000)


def test_reader_walks_tables_labels_and_text(tmp_path: Path) -> None:
    """A third-party file: luminous flux only, one spectral table, two extra columns, text."""
    table = i32(3) + b"".join(f32(v) for v in (450, 0.5, 550, 1.0, 650, 0.25))  # 28 bytes
    labels = utf32_field("first")[:512] + utf32_field("second")[:512]
    text = "note".encode("utf-32-le").ljust(64, b"\0")
    rays = np.arange(2 * 9, dtype="<f4").reshape(2, 9)
    rays[:, 3:6] = (0, 0, 1)
    path = tmp_path / "osram.tm25ray"
    path.write_bytes(
        header_bytes(n_rays=2, spectral_id=3, n_tables=1, n_items=2, text_bytes=64,
                     flags=(1, 1, 0, 0, 1, 0, 0, 0))
        + table + bytes(4) + labels + text + rays.tobytes()
    )  # fmt: skip
    info = probe_rays(path)
    h = info.header
    assert h["data_offset"] == START + 32 + 1024 + 64
    assert h["columns"] == ("x", "y", "z", "kx", "ky", "kz", "luminous_flux", "first", "second")
    assert (h["column_labels"], h["additional_text"], h["light_source_name"]) == (
        ["first", "second"],
        "note",
        "LED",
    )
    np.testing.assert_array_equal(h["spectral_tables"][0]["wavelength_nm"], [450, 550, 650])
    np.testing.assert_array_equal(h["spectral_tables"][0]["weight"], [0.5, 1.0, 0.25])
    assert (h["luminous_flux_lm"], h["radiant_flux_w"], h["creation_method"]) == (2.0, None, 1)
    assert (info.units, info.has_wavelengths, info.n_rays) == ("photometric", False, 2)
    back = read_rays(path)
    assert back.flux.tolist() == [6.0, 15.0]
    assert back.x_mm.tolist() == [0.0, 9.0]
    assert back.wavelength_nm.tolist() == [0.0, 0.0]


@pytest.mark.parametrize("stokes_columns", [6, 3])
def test_reader_stokes_columns(tmp_path: Path, stokes_columns: int) -> None:
    """JMO counts 6 columns for the Stokes flag, Boxler 3: the file size decides."""
    n_cols = 8 + stokes_columns
    rays = np.ones((2, n_cols), "<f4")
    rays[:, 7] = 555.0
    path = tmp_path / "pol.tm25ray"
    path.write_bytes(
        header_bytes(n_rays=2, spectral_id=2, flags=(1, 1, 1, 1, 0, 1, 0, 0)) + rays.tobytes()
    )
    assert len(probe_rays(path).header["columns"]) == n_cols
    assert read_rays(path).wavelength_nm.tolist() == [555.0, 555.0]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"version": 2020}, r"version 2020 at offset 4; expected 2013"),
        ({"flags": (1, 0, 1, 0, 0, 0, 0, 0)}, r"position and direction flags .* are 1, 0"),
        ({"flags": (1, 1, 2, 0, 0, 0, 0, 0)}, r"radiant_flux flag 2 at offset 264"),
        ({"flags": (1, 1, 0, 0, 0, 0, 0, 0)}, r"neither the radiant nor the luminous flux"),
        ({"spectral_id": 7}, r"spectral data identifier 7 at offset 60; expected 0 to 4"),
        ({"spectral_id": 1}, r"single wavelength nan nm at offset 64; expected > 0"),
        ({"spectral_id": 2}, r"identifier 2 \(wavelength per ray\) but the wavelength flag"),
        ({"spectral_id": 3}, r"identifier 3 needs spectral tables"),
        ({"n_items": -1}, r"additional items -1 at offset 80; expected >= 0"),
        ({"n_tables": 1}, r"spectral table 1 of 1 at offset 36288 is past the end"),
        ({"n_items": 3}, r"smaller than the 37824 bytes its header blocks need"),
    ],
)
def test_reader_rejects_bad_headers(tmp_path: Path, kwargs: dict, message: str) -> None:
    path = tmp_path / "bad.tm25ray"
    path.write_bytes(header_bytes(**kwargs))
    with pytest.raises(RayFileError, match=r"bad\.tm25ray: (.* )?" + message) as err:
        probe_rays(path)
    assert "\n" not in str(err.value)


def test_reader_rejects_empty_spectral_table(tmp_path: Path) -> None:
    path = tmp_path / "bad.tm25ray"
    path.write_bytes(header_bytes(spectral_id=3, n_tables=1) + i32(0) + bytes(28))
    with pytest.raises(RayFileError, match=r"spectral table 1 at offset 36288 has 0 entries"):
        read_rays(path)


def test_sizes_are_computed_from_the_counts(tmp_path: Path) -> None:
    """A huge ray count in a small file is reported, not allocated."""
    path = tmp_path / "big.tm25ray"
    path.write_bytes(header_bytes(n_rays=2**60) + bytes(28))
    with pytest.raises(RayFileError, match=rf"= {START + 2**60 * 28} \(header: {2**60} rays"):
        read_rays(path)

"""TracePro text ray files: exact header and number text (research/formats.md §1)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from raysamples import example_batch, random_batch

from specsource.errors import RayFileError
from specsource.formats import iter_rays, open_writer, probe_rays, read_rays
from specsource.rays import RayBatch

HEADER = (
    "!! specsource test\r\n"
    "# NbrRays Requested:            3,  NbrRays Generated:            3\r\n"
    "Angular Range PolarBeg:   0.0000, PolarEnd: 180.0000, AzimuthBeg:   0.0000, AzimuthEnd: 360.0000\r\n"
    "Rotation AboutX   0.0000, AboutY   0.0000, AboutZ   0.0000\r\n"
    "Translation X   0.0000, Y   0.0000, Z   0.0000\r\n"
    "Scale X   1.0000, Y   1.0000, Z   1.0000\r\n"
    "Conversion Factor From Meters 1000.0000\r\n"
    "X Pos Y Pos Z Pos X Vec Y Vec Z Vec Inc Flux Wavelength\r\n"
)


def write(path: Path, *batches: RayBatch, **kwargs: object) -> str:
    with open_writer(path, **kwargs) as writer:
        for batch in batches:
            writer.write(batch)
    return path.read_bytes().decode("ascii")


def test_exact_text(tmp_path: Path) -> None:
    text = write(tmp_path / "test.txt", example_batch(), description="specsource test")
    lines = text.split("\r\n")
    assert text.startswith(HEADER)
    assert lines[8] == (
        "  0.000000E+00  0.000000E+00  0.000000E+00  0.000000E+00  0.000000E+00  1.000000E+00"
        "  2.500000E-01  4.500000E-01"
    )
    # 0.0998 / |(0, 0.0998, 0.9950)| in float32 = 0.09980075, 0.9950075
    assert lines[9] == (
        "  1.000000E+00  0.000000E+00  0.000000E+00  0.000000E+00  9.980075E-02  9.950075E-01"
        "  5.000000E-01  5.500000E-01"
    )
    assert lines[10].split() == [
        "0.000000E+00", "1.000000E+00", "0.000000E+00", "9.980075E-02", "0.000000E+00",
        "9.950075E-01", "2.500000E-01", "6.500000E-01",
    ]  # fmt: skip
    assert lines[11:] == [""]  # every line, the last included, ends in CR LF


def test_count_is_patched_fixed_width(tmp_path: Path) -> None:
    text = write(tmp_path / "many.txt", random_batch(1234), random_batch(10, seed=1))
    lines = text.split("\r\n")
    assert lines[1] == "# NbrRays Requested:         1244,  NbrRays Generated:         1244"
    assert len(lines) == 8 + 1244 + 1
    assert {len(line) for line in lines[8:-1]} == {8 * 14}
    empty = write(tmp_path / "empty.txt")
    assert (
        empty.split("\r\n")[1]
        == "# NbrRays Requested:            0,  NbrRays Generated:            0"
    )
    assert len(empty) == len(HEADER) - len("specsource test") + len("specsource ray source")


def test_seven_columns(tmp_path: Path) -> None:
    text = write(tmp_path / "seven.txt", example_batch(), wavelength_column=False)
    lines = text.split("\r\n")
    assert lines[7] == "X Pos Y Pos Z Pos X Vec Y Vec Z Vec Inc Flux"
    assert len(lines[8].split()) == 7
    back = read_rays(tmp_path / "seven.txt")
    assert back.wavelength_nm.tolist() == [0.0, 0.0, 0.0]
    assert not probe_rays(tmp_path / "seven.txt").has_wavelengths


def test_round_trip_within_text_precision(tmp_path: Path) -> None:
    batch = random_batch(5000, wavelengths_nm=(450.0, 550.0, 650.0))
    write(tmp_path / "r.txt", batch)
    back = read_rays(tmp_path / "r.txt")
    assert len(back) == 5000
    for name in ("x_mm", "y_mm", "z_mm", "l", "m", "n", "flux", "wavelength_nm"):
        # 7 significant digits: relative error at most 5e-7 (plus float32 rounding)
        np.testing.assert_allclose(getattr(back, name), getattr(batch, name), rtol=6e-7, atol=1e-12)
    np.testing.assert_array_equal(back.wavelength_nm, batch.wavelength_nm)
    info = probe_rays(tmp_path / "r.txt")
    assert info.n_rays == 5000
    assert info.header["conversion_factor_from_meters"] == 1000.0
    assert info.header["description"] == "specsource ray source"
    assert info.units == "unknown"


def test_reads_third_party_seven_column_file(tmp_path: Path) -> None:
    """The SourceFileSubsampler layout: LF endings, 7 columns, trailing spaces, factor 1."""
    path = tmp_path / "vendor.dat"  # .dat, but TracePro text: recognised by content
    path.write_text(
        "!! Source file: led.txt\n"
        "# NbrRays Requested: 5,  NbrRays Generated: 2\n"
        "Angular Range PolarBeg:   0.0000, PolarEnd: 180.0000, AzimuthBeg:   0.0000, AzimuthEnd: 360.0000\n"
        "Rotation AboutX   0.0000, AboutY   0.0000, AboutZ   0.0000\n"
        "Translation X   0.0000, Y   0.0000, Z   0.0000\n"
        "Scale X   1.0000, Y   1.0000, Z   1.0000\n"
        "Conversion Factor From Meters   1.0000\n"
        "X Pos Y Pos Z Pos X Vec Y Vec Z Vec Inc Flux\n"
        "1.000000E-03 0.000000E+00 0.000000E+00 0.000000E+00 0.000000E+00 1.000000E+00 5.000000E-01 \n"
        "\n"
        "0.000000E+00 2.000000E-03 0.000000E+00 0.000000E+00 6.000000E-01 8.000000E-01 2.500000E-01 \n"
    )
    info = probe_rays(path)
    assert (info.format, info.n_rays) == ("tracepro", 2)
    assert info.header["nbr_rays_requested"] == 5
    back = read_rays(path)
    assert back.x_mm.tolist() == pytest.approx([1.0, 0.0])  # metres -> mm
    assert back.y_mm.tolist() == pytest.approx([0.0, 2.0])
    assert back.flux.tolist() == [0.5, 0.25]
    assert back.wavelength_nm.tolist() == [0.0, 0.0]


def test_chunked_reading(tmp_path: Path) -> None:
    batch = random_batch(2500)
    write(tmp_path / "c.txt", batch)
    chunks = list(iter_rays(tmp_path / "c.txt", chunk_rays=1000))
    assert [len(c) for c in chunks] == [1000, 1000, 500]
    np.testing.assert_array_equal(
        RayBatch.concatenate(chunks).flux, read_rays(tmp_path / "c.txt").flux
    )


def test_truncated_mid_line(tmp_path: Path) -> None:
    path = tmp_path / "cut.txt"
    write(path, random_batch(20))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 50])
    with pytest.raises(RayFileError, match=r"cut\.txt: line 28 has 5 numbers; expected 8"):
        read_rays(path)


def test_truncated_at_line_end(tmp_path: Path) -> None:
    path = tmp_path / "short.txt"
    write(path, random_batch(20))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 5 * 114])
    message = (
        f"{path}: header says 20 rays (NbrRays Generated) but the file has 15 ray lines; "
        "truncated or edited file"
    )
    with pytest.raises(RayFileError) as err:
        read_rays(path)
    assert str(err.value) == message
    with pytest.raises(RayFileError) as err:
        probe_rays(path)
    assert str(err.value) == message
    # a third-party (variable-width) file is counted line by line
    path.write_text("# NbrRays Generated: 3\n1 2 3 0 0 1 5\n\n4 5 6 0 0 1 0.25\n")
    with pytest.raises(RayFileError, match=r"header says 3 rays .* has 2 ray lines"):
        probe_rays(path)


def test_not_text(tmp_path: Path) -> None:
    path = tmp_path / "binary.txt"
    path.write_bytes(b"!! x\r\n\x00\x01\x02 1 2 3\r\n")
    with pytest.raises(RayFileError, match=r"binary\.txt: line 2 is not text \(byte 0x00"):
        read_rays(path)


def test_wrong_number_of_columns(tmp_path: Path) -> None:
    path = tmp_path / "five.txt"
    path.write_text("# rays\n1 2 3 4 5\n")
    with pytest.raises(RayFileError, match=r"five\.txt: line 2 has 5 numbers; expected 7"):
        probe_rays(path)


def test_chunks_larger_than_the_parse_unit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import specsource.formats.tracepro as tracepro

    monkeypatch.setattr(tracepro, "_PARSE_LINES", 7)
    batch = random_batch(45)
    write(tmp_path / "c.txt", batch)
    chunks = list(iter_rays(tmp_path / "c.txt", chunk_rays=20))
    assert [len(c) for c in chunks] == [20, 20, 5]
    joined = RayBatch.concatenate(chunks)
    np.testing.assert_allclose(joined.flux, batch.flux, rtol=6e-7)
    assert len(read_rays(tmp_path / "c.txt")) == 45

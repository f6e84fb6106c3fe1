"""Reading: content sniffing, chunked iteration, and one-line errors for bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from raysamples import VARIANTS, random_batch

from specsource.errors import OptionError, RayFileError
from specsource.formats import iter_rays, open_writer, probe_rays, read_rays
from specsource.rays import RayBatch

NAMES = [name for name, _, _ in VARIANTS]


def write(path: Path, batch: RayBatch, **kwargs: object) -> None:
    with open_writer(path, **kwargs) as writer:
        writer.write(batch)


@pytest.mark.parametrize(("name", "format", "spectral"), VARIANTS)
def test_probe_and_iterate(tmp_path: Path, name: str, format: str, spectral: bool) -> None:
    batch = random_batch(2345, wavelengths_nm=(532.0,))
    write(tmp_path / name, batch)
    info = probe_rays(tmp_path / name)
    assert (info.format, info.n_rays, info.has_wavelengths) == (format, 2345, spectral)
    chunks = list(iter_rays(tmp_path / name, chunk_rays=1000))
    assert [len(c) for c in chunks] == [1000, 1000, 345]
    whole = read_rays(tmp_path / name)
    joined = RayBatch.concatenate(chunks)
    for field in ("x_mm", "flux", "wavelength_nm", "n"):
        np.testing.assert_array_equal(getattr(joined, field), getattr(whole, field))
    np.testing.assert_allclose(whole.wavelength_nm, 532.0, rtol=1e-7)


@pytest.mark.parametrize("target", ["rays.dat", "rays.sdf", "rays.bin"])
def test_content_wins_over_suffix(tmp_path: Path, target: str) -> None:
    """A TracePro text file, a Zemax file and an npy file are read whatever their name."""
    batch = random_batch(10)
    for source in ("t.txt", "z.sdf", "n.npy"):
        write(tmp_path / source, batch)
        (tmp_path / source).rename(tmp_path / target)
        info = probe_rays(tmp_path / target, format="npy")  # an explicit format does not override
        assert info.format == {"t.txt": "tracepro", "z.sdf": "zemax", "n.npy": "npy"}[source]
        assert len(read_rays(tmp_path / target)) == 10


@pytest.mark.parametrize("name", NAMES)
def test_zero_byte_file(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_bytes(b"")
    with pytest.raises(RayFileError) as err:
        read_rays(path)
    assert (
        str(err.value)
        == f"{path}: empty file (0 bytes); expected a Zemax, TracePro, TM-25, LightTools or .npy ray file"
    )


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("junk.sdf", r"junk\.sdf: identifier -?\d+ at offset 0; expected 1010 or 8675309"),
        ("junk.dat", r"junk\.dat: identifier -?\d+ at offset 0; expected 1010 or 8675309"),
        ("junk.txt", r"junk\.txt: line 1 is not text \(byte 0x"),
        ("junk.npy", r"junk\.npy: not a readable \.npy file"),
        ("junk.xyz", r"junk\.xyz: not a recognised ray file \(starts with bytes "),
    ],
)
def test_random_bytes(tmp_path: Path, name: str, message: str) -> None:
    path = tmp_path / name
    path.write_bytes(bytes(np.random.default_rng(5).integers(0, 256, 4000, dtype=np.uint8)))
    with pytest.raises(RayFileError, match=message):
        read_rays(path)
    with pytest.raises(RayFileError, match=message):
        probe_rays(path)
    with pytest.raises(RayFileError, match=message):
        iter_rays(path)  # raises at the call, not at the first next()


@pytest.mark.parametrize("name", ["rays.sdf", "rays.dat", "rays.npy"])
def test_truncated_binary_files(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    write(path, random_batch(10))
    data = path.read_bytes()
    for size in (len(data) - 1, len(data) - 30, 150):
        path.write_bytes(data[:size])
        with pytest.raises(RayFileError) as err:
            probe_rays(path)
        assert str(err.value).startswith(f"{path}: ")
        with pytest.raises(RayFileError, match=r"file size \d+ |EOF: reading array header"):
            read_rays(path)


def test_text_junk_with_explicit_format(tmp_path: Path) -> None:
    path = tmp_path / "notes.log"
    path.write_text("hello\nworld\n")
    with pytest.raises(RayFileError, match=r"notes\.log: not a recognised ray file"):
        read_rays(path)
    with pytest.raises(RayFileError, match=r"notes\.log: no ray line in the first 64 lines"):
        path.write_text("hello\n" * 100)
        read_rays(path, format="tracepro")


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(RayFileError, match=r"nope\.sdf: no such file"):
        read_rays(tmp_path / "nope.sdf")
    with pytest.raises(RayFileError, match="is a directory"):
        probe_rays(tmp_path)


@pytest.mark.parametrize("bad", [0, -5, 2.5, True, "10"])
def test_chunk_rays_must_be_positive(tmp_path: Path, bad: object) -> None:
    write(tmp_path / "r.npy", random_batch(3))
    with pytest.raises(OptionError, match=r"^chunk_rays: expected a positive integer"):
        iter_rays(tmp_path / "r.npy", chunk_rays=bad)  # type: ignore[arg-type]

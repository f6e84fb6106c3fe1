"""What every writer guarantees: validation, zero-flux dropping, totals, atomicity, streaming."""

from __future__ import annotations

import gc
import itertools
import os
import struct
from pathlib import Path

import numpy as np
import pytest
from raysamples import VARIANTS, random_batch

from specsource.errors import OptionError, RayFileError, SpecsourceWarning
from specsource.formats import open_writer, probe_rays, read_rays
from specsource.rays import RayBatch

NAMES = [name for name, _, _ in VARIANTS]


def rays_for(name: str, n: int = 200, seed: int = 0) -> RayBatch:
    """One wavelength for the flux-only Zemax file (no warning), three for the others."""
    wavelengths = (550.0,) if name.endswith(".dat") else (450.0, 550.0, 650.0)
    return random_batch(n, seed, wavelengths_nm=wavelengths)


def header_total(path: Path) -> float | None:
    """The total flux the file's header states (Zemax only), as float32."""
    if path.suffix == ".sdf" or path.suffix == ".dat":
        source, ray_set = struct.unpack_from("<2f", path.read_bytes(), 108)
        assert source == ray_set
        return source
    return None


def header_count(path: Path) -> int:
    return probe_rays(path).n_rays


@pytest.mark.parametrize("name", NAMES)
def test_zero_flux_rays_are_dropped(tmp_path: Path, name: str) -> None:
    batch = rays_for(name, 100)
    flux = batch.flux.copy()
    flux[::3] = 0.0
    records = batch.to_records()
    records["flux"] = flux
    path = tmp_path / name
    with open_writer(path) as writer:
        assert writer.write(RayBatch.from_records(records)) == 66
        assert writer.write(RayBatch.from_records(records[:0])) == 0
    summary = writer.summary
    assert (summary.n_rays, summary.n_dropped) == (66, 34)
    back = read_rays(path)
    assert len(back) == header_count(path) == 66
    assert (back.flux > 0).all()
    kept = flux[flux > 0]
    assert summary.total_flux == float(np.sum(kept, dtype=np.float64))
    if (total := header_total(path)) is not None:
        assert total == np.float32(np.sum(back.flux, dtype=np.float64))
        assert total == np.float32(summary.total_flux)
    np.testing.assert_allclose(back.flux, kept, rtol=6e-7)


@pytest.mark.parametrize("name", NAMES)
def test_header_total_equals_sum_of_ray_fluxes(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    with open_writer(path) as writer:
        for seed in range(5):
            writer.write(rays_for(name, 1000, seed))
    back = read_rays(path)
    assert len(back) == header_count(path) == 5000
    if (total := header_total(path)) is not None:
        assert total == np.float32(np.sum(back.flux, dtype=np.float64))


@pytest.mark.parametrize("name", NAMES)
def test_directions_are_renormalised(tmp_path: Path, name: str) -> None:
    batch = rays_for(name, 500)
    scale = np.random.default_rng(3).uniform(0.2, 5.0, 500).astype(np.float32)
    records = batch.to_records()
    for c in "lmn":
        records[c] *= scale
    path = tmp_path / name
    with open_writer(path) as writer:
        writer.write(RayBatch.from_records(records))
    back = read_rays(path)
    l, m, n = back.l, back.m, back.n  # noqa: E741
    norm = np.sqrt(l * l + m * m + n * n)
    assert norm.dtype == np.float32
    assert np.max(np.abs(norm - 1)) <= 1e-6
    np.testing.assert_allclose(back.directions(), batch.directions(), atol=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_one_batch_or_many_gives_identical_bytes(tmp_path: Path, name: str) -> None:
    batch = rays_for(name, 3000)
    records = batch.to_records()
    records["flux"][::7] = 0.0  # dropped rays in some chunks too
    with open_writer(tmp_path / ("one_" + name)) as writer:
        writer.write(RayBatch.from_records(records))
    cuts = [0, 1, 2, 500, 501, 1777, 2999, 3000]
    with open_writer(tmp_path / ("many_" + name)) as writer:
        for start, stop in itertools.pairwise(cuts):
            writer.write(RayBatch.from_records(records[start:stop]))
    one = (tmp_path / ("one_" + name)).read_bytes()
    many = (tmp_path / ("many_" + name)).read_bytes()
    assert one == many


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("flux", -1.0, r"ray 15 has flux -1\.0 \(negative\); expected a finite flux >= 0"),
        ("flux", np.nan, r"ray 15 has flux nan \(not finite\)"),
        ("flux", np.inf, r"ray 15 has flux inf \(not finite\)"),
        ("x_mm", np.inf, r"ray 15 has x_mm = inf; expected finite"),
        ("m", np.nan, r"ray 15 has m = nan; expected finite"),
        (
            "wavelength_nm",
            -450.0,
            r"ray 15 has wavelength_nm = -450\.0; expected a finite wavelength",
        ),
    ],
)
@pytest.mark.parametrize("name", NAMES)
def test_bad_rays_are_rejected(
    tmp_path: Path, name: str, field: str, value: float, message: str
) -> None:
    path = tmp_path / name
    good = rays_for(name, 10)
    records = good.to_records()
    records[field][5] = value
    with open_writer(path) as writer:
        writer.write(good)
        with pytest.raises(RayFileError, match=message) as err:
            writer.write(RayBatch.from_records(records))
        assert str(err.value).startswith(str(path))
        writer.write(good)  # the writer stays usable; nothing of the bad batch was written
    assert header_count(path) == 20


@pytest.mark.parametrize("name", NAMES)
def test_zero_direction_is_rejected(tmp_path: Path, name: str) -> None:
    records = rays_for(name, 10).to_records()
    records["flux"][1] = 0.0  # dropped: the index reported is still the input's
    records["l"][4] = records["m"][4] = records["n"][4] = 0.0
    with pytest.raises(RayFileError, match=r"ray 4 has direction \(0\.0, 0\.0, 0\.0\)"):
        with open_writer(tmp_path / name) as writer:
            writer.write(RayBatch.from_records(records))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", NAMES)
def test_exception_leaves_nothing(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    with pytest.raises(ZeroDivisionError), open_writer(path) as writer:
        writer.write(rays_for(name))
        assert [p.name for p in tmp_path.iterdir()] != []  # the temporary file
        _ = 1 / 0
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", NAMES)
def test_abort_leaves_existing_file_untouched(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_bytes(b"precious")
    writer = open_writer(path)
    writer.write(rays_for(name))
    assert path.read_bytes() == b"precious"  # nothing under the final name while writing
    writer.abort()
    writer.abort()  # idempotent
    assert path.read_bytes() == b"precious"
    assert [p.name for p in tmp_path.iterdir()] == [name]
    with pytest.raises(RayFileError, match="already aborted"):
        writer.write(rays_for(name))
    with pytest.raises(RayFileError, match="already aborted"):
        writer.close()


@pytest.mark.parametrize("name", NAMES)
def test_close_replaces_existing_file(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_bytes(b"old")
    writer = open_writer(path)
    writer.write(rays_for(name, 5))
    summary = writer.close()
    assert writer.close() is summary  # idempotent
    assert writer.closed
    assert header_count(path) == 5
    assert [p.name for p in tmp_path.iterdir()] == [name]
    with pytest.raises(RayFileError, match="already closed"):
        writer.write(rays_for(name, 5))


@pytest.mark.parametrize("name", NAMES)
def test_writes_stream_to_the_temporary_file(tmp_path: Path, name: str) -> None:
    """Each batch reaches the file as it is written (memory does not grow with rays)."""
    with open_writer(tmp_path / name) as writer:
        sizes = []
        for seed in range(3):
            writer.write(rays_for(name, 1000, seed))
            writer._fh.flush()  # type: ignore[union-attr]
            (tmp,) = tmp_path.iterdir()
            assert tmp.name.startswith(f".{name}.{os.getpid()}.") and tmp.name.endswith(".tmp")
            sizes.append(tmp.stat().st_size)
    step = sizes[1] - sizes[0]
    assert step > 1000 * 27
    assert sizes[2] - sizes[1] == step


@pytest.mark.parametrize("name", NAMES)
def test_dropped_writer_cleans_up(tmp_path: Path, name: str) -> None:
    writer = open_writer(tmp_path / name)
    writer.write(rays_for(name))
    del writer
    gc.collect()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", NAMES)
def test_empty_file_is_valid(tmp_path: Path, name: str) -> None:
    with open_writer(tmp_path / name) as writer:
        pass
    summary = writer.summary
    assert (summary.n_rays, summary.total_flux, summary.bbox_mm) == (0, 0.0, None)
    assert summary.wavelengths_nm == ()
    assert len(read_rays(tmp_path / name)) == 0
    assert header_count(tmp_path / name) == 0


def test_summary(tmp_path: Path) -> None:
    batch = random_batch(100, wavelengths_nm=(650.0, 450.0))
    with open_writer(tmp_path / "s.sdf", description="d") as writer:
        writer.write(batch)
    s = writer.summary
    assert (s.path, s.format, s.units) == (tmp_path / "s.sdf", "zemax", "radiometric")
    assert (s.wavelengths_nm, s.wavelengths_complete) == ((450.0, 650.0), True)
    pos = batch.positions_mm()
    assert s.bbox_mm == (tuple(pos.min(axis=0).tolist()), tuple(pos.max(axis=0).tolist()))
    continuous = RayBatch.from_records(random_batch(100).to_records())
    records = continuous.to_records()
    records["wavelength_nm"] = np.linspace(380, 780, 100)
    with open_writer(tmp_path / "c.npy") as writer:
        writer.write(RayBatch.from_records(records))
    s = writer.summary
    assert (s.wavelengths_nm, s.wavelengths_complete) == ((380.0, 780.0), False)


@pytest.mark.parametrize("name", NAMES)
def test_summary_exists_once_closed(tmp_path: Path, name: str) -> None:
    writer = open_writer(tmp_path / name)
    writer.write(rays_for(name, 5))
    with pytest.raises(RayFileError, match="no write summary: the writer is still open"):
        _ = writer.summary
    summary = writer.close()
    assert writer.summary is summary and summary.n_rays == 5
    aborted = open_writer(tmp_path / f"aborted{Path(name).suffix}")
    aborted.abort()
    with pytest.raises(RayFileError, match="no write summary: the writer was aborted"):
        _ = aborted.summary


def test_flux_only_warning_comes_after_the_file_is_complete(tmp_path: Path) -> None:
    with pytest.warns(SpecsourceWarning, match="3 distinct wavelengths"):
        with open_writer(tmp_path / "rgb.dat") as writer:
            writer.write(random_batch(30, wavelengths_nm=(450.0, 550.0, 650.0)))
    assert header_count(tmp_path / "rgb.dat") == 30


def test_output_directory_problems(tmp_path: Path) -> None:
    missing = tmp_path / "no" / "such" / "dir" / "rays.sdf"
    with pytest.raises(RayFileError) as err:
        open_writer(missing)
    assert str(err.value) == f"{missing}: output directory {missing.parent} does not exist"
    (tmp_path / "adir.sdf").mkdir()
    with pytest.raises(OptionError) as err2:
        open_writer(tmp_path / "adir.sdf")
    assert str(err2.value) == (
        f"--output: {tmp_path / 'adir.sdf'} is a directory; expected a regular file or a new name"
    )


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root can write anywhere"
)
def test_unwritable_directory(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(RayFileError, match=r"rays\.txt: output directory .* is not writable"):
            open_writer(locked / "rays.txt")
    finally:
        locked.chmod(0o700)


def test_bad_units(tmp_path: Path) -> None:
    with pytest.raises(OptionError, match=r"^--units: unknown units 'lux'"):
        open_writer(tmp_path / "x.txt", units="lux")  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []


def test_write_needs_a_ray_batch(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="expected a RayBatch"):
        with open_writer(tmp_path / "x.npy") as writer:
            writer.write(np.zeros(3))  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []


def test_not_writable_directory_is_reported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(os, "access", lambda *args, **kwargs: False)
    with pytest.raises(RayFileError) as err:
        open_writer(tmp_path / "rays.txt")
    assert str(err.value) == f"{tmp_path / 'rays.txt'}: output directory {tmp_path} is not writable"


def test_creation_failure_is_reported(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: object, **kwargs: object) -> int:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "open", refuse)
    with pytest.raises(
        RayFileError, match=r"rays\.sdf: cannot create a file in .*: Permission denied"
    ):
        open_writer(tmp_path / "rays.sdf")


class _FullDisk:
    """A file object whose writes fail like a full disk."""

    def __init__(self, fh: object) -> None:
        self._fh = fh

    def write(self, data: object) -> int:
        raise OSError(28, "No space left on device")

    def __getattr__(self, name: str) -> object:
        return getattr(self._fh, name)


@pytest.mark.parametrize("name", NAMES)
def test_disk_full_aborts(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_bytes(b"old")
    writer = open_writer(path)
    writer._fh = _FullDisk(writer._fh)  # type: ignore[assignment]
    with pytest.raises(RayFileError, match=r"cannot write: No space left on device"):
        writer.write(rays_for(name))
    assert writer.closed
    assert [p.name for p in tmp_path.iterdir()] == [name]
    assert path.read_bytes() == b"old"


@pytest.mark.parametrize("name", NAMES)
def test_rename_failure_aborts(tmp_path: Path, name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / name
    path.write_bytes(b"old")
    writer = open_writer(path, metadata={"seed": 3})
    writer.write(rays_for(name))

    def refuse(*args: object, **kwargs: object) -> None:
        raise OSError(18, "Invalid cross-device link")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(RayFileError, match=r"cannot finish the file: Invalid cross-device link"):
        writer.close()
    assert [p.name for p in tmp_path.iterdir()] == [name]
    assert path.read_bytes() == b"old"

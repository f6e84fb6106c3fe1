"""The float32-record writers' packed fast path and the sidecar digest taken at close.

Zemax files are written through the compiled scan that packs the records
(:func:`~specsource.formats._scan.scan_pack`); the bytes must be those of the encoding
path, whatever mix of batches (packed, or through the NumPy path for dropped rays)
makes the file.  The sidecar's digest is read back while the file is synced, after the
header has been patched: it must be the SHA-256 of the final file.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from raysamples import random_batch

from specsource.errors import RayFileError
from specsource.formats import open_writer, sidecar_path
from specsource.formats import writer as writer_mod
from specsource.formats._scan import N_STATS, pack_table, scan_normalise, scan_pack
from specsource.formats.lighttools import LightToolsWriter
from specsource.formats.ranges import (
    absorb,
    compact,
    preallocate,
    range_writer,
    temp_path,
    write_range,
)
from specsource.formats.sidecar import file_binding, synced_binding
from specsource.formats.tm25 import TM25Writer
from specsource.formats.writer import RayWriter
from specsource.formats.zemax import ZemaxWriter
from specsource.rays import RayBatch

WAVELENGTHS_NM = (464.0, 549.0, 611.0)


def _strided(batch: RayBatch) -> RayBatch:
    """The batch as views of one structured array (as the generators hand them over)."""
    return RayBatch.from_records(batch.to_records())


def _batches() -> list[RayBatch]:
    """Batches of every kind: contiguous, strided, one with zero-flux rays (NumPy path),
    one of a single ray, and unnormalised directions."""
    a = random_batch(1000, 1, wavelengths_nm=WAVELENGTHS_NM)
    b = _strided(random_batch(777, 2, wavelengths_nm=WAVELENGTHS_NM))
    c = random_batch(500, 3, wavelengths_nm=WAVELENGTHS_NM).to_records()
    c["flux"][::5] = 0.0  # dropped: the batch goes through the NumPy path
    d = random_batch(1, 4, wavelengths_nm=(700.0,))
    e = random_batch(300, 5, wavelengths_nm=WAVELENGTHS_NM).to_records()
    e["l"] *= 3.0
    e["m"] *= 3.0
    e["n"] *= 3.0  # renormalised in float32 by the scan
    return [a, b, RayBatch.from_records(c), d, RayBatch.from_records(e)]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("mode", [0, 1, 2])
@pytest.mark.parametrize("strided", [False, True], ids=["columns", "records"])
def test_scan_pack_is_scan_normalise_then_pack_table(mode: int, strided: bool) -> None:
    b = random_batch(2000, 7, wavelengths_nm=WAVELENGTHS_NM).to_records()
    b["l"] *= 1.5  # directions to renormalise
    rays = RayBatch.from_records(b) if strided else RayBatch(**{n: b[n] for n in b.dtype.names})
    cols = (rays.x_mm, rays.y_mm, rays.z_mm, rays.l, rays.m, rays.n, rays.flux,
            rays.wavelength_nm)  # fmt: skip
    width = 7 if mode == 0 else 8
    direction = np.empty((3, len(rays)), np.float32)
    expect_stats = np.empty(N_STATS)
    assert scan_normalise(*cols, *direction, expect_stats)
    expect = np.empty((len(rays), width), np.float32)
    pack_table(*cols[:3], *direction, rays.flux, rays.wavelength_nm, 0, mode, expect)
    table = np.full((len(rays), width), np.nan, np.float32)
    stats = np.empty(N_STATS)
    assert scan_pack(*cols, mode, table, stats)
    assert table.tobytes() == expect.tobytes()
    assert stats.tolist() == expect_stats.tolist()


@pytest.mark.parametrize(
    ("field", "value"),
    [("flux", 0.0), ("flux", -1.0), ("flux", np.nan), ("x_mm", np.inf), ("wavelength_nm", -1.0),
     ("wavelength_nm", np.nan), ("n", np.inf)],
)  # fmt: skip
def test_scan_pack_leaves_bad_or_dropped_rays_to_numpy(field: str, value: float) -> None:
    b = random_batch(100, 8)
    getattr(b, field)[42] = value
    assert writer_mod._scan_pack(b, "um") is None


def test_the_packed_batch_keeps_its_columns_and_views_its_directions() -> None:
    b = random_batch(50, 9, wavelengths_nm=WAVELENGTHS_NM)
    scanned = writer_mod._scan_pack(b, "um")
    assert scanned is not None and scanned.table is not None
    assert scanned.rays.flux is b.flux and scanned.rays.x_mm is b.x_mm
    assert np.shares_memory(scanned.rays.l, scanned.table)
    assert scanned.table[:, 7].tobytes() == (b.wavelength_nm / np.float32(1000)).tobytes()


#: Every writer of float32 records, and options: (suffix, writer, options).
PACKED_WRITERS = [
    (".sdf", ZemaxWriter, {}),
    (".dat", ZemaxWriter, {}),
    (".ray", LightToolsWriter, {}),
    (".ray", LightToolsWriter, {"wavelength_column": False}),
    (".tm25ray", TM25Writer, {"creation_date": "2024-05-06T07:08:09+00:00"}),
]


@pytest.mark.filterwarnings("ignore:.*(keeps no|dropped)")  # one wavelength, or none
@pytest.mark.parametrize(("suffix", "cls", "options"), PACKED_WRITERS)
def test_packed_and_encoded_files_are_byte_identical(
    tmp_path: Path, suffix: str, cls: type[RayWriter], options: dict[str, Any]
) -> None:
    assert cls.float32_records
    encoding = type(f"Encoding{cls.__name__}", (cls,), {"float32_records": False})
    paths = []
    for writer_cls in (cls, encoding):
        out = tmp_path / f"{writer_cls.__name__}{suffix}"
        with writer_cls(out, description="same", metadata={"k": 1}, **options) as w:
            for batch in _batches():
                w.write(batch)
        assert (w.summary.n_rays, w.summary.n_dropped) == (2478, 100)
        paths.append(out)
    packed, encoded = paths
    assert packed.read_bytes() == encoded.read_bytes()
    assert json.loads(sidecar_path(packed).read_text())["file_sha256"] == _sha256(encoded)


@pytest.mark.filterwarnings("ignore:.*keeps no per-ray wavelength")  # .dat: one wavelength
@pytest.mark.parametrize("suffix", [".sdf", ".dat"])
def test_the_sidecar_digest_is_the_final_files_sha256(tmp_path: Path, suffix: str) -> None:
    """Several batches, dropped rays and the header patched at close: the recorded digest
    and size are those of the bytes on disk (a digest of the provisional header, which
    says 0 rays, could not match)."""
    out = tmp_path / f"rays{suffix}"
    with open_writer(out, metadata=lambda s: {"n": s.n_rays}) as w:
        for batch in _batches():
            w.write(batch)
    data = out.read_bytes()
    n_rays = struct.unpack_from("<I", data, 4)[0]
    assert n_rays == w.summary.n_rays > 0
    record = json.loads(sidecar_path(out).read_text())
    assert record["file_sha256"] == hashlib.sha256(data).hexdigest()
    assert record["file_bytes"] == len(data) == os.path.getsize(out)
    assert w.summary.metadata == record and record["n"] == n_rays


def test_a_file_written_in_ranges_is_bound_to_its_final_bytes(tmp_path: Path) -> None:
    rays = random_batch(3000, 10, wavelengths_nm=WAVELENGTHS_NM).to_records()
    rays["flux"][::9] = 0.0  # gaps that compact() closes before the header is patched
    batches = [RayBatch.from_records(rays[a : a + 500]) for a in range(0, 3000, 500)]
    out = tmp_path / "ranges.sdf"
    writer = open_writer(out, metadata={"ranges": True})
    preallocate(writer, 3000)
    totals = []
    with open(temp_path(writer), "r+b") as fh:
        for a in range(0, 3000, 1000):
            encoder = range_writer(out)
            fh.seek(writer.header_bytes + a * encoder.record_bytes)
            totals.append(
                write_range(encoder, batches[a // 500 : a // 500 + 2], fh, start=a, stop=a + 1000)
            )
    compact(writer, totals)
    absorb(writer, totals)
    summary = writer.close()
    assert summary.metadata is not None
    assert summary.metadata["file_sha256"] == _sha256(out)
    assert summary.metadata["file_bytes"] == out.stat().st_size == 208 + 32 * summary.n_rays


def test_synced_binding_is_file_binding(tmp_path: Path) -> None:
    path = tmp_path / "f.bin"
    with path.open("wb") as fh:
        fh.write(b"abc" * 100_000)  # still in the buffer: synced_binding flushes it
        got = synced_binding(fh, path, name="final.bin")
    assert got == file_binding(path, name="final.bin")
    assert got["file_sha256"] == hashlib.sha256(b"abc" * 100_000).hexdigest()


def test_a_failing_sync_aborts_the_close(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "rays.sdf"
    out.write_bytes(b"old")
    w = open_writer(out, metadata={"k": 1})
    w.write(random_batch(10, 11))

    def fail(fd: int) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(RayFileError, match="Input/output error"):
        w.close()
    monkeypatch.undo()
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rays.sdf"]

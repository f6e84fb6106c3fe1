"""One file written in ranges (formats.ranges: in place, or as returned bytes) equals the file one
writer writes, byte for byte, when zero-flux rays leave gaps in the ranges' slots."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from raysamples import random_batch

from specsource.formats import open_writer
from specsource.formats.ranges import (
    absorb,
    compact,
    preallocate,
    range_writer,
    temp_path,
    write_range,
)
from specsource.rays import RayBatch

#: Every fixed-record writer variant, by suffix.
SUFFIXES = [".sdf", ".dat", ".txt", ".npy", ".tm25ray", ".ray"]
CHUNK, RANGE = 250, 1000  # ranges of four chunks, as a range task's
N = 4200  # the last range is short
OPTIONS = {".tm25ray": {"creation_date": "2024-05-06T07:08:09+00:00"}}


def _rays(suffix: str) -> RayBatch:
    """N rays, a seventh of them of zero flux, and every ray of the range 2000:3000."""
    wavelengths = (550.0,) if suffix == ".dat" else (450.0, 550.0, 650.0)
    records = random_batch(N, 3, wavelengths_nm=wavelengths).to_records()
    records["flux"][::7] = 0.0
    records["flux"][2000:3000] = 0.0  # a range that writes nothing
    return RayBatch.from_records(records)


def _chunks(rays: RayBatch, start: int, stop: int) -> list[RayBatch]:
    return [rays.take(np.arange(a, min(stop, a + CHUNK))) for a in range(start, stop, CHUNK)]


@pytest.mark.parametrize("in_place", [True, False], ids=["in-place", "returned"])
@pytest.mark.parametrize("suffix", SUFFIXES)
def test_ranges_with_dropped_rays_compact_to_the_serial_file(
    tmp_path: Path, suffix: str, in_place: bool
) -> None:
    rays, options = _rays(suffix), OPTIONS.get(suffix, {})
    serial = tmp_path / f"serial{suffix}"
    with open_writer(serial, **options) as one:
        for batch in _chunks(rays, 0, N):
            one.write(batch)
    out = tmp_path / f"ranges{suffix}"
    writer = open_writer(out, **options)
    size = preallocate(writer, N)
    assert temp_path(writer).stat().st_size == size
    ranges = [(a, min(N, a + RANGE)) for a in range(0, N, RANGE)]
    totals = []
    for a, b in reversed(ranges):  # in any order
        encoder = range_writer(out, **options)
        if in_place:
            with open(temp_path(writer), "r+b") as fh:
                fh.seek(writer.header_bytes + a * encoder.record_bytes)
                totals.append(write_range(encoder, _chunks(rays, a, b), fh, start=a, stop=b))
        else:
            buf = io.BytesIO()
            totals.append(write_range(encoder, _chunks(rays, a, b), buf, start=a, stop=b))
            assert writer._fh is not None
            writer._fh.seek(writer.header_bytes + a * writer.record_bytes)
            writer._fh.write(buf.getvalue())
    totals.reverse()
    dropped = [t.n_dropped for t in totals]
    assert dropped == [int((rays.flux[a:b] == 0).sum()) for a, b in ranges]
    assert dropped[2] == RANGE and totals[2].nbytes == 0
    compact(writer, totals)
    absorb(writer, totals)
    summary = writer.close()
    assert out.read_bytes() == serial.read_bytes()
    assert (summary.n_rays, summary.n_dropped) == (one.summary.n_rays, one.summary.n_dropped)
    assert summary.n_dropped == sum(dropped) and summary.n_rays + summary.n_dropped == N
    assert summary.total_flux == one.summary.total_flux
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([serial.name, out.name])

"""Writing one ray file in ranges, on many processes, byte-identical to one writer.

A file of ``N`` rays in a fixed-record format (every writer here: Zemax, TM-25,
LightTools, ``.npy`` and specsource's fixed-width TracePro text) is

    header (``header_bytes``) · ``N`` records of ``record_bytes`` · trailer

so ray ``i`` of the file sits at ``header_bytes + i · record_bytes`` and a range
``start:stop`` can be encoded on its own (:func:`write_range`), in place into a
preallocated temporary file (:func:`preallocate`) or into bytes sent back to whoever
holds the file.  The header holds totals (ray counts, flux sums, wavelength ranges) that
the writer of the whole file accumulates batch by batch; a range returns its part of
them (:class:`RangeTotals`: the float64 sum of *each batch*, not of the range) and
:func:`absorb` adds them to the file's writer in file order.  When the ranges are cut at
multiples of the chunk size the serial writer gets its batches in, the batches and the
order of every float addition are those of the serial writer, so the header — and the
whole file — is byte-identical.

Zero-flux rays are never written: a range that dropped some is shorter than its slot,
and :func:`compact` closes the gaps (in file order) before the header is patched.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from specsource.errors import RayFileError
from specsource.formats.registry import FORMATS, infer_format
from specsource.formats.writer import MAX_LISTED_WAVELENGTHS, RayWriter, _merge_distinct
from specsource.rays import RayBatch

__all__ = [
    "RangeTotals",
    "absorb",
    "compact",
    "preallocate",
    "range_writer",
    "write_range",
]

_COPY = 1 << 24


@dataclass
class RangeTotals:
    """What one range added to a file's totals (picklable, small).

    Attributes
    ----------
    start, stop
        The file positions of the range (rays requested).
    n_rays
        Rays written (zero-flux rays are dropped).
    n_dropped
        Zero-flux rays dropped.
    sums
        Per accumulator of the writer (:attr:`RayWriter.batch_sums`), the float64 sum of
        each batch, in order.
    lo, hi
        Running minimum and maximum of the positions (x, y, z), from ±inf.
    wl_min, wl_max
        Of the wavelengths, from ±inf.
    wl_distinct
        The distinct wavelengths (sorted float32), or None past the listing limit.
    nbytes
        Bytes of records written.
    """

    start: int
    stop: int
    n_rays: int = 0
    n_dropped: int = 0
    sums: dict[str, list[float]] = field(default_factory=dict)
    lo: tuple[float, float, float] = (np.inf, np.inf, np.inf)
    hi: tuple[float, float, float] = (-np.inf, -np.inf, -np.inf)
    wl_min: float = np.inf
    wl_max: float = -np.inf
    wl_distinct: NDArray[np.float32] | None = None
    nbytes: int = 0


def range_writer(
    path: str | os.PathLike[str], format: str | None = None, **kwargs: Any
) -> RayWriter:
    """A writer of ``format`` that encodes ranges of ``path`` and opens no file.

    Parameters
    ----------
    path
        The final file (its suffix may choose a variant, e.g. Zemax ``.dat``); nothing
        is created or checked there.
    format
        A key of :data:`~specsource.formats.FORMATS`, or None for the suffix's.
    **kwargs
        The writer's options, exactly as the file's own writer got them (``description``,
        ``units``, format options); ``metadata`` and ``protect`` are not needed.

    Returns
    -------
    RayWriter
        For :func:`write_range`; its :attr:`~RayWriter.record_bytes` and
        :attr:`~RayWriter.header_bytes` give the layout.
    """
    cls = FORMATS[infer_format(path, format)].writer
    writer = cls.__new__(cls)
    writer._detached = True
    kwargs = {k: v for k, v in kwargs.items() if k not in ("metadata", "protect")}
    cls.__init__(writer, path, **kwargs)
    return writer


def write_range(
    writer: RayWriter, batches: Iterable[RayBatch], fh: IO[bytes], *, start: int, stop: int
) -> RangeTotals:
    """Validate, encode and write the rays of file positions ``start:stop`` to ``fh``.

    Parameters
    ----------
    writer
        From :func:`range_writer` (one per range, or reused: its totals restart here).
    batches
        The range's rays in file order, in the batches the whole file's writer would get
        (the job's chunks: ranges cut at multiples of the chunk size).
    fh
        Where the records go: the temporary file positioned at the range's slot, or a
        :class:`io.BytesIO`.
    start, stop
        The file positions (for messages and the totals).

    Returns
    -------
    RangeTotals

    Raises
    ------
    RayFileError
        A ray the format cannot hold, as the file's writer would refuse it.
    """
    w = writer
    totals = RangeTotals(start=start, stop=stop, sums={name: [] for name in w.batch_sums})
    w.n_rays = w._n_seen = start  # messages number rays over the whole file
    w.n_dropped = 0
    w._lo = np.full(3, np.inf)
    w._hi = np.full(3, -np.inf)
    w._wl_min, w._wl_max = np.inf, -np.inf
    w._wl_distinct = np.zeros(0, np.float32)
    begin = fh.tell()
    for batch in batches:
        rays = w._prepare(batch)
        if len(rays):
            w._check_rays(rays)
            for name in w.batch_sums:
                setattr(w, name, 0.0)
            w._write_rays(fh, rays)  # type: ignore[arg-type]
            w._account(rays)
            for name in w.batch_sums:
                totals.sums[name].append(float(getattr(w, name)))
        w._n_seen += len(batch)
        w.n_dropped += len(batch) - len(rays)
    totals.n_rays = w.n_rays - start
    totals.n_dropped = w.n_dropped
    totals.lo = (float(w._lo[0]), float(w._lo[1]), float(w._lo[2]))
    totals.hi = (float(w._hi[0]), float(w._hi[1]), float(w._hi[2]))
    totals.wl_min, totals.wl_max = float(w._wl_min), float(w._wl_max)
    totals.wl_distinct = w._wl_distinct
    totals.nbytes = fh.tell() - begin
    record = w.record_bytes
    if record is not None and totals.nbytes != totals.n_rays * record:
        raise RayFileError(
            w.path,
            f"rays {start}:{stop} took {totals.nbytes} bytes, not {totals.n_rays} × {record}",
        )
    return totals


def preallocate(writer: RayWriter, n_rays: int) -> int:
    """Size the open writer's temporary file for ``n_rays`` records after its header.

    Returns
    -------
    int
        The temporary file's size, bytes (ranges then write their slots in place).

    Raises
    ------
    RayFileError
        A format without fixed-size records, or the space cannot be allocated.
    """
    record = writer.record_bytes
    if record is None:
        raise RayFileError(writer.path, "this format's records vary in length: write it in parts")
    size = writer.header_bytes + n_rays * record
    fh = writer._fh
    assert fh is not None
    try:
        fh.flush()
        fh.truncate(size)
    except OSError as exc:
        writer.abort()
        raise RayFileError(writer.path, f"cannot allocate {size} bytes: {exc.strerror}") from exc
    return size


def compact(writer: RayWriter, ranges: Sequence[RangeTotals]) -> None:
    """Close the gaps that dropped rays left in a file written in place, and position the
    writer's file after the last record (for the trailer).

    Parameters
    ----------
    writer
        The file's open writer (its temporary file holds every range at its slot).
    ranges
        Every range of the file, in file order.
    """
    record = writer.record_bytes
    assert record is not None and writer._fh is not None
    fh = writer._fh
    fh.flush()
    head = writer.header_bytes
    pos = head
    src: IO[bytes] | None = None  # the writer's file is write-only: read through another handle
    try:
        for r in ranges:
            slot = head + r.start * record
            if slot != pos and r.nbytes:
                if src is None:
                    src = open(temp_path(writer), "rb")  # closed below
                done = 0
                while done < r.nbytes:  # towards the start: never over bytes still to be read
                    n = min(_COPY, r.nbytes - done)
                    src.seek(slot + done)
                    data = src.read(n)
                    if len(data) != n:
                        raise RayFileError(writer.path, f"rays {r.start}:{r.stop} are missing")
                    fh.seek(pos + done)
                    fh.write(data)
                    done += n
            pos += r.nbytes
    finally:
        if src is not None:
            src.close()
    fh.seek(pos)
    fh.truncate(pos)


def absorb(writer: RayWriter, ranges: Sequence[RangeTotals]) -> None:
    """Add the ranges' totals to the file's writer, in file order, as its own batches would.

    Parameters
    ----------
    writer
        The file's open writer, which has written no rays itself.
    ranges
        Every range of the file, in file order.
    """
    w = writer
    for r in ranges:
        for name in w.batch_sums:
            value = float(getattr(w, name))
            for s in r.sums.get(name, ()):
                value += s
            setattr(w, name, value)
        w.n_rays += r.n_rays
        w._n_seen += r.n_rays + r.n_dropped
        w.n_dropped += r.n_dropped
        for axis in range(3):
            w._lo[axis] = min(w._lo[axis], r.lo[axis])
            w._hi[axis] = max(w._hi[axis], r.hi[axis])
        w._wl_min = min(w._wl_min, r.wl_min)
        w._wl_max = max(w._wl_max, r.wl_max)
        if w._wl_distinct is not None:
            if r.wl_distinct is None:
                w._wl_distinct = None
            elif len(r.wl_distinct):
                w._wl_distinct = _merge_distinct(
                    w._wl_distinct, r.wl_distinct, MAX_LISTED_WAVELENGTHS
                )


def temp_path(writer: RayWriter) -> Path:
    """The open writer's temporary file (where ranges are written in place)."""
    return writer._tmp_path

"""The writer base class: atomic, streaming, validating ray-file writers.

:class:`RayWriter` is the abstract base of the format writers (a context manager).
Every writer

* refuses an output that is not a regular file or absent (a directory, a symbolic
  link, a FIFO, a device, a socket), or that is one of ``protect`` (the input), and the
  same of its sidecar (:func:`~specsource.formats._files.check_output`), when it is
  opened and again just before the rename;
* writes to a temporary file beside the target (``.<name>.<pid>.<n>.tmp``) and renames
  it onto the final name only when :meth:`RayWriter.close` succeeds, after its sidecar
  (:func:`~specsource.formats.sidecar.commit`); an exception inside ``with``, or
  :meth:`RayWriter.abort`, removes the temporary file and leaves any existing file of
  the final name untouched, so nothing half-written ever exists under the final name;
* streams: each :meth:`RayWriter.write` batch goes to the file as it comes, so memory
  does not grow with the ray count;
* rejects negative or non-finite flux, position, direction or wavelength with a
  :class:`~specsource.errors.RayFileError`, and never writes zero-flux rays;
* renormalises directions in float32 (``l, m, n`` divided by their float32 norm);
* counts the written rays and sums their float32 fluxes in float64, and patches the
  header totals at close, so header totals equal the sum of the ray fluxes.

Rays are written in the order given: writing the same rays in one batch or in many
gives byte-identical files (shuffling, for unbiased prefixes, is the sampler's job).
"""

from __future__ import annotations

import abc
import dataclasses
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, ClassVar, Literal, Self

import numpy as np
from numpy.typing import NDArray

from specsource.errors import OptionError, RayFileError
from specsource.formats._files import check_output, create_temp, os_reason, unlink_quietly
from specsource.formats.sidecar import commit, dump_sidecar, sidecar_path, synced_binding
from specsource.rays import RayBatch

__all__ = [
    "MAX_LISTED_WAVELENGTHS",
    "UNITS",
    "Metadata",
    "RayWriter",
    "Units",
    "WriteSummary",
]

#: Flux units a writer accepts: watts or lumens.
UNITS: tuple[str, ...] = ("radiometric", "photometric")
Units = Literal["radiometric", "photometric"]

#: At most this many distinct wavelengths are listed in a :class:`WriteSummary`.
MAX_LISTED_WAVELENGTHS = 32

_FIELDS_CHECKED = ("x_mm", "y_mm", "z_mm", "l", "m", "n", "wavelength_nm")
#: Native float32 is the records' little-endian float32 (the packed tables are native).
_LITTLE_ENDIAN = np.dtype(np.float32) == np.dtype("<f4")


@dataclass(frozen=True)
class WriteSummary:
    """What a writer wrote, returned by :meth:`RayWriter.close`.

    Parameters
    ----------
    path
        The final file.
    format
        The format name (a key of :data:`~specsource.formats.FORMATS`).
    n_rays
        Rays written (zero-flux rays are never written).
    total_flux
        Sum of the written float32 ray fluxes, accumulated in float64; W or lm.
    wavelengths_nm
        The distinct wavelengths, sorted, when there are at most
        :data:`MAX_LISTED_WAVELENGTHS` of them; otherwise ``(min, max)``.  Empty when
        no ray was written.
    wavelengths_complete
        True when ``wavelengths_nm`` lists every distinct wavelength, False when it is
        the ``(min, max)`` range.
    bbox_mm
        ``((x_min, y_min, z_min), (x_max, y_max, z_max))`` of the written positions, mm;
        None when no ray was written.
    units
        ``"radiometric"`` (W) or ``"photometric"`` (lm).
    n_dropped
        Zero-flux rays that were passed to :meth:`RayWriter.write` and dropped.
    metadata
        The sidecar's record: the writer's ``metadata`` and the fields binding it to
        the file (``file``, ``file_bytes``, ``file_sha256``); None without metadata.
    sidecar
        The JSON sidecar written beside the file, or None.
    """

    path: Path
    format: str
    n_rays: int
    total_flux: float
    wavelengths_nm: tuple[float, ...]
    wavelengths_complete: bool
    bbox_mm: tuple[tuple[float, float, float], tuple[float, float, float]] | None
    units: str
    n_dropped: int = 0
    metadata: dict[str, Any] | None = None
    sidecar: Path | None = None


#: A writer's provenance: a mapping, or a function of the finished file's summary
#: returning one (called at close, before anything is renamed).
Metadata = Mapping[str, Any] | Callable[[WriteSummary], Mapping[str, Any]]


class RayWriter(abc.ABC):
    """Abstract streaming ray-file writer (a context manager).

    Parameters
    ----------
    path
        The final file.  Its directory must exist and be writable; it must be a
        regular file or absent (see :func:`~specsource.formats._files.check_output`).
    description
        Free text for the file's header (formats with a fixed-size field truncate it).
    units
        ``"radiometric"`` (ray fluxes in W) or ``"photometric"`` (lm).
    metadata
        Optional JSON-serialisable provenance (scene, target, options, seed, versions...),
        or a function of the :class:`WriteSummary` returning it (for a record that
        holds the totals).  When given it is written, on a successful close only, to
        the JSON sidecar ``<name>.json`` with the file's name, size and SHA-256, and
        renamed into place just before the ray file (see
        :func:`~specsource.formats.sidecar.commit`).
    protect
        Files that must not be replaced, e.g. the input image: an output (or sidecar)
        that is one of them is refused.

    Raises
    ------
    OptionError
        If ``units`` is not one of :data:`UNITS`, or the format cannot carry them;
        (``--output``) if ``path`` or its sidecar exists and is not a regular file, or
        is one of ``protect``.
    RayFileError
        If the directory does not exist or is not writable, or ``metadata`` is not
        JSON-serialisable.

    Notes
    -----
    Subclasses set :attr:`format_name` and :attr:`suffixes`, validate their own options
    *before* calling ``super().__init__`` (which creates the temporary file and writes a
    provisional header), and implement :meth:`_header_bytes` (same length every time,
    so it can be patched at close) and :meth:`_write_rays`.

    Examples
    --------
    >>> from specsource.formats import open_writer
    >>> with open_writer("scene.sdf", description="test") as writer:  # doctest: +SKIP
    ...     for batch in batches:
    ...         writer.write(batch)
    >>> writer.summary.n_rays  # doctest: +SKIP
    """

    #: The format's name in :data:`~specsource.formats.FORMATS`.
    format_name: ClassVar[str] = ""
    #: File suffixes (lower case) that select this format in
    #: :func:`~specsource.formats.infer_format`.
    suffixes: ClassVar[tuple[str, ...]] = ()
    #: The float64 accumulators a batch adds to (summed batch by batch in file order; a
    #: range writer, :mod:`specsource.formats.ranges`, returns them per batch so that the
    #: totals of a file written in ranges are summed in the same order).
    batch_sums: ClassVar[tuple[str, ...]] = ("_flux_sum",)
    #: Set (before ``__init__``) by :func:`~specsource.formats.ranges.range_writer`: the
    #: writer then encodes rays for a range of a file and creates no file.
    _detached: bool = False
    #: True for a format whose records are the float32 table ``x y z l m n flux [λ]`` of
    #: :func:`~specsource.formats.records.ray_tables`, λ in :attr:`record_wavelength`:
    #: the compiled check of a batch then packs that table in the same pass
    #: (:meth:`_packed_table`).
    float32_records: ClassVar[bool] = False

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        description: str = "",
        units: Units = "radiometric",
        metadata: Metadata | None = None,
        protect: Iterable[str | os.PathLike[str] | None] = (),
    ) -> None:
        self.path = Path(os.fspath(path))
        self._protect = tuple(protect)
        if units not in UNITS:
            raise OptionError(
                "--units",
                f"unknown units {units!r}; expected 'radiometric' (W) or 'photometric' (lm)",
            )
        self.units: str = units
        self.description = str(description)
        self.metadata: Metadata | None = (
            metadata if metadata is None or callable(metadata) else dict(metadata)
        )
        if isinstance(self.metadata, Mapping):
            dump_sidecar(self.path, self.metadata)  # not JSON: refused before any work
        if not self._detached:
            check_output(
                self.path,
                sidecar=None if metadata is None else sidecar_path(self.path),
                protect=self._protect,
            )

        self._summary: WriteSummary | None = None
        self._state = "new"
        self._fh: BinaryIO | None = None
        self.n_rays = 0
        self.n_dropped = 0
        # The batch last returned by the compiled scan of _prepare, and what the scan found.
        self._stats: _Scanned | None = None
        self._n_seen = 0
        self._flux_sum = 0.0
        self._lo = np.full(3, np.inf)
        self._hi = np.full(3, -np.inf)
        self._wl_min = np.inf
        self._wl_max = -np.inf
        self._wl_distinct: NDArray[np.float32] | None = np.zeros(0, np.float32)
        if self._detached:
            self._tmp_path = self.path
            self._state = "detached"
            self._header_len = len(self._header_bytes())
            return

        self._tmp_path, self._fh = create_temp(self.path)
        self._state = "open"
        try:
            self._header_len = len(header := self._header_bytes())
            self._fh.write(header)
        except BaseException:
            self.abort()
            raise

    # ------------------------------------------------------------------ subclass API

    @abc.abstractmethod
    def _header_bytes(self) -> bytes:
        """The header for the rays written so far (:attr:`n_rays`, :attr:`total_flux`...).

        Called once before any ray is written and again at close; both calls must
        return the same number of bytes.
        """

    @abc.abstractmethod
    def _write_rays(self, fh: BinaryIO, batch: RayBatch) -> None:
        """Encode and write validated rays (positive flux, unit directions)."""

    def _check_rays(self, batch: RayBatch) -> None:  # noqa: B027 - optional hook
        """Format-specific checks of validated rays before they are written (optional)."""

    def _after_close(self) -> None:  # noqa: B027 - optional hook
        """Called once the file is in place (for warnings about the content)."""

    def _trailer_bytes(self) -> bytes:
        """Bytes appended after the last ray at close (none by default)."""
        return b""

    @property
    def record_wavelength(self) -> Literal["nm", "um"] | None:
        """The unit of the records' 8th column, or None for 7 columns (formats with
        :attr:`float32_records`)."""
        return None

    @property
    def record_bytes(self) -> int | None:
        """Bytes of one ray in the file, or None when records vary in length (then a file
        cannot be written in place range by range, :mod:`specsource.formats.ranges`)."""
        return None

    @property
    def header_bytes(self) -> int:
        """Length of the header (the records start there)."""
        return self._header_len

    # ------------------------------------------------------------------ properties

    @property
    def total_flux(self) -> float:
        """Sum of the written ray fluxes so far, float64; W or lm."""
        return self._flux_sum

    @property
    def closed(self) -> bool:
        """True once :meth:`close` or :meth:`abort` has run."""
        return self._state in ("closed", "aborted")

    @property
    def summary(self) -> WriteSummary:
        """The :class:`WriteSummary` of the closed file: what :meth:`close` returned.

        Raises
        ------
        RayFileError
            If the writer is still open (the summary exists once :meth:`close` has
            succeeded) or was aborted (nothing was written).
        """
        if self._summary is None:
            if self._state == "aborted":
                reason = "the writer was aborted and wrote nothing"
            else:
                reason = "the writer is still open; close() it first"
            raise RayFileError(self.path, f"no write summary: {reason}")
        return self._summary

    # ------------------------------------------------------------------ public API

    def write(self, batch: RayBatch) -> int:
        """Validate, normalise and write a batch of rays.

        Parameters
        ----------
        batch
            The rays.  Zero-flux rays are dropped; directions are renormalised.

        Returns
        -------
        int
            The number of rays written from this batch.

        Raises
        ------
        RayFileError
            If a ray has negative or non-finite flux, a non-finite position, direction
            or wavelength, a negative wavelength or a zero direction (nothing of the
            batch is written then and the writer stays usable; the message numbers the
            ray from 0 over all rays passed to this writer), if the format cannot hold
            a ray, or if writing fails (the writer is then aborted).
        """
        self._require_open("write()")
        if not isinstance(batch, RayBatch):
            raise TypeError(f"RayWriter.write: expected a RayBatch, got {type(batch).__name__}")
        rays = self._prepare(batch)
        if len(rays):
            self._check_rays(rays)
            assert self._fh is not None
            try:
                self._write_rays(self._fh, rays)
            except OSError as exc:
                self.abort()
                raise RayFileError(self.path, f"cannot write: {os_reason(exc)}") from exc
            except BaseException:
                self.abort()  # part of the batch may be in the file: it cannot be finished
                raise
            self._account(rays)
        self._n_seen += len(batch)
        self.n_dropped += len(batch) - len(rays)
        return len(rays)

    def close(self) -> WriteSummary:
        """Patch the header, flush, write the sidecar, and rename both into place.

        Returns
        -------
        WriteSummary
            What was written.  A second call returns the same summary.

        Raises
        ------
        RayFileError
            If the writer was aborted, or finishing the file or its sidecar fails (the
            temporary files are removed then, and an existing file at :attr:`path` and
            its sidecar are left untouched).
        OptionError
            (``--output``) If the output or its sidecar has become a directory, a link
            or another special file while the rays were written.
        """
        if self._state == "closed":
            return self.summary
        self._require_open("close()")
        assert self._fh is not None
        try:
            header = self._header_bytes()
            if len(header) != self._header_len:
                raise RuntimeError(
                    f"{type(self).__name__}: header changed length "
                    f"({self._header_len} -> {len(header)} bytes)"
                )
            if trailer := self._trailer_bytes():
                self._fh.write(trailer)
            self._fh.seek(0)
            self._fh.write(header)
            self._fh.flush()
            binding = None
            if self.metadata is None:
                os.fsync(self._fh.fileno())
            else:  # the file's digest is read back while it goes to disk
                binding = synced_binding(self._fh, self._tmp_path, name=self.path.name)
            self._fh.close()
            summary = self._make_summary()
            metadata = self.metadata(summary) if callable(self.metadata) else self.metadata
            sidecar, record = commit(
                self._tmp_path, self.path, metadata, protect=self._protect, binding=binding
            )
        except OSError as exc:
            self.abort()
            raise RayFileError(self.path, f"cannot finish the file: {os_reason(exc)}") from exc
        except BaseException:
            self.abort()
            raise
        self._state = "closed"
        self._summary = dataclasses.replace(summary, metadata=record, sidecar=sidecar)
        self._after_close()
        return self._summary

    def abort(self) -> None:
        """Discard everything: close and remove the temporary file.  Idempotent.

        An existing file at :attr:`path` is left untouched.
        """
        if self._state in ("closed", "aborted"):
            return
        self._state = "aborted"
        if self._fh is not None:
            try:
                self._fh.close()
            except OSError:
                pass
        unlink_quietly(self._tmp_path)

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def __del__(self) -> None:
        # A writer dropped without close() leaves no temporary file behind.
        if getattr(self, "_state", None) == "open":
            self.abort()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.path)!r}, {self.n_rays} rays, {self._state})"

    # ------------------------------------------------------------------ internals

    def _require_open(self, what: str) -> None:
        if self._state != "open":
            raise RayFileError(self.path, f"{what} on a writer that is already {self._state}")

    def _prepare(self, batch: RayBatch) -> RayBatch:
        """Check a batch, drop zero-flux rays and renormalise the directions (float32)."""
        if self.float32_records and _LITTLE_ENDIAN:
            fast = _scan_pack(batch, self.record_wavelength)
        else:
            fast = _scan_fast(batch)
        if fast is not None:
            self._stats = fast
            return fast.rays
        flux = batch.flux
        good = np.isfinite(flux) & (flux >= 0)
        if not good.all():
            i = int(np.argmin(good))
            what = "negative" if flux[i] < 0 else "not finite"
            raise RayFileError(
                self.path,
                f"ray {self._n_seen + i} has flux {float(flux[i])!r} ({what}); "
                "expected a finite flux >= 0",
            )
        for name in _FIELDS_CHECKED:
            values = getattr(batch, name)
            good = np.isfinite(values)
            if name == "wavelength_nm":
                good &= values >= 0
            if not good.all():
                i = int(np.argmin(good))
                expected = "a finite wavelength >= 0 nm" if name == "wavelength_nm" else "finite"
                raise RayFileError(
                    self.path,
                    f"ray {self._n_seen + i} has {name} = {float(values[i])!r}; expected {expected}",
                )
        keep = flux > 0
        kept = keep.all()
        if not kept:
            batch = batch.take(keep)
        l, m, n = batch.l, batch.m, batch.n  # noqa: E741 - direction cosine names
        norm = np.sqrt(l * l + m * m + n * n)  # float32 throughout
        good = np.isfinite(norm) & (norm > 0)
        if not good.all():
            i = int(np.argmin(good))
            index = int(np.flatnonzero(keep)[i]) if not kept else i
            raise RayFileError(
                self.path,
                f"ray {self._n_seen + index} has direction ({float(l[i])!r}, {float(m[i])!r}, "
                f"{float(n[i])!r}), which cannot be normalised; expected a non-zero vector",
            )
        return RayBatch(
            x_mm=batch.x_mm,
            y_mm=batch.y_mm,
            z_mm=batch.z_mm,
            l=l / norm,
            m=m / norm,
            n=n / norm,
            flux=batch.flux,
            wavelength_nm=batch.wavelength_nm,
            row=batch.row,
            col=batch.col,
        )

    def _account(self, rays: RayBatch) -> None:
        self.n_rays += len(rays)
        self._flux_sum += float(np.sum(rays.flux, dtype=np.float64))
        known = self._scanned(rays)
        self._stats = None
        wl = rays.wavelength_nm
        if known is not None:  # bounds found by the compiled scan
            st = known.stats
            for axis in range(3):
                self._lo[axis] = min(self._lo[axis], float(st[axis]))
                self._hi[axis] = max(self._hi[axis], float(st[3 + axis]))
            self._wl_min = min(self._wl_min, float(st[6]))
            self._wl_max = max(self._wl_max, float(st[7]))
        else:
            for axis, name in enumerate(("x_mm", "y_mm", "z_mm")):
                values = getattr(rays, name)
                self._lo[axis] = min(self._lo[axis], float(values.min()))
                self._hi[axis] = max(self._hi[axis], float(values.max()))
            self._wl_min = min(self._wl_min, float(wl.min()))
            self._wl_max = max(self._wl_max, float(wl.max()))
        if self._wl_distinct is not None:
            self._wl_distinct = _merge_distinct(self._wl_distinct, wl, MAX_LISTED_WAVELENGTHS)

    def _scanned(self, rays: RayBatch) -> _Scanned | None:
        """What the compiled scan of :meth:`_prepare` found, if ``rays`` is its batch."""
        known = self._stats
        return known if known is not None and known.rays is rays else None

    def _packed_table(self, rays: RayBatch) -> NDArray[np.float32] | None:
        """The records of ``rays`` packed by the compiled scan (formats with
        :attr:`float32_records`), or None: :meth:`_write_rays` encodes them itself."""
        known = self._scanned(rays)
        return None if known is None else known.table

    def _min_wavelength_nm(self, rays: RayBatch) -> float:
        """The smallest wavelength of validated ``rays`` (known from the scan), nm."""
        known = self._scanned(rays)
        if known is not None:
            return float(known.stats[6])
        return float(rays.wavelength_nm.min()) if len(rays) else np.inf

    def _make_summary(self) -> WriteSummary:
        if self.n_rays == 0:
            wavelengths: tuple[float, ...] = ()
            complete = True
            bbox = None
        else:
            if self._wl_distinct is not None:
                wavelengths = tuple(float(w) for w in self._wl_distinct)
                complete = True
            else:
                wavelengths = (self._wl_min, self._wl_max)
                complete = False
            bbox = (
                (float(self._lo[0]), float(self._lo[1]), float(self._lo[2])),
                (float(self._hi[0]), float(self._hi[1]), float(self._hi[2])),
            )
        return WriteSummary(
            path=self.path,
            format=self.format_name,
            n_rays=self.n_rays,
            total_flux=self._flux_sum,
            wavelengths_nm=wavelengths,
            wavelengths_complete=complete,
            bbox_mm=bbox,
            units=self.units,
            n_dropped=self.n_dropped,
        )

    @property
    def n_distinct_wavelengths(self) -> int | None:
        """Distinct wavelengths written so far, or None when more than the listing limit."""
        return None if self._wl_distinct is None else len(self._wl_distinct)

    def _lost_wavelengths(self) -> str | None:
        """What a format without per-ray wavelengths lost, for its warning at close.

        Returns
        -------
        str or None
            E.g. ``"3 distinct wavelengths (450-650 nm)"`` (``"many wavelengths"`` past
            the listing limit) when the written rays had more than one wavelength, else
            None.
        """
        if not self.n_rays or self._wl_min == self._wl_max:
            return None
        distinct = self.n_distinct_wavelengths
        count = f"{distinct} distinct wavelengths" if distinct else "many wavelengths"
        return f"{count} ({self._wl_min:g}-{self._wl_max:g} nm)"


def _merge_distinct(
    known: NDArray[np.float32], values: NDArray[np.float32], limit: int
) -> NDArray[np.float32] | None:
    """``known`` ∪ unique(``values``), or None once that exceeds ``limit`` values.

    Cheap for the usual few-band case: values already known are masked out with a
    handful of comparisons instead of sorting the whole batch.
    """
    sample = np.unique(values[:4096])
    known = np.union1d(known, sample)
    if len(known) > limit:
        return None
    rest = values[~np.isin(values, known)]
    if len(rest):
        known = np.union1d(known, np.unique(rest))
        if len(known) > limit:
            return None
    return known.astype(np.float32)


@dataclass(frozen=True, eq=False)
class _Scanned:
    """A batch checked by a compiled scan (:func:`_scan_fast`, :func:`_scan_pack`).

    Attributes
    ----------
    rays
        The checked batch, directions renormalised.
    stats
        Its bounds (:data:`~specsource.formats._scan.N_STATS` float64).
    table
        Its float32 records, when the scan packed them.
    """

    rays: RayBatch
    stats: np.ndarray
    table: NDArray[np.float32] | None = None


#: The eight columns a compiled scan checks: x, y, z, l, m, n, flux, wavelength.
_Columns = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]


def _scan_columns(batch: RayBatch) -> _Columns | None:
    """The batch's eight checked columns, when all float32 (the compiled scans' input)."""
    if not len(batch):
        return None
    cols: _Columns = (batch.x_mm, batch.y_mm, batch.z_mm, batch.l, batch.m, batch.n,
                      batch.flux, batch.wavelength_nm)  # fmt: skip
    if any(c.dtype != np.float32 for c in cols):
        return None
    return cols


def _scan_pack(batch: RayBatch, wavelength: Literal["nm", "um"] | None) -> _Scanned | None:
    """The checked batch with its float32 records packed, in one compiled pass; None
    when some ray needs the NumPy path of :meth:`RayWriter._prepare`.

    Parameters
    ----------
    batch
        The rays as given.
    wavelength
        The records' 8th column (:func:`~specsource.formats.records.ray_tables`).

    Returns
    -------
    _Scanned or None
        Its ``rays`` have the directions as views of the ``table``'s columns.
    """
    from specsource.formats._scan import N_STATS, scan_pack

    cols = _scan_columns(batch)
    if cols is None:
        return None
    table = np.empty((len(batch), 7 if wavelength is None else 8), np.float32)
    stats = np.empty(N_STATS)
    mode = {None: 0, "nm": 1, "um": 2}[wavelength]
    if not scan_pack(*cols, mode, table, stats):
        return None
    rays = dataclasses.replace(batch, l=table[:, 3], m=table[:, 4], n=table[:, 5])
    return _Scanned(rays, stats, table)


def _scan_fast(batch: RayBatch) -> _Scanned | None:
    """The checked, renormalised batch and its bounds in one compiled pass, or None when
    some ray needs the NumPy path of :meth:`RayWriter._prepare` (an error or a drop)."""
    from specsource.formats._scan import N_STATS, scan_normalise

    cols = _scan_columns(batch)
    if cols is None:
        return None
    out = np.empty((3, len(batch)), np.float32)
    stats = np.empty(N_STATS)
    if not scan_normalise(*cols, out[0], out[1], out[2], stats):
        return None
    rays = RayBatch(
        x_mm=batch.x_mm,
        y_mm=batch.y_mm,
        z_mm=batch.z_mm,
        l=out[0],
        m=out[1],
        n=out[2],
        flux=batch.flux,
        wavelength_nm=batch.wavelength_nm,
        row=batch.row,
        col=batch.col,
    )
    return _Scanned(rays, stats)

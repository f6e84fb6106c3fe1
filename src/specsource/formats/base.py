"""Machinery shared by every ray-file format: the writer base class, the registry, the readers.

Writing
-------
:class:`RayWriter` is the abstract base of the format writers (a context manager).
Every writer

* writes to a temporary file beside the target (``.<name>.<pid>.<n>.tmp``) and renames
  it onto the final name only when :meth:`RayWriter.close` succeeds; an exception inside
  ``with``, or :meth:`RayWriter.abort`, removes the temporary file and leaves any
  existing file of the final name untouched, so nothing half-written ever exists under
  the final name;
* streams: each :meth:`RayWriter.write` batch goes to the file as it comes, so memory
  does not grow with the ray count;
* rejects negative or non-finite flux, position, direction or wavelength with a
  :class:`~specsource.errors.RayFileError`, and never writes zero-flux rays;
* renormalises directions in float32 (``l, m, n`` divided by their float32 norm);
* counts the written rays and sums their float32 fluxes in float64, and patches the
  header totals at close, so header totals equal the sum of the ray fluxes.

Rays are written in the order given: writing the same rays in one batch or in many
gives byte-identical files (shuffling, for unbiased prefixes, is the sampler's job).

Reading
-------
:func:`read_rays`, :func:`iter_rays` (bounded memory) and :func:`probe_rays` (header
only) recognise the format from the file's content — a Zemax binary file (int32 1010
or 8675309 at offset 0), TracePro text (first line starting ``!!`` or ``#``) or a
NumPy ``.npy`` file — and fall back to the suffix or the ``format`` argument only when
the content is not recognised.  So a ``.dat`` file holding TracePro text is read as
TracePro.

Registry
--------
:data:`FORMATS` maps each format name to its :class:`FormatSpec` (writer class, reader,
suffixes); the format modules register themselves when :mod:`specsource.formats` is
imported.  :func:`infer_format` and :func:`open_writer` pick a writer from a path's suffix
or an explicit format name.
"""

from __future__ import annotations

import abc
import dataclasses
import enum
import itertools
import json
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, ClassVar, Literal, Self

import numpy as np

from specsource.errors import OptionError, RayFileError
from specsource.rays import RayBatch

__all__ = [
    "FORMATS",
    "UNITS",
    "FormatSpec",
    "RayFileInfo",
    "RayReader",
    "RayWriter",
    "Units",
    "WriteSummary",
    "infer_format",
    "iter_rays",
    "open_writer",
    "probe_rays",
    "read_rays",
    "read_sidecar",
    "register_format",
    "sidecar_path",
    "write_sidecar",
]

#: Flux units a writer accepts: watts or lumens.
UNITS: tuple[str, ...] = ("radiometric", "photometric")
Units = Literal["radiometric", "photometric"]

#: At most this many distinct wavelengths are listed in a :class:`WriteSummary`.
MAX_LISTED_WAVELENGTHS = 32
#: How many bytes of a file the content sniffers see.
SNIFF_BYTES = 4096

_FIELDS_CHECKED = ("x_mm", "y_mm", "z_mm", "l", "m", "n", "wavelength_nm")
_TEMP_COUNTER = itertools.count()


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class WriteSummary:
    """What a writer wrote, returned by :meth:`RayWriter.close`.

    Parameters
    ----------
    path
        The final file.
    format
        The format name (a key of :data:`FORMATS`).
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
        The writer's ``metadata`` (also written to the JSON sidecar), or None.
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


@dataclass(frozen=True)
class RayFileInfo:
    """A ray file's header, as :func:`probe_rays` reads it (no ray data is read).

    Parameters
    ----------
    path
        The file.
    format
        The format name (a key of :data:`FORMATS`), from the file's content.
    n_rays
        Number of rays the file holds.
    header
        The format's header fields by name (e.g. Zemax ``"ray_format_type"``,
        ``"source_flux"``; TracePro ``"nbr_rays_generated"``; npy ``"descr"``).
    units
        ``"radiometric"`` (W), ``"photometric"`` (lm) or ``"unknown"`` (TracePro text
        and ``.npy`` files do not say; the JSON sidecar may).
    has_wavelengths
        Whether the rays carry their own wavelength.
    metadata
        The JSON sidecar's content, or None when there is none.
    """

    path: Path
    format: str
    n_rays: int
    header: dict[str, Any]
    units: str
    has_wavelengths: bool = True
    metadata: dict[str, Any] | None = None


# --------------------------------------------------------------------------- writer


class RayWriter(abc.ABC):
    """Abstract streaming ray-file writer (a context manager).

    Parameters
    ----------
    path
        The final file.  Its directory must exist and be writable.
    description
        Free text for the file's header (formats with a fixed-size field truncate it).
    units
        ``"radiometric"`` (ray fluxes in W) or ``"photometric"`` (lm).
    metadata
        Optional JSON-serialisable provenance (scene, target, options, seed, versions...).
        When given it is written, on a successful close only, to the JSON sidecar
        ``<path without suffix>.json`` (see :func:`write_sidecar`).

    Raises
    ------
    OptionError
        If ``units`` is not one of :data:`UNITS`, or the format cannot carry them.
    RayFileError
        If the directory does not exist or is not writable, ``path`` is a directory,
        or ``metadata`` is not JSON-serialisable.

    Notes
    -----
    Subclasses set :attr:`format_name` and :attr:`suffixes`, validate their own options
    *before* calling ``super().__init__`` (which creates the temporary file and writes a
    provisional header), and implement :meth:`_header_bytes` (same length every time,
    so it can be patched at close) and :meth:`_write_rays`.

    Examples
    --------
    >>> with open_writer("scene.sdf", description="test") as writer:  # doctest: +SKIP
    ...     for batch in batches:
    ...         writer.write(batch)
    >>> writer.summary.n_rays  # doctest: +SKIP
    """

    #: The format's name in :data:`FORMATS`.
    format_name: ClassVar[str] = ""
    #: File suffixes (lower case) that select this format in :func:`infer_format`.
    suffixes: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        description: str = "",
        units: Units = "radiometric",
        metadata: Mapping[str, Any] | None = None,
    ) -> None:
        self.path = Path(os.fspath(path))
        if units not in UNITS:
            raise OptionError(
                "--units",
                f"unknown units {units!r}; expected 'radiometric' (W) or 'photometric' (lm)",
            )
        self.units: str = units
        self.description = str(description)
        self.metadata = dict(metadata) if metadata is not None else None
        self._sidecar_text = (
            _dump_sidecar(self.path, self.metadata) if self.metadata is not None else None
        )

        self._summary: WriteSummary | None = None
        self._state = "new"
        self._fh: BinaryIO | None = None
        self.n_rays = 0
        self.n_dropped = 0
        self._n_seen = 0
        self._flux_sum = 0.0
        self._lo = np.full(3, np.inf)
        self._hi = np.full(3, -np.inf)
        self._wl_min = np.inf
        self._wl_max = -np.inf
        self._wl_distinct: np.ndarray | None = np.zeros(0, np.float32)

        self._tmp_path, self._fh = _create_temp(self.path)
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
    def summary(self) -> WriteSummary | None:
        """The :class:`WriteSummary` once the file is closed, else None."""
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
                raise RayFileError(self.path, f"cannot write: {_os_reason(exc)}") from exc
            except BaseException:
                self.abort()  # part of the batch may be in the file: it cannot be finished
                raise
            self._account(rays)
        self._n_seen += len(batch)
        self.n_dropped += len(batch) - len(rays)
        return len(rays)

    def close(self) -> WriteSummary:
        """Patch the header, flush, and rename the temporary file onto :attr:`path`.

        Returns
        -------
        WriteSummary
            What was written.  A second call returns the same summary.

        Raises
        ------
        RayFileError
            If the writer was aborted, or finishing the file fails (the temporary file
            is removed then, and an existing file at :attr:`path` is left untouched).
        """
        if self._state == "closed":
            assert self._summary is not None
            return self._summary
        self._require_open("close()")
        assert self._fh is not None
        sidecar_tmp: Path | None = None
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
            os.fsync(self._fh.fileno())
            self._fh.close()
            if self._sidecar_text is not None:
                sidecar_tmp = _write_temp_text(sidecar_path(self.path), self._sidecar_text)
            os.replace(self._tmp_path, self.path)
            if sidecar_tmp is not None:
                os.replace(sidecar_tmp, sidecar_path(self.path))
        except OSError as exc:
            if sidecar_tmp is not None:
                _unlink_quietly(sidecar_tmp)
            self.abort()
            raise RayFileError(self.path, f"cannot finish the file: {_os_reason(exc)}") from exc
        except BaseException:
            if sidecar_tmp is not None:
                _unlink_quietly(sidecar_tmp)
            self.abort()
            raise
        self._state = "closed"
        self._summary = self._make_summary()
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
        _unlink_quietly(self._tmp_path)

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
        for axis, name in enumerate(("x_mm", "y_mm", "z_mm")):
            values = getattr(rays, name)
            self._lo[axis] = min(self._lo[axis], float(values.min()))
            self._hi[axis] = max(self._hi[axis], float(values.max()))
        wl = rays.wavelength_nm
        self._wl_min = min(self._wl_min, float(wl.min()))
        self._wl_max = max(self._wl_max, float(wl.max()))
        if self._wl_distinct is not None:
            self._wl_distinct = _merge_distinct(self._wl_distinct, wl, MAX_LISTED_WAVELENGTHS)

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
            metadata=self.metadata,
        )

    @property
    def n_distinct_wavelengths(self) -> int | None:
        """Distinct wavelengths written so far, or None when more than the listing limit."""
        return None if self._wl_distinct is None else len(self._wl_distinct)


def _merge_distinct(known: np.ndarray, values: np.ndarray, limit: int) -> np.ndarray | None:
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


def _os_reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _unlink_quietly(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass
    except OSError:  # pragma: no cover - nothing better to do while cleaning up
        pass


def _check_target(path: Path) -> Path:
    """The directory to write ``path`` in; RayFileError if it cannot be written there."""
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise RayFileError(path, f"output directory {directory} does not exist")
    if path.is_dir():
        raise RayFileError(path, "is a directory; expected a file name to write")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise RayFileError(path, f"output directory {directory} is not writable")
    return directory


def _create_temp(path: Path) -> tuple[Path, BinaryIO]:
    """Create ``.<name>.<pid>.<n>.tmp`` beside ``path``, exclusively, opened for writing."""
    directory = _check_target(path)
    for _ in range(1000):
        tmp = directory / f".{path.name}.{os.getpid()}.{next(_TEMP_COUNTER)}.tmp"
        try:
            fd = os.open(
                tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666
            )
        except FileExistsError:
            continue
        except OSError as exc:
            raise RayFileError(
                path, f"cannot create a file in {directory}: {_os_reason(exc)}"
            ) from exc
        return tmp, os.fdopen(fd, "wb")
    raise RayFileError(path, f"cannot create a temporary file in {directory}")  # pragma: no cover


def _write_temp_text(path: Path, text: str) -> Path:
    tmp, fh = _create_temp(path)
    try:
        with fh:
            fh.write(text.encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        _unlink_quietly(tmp)
        raise
    return tmp


# --------------------------------------------------------------------------- sidecar


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar of a ray file: ``<path without suffix>.json``.

    Parameters
    ----------
    path
        The ray file.

    Returns
    -------
    Path
        E.g. ``out/scene.json`` for ``out/scene.sdf``.
    """
    return Path(os.fspath(path)).with_suffix(".json")


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, enum.Enum):
        return value.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, set | frozenset):
        return sorted(value)
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def _dump_sidecar(path: Path, payload: Mapping[str, Any]) -> str:
    if not isinstance(payload, Mapping):
        raise RayFileError(
            sidecar_path(path), f"sidecar payload must be a mapping, got {type(payload).__name__}"
        )
    try:
        return json.dumps(dict(payload), indent=2, default=_json_default, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise RayFileError(sidecar_path(path), f"sidecar payload is not JSON: {exc}") from exc


def write_sidecar(path: str | os.PathLike[str], payload: Mapping[str, Any]) -> Path:
    """Write a ray file's JSON sidecar ``<path without suffix>.json`` atomically.

    Parameters
    ----------
    path
        The ray file the sidecar describes (it need not exist yet).
    payload
        JSON-serialisable provenance: scene, target, image size, mode, options, seed,
        versions...  NumPy scalars and arrays, paths, enums, sets and dataclasses are
        converted; NaN and infinity are rejected (they are not JSON).

    Returns
    -------
    Path
        The sidecar file.

    Raises
    ------
    RayFileError
        If the payload is not JSON-serialisable or the file cannot be written.
    """
    target = sidecar_path(path)
    text = _dump_sidecar(Path(os.fspath(path)), payload)
    tmp = _write_temp_text(target, text)
    try:
        os.replace(tmp, target)
    except OSError as exc:
        _unlink_quietly(tmp)
        raise RayFileError(target, f"cannot write: {_os_reason(exc)}") from exc
    return target


def read_sidecar(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """Read a ray file's JSON sidecar, if there is one.

    Parameters
    ----------
    path
        The ray file (not the sidecar).

    Returns
    -------
    dict or None
        The payload, or None when ``<path without suffix>.json`` does not exist.

    Raises
    ------
    RayFileError
        If the sidecar exists but is not a JSON object.
    """
    target = sidecar_path(path)
    try:
        text = target.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise RayFileError(target, f"cannot read the sidecar: {exc}") from exc
    try:
        payload = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RayFileError(target, f"not valid JSON ({exc}); expected a JSON object") from exc
    if not isinstance(payload, dict):
        raise RayFileError(target, f"holds a JSON {type(payload).__name__}; expected an object")
    return payload


# --------------------------------------------------------------------------- reader


class RayReader(abc.ABC):
    """Reads one ray-file format (one instance per format, in :data:`FORMATS`)."""

    #: The format's name in :data:`FORMATS`.
    format_name: ClassVar[str] = ""

    @abc.abstractmethod
    def sniff(self, head: bytes, size: int) -> bool:
        """Whether a file that starts with ``head`` and has ``size`` bytes is this format.

        Parameters
        ----------
        head
            The file's first :data:`SNIFF_BYTES` bytes (fewer for short files).
        size
            The file's size in bytes.
        """

    @abc.abstractmethod
    def probe(self, path: Path) -> RayFileInfo:
        """Read and check the header.  RayFileError on a bad or truncated file."""

    @abc.abstractmethod
    def iter_chunks(self, path: Path, chunk_rays: int) -> Iterator[RayBatch]:
        """Check the header now, then yield the rays in batches of at most ``chunk_rays``.

        Must raise on a bad header when called (not on the first ``next``), and read
        with bounded memory.
        """


@dataclass(frozen=True)
class FormatSpec:
    """One registered ray-file format.

    Parameters
    ----------
    name
        The format's name (``--format`` value).
    writer
        The :class:`RayWriter` subclass.
    reader
        The :class:`RayReader` instance.
    suffixes
        Lower-case suffixes that select this format for writing.
    description
        One line for help texts.
    """

    name: str
    writer: type[RayWriter]
    reader: RayReader
    suffixes: tuple[str, ...]
    description: str = ""


#: Registered formats by name (filled when :mod:`specsource.formats` is imported).
FORMATS: dict[str, FormatSpec] = {}


def register_format(spec: FormatSpec) -> FormatSpec:
    """Add a format to :data:`FORMATS` (a suffix may belong to one format only).

    Parameters
    ----------
    spec
        The format.

    Returns
    -------
    FormatSpec
        ``spec``, for use as a module-level constant.
    """
    for other in FORMATS.values():
        if other.name != spec.name and set(other.suffixes) & set(spec.suffixes):
            raise ValueError(f"suffixes {spec.suffixes} of {spec.name} clash with {other.name}")
    FORMATS[spec.name] = spec
    return spec


def _suffix_table() -> dict[str, str]:
    return {suffix: spec.name for spec in FORMATS.values() for suffix in spec.suffixes}


def infer_format(path: str | os.PathLike[str], format: str | None = None) -> str:
    """The format to write ``path`` in: ``format`` if given, else from the suffix.

    Parameters
    ----------
    path
        The ray file.
    format
        An explicit format name; it wins over the suffix.

    Returns
    -------
    str
        A key of :data:`FORMATS`: ``.txt`` gives ``"tracepro"``, ``.sdf`` and ``.dat``
        give ``"zemax"``, ``.tm25ray`` ``"tm25"``, ``.ray`` ``"lighttools"``, ``.npy``
        ``"npy"`` (case-insensitive).

    Raises
    ------
    OptionError
        (``--format``) if ``format`` is not a known name, or it is None and the suffix
        is not a known one.
    """
    names = ", ".join(sorted(FORMATS))
    if format is not None:
        name = str(format).strip().lower()
        if name not in FORMATS:
            raise OptionError("--format", f"unknown format {format!r}; expected one of {names}")
        return name
    p = Path(os.fspath(path))
    suffix = p.suffix.lower()
    table = _suffix_table()
    if suffix in table:
        return table[suffix]
    found = f"from its suffix {p.suffix!r}" if p.suffix else "which has no suffix"
    known = ", ".join(f"{s} ({n})" for s, n in sorted(table.items()))
    raise OptionError(
        "--format",
        f"cannot tell the ray-file format of {str(p)!r}{' ' if p.suffix else ', '}{found}; "
        f"use --format ({names}) or one of the suffixes {known}",
    )


def open_writer(
    path: str | os.PathLike[str], format: str | None = None, **kwargs: Any
) -> RayWriter:
    """Open a writer for ``path`` in ``format`` (or the format its suffix implies).

    Parameters
    ----------
    path
        The final file.
    format
        A key of :data:`FORMATS`, or None to infer it from the suffix.
    **kwargs
        Passed to the writer: ``description``, ``units``, ``metadata`` and the format's
        own options (e.g. Zemax ``ray_format``, TracePro ``wavelength_column``).

    Returns
    -------
    RayWriter
        An open writer; use it as a context manager.

    Raises
    ------
    OptionError
        If the format cannot be inferred or an option is invalid.
    RayFileError
        If the file cannot be created.
    """
    return FORMATS[infer_format(path, format)].writer(path, **kwargs)


def _resolve(path: str | os.PathLike[str], format: str | None) -> tuple[Path, FormatSpec]:
    """The file and the format to read it as: content first, then ``format``, then suffix."""
    p = Path(os.fspath(path))
    explicit = infer_format(p, format) if format is not None else None
    try:
        size = p.stat().st_size
        if p.is_dir():
            raise RayFileError(p, "is a directory; expected a ray file")
        with open(p, "rb") as fh:
            head = fh.read(SNIFF_BYTES)
    except FileNotFoundError:
        raise RayFileError(p, "no such file") from None
    except OSError as exc:
        raise RayFileError(p, f"cannot read: {_os_reason(exc)}") from exc
    if size == 0:
        raise RayFileError(p, "empty file (0 bytes); expected a Zemax, TracePro, TM-25, LightTools or .npy ray file")
    for spec in FORMATS.values():
        if spec.reader.sniff(head, size):
            return p, spec
    name = explicit or _suffix_table().get(p.suffix.lower())
    if name is not None:
        return p, FORMATS[name]
    raise RayFileError(
        p,
        f"not a recognised ray file (starts with bytes {head[:8].hex(' ')}); expected a "
        "Zemax source file (int32 1010 or 8675309 at offset 0), TracePro text (first line "
        "starting '!!' or '#'), TM-25 ('TM25'), LightTools ('LTRF') or a NumPy .npy file",
    )


def probe_rays(path: str | os.PathLike[str], format: str | None = None) -> RayFileInfo:
    """Read a ray file's header (and its JSON sidecar), not its rays.

    Parameters
    ----------
    path
        The ray file.
    format
        Format to assume when the content is not recognised (it is otherwise sniffed).

    Returns
    -------
    RayFileInfo
        Format, ray count, header fields, units and sidecar metadata.  Formats whose
        header does not state the flux units (TracePro text, ``.npy``) take them from
        the sidecar's ``"units"`` key when there is one.

    Raises
    ------
    RayFileError
        If the file is missing, empty, unrecognised, inconsistent or truncated.
    """
    p, spec = _resolve(path, format)
    info = spec.reader.probe(p)
    metadata = read_sidecar(p)
    if metadata is not None:
        units = metadata.get("units")
        if info.units == "unknown" and units in UNITS:
            info = dataclasses.replace(info, units=units)
        info = dataclasses.replace(info, metadata=metadata)
    return info


def iter_rays(
    path: str | os.PathLike[str], chunk_rays: int = 1_000_000, format: str | None = None
) -> Iterator[RayBatch]:
    """Read a ray file in batches of at most ``chunk_rays`` rays (bounded memory).

    The header is checked when this is called, so a bad file raises here, not at the
    first ``next()``.

    Parameters
    ----------
    path
        The ray file.
    chunk_rays
        Largest batch; positive.
    format
        Format to assume when the content is not recognised.

    Returns
    -------
    Iterator[RayBatch]
        The rays, in file order, wavelengths in nm, positions in mm.

    Raises
    ------
    OptionError
        If ``chunk_rays`` is not a positive integer.
    RayFileError
        If the file is bad or truncated (a TracePro file whose ray lines run out early
        raises when the iteration reaches the end).
    """
    if (
        isinstance(chunk_rays, bool)
        or not isinstance(chunk_rays, int | np.integer)
        or chunk_rays < 1
    ):
        raise OptionError("chunk_rays", f"expected a positive integer, got {chunk_rays!r}")
    p, spec = _resolve(path, format)
    return spec.reader.iter_chunks(p, int(chunk_rays))


def read_rays(path: str | os.PathLike[str], format: str | None = None) -> RayBatch:
    """Read a whole ray file into one :class:`~specsource.rays.RayBatch`.

    Parameters
    ----------
    path
        The ray file (Zemax ``.sdf``/``.dat``, TracePro text, specsource ``.npy``).
    format
        Format to assume when the content is not recognised.

    Returns
    -------
    RayBatch
        Positions in mm, wavelengths in nm (0 where the file has none).

    Raises
    ------
    RayFileError
        If the file is missing, empty, unrecognised, inconsistent or truncated.
    """
    p, spec = _resolve(path, format)
    batches = list(spec.reader.iter_chunks(p, 1 << 62))
    if len(batches) == 1:
        return batches[0]
    return RayBatch.concatenate(batches)

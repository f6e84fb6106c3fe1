"""The reader base classes: one :class:`RayReader` per format, and what it reports.

Readers recognise their format from a file's first bytes (:meth:`RayReader.sniff`),
read and check its header without the rays (:meth:`RayReader.probe`) and read the
rays in batches of bounded size (:meth:`RayReader.iter_chunks`).  The entry points
that pick the reader for a file — :func:`~specsource.formats.probe_rays`,
:func:`~specsource.formats.iter_rays`, :func:`~specsource.formats.read_rays` — are in
:mod:`specsource.formats.registry`.

:class:`RecordReader` builds ``probe`` and ``iter_chunks`` for the binary formats
whose rays are float32 records after a header of named fields.
"""

from __future__ import annotations

import abc
import functools
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from specsource.formats.records import iter_records
from specsource.rays import RayBatch

__all__ = ["SNIFF_BYTES", "RayFileInfo", "RayReader", "RecordReader"]

#: How many bytes of a file the content sniffers see.
SNIFF_BYTES = 4096


@dataclass(frozen=True)
class RayFileInfo:
    """A ray file's header, as :func:`~specsource.formats.probe_rays` reads it (no rays).

    Parameters
    ----------
    path
        The file.
    format
        The format name (a key of :data:`~specsource.formats.FORMATS`), from the
        file's content.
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
        The JSON sidecar's content, or None when there is none or it does not match
        the file (see :func:`~specsource.formats.check_sidecar`).
    sidecar
        The sidecar file found beside the ray file, used or not; None when none.
    sidecar_note
        One line on the sidecar: why it was ignored, or that it is used unverified.
    """

    path: Path
    format: str
    n_rays: int
    header: dict[str, Any]
    units: str
    has_wavelengths: bool = True
    metadata: dict[str, Any] | None = None
    sidecar: Path | None = None
    sidecar_note: str | None = None


class RayReader(abc.ABC):
    """Reads one ray-file format (one instance per format, in :data:`~specsource.formats.FORMATS`).

    Subclasses set :attr:`format_name` and :attr:`magic` (or implement :meth:`sniff`),
    and implement :meth:`probe` and :meth:`iter_chunks`, or derive from
    :class:`RecordReader`.
    """

    #: The format's name in :data:`~specsource.formats.FORMATS`.
    format_name: ClassVar[str] = ""

    #: The bytes every file of the format starts with, when there are such.
    magic: ClassVar[bytes] = b""

    def sniff(self, head: bytes, size: int) -> bool:
        """Whether a file that starts with ``head`` and has ``size`` bytes is this format.

        Parameters
        ----------
        head
            The file's first :data:`SNIFF_BYTES` bytes (fewer for short files).
        size
            The file's size in bytes.

        Returns
        -------
        bool
            By default, whether ``head`` starts with :attr:`magic` (never, when that is
            empty); formats without a fixed signature override this.
        """
        return bool(self.magic) and head.startswith(self.magic)

    @abc.abstractmethod
    def probe(self, path: Path) -> RayFileInfo:
        """Read and check the header.  RayFileError on a bad or truncated file."""

    @abc.abstractmethod
    def iter_chunks(self, path: Path, chunk_rays: int) -> Iterator[RayBatch]:
        """Check the header now, then yield the rays in batches of at most ``chunk_rays``.

        Must raise on a bad header when called (not on the first ``next``), and read
        with bounded memory.
        """


class RecordReader(RayReader):
    """A reader of a binary format: a header of named fields, then float32 records.

    :meth:`probe` and :meth:`iter_chunks` rest on four methods the subclasses
    implement: :meth:`_header` reads and checks the header, :meth:`_describe` and
    :meth:`_layout` say what it means, and :meth:`_rays` decodes a chunk of records
    (read from a read-only memory map).
    """

    @abc.abstractmethod
    def _header(self, path: Path) -> dict[str, Any]:
        """Read and check the header (RayFileError on a bad or truncated file)."""

    @abc.abstractmethod
    def _describe(self, header: dict[str, Any]) -> tuple[str, bool]:
        """The flux units, and whether the rays carry their own wavelength."""

    @abc.abstractmethod
    def _layout(self, header: dict[str, Any]) -> tuple[int, int, int]:
        """Where the records are: the offset of the first, their number, floats in each."""

    @abc.abstractmethod
    def _rays(self, records: NDArray[np.float32], header: dict[str, Any]) -> RayBatch:
        """The rays of a chunk of records, ``(rays, floats)``, positions in mm."""

    def probe(self, path: Path) -> RayFileInfo:
        """Read and check the header and the file size; describe the file.

        Parameters
        ----------
        path
            The file.

        Returns
        -------
        RayFileInfo
            The header fields by name, the ray count, the units, whether the rays carry
            a wavelength (no sidecar metadata: :func:`~specsource.formats.probe_rays`
            adds it).
        """
        header = self._header(path)
        units, has_wavelengths = self._describe(header)
        return RayFileInfo(
            path=path,
            format=self.format_name,
            n_rays=self._layout(header)[1],
            header=header,
            units=units,
            has_wavelengths=has_wavelengths,
        )

    def iter_chunks(self, path: Path, chunk_rays: int) -> Iterator[RayBatch]:
        """Check the header, then yield the rays (see :meth:`RayReader.iter_chunks`).

        Parameters
        ----------
        path
            The file.
        chunk_rays
            Most rays per batch.

        Returns
        -------
        Iterator[RayBatch]
            The rays in file order.
        """
        return self._chunks(path, self._header(path), chunk_rays)

    def _chunks(self, path: Path, header: dict[str, Any], chunk_rays: int) -> Iterator[RayBatch]:
        offset, n_rays, n_floats = self._layout(header)
        return iter_records(
            path,
            "<f4",
            offset,
            (n_rays, n_floats),
            chunk_rays,
            functools.partial(self._rays, header=header),
        )

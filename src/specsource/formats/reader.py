"""The reader base classes: one :class:`RayReader` per format, and what it reports.

Readers recognise their format from a file's first bytes (:meth:`RayReader.sniff`),
read and check its header without the rays (:meth:`RayReader.probe`) and read the
rays in batches of bounded size (:meth:`RayReader.iter_chunks`).  The entry points
that pick the reader for a file — :func:`~specsource.formats.probe_rays`,
:func:`~specsource.formats.iter_rays`, :func:`~specsource.formats.read_rays` — are in
:mod:`specsource.formats.registry`.
"""

from __future__ import annotations

import abc
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from specsource.rays import RayBatch

__all__ = ["SNIFF_BYTES", "RayFileInfo", "RayReader"]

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
        The JSON sidecar's content, or None when there is none.
    """

    path: Path
    format: str
    n_rays: int
    header: dict[str, Any]
    units: str
    has_wavelengths: bool = True
    metadata: dict[str, Any] | None = None


class RayReader(abc.ABC):
    """Reads one ray-file format (one instance per format, in :data:`~specsource.formats.FORMATS`).

    Subclasses set :attr:`format_name` and implement :meth:`sniff`, :meth:`probe` and
    :meth:`iter_chunks`.
    """

    #: The format's name in :data:`~specsource.formats.FORMATS`.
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

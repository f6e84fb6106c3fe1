"""specsource's native ray file: a NumPy ``.npy`` structured array of :data:`~specsource.rays.RAY_DTYPE`.

Every field is kept (positions mm, directions, flux, wavelength nm, and the source pixel
``row``/``col``), in float32/int32, 40 bytes a ray.  The file is a plain NumPy format
1.0 file, so ``np.load(path)`` and ``np.load(path, mmap_mode="r")`` read it.

It is written streaming: the header is written first with room for the largest shape
(the dictionary is padded with spaces to a fixed length, the whole header to a multiple
of 64 bytes), then the records as they come, and the shape is patched at close.

Provenance (scene, target, image size, mode, options, seed, version) goes in the JSON
sidecar ``<name>.json`` (``rays.npy.json``) (:func:`write_sidecar`, :func:`read_sidecar`).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO, Final

import numpy as np

from specsource.errors import RayFileError
from specsource.formats.reader import RayFileInfo, RayReader
from specsource.formats.records import iter_records
from specsource.formats.registry import FormatSpec, register_format
from specsource.formats.sidecar import read_sidecar, sidecar_path, write_sidecar
from specsource.formats.writer import RayWriter
from specsource.rays import RAY_DTYPE, RayBatch

__all__ = [
    "NPY",
    "NPY_MAGIC",
    "NpyReader",
    "NpyWriter",
    "read_sidecar",
    "sidecar_path",
    "write_sidecar",
]

#: The first six bytes of every ``.npy`` file.
NPY_MAGIC: Final = b"\x93NUMPY"
_REQUIRED_FIELDS: Final = ("x_mm", "y_mm", "z_mm", "l", "m", "n", "flux")
_ALIGN: Final = 64
_MAX_SHAPE_DIGITS: Final = 20


def _header_dict(n_rays: int) -> str:
    descr = np.lib.format.dtype_to_descr(RAY_DTYPE)
    return f"{{'descr': {descr!r}, 'fortran_order': False, 'shape': ({n_rays},), }}"


_HEADER_LEN: Final = (
    -(-(10 + len(_header_dict(10**_MAX_SHAPE_DIGITS - 1)) + 1) // _ALIGN) * _ALIGN - 10
)


def _npy_header(n_rays: int) -> bytes:
    """A format 1.0 header for ``n_rays`` records, always ``10 + _HEADER_LEN`` bytes."""
    text = _header_dict(n_rays).ljust(_HEADER_LEN - 1) + "\n"
    return NPY_MAGIC + b"\x01\x00" + _HEADER_LEN.to_bytes(2, "little") + text.encode("latin-1")


class NpyWriter(RayWriter):
    """Write rays as a ``.npy`` structured array of :data:`~specsource.rays.RAY_DTYPE`.

    Parameters
    ----------
    path
        The file (``.npy``).
    description
        Not stored in the file (put it in ``metadata``); kept on the writer.
    units
        ``"radiometric"`` (W) or ``"photometric"`` (lm); not stored in the file (the
        sidecar can hold it).
    metadata
        Written to the JSON sidecar on close (see :class:`~specsource.formats.RayWriter`).
    protect
        Files the output must not be (see :class:`~specsource.formats.RayWriter`).
    """

    format_name = "npy"
    suffixes = (".npy",)

    @property
    def record_bytes(self) -> int:
        """40 bytes a ray (:data:`~specsource.rays.RAY_DTYPE`)."""
        return int(RAY_DTYPE.itemsize)

    def _header_bytes(self) -> bytes:
        return _npy_header(self.n_rays)

    def _write_rays(self, fh: BinaryIO, batch: RayBatch) -> None:
        fh.write(batch.to_records().data.cast("B"))


class NpyReader(RayReader):
    """Read ``.npy`` ray files: 1-D structured arrays with (at least) the ray fields."""

    format_name = "npy"
    magic = NPY_MAGIC

    def _header(self, path: Path) -> tuple[np.dtype[Any], int, int]:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            try:
                version = np.lib.format.read_magic(fh)
                if version == (1, 0):
                    shape, _fortran, dtype = np.lib.format.read_array_header_1_0(fh)
                elif version == (2, 0):
                    shape, _fortran, dtype = np.lib.format.read_array_header_2_0(fh)
                else:
                    raise ValueError(f"format version {version[0]}.{version[1]} is not supported")
            except ValueError as exc:
                reason = " ".join(str(exc).split())
                raise RayFileError(
                    path, f"not a readable .npy file ({reason}); expected a NumPy format 1.0 file"
                ) from exc
            offset = fh.tell()
        names = dtype.names or ()
        if len(shape) != 1 or any(name not in names for name in _REQUIRED_FIELDS):
            raise RayFileError(
                path,
                f"holds a {dtype} array of shape {shape}; expected a 1-D structured array "
                f"with the fields {', '.join(_REQUIRED_FIELDS)} (specsource rays)",
            )
        n_rays = int(shape[0])
        expected = offset + n_rays * dtype.itemsize
        if size != expected:
            raise RayFileError(
                path,
                f"file size {size} does not match {offset} + {n_rays} × {dtype.itemsize} bytes "
                f"= {expected} (.npy header shape ({n_rays},)); truncated file",
            )
        return dtype, n_rays, offset

    def probe(self, path: Path) -> RayFileInfo:
        """Read and check the ``.npy`` header and the file size."""
        dtype, n_rays, offset = self._header(path)
        return RayFileInfo(
            path=path,
            format=self.format_name,
            n_rays=n_rays,
            header={
                "descr": np.lib.format.dtype_to_descr(dtype),
                "shape": (n_rays,),
                "fields": dtype.names,
                "record_bytes": dtype.itemsize,
                "data_offset": offset,
            },
            units="unknown",
            has_wavelengths="wavelength_nm" in (dtype.names or ()),
        )

    def iter_chunks(self, path: Path, chunk_rays: int) -> Iterator[RayBatch]:
        """Check the header, then yield the rays from a read-only memory map."""
        dtype, n_rays, offset = self._header(path)
        return iter_records(path, dtype, offset, (n_rays,), chunk_rays, RayBatch.from_records)


NPY = register_format(
    FormatSpec.from_writer(
        NpyWriter,
        NpyReader(),
        bytes_per_ray=RAY_DTYPE.itemsize,
        description="specsource native .npy structured array (all fields, memory-mappable)",
    )
)

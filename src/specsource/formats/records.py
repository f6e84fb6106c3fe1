"""The ray records ``x y z l m n flux [λ]`` the binary formats share, and header text.

Zemax, TM-25 and LightTools files hold the rays as float32 records of the same seven
fields, with or without an 8th, the wavelength (µm in Zemax files, nm in the others);
TracePro text has the same columns.  The writers encode them with :func:`ray_tables`
or :func:`write_float32_records`; the readers decode them with :func:`iter_records`
(a read-only memory map, a chunk at a time) and :func:`rays_from_table`.
:class:`WavelengthColumnWriter` is the base of the writers whose wavelength field is
optional (TracePro, LightTools).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, BinaryIO, ClassVar, Final, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from specsource.formats.writer import Metadata, RayWriter, Units
from specsource.rays import RayBatch

__all__ = [
    "ENCODE_RAYS",
    "WavelengthColumnWriter",
    "ascii_line",
    "iter_records",
    "ray_tables",
    "rays_from_table",
    "write_float32_records",
]

#: Rays per block the binary writers encode at once (bounded scratch memory).
ENCODE_RAYS: Final = 1 << 18


class WavelengthColumnWriter(RayWriter):
    """A writer whose records hold each ray's wavelength unless ``wavelength_column=False``.

    Parameters
    ----------
    path
        The final file.
    wavelength_column
        Whether each record ends with the ray's wavelength, in :attr:`wavelength_unit`
        (default True).
    description, units, metadata, protect
        As for :class:`~specsource.formats.RayWriter`.
    """

    #: The unit of the wavelength field.
    wavelength_unit: ClassVar[Literal["nm", "um"]] = "nm"

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        wavelength_column: bool = True,
        description: str = "",
        units: Units = "radiometric",
        metadata: Metadata | None = None,
        protect: Iterable[str | os.PathLike[str] | None] = (),
    ) -> None:
        self.wavelength_column = bool(wavelength_column)
        super().__init__(
            path, description=description, units=units, metadata=metadata, protect=protect
        )

    @property
    def wavelength_field(self) -> Literal["nm", "um"] | None:
        """The unit of the records' wavelength field, or None when they have none."""
        return self.wavelength_unit if self.wavelength_column else None


def ascii_line(text: str) -> str:
    """One line of printable ASCII for a header field.

    Parameters
    ----------
    text
        Any text.

    Returns
    -------
    str
        ``text`` with its line breaks and other control characters as spaces and its
        non-ASCII characters as ``?``.
    """
    one_line = " ".join(text.splitlines())
    return "".join(c if " " <= c <= "~" else "?" if ord(c) > 127 else " " for c in one_line)


def ray_tables(
    batch: RayBatch,
    wavelength: Literal["nm", "um"] | None,
    *,
    block: int = ENCODE_RAYS,
    dtype: npt.DTypeLike = "<f4",
) -> Iterator[NDArray[np.float32]]:
    """The rays as float32 tables ``x y z l m n flux [λ]``, a block of rays at a time.

    Parameters
    ----------
    batch
        The rays.
    wavelength
        The 8th column: the wavelength in ``"nm"`` or in ``"um"`` (divided by float32
        1000, in float32), or None for 7 columns.
    block
        Most rows per table (bounds the scratch memory).
    dtype
        The tables' float32 dtype (``"<f4"`` for binary records).

    Yields
    ------
    numpy.ndarray
        C-contiguous ``(rows, 7 or 8)`` tables, in ray order.
    """
    columns = (batch.x_mm, batch.y_mm, batch.z_mm, batch.l, batch.m, batch.n, batch.flux)
    n_columns = 7 if wavelength is None else 8
    compiled = np.dtype(dtype) == np.float32 and all(
        c.dtype == np.float32 for c in (*columns, batch.wavelength_nm)
    )
    if compiled:
        from specsource.formats._scan import pack_table
    mode = {None: 0, "nm": 1, "um": 2}[wavelength]
    for start in range(0, len(batch), block):
        stop = min(start + block, len(batch))
        table = np.empty((stop - start, n_columns), dtype)
        if compiled:
            pack_table(*columns, batch.wavelength_nm, start, mode, table)
            yield table
            continue
        for j, column in enumerate(columns):
            table[:, j] = column[start:stop]
        if wavelength == "um":
            table[:, 7] = batch.wavelength_nm[start:stop] / np.float32(1000)
        elif wavelength == "nm":
            table[:, 7] = batch.wavelength_nm[start:stop]
        yield table


def write_float32_records(
    fh: BinaryIO,
    batch: RayBatch,
    wavelength: Literal["nm", "um"] | None,
    *,
    table: NDArray[np.float32] | None = None,
) -> None:
    """Write the rays as little-endian float32 records ``x y z l m n flux [λ]``.

    Parameters
    ----------
    fh
        The open file.
    batch
        The rays.
    wavelength
        The 8th field's unit, or None for 7-field records (see :func:`ray_tables`).
    table
        The records of ``batch`` already packed (the writer's compiled scan,
        :func:`~specsource.formats._scan.scan_pack`): written as they are, in one call.
    """
    if table is not None:
        expected = (len(batch), 7 if wavelength is None else 8)
        if table.shape != expected or table.dtype != np.dtype("<f4"):
            raise ValueError(f"packed records: expected {expected} '<f4', got {table.shape}")
        fh.write(np.ascontiguousarray(table).data.cast("B"))
        return
    for block in ray_tables(batch, wavelength):
        fh.write(block.data.cast("B"))


def iter_records(
    path: Path,
    dtype: npt.DTypeLike,
    offset: int,
    shape: tuple[int, ...],
    chunk_rays: int,
    to_rays: Callable[[NDArray[Any]], RayBatch],
) -> Iterator[RayBatch]:
    """Read records from a read-only memory map, ``chunk_rays`` at a time, as rays.

    Parameters
    ----------
    path
        The file.
    dtype
        The record's dtype (``"<f4"`` for float32 tables, or a structured dtype).
    offset
        Byte offset of the first record.
    shape
        ``(n_rays,)`` or ``(n_rays, n_fields)``.
    chunk_rays
        Most rays per batch.
    to_rays
        Turns a chunk of records (a view into the map) into a batch.

    Yields
    ------
    RayBatch
        The rays in file order; nothing when ``n_rays`` is 0 (the file is not mapped).
    """
    n_rays = shape[0]
    if n_rays == 0:
        return
    records = np.memmap(path, dtype, "r", offset=offset, shape=shape)
    try:
        for start in range(0, n_rays, chunk_rays):
            yield to_rays(records[start : start + chunk_rays])
    finally:
        del records


def rays_from_table(
    table: NDArray[np.floating[Any]],
    wavelength_nm: npt.ArrayLike,
    *,
    mm_per_unit: float = 1.0,
    flux_column: int = 6,
) -> RayBatch:
    """The rays of a table whose columns start ``x y z l m n``.

    Parameters
    ----------
    table
        ``(rows, columns)`` float32 or float64 values.
    wavelength_nm
        The rays' wavelengths, nm (one per row).
    mm_per_unit
        Millimetres per unit of the positions; positions are scaled in float64, then
        rounded to float32, when it is not 1.
    flux_column
        The column of the flux.

    Returns
    -------
    RayBatch
        The rays (float32; views into ``table`` where no conversion is needed).
    """
    positions = table[:, 0:3]
    if mm_per_unit != 1.0:
        positions = (positions.astype(np.float64) * mm_per_unit).astype(np.float32)
    return RayBatch(
        x_mm=positions[:, 0],
        y_mm=positions[:, 1],
        z_mm=positions[:, 2],
        l=table[:, 3],
        m=table[:, 4],
        n=table[:, 5],
        flux=table[:, flux_column],
        wavelength_nm=np.asarray(wavelength_nm),
    )

"""LightTools binary ray data files (``.ray``).

Layout (``research/formats.md`` §4a; all little-endian, float32 reals):

===  ====  =========  =======================================================
off  size  type       field (value specsource writes)
===  ====  =========  =======================================================
0    4     char[4]    signature ``LTRF``
4    4     uint32     major version (2)
8    4     uint32     minor version (0)
12   4     uint32     data type: 0 radiometric (W), 1 photometric (lm)
16   4     uint32     far field: 0 (records carry x y z)
20   4     uint32     colour info: 2 wavelength per ray (nm), 0 none
24   4     uint32     length units: 1 = mm
28   12    3×f32      origin x, y, z (0)
40   4     f32        total flux, W or lm (sum of the ray fluxes)
===  ====  =========  =======================================================

Records follow at 44: ``x y z l m n flux λ_nm`` (colour info 2, 32 bytes) or
``x y z l m n flux`` (colour info 0, 28 bytes), then the 7-byte trailer ``LTRFEND``
(no NUL).  The header holds no ray count: it is ``(file size − 51) / record``, and
the reader checks that this divides exactly and that the trailer is there.  The
reader converts the other length units (cm, m, in, ft, µm, nm) to mm; it reports,
but does not apply, the origin.
"""

from __future__ import annotations

import struct
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO, Final, Literal

import numpy as np
from numpy.typing import NDArray

from specsource.errors import RayFileError, SpecsourceWarning
from specsource.formats.reader import RecordReader
from specsource.formats.records import (
    WavelengthColumnWriter,
    rays_from_table,
    write_float32_records,
)
from specsource.formats.registry import FormatSpec, register_format
from specsource.rays import RayBatch

__all__ = [
    "HEADER_SIZE",
    "LIGHTTOOLS",
    "NO_COLOUR",
    "SIGNATURE",
    "TRAILER",
    "WAVELENGTH",
    "LightToolsReader",
    "LightToolsWriter",
]

#: The first four bytes of every LightTools binary ray file.
SIGNATURE: Final = b"LTRF"
#: The last seven bytes of every LightTools binary ray file.
TRAILER: Final = b"LTRFEND"
#: Size of the header, bytes.
HEADER_SIZE: Final = 44
#: Colour info: no colour (7 floats per ray).
NO_COLOUR: Final = 0
#: Colour info: wavelength per ray, nm (8 floats per ray).
WAVELENGTH: Final = 2

_HEADER = struct.Struct("<4s6I3ff")
assert _HEADER.size == HEADER_SIZE
_RECORD_FLOATS: Final = {NO_COLOUR: 7, WAVELENGTH: 8}
_MM_PER_UNIT: Final = {
    0: 1.0,  # system units: unknown, read as mm (with a warning)
    1: 1.0,
    2: 10.0,
    3: 1000.0,
    4: 25.4,
    5: 304.8,
    6: 1e-3,
    7: 1e-6,
}
_UNIT_NAMES: Final = {
    0: "system",
    1: "mm",
    2: "cm",
    3: "m",
    4: "in",
    5: "ft",
    6: "µm",
    7: "nm",
}


class LightToolsWriter(WavelengthColumnWriter):
    """Write a LightTools binary ray data file.

    Parameters
    ----------
    path
        The file (``.ray``).
    wavelength_column
        Write each ray's wavelength in nm (colour info 2, 32-byte records; default).
        False writes colour info 0 (28-byte records, no wavelength: set it in
        LightTools); closing then warns when the rays had several wavelengths.
    description
        Not stored in the file (it has no text field); kept on the writer.
    units
        ``"radiometric"`` (W, data type 0) or ``"photometric"`` (lm, data type 1).
    metadata
        Written to the JSON sidecar on close (see :class:`~specsource.formats.RayWriter`).
    protect
        Files the output must not be (see :class:`~specsource.formats.RayWriter`).

    Raises
    ------
    OptionError
        If ``units`` is not valid.
    RayFileError
        If the file cannot be created.

    Notes
    -----
    With the wavelength column every ray needs a wavelength > 0.  The total flux at
    offset 40 is patched at close and the trailer appended then.
    """

    format_name = "lighttools"
    suffixes = (".ray",)
    float32_records = True
    wavelength_unit = "nm"

    @property
    def record_bytes(self) -> int:
        """32 bytes a ray with wavelengths, 28 without."""
        return 4 * _RECORD_FLOATS[self.colour_info]

    @property
    def colour_info(self) -> int:
        """The header's colour info: 2 (wavelength per ray) or 0 (none)."""
        return WAVELENGTH if self.wavelength_column else NO_COLOUR

    def _header_bytes(self) -> bytes:
        return _HEADER.pack(
            SIGNATURE,
            2,  # major version
            0,  # minor version
            1 if self.units == "photometric" else 0,  # data type
            0,  # far field: positions present
            self.colour_info,
            1,  # length units: mm
            0.0,  # origin
            0.0,
            0.0,
            np.float32(self.total_flux),
        )

    def _trailer_bytes(self) -> bytes:
        return TRAILER

    def _check_rays(self, batch: RayBatch) -> None:
        if self.wavelength_column and not self._min_wavelength_nm(batch) > 0:
            raise RayFileError(
                self.path,
                "rays with wavelength 0 nm (unknown) cannot go in a LightTools file with "
                "wavelengths (colour info 2); use wavelength_column=False",
            )

    def _write_rays(self, fh: BinaryIO, batch: RayBatch) -> None:
        write_float32_records(fh, batch, self.record_wavelength, table=self._packed_table(batch))

    @property
    def record_wavelength(self) -> Literal["nm", "um"] | None:
        """The records' 8th field (:attr:`wavelength_field`), or None for 7 fields."""
        return self.wavelength_field

    def _after_close(self) -> None:
        if not self.wavelength_column and (lost := self._lost_wavelengths()):
            warnings.warn(
                f"{self.path}: a LightTools file without colour info keeps no wavelength; the "
                f"rays' {lost} were dropped. Write with wavelength_column=True to keep them",
                SpecsourceWarning,
                stacklevel=3,
            )


class LightToolsReader(RecordReader):
    """Read LightTools binary ray data files (version 2, with positions, any length units)."""

    format_name = "lighttools"
    magic = SIGNATURE

    def _header(self, path: Path) -> dict[str, Any]:
        """Read and check the 44-byte header, the trailer and the file size."""
        size = path.stat().st_size
        minimum = HEADER_SIZE + len(TRAILER)
        if size < minimum:
            raise RayFileError(
                path,
                f"file size {size} is smaller than the {minimum} bytes of an empty LightTools "
                f"ray file ({HEADER_SIZE}-byte header, 7-byte LTRFEND trailer); truncated file",
            )
        with open(path, "rb") as fh:
            raw = fh.read(HEADER_SIZE)
            fh.seek(size - len(TRAILER))
            trailer = fh.read(len(TRAILER))
        v = _HEADER.unpack(raw)
        signature, major, minor, data_type, far_field, colour, units = v[:7]
        if signature != SIGNATURE:
            raise RayFileError(
                path,
                f"signature {signature!r} at offset 0; expected b'LTRF' (a LightTools binary "
                "ray file; SPEOS .ray files are not read)",
            )
        if major != 2:
            what = " (with polarisation)" if major == 3 else ""
            raise RayFileError(
                path, f"major version {major}{what} at offset 4 is not supported; expected 2"
            )
        if data_type not in (0, 1):
            raise RayFileError(
                path, f"data type {data_type} at offset 12; expected 0 (W) or 1 (lm)"
            )
        if far_field != 0:
            raise RayFileError(
                path,
                f"far field {far_field} at offset 16 (rays without positions) is not "
                "supported; expected 0",
            )
        if colour not in _RECORD_FLOATS:
            what = " (CIE tristimulus, not supported)" if colour == 1 else ""
            raise RayFileError(
                path,
                f"colour info {colour}{what} at offset 20; expected 2 (wavelength) or 0 (none)",
            )
        if units not in _MM_PER_UNIT:
            raise RayFileError(path, f"length units {units} at offset 24; expected 0 to 7")
        if trailer != TRAILER:
            raise RayFileError(
                path,
                f"no LTRFEND trailer at the end of the file (last 7 bytes {trailer.hex(' ')}); "
                "truncated file",
            )
        record = 4 * _RECORD_FLOATS[colour]
        body = size - minimum
        if body % record:
            raise RayFileError(
                path,
                f"file size {size} is not {HEADER_SIZE} + n × {record} + {len(TRAILER)} bytes "
                f"for any ray count n ({body} bytes of records, colour info {colour}); "
                "truncated or not a LightTools ray file",
            )
        return {
            "signature": signature.decode("ascii"),
            "major_version": major,
            "minor_version": minor,
            "data_type": data_type,
            "far_field": far_field,
            "colour_info": colour,
            "length_units": units,
            "length_unit_name": _UNIT_NAMES[units],
            "origin": tuple(float(c) for c in v[7:10]),
            "total_flux": float(v[10]),
            "n_rays": body // record,
            "record_bytes": record,
            "data_offset": HEADER_SIZE,
        }

    def _describe(self, header: dict[str, Any]) -> tuple[str, bool]:
        units = "photometric" if header["data_type"] == 1 else "radiometric"
        return units, header["colour_info"] == WAVELENGTH

    def _layout(self, header: dict[str, Any]) -> tuple[int, int, int]:
        return HEADER_SIZE, header["n_rays"], header["record_bytes"] // 4

    def _rays(self, records: NDArray[np.float32], header: dict[str, Any]) -> RayBatch:
        """The rays, positions in mm (the origin is not applied)."""
        has_wavelength = records.shape[1] == 8
        wl = records[:, 7] if has_wavelength else np.zeros(len(records), np.float32)
        return rays_from_table(records, wl, mm_per_unit=_MM_PER_UNIT[header["length_units"]])

    def iter_chunks(self, path: Path, chunk_rays: int) -> Iterator[RayBatch]:
        """Check the header, then yield the rays from a read-only memory map.

        Warns (:class:`~specsource.errors.SpecsourceWarning`) when the file's length
        units are LightTools system units, read as mm.
        """
        header = self._header(path)
        if header["length_units"] == 0 and header["n_rays"]:
            warnings.warn(
                f"{path}: length units 0 (LightTools system units) do not say the unit; "
                "positions are read as mm",
                SpecsourceWarning,
                stacklevel=3,
            )
        return self._chunks(path, header, chunk_rays)


LIGHTTOOLS = register_format(
    FormatSpec.from_writer(
        LightToolsWriter,
        LightToolsReader(),
        bytes_per_ray=4 * _RECORD_FLOATS[WAVELENGTH],
        description="LightTools binary ray data (.ray), wavelength per ray in nm",
    )
)

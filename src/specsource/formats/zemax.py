"""Zemax OpticStudio binary source files (``.SDF`` spectral, ``.DAT`` flux only).

Layout (``research/formats.md`` §2; all little-endian, float32 reals):

===  ====  =========  =====================================================
off  size  type       field (value specsource writes)
===  ====  =========  =====================================================
0    4     int32      identifier (1010; readers also accept 8675309)
4    4     uint32     NbrRays
8    100   char[100]  description, ASCII, NUL-padded (at most 99 characters)
108  4     f32        SourceFlux (sum of the ray fluxes)
112  4     f32        RaySetFlux (the same)
116  4     f32        Wavelength, µm (0 for format 2; format 0: the flux-weighted
                      mean wavelength of the rays)
120  16    4×f32      inclination and azimuth ranges, degrees (0)
136  4     int32      DimensionUnits (4 = mm)
140  12    3×f32      LocX, LocY, LocZ (0)
152  12    3×f32      RotX, RotY, RotZ (0)
164  12    3×f32      ScaleX, ScaleY, ScaleZ (1)
176  16    4×f32      unused (0)
192  4     int32      ray_format_type: 2 spectral colour, 0 flux only
196  4     int32      flux_type: 0 W, 1 lm (format 0 only; format 2 is W)
200  8     2×int32    reserved (0)
===  ====  =========  =====================================================

Records follow at 208: ``x y z l m n flux λ_µm`` (format 2, 32 bytes) or
``x y z l m n flux`` (format 0, 28 bytes), so the file size is exactly
``208 + NbrRays × record``.  Positions are in mm; the reader converts files in
other DimensionUnits (m, in, cm, ft) to mm.
"""

from __future__ import annotations

import os
import struct
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any, BinaryIO, Final, Literal

import numpy as np
from numpy.typing import NDArray

from specsource.errors import OptionError, RayFileError, SpecsourceWarning
from specsource.formats.reader import RecordReader
from specsource.formats.records import ascii_line, rays_from_table, write_float32_records
from specsource.formats.registry import FormatSpec, register_format
from specsource.formats.writer import Metadata, RayWriter, Units
from specsource.rays import RayBatch

__all__ = [
    "FLUX_ONLY",
    "HEADER_SIZE",
    "IDENTIFIERS",
    "SPECTRAL",
    "ZEMAX",
    "ZemaxReader",
    "ZemaxWriter",
]

#: Size of the header, bytes.
HEADER_SIZE: Final = 208
#: ``ray_format_type`` of flux-only files (7 floats per ray, no wavelength).
FLUX_ONLY: Final = 0
#: ``ray_format_type`` of spectral-colour files (8 floats per ray, wavelength in µm).
SPECTRAL: Final = 2
#: Identifiers a reader accepts at offset 0 (specsource writes the first).
IDENTIFIERS: Final = (1010, 8675309)

_HEADER = struct.Struct("<iI100s3f4fi3f3f3f4f2i2i")
assert _HEADER.size == HEADER_SIZE
_RECORD_FLOATS: Final = {FLUX_ONLY: 7, SPECTRAL: 8}
_MM_PER_UNIT: Final = {0: 1000.0, 1: 25.4, 2: 10.0, 3: 304.8, 4: 1.0}
_UNIT_NAMES: Final = {0: "m", 1: "in", 2: "cm", 3: "ft", 4: "mm"}
_MAX_RAYS: Final = 2**32 - 1
_DESCRIPTION_BYTES: Final = 99


def _description_field(text: str) -> bytes:
    """ASCII (others become ``?``), one line, at most 99 bytes, NUL-padded to 100."""
    return ascii_line(text).encode("ascii")[:_DESCRIPTION_BYTES].ljust(100, b"\0")


class ZemaxWriter(RayWriter):
    """Write a Zemax OpticStudio binary source file.

    Parameters
    ----------
    path
        The file; ``.sdf`` selects the spectral format 2, ``.dat`` the flux-only format 0.
    ray_format
        ``2`` (spectral colour: per-ray wavelength, W only) or ``0`` (flux only: one
        header wavelength, W or lm); None picks by suffix (``.dat`` → 0, else 2).
    description
        Header description, ASCII; truncated to 99 characters.
    units
        ``"radiometric"`` (W) or ``"photometric"`` (lm, format 0 only).
    metadata
        Written to the JSON sidecar on close (see :class:`~specsource.formats.RayWriter`).
    protect
        Files the output must not be (see :class:`~specsource.formats.RayWriter`).

    Raises
    ------
    OptionError
        If ``ray_format`` is not 0 or 2, or photometric units are asked for with format 2.
    RayFileError
        If the file cannot be created.

    Notes
    -----
    Format 2 needs a wavelength > 0 on every ray.  Format 0 keeps no per-ray
    wavelength: the header gets the flux-weighted mean wavelength (µm), and closing
    warns (:class:`~specsource.errors.SpecsourceWarning`) when the rays had more than
    one distinct wavelength.
    """

    format_name = "zemax"
    suffixes = (".sdf", ".dat")
    batch_sums = ("_flux_sum", "_flux_wl_sum")
    float32_records = True

    @property
    def record_bytes(self) -> int:
        """32 bytes a ray (format 2) or 28 (format 0)."""
        return 4 * _RECORD_FLOATS[self.ray_format]

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        ray_format: int | None = None,
        description: str = "",
        units: Units = "radiometric",
        metadata: Metadata | None = None,
        protect: Iterable[str | os.PathLike[str] | None] = (),
    ) -> None:
        if ray_format is None:
            ray_format = FLUX_ONLY if Path(os.fspath(path)).suffix.lower() == ".dat" else SPECTRAL
        if isinstance(ray_format, bool) or ray_format not in _RECORD_FLOATS:
            raise OptionError(
                "ray_format",
                f"unknown Zemax ray format {ray_format!r}; expected 2 (spectral, .sdf) "
                "or 0 (flux only, .dat)",
            )
        if ray_format == SPECTRAL and units == "photometric":
            raise OptionError(
                "--units",
                "photometric (lm) rays cannot go in a Zemax spectral source file (.sdf, format "
                "2 holds watts only); use --units radiometric, or the flux-only format (.dat)",
            )
        self.ray_format = int(ray_format)
        self._flux_wl_sum = 0.0
        super().__init__(
            path, description=description, units=units, metadata=metadata, protect=protect
        )

    @property
    def record_wavelength(self) -> Literal["um"] | None:
        """``"um"``: the 8th field of format 2 is λ in µm; None for format 0 (7 fields)."""
        return "um" if self.ray_format == SPECTRAL else None

    @property
    def header_wavelength_um(self) -> float:
        """The header's Wavelength field, µm: 0 for format 2, else the flux-weighted mean."""
        if self.ray_format == SPECTRAL or self.total_flux <= 0:
            return 0.0
        return self._flux_wl_sum / self.total_flux / 1000.0

    def _header_bytes(self) -> bytes:
        total = np.float32(self.total_flux)
        return _HEADER.pack(
            IDENTIFIERS[0],
            self.n_rays,
            _description_field(self.description),
            total,  # SourceFlux
            total,  # RaySetFlux
            np.float32(self.header_wavelength_um),
            *(0.0,) * 4,  # inclination and azimuth ranges
            4,  # DimensionUnits: mm
            *(0.0,) * 6,  # location, rotation
            *(1.0,) * 3,  # scale
            *(0.0,) * 4,  # unused
            self.ray_format,
            1 if self.units == "photometric" else 0,  # flux_type
            0,  # reserved
            0,
        )

    def _check_rays(self, batch: RayBatch) -> None:
        if self.n_rays + len(batch) > _MAX_RAYS:
            raise RayFileError(
                self.path, f"more than {_MAX_RAYS} rays; a Zemax source file holds at most that"
            )
        if self.ray_format == SPECTRAL and not self._min_wavelength_nm(batch) > 0:
            raise RayFileError(
                self.path,
                "rays with wavelength 0 nm (unknown) cannot go in a Zemax spectral source file "
                "(format 2 needs a wavelength per ray); use the flux-only format (.dat)",
            )

    def _write_rays(self, fh: BinaryIO, batch: RayBatch) -> None:
        write_float32_records(fh, batch, self.record_wavelength, table=self._packed_table(batch))
        if self.ray_format == FLUX_ONLY:
            self._flux_wl_sum += float(
                np.dot(batch.flux.astype(np.float64), batch.wavelength_nm.astype(np.float64))
            )

    def _after_close(self) -> None:
        if self.ray_format == FLUX_ONLY and (lost := self._lost_wavelengths()):
            warnings.warn(
                f"{self.path}: the Zemax flux-only format (0) keeps no per-ray wavelength; the "
                f"rays' {lost} became one header wavelength, their flux-weighted mean "
                f"{self.header_wavelength_um * 1000:.6g} nm. Write a .sdf file (spectral format "
                "2) to keep them",
                SpecsourceWarning,
                stacklevel=3,
            )


class ZemaxReader(RecordReader):
    """Read Zemax OpticStudio binary source files (format 0 or 2, any DimensionUnits)."""

    format_name = "zemax"

    def sniff(self, head: bytes, size: int) -> bool:
        """True when the file starts with int32 1010 or 8675309."""
        return len(head) >= 4 and int.from_bytes(head[:4], "little", signed=True) in IDENTIFIERS

    def _header(self, path: Path) -> dict[str, Any]:
        """Read and check the 208-byte header and the file size."""
        size = path.stat().st_size
        if size < HEADER_SIZE:
            raise RayFileError(
                path, f"file size {size} is smaller than the {HEADER_SIZE}-byte Zemax header"
            )
        with open(path, "rb") as fh:
            raw = fh.read(HEADER_SIZE)
        v = _HEADER.unpack(raw)
        identifier, n_rays = v[0], v[1]
        if identifier not in IDENTIFIERS:
            raise RayFileError(
                path,
                f"identifier {identifier} at offset 0; expected 1010 or 8675309 "
                "(a Zemax source file)",
            )
        ray_format, flux_type, dimension_units = v[24], v[25], v[10]
        if ray_format not in _RECORD_FLOATS:
            raise RayFileError(path, f"ray_format_type {ray_format} at offset 192; expected 0 or 2")
        if dimension_units not in _MM_PER_UNIT:
            raise RayFileError(
                path, f"DimensionUnits {dimension_units} at offset 136; expected 0 to 4"
            )
        record = 4 * _RECORD_FLOATS[ray_format]
        expected = HEADER_SIZE + n_rays * record
        if size != expected:
            raise RayFileError(
                path,
                f"file size {size} does not match {HEADER_SIZE} + {n_rays} × {record} bytes "
                f"= {expected} (NbrRays {n_rays}, ray format {ray_format}); "
                "truncated or not a Zemax source file",
            )
        return {
            "identifier": identifier,
            "nbr_rays": n_rays,
            "description": v[2].split(b"\0", 1)[0].decode("ascii", "replace").rstrip(),
            "source_flux": v[3],
            "ray_set_flux": v[4],
            "wavelength_um": v[5],
            "inclination_deg": (v[6], v[7]),
            "azimuth_deg": (v[8], v[9]),
            "dimension_units": dimension_units,
            "dimension_unit_name": _UNIT_NAMES[dimension_units],
            "location": v[11:14],
            "rotation_rad": v[14:17],
            "scale": v[17:20],
            "unused": v[20:24],
            "ray_format_type": ray_format,
            "flux_type": flux_type,
            "reserved": v[26:28],
            "record_bytes": record,
        }

    def _describe(self, header: dict[str, Any]) -> tuple[str, bool]:
        units = "photometric" if header["flux_type"] == 1 else "radiometric"
        return units, header["ray_format_type"] == SPECTRAL

    def _layout(self, header: dict[str, Any]) -> tuple[int, int, int]:
        return HEADER_SIZE, header["nbr_rays"], _RECORD_FLOATS[header["ray_format_type"]]

    def _rays(self, records: NDArray[np.float32], header: dict[str, Any]) -> RayBatch:
        """The rays, positions in mm, wavelengths in nm (format 0: the header's)."""
        if header["ray_format_type"] == SPECTRAL:
            wl = (records[:, 7].astype(np.float64) * 1000.0).astype(np.float32)
        else:
            wavelength_nm = np.float32(np.float64(np.float32(header["wavelength_um"])) * 1000.0)
            wl = np.full(len(records), wavelength_nm, np.float32)
        return rays_from_table(records, wl, mm_per_unit=_MM_PER_UNIT[header["dimension_units"]])


ZEMAX = register_format(
    FormatSpec.from_writer(
        ZemaxWriter,
        ZemaxReader(),
        bytes_per_ray=4 * _RECORD_FLOATS[SPECTRAL],
        description="Zemax OpticStudio binary source file (.sdf spectral, .dat flux only)",
    )
)

"""IES TM-25 ray files (``.tm25ray``; ANSI/IES TM-25-13 layout, version 2013).

Layout (``research/formats.md`` §3; all little-endian, float32 reals):

=====  =====  ==========  =======================================================
off    size   type        field (value specsource writes)
=====  =====  ==========  =======================================================
0      4      char[4]     file type ``TM25``
4      4      int32       version (2013)
8      4      int32       creation method (0 = simulation)
12     4      f32         total luminous flux Φv, lm (photometric files; else NaN)
16     4      f32         total radiant flux Φ, W (radiometric files; else NaN)
20     8      uint64      number of rays
28     28     char[28]    creation date and time, ISO 8601 ASCII, NUL-padded
56     4      int32       ray start position (0 = unknown)
60     4      int32       spectral data identifier: 2 = wavelength per ray,
                          1 = one wavelength for all rays
64     4      f32         single wavelength, nm (id 1; NaN for id 2)
68     8      2×f32       min and max wavelength of the rays, nm
76     12     3×int32     spectral tables, additional items, text bytes (0, 0, 0)
88     168    —           reserved (0)
256    32     8×int32     known-data flags: position, direction, radiant flux,
                          wavelength, luminous flux, Stokes, tristimulus,
                          spectrum index
288    36000  9×4000 B    description: nine UTF-32LE text fields of 1000 code
                          points, NUL-padded (see :data:`TEXT_FIELDS`)
=====  =====  ==========  =======================================================

Records follow at 36 288 (specsource writes no spectral tables, column labels or
additional text): ``x y z kx ky kz Φ λ_nm`` (id 2, 32 bytes) or ``x y z kx ky kz Φ``
(id 1, 28 bytes; Φ in W, or in lm for a photometric file), so the file size is
exactly ``36288 + rays × record``.

Which variant is written is decided when the writer is opened, from the
``wavelengths_nm`` hint: exactly one distinct wavelength gives the single-wavelength
variant (id 1), anything else (or no hint) a wavelength per ray (id 2).  TM-25 allows
a wavelength per ray with radiant flux only, so photometric rays need the
single-wavelength variant.

The reader takes any TM-25-13 file: it walks the spectral tables (each padded block
to a multiple of 32 bytes), the 512-byte column labels and the additional text to
find where the rays start, lays the record out from the flags, and checks
``start + rays × record == file size``.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable
from datetime import datetime
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np
from numpy.typing import NDArray

from specsource._version import __version__
from specsource.errors import OptionError, RayFileError
from specsource.formats._tm25_layout import (
    DATA_OFFSET,
    FIELD_BYTES,
    FILE_TYPE,
    FLAG_NAMES,
    FLAGS,
    HEADER,
    HEADER_SIZE,
    LABEL_BYTES,
    NAN,
    PER_RAY_WAVELENGTH,
    SINGLE_WAVELENGTH,
    TEXT_FIELD_CODE_POINTS,
    TEXT_FIELDS,
    VERSION,
    as_text,
    check_fixed_header,
    date_field,
    decode_utf32,
    distinct_wavelengths,
    metadata_defaults,
    text_field,
)
from specsource.formats.reader import RecordReader
from specsource.formats.records import rays_from_table, write_float32_records
from specsource.formats.registry import FormatSpec, register_format
from specsource.formats.writer import Metadata, RayWriter, Units
from specsource.rays import RayBatch

__all__ = [
    "DATA_OFFSET",
    "FILE_TYPE",
    "PER_RAY_WAVELENGTH",
    "SINGLE_WAVELENGTH",
    "TEXT_FIELDS",
    "TEXT_FIELD_CODE_POINTS",
    "TM25",
    "VERSION",
    "TM25Reader",
    "TM25Writer",
]


# --------------------------------------------------------------------------- writer


class TM25Writer(RayWriter):
    """Write an IES TM-25 ray file (version 2013).

    Parameters
    ----------
    path
        The file (``.tm25ray`` by convention).
    wavelengths_nm
        The wavelengths the rays will carry, if known before writing (a hint; the
        rays are not buffered to find out).  Exactly one distinct value selects the
        single-wavelength variant (spectral data identifier 1: the wavelength in the
        header, 7-column records; every ray must then have that wavelength).  None,
        empty or several values select a wavelength per ray (identifier 2, 8-column
        records; every ray needs a wavelength > 0) — valid even if all rays turn out
        to share one wavelength.
    light_source_name, manufacturer, model_creator, creator, software, camera, operating_conditions, additional_info, data_reference
        The nine UTF-32 description fields 4.7.3.1-9 (name of the light source,
        its manufacturer, creator of the source model, creator of the ray file,
        equipment / software, camera, operating conditions, additional
        information, data reference).  Text, a path, or — for any of them, meant
        for ``additional_info`` — a mapping or list written as compact JSON.  Each
        is truncated to :data:`TEXT_FIELD_CODE_POINTS` (1000) code points, so long
        JSON may be cut (the sidecar keeps it whole).  Defaults:
        ``light_source_name`` = ``description``; ``software`` =
        ``"specsource <version>"``; ``data_reference`` = ``metadata["image"]["path"]``
        and ``additional_info`` = ``metadata["options"]`` when ``metadata`` has
        them; the others empty.
    creation_date
        The header's creation date: a datetime (aware ones are written in UTC as
        ``YYYY-MM-DDThh:mm:ssZ``) or an ASCII string of at most 28 characters.  None
        takes ``SOURCE_DATE_EPOCH`` when that environment variable is set (for
        reproducible files), else the time the writer is opened.
    creation_method
        0 (simulation, default) or 1 (measurement).
    description
        Default for ``light_source_name``.
    units
        ``"radiometric"`` (W) or ``"photometric"`` (lm; the single-wavelength
        variant only).
    metadata
        Written to the JSON sidecar on close (see :class:`~specsource.formats.RayWriter`).
    protect
        Files the output must not be (see :class:`~specsource.formats.RayWriter`).

    Raises
    ------
    OptionError
        If photometric units are asked for with a wavelength per ray (TM-25 allows
        per-ray wavelengths with radiant flux only), or an option is invalid.
    RayFileError
        If the file cannot be created.
    """

    format_name = "tm25"
    suffixes = (".tm25ray",)
    float32_records = True

    @property
    def record_bytes(self) -> int:
        """32 bytes a ray with a wavelength per ray, 28 for the single-wavelength variant."""
        return 32 if self.spectral_id == PER_RAY_WAVELENGTH else 28

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        wavelengths_nm: Iterable[float] | None = None,
        light_source_name: object = None,
        manufacturer: object = None,
        model_creator: object = None,
        creator: object = None,
        software: object = None,
        camera: object = None,
        operating_conditions: object = None,
        additional_info: object = None,
        data_reference: object = None,
        creation_date: datetime | str | None = None,
        creation_method: int = 0,
        description: str = "",
        units: Units = "radiometric",
        metadata: Metadata | None = None,
        protect: Iterable[str | os.PathLike[str] | None] = (),
    ) -> None:
        hint = distinct_wavelengths(wavelengths_nm)
        self.wavelengths_hint_nm = hint
        self.single_wavelength_nm: float | None = hint[0] if hint and len(hint) == 1 else None
        self.spectral_id = (
            SINGLE_WAVELENGTH if self.single_wavelength_nm is not None else PER_RAY_WAVELENGTH
        )
        if units == "photometric" and self.spectral_id == PER_RAY_WAVELENGTH:
            raise OptionError(
                "--units",
                "photometric (lm) rays cannot go in a TM-25 file with a wavelength per ray "
                "(spectral data identifier 2 requires radiant flux); use --units radiometric, "
                "or one wavelength (the single-wavelength variant holds lumens)",
            )
        if isinstance(creation_method, bool) or creation_method not in (0, 1):
            raise OptionError(
                "creation_method",
                f"expected 0 (simulation) or 1 (measurement), got {creation_method!r}",
            )
        self.creation_method = int(creation_method)
        given = {
            "light_source_name": light_source_name,
            "manufacturer": manufacturer,
            "model_creator": model_creator,
            "creator": creator,
            "software": software,
            "camera": camera,
            "operating_conditions": operating_conditions,
            "additional_info": additional_info,
            "data_reference": data_reference,
        }
        defaults = {
            "light_source_name": description,
            "software": f"specsource {__version__}",
            **metadata_defaults(metadata),
        }
        #: The description fields as written (before truncation), by name.
        self.text_fields: dict[str, str] = {
            name: as_text(name, given[name] if given[name] is not None else defaults.get(name))
            for name in TEXT_FIELDS
        }
        self._description_block = b"".join(
            text_field(self.text_fields[name]) for name in TEXT_FIELDS
        )
        self._date = date_field("creation_date", creation_date)
        super().__init__(
            path, description=description, units=units, metadata=metadata, protect=protect
        )

    @property
    def creation_date(self) -> str:
        """The header's creation-date text."""
        return self._date.rstrip(b"\0").decode("ascii")

    def _header_bytes(self) -> bytes:
        total = float(np.float32(self.total_flux))
        photometric = self.units == "photometric"
        if self.single_wavelength_nm is not None:
            single = lo = hi = self.single_wavelength_nm
        else:
            single = NAN
            if self.n_rays:
                lo, hi = self._wl_min, self._wl_max
            elif self.wavelengths_hint_nm:
                lo, hi = self.wavelengths_hint_nm[0], self.wavelengths_hint_nm[-1]
            else:
                lo = hi = NAN
        header = HEADER.pack(
            FILE_TYPE,
            VERSION,
            self.creation_method,
            total if photometric else NAN,  # Φv, lm
            NAN if photometric else total,  # Φ, W
            self.n_rays,
            self._date,
            0,  # ray start position: unknown
            self.spectral_id,
            single,
            lo,
            hi,
            0,  # spectral tables
            0,  # additional items
            0,  # additional text bytes
        )
        flags = FLAGS.pack(
            1,  # position
            1,  # direction
            0 if photometric else 1,  # radiant flux
            1 if self.spectral_id == PER_RAY_WAVELENGTH else 0,  # wavelength
            1 if photometric else 0,  # luminous flux
            0,  # Stokes
            0,  # tristimulus
            0,  # spectrum index
        )
        return header + flags + self._description_block

    def _check_rays(self, batch: RayBatch) -> None:
        wl = batch.wavelength_nm
        if self.single_wavelength_nm is not None:
            wrong = wl != np.float32(self.single_wavelength_nm)
            if wrong.any():
                raise RayFileError(
                    self.path,
                    f"{int(wrong.sum())} rays have other wavelengths than the single wavelength "
                    f"{self.single_wavelength_nm:g} nm the file was opened for (e.g. "
                    f"{float(wl[np.argmax(wrong)]):g} nm); give every wavelength in "
                    "wavelengths_nm, or none, to write a wavelength per ray",
                )
        elif not self._min_wavelength_nm(batch) > 0:
            raise RayFileError(
                self.path,
                "rays with wavelength 0 nm (unknown) cannot go in a TM-25 file with a "
                "wavelength per ray; give the wavelength in wavelengths_nm for the "
                "single-wavelength variant",
            )

    @property
    def record_wavelength(self) -> Literal["nm"] | None:
        """``"nm"`` with a wavelength per ray, else None (7 fields)."""
        return "nm" if self.spectral_id == PER_RAY_WAVELENGTH else None

    def _write_rays(self, fh: BinaryIO, batch: RayBatch) -> None:
        write_float32_records(fh, batch, self.record_wavelength, table=self._packed_table(batch))


# --------------------------------------------------------------------------- reader


class TM25Reader(RecordReader):
    """Read IES TM-25-13 ray files (any flags, spectral tables, labels and text)."""

    format_name = "tm25"
    magic = FILE_TYPE

    def _header(self, path: Path) -> dict[str, Any]:
        """Read and check the header, the variable blocks and the file size."""
        size = path.stat().st_size
        if size < DATA_OFFSET:
            raise RayFileError(
                path,
                f"file size {size} is smaller than the {DATA_OFFSET}-byte TM-25 header "
                "(256-byte header, 32-byte flags, 36000-byte description); truncated file",
            )
        with open(path, "rb") as fh:
            raw = fh.read(DATA_OFFSET)
            v = HEADER.unpack_from(raw)
            flags = dict(zip(FLAG_NAMES, FLAGS.unpack_from(raw, HEADER_SIZE), strict=True))
            header = check_fixed_header(path, v, flags)
            header.update(
                {
                    name: decode_utf32(raw[offset : offset + FIELD_BYTES])
                    for name, offset in zip(
                        TEXT_FIELDS,
                        range(HEADER_SIZE + FLAGS.size, DATA_OFFSET, FIELD_BYTES),
                        strict=True,
                    )
                }
            )
            start = self._variable_blocks(path, fh, size, header)
        columns = self._columns(header, stokes=6)
        n_rays = header["n_rays"]
        expected = start + n_rays * 4 * len(columns)
        if size != expected and flags["stokes"]:
            short = self._columns(header, stokes=3)  # Boxler's reading of the Stokes flag
            if start + n_rays * 4 * len(short) == size:
                columns, expected = short, size
        if size != expected:
            raise RayFileError(
                path,
                f"file size {size} does not match {start} + {n_rays} × {4 * len(columns)} bytes "
                f"= {expected} (header: {n_rays} rays, {len(columns)} columns per ray); "
                "truncated or not a TM-25 ray file",
            )
        header["columns"] = tuple(columns)
        header["record_bytes"] = 4 * len(columns)
        header["data_offset"] = start
        return header

    @staticmethod
    def _variable_blocks(path: Path, fh: BinaryIO, size: int, header: dict[str, Any]) -> int:
        """Read the spectral tables, column labels and text; the offset of the rays."""
        offset = DATA_OFFSET
        tables: list[dict[str, NDArray[np.float32]]] = []
        for i in range(header["n_spectral_tables"]):
            if offset + 4 > size:
                raise RayFileError(
                    path,
                    f"spectral table {i + 1} of {header['n_spectral_tables']} at offset {offset} "
                    f"is past the end of the file ({size} bytes); truncated file",
                )
            fh.seek(offset)
            (n_pairs,) = struct.unpack("<i", fh.read(4))
            if n_pairs < 1 or offset + 4 + 8 * n_pairs > size:
                raise RayFileError(
                    path,
                    f"spectral table {i + 1} at offset {offset} has {n_pairs} entries; expected "
                    "at least 1 that fit in the file",
                )
            pairs = np.frombuffer(fh.read(8 * n_pairs), "<f4").reshape(n_pairs, 2)
            tables.append({"wavelength_nm": pairs[:, 0].copy(), "weight": pairs[:, 1].copy()})
            offset += 4 + 8 * n_pairs
        offset = DATA_OFFSET + -(-(offset - DATA_OFFSET) // 32) * 32  # padded to 32 bytes
        n_items, text_bytes = header["n_additional_items"], header["additional_text_bytes"]
        end = offset + LABEL_BYTES * n_items + text_bytes
        if end > size:
            raise RayFileError(
                path,
                f"file size {size} is smaller than the {end} bytes its header blocks need "
                f"({header['n_spectral_tables']} spectral tables, {n_items} column labels, "
                f"{text_bytes} text bytes) before any ray; truncated or not a TM-25 ray file",
            )
        fh.seek(offset)
        labels = [decode_utf32(fh.read(LABEL_BYTES)) for _ in range(n_items)]
        text = decode_utf32(fh.read(text_bytes)) if text_bytes else ""
        offset = end
        header["spectral_tables"] = tables
        header["column_labels"] = labels
        header["additional_text"] = text
        return offset

    @staticmethod
    def _columns(header: dict[str, Any], stokes: int) -> list[str]:
        """The record's column names in file order (the Stokes flag adds ``stokes`` columns)."""
        flags = header["flags"]
        columns = ["x", "y", "z", "kx", "ky", "kz"]
        if flags["radiant_flux"]:
            columns.append("radiant_flux")
        if flags["wavelength"]:
            columns.append("wavelength_nm")
        if flags["luminous_flux"]:
            columns.append("luminous_flux")
        if flags["stokes"]:
            polarisation = ["S1", "S2", "S3", "ellipse_x", "ellipse_y", "ellipse_z"]
            columns += polarisation[:stokes]
        if flags["tristimulus"]:
            columns += ["tristimulus_X", "tristimulus_Z"]
        if flags["spectrum_index"]:
            columns.append("spectrum_index")
        columns += header["column_labels"]
        return columns

    def _describe(self, header: dict[str, Any]) -> tuple[str, bool]:
        flags = header["flags"]
        units = "radiometric" if flags["radiant_flux"] else "photometric"
        return units, bool(flags["wavelength"])

    def _layout(self, header: dict[str, Any]) -> tuple[int, int, int]:
        return header["data_offset"], header["n_rays"], len(header["columns"])

    def _rays(self, records: NDArray[np.float32], header: dict[str, Any]) -> RayBatch:
        """The rays (the columns other than position, direction, flux and λ are not read)."""
        columns = list(header["columns"])
        flags = header["flags"]
        flux_col = columns.index("radiant_flux" if flags["radiant_flux"] else "luminous_flux")
        if flags["wavelength"]:
            wl = records[:, columns.index("wavelength_nm")]
        else:
            single = header["single_wavelength_nm"]
            constant = single if header["spectral_data_id"] == SINGLE_WAVELENGTH and single else 0
            wl = np.full(len(records), np.float32(constant))
        return rays_from_table(records, wl, flux_column=flux_col)


TM25 = register_format(
    FormatSpec.from_writer(
        TM25Writer,
        TM25Reader(),
        bytes_per_ray=32,  # a wavelength per ray; 28 for the single-wavelength variant
        description="IES TM-25-13 ray file (.tm25ray), wavelength per ray in nm (or one)",
    )
)

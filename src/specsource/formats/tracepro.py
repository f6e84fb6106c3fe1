"""TracePro text ray source files (``.txt``; TracePro also accepts ``.dat``).

specsource writes the 8-line header that Radiant ProSource / LED-vendor TracePro ray
files carry (``research/formats.md`` §1), then one ray per line::

    !! <description>
    # NbrRays Requested:            3,  NbrRays Generated:            3
    Angular Range PolarBeg:   0.0000, PolarEnd: 180.0000, AzimuthBeg:   0.0000, AzimuthEnd: 360.0000
    Rotation AboutX   0.0000, AboutY   0.0000, AboutZ   0.0000
    Translation X   0.0000, Y   0.0000, Z   0.0000
    Scale X   1.0000, Y   1.0000, Z   1.0000
    Conversion Factor From Meters 1000.0000
    X Pos Y Pos Z Pos X Vec Y Vec Z Vec Inc Flux Wavelength
      0.000000E+00  0.000000E+00  0.000000E+00  0.000000E+00  0.000000E+00  1.000000E+00  2.500000E-01  4.500000E-01

Columns: x y z (mm: the conversion factor from metres is 1000), l m n (unit
direction), flux (W or lm), wavelength (µm).  Numbers are ``% .6E`` fields of 13
characters, each preceded by a space; lines end in CR LF.  The ray counts on line 2
are space-padded to 12 digits so the header keeps its length when the counts are
patched at close.

.. warning::
   The 8th (wavelength) column is specsource's inference from public material, not a
   documented TracePro layout: Lambda Research's Bitmap Source Converter gives every
   ray a wavelength, and TracePro states wavelengths in µm.  Pass
   ``wavelength_column=False`` for the 7-column layout that third-party tools show.

The reader skips the header (``!!`` / ``#`` comment lines and any other non-numeric
line before the first ray), accepts 7 or 8 columns (7 → wavelength 0, unknown),
converts positions to mm with the header's conversion factor, and reads in chunks.
"""

from __future__ import annotations

import io
import re
from collections.abc import Iterator
from itertools import islice
from pathlib import Path
from typing import Any, BinaryIO, Final

import numpy as np
from numpy.typing import NDArray

from specsource.errors import RayFileError
from specsource.formats.numtext import E6_WIDTH, format_e6_lines, parse_e6_lines
from specsource.formats.reader import RayFileInfo, RayReader
from specsource.formats.records import (
    WavelengthColumnWriter,
    ascii_line,
    ray_tables,
    rays_from_table,
)
from specsource.formats.registry import FormatSpec, register_format
from specsource.rays import RayBatch

__all__ = ["COLUMN_TITLES", "TRACEPRO", "TraceProReader", "TraceProWriter"]

#: The column-title line (without the wavelength title of the 8-column layout).
COLUMN_TITLES: Final = "X Pos Y Pos Z Pos X Vec Y Vec Z Vec Inc Flux"
_COUNT_WIDTH: Final = 12
_MAX_RAYS: Final = 10**_COUNT_WIDTH - 1
_NEWLINE: Final = "\r\n"
_ENCODE_RAYS: Final = 1 << 16  # rays per formatted block (bounded scratch memory)
_PARSE_LINES: Final = 1 << 16  # most lines parsed at once by the reader
_MAX_HEADER_LINES: Final = 64
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


class TraceProWriter(WavelengthColumnWriter):
    """Write a TracePro text ray source file.

    Parameters
    ----------
    path
        The file (``.txt`` by convention).
    wavelength_column
        Write the 8th column, wavelength in µm (default).  The column is specsource's
        inference (see the module docstring); False writes 7 columns.
    description
        Text of the ``!!`` comment line (one line, ASCII).
    units
        ``"radiometric"`` (W) or ``"photometric"`` (lm); the file does not record
        which — TracePro's source-units setting decides.
    metadata
        Written to the JSON sidecar on close (see :class:`~specsource.formats.RayWriter`).
    protect
        Files the output must not be (see :class:`~specsource.formats.RayWriter`).
    """

    format_name = "tracepro"
    suffixes = (".txt",)
    wavelength_unit = "um"

    @property
    def record_bytes(self) -> int:
        """114 bytes a line with the wavelength column, 100 without (fixed-width fields)."""
        return (8 if self.wavelength_column else 7) * (1 + E6_WIDTH) + len(_NEWLINE)

    def _header_bytes(self) -> bytes:
        count = f"{self.n_rays:>{_COUNT_WIDTH}d}"
        titles = COLUMN_TITLES + (" Wavelength" if self.wavelength_column else "")
        lines = [
            "!! " + ascii_line(self.description or "specsource ray source"),
            f"# NbrRays Requested: {count},  NbrRays Generated: {count}",
            "Angular Range PolarBeg:   0.0000, PolarEnd: 180.0000, "
            "AzimuthBeg:   0.0000, AzimuthEnd: 360.0000",
            "Rotation AboutX   0.0000, AboutY   0.0000, AboutZ   0.0000",
            "Translation X   0.0000, Y   0.0000, Z   0.0000",
            "Scale X   1.0000, Y   1.0000, Z   1.0000",
            "Conversion Factor From Meters 1000.0000",
            titles,
        ]
        return "".join(line + _NEWLINE for line in lines).encode("ascii")

    def _check_rays(self, batch: RayBatch) -> None:
        if self.n_rays + len(batch) > _MAX_RAYS:
            raise RayFileError(self.path, f"more than {_MAX_RAYS} rays for one TracePro file")

    def _write_rays(self, fh: BinaryIO, batch: RayBatch) -> None:
        tables = ray_tables(batch, self.wavelength_field, block=_ENCODE_RAYS, dtype=np.float32)
        for table in tables:
            fh.write(format_e6_lines(table).data.cast("B"))


def _floats(pattern: str, line: str, count: int) -> tuple[float, ...] | None:
    found = re.findall(pattern + r"\s*:?\s*(" + _NUMBER + ")", line, flags=re.IGNORECASE)
    if len(found) != count:
        return None
    return tuple(float(v) for v in found)


def _parse_header_line(line: str, header: dict[str, Any]) -> None:
    """Pick the known fields out of one header line into ``header``."""
    stripped = line.strip()
    if stripped.startswith("!!"):
        header.setdefault("description", stripped[2:].strip())
        header.setdefault("comments", []).append(stripped)
        return
    if stripped.startswith("#"):
        header.setdefault("comments", []).append(stripped)
    if m := re.search(r"NbrRays\s+Requested\s*:\s*(\d+)", stripped, re.IGNORECASE):
        header["nbr_rays_requested"] = int(m.group(1))
    if m := re.search(r"NbrRays\s+Generated\s*:\s*(\d+)", stripped, re.IGNORECASE):
        header["nbr_rays_generated"] = int(m.group(1))
    lower = stripped.lower()
    if lower.startswith("angular range"):
        found = re.findall(r":\s*(" + _NUMBER + ")", stripped)
        if len(found) == 4:
            header["angular_range_deg"] = tuple(float(v) for v in found)
    elif lower.startswith("rotation"):
        if (values := _floats(r"About[XYZ]", stripped, 3)) is not None:
            header["rotation_deg"] = values
    elif lower.startswith("translation"):
        if (values := _floats(r"\b[XYZ]", stripped, 3)) is not None:
            header["translation"] = values
    elif lower.startswith("scale"):
        if (values := _floats(r"\b[XYZ]", stripped, 3)) is not None:
            header["scale"] = values
    elif lower.startswith("conversion factor from meters"):
        if m := re.search(r"meters\s*:?\s*(" + _NUMBER + ")", stripped, re.IGNORECASE):
            header["conversion_factor_from_meters"] = float(m.group(1))
    elif "pos" in lower and "vec" in lower:
        header["column_titles"] = stripped


def _numeric_tokens(line: bytes) -> int:
    """The number of numbers on a ray line, or 0 when it is not one (or is blank)."""
    tokens = line.split()
    try:
        for token in tokens:
            float(token)
    except ValueError:
        return 0
    return len(tokens)


def _count_mismatch(expected: int, found: int) -> str:
    return (
        f"header says {expected} rays (NbrRays Generated) but the file has {found} "
        "ray lines; truncated or edited file"
    )


def _check_text(path: Path, line: bytes, line_no: int) -> None:
    for column, byte in enumerate(line):
        if (byte < 0x20 and byte not in (0x09, 0x0A, 0x0D)) or byte == 0x7F:
            raise RayFileError(
                path,
                f"line {line_no} is not text (byte 0x{byte:02x} at column {column + 1}); "
                "expected a TracePro text ray file",
            )


class TraceProReader(RayReader):
    """Read TracePro text ray files (7 or 8 columns)."""

    format_name = "tracepro"

    def sniff(self, head: bytes, size: int) -> bool:
        """True when the first non-blank line starts with ``!!`` or ``#`` and looks like text."""
        text = head.lstrip(b"\xef\xbb\xbf").lstrip()
        if not (text.startswith(b"!!") or text.startswith(b"#")):
            return False
        first_line = text.split(b"\n", 1)[0]
        return all(b >= 0x20 or b in (0x09, 0x0D) for b in first_line)

    def _header(self, path: Path) -> tuple[dict[str, Any], int, int, int]:
        """Header fields, the byte offset and line number of the first ray line, and its
        number of columns (0 when the file has no ray lines)."""
        header: dict[str, Any] = {}
        with open(path, "rb") as fh:
            line_no = 0
            while True:
                offset = fh.tell()
                line = fh.readline()
                if not line:
                    return header, offset, line_no + 1, 0
                line_no += 1
                _check_text(path, line, line_no)
                if line_no == 1:
                    line = line.removeprefix(b"\xef\xbb\xbf")
                if not line.strip():
                    continue
                n_numbers = _numeric_tokens(line)
                if n_numbers in (7, 8):
                    return header, offset, line_no, n_numbers
                if n_numbers:
                    raise RayFileError(
                        path,
                        f"line {line_no} has {n_numbers} numbers; expected 7 (x y z l m n flux) "
                        "or 8 (… wavelength_µm) per ray",
                    )
                if line_no > _MAX_HEADER_LINES:
                    raise RayFileError(
                        path,
                        f"no ray line in the first {_MAX_HEADER_LINES} lines; expected a "
                        "TracePro text ray file",
                    )
                _parse_header_line(line.decode("latin-1"), header)

    @staticmethod
    def _fixed_width_fits(path: Path, offset: int, n_rays: int) -> bool:
        """Whether the file is exactly ``n_rays`` lines as long as its first ray line."""
        with open(path, "rb") as fh:
            fh.seek(offset)
            first = fh.readline()
        return path.stat().st_size == offset + n_rays * len(first) and (
            n_rays == 0 or first.endswith(b"\n")
        )

    def _count_lines(self, path: Path, offset: int) -> int:
        with open(path, "rb") as fh:
            fh.seek(offset)
            return sum(1 for line in fh if line.strip())

    def probe(self, path: Path) -> RayFileInfo:
        """Read the header and check the ray count (``NbrRays Generated``) against the file.

        Fixed-width files (specsource's) are checked from the file size alone; others
        have their ray lines counted.  A file without the count has its lines counted.
        """
        header, offset, _, n_cols = self._header(path)
        n_rays = header.get("nbr_rays_generated")
        if n_rays is None:
            n_rays = self._count_lines(path, offset) if n_cols else 0
        elif not self._fixed_width_fits(path, offset, n_rays):
            found = self._count_lines(path, offset) if n_cols else 0
            if found != n_rays:
                raise RayFileError(path, _count_mismatch(n_rays, found))
        header["columns"] = n_cols
        return RayFileInfo(
            path=path,
            format=self.format_name,
            n_rays=n_rays,
            header=header,
            units="unknown",
            has_wavelengths=n_cols == 8,
        )

    def iter_chunks(self, path: Path, chunk_rays: int) -> Iterator[RayBatch]:
        """Check the header, then parse the ray lines in chunks."""
        header, offset, line_no, n_cols = self._header(path)
        factor = header.get("conversion_factor_from_meters", 1000.0)
        if not factor > 0:
            raise RayFileError(
                path, f"Conversion Factor From Meters is {factor!r}; expected a positive number"
            )
        return self._chunks(path, header, offset, line_no, n_cols, chunk_rays)

    def _chunks(
        self,
        path: Path,
        header: dict[str, Any],
        offset: int,
        line_no: int,
        n_cols: int,
        chunk_rays: int,
    ) -> Iterator[RayBatch]:
        expected = header.get("nbr_rays_generated")
        mm_per_unit = 1000.0 / header.get("conversion_factor_from_meters", 1000.0)
        n_read = 0
        if n_cols:
            pending: list[NDArray[np.float64]] = []
            n_pending = 0
            with open(path, "rb") as fh:
                fh.seek(offset)
                while lines := list(islice(fh, min(chunk_rays, _PARSE_LINES))):
                    table = self._parse(path, lines, line_no, n_cols)
                    line_no += len(lines)
                    n_read += len(table)
                    pending.append(table)
                    n_pending += len(table)
                    while n_pending >= chunk_rays:
                        joined = np.concatenate(pending) if len(pending) > 1 else pending[0]
                        yield self._batch(joined[:chunk_rays], n_cols, mm_per_unit)
                        pending = [joined[chunk_rays:]]
                        n_pending -= chunk_rays
            if n_pending:
                yield self._batch(np.concatenate(pending), n_cols, mm_per_unit)
        if expected is not None and n_read != expected:
            raise RayFileError(path, _count_mismatch(expected, n_read))

    @staticmethod
    def _parse(
        path: Path, lines: list[bytes], first_line_no: int, n_cols: int
    ) -> NDArray[np.float64]:
        data = b"".join(lines)
        if not data.strip():
            return np.zeros((0, n_cols))
        if (table := parse_e6_lines(data, n_cols)) is not None:  # specsource's own layout
            return table
        try:
            table = np.loadtxt(io.BytesIO(data), dtype=np.float64, ndmin=2, comments=None)
        except ValueError:
            table = None
        if table is not None and table.shape[1] == n_cols:
            return table
        for i, line in enumerate(lines):
            if line.strip() and (n_numbers := _numeric_tokens(line)) != n_cols:
                _check_text(path, line, first_line_no + i)
                found = f"{n_numbers} numbers" if n_numbers else "a line that is not numbers"
                raise RayFileError(
                    path,
                    f"line {first_line_no + i} has {found}; expected {n_cols} numbers per ray "
                    "like the first ray line (truncated or edited file?)",
                )
        raise RayFileError(  # pragma: no cover - loadtxt and the line check disagree
            path, f"cannot parse lines {first_line_no}-{first_line_no + len(lines) - 1}"
        )

    @staticmethod
    def _batch(table: NDArray[np.float64], n_cols: int, mm_per_unit: float) -> RayBatch:
        wl = table[:, 7] * 1000.0 if n_cols == 8 else np.zeros(len(table))
        return rays_from_table(table, wl, mm_per_unit=mm_per_unit)


TRACEPRO = register_format(
    FormatSpec.from_writer(
        TraceProWriter,
        TraceProReader(),
        # An estimate for text: exact for specsource's 8 fixed-width columns (8 × 14
        # characters + CR LF), 100 with 7 columns; other tools' TracePro text varies.
        bytes_per_ray=8 * (1 + E6_WIDTH) + len(_NEWLINE),
        description="TracePro text ray source file (.txt), wavelength column in µm",
    )
)

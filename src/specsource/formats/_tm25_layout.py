"""The TM-25 file layout (internal): header constants, field codecs, header checks.

Used by :mod:`specsource.formats.tm25`, which documents the layout and re-exports the
public constants.
"""

from __future__ import annotations

import json
import math
import os
import struct
from collections.abc import Iterable, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Final

import numpy as np

from specsource.errors import OptionError, RayFileError
from specsource.formats.sidecar import json_default

__all__ = [
    "DATA_OFFSET",
    "DATE_BYTES",
    "FIELD_BYTES",
    "FILE_TYPE",
    "FLAGS",
    "FLAG_NAMES",
    "HEADER",
    "HEADER_SIZE",
    "LABEL_BYTES",
    "NAN",
    "PER_RAY_WAVELENGTH",
    "SINGLE_WAVELENGTH",
    "TEXT_FIELDS",
    "TEXT_FIELD_CODE_POINTS",
    "VERSION",
    "as_text",
    "check_fixed_header",
    "date_field",
    "decode_utf32",
    "distinct_wavelengths",
    "f32_or_none",
    "metadata_defaults",
    "text_field",
]

#: Each description field holds at most this many code points (4000 bytes of UTF-32).
TEXT_FIELD_CODE_POINTS: Final = 1000
#: Bytes of one description field.
FIELD_BYTES: Final = 4 * TEXT_FIELD_CODE_POINTS
#: Bytes of the creation-date field.
DATE_BYTES: Final = 28

#: The first four bytes of every TM-25 file.
FILE_TYPE: Final = b"TM25"
#: The file version specsource writes and reads (TM-25-13).
VERSION: Final = 2013
#: Spectral data identifier: one wavelength (header) for all rays.
SINGLE_WAVELENGTH: Final = 1
#: Spectral data identifier: a wavelength column, nm, in every record.
PER_RAY_WAVELENGTH: Final = 2
#: The nine UTF-32 description fields (4.7.3.1-9), in file order, by their keyword names.
TEXT_FIELDS: Final = (
    "light_source_name",
    "manufacturer",
    "model_creator",
    "creator",
    "software",
    "camera",
    "operating_conditions",
    "additional_info",
    "data_reference",
)

HEADER = struct.Struct("<4s2i2fQ28s2i3f3i168x")
FLAGS = struct.Struct("<8i")
HEADER_SIZE: Final = 256
#: Offset of the first variable block (and of the rays in specsource's files).
DATA_OFFSET: Final = HEADER_SIZE + FLAGS.size + len(TEXT_FIELDS) * FIELD_BYTES
assert HEADER.size == HEADER_SIZE and DATA_OFFSET == 36288
LABEL_BYTES: Final = 512
FLAG_NAMES: Final = (
    "position",
    "direction",
    "radiant_flux",
    "wavelength",
    "luminous_flux",
    "stokes",
    "tristimulus",
    "spectrum_index",
)
NAN: Final = float("nan")


def text_field(text: str) -> bytes:
    """UTF-32LE, at most 1000 code points, NUL-padded to 4000 bytes.

    NUL characters (the field terminator) are dropped and lone surrogates (which
    UTF-32 cannot hold) become U+FFFD.
    """
    clean = "".join("\ufffd" if 0xD800 <= ord(c) <= 0xDFFF else c for c in text if c != "\0")
    return clean[:TEXT_FIELD_CODE_POINTS].encode("utf-32-le").ljust(FIELD_BYTES, b"\0")


def decode_utf32(raw: bytes) -> str:
    """A NUL-terminated (or full) UTF-32LE field; undecodable code points become U+FFFD."""
    units = np.frombuffer(raw[: len(raw) // 4 * 4], "<u4")
    end = np.flatnonzero(units == 0)
    stop = int(end[0]) if len(end) else len(units)
    return raw[: 4 * stop].decode("utf-32-le", errors="replace")


def as_text(option: str, value: object) -> str:
    """A description field's text: str, path, or (compact JSON of) a mapping or list."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, Mapping | list | tuple):
        try:
            return json.dumps(value, separators=(",", ":"), default=json_default, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise OptionError(option, f"cannot be written as JSON: {exc}") from exc
    raise OptionError(option, f"expected text, got {type(value).__name__}")


def metadata_defaults(metadata: object) -> dict[str, Any]:
    """Description fields taken from a convert()-style sidecar payload, when present.

    A payload given as a function (evaluated at close) gives none.
    """
    if not metadata or not isinstance(metadata, Mapping):
        return {}
    out: dict[str, Any] = {}
    image = metadata.get("image")
    if isinstance(image, Mapping) and image.get("path") is not None:
        out["data_reference"] = image["path"]
    elif isinstance(image, str | os.PathLike):
        out["data_reference"] = image
    if metadata.get("options") is not None:
        out["additional_info"] = metadata["options"]
    return out


def date_field(option: str, value: datetime | str | None) -> bytes:
    """The 28-byte creation-date field: ISO 8601 ASCII, NUL-padded."""
    if value is None:
        epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
        value = datetime.fromtimestamp(int(epoch), UTC) if epoch.isdigit() else datetime.now(UTC)
    if isinstance(value, datetime):
        if value.tzinfo is not None:
            value = value.astimezone(UTC)
            text = value.strftime("%Y-%m-%dT%H:%M:%SZ")
        else:
            text = value.strftime("%Y-%m-%dT%H:%M:%S")
    elif isinstance(value, str):
        text = value
    else:
        raise OptionError(
            option, f"expected a datetime or an ISO 8601 string, got {type(value).__name__}"
        )
    if len(text) > DATE_BYTES or not all(" " <= c <= "~" for c in text):
        raise OptionError(
            option,
            f"{text!r} is not an ASCII date of at most {DATE_BYTES} characters "
            "(e.g. '2025-01-01T12:00:00Z')",
        )
    return text.encode("ascii").ljust(DATE_BYTES, b"\0")


def distinct_wavelengths(values: Iterable[float] | None) -> tuple[float, ...] | None:
    """The hint's distinct float32 wavelengths, sorted; None when there is no hint."""
    if values is None:
        return None
    try:
        arr = np.asarray(list(values), np.float64).ravel()
    except (TypeError, ValueError) as exc:
        raise OptionError("wavelengths_nm", f"expected numbers (nm): {exc}") from exc
    if not (np.isfinite(arr) & (arr > 0)).all():
        raise OptionError(
            "wavelengths_nm", f"expected finite wavelengths > 0 nm, got {arr.tolist()}"
        )
    if len(arr) == 0:
        return None
    return tuple(float(w) for w in np.unique(arr.astype(np.float32)))


def f32_or_none(value: float) -> float | None:
    """A header real, with the NaN "unknown" sentinel as None."""
    return None if math.isnan(value) else value


def check_fixed_header(path: Path, v: tuple[Any, ...], flags: dict[str, int]) -> dict[str, Any]:
    """Check the 256-byte header and the flags; the header fields by name."""
    (magic, version, method, phi_v, phi, n_rays, date, start_pos, spectral_id,
     single, lo, hi, n_tables, n_items, text_bytes) = v  # fmt: skip
    if magic != FILE_TYPE:
        raise RayFileError(
            path, f"file type {magic!r} at offset 0; expected b'TM25' (an IES TM-25 ray file)"
        )
    if version != VERSION:
        raise RayFileError(
            path,
            f"version {version} at offset 4; expected 2013 (the TM-25-13 layout, the "
            "only one documented)",
        )
    for offset, name in zip(range(256, 288, 4), FLAG_NAMES, strict=True):
        if flags[name] not in (0, 1):
            raise RayFileError(
                path, f"{name} flag {flags[name]} at offset {offset}; expected 0 or 1"
            )
    if not (flags["position"] and flags["direction"]):
        raise RayFileError(
            path,
            f"position and direction flags (offsets 256, 260) are {flags['position']}, "
            f"{flags['direction']}; expected 1, 1 (every TM-25 ray has both)",
        )
    if not (flags["radiant_flux"] or flags["luminous_flux"]):
        raise RayFileError(
            path,
            "neither the radiant nor the luminous flux flag (offsets 264, 272) is set; "
            "expected at least one",
        )
    if spectral_id not in range(5):
        raise RayFileError(
            path, f"spectral data identifier {spectral_id} at offset 60; expected 0 to 4"
        )
    if spectral_id == SINGLE_WAVELENGTH and not single > 0:
        raise RayFileError(
            path,
            f"single wavelength {single} nm at offset 64; expected > 0 with spectral data "
            "identifier 1",
        )
    if spectral_id == PER_RAY_WAVELENGTH and not flags["wavelength"]:
        raise RayFileError(
            path,
            "spectral data identifier 2 (wavelength per ray) but the wavelength flag "
            "(offset 268) is 0",
        )
    if spectral_id in (3, 4) and n_tables < 1:
        raise RayFileError(
            path,
            f"spectral data identifier {spectral_id} needs spectral tables, but their "
            f"number (offset 76) is {n_tables}",
        )
    for offset, what, count in ((76, "spectral tables", n_tables),
                                (80, "additional items", n_items),
                                (84, "additional text bytes", text_bytes)):  # fmt: skip
        if count < 0:
            raise RayFileError(path, f"{what} {count} at offset {offset}; expected >= 0")
    return {
        "file_type": magic.decode("ascii"),
        "version": version,
        "creation_method": method,
        "luminous_flux_lm": f32_or_none(phi_v),
        "radiant_flux_w": f32_or_none(phi),
        "n_rays": n_rays,
        "creation_date": date.split(b"\0", 1)[0].decode("ascii", "replace"),
        "ray_start_position": start_pos,
        "spectral_data_id": spectral_id,
        "single_wavelength_nm": f32_or_none(single),
        "min_wavelength_nm": f32_or_none(lo),
        "max_wavelength_nm": f32_or_none(hi),
        "n_spectral_tables": n_tables,
        "n_additional_items": n_items,
        "additional_text_bytes": text_bytes,
        "flags": flags,
    }

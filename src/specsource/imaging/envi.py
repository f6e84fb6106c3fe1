"""ENVI hyperspectral cubes (``.hdr`` + data file) to a :class:`SpectralCube`.

The header is read with Spectral Python (``spectral.envi``, the optional extra
``specsource[envi]``), which also finds the data file beside it (``cube.hdr`` →
``cube``, ``cube.img``, ``cube.dat``, ``cube.raw``...).  The data are read here, strip by
strip, with the header's data type, byte order, header offset and interleave (BSQ, BIL, BIP; any
case: Spectral Python reads ``interleave = Bil`` as BSQ), so that a strip of rows is read
without the rest (``research/spectral_images.md`` §2).  Applied once, per strip:
``bbl`` (bad bands dropped), ``data gain values`` / ``data offset values``,
``data ignore value`` (→ NaN), ``reflectance scale factor`` (divided out) and the
radiance units' factor to W·m⁻²·sr⁻¹·nm⁻¹.

ENVI has no standard key for radiometric units: a cube is reflectance when it has a
``reflectance scale factor``, radiance in the units of a ``data units`` (or
``radiance units``) key, and otherwise refused unless ``--spectral-units`` says.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.errors import ImageError, OptionError
from specsource.imaging._checks import check_size
from specsource.imaging.image import Image
from specsource.imaging.spectral import (
    _LENGTH_WORDS,
    SPECTRAL_UNITS_EXAMPLES,
    SpectralCube,
    SpectralUnits,
    parse_spectral_units,
    strip_rows_for,
    wavelength_to_nm,
)

__all__ = ["envi_header_for", "read_envi"]

#: Suffixes of ENVI data files whose header sits beside them.
DATA_SUFFIXES = (".img", ".dat", ".raw", ".bin", ".bsq", ".bil", ".bip", ".sli", ".hyspex", "")

_REQUIRED = ("samples", "lines", "bands", "data type", "interleave", "byte order")
_UNITS_KEYS = ("data units", "radiance units", "units")
_INSTALL = "reading ENVI cubes needs Spectral Python: pip install 'specsource[envi]'"


def envi_header_for(p: str, head: bytes) -> str | None:
    """The ENVI header of ``p``: ``p`` itself when it starts with ``ENVI``, or a header beside it.

    A data file (``cube.img``, ``cube.raw``, ``cube``...) has its header at ``cube.img.hdr``
    or ``cube.hdr``.  None when ``p`` is not part of an ENVI cube.
    """
    if head[:4] == b"ENVI":
        return p
    stem, suffix = os.path.splitext(p)
    if suffix.lower() not in DATA_SUFFIXES:
        return None
    for candidate in (p + ".hdr", p + ".HDR", stem + ".hdr", stem + ".HDR"):
        if candidate != p and os.path.isfile(candidate):
            try:
                with open(candidate, "rb") as f:
                    if f.read(4) == b"ENVI":
                        return candidate
            except OSError:
                continue
    return None


def _floats(p: str, h: dict[str, Any], key: str, n: int) -> npt.NDArray[np.float64] | None:
    if key not in h:
        return None
    raw = h[key]
    values = raw if isinstance(raw, list) else str(raw).replace(",", " ").split()
    try:
        arr = np.array([float(v) for v in values], dtype=np.float64)
    except ValueError:
        raise ImageError(p, f"ENVI header: {key!r} is not a list of numbers") from None
    if arr.size == 1 and n > 1 and key.startswith("data "):
        arr = np.full(n, arr[0])
    if arr.size != n:
        raise ImageError(p, f"ENVI header: {key!r} has {arr.size} values; expected {n} (bands)")
    return arr


def _int(p: str, h: dict[str, Any], key: str) -> int:
    try:
        return int(str(h[key]).strip())
    except ValueError:
        raise ImageError(p, f"ENVI header: {key} = {h[key]!r}; expected an integer") from None


def _wavelengths(p: str, h: dict[str, Any], n: int, notes: list[str]) -> tuple[Any, float | None]:
    """(wavelengths in nm, factor nm per unit of ``fwhm`` or None)."""
    wl = _floats(p, h, "wavelength", n)
    if wl is None:
        raise ImageError(
            p, "ENVI header has no 'wavelength' list; expected one wavelength per band"
        )
    unit = str(h.get("wavelength units", "")).strip()
    if unit.casefold() == "index":
        raise ImageError(
            p, "ENVI header: wavelength units 'Index' (band numbers); expected wavelengths"
        )
    if not unit or unit.casefold() == "unknown":
        guess = "um" if 0 < wl.max() < 30 else "nm"
        notes.append(
            f"wavelength units not stated: values {wl.min():g}-{wl.max():g} read as {guess}"
        )
        unit = guess
    try:
        nm = wavelength_to_nm(wl, unit)
    except ValueError as exc:
        raise ImageError(p, f"ENVI header: {exc}") from None
    key = unit.casefold().replace(" ", "")
    per = _LENGTH_WORDS.get(key)
    return nm, per


def _units(p: str, h: dict[str, Any], option: str | None) -> tuple[SpectralUnits, str, float]:
    """(units, where from, reflectance scale factor to divide by)."""
    rsf = 1.0
    if "reflectance scale factor" in h:
        try:
            rsf = float(str(h["reflectance scale factor"]).strip())
        except ValueError:
            raise ImageError(p, "ENVI header: 'reflectance scale factor' is not a number") from None
        if not np.isfinite(rsf) or rsf == 0:
            raise ImageError(p, f"ENVI header: reflectance scale factor {rsf:g}; expected non-zero")
    if option is not None:
        units = parse_spectral_units(option)
        return units, "option", rsf if units.quantity == "reflectance" else 1.0
    if "reflectance scale factor" in h:
        return SpectralUnits("reflectance", 1.0, "reflectance"), "file", rsf
    for key in _UNITS_KEYS:
        if key in h:
            text = str(h[key]).strip()
            try:
                return parse_spectral_units(text), "file", 1.0
            except OptionError:
                raise ImageError(
                    p,
                    f"ENVI header: {key} = {text!r} not understood; give --spectral-units, "
                    f"e.g. {SPECTRAL_UNITS_EXAMPLES}",
                ) from None
    raise ImageError(
        p,
        "the cube does not state its units (no 'reflectance scale factor' or 'data units' "
        f"in the header); give --spectral-units, e.g. {SPECTRAL_UNITS_EXAMPLES}",
    )


class _EnviRows:
    """Rows of an ENVI data file as ``(rows, W, K)`` float32, bands selected and scaled.

    A strip is read with positioned reads (one per strip for BIL and BIP, one per band for
    BSQ) rather than through a memory map, so that the process holds the strip and no
    more: mapped file pages would count in its resident memory.
    """

    def __init__(
        self,
        path: str,
        data: str,
        dtype: np.dtype[Any],
        offset: int,
        interleave: str,
        shape: tuple[int, int, int],
        bands: npt.NDArray[np.intp],
        gain: npt.NDArray[np.float32] | None,
        add: npt.NDArray[np.float32] | None,
        ignore: float | None,
        divide: float,
    ) -> None:
        self.path, self.data, self.dtype, self.offset = path, data, dtype, offset
        self.interleave, self.shape = interleave, shape
        self.bands, self.gain, self.add, self.ignore, self.divide = bands, gain, add, ignore, divide

    def _fetch(self, f: Any, first: int, count: int) -> npt.NDArray[Any]:
        """``count`` samples from sample index ``first`` of the data."""
        f.seek(self.offset + first * self.dtype.itemsize)
        raw = np.fromfile(f, dtype=self.dtype, count=count)
        if raw.size != count:
            raise ImageError(self.path, f"ENVI data file {os.path.basename(self.data)} ended early")
        return raw

    def read(self, start: int, stop: int) -> npt.NDArray[np.float32]:
        h, w, b = self.shape
        rows = stop - start
        out = np.empty((rows, w, self.bands.size), dtype=np.float32)
        every = self.bands.size == b and bool(np.all(self.bands == np.arange(b)))
        with open(self.data, "rb") as f:
            if self.interleave == "bsq":
                for j, band in enumerate(self.bands):
                    plane = self._fetch(f, (int(band) * h + start) * w, rows * w)
                    out[..., j] = plane.reshape(rows, w)
                    self._apply(out[..., j], plane.reshape(rows, w), j)
                return out
            raw = self._fetch(f, start * w * b, rows * w * b)
        if self.interleave == "bil":
            cube = raw.reshape(rows, b, w).transpose(0, 2, 1)
        else:
            cube = raw.reshape(rows, w, b)
        cube = cube if every else cube[:, :, self.bands]
        out[...] = cube
        self._apply(out, cube, None)
        return out

    def _apply(self, v: npt.NDArray[np.float32], raw: npt.NDArray[Any], band: int | None) -> None:
        """Apply gain, offset, ignore value and scale factor to ``v`` (from ``raw``) in place."""
        pick = slice(None) if band is None else band
        if self.gain is not None:
            v *= self.gain[pick]
        if self.add is not None:
            v += self.add[pick]
        if self.ignore is not None:
            v[raw == self.ignore] = np.nan
        if self.divide != 1.0:
            v /= np.float32(self.divide)


def read_envi(
    p: str,
    header: str,
    *,
    spectral_units: str | None = None,
    max_pixels: int,
    frame: int | None = None,
    layer: str | None = None,
    ignore_spectra: bool = False,
) -> Image:
    """Open an ENVI cube: an :class:`Image` without pixels whose ``spectral`` is the cube.

    Parameters
    ----------
    p
        The file given (the header, or the data file).
    header
        Its header (:func:`envi_header_for`).
    spectral_units
        ``--spectral-units``: the radiometric units (or ``"reflectance"``), which override
        the header's.
    max_pixels
        Pixel budget (lines x samples).
    frame, layer, ignore_spectra
        As :func:`~specsource.imaging.decode.read_image`; an ENVI cube has one frame and
        one layer, and no RGB (``None``, ``None``, ``False``: anything else is refused).

    Returns
    -------
    Image
        ``format="envi"``, ``pixels`` of shape ``(H, W, 0)`` (no RGB), ``spectral`` the
        :class:`~specsource.imaging.spectral.SpectralCube` (values read on demand).

    Raises
    ------
    ImageError
        Spectral Python missing; a header that lacks a required key or the wavelengths;
        unknown units without ``spectral_units``; no data file; a data file shorter than
        the header says (truncated).
    OptionError
        ``spectral_units`` not understood; ``layer`` or ``ignore_spectra`` given.
    """
    if layer is not None:
        raise OptionError(
            "--layer", f"{p} is an ENVI cube, with one layer; --layer applies to OpenEXR files"
        )
    if ignore_spectra:
        raise OptionError(
            "--ignore-spectra", f"{p} is an ENVI cube: it has no RGB channels to fall back on"
        )
    if frame:
        raise ImageError(p, f"frame {frame} requested but an ENVI cube has 1 frame (0)")
    try:
        from spectral.io import envi
    except ImportError:
        raise ImageError(p, _INSTALL) from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            h = envi.read_envi_header(header)
        except Exception as exc:  # spectral raises its own types and plain ones
            raise ImageError(header, f"not a readable ENVI header: {exc}") from None
    missing = [k for k in _REQUIRED if k not in h]
    if missing:
        raise ImageError(
            header,
            f"ENVI header lacks {', '.join(repr(k) for k in missing)}; expected samples, lines, "
            "bands, data type, interleave and byte order",
        )
    w, height, nb = (_int(header, h, k) for k in ("samples", "lines", "bands"))
    if w < 1 or height < 1 or nb < 1:
        raise ImageError(header, f"ENVI header: {w} samples, {height} lines, {nb} bands")
    check_size(p, w, height, 1, 1, max_pixels=max_pixels, max_bytes=1 << 62)
    interleave = str(h["interleave"]).strip().casefold()
    if interleave not in ("bsq", "bil", "bip"):
        raise ImageError(header, f"ENVI interleave {h['interleave']!r}; expected bsq, bil or bip")
    code = str(h["data type"]).strip()
    if code not in envi.envi_to_dtype or code in ("6", "9"):
        raise ImageError(
            header, f"ENVI data type {code}; expected 1, 2, 3, 4, 5, 12, 13, 14 or 15 (not complex)"
        )
    order = str(h["byte order"]).strip()
    if order not in ("0", "1"):
        raise ImageError(
            header, f"ENVI byte order {order!r}; expected 0 (little) or 1 (big endian)"
        )
    dtype = np.dtype(envi.envi_to_dtype[code]).newbyteorder("<" if order == "0" else ">")
    offset = _int(header, h, "header offset") if "header offset" in h else 0

    data = None if p == header else p
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            data = envi.open(header, image=data).filename
        except envi.EnviDataFileNotFoundError:
            raise ImageError(
                header,
                "no ENVI data file beside the header; expected the header's name "
                "without .hdr, or with .img, .dat, .raw, .bin or the interleave",
            ) from None
        except Exception:  # what spectral refuses beyond this, we check ourselves
            if data is None:
                data = _find_data(header, interleave)
    assert data is not None
    need = offset + w * height * nb * dtype.itemsize
    size = os.path.getsize(data)
    if size < need:
        raise ImageError(
            p,
            f"ENVI data file {os.path.basename(data)} is truncated: {size} bytes, expected "
            f"{need} ({height} lines x {w} samples x {nb} bands of {dtype.name}"
            f"{f' after a {offset}-byte header' if offset else ''})",
        )

    notes: list[str] = []
    wl, per_nm = _wavelengths(header, h, nb, notes)
    bands = np.arange(nb)
    if "bbl" in h:
        good = _floats(header, h, "bbl", nb)
        assert good is not None
        bands = np.flatnonzero(good != 0)
        if bands.size == 0:
            raise ImageError(header, "ENVI bad-band list (bbl) marks every band bad")
        if bands.size < nb:
            notes.append(f"{nb - bands.size} bands marked bad (bbl) dropped")
    order_idx = bands[np.argsort(wl[bands], kind="stable")]
    wl_sorted = wl[order_idx]
    if wl_sorted.size > 1 and np.any(np.diff(wl_sorted) <= 0):
        raise ImageError(header, "ENVI wavelengths repeat; expected one band per wavelength")
    units, source, rsf = _units(header, h, spectral_units)
    gain = _floats(header, h, "data gain values", nb)
    add = _floats(header, h, "data offset values", nb)
    ignore = None
    if "data ignore value" in h:
        try:
            ignore = float(str(h["data ignore value"]).strip())
        except ValueError:
            raise ImageError(header, "ENVI header: 'data ignore value' is not a number") from None
        notes.append(f"samples equal to the data ignore value {ignore:g} read as NaN")
    if gain is not None or add is not None:
        notes.append("data gain/offset values applied")
    fwhm = _floats(header, h, "fwhm", nb)
    reader = _EnviRows(
        p, data, dtype, offset, interleave, (height, w, nb), order_idx,
        None if gain is None else gain[order_idx].astype(np.float32),
        None if add is None else add[order_idx].astype(np.float32),
        ignore, rsf,
    )  # fmt: skip
    names = h.get("band names")
    band_names = (
        tuple(str(names[i]) for i in order_idx)
        if isinstance(names, list) and len(names) == nb
        else tuple(f"band {i + 1}" for i in order_idx)
    )
    cube = SpectralCube(
        path=p,
        layout="envi",
        component="",
        quantity=units.quantity,
        wavelengths_nm=wl_sorted,
        height=height,
        width=w,
        units=units.text,
        scale=units.scale,
        reader=reader,
        strip_rows=strip_rows_for(w, height, int(order_idx.size)),
        units_source=source,
        components=("",),
        channel_names=band_names,
        fwhm_nm=None if fwhm is None or per_nm is None else fwhm[order_idx] * per_nm,
        stored_type=dtype.name,
        notes=tuple(notes),
    )
    metadata: dict[str, Any] = {
        "envi:header": header,
        "envi:data_file": data,
        "envi:interleave": interleave,
        "envi:data_type": int(code),
        "envi:byte_order": int(order),
    }
    if "description" in h:
        metadata["envi:description"] = " ".join(str(h["description"]).split())
    return Image(
        path=p,
        format="envi",
        pixels=np.zeros((height, w, 0), dtype=np.float32),
        channel_names=(),
        bit_depth=dtype.itemsize * 8,
        is_float=dtype.kind == "f",
        metadata=metadata,
        spectral=cube,
    )


def _find_data(header: str, interleave: str) -> str:
    stem, _ = os.path.splitext(header)
    for ext in ("", ".img", ".dat", ".raw", ".bin", ".sli", ".hyspex", f".{interleave}"):
        for candidate in {stem + ext, stem + ext.upper()}:
            if os.path.isfile(candidate) and candidate != header:
                return candidate
    raise ImageError(
        header,
        "no ENVI data file beside the header; expected the header's name without "
        ".hdr, or with .img, .dat, .raw, .bin or the interleave",
    )

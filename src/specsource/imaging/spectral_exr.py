"""Spectral OpenEXR in the Fichet, Pacanowski & Wilkie (2021) layout: channels to a cube.

Channel names are ``<layer>.<value><prefix><unit>`` (``research/spectral_images.md`` §1):
layer ``S0``–``S3`` (Stokes components; ``S0`` alone for unpolarised emission) or ``T``
(reflective); value with a comma as the decimal separator and an optional exponent; an SI
prefix (``u`` for micro) and unit ``m`` or ``Hz`` (``S0.550,000000nm``, ``T.0,55um``,
``S0.545THz``).  Bi-spectral (fluorescent) files add ``T.<λin>.<λout>``.  The channels
are stored sorted as strings, so wavelengths are sorted here after parsing.

``S0`` is spectral radiance per nm (``emissiveUnits = "W.m^-2.sr^-1"``, the only value
the reference library knows; ``W.m^-2.sr^-1.nm^-1`` is accepted too); ``T`` is
unitless.  ``S1``–``S3`` and the bi-spectral re-radiation channels are counted in one
note and not read.  Values are read with OpenImageIO in chunk-aligned strips of rows
(``read_scanlines``, or whole tile rows with ``read_tiles``).
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.errors import ImageError, OptionError
from specsource.imaging.spectral import (
    _SI_EXPONENT,
    SpectralCube,
    SpectralUnits,
    parse_spectral_units,
    strip_rows_for,
)

__all__ = ["ExrSpectralLayout", "exr_spectral_cube", "parse_exr_channels"]

_WL = r"(?P<v{i}>\d*,?\d*(?:[eE][+-]?\d+)?)(?P<p{i}>da|[YZEPTGMkhdcmunpfazy])?(?P<u{i}>m|Hz)"
_NAME = re.compile(rf"(?P<layer>S[0-3]|T)\.+{_WL.format(i=1)}(?:\.+{_WL.format(i=2)})?", re.ASCII)

#: Spectral layers that can be read as a cube, in the order of preference.
READABLE = ("S0", "T")

#: ``emissiveUnits`` values that mean spectral radiance in W·m⁻²·sr⁻¹·nm⁻¹.
_EMISSIVE_UNITS = ("W.m^-2.sr^-1", "W.m^-2.sr^-1.nm^-1")

_SPEED_OF_LIGHT = 299_792_458.0


def _to_nm(value: str, prefix: str | None, unit: str) -> float | None:
    if not any(c.isdigit() for c in value):
        return None
    try:
        x = float(value.replace(",", "."))
    except ValueError:
        return None
    exponent = _SI_EXPONENT[prefix or ""]
    if unit == "m":
        nm = x * 10.0**exponent * 1e9 if exponent + 9 < 0 else x * 10.0 ** (exponent + 9)
    elif x > 0:
        nm = _SPEED_OF_LIGHT / (x * 10.0**exponent) * 1e9
    else:
        return None
    return float(f"{nm:.12g}")


@dataclass(frozen=True)
class ExrSpectralLayout:
    """The spectral channels of an OpenEXR header.

    Attributes
    ----------
    layers
        Readable layer (``"S0"``, ``"T"``) → ``(wavelengths_nm, channel indices, names)``,
        sorted by wavelength.
    polarised
        Channels of ``S1``, ``S2``, ``S3`` (not read).
    bispectral
        Bi-spectral re-radiation channels ``T.<λin>.<λout>`` (not read).
    frequency
        Whether some channels are labelled in Hz rather than metres.
    spectral
        Indices of every channel the layout names (read or not): the rest are plain
        channels (R, G, B, A...).
    """

    layers: dict[str, tuple[npt.NDArray[np.float64], tuple[int, ...], tuple[str, ...]]]
    polarised: int
    bispectral: int
    frequency: bool
    spectral: frozenset[int]

    def note(self) -> str | None:
        """One short line on what is not read (counts, not names), or None."""
        parts = []
        if self.polarised:
            parts.append(f"{self.polarised} polarisation channels (S1-S3)")
        if self.bispectral:
            parts.append(f"{self.bispectral} bi-spectral re-radiation channels (T.<in>.<out>)")
        if not parts:
            return None
        read = " and ".join(f"{k} ({len(v[0])} wavelengths)" for k, v in self.layers.items())
        return f"{' and '.join(parts)} ignored; {read} read"


def parse_exr_channels(path: str, names: tuple[str, ...]) -> ExrSpectralLayout | None:
    """The spectral layout of OpenEXR channel ``names``, or None when no channel is spectral.

    Raises
    ------
    ImageError
        A layer names one wavelength twice, or the file has spectral channels but
        neither an ``S0`` nor a ``T`` layer.
    """
    found: dict[str, list[tuple[float, int, str]]] = {}
    polarised = bispectral = 0
    frequency = False
    spectral: set[int] = set()
    for i, name in enumerate(names):
        m = _NAME.fullmatch(name)
        if m is None:
            continue
        nm = _to_nm(m["v1"], m["p1"], m["u1"])
        if nm is None:
            continue
        if m["v2"] is not None:
            if m["layer"] != "T" or _to_nm(m["v2"], m["p2"], m["u2"]) is None:
                continue
            bispectral += 1
            spectral.add(i)
            continue
        frequency |= m["u1"] == "Hz"
        spectral.add(i)
        if m["layer"] in ("S1", "S2", "S3"):
            polarised += 1
        else:
            found.setdefault(m["layer"], []).append((nm, i, name))
    if not spectral:
        return None
    if not found:
        raise ImageError(
            path,
            f"spectral channels without an S0 or T layer ({len(spectral)} channels); "
            "expected S0.<wavelength> (emissive) or T.<wavelength> (reflective) channels",
        )
    layers = {}
    for layer in READABLE:
        if layer not in found:
            continue
        entries = sorted(found[layer])
        wl = np.array([e[0] for e in entries], dtype=np.float64)
        repeated = np.flatnonzero(np.diff(wl) <= 1e-9 * np.maximum(1.0, wl[1:]))
        if repeated.size:
            a, b = entries[repeated[0]], entries[repeated[0] + 1]
            raise ImageError(
                path,
                f"channels {a[2]} and {b[2]} name the same wavelength ({a[0]:g} nm); "
                "expected one channel per wavelength",
            )
        layers[layer] = (wl, tuple(e[1] for e in entries), tuple(e[2] for e in entries))
    return ExrSpectralLayout(layers, polarised, bispectral, frequency, frozenset(spectral))


class _ExrRows:
    """Reads one layer's channels of one sub-image, rows ``start:stop``, as float32."""

    def __init__(self, path: str, subimage: int, spec: Any, indices: tuple[int, ...]) -> None:
        self.path = path
        self.subimage = subimage
        self.x, self.y = int(spec.x), int(spec.y)
        self.width, self.height = int(spec.width), int(spec.height)
        self.tile_height = int(spec.tile_height) if int(spec.tile_width) > 0 else 0
        self.chbegin = min(indices)
        self.chend = max(indices) + 1
        self.pick = np.asarray(indices, dtype=np.intp) - self.chbegin
        self.contiguous = bool(np.array_equal(self.pick, np.arange(self.pick.size)))
        self._lock = threading.Lock()

    def read(self, start: int, stop: int) -> npt.NDArray[np.float32]:
        import OpenImageIO as oiio

        with self._lock:
            oiio.geterror()
            inp = oiio.ImageInput.open(self.path)
            if inp is None:
                raise ImageError(self.path, f"cannot reopen for spectral data: {oiio.geterror()}")
            try:
                data = self._read(inp, start, stop)
                message = inp.geterror()
            except (RuntimeError, MemoryError, UnicodeDecodeError) as exc:
                data, message = None, str(exc)
            finally:
                inp.close()
        if data is None or message:
            text = " ".join(str(message or "the decoder stopped without saying why").split())
            text = text.replace(f'"{self.path}"', "the file").replace(self.path, "the file")
            raise ImageError(
                self.path,
                f"corrupt or truncated spectral data (openexr, rows {start}-{stop}): {text}",
            )
        arr = np.asarray(data, dtype=np.float32)
        if arr.ndim == 2:
            arr = arr[:, :, None]
        if self.contiguous and arr.shape[2] == self.pick.size:
            return np.ascontiguousarray(arr)
        return np.ascontiguousarray(arr[..., self.pick])

    def _read(self, inp: Any, start: int, stop: int) -> Any:
        import OpenImageIO as oiio

        y0, y1 = self.y + start, self.y + stop
        if not self.tile_height:
            return inp.read_scanlines(
                self.subimage, 0, y0, y1, 0, self.chbegin, self.chend, oiio.FLOAT
            )
        th = self.tile_height
        a = self.y + (start // th) * th
        b = min(self.y + self.height, self.y + -(-stop // th) * th)
        tiles = inp.read_tiles(
            self.subimage, 0, self.x, self.x + self.width, a, b, 0, 1,
            self.chbegin, self.chend, oiio.FLOAT,
        )  # fmt: skip
        if tiles is None:
            return None
        return np.asarray(tiles)[y0 - a : y1 - a]


def _emissive_units(
    path: str, metadata: dict[str, Any], option: str | None
) -> tuple[SpectralUnits, str, str | None]:
    """(units, where they came from, note) of an S0 layer."""
    if option is not None:
        units = parse_spectral_units(option)
        if units.quantity != "radiance":
            raise OptionError(
                "--spectral-units",
                f"{path}: the S0 channels hold emission; expected radiance units such as "
                "'W/(m2 sr nm)', got 'reflectance' (choose the T layer with --layer T)",
            )
        return units, "option", None
    stated = metadata.get("emissiveUnits")
    if stated is None:
        return (
            SpectralUnits("radiance", 1.0, "W.m^-2.sr^-1"),
            "assumed",
            "no emissiveUnits attribute: S0 taken as W.m^-2.sr^-1 per nm, the layout's unit",
        )
    text = str(stated).strip()
    if text in _EMISSIVE_UNITS:
        return SpectralUnits("radiance", 1.0, text), "file", None
    try:
        return parse_spectral_units(text, per_nm_implied=True), "file", None
    except OptionError:
        return (
            SpectralUnits("radiance", 1.0, "W.m^-2.sr^-1"),
            "assumed",
            f"emissiveUnits {text!r} not recognised: S0 taken as W.m^-2.sr^-1 per nm, "
            "as the layout's reference reader does",
        )


def exr_spectral_cube(
    path: str,
    spec: Any,
    layout: ExrSpectralLayout,
    subimage: int,
    metadata: dict[str, Any],
    *,
    spectral_units: str | None = None,
) -> SpectralCube:
    """The cube of the file's preferred spectral layer (``S0``, else ``T``), with the others.

    Parameters
    ----------
    path
        The file.
    spec
        OpenImageIO's ``ImageSpec`` of the sub-image.
    layout
        Its channels (:func:`parse_exr_channels`).
    subimage
        The sub-image (part) index.
    metadata
        Its attributes (``emissiveUnits``, ``spectralLayoutVersion``).
    spectral_units
        ``--spectral-units``: overrides ``emissiveUnits`` for ``S0``.

    Returns
    -------
    SpectralCube
        Rows are read on demand; :meth:`SpectralCube.with_component` gives the other layer.
    """
    chunk = int(spec.tile_height) if int(spec.tile_width) > 0 else 0
    if not chunk:
        chunk = max(1, int(spec.get_int_attribute("oiio:RowsPerChunk", 1)))
    formats = list(spec.channelformats) or [spec.format] * int(spec.nchannels)
    general: list[str] = []
    note = layout.note()
    if note:
        general.append(note)
    version = metadata.get("spectralLayoutVersion")
    if version is None:
        general.append("no spectralLayoutVersion attribute: read as the 2021 layout (1.0)")
    elif str(version).strip() != "1.0":
        general.append(f"spectralLayoutVersion {version!r}: read as version 1.0")
    if layout.frequency:
        general.append("channels labelled in Hz: wavelengths are c/ν, values taken as per nm")
    cubes: dict[str, SpectralCube] = {}
    for layer, (wl, indices, names) in layout.layers.items():
        notes = list(general)
        if layer == "S0":
            units, source, unote = _emissive_units(path, metadata, spectral_units)
            if unote:
                notes.append(unote)
        else:
            units, source = SpectralUnits("reflectance", 1.0, "reflectance"), "file"
        stored = max((formats[i] for i in indices), key=lambda t: t.size())
        span = max(indices) - min(indices) + 1
        cubes[layer] = SpectralCube(
            path=path,
            layout="fichet2021",
            component=layer,
            quantity=units.quantity,
            wavelengths_nm=wl,
            height=int(spec.height),
            width=int(spec.width),
            units=units.text,
            scale=units.scale,
            reader=_ExrRows(path, subimage, spec, indices),
            strip_rows=strip_rows_for(int(spec.width), int(spec.height), span, chunk),
            units_source=source,
            components=tuple(layout.layers),
            channel_names=names,
            stored_type=str(stored),
            notes=tuple(notes),
        )
    first, *rest = cubes
    return replace(cubes[first], _others={k: cubes[k] for k in rest})

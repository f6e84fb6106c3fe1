"""Measured spectra in image files: :class:`SpectralCube`, read strip by strip.

A spectral image (a spectral OpenEXR in the Fichet, Pacanowski & Wilkie 2021 layout, or
an ENVI hyperspectral cube) decodes to an :class:`~specsource.imaging.image.Image` whose
:attr:`~specsource.imaging.image.Image.spectral` is a :class:`SpectralCube`: the sorted
wavelengths, what the values are (spectral radiance or reflectance), their units and the
factor to W·m⁻²·sr⁻¹·nm⁻¹, and a reader that hands the values over in row strips.  The
values of a whole cube never need to be in memory at once (a 4K image of 81 wavelengths
is 2.7 GB in float32): :meth:`SpectralCube.strips` yields ``(rows, W, K)`` float32 blocks
of a bounded size.

The units vocabulary (:func:`parse_spectral_units`) is the one of ``--spectral-units``:
``W/(m2 sr nm)``, ``uW/(cm2 sr nm)``, ``W/(m2 sr um)``, ``W.m^-2.sr^-1.nm^-1``... or
``reflectance``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from specsource.errors import OptionError

__all__ = [
    "SPECTRAL_UNITS_EXAMPLES",
    "SpectralCube",
    "SpectralSummary",
    "SpectralUnits",
    "parse_spectral_units",
    "wavelength_to_nm",
]

#: Spellings ``--spectral-units`` takes, as examples for error messages.
SPECTRAL_UNITS_EXAMPLES = "'W/(m2 sr nm)', 'uW/(cm2 sr nm)', 'W/(m2 sr um)' or 'reflectance'"

#: Bytes of float32 values one strip holds at most by default (64 MiB).
DEFAULT_STRIP_BYTES = 64 << 20

Quantity = Literal["radiance", "reflectance"]

_SPEED_OF_LIGHT = 299_792_458.0

#: SI prefixes of the Fichet 2021 channel names, as powers of ten.
_SI_EXPONENT = {
    "Y": 24, "Z": 21, "E": 18, "P": 15, "T": 12, "G": 9, "M": 6, "k": 3, "h": 2, "da": 1,
    "": 0, "d": -1, "c": -2, "m": -3, "u": -6, "n": -9, "p": -12, "f": -15, "a": -18,
    "z": -21, "y": -24,
}  # fmt: skip

_LENGTH_WORDS = {
    "nm": 1.0, "nanometer": 1.0, "nanometers": 1.0, "nanometre": 1.0, "nanometres": 1.0,
    "um": 1e3, "micrometer": 1e3, "micrometers": 1e3, "micrometre": 1e3, "micrometres": 1e3,
    "micron": 1e3, "microns": 1e3, "mm": 1e6, "millimeter": 1e6, "millimeters": 1e6,
    "m": 1e9, "meter": 1e9, "meters": 1e9, "metre": 1e9, "metres": 1e9,
    "a": 0.1, "angstrom": 0.1, "angstroms": 0.1,
}  # fmt: skip
_FREQUENCY_WORDS = {"hz": 1.0, "khz": 1e3, "mhz": 1e6, "ghz": 1e9, "thz": 1e12, "phz": 1e15}
_WAVENUMBER_WORDS = ("wavenumber", "wavenumbers", "cm-1", "1/cm", "cm^-1")


def wavelength_to_nm(values: npt.ArrayLike, unit: str) -> npt.NDArray[np.float64]:
    """Wavelengths (or frequencies, or wavenumbers) in ``unit`` as wavelengths in nm.

    Parameters
    ----------
    values
        The numbers as stored.
    unit
        ``nm``, ``um`` (``micrometers``, ``microns``), ``mm``, ``m``, ``angstrom``;
        ``Hz`` to ``PHz`` (λ = c/ν); ``wavenumber`` (cm⁻¹, λ = 10⁷/ν̃).  Any case.

    Returns
    -------
    ndarray of float64

    Raises
    ------
    ValueError
        For a unit not in that list (the message says which it got).
    """
    v = np.asarray(values, dtype=np.float64)
    key = unit.strip().casefold().replace("µ", "u").replace("μ", "u").replace(" ", "")
    if key in _LENGTH_WORDS:
        return v * _LENGTH_WORDS[key]
    if key in _FREQUENCY_WORDS:
        with np.errstate(divide="ignore"):
            return _SPEED_OF_LIGHT / (v * _FREQUENCY_WORDS[key]) * 1e9
    if key in _WAVENUMBER_WORDS:
        with np.errstate(divide="ignore"):
            return 1e7 / v
    raise ValueError(
        f"unknown wavelength unit {unit!r}; expected nm, um, mm, m, GHz, THz or wavenumber"
    )


@dataclass(frozen=True)
class SpectralUnits:
    """What spectral values are, and the factor to W·m⁻²·sr⁻¹·nm⁻¹.

    Attributes
    ----------
    quantity
        ``"radiance"`` (spectral radiance) or ``"reflectance"`` (unitless).
    scale
        Multiply a value in these units by ``scale`` for W·m⁻²·sr⁻¹·nm⁻¹ (1 for reflectance).
    text
        The units as written (by the file or the user).
    """

    quantity: Quantity
    scale: float
    text: str


_POWER = {"": 1.0, "k": 1e3, "m": 1e-3, "u": 1e-6, "n": 1e-9, "p": 1e-12}
_AREA = {"m": 1.0, "cm": 1e-4, "mm": 1e-6}
_PER_LENGTH = {"nm": 1.0, "um": 1e3}
_TOKEN = re.compile(r"(?P<sr>sr(?:-1)?)|(?P<area>(?:c|m)?m-?2)|(?P<wl>[nu]m(?:-1)?)")
_REFLECTANCE_WORDS = ("reflectance", "reflective", "transmittance", "albedo", "unitless", "1")


def parse_spectral_units(text: str, *, per_nm_implied: bool = False) -> SpectralUnits:
    """Read a units string: spectral radiance (power / area / solid angle / length) or reflectance.

    Parameters
    ----------
    text
        ``W/(m2 sr nm)``, ``uW/(cm2 sr nm)``, ``W/(m2 sr um)``, ``mW/(cm2 sr um)``,
        ``W.m^-2.sr^-1.nm^-1``, ``W m-2 sr-1 nm-1``... (power ``W`` with an optional
        ``k m u n p`` prefix, area ``m2``/``cm2``/``mm2``, ``sr``, and ``nm`` or ``um``),
        or ``reflectance``.
    per_nm_implied
        Accept radiance without a per-length factor as per nm: the Fichet 2021 layout's
        ``emissiveUnits = "W.m^-2.sr^-1"`` means spectral radiance per nm.

    Returns
    -------
    SpectralUnits

    Raises
    ------
    OptionError
        (``--spectral-units``) For anything else; the message gives examples.
    """
    s = str(text).strip()
    key = s.casefold().replace("µ", "u").replace("μ", "u")
    for old in (" ", "(", ")", "^", "·", "*", "[", "]", "{", "}"):
        key = key.replace(old, "")
    key = key.replace("²", "2").replace("microns", "um").replace("micron", "um")
    if key in _REFLECTANCE_WORDS:
        return SpectralUnits("reflectance", 1.0, s)
    m = re.fullmatch(r"(?P<p>[kmunp]?)w(?P<rest>[/.]?.*)", key)
    bad = OptionError(
        "--spectral-units",
        f"cannot read the units {s!r}; expected spectral radiance such as "
        f"{SPECTRAL_UNITS_EXAMPLES}",
    )
    if m is None:
        raise bad
    rest, pos = m.group("rest"), 0
    found: dict[str, str] = {}
    while pos < len(rest):
        if rest[pos] in "/.":
            pos += 1
            continue
        t = _TOKEN.match(rest, pos)
        if t is None or t.lastgroup is None or t.lastgroup in found:
            raise bad
        found[t.lastgroup] = t.group().split("-")[0].rstrip("2")
        pos = t.end()
    if "area" not in found or "sr" not in found or ("wl" not in found and not per_nm_implied):
        raise bad
    scale = _POWER[m.group("p")] / _AREA[found["area"]]
    scale /= _PER_LENGTH[found.get("wl", "nm")]
    return SpectralUnits("radiance", float(f"{scale:.12g}"), s)


class StripReader(Protocol):
    """Reads rows of a spectral cube: ``read(start, stop)`` → ``(rows, W, K)`` float32."""

    def read(self, start: int, stop: int) -> npt.NDArray[np.float32]:
        """Rows ``start`` to ``stop`` (exclusive), in the cube's wavelength order."""
        ...


@dataclass(frozen=True)
class SpectralSummary:
    """Statistics of a cube's values, computed strip by strip (:meth:`SpectralCube.summary`).

    Attributes
    ----------
    minimum, maximum
        Over the finite values, in W·m⁻²·sr⁻¹·nm⁻¹ (radiance) or unitless (reflectance);
        NaN when no value is finite.
    nan_samples, nan_pixels
        Values that are NaN or ±Inf, and pixels with at least one.
    negative_samples, negative_pixels
        Values below zero, and pixels with at least one.
    """

    minimum: float
    maximum: float
    nan_samples: int
    nan_pixels: int
    negative_samples: int
    negative_pixels: int


@dataclass(frozen=True, eq=False)
class SpectralCube:
    """The spectra of a spectral image, read in row strips.

    Parameters
    ----------
    path
        The file (for ENVI: the header).
    layout
        ``"fichet2021"`` (spectral OpenEXR) or ``"envi"``.
    component
        The EXR layer (``"S0"`` emissive, ``"T"`` reflective); ``""`` for ENVI.
    quantity
        ``"radiance"`` (spectral radiance) or ``"reflectance"``.
    wavelengths_nm : (K,) ndarray of float64
        Sample wavelengths, strictly increasing (the file's order is not kept).
    height, width
        Size in pixels; rows from the top.
    units
        The units as the file (or ``--spectral-units``) states them.
    scale
        Factor from ``units`` to W·m⁻²·sr⁻¹·nm⁻¹ (1 for reflectance); :meth:`read_rows`
        has applied it.
    reader
        The row reader (see :class:`StripReader`); values as stored, file scale factors
        (ENVI gain, offset, reflectance scale factor) applied.
    strip_rows
        Rows per strip by default: the file's chunk or tile height times a whole number,
        about :data:`DEFAULT_STRIP_BYTES` of float32 values.
    units_source
        ``"file"``, ``"option"`` (``--spectral-units``) or ``"assumed"`` (the layout's meaning
        of a missing or unrecognised attribute; see ``notes``).
    components
        Every spectral layer of the file (``("S0", "T")``...); :meth:`with_component`
        gives the others.
    channel_names
        The stored channel (EXR) or band (ENVI) name of each wavelength.
    fwhm_nm : (K,) ndarray of float64, optional
        Band widths (ENVI ``fwhm``).
    stored_type
        Sample type in the file (``"half"``, ``"float"``, ``"int16"``...).
    notes
        What decoding decided or had to assume, one short line each (ignored
        polarisation or bi-spectral channels, assumed units...).
    """

    path: str
    layout: str
    component: str
    quantity: Quantity
    wavelengths_nm: npt.NDArray[np.float64]
    height: int
    width: int
    units: str
    scale: float
    reader: StripReader = field(repr=False)
    strip_rows: int = 64
    units_source: str = "file"
    components: tuple[str, ...] = ()
    channel_names: tuple[str, ...] = ()
    fwhm_nm: npt.NDArray[np.float64] | None = field(default=None, repr=False)
    stored_type: str = "float"
    notes: tuple[str, ...] = ()
    _others: dict[str, SpectralCube] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        wl = np.asarray(self.wavelengths_nm, dtype=np.float64)
        if wl.ndim != 1 or wl.size < 1:
            raise ValueError(f"SpectralCube.wavelengths_nm: expected (K,), got shape {wl.shape}")
        if wl.size > 1 and not np.all(np.diff(wl) > 0):
            raise ValueError("SpectralCube.wavelengths_nm: expected strictly increasing values")
        object.__setattr__(self, "wavelengths_nm", wl)
        if self.quantity not in ("radiance", "reflectance"):
            raise ValueError(f"SpectralCube.quantity: {self.quantity!r}")

    # -- facts ------------------------------------------------------------------------------

    @property
    def n_wavelengths(self) -> int:
        """K, the number of wavelengths."""
        return int(self.wavelengths_nm.size)

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(H, W, K)``."""
        return (self.height, self.width, self.n_wavelengths)

    @property
    def nbytes(self) -> int:
        """Bytes of the whole cube in float32 (what :meth:`values` would allocate)."""
        return self.height * self.width * self.n_wavelengths * 4

    @property
    def step_nm(self) -> float | None:
        """The wavelength step in nm when the grid is even (within 1e-6 relative), else None."""
        wl = self.wavelengths_nm
        if wl.size < 2:
            return None
        d = np.diff(wl)
        if np.allclose(d, d.mean(), rtol=1e-6, atol=1e-9):
            return float(round(d.mean(), 9))
        return None

    # -- values -----------------------------------------------------------------------------

    def read_rows(self, start: int, stop: int) -> npt.NDArray[np.float32]:
        """Rows ``start`` to ``stop`` (exclusive) as ``(rows, W, K)`` float32.

        Radiance in W·m⁻²·sr⁻¹·nm⁻¹ (``scale`` applied), or reflectance.

        Raises
        ------
        ImageError
            The file's data are truncated or corrupt.
        ValueError
            Rows outside ``0 .. height``.
        """
        start, stop = int(start), int(stop)
        if not 0 <= start < stop <= self.height:
            raise ValueError(f"rows {start}:{stop} outside 0:{self.height}")
        out = self.reader.read(start, stop)
        if self.scale != 1.0:
            out *= np.float32(self.scale)
        return out

    def strips(self, rows: int | None = None) -> Iterator[tuple[int, npt.NDArray[np.float32]]]:
        """``(first row, values)`` for consecutive strips covering the image, top first.

        Parameters
        ----------
        rows
            Rows per strip (default :attr:`strip_rows`); the last strip may be shorter.
        """
        n = max(1, int(rows or self.strip_rows))
        for start in range(0, self.height, n):
            yield start, self.read_rows(start, min(self.height, start + n))

    def values(self) -> npt.NDArray[np.float32]:
        """The whole cube ``(H, W, K)`` float32 (:attr:`nbytes`; prefer :meth:`strips`)."""
        out = np.empty(self.shape, dtype=np.float32)
        for start, block in self.strips():
            out[start : start + block.shape[0]] = block
        return out

    def summary(self) -> SpectralSummary:
        """Range and NaN/negative counts of the values, in one pass over the strips."""
        lo, hi = math.inf, -math.inf
        nan_s = nan_p = neg_s = neg_p = 0
        for _, block in self.strips():
            finite = np.isfinite(block)
            if not finite.all():
                nan_s += int(block.size - np.count_nonzero(finite))
                nan_p += int(np.count_nonzero(~finite.all(axis=2)))
            if finite.any():
                vals = block[finite]
                lo, hi = min(lo, float(vals.min())), max(hi, float(vals.max()))
            negative = block < 0
            if negative.any():
                neg_s += int(np.count_nonzero(negative))
                neg_p += int(np.count_nonzero(negative.any(axis=2)))
        if lo > hi:
            lo = hi = math.nan
        return SpectralSummary(lo, hi, nan_s, nan_p, neg_s, neg_p)

    def with_component(self, component: str) -> SpectralCube:
        """The cube of another spectral layer of the same file (one of :attr:`components`).

        Raises
        ------
        OptionError
            (``--layer``) ``component`` is not a spectral layer of the file.
        """
        if component == self.component:
            return self
        if component not in self._others:
            listed = ", ".join(repr(c) for c in self.components)
            raise OptionError(
                "--layer", f"no spectral layer {component!r} in {self.path}; expected {listed}"
            )
        other = self._others[component]
        siblings = {c: cube for c, cube in self._others.items() if c != component}
        siblings[self.component] = replace(self, _others={})
        return replace(other, _others=siblings)

    def describe(self) -> str:
        """One line: component, count, range, step and units (``S0: 81 wavelengths ...``)."""
        wl = self.wavelengths_nm
        step = self.step_nm
        grid = f"step {step:g} nm" if step is not None else "uneven steps"
        if wl.size == 1:
            grid = "one wavelength"
        name = f"{self.component}: " if self.component else ""
        what = "reflectance" if self.quantity == "reflectance" else f"radiance in {self.units}"
        return f"{name}{self.n_wavelengths} wavelengths {wl[0]:g}-{wl[-1]:g} nm ({grid}), {what}"


def strip_rows_for(
    width: int, height: int, channels: int, chunk: int = 1, budget: int = DEFAULT_STRIP_BYTES
) -> int:
    """Rows per strip: a multiple of ``chunk`` (≥ chunk, ≤ height) holding ≤ ``budget`` bytes.

    The bytes are those of ``channels`` float32 values per pixel.
    """
    per_row = max(1, width * channels * 4)
    chunk = max(1, int(chunk))
    rows = max(1, budget // per_row)
    return max(1, min(int(height), max(chunk, rows // chunk * chunk)))

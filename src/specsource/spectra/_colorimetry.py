"""Reference colorimetry shared by every upsampling method.

One convention for the whole package, so that round trips are exact where a
method is exact:

- CIE 1931 2° colour matching functions at 1 nm (colour-science's table),
  on the reference grid 360–780 nm (:data:`REFERENCE_WAVELENGTHS_NM`).  colour's
  tabulated CIE D65 stops at 780 nm, so colorimetry stops there too.
- Each working colour space (those of
  :data:`specsource.colourspace.spaces.SPECTRAL_WHITES`, named as
  :func:`~specsource.colourspace.spaces.resolve_colourspace` accepts) is its
  primaries (from colour-science) plus the spectral power distribution of its
  white illuminant (CIE D65 for sRGB, Rec.2020 and Display P3; the CIE D-series
  spectrum at the ACES white point for ACEScg, as pbrt-v4 does).  The white point used in the RGB ↔ XYZ matrix is the
  *integrated* illuminant, so a flat unit reflectance maps to RGB (1, 1, 1)
  exactly (pbrt-v4 convention); it differs from the rounded published xy by
  about 1e-5.
- Illuminants are normalised so that ``∫ E(λ) ȳ(λ) dλ = 1`` on the 1 nm grid:
  the white reflector and an emitter of RGB (1, 1, 1) both have ``Y = 1``.
  Multiply by ``Y_w / 683`` for radiance in W·m⁻²·sr⁻¹·nm⁻¹ (see
  :data:`K_M_LM_PER_W`).

For emission, illuminants are also needed outside the colorimetric range (rays
may be traced from 360 to 830 nm): they are tabulated at 1 nm over
:data:`WAVELENGTH_DOMAIN_NM`; a CIE D illuminant continues beyond its table with
the D-series formula at its chromaticity (scaled to meet the table), any other
illuminant is extended with a constant, as colour-science extrapolates.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.colourspace._colour import import_colour
from specsource.colourspace.spaces import SPECTRAL_WHITES, resolve_colourspace, working_space
from specsource.errors import OptionError
from specsource.spectra._cache import cache_dir, input_key, load_npz, save_npz

__all__ = [
    "DEFAULT_WAVELENGTHS_NM",
    "K_M_LM_PER_W",
    "REFERENCE_WAVELENGTHS_NM",
    "SPECTRAL_COLOURSPACES",
    "WAVELENGTH_DOMAIN_NM",
    "Colorimetry",
    "cmfs_at",
    "colorimetry",
    "illuminant_spd",
    "interpolation_matrix",
    "quiet_colour",
]

#: Wavelengths (nm) of the colorimetric forward model and of every round trip.
REFERENCE_WAVELENGTHS_NM: np.ndarray = np.arange(360.0, 781.0, 1.0)
REFERENCE_WAVELENGTHS_NM.flags.writeable = False

#: Wavelengths (nm) at which spectra may be evaluated.
WAVELENGTH_DOMAIN_NM: tuple[float, float] = (360.0, 830.0)

#: Default output sampling: 380–780 nm every 5 nm (81 samples).
DEFAULT_WAVELENGTHS_NM: np.ndarray = np.arange(380.0, 781.0, 5.0)
DEFAULT_WAVELENGTHS_NM.flags.writeable = False

#: Maximum luminous efficacy (lm/W) used to turn ``Y`` into radiance.
K_M_LM_PER_W: float = 683.0

_OBSERVER = "CIE 1931 2 Degree Standard Observer"
_D_SERIES = {"D50", "D55", "D60", "D65", "D75"}


def _spectral_colourspaces() -> dict[str, tuple[str, str]]:
    out = {}
    for name, white in SPECTRAL_WHITES.items():
        colour_name = working_space(name).colour_name
        assert colour_name is not None  # every working space is one of colour-science's
        out[name] = (colour_name, white)
    return out


#: The working spaces spectra can be upsampled from (those of
#: :data:`specsource.colourspace.spaces.SPECTRAL_WHITES`): canonical name →
#: (colour-science colour space name, white illuminant).
SPECTRAL_COLOURSPACES: dict[str, tuple[str, str]] = _spectral_colourspaces()


#: colour-science runtime notices that are expected where we call it (spectral
#: shapes being trimmed or interpolated for its ASTM E308 integration).
BENIGN_COLOUR_WARNINGS = (
    r".*shape could not be honoured",
    r"Interpolating .* to 1nm interval",
    r"Aligning .* shape to .* shape",
)


@contextmanager
def quiet_colour() -> Iterator[None]:
    """Ignore colour-science's *benign* runtime notices (and only those) in a block.

    Yields
    ------
    None
        Inside the block, :data:`BENIGN_COLOUR_WARNINGS` are ignored.
    """
    colour = import_colour()
    with warnings.catch_warnings():
        for message in BENIGN_COLOUR_WARNINGS:
            warnings.filterwarnings(
                "ignore", message=message, category=colour.utilities.ColourRuntimeWarning
            )
        yield


def interpolation_matrix(src_nm: np.ndarray, dst_nm: np.ndarray) -> np.ndarray:
    """Linear interpolation with constant extrapolation, as a matrix.

    Parameters
    ----------
    src_nm : (n,) array_like
        Increasing sample wavelengths (nm).
    dst_nm : (m,) array_like
        Wavelengths to interpolate to (nm).

    Returns
    -------
    (m, n) ndarray
        ``P`` with ``values_dst = P @ values_src`` (what :func:`numpy.interp` does).
    """
    src = np.asarray(src_nm, float)
    dst = np.asarray(dst_nm, float)
    j = np.clip(np.searchsorted(src, dst, side="right") - 1, 0, len(src) - 2)
    t = np.clip((dst - src[j]) / (src[j + 1] - src[j]), 0.0, 1.0)
    P = np.zeros((len(dst), len(src)))
    rows = np.arange(len(dst))
    P[rows, j] = 1.0 - t
    P[rows, j + 1] += t
    return P


#: Version of the cached colour-science data (:func:`_colour_data`); bump to rebuild.
_COLOUR_DATA_FORMAT = 1


@cache
def _colour_science_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("colour-science")
    except PackageNotFoundError:  # pragma: no cover - colour imported from a source tree
        return str(import_colour().__version__)


def _colour_data(what: str, build: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Arrays of colour-science's data, from the table cache or built once and cached.

    Importing colour-science takes about a second (it imports SciPy's interpolation,
    pandas, and matplotlib when installed), longer than the whole planning of a 4K
    frame needs its data for: the few tables used on the planning path are kept in
    :func:`~specsource.spectra._cache.cache_dir` keyed by colour-science's version,
    so a run whose tables are cached never imports it.  The arrays are colour-science's
    float64 values, stored losslessly.

    Parameters
    ----------
    what
        A name of the data (part of the file name and of the key).
    build
        Computes the arrays with colour-science (called on a cache miss).

    Returns
    -------
    dict
        Name → read-only array.
    """
    key = input_key(
        {
            "colour_data": what,
            "colour-science": _colour_science_version(),
            "format": _COLOUR_DATA_FORMAT,
        }
    )
    path = cache_dir() / f"colour-{_file_part(what)}-{key}.npz"
    got = load_npz(path, key)
    if got is None:
        arrays = build()
        try:
            save_npz(path, arrays, {"key": key, "what": what})
        except OSError:  # a read-only cache only costs colour-science's import next time
            pass
    else:
        arrays = got[0]
    for a in arrays.values():
        a.flags.writeable = False
    return arrays


def _file_part(text: str) -> str:
    """``text`` with anything but letters, digits, ``-`` and ``_`` replaced by ``_``."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in text)


@cache
def _cmfs_1nm() -> np.ndarray:
    def build() -> dict[str, np.ndarray]:
        colour = import_colour()
        cmfs = colour.MSDS_CMFS[_OBSERVER]
        shape = colour.SpectralShape(*WAVELENGTH_DOMAIN_NM, 1)
        return {"values": np.asarray(cmfs.copy().align(shape).values, np.float64)}

    return _colour_data("cmfs-1nm", build)["values"]


@cache
def _cmf_table() -> tuple[np.ndarray, np.ndarray]:
    """colour-science's 1 nm CMF table as stored, for :func:`cmfs_at` (it differs from
    :func:`_cmfs_1nm`, the same table aligned by colour-science, by ≤ 2e-15)."""

    def build() -> dict[str, np.ndarray]:
        cmfs = import_colour().MSDS_CMFS[_OBSERVER]
        return {
            "wavelengths": np.array(cmfs.wavelengths, np.float64),
            "values": np.array(cmfs.values, np.float64),
        }

    data = _colour_data("cmf-table", build)
    return data["wavelengths"], data["values"]


def cmfs_at(wavelengths_nm: npt.ArrayLike) -> np.ndarray:
    """CIE 1931 2° ``x̄, ȳ, z̄`` at any wavelengths.

    Parameters
    ----------
    wavelengths_nm : array_like
        Wavelengths (nm), any shape.

    Returns
    -------
    (..., 3) ndarray
        Linear interpolation of colour-science's 1 nm table (360–830 nm), 0 outside it.
    """
    wl, values = _cmf_table()
    lam = np.asarray(wavelengths_nm, np.float64)
    return np.stack(
        [np.interp(lam, wl, values[:, k], left=0.0, right=0.0) for k in range(3)], axis=-1
    )


@cache
def _illuminant_1nm_raw(name: str) -> np.ndarray:
    """Illuminant ``name`` at 1 nm over 360–830 nm, unnormalised (read-only, cached)."""
    return _colour_data(f"illuminant-{name}", lambda: {"values": _build_illuminant(name)})["values"]


def _build_illuminant(name: str) -> np.ndarray:
    colour = import_colour()
    lo, hi = WAVELENGTH_DOMAIN_NM
    wl = np.arange(lo, hi + 1.0, 1.0)
    if name == "ACES":
        xy = colour.RGB_COLOURSPACES["ACEScg"].whitepoint
        sd = colour.sd_CIE_illuminant_D_series(xy)
        values = sd.copy().align(colour.SpectralShape(lo, hi, 1)).values
    else:
        if name not in colour.SDS_ILLUMINANTS:
            raise OptionError(
                "illuminant",
                f"unknown illuminant {name!r}; expected a name of colour.SDS_ILLUMINANTS "
                "(D65, D50, A, E, FL2, LED-B1...)",
            )
        sd = colour.SDS_ILLUMINANTS[name].copy()
        s_lo, s_hi = float(sd.shape.start), float(sd.shape.end)
        inner = colour.SpectralShape(max(lo, s_lo), min(hi, s_hi), 1)
        inner_values = sd.copy().align(inner).values
        inner_wl = inner.wavelengths
        values = np.interp(wl, inner_wl, inner_values)  # constant beyond the table
        if name in _D_SERIES and s_hi < hi:
            xy = colour.CCS_ILLUMINANTS[_OBSERVER][name]
            d = colour.sd_CIE_illuminant_D_series(xy)
            d_values = d.copy().align(colour.SpectralShape(lo, hi, 1)).values
            k = inner_values[-1] / d_values[int(s_hi - lo)]
            beyond = wl > s_hi
            values[beyond] = k * d_values[beyond]
    return np.array(values, float)


def _normalisation(raw_1nm: np.ndarray) -> float:
    n = len(REFERENCE_WAVELENGTHS_NM)
    return 1.0 / float(np.sum(raw_1nm[:n] * _cmfs_1nm()[:n, 1]))


def illuminant_spd(name: str, wavelengths_nm: np.ndarray | None = None) -> np.ndarray:
    """Relative spectral power of an illuminant, normalised to ``Y = 1``.

    Parameters
    ----------
    name
        ``"ACES"`` (CIE D-series at the ACES white point) or any name of
        ``colour.SDS_ILLUMINANTS`` (``"D65"``, ``"A"``, ``"FL2"``, ``"LED-B1"``...).
    wavelengths_nm : (m,) array_like, optional
        Where to evaluate it, in nm within 360–830 (linear interpolation of the
        1 nm table).  Default: :data:`REFERENCE_WAVELENGTHS_NM`.

    Returns
    -------
    (m,) ndarray
        Values in nm⁻¹ such that ``Σ E(λ) ȳ(λ) · 1 nm = 1`` over 360–780 nm.
    """
    raw = _illuminant_1nm_raw(name)
    scale = _normalisation(raw)
    lo, hi = WAVELENGTH_DOMAIN_NM
    if wavelengths_nm is None:
        return raw[: len(REFERENCE_WAVELENGTHS_NM)] * scale
    wl = np.asarray(wavelengths_nm, float)
    return np.interp(wl, np.arange(lo, hi + 1.0, 1.0), raw) * scale


@dataclass(frozen=True, eq=False)
class Colorimetry:
    """Everything a method needs to map spectra to a working colour space.

    Parameters
    ----------
    name
        Canonical colour space name (a key of :data:`SPECTRAL_COLOURSPACES`).
    illuminant_name
        Its white illuminant.
    primaries : (3, 2) ndarray
        CIE 1931 xy of the red, green and blue primaries.
    wavelengths_nm : (N,) ndarray
        The reference grid, :data:`REFERENCE_WAVELENGTHS_NM`.
    cmfs : (N, 3) ndarray
        x̄, ȳ, z̄ on that grid.
    illuminant : (N,) ndarray
        The white illuminant on that grid, normalised to ``Y = 1`` (nm⁻¹).
    weights : (N, 3) ndarray
        ``illuminant · cmfs``: a reflectance ``R`` sampled on the grid has
        ``XYZ = R @ weights`` (white reflector: ``Y = 1``).
    white_XYZ : (3,) ndarray
        ``weights.sum(0)``, the reference white (``Y = 1``).
    rgb_to_xyz, xyz_to_rgb : (3, 3) ndarray
        ``XYZ = rgb_to_xyz @ rgb`` for linear RGB of the space.
    """

    name: str
    illuminant_name: str
    primaries: np.ndarray
    wavelengths_nm: np.ndarray
    cmfs: np.ndarray
    illuminant: np.ndarray
    weights: np.ndarray
    white_XYZ: np.ndarray
    rgb_to_xyz: np.ndarray
    xyz_to_rgb: np.ndarray

    @property
    def white_xy(self) -> np.ndarray:
        """CIE 1931 xy of the integrated white."""
        return self.white_XYZ[:2] / np.sum(self.white_XYZ)

    def fingerprint(self) -> dict[str, Any]:
        """The inputs that determine anything built from this colorimetry.

        Returns
        -------
        dict
            Names → values (for :func:`~specsource.spectra._cache.input_key`).
        """
        return {
            "colourspace": self.name,
            "illuminant": self.illuminant_name,
            "primaries": self.primaries,
            "wavelengths_nm": self.wavelengths_nm,
            "cmfs": self.cmfs,
            "illuminant_values": self.illuminant,
        }


@cache
def colorimetry(colourspace: str = "sRGB") -> Colorimetry:
    """Return the reference colorimetry of a working colour space (cached).

    Parameters
    ----------
    colourspace
        Any name :func:`~specsource.colourspace.spaces.resolve_colourspace` accepts.

    Returns
    -------
    Colorimetry
    """
    name = resolve_colourspace(colourspace)
    cs_name, ill_name = SPECTRAL_COLOURSPACES[name]
    n = len(REFERENCE_WAVELENGTHS_NM)
    cmfs = np.array(_cmfs_1nm()[:n])
    ill = illuminant_spd(ill_name)
    weights = ill[:, None] * cmfs
    white = weights.sum(0)
    white_xy = white[:2] / white.sum()

    def build() -> dict[str, np.ndarray]:
        colour = import_colour()
        primaries = np.array(colour.RGB_COLOURSPACES[cs_name].primaries, float)
        m = np.asarray(colour.normalised_primary_matrix(primaries, white_xy), float)
        return {"primaries": primaries, "rgb_to_xyz": m}

    # white_xy is a function of the cached CMFs and illuminant: the key need not hold it
    data = _colour_data(f"colourspace-{cs_name}-{ill_name}", build)
    primaries, m = data["primaries"], data["rgb_to_xyz"]
    m_inv = np.linalg.inv(m)
    for a in (cmfs, ill, weights, white, m_inv):
        a.flags.writeable = False
    return Colorimetry(
        name=name,
        illuminant_name=ill_name,
        primaries=primaries,
        wavelengths_nm=REFERENCE_WAVELENGTHS_NM,
        cmfs=cmfs,
        illuminant=ill,
        weights=weights,
        white_XYZ=white,
        rgb_to_xyz=m,
        xyz_to_rgb=m_inv,
    )

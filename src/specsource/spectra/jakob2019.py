"""Jakob & Hanika (2019): sigmoid-polynomial spectra from a coefficient table.

Every colour becomes ``S(λ) = ½ + x / (2 √(1 + x²))``, ``x`` a quadratic in
wavelength: smooth, within (0, 1) by construction, three numbers per pixel.
The coefficients come from a precomputed table, built here by a batched
Gauss–Newton solver (all table columns at once, continuation along lightness,
a 5 nm fourth-order forward model for the march and a 1 nm polish), then
interpolated; an optional refinement step (``refine=1``) runs Gauss–Newton
from the interpolated coefficients on the pixel's own colour, which removes
most of the interpolation error (the idea of rgb2spec's ``fetch_opt``).

Two tables per colour space:

- *reflectance*: the 3-D table of the paper, colour-science's layout
  ``[i_max, lightness, j, k]`` (lightness on the paper's smoothstep² scale of
  the maximum component, ``j``/``k`` the ratios of the channels
  ``(i_max + 2) % 3`` and ``(i_max + 1) % 3`` to the maximum), trilinear.
- *emission*: the 2-D slice at maximum component 0.5, bilinear in the two
  ratios.  Emission (``DESIGN.md`` §5, the pbrt-v4 / Mitsuba 3 scheme) uses
  ``s = 2·max(c)`` and ``L(λ) = s · S(λ; c/s) · E_w(λ)``: exact in scale for
  any HDR value, and never outside the table.

Reflectances use the 3-D table where the maximum component exceeds 0.5;
darker ones, by default (``dark="scaled"``), are ``2·max · S(λ; rgb/(2·max))``
from the emission slice — still within [0, 1], continuous at 0.5, and exact in
relative luminance, where the paper's 3-D lookup loses several per cent of the
luminance of dark colours (tens of per cent below 1e-3: invisible in ΔE, not in
flux).  ``dark="table"`` gives the paper's lookup everywhere, which is what
colour-science's ``LUT3D_Jakob2019`` computes on the same table.

Exact cases: black is the zero spectrum; greys ``r = g = b = v`` are the flat
spectrum ``v`` (stored as coefficients 0, i.e. S = ½, with scale 2v); with
``dark="table"``, a reflectance darker than the first non-zero lightness level
is that level's spectrum scaled down (the table's "black" level has no finite
sigmoid solution).

Tables for sRGB are shipped or built once and cached (see
:mod:`specsource.spectra._cache`); other spaces (Rec.2020, ACEScg, Display P3)
are built on first use (tens of seconds) and cached, keyed by a hash of every
input.  Colours a table cannot reach (outside the sigmoid family, which for
wide-gamut reflectances is mostly outside the physical gamut) are counted and
their worst ΔE00 reported in :attr:`SpectralCoefficients.report`.

References
----------
W. Jakob and J. Hanika, "A Low-Dimensional Function Space for Efficient
Spectral Upsampling", Computer Graphics Forum 38(2), 2019.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from specsource.colourspace.colorimetry import delta_E_2000, xyz_to_lab
from specsource.colourspace.spaces import resolve_colourspace
from specsource.errors import OptionError
from specsource.spectra._base import (
    MODES,
    Request,
    UpsampleMethod,
    UpsampleReport,
    begin_request,
)
from specsource.spectra._cache import cache_dir, input_key, load_npz, save_npz
from specsource.spectra._colorimetry import SPECTRAL_COLOURSPACES, Colorimetry, colorimetry
from specsource.spectra._sigmoid import (
    LAMBDA_MAX_NM,
    LAMBDA_MIN_NM,
    ForwardModel,
    gauss_newton,
    grey_coefficients,
    to_dimensional,
    to_dimensionless,
)
from specsource.spectra._sigmoid import refine as refine_coefficients
from specsource.spectra._sigmoid_model import EMISSION_MAX, SigmoidCoefficients, run_lookup

__all__ = [
    "DEFAULT_EMISSION_TABLE_SIZE",
    "DEFAULT_TABLE_SIZE",
    "EMISSION_MAX",
    "JAKOB2019",
    "Jakob2019Table",
    "SigmoidCoefficients",
    "build_jakob2019_table",
    "jakob2019_table",
    "lightness_scale",
    "load_table",
    "packaged_table_path",
    "save_table",
    "upsample_jakob2019",
]

#: Nodes per axis of the 3-D reflectance table.
DEFAULT_TABLE_SIZE = 64
#: Nodes per axis of the 2-D emission table.
DEFAULT_EMISSION_TABLE_SIZE = 256

_KINDS = ("reflectance", "emission")
_ALGORITHM = "specsource.jakob2019 gauss-newton v1"
_NODE_TOLERANCE = 1e-5  # ΔE76 at a node, times min(1, L*) for dark nodes
_C_MAX = 1e5
_MARCH_STEP_NM = 5.0
_MARCH_TOL = 1e-4  # ΔE76 in the 5 nm march (the 1 nm polish does the rest)
_BLACK_C2 = -8192.0  # rgb2spec's constant for black (only for the .coeff export)


def lightness_scale(size: int) -> np.ndarray:
    """The paper's lightness axis: smoothstep(smoothstep(linspace(0, 1, size))).

    Parameters
    ----------
    size
        Number of levels (≥ 2).

    Returns
    -------
    (size,) ndarray
        Maximum-component values of the levels, 0 to 1.
    """
    x = np.linspace(0.0, 1.0, size)
    x = x * x * (3.0 - 2.0 * x)
    return x * x * (3.0 - 2.0 * x)


def _chroma_columns(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 1.0, size)
    ii, jj, kk = (
        a.ravel()
        for a in np.meshgrid(np.arange(3), np.arange(size), np.arange(size), indexing="ij")
    )
    rows = np.arange(len(ii))
    chroma = np.zeros((len(ii), 3))
    chroma[rows, ii] = 1.0
    chroma[rows, (ii + 2) % 3] = s[jj]
    chroma[rows, (ii + 1) % 3] = s[kk]
    return chroma, ii, jj, kk


def _tolerance(lab: np.ndarray) -> np.ndarray:
    return _NODE_TOLERANCE * np.clip(lab[:, 0], 1e-9, 1.0)


@dataclass(frozen=True, eq=False)
class Jakob2019Table:
    """A table of dimensionless sigmoid coefficients for one colour space.

    Parameters
    ----------
    kind
        ``"reflectance"`` (3-D) or ``"emission"`` (2-D slice at max 0.5).
    colourspace
        Canonical working colour space.
    size
        Nodes per axis.
    coefficients : ndarray
        ``(3, size, size, size, 3)`` indexed ``[i_max, lightness, j, k]``, or
        ``(3, size, size, 3)`` indexed ``[i_max, j, k]``; dimensionless
        (normalised wavelength over 360–780 nm).
    residual : ndarray
        ΔE76 of each node's spectrum against the node's colour (1 nm model);
        0 for the black level.
    key
        Hash of the inputs it was built from.
    build_seconds
        Wall time of the build (0 if read from a file of unknown origin).
    lightness : (size,) ndarray or None
        Reflectance table: the maximum-component value of each lightness
        level (:func:`lightness_scale`, or as read from a .coeff file).
    """

    kind: str
    colourspace: str
    size: int
    coefficients: np.ndarray = field(repr=False)
    residual: np.ndarray = field(repr=False)
    key: str
    build_seconds: float = 0.0
    lightness: np.ndarray | None = field(default=None, repr=False)
    _node_planes: tuple[np.ndarray, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.kind == "reflectance" and self.lightness is None:
            object.__setattr__(self, "lightness", lightness_scale(self.size))
        object.__setattr__(self, "_node_planes", _planes(self.coefficients))

    @property
    def levels(self) -> np.ndarray:
        """Reflectance table: :attr:`lightness`, the maximum component of each level.

        Raises
        ------
        OptionError
            For an emission table, which has no levels.
        """
        if self.lightness is None:
            raise OptionError("table", "an emission table has no lightness levels")
        return self.lightness

    @property
    def worst_residual(self) -> float:
        """Largest node ΔE76."""
        return float(self.residual.max())

    @property
    def nbytes(self) -> int:
        """Memory of the coefficients (bytes)."""
        return int(self.coefficients.nbytes)

    def lookup(self, rgb: npt.ArrayLike) -> np.ndarray:
        """Interpolated coefficients, as colour-science's ``RGB_to_coefficients``.

        Parameters
        ----------
        rgb : (..., 3) array_like
            Reflectance table: RGB in [0, 1] (not all zero).  Emission table:
            any RGB ≥ 0, not all zero (only the channel ratios matter).

        Returns
        -------
        (..., 3) ndarray
            Dimensionless coefficients.
        """
        a = np.asarray(rgb, float)
        flat = a.reshape(-1, 3)
        if self.kind == "reflectance":
            out = _lookup_3d(self.coefficients, self.levels, flat, self._node_planes)
        else:
            out = _lookup_2d(self.coefficients, flat, self._node_planes)
        return out.reshape(a.shape)

    def to_colour(self) -> Any:
        """This reflectance table as colour-science's lookup table (via a .coeff file).

        Returns
        -------
        colour.recovery.LUT3D_Jakob2019
        """
        import tempfile

        from specsource.colourspace._colour import import_colour

        colour = import_colour()
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "table.coeff"
            self.write_coeff(path)
            return colour.recovery.LUT3D_Jakob2019().read(path)

    def write_coeff(self, path: str | Path) -> Path:
        """Write a reflectance table as a ``.coeff`` file (colour-science's layout).

        The file holds ``"SPEC"``, the size (int32), the lightness scale and
        the coefficients in nm form (float32, ``[i_max, L, j, k, 3]``), as
        ``colour.recovery.LUT3D_Jakob2019.read`` expects.  The black level holds
        ``(0, 0, -8192)``.

        Parameters
        ----------
        path
            Destination.

        Returns
        -------
        pathlib.Path
        """
        if self.kind != "reflectance":
            raise OptionError("kind", "only a reflectance (3-D) table has a .coeff form")
        path = Path(path)
        c = to_dimensional(self.coefficients)
        c[:, 0] = to_dimensional(np.array([0.0, 0.0, _BLACK_C2]))
        with path.open("wb") as f:
            f.write(b"SPEC")
            f.write(struct.pack("<i", self.size))
            f.write(np.asarray(self.lightness).astype("<f4").tobytes())
            f.write(np.ascontiguousarray(c, "<f4").tobytes())
        return path

    @classmethod
    def read_coeff(cls, path: str | Path, colourspace: str = "sRGB") -> Jakob2019Table:
        """Read a ``.coeff`` file in colour-science's layout.

        Parameters
        ----------
        path
            The file.
        colourspace
            The working space it was built for (not stored in the file).

        Returns
        -------
        Jakob2019Table
            With ``residual`` unknown (NaN) and ``key`` ``"file:<name>"``.
        """
        path = Path(path)
        data = path.read_bytes()
        if data[:4] != b"SPEC" or len(data) < 8:
            raise OptionError("table", f"{path}: not a Jakob 2019 .coeff file (no SPEC magic)")
        size = struct.unpack("<i", data[4:8])[0]
        n = size + 9 * size**3
        if size < 2 or len(data) != 8 + 4 * n:
            raise OptionError("table", f"{path}: size {size} does not match {len(data)} bytes")
        values = np.frombuffer(data, "<f4", count=n, offset=8).astype(float)
        scale = values[:size]
        if not np.allclose(scale, lightness_scale(size), atol=1e-6):
            raise OptionError("table", f"{path}: lightness scale is not smoothstep²")
        coeffs = to_dimensionless(values[size:].reshape(3, size, size, size, 3))
        return cls(
            kind="reflectance",
            colourspace=resolve_colourspace(colourspace),
            size=size,
            coefficients=coeffs,
            residual=np.full(coeffs.shape[:-1], np.nan),
            key=f"file:{path.name}",
            lightness=scale,
        )


def _planes(table: np.ndarray) -> tuple[np.ndarray, ...]:
    """The three coefficients of every node as contiguous 1-D arrays (fast ``take``)."""
    return tuple(np.ascontiguousarray(table[..., q]).ravel() for q in range(3))


def _chroma_coordinates(rgb: np.ndarray, size: int):
    """Maximum channel, its value and the two ratio coordinates in node units."""
    i = np.argmax(rgb, -1)
    m = np.take_along_axis(rgb, i[:, None], 1)[:, 0]
    live = m > 0
    u = np.take_along_axis(rgb, ((i + 2) % 3)[:, None], 1)[:, 0]
    w = np.take_along_axis(rgb, ((i + 1) % 3)[:, None], 1)[:, 0]
    # divide (not multiply by 1/m, which overflows for subnormal m)
    np.divide(u, m, out=u, where=live)
    np.divide(w, m, out=w, where=live)
    u[~live] = 0.0
    w[~live] = 0.0
    u *= size - 1
    w *= size - 1
    np.clip(u, 0.0, size - 1, out=u)
    np.clip(w, 0.0, size - 1, out=w)
    j = np.minimum(u.astype(np.intp), size - 2)
    k = np.minimum(w.astype(np.intp), size - 2)
    return i, m, j, u - j, k, w - k


def _lookup_3d(
    table: np.ndarray, ls: np.ndarray, rgb: np.ndarray, planes: tuple[np.ndarray, ...] | None = None
) -> np.ndarray:
    size = table.shape[1]
    planes = planes or _planes(table)
    i, vmax, j, tj, k, tk = _chroma_coordinates(rgb, size)
    L = np.clip(np.searchsorted(ls, vmax, side="right") - 1, 0, size - 2)
    tl = np.clip((vmax - ls[L]) / (ls[L + 1] - ls[L]), 0.0, 1.0)
    base = ((i * size + L) * size + j) * size + k
    corners = []
    for dl, wl in ((0, 1.0 - tl), (1, tl)):
        for dj, wj in ((0, 1.0 - tj), (1, tj)):
            wlj = wl * wj
            for dk, wk in ((0, 1.0 - tk), (1, tk)):
                corners.append((base + (dl * size + dj) * size + dk, wlj * wk))
    out = np.empty((len(rgb), 3))
    for q, plane in enumerate(planes):
        acc = np.zeros(len(rgb))
        for idx, w in corners:
            acc += w * plane.take(idx)
        out[:, q] = acc
    return out


def _lookup_2d(
    table: np.ndarray, rgb: np.ndarray, planes: tuple[np.ndarray, ...] | None = None
) -> np.ndarray:
    size = table.shape[1]
    planes = planes or _planes(table)
    i, _, j, tj, k, tk = _chroma_coordinates(rgb, size)
    base = (i * size + j) * size + k
    w00 = (1.0 - tj) * (1.0 - tk)
    w10 = tj * (1.0 - tk)
    w01 = (1.0 - tj) * tk
    w11 = tj * tk
    out = np.empty((len(rgb), 3))
    for q, c in enumerate(planes):
        out[:, q] = (
            w00 * c.take(base)
            + w10 * c.take(base + size)
            + w01 * c.take(base + 1)
            + w11 * c.take(base + size + 1)
        )
    return out


# --------------------------------------------------------------------------
# Building
# --------------------------------------------------------------------------
def _table_inputs(cm: Colorimetry, kind: str, size: int) -> dict[str, Any]:
    return {
        "algorithm": _ALGORITHM,
        "kind": kind,
        "size": size,
        "t_range_nm": (LAMBDA_MIN_NM, LAMBDA_MAX_NM),
        "node_tolerance": _NODE_TOLERANCE,
        "c_max": _C_MAX,
        "emission_max": EMISSION_MAX if kind == "emission" else None,
        **cm.fingerprint(),
    }


def _default_size(kind: str) -> int:
    return DEFAULT_TABLE_SIZE if kind == "reflectance" else DEFAULT_EMISSION_TABLE_SIZE


def _check_kind_size(kind: str, size: int | None) -> int:
    if kind not in _KINDS:
        raise OptionError(
            "kind", f"unknown table kind {kind!r}; expected one of {', '.join(_KINDS)}"
        )
    size = _default_size(kind) if size is None else size
    if not isinstance(size, (int, np.integer)) or isinstance(size, bool) or not 4 <= size <= 1024:
        option = "table_size" if kind == "reflectance" else "slice_size"
        raise OptionError(option, f"{size!r}; expected an integer from 4 to 1024")
    return int(size)


def build_jakob2019_table(
    colourspace: str = "sRGB",
    kind: str = "reflectance",
    size: int | None = None,
    *,
    progress: Callable[[float], None] | None = None,
) -> Jakob2019Table:
    """Solve a coefficient table (no caching; see :func:`jakob2019_table`).

    Parameters
    ----------
    colourspace
        Working colour space (``"sRGB"``, ``"Rec.2020"``, ``"ACEScg"``, ``"Display P3"``).
    kind
        ``"reflectance"`` (3-D, default size 64: ≈ 15 s on 2 cores) or
        ``"emission"`` (2-D, default size 256).
    size
        Nodes per axis.
    progress
        Called with the fraction done (0–1) now and then.

    Returns
    -------
    Jakob2019Table
    """
    size = _check_kind_size(kind, size)
    cm = colorimetry(colourspace)
    t0 = time.perf_counter()
    fine = ForwardModel.from_colorimetry(cm, 1.0)
    coarse = ForwardModel.from_colorimetry(cm, _MARCH_STEP_NM)
    report = progress or (lambda f: None)
    M = cm.rgb_to_xyz
    chroma, _, _, _ = _chroma_columns(size)
    ncol = len(chroma)

    def lab(rgb: np.ndarray, model: ForwardModel) -> np.ndarray:
        return model.lab(rgb @ M.T)

    if kind == "reflectance":
        ls = lightness_scale(size)
        start = max(size // 5, 1)
        c = grey_coefficients(np.full(ncol, ls[start]))
        for f in np.linspace(0.0, 1.0, 9)[1:-1]:  # from grey to the chroma
            target = ls[start] * (f * chroma + (1.0 - f))
            c, _ = gauss_newton(lab(target, coarse), c, coarse, 30, 1e-3, _C_MAX)
        levels = np.zeros((size, ncol, 3))
        order = [*range(start, size), *range(start - 1, 0, -1)]
        for n_done, L in enumerate(order):
            if L == start - 1:
                c = levels[start].copy()
            target = lab(ls[L] * chroma, coarse)
            c, _ = gauss_newton(
                target, c, coarse, 30, _MARCH_TOL * _tolerance(target) / _NODE_TOLERANCE, _C_MAX
            )
            levels[L] = c
            report(0.6 * (n_done + 1) / len(order))
        rgb = (ls[1:, None, None] * chroma[None]).reshape(-1, 3)
        target = lab(rgb, fine)
        polished, err = gauss_newton(
            target, levels[1:].reshape(-1, 3), fine, 10, _tolerance(target), _C_MAX
        )
        levels[1:] = polished.reshape(size - 1, ncol, 3)
        node_err = np.zeros((size, ncol))
        node_err[1:] = err.reshape(size - 1, ncol)
        # level 0 (black) is never interpolated by this package; keep level 1
        levels[0] = levels[1]
        coeffs: np.ndarray = levels.reshape(size, 3, size, size, 3).transpose(1, 0, 2, 3, 4)
        residual: np.ndarray = node_err.reshape(size, 3, size, size).transpose(1, 0, 2, 3)
    else:
        c = np.zeros((ncol, 3))  # S = 1/2: the grey at the slice
        steps = 8
        for n_done, f in enumerate(np.linspace(0.0, 1.0, steps + 1)[1:]):
            target = lab(EMISSION_MAX * (f * chroma + (1.0 - f)), coarse)
            tol = _tolerance(target) if f == 1.0 else 1e-3
            c, _ = gauss_newton(target, c, coarse, 30, tol, _C_MAX)
            report(0.6 * (n_done + 1) / steps)
        target = lab(EMISSION_MAX * chroma, fine)
        c, err = gauss_newton(target, c, fine, 10, _tolerance(target), _C_MAX)
        coeffs = c.reshape(3, size, size, 3)
        residual = err.reshape(3, size, size)
    report(1.0)
    return Jakob2019Table(
        kind=kind,
        colourspace=cm.name,
        size=size,
        coefficients=np.ascontiguousarray(coeffs),
        residual=np.ascontiguousarray(residual),
        key=input_key(_table_inputs(cm, kind, size)),
        build_seconds=time.perf_counter() - t0,
    )


_TABLES: dict[str, Jakob2019Table] = {}


def _slug(name: str) -> str:
    return "".join(ch for ch in name if ch.isalnum())


def _file_name(cs: str, kind: str, size: int) -> str:
    return f"jakob2019_{_slug(cs)}_{kind}{size}.npz"


def save_table(table: Jakob2019Table, path: str | Path, dtype: npt.DTypeLike = np.float64) -> Path:
    """Save a table as ``.npz``, atomically, with its key.

    Parameters
    ----------
    table
        The table.
    path
        Destination ``.npz`` (its directory is created).
    dtype
        Precision of the stored coefficients (the residuals are stored as float16).

    Returns
    -------
    pathlib.Path
    """
    meta = {
        "key": table.key,
        "kind": table.kind,
        "colourspace": table.colourspace,
        "size": table.size,
        "build_seconds": table.build_seconds,
        "algorithm": _ALGORITHM,
    }
    arrays = {
        "coefficients": table.coefficients.astype(dtype),
        "residual": table.residual.astype(np.float16),  # a diagnostic: half is enough
    }
    return save_npz(Path(path), arrays, meta)


def load_table(path: str | Path, key: str | None = None) -> Jakob2019Table | None:
    """Read a table saved by :func:`save_table`.

    Parameters
    ----------
    path
        The ``.npz``.
    key
        If given, the file's key must equal it.

    Returns
    -------
    Jakob2019Table or None
        ``None`` if the file is missing, unreadable or of another key.
    """
    got = load_npz(Path(path), key)
    if got is None:
        return None
    arrays, meta = got
    return Jakob2019Table(
        kind=meta["kind"],
        colourspace=meta["colourspace"],
        size=int(meta["size"]),
        coefficients=np.asarray(arrays["coefficients"], float),
        residual=np.asarray(arrays["residual"], float),
        key=meta["key"],
        build_seconds=float(meta.get("build_seconds", 0.0)),
    )


def packaged_table_path(colourspace: str, kind: str, size: int) -> Path:
    """Where a table shipped inside the package would be.

    Parameters
    ----------
    colourspace
        Canonical working colour space.
    kind
        ``"reflectance"`` or ``"emission"``.
    size
        Nodes per axis.

    Returns
    -------
    pathlib.Path
        In ``specsource/spectra/data`` (the file need not exist).
    """
    return Path(str(resources.files("specsource.spectra") / "data")) / _file_name(
        colourspace, kind, size
    )


def jakob2019_table(
    colourspace: str = "sRGB",
    kind: str = "reflectance",
    size: int | None = None,
    *,
    progress: Callable[[float], None] | None = None,
) -> Jakob2019Table:
    """The table for a colour space: from memory, the package, the cache, or built.

    A built table is saved in :func:`~specsource.spectra._cache.cache_dir`
    under a name holding the hash of its inputs, so any change of colorimetry,
    size or solver gives a new table.

    Parameters
    ----------
    colourspace
        Working colour space.
    kind
        ``"reflectance"`` or ``"emission"``.
    size
        Nodes per axis (default 64 and 256).
    progress
        Passed to :func:`build_jakob2019_table` if a build is needed.

    Returns
    -------
    Jakob2019Table
    """
    size = _check_kind_size(kind, size)
    cm = colorimetry(colourspace)
    key = input_key(_table_inputs(cm, kind, size))
    if key in _TABLES:
        return _TABLES[key]
    name = _file_name(cm.name, kind, size)
    table = load_table(packaged_table_path(cm.name, kind, size), key)
    cached = cache_dir() / name.replace(".npz", f"-{key}.npz")
    if table is None:
        table = load_table(cached, key)
    if table is None:
        table = build_jakob2019_table(cm.name, kind, size, progress=progress)
        try:
            save_table(table, cached)
        except OSError as e:  # a read-only cache only costs a rebuild next time
            import warnings

            from specsource.errors import SpecsourceWarning

            warnings.warn(
                f"{cached}: cannot cache the Jakob 2019 table ({e}); set SPECSOURCE_CACHE_DIR",
                SpecsourceWarning,
                stacklevel=2,
            )
    _TABLES[key] = table
    return table


_DARK_MODES = ("scaled", "table")


def upsample_jakob2019(
    rgb: npt.ArrayLike,
    *,
    colourspace: str = "sRGB",
    mode: str = "emission",
    illuminant: str | None = None,
    white_luminance_cd_m2: float | None = None,
    dtype: npt.DTypeLike | None = None,
    refine: int = 0,
    table_size: int | None = None,
    slice_size: int | None = None,
    refine_step_nm: float = 3.0,
    dark: str = "scaled",
    check_gamut: bool | None = None,
    delta_E_threshold: float = 1.0,
    table: Jakob2019Table | None = None,
) -> SigmoidCoefficients:
    """Upsample linear RGB with the Jakob & Hanika (2019) sigmoid model.

    Parameters
    ----------
    rgb : (..., 3) array_like
        Linear RGB of ``colourspace``, ≥ 0 (≤ 1 for reflectance), finite.
    colourspace
        ``"sRGB"``, ``"Rec.2020"``, ``"ACEScg"`` or ``"Display P3"``.
    mode
        ``"emission"``: ``L = s · S(λ; rgb/s) · E_w(λ)``, ``s = 2·max(rgb)``
        (2-D table); ``"reflectance"``: a reflectance within [0, 1] (see
        ``dark``), times ``illuminant`` if given.
    illuminant
        Reflectance mode only: a scene illuminant (colour-science name, e.g.
        ``"D65"``, ``"A"``, ``"FL2"``), normalised to ``Y = 1``.
    white_luminance_cd_m2
        If given, spectra are radiance in W·m⁻²·sr⁻¹·nm⁻¹ for which RGB
        (1, 1, 1) (or the white reflector) has this luminance (cd/m²);
        otherwise relative units (``Y = 1``).
    dtype
        float32 or float64 (default: float32 for float32 input).
    refine
        Gauss–Newton steps from the interpolated coefficients (0–10; one step
        brings the 17³ sRGB grid from ΔE00 ≤ 0.11 to ≤ 0.002).
    table_size
        Nodes per axis of the 3-D reflectance table (default 64).
    slice_size
        Nodes per axis of the 2-D emission slice (default 256), used for
        emission and for dark reflectances.
    refine_step_nm
        Wavelength step of the refinement's forward model: 1 nm (the exact
        reference) or a divisor of 420 nm; the default 3 nm (a fourth-order
        quadrature of the 1 nm sums) is as accurate on the sRGB cube and 2×
        faster.
    dark
        Reflectances whose maximum component is at most 0.5:
        ``"scaled"`` (default) — ``2·max · S(λ; rgb/(2·max))`` from the
        emission slice (pbrt-v4's unbounded scheme; still within [0, 1],
        continuous at 0.5, exact in relative luminance); ``"table"`` — the
        paper's 3-D lookup everywhere (what colour-science's
        ``LUT3D_Jakob2019`` returns), whose dark spectra lose luminance (a
        few % below 0.01, tens of % below 1e-3; invisible in ΔE but not in
        flux).  Below the table's first non-zero level the spectrum is that
        level's, scaled.
    check_gamut
        Measure every pixel's round-trip ΔE00 and count those above
        ``delta_E_threshold`` (default: for every space but sRGB, whose tables
        reach the whole cube).
    delta_E_threshold
        ΔE00 above which a pixel counts as unreachable.
    table
        Use this table instead of the cached one (e.g. from
        :meth:`Jakob2019Table.read_coeff`): a 3-D table for reflectance
        (with ``dark="table"`` it serves every pixel), a 2-D one for emission.

    Returns
    -------
    SigmoidCoefficients
    """
    req = begin_request(JAKOB2019, rgb, colourspace, mode, illuminant, white_luminance_cd_m2, dtype)
    if (
        isinstance(refine, bool)
        or not isinstance(refine, (int, np.integer))
        or not 0 <= refine <= 10
    ):
        raise OptionError("refine", f"{refine!r}; expected an integer number of steps 0–10")
    if dark not in _DARK_MODES:
        raise OptionError("dark", f"{dark!r}; expected one of {', '.join(_DARK_MODES)}")
    if not (np.isfinite(delta_E_threshold) and delta_E_threshold > 0):
        raise OptionError("delta_E_threshold", f"{delta_E_threshold!r}; expected a positive number")
    cs = req.colorimetry.name
    if table is not None and table.colourspace != cs:
        raise OptionError("table", f"a table for {table.colourspace}; expected one for {cs}")
    slice_table: Jakob2019Table | None
    cube_table: Jakob2019Table | None
    if req.mode == "emission":
        if table is not None and table.kind != "emission":
            raise OptionError("table", f"a {table.kind} table; emission needs an emission table")
        slice_table, cube_table = table or jakob2019_table(cs, "emission", slice_size), None
    elif table is not None:
        if table.kind == "emission":
            slice_table, cube_table = table, None
            if req.rgb.size and req.rgb.max() > EMISSION_MAX and len(req.rgb):
                raise OptionError(
                    "table",
                    "an emission table serves reflectances with max ≤ 0.5 only; give a "
                    "reflectance table",
                )
        else:
            cube_table = table
            slice_table = None if dark == "table" else jakob2019_table(cs, "emission", slice_size)
    else:
        cube_table = jakob2019_table(cs, "reflectance", table_size)
        slice_table = None if dark == "table" else jakob2019_table(cs, "emission", slice_size)
    model = None
    if refine:
        try:
            model = ForwardModel.from_colorimetry(req.colorimetry, float(refine_step_nm))
        except ValueError:
            raise OptionError(
                "refine_step_nm", f"{refine_step_nm!r}; expected 1 or a divisor of 420 nm"
            ) from None
    if check_gamut is None:
        check_gamut = cs != "sRGB"
    source = None
    if not refine:
        # the integrals re-run the lookup on this RGB: keep the request's array where it is
        # ours or read-only, a float32 copy of the caller's writeable array otherwise
        given = np.asarray(rgb)
        source = req.rgb
        if np.may_share_memory(source, given) and source.flags.writeable:
            source = source.astype(np.float32)
    tables = (slice_table, cube_table)
    if source is not None and source is req.rgb and not check_gamut:
        # Nothing reads the coefficients before rays are drawn (the integrals come from
        # the same RGB and the tables): look them up then, on the same array.
        report = _report(
            req, _NO_ARRAY, _NO_ARRAY, False, float(delta_E_threshold),
            [t for t in tables if t is not None],
        )  # fmt: skip
        return SigmoidCoefficients.from_request(
            req,
            report,
            coefficients=_NO_ARRAY,
            scale=_NO_ARRAY,
            source=source,
            tables=tables,
            lookup=partial(_deferred_coefficients, req, slice_table, cube_table),
        )
    coeffs, scale = _coefficients(req, slice_table, cube_table, model, int(refine))
    report = _report(
        req,
        coeffs,
        scale,
        bool(check_gamut),
        float(delta_E_threshold),
        [t for t in tables if t is not None],
    )
    return SigmoidCoefficients.from_request(
        req,
        report,
        coefficients=coeffs.astype(req.dtype, copy=False),
        scale=scale.astype(req.dtype, copy=False),
        source=source,
        tables=tables,
    )


#: The placeholder of a deferred lookup's arrays (never read).
_NO_ARRAY = np.zeros(0)


def _deferred_coefficients(
    req: Request, slice_table: Jakob2019Table | None, cube_table: Jakob2019Table | None
) -> tuple[np.ndarray, np.ndarray]:
    """The coefficients and scales of an unrefined request, in its dtype (the deferred
    lookup of :class:`SigmoidCoefficients`)."""
    coeffs, scale = _coefficients(req, slice_table, cube_table, None, 0)
    return coeffs.astype(req.dtype, copy=False), scale.astype(req.dtype, copy=False)


#: The registry entry of :func:`upsample_jakob2019`.
JAKOB2019 = UpsampleMethod(
    name="jakob2019",
    function=upsample_jakob2019,
    options=(
        "refine",
        "table_size",
        "slice_size",
        "refine_step_nm",
        "dark",
        "check_gamut",
        "delta_E_threshold",
        "table",
    ),
    modes=MODES,
    colourspaces=tuple(SPECTRAL_COLOURSPACES),
    summary="Jakob & Hanika 2019 sigmoid table: smooth, bounded, scale-exact emission",
)


_CHUNK = 1 << 16
_SHARP = 50.0  # |c| above which a sigmoid's edge is narrower than the 5 nm screen resolves


def _coefficients(
    req: Request,
    slice_table: Jakob2019Table | None,
    cube_table: Jakob2019Table | None,
    model: ForwardModel | None,
    refine: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (n, 3) and scales (n,) such that base = scale · S(c).

    The lookup is one compiled pass (:func:`~specsource.spectra._kernels.jakob_lookup`)
    writing the model's dtype directly; refinement works on float64 chunks.
    """
    rgb = req.rgb
    n = len(rgb)
    dt = np.float64 if model is not None else req.dtype
    coeffs = np.empty((n, 3), dt)
    scale = np.empty(n, dt)
    if n:
        run_lookup(
            rgb, None, slice_table, cube_table, None, None, np.zeros(3), coeffs, scale, False
        )
    if model is not None and n:
        M = req.colorimetry.rgb_to_xyz
        grey = (rgb[:, 0] == rgb[:, 1]) & (rgb[:, 1] == rgb[:, 2])
        idx = np.flatnonzero(~grey)
        for a in range(0, idx.size, _CHUNK):
            sub = idx[a : a + _CHUNK]
            t = np.asarray(rgb[sub], np.float64) / scale[sub, None]
            coeffs[sub] = refine_coefficients(
                model.lab(t @ M.T), coeffs[sub], model, refine, _C_MAX
            )
    return coeffs, scale


def _report(
    req: Request,
    coeffs: np.ndarray,
    scale: np.ndarray,
    check: bool,
    threshold: float,
    tables: list[Jakob2019Table],
) -> UpsampleReport:
    worst_node = max(t.worst_residual for t in tables) if tables else 0.0
    if not check:
        return req.report(
            delta_E_threshold=threshold,
            notes=(f"gamut not checked; worst table node ΔE76 {worst_node:.2g}",),
        )
    cm = req.colorimetry
    coarse = ForwardModel.from_colorimetry(cm, _MARCH_STEP_NM)
    fine = ForwardModel.from_colorimetry(cm, 1.0)
    white = cm.white_XYZ

    def delta_e(model: ForwardModel, idx: np.ndarray) -> np.ndarray:
        got = model.xyz(coeffs[idx]) * scale[idx, None]
        want = req.rgb[idx] @ cm.rgb_to_xyz.T
        grey = np.all(coeffs[idx] == 0, -1)  # closed-form greys are exact
        got[grey] = want[grey]
        if req.mode == "emission":  # chromaticity at Y = 1: scale-free
            yw = np.where(want[:, 1] > 0, want[:, 1], 1.0)[:, None]
            got, want = got / yw, want / yw
        return delta_E_2000(xyz_to_lab(got, white), xyz_to_lab(want, white))

    live = np.flatnonzero(scale > 0)
    worst = 0.0
    count = 0
    for a in range(0, live.size, _CHUNK):
        idx = live[a : a + _CHUNK]
        dE = delta_e(coarse, idx)
        # the 5 nm screen is within ~0.01 of the reference for smooth spectra;
        # candidates and sharp (large-coefficient) spectra are measured at 1 nm
        near = (dE > 0.25 * threshold) | (np.abs(coeffs[idx]).max(-1) > _SHARP)
        if near.any():
            dE[near] = delta_e(fine, idx[near])
        count += int(np.sum(dE > threshold))
        worst = max(worst, float(dE.max(initial=0.0)))
    note = "ΔE00 against the 1 nm reference (screened with a 5 nm quadrature)"
    if req.mode == "emission":
        note += ", after normalising to Y = 1"
    return req.report(
        n_unreachable=count,
        worst_delta_E=worst,
        delta_E_threshold=threshold,
        notes=(note,),
    )

"""Refractive index of optical glasses: optiland's database, or a small built-in table.

:func:`refractive_index` returns ``n(λ)`` for a glass named like ``"N-BK7"`` or
``"F2:schott"`` (name, optionally a colon and the catalogue; the catalogue defaults to
``schott``).  When optiland (the ``verify`` extra) is installed its bundled
refractiveindex.info database answers; otherwise, or for a glass optiland does not
know, the built-in Sellmeier table below does:

==========  ============================================================  =======
glass       Sellmeier ``B1, B2, B3; C1, C2, C3`` (``C`` in µm²), Schott    ``n_d``
==========  ============================================================  =======
``N-BK7``   1.03961212, 0.231792344, 1.01046945;                          1.51680
            0.00600069867, 0.0200179144, 103.560653
``F2``      1.34533359, 0.209073176, 0.937357162;                         1.62004
            0.00997743871, 0.0470450767, 111.886764
``N-SF11``  1.73759695, 0.313747346, 1.89878101;                          1.78472
            0.013188707, 0.0623068142, 155.23629
==========  ============================================================  =======

(Schott optical glass data sheets; ``n² = 1 + Σ Bᵢ λ² / (λ² − Cᵢ)`` with λ in µm.)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cache
from typing import Literal

import numpy as np

from specsource.errors import OptionError

__all__ = [
    "FRAUNHOFER_NM",
    "SELLMEIER_SCHOTT",
    "Glass",
    "abbe_number",
    "get_glass",
    "refractive_index",
    "sellmeier_index",
]

#: Fraunhofer lines used for ``n_d`` and the Abbe number, nm.
FRAUNHOFER_NM: dict[str, float] = {"F": 486.1327, "d": 587.5618, "C": 656.2725, "e": 546.0740}

#: Schott Sellmeier coefficients ``(B1, B2, B3, C1, C2, C3)``, ``C`` in µm².
SELLMEIER_SCHOTT: dict[str, tuple[float, float, float, float, float, float]] = {
    "N-BK7": (1.03961212, 0.231792344, 1.01046945, 0.00600069867, 0.0200179144, 103.560653),
    "F2": (1.34533359, 0.209073176, 0.937357162, 0.00997743871, 0.0470450767, 111.886764),
    "N-SF11": (1.73759695, 0.313747346, 1.89878101, 0.013188707, 0.0623068142, 155.23629),
}

Source = Literal["auto", "optiland", "builtin"]


def sellmeier_index(
    wavelength_nm: np.ndarray | float, coefficients: tuple[float, ...]
) -> np.ndarray:
    """Three-term Sellmeier index ``n(λ)``.

    Parameters
    ----------
    wavelength_nm : array_like
        Vacuum wavelength, nm.
    coefficients
        ``(B1, B2, B3, C1, C2, C3)`` with ``C`` in µm².

    Returns
    -------
    ndarray of float64
        Refractive index, same shape as ``wavelength_nm``.
    """
    lam2 = (np.asarray(wavelength_nm, np.float64) * 1e-3) ** 2
    b1, b2, b3, c1, c2, c3 = coefficients
    n2 = 1.0 + b1 * lam2 / (lam2 - c1) + b2 * lam2 / (lam2 - c2) + b3 * lam2 / (lam2 - c3)
    return np.sqrt(n2)


def _split_name(name: str) -> tuple[str, str]:
    if not isinstance(name, str) or not name.strip():
        raise OptionError(
            "--glass", f"expected a glass name such as N-BK7 or F2:schott, got {name!r}"
        )
    glass, _, catalogue = name.strip().partition(":")
    return glass.strip(), (catalogue.strip() or "schott")


def _builtin_key(glass: str) -> str | None:
    key = glass.upper().replace(" ", "")
    for known in SELLMEIER_SCHOTT:
        if key in (known, known.replace("-", "")):
            return known
    return None


@dataclass(frozen=True)
class Glass:
    """A glass whose index can be evaluated at any wavelength.

    Attributes
    ----------
    name
        Glass name as the catalogue spells it (``"N-BK7"``).
    catalogue
        Catalogue (``"schott"``...).
    source
        ``"optiland"`` (its material database) or ``"builtin"`` (the Sellmeier table).
    """

    name: str
    catalogue: str
    source: str
    _material: object = None

    def n(self, wavelength_nm: np.ndarray | float) -> np.ndarray:
        """Refractive index at ``wavelength_nm`` (vacuum, nm), float64 array."""
        lam = np.asarray(wavelength_nm, np.float64)
        if self.source == "builtin":
            return sellmeier_index(lam, SELLMEIER_SCHOTT[self.name])
        flat = lam.reshape(-1)
        values = np.asarray(self._material.n(flat * 1e-3), np.float64).reshape(-1)  # type: ignore[attr-defined]
        if values.size == 1 and flat.size != 1:
            values = np.full(flat.size, values[0])
        return values.reshape(lam.shape)

    @property
    def n_d(self) -> float:
        """Index at the helium d line (587.5618 nm)."""
        return float(self.n(FRAUNHOFER_NM["d"]))

    @property
    def abbe_number(self) -> float:
        """``V_d = (n_d − 1) / (n_F − n_C)``."""
        return abbe_number(self)

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly description."""
        return {
            "glass": self.name,
            "catalogue": self.catalogue,
            "index_source": self.source,
            "n_d": self.n_d,
            "abbe_number": self.abbe_number,
        }


@cache
def _optiland_material(glass: str, catalogue: str) -> object | None:
    try:
        from optiland.materials import Material
    except ImportError:
        return None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            material = Material(glass, catalogue)
            material.n(np.array([0.5876]))
    except (ValueError, KeyError, LookupError, OSError):  # unknown name or catalogue
        return None
    for w in caught:
        # optiland warns when it resolves a name by a fuzzy match: not the glass asked for
        if type(w.message).__name__ == "OptilandMaterialWarning":
            return None
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return material


def get_glass(name: str, source: Source = "auto") -> Glass:
    """Look a glass up by name.

    Parameters
    ----------
    name
        ``"NAME"`` or ``"NAME:catalogue"`` (catalogue defaults to ``schott``),
        e.g. ``"N-BK7"``, ``"F2:schott"``, ``"N-SF11"``.
    source
        ``"auto"`` (optiland when installed and it knows the glass, else the built-in
        table), ``"optiland"`` or ``"builtin"``.

    Returns
    -------
    Glass

    Raises
    ------
    OptionError
        If no source knows the glass (the message lists the built-in ones).
    """
    glass, catalogue = _split_name(name)
    if source not in ("auto", "optiland", "builtin"):
        raise OptionError(
            "--glass", f"index source: expected auto, optiland or builtin, got {source!r}"
        )
    if source in ("auto", "optiland"):
        material = _optiland_material(glass, catalogue.lower())
        if material is not None:
            return Glass(glass, catalogue.lower(), "optiland", material)
        if source == "optiland":
            raise OptionError(
                "--glass",
                f"optiland does not know {glass!r} in catalogue {catalogue!r} "
                "(or optiland is not installed: pip install 'specsource[verify]')",
            )
    key = _builtin_key(glass)
    if key is None or catalogue.lower() != "schott":
        raise OptionError(
            "--glass",
            f"unknown glass {name!r}; without optiland the built-in glasses are "
            f"{', '.join(SELLMEIER_SCHOTT)} (Schott)",
        )
    return Glass(key, "schott", "builtin")


def refractive_index(
    glass: str | Glass, wavelength_nm: np.ndarray | float, source: Source = "auto"
) -> np.ndarray:
    """``n(λ)`` of a glass.

    Parameters
    ----------
    glass
        A name for :func:`get_glass`, or a :class:`Glass`.
    wavelength_nm : array_like
        Vacuum wavelength, nm.
    source
        As :func:`get_glass`.

    Returns
    -------
    ndarray of float64
    """
    g = glass if isinstance(glass, Glass) else get_glass(glass, source)
    return g.n(wavelength_nm)


def abbe_number(glass: str | Glass) -> float:
    """Abbe number ``V_d = (n_d − 1)/(n_F − n_C)`` of a glass."""
    g = glass if isinstance(glass, Glass) else get_glass(glass)
    n_f, n_d, n_c = g.n(np.array([FRAUNHOFER_NM[k] for k in "FdC"]))
    v = (n_d - 1.0) / (n_f - n_c)
    if not math.isfinite(v):  # pragma: no cover - a glass without dispersion
        raise OptionError("--glass", f"{g.name} has no dispersion between F and C")
    return float(v)

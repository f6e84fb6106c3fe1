"""A paraxial ideal lens at the target plane (NumPy only), optionally with a glass's dispersion.

The lens is perfect in the tangent (paraxial) sense, like a ray tracer's "paraxial surface":
a ray crossing the lens plane at ``(x, y)`` with slopes ``(u, v) = (l/n, m/n)`` leaves it with

    u' = u − x / f(λ) ,   v' = v − y / f(λ)

so every point of a plane at distance ``s_o`` is imaged, without aberration and for any field
angle, onto the conjugate plane ``s_i = f·s_o/(s_o − f)`` with magnification
``m = −s_i/s_o``.  Without a glass ``f`` is the same for every wavelength.  With ``glass`` the
lens is a *chromatic thin lens*: ``f(λ) = f_d · (n_d − 1)/(n(λ) − 1)``, where ``f_d`` is the
focal length at the d line (587.56 nm) and ``n(λ)`` the glass's index
(:mod:`specsource.preview.glass`); the image plane stays at the conjugate for the focus
wavelength (default: the d line), so other wavelengths are out of focus, with the
longitudinal chromatic aberration ``f_F − f_C ≈ −f/V``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from specsource.errors import OptionError
from specsource.preview.base import MISSED, OK, OpticalSystem, TraceOutput
from specsource.preview.geometry import RenderGeometry
from specsource.preview.glass import FRAUNHOFER_NM, Glass, get_glass

__all__ = ["IdealLens", "ideal_lens_transfer"]


def ideal_lens_transfer(
    position_mm: np.ndarray, direction: np.ndarray, focal_length_mm: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Refract rays at an ideal lens in the plane ``z = 0`` of its own frame.

    Parameters
    ----------
    position_mm : (N, 3) ndarray
        A point on each ray (lens frame, mm); rays are first carried to ``z = 0``.
    direction : (N, 3) ndarray
        Unit directions (lens frame).
    focal_length_mm : float or (N,) ndarray
        Focal length per ray, mm.

    Returns
    -------
    position_mm : (N, 3) ndarray
        Crossing points with the lens plane.
    direction : (N, 3) ndarray
        Unit directions after the lens.
    forward : (N,) ndarray of bool
        Rays travelling towards +z (the others cannot cross the lens and are left as NaN).
    """
    p = np.asarray(position_mm, np.float64)
    d = np.asarray(direction, np.float64)
    forward = d[:, 2] > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        dz = np.where(forward, d[:, 2], np.nan)
        t = -p[:, 2] / dz
        x = p[:, 0] + t * d[:, 0]
        y = p[:, 1] + t * d[:, 1]
        inv_f = 1.0 / np.asarray(focal_length_mm, np.float64)
        u = d[:, 0] / dz - x * inv_f
        v = d[:, 1] / dz - y * inv_f
        norm = np.sqrt(u * u + v * v + 1.0)
    out_p = np.column_stack([x, y, np.zeros_like(x)])
    out_d = np.column_stack([u / norm, v / norm, 1.0 / norm])
    return out_p, out_d, forward


class IdealLens(OpticalSystem):
    """A paraxial ideal lens at the target plane.

    Parameters
    ----------
    focal_length_mm
        Focal length, mm (at the d line when ``glass`` is given).
    glass
        Glass name (``"N-BK7"``, ``"F2:schott"``...) for a chromatic thin lens, or None.
    focus_wavelength_nm
        Wavelength whose conjugate plane is the image plane (default: the d line).
    index_source
        Where ``n(λ)`` comes from: ``"auto"``, ``"optiland"`` or ``"builtin"``.
    """

    name = "ideal"

    def __init__(
        self,
        focal_length_mm: float = 50.0,
        *,
        glass: str | Glass | None = None,
        focus_wavelength_nm: float | None = None,
        index_source: str = "auto",
    ) -> None:
        f = _positive(focal_length_mm, "--focal-length")
        self.focal_length_mm = f
        self.glass: Glass | None = (
            glass if isinstance(glass, Glass) or glass is None else get_glass(glass, index_source)  # type: ignore[arg-type]
        )
        self.focus_wavelength_nm = (
            FRAUNHOFER_NM["d"]
            if focus_wavelength_nm is None
            else _positive(focus_wavelength_nm, "--focus-wavelength")
        )
        self._n_d_minus_1 = self.glass.n_d - 1.0 if self.glass is not None else None
        self.object_distance_mm: float | None = None
        self.image_z_mm = f

    def focal_length_at(self, wavelength_nm: np.ndarray | float) -> np.ndarray:
        """``f(λ)`` in mm (constant without a glass)."""
        lam = np.asarray(wavelength_nm, np.float64)
        if self.glass is None:
            return np.full(lam.shape, self.focal_length_mm)
        # few distinct wavelengths in most sources: evaluate the index once per value
        values, inverse = np.unique(lam.reshape(-1), return_inverse=True)
        n = self.glass.n(values)
        f = self.focal_length_mm * self._n_d_minus_1 / (n - 1.0)  # type: ignore[operator]
        return f[inverse].reshape(lam.shape)

    def prepare(self, geometry: RenderGeometry) -> None:
        """Put the image plane at the conjugate of the object for the focus wavelength."""
        f = float(self.focal_length_at(self.focus_wavelength_nm))
        s_o = geometry.object_distance_mm
        self.object_distance_mm = s_o
        if s_o is None:
            self.image_z_mm = f
            return
        if s_o <= f:
            raise OptionError(
                "--object-distance",
                f"the object ({s_o:g} mm away) is inside the focal length ({f:g} mm): "
                "no real image; expected an object distance larger than the focal length",
            )
        self.image_z_mm = f * s_o / (s_o - f)

    @property
    def magnification(self) -> float:
        """Lateral magnification ``−s_i/s_o`` at the focus wavelength (0 at infinity)."""
        if self.object_distance_mm is None:
            return 0.0
        return -self.image_z_mm / self.object_distance_mm

    def trace(
        self, position_mm: np.ndarray, direction: np.ndarray, wavelength_nm: np.ndarray
    ) -> TraceOutput:
        """Refract at the lens (see :func:`ideal_lens_transfer`); nothing is vignetted."""
        f = self.focal_length_at(wavelength_nm) if self.glass is not None else self.focal_length_mm
        p, d, forward = ideal_lens_transfer(position_mm, direction, f)
        status = np.where(forward, OK, MISSED).astype(np.uint8)
        return TraceOutput(p, d, forward.astype(np.float64), status)

    def describe(self) -> dict[str, Any]:
        """JSON-friendly description."""
        out: dict[str, Any] = {
            "name": self.name,
            "focal_length_mm": self.focal_length_mm,
            "focus_wavelength_nm": self.focus_wavelength_nm,
            "object_distance_mm": self.object_distance_mm,
            "image_distance_mm": self.image_z_mm,
            "image_z_mm": self.image_z_mm,
            "magnification": self.magnification,
        }
        if self.glass is not None:
            out["glass"] = self.glass.to_dict()
            out["focal_length_at_focus_mm"] = float(self.focal_length_at(self.focus_wavelength_nm))
        return out


def _positive(value: Any, option: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OptionError(option, f"expected a positive number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise OptionError(option, f"expected a positive number, got {value!r}")
    return v

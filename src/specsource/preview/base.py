"""What every verification system provides: :class:`OpticalSystem` and :class:`TraceOutput`.

A system takes rays in the lens frame (:mod:`specsource.preview.geometry`; the target plane
is ``z = 0``) and returns them in its *image frame*, where the image plane is the plane
``z = image_z_mm``.  Pictures are shown as seen from the lens side with the frame's up
pointing up, so picture coordinates are ``(−x, y)`` of the image frame.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from specsource.errors import SpecsourceError
from specsource.preview.geometry import RenderGeometry

__all__ = [
    "MISSED",
    "OK",
    "VIGNETTED",
    "OpticalSystem",
    "TraceOutput",
    "best_focus_z",
    "propagate_to_plane",
]

#: Ray status codes of :class:`TraceOutput`.
OK, MISSED, VIGNETTED = 0, 1, 2

#: Rays in a focusing or calibration bundle.
BUNDLE_RAYS = 1024


@dataclass(frozen=True)
class TraceOutput:
    """Rays after a system, in its image frame.

    Attributes
    ----------
    position_mm : (N, 3) ndarray
        Positions (any point on each ray), mm.
    direction : (N, 3) ndarray
        Unit directions.
    transmission : (N,) ndarray
        Fraction of the ray's flux that is left (bulk absorption; 0 when vignetted).
    status : (N,) ndarray of uint8
        :data:`OK`, :data:`MISSED` (missed a surface, total internal reflection, or travelled
        backwards: NaN in the tracer) or :data:`VIGNETTED` (stopped by an aperture).
    exit_direction : (N, 3) ndarray, optional
        Directions after the dispersing element, in the lens frame (a prism's deviation is
        measured from them).
    """

    position_mm: np.ndarray
    direction: np.ndarray
    transmission: np.ndarray
    status: np.ndarray
    exit_direction: np.ndarray | None = None


def propagate_to_plane(out: TraceOutput, z_mm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each ray crosses the plane ``z = z_mm`` of the image frame.

    Returns
    -------
    x, y : (N,) ndarray
        Crossing point in the image frame, mm (NaN where it does not cross going forward).
    reaches : (N,) ndarray of bool
        Status OK and travelling towards +z.
    """
    p, d = out.position_mm, out.direction
    with np.errstate(invalid="ignore", divide="ignore"):
        reaches = (out.status == OK) & (d[:, 2] > 0)
        t = np.where(reaches, (z_mm - p[:, 2]) / np.where(reaches, d[:, 2], 1.0), np.nan)
        x = p[:, 0] + t * d[:, 0]
        y = p[:, 1] + t * d[:, 1]
    return x, y, reaches


def best_focus_z(out: TraceOutput, *, what: str = "focusing bundle") -> float:
    """``z`` of the image frame that minimises the RMS spot size of a bundle (closed form).

    Parameters
    ----------
    out
        The traced bundle (rays from one object point); only OK, forward rays count.
    what
        Named in the error message.

    Raises
    ------
    SpecsourceError
        If fewer than three rays got through.
    """
    ok = (out.status == OK) & (out.direction[:, 2] > 0)
    if int(ok.sum()) < 3:
        raise SpecsourceError(
            f"no usable rays of the {what} reached the image space ({int(ok.sum())} of {ok.size})"
        )
    p, d = out.position_mm[ok], out.direction[ok]
    ux, uy = d[:, 0] / d[:, 2], d[:, 1] / d[:, 2]
    x0, y0 = p[:, 0] - ux * p[:, 2], p[:, 1] - uy * p[:, 2]
    x0, y0 = x0 - x0.mean(), y0 - y0.mean()
    ux, uy = ux - ux.mean(), uy - uy.mean()
    den = float(np.sum(ux**2) + np.sum(uy**2))
    if den == 0.0:
        raise SpecsourceError(f"the {what} is collimated after the system: no focus")
    return -float(np.sum(x0 * ux) + np.sum(y0 * uy)) / den


class OpticalSystem(abc.ABC):
    """A system the renderer can trace rays through.

    Subclasses implement :meth:`trace` and may override :meth:`prepare` (which must set
    :attr:`image_z_mm`).
    """

    #: Short name (``"ideal"``, ``"singlet"``...).
    name: str = "system"
    #: Wavelength the image plane is focused for, nm.
    focus_wavelength_nm: float = 587.5618
    #: Image-plane position in the image frame, mm (set by :meth:`prepare`).
    image_z_mm: float = math.nan
    #: Radius of the focusing bundle when the source's target is unknown, mm.
    bundle_radius_mm: float = 5.0

    @abc.abstractmethod
    def trace(
        self, position_mm: np.ndarray, direction: np.ndarray, wavelength_nm: np.ndarray
    ) -> TraceOutput:
        """Trace rays given in the lens frame.

        Parameters
        ----------
        position_mm : (N, 3) ndarray
            Positions at the target plane (lens frame, mm).
        direction : (N, 3) ndarray
            Unit directions (lens frame).
        wavelength_nm : (N,) ndarray
            Vacuum wavelength per ray, nm.
        """

    def prepare(self, geometry: RenderGeometry) -> None:
        """Fix the image plane: best focus of a bundle from the on-axis object point."""
        self.image_z_mm = best_focus_z(
            self.trace_bundle(geometry, None), what=f"{self.name} focusing bundle"
        )

    def trace_bundle(
        self,
        geometry: RenderGeometry,
        object_point_lens: np.ndarray | None,
        wavelength_nm: float | None = None,
        n: int = BUNDLE_RAYS,
    ) -> TraceOutput:
        """Trace rays from one object point (lens frame; default the on-axis object point,
        or a collimated beam when the object is at infinity) through the target."""
        start = geometry.bundle_points_lens(n, self.bundle_radius_mm)
        point = geometry.object_point_lens() if object_point_lens is None else object_point_lens
        if point is None:
            d = np.tile([0.0, 0.0, 1.0], (len(start), 1))
        else:
            d = start - np.asarray(point, np.float64)
            d /= np.linalg.norm(d, axis=1, keepdims=True)
        wl = self.focus_wavelength_nm if wavelength_nm is None else float(wavelength_nm)
        return self.trace(start, d, np.full(len(start), wl))

    def describe(self) -> dict[str, Any]:
        """JSON-friendly description of the system."""
        return {
            "name": self.name,
            "focus_wavelength_nm": self.focus_wavelength_nm,
            "image_z_mm": self.image_z_mm,
        }

"""Geometric weights shared by the samplers: ``G = cos θ · cos θ_a · A_a / r²``.

:func:`ray_geometry` turns scene points and aperture points into the recorded
direction and the weight ``G`` of each ray; :func:`projected_solid_angle` is the
exact integral of the same integrand over the target (its expectation), used to
budget rays before any is drawn.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from specsource.geometry import Scene, Target

__all__ = ["projected_solid_angle", "ray_geometry"]


def ray_geometry(
    x: np.ndarray, y: np.ndarray, scene: Scene, target: Target
) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions and geometric weights of rays from ``x`` to ``y``.

    Parameters
    ----------
    x, y : (3, N) ndarray
        Scene points and aperture points, mm (component rows).

    Returns
    -------
    d : (3, N) ndarray
        Unit directions ``(y − x)/|y − x|``.
    g : (N,) ndarray
        ``cos θ · cos θ_a · A_a / r²`` in steradians.
    """
    d = y - x
    r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    d /= np.sqrt(r2)
    n, na = scene.n_hat, target.n_hat
    cos_t = np.abs(n[0] * d[0] + n[1] * d[1] + n[2] * d[2])
    cos_a = np.abs(na[0] * d[0] + na[1] * d[1] + na[2] * d[2])
    return d, cos_t * cos_a * (target.area_mm2 / r2)


def projected_solid_angle(points_mm: npt.ArrayLike, scene: Scene, target: Target) -> np.ndarray:
    """Projected solid angle of the target from scene points, in closed form (sr).

    ``F(x) = ∫ cos θ cos θ_a / r² dA`` over the aperture, the point-to-area configuration
    factor times π.  By Stokes' theorem it is the contour integral
    ``½ ∮ n̂·(v × dv)/|v|²`` around the aperture's rim (``v`` from ``x`` to the rim):

    * a rectangle (any tilt) by Lambert's polygon formula, ``½ |Σ_i β_i n̂·ĝ_i|`` over its
      four edges, ``β_i`` the angle an edge subtends and ``ĝ_i`` the unit normal of the
      plane through ``x`` and the edge;
    * a circle (any tilt), whose rim integrand is ``(α + β cos t + γ sin t) /
      (A + B cos t + C sin t)``, integrated exactly:
      ``π |α/s − (βB + γC)/(s (s + A))|`` with ``s = √(A² − B² − C²)``.

    Both are exact (to rounding) wherever the aperture lies wholly on one side of the
    scene plane, which :meth:`~specsource.geometry.Target.check_one_side_of` enforces;
    O(1) per point.

    Parameters
    ----------
    points_mm : (N, 3) array_like
        Scene points.
    scene, target
        ``scene.n_hat`` is the emitter normal; the target's shape, size and frame.

    Returns
    -------
    (N,) ndarray of float64
    """
    p = np.asarray(points_mm, np.float64).reshape(-1, 3)
    n = np.asarray(scene.n_hat, np.float64)
    c = np.asarray(target.center_mm, np.float64)
    e1, e2 = target.h_hat, target.u_hat
    out = np.empty(p.shape[0])
    step = 1 << 20  # bounds the temporaries: a few (step, 3) float64 arrays
    for a in range(0, p.shape[0], step):
        w = c - p[a : a + step]  # (n, 3): scene point → aperture centre
        if target.shape == "circle":
            out[a : a + step] = _disk(w, n, e1, e2, float(target.radius_mm))  # type: ignore[arg-type]
        else:
            hw, hh = 0.5 * float(target.width_mm), 0.5 * float(target.height_mm)  # type: ignore[arg-type]
            corners = [
                sx * hw * e1 + sy * hh * e2 for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
            out[a : a + step] = _polygon(w, n, corners)
    return out


def _disk(
    w: np.ndarray, n: np.ndarray, e1: np.ndarray, e2: np.ndarray, radius: float
) -> np.ndarray:
    """``½ |∮|`` around the rim ``w + R (cos t ê1 + sin t ê2)``, in closed form."""
    r = radius
    w1, w2 = w @ e1, w @ e2
    big_a = np.einsum("ij,ij->i", w, w) + r * r  # |v|² = A + B cos t + C sin t
    big_b, big_c = 2.0 * r * w1, 2.0 * r * w2
    m = np.cross(n, w)  # n̂·(w × e) = e·(n̂ × w)
    alpha = r * r * float(n @ np.cross(e1, e2))
    beta, gamma = r * (m @ e2), -r * (m @ e1)  # n̂·(v × v') = α + β cos t + γ sin t
    s = np.sqrt((big_a - np.hypot(big_b, big_c)) * (big_a + np.hypot(big_b, big_c)))
    return np.pi * np.abs(alpha / s - (beta * big_b + gamma * big_c) / (s * (s + big_a)))


def _polygon(w: np.ndarray, n: np.ndarray, corners: list[np.ndarray]) -> np.ndarray:
    """Lambert's formula ``½ |Σ β_i n̂·ĝ_i|`` for the polygon ``w + corners``."""
    total = np.zeros(w.shape[0])
    for i, corner in enumerate(corners):
        va, vb = w + corner, w + corners[(i + 1) % len(corners)]
        cross = np.cross(va, vb)
        norm = np.sqrt(np.einsum("ij,ij->i", cross, cross))
        angle = np.arctan2(norm, np.einsum("ij,ij->i", va, vb))
        total += angle * (cross @ n) / norm
    return 0.5 * np.abs(total)

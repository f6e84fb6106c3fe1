"""Geometric weights shared by the samplers: ``G = cos θ · cos θ_a · A_a / r²``.

:func:`ray_geometry` turns scene points and aperture points into the recorded
direction and the weight ``G`` of each ray; :func:`projected_solid_angle` is a
deterministic quadrature of the same integrand over the target, used to budget
rays before any is drawn.
"""

from __future__ import annotations

import numpy as np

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


def _aperture_nodes(target: Target, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes ``(3, K)`` on the target and weights summing to 1."""
    g, w = np.polynomial.legendre.leggauss(order)
    t, wt = 0.5 * (g + 1.0), 0.5 * w
    if target.shape == "circle":
        # Area-uniform in u1 = (r/R)^2 (Gauss-Legendre), periodic in φ (trapezoid).
        u1 = np.repeat(t, 2 * order)
        u2 = np.tile((np.arange(2 * order) + 0.5) / (2 * order), order)
        weights = np.repeat(wt, 2 * order) / (2 * order)
    else:
        u1 = np.repeat(t, order)
        u2 = np.tile(t, order)
        weights = np.outer(wt, wt).reshape(-1)
    return target.sample_points_mm(u1, u2).T, weights


def projected_solid_angle(points_mm: np.ndarray, scene: Scene, target: Target, *, order: int = 6) -> np.ndarray:
    """Projected solid angle of the target from scene points, by quadrature (sr).

    ``F(x) = ∫ cos θ cos θ_a / r² dA`` over the aperture, Gauss–Legendre in the
    aperture's area coordinates (``order × 2·order`` nodes on a disk).  Accurate to
    well under 1e-4 when the target is small against its distance; used for the
    ray budget only, never for a ray's flux.

    Parameters
    ----------
    points_mm : (N, 3) array_like
        Scene points.
    order
        Nodes per dimension.
    """
    p = np.asarray(points_mm, np.float64)
    nodes, w = _aperture_nodes(target, order)
    out = np.empty(p.shape[0])
    step = max(1, 2_000_000 // nodes.shape[1])
    for a in range(0, p.shape[0], step):
        x = p[a : a + step].T[:, :, None]  # (3, n, 1)
        y = nodes[:, None, :]  # (3, 1, K)
        d = y - x
        r2 = np.sum(d * d, axis=0)
        r = np.sqrt(r2)
        cos_t = np.abs(np.tensordot(scene.n_hat, d, axes=1)) / r
        cos_a = np.abs(np.tensordot(target.n_hat, d, axes=1)) / r
        out[a : a + step] = (cos_t * cos_a / r2) @ w * target.area_mm2
    return out

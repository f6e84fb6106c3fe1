"""The NumPy projected solid angle that the compiled closed forms replaced (the reference).

:func:`projected_solid_angle_numpy` is the former
:func:`specsource.sampling.geometric.projected_solid_angle`, verbatim: blocks of points,
``(N, 3)`` float64 temporaries, the same closed forms.  The tests assert that the compiled
kernels agree with it to rounding.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from specsource.geometry import Scene, Target


def projected_solid_angle_numpy(
    points_mm: npt.ArrayLike, scene: Scene, target: Target
) -> np.ndarray:
    """Projected solid angle of the target from scene points (sr), in NumPy."""
    p = np.asarray(points_mm, np.float64).reshape(-1, 3)
    n = np.asarray(scene.n_hat, np.float64)
    c = np.asarray(target.center_mm, np.float64)
    e1, e2 = target.h_hat, target.u_hat
    out = np.empty(p.shape[0])
    step = 1 << 20  # bounds the temporaries: a few (step, 3) float64 arrays
    for a in range(0, p.shape[0], step):
        w = c - p[a : a + step]  # (n, 3): scene point → aperture centre
        if target.shape == "circle":
            out[a : a + step] = _disk(w, n, e1, e2, float(target.radius_mm))
        else:
            hw, hh = 0.5 * float(target.width_mm), 0.5 * float(target.height_mm)
            corners = [
                sx * hw * e1 + sy * hh * e2 for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
            out[a : a + step] = _polygon(w, n, corners)
    return out


def pixel_centre_psa_numpy(
    scene: Scene, target: Target, nx: int, ny: int, pixels: np.ndarray, a=0.5, b=0.5
) -> np.ndarray:
    """The former planning's per-pixel ``F``: pixel points in NumPy, then the NumPy closed form."""
    rows, cols = np.divmod(np.asarray(pixels), nx)
    pts = scene.pixel_points_mm(
        nx, ny, rows, cols, np.full(rows.size, float(a)), np.full(rows.size, float(b))
    )
    return projected_solid_angle_numpy(pts, scene, target)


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

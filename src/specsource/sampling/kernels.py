"""Numba pieces shared by the samplers: the geometry of one ray, and the packed setup.

All kernels are compiled with ``cache=True`` (a second process loads them from
``__pycache__``) and ``nogil=True`` (the generation threads run them in parallel), and
without ``fastmath``, so their results do not depend on the thread or the chunk a ray
is computed in.
"""

from __future__ import annotations

import numba as nb
import numpy as np

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.geometry import Scene, Target
from specsource.rays import RAY_DTYPE

__all__ = ["GEO_SIZE", "geometry_vector", "ray_at", "record_views", "record_words", "store_record"]

#: Length of the packed geometry vector (see :func:`geometry_vector`).
GEO_SIZE = 37


def geometry_vector(scene: Scene, target: Target, nx: int, ny: int) -> np.ndarray:
    """Scene and target packed for the kernels, ``(GEO_SIZE,)`` float64.

    Layout: scene origin, ĥ, û (0–8), width, height (9, 10), n̂ (11–13); target centre,
    ĥ_a, û_a (14–22), 1 for a circle (23), radius, width, height (24–26), n̂_a (27–29),
    area (30); image width and height in pixels (31, 32); the distances that bound the
    geometric weight (33–36, see :func:`specsource.sampling.spectral`).
    """
    geo = np.zeros(GEO_SIZE)
    geo[0:3] = scene.origin_mm
    geo[3:6] = scene.h_hat
    geo[6:9] = scene.u_hat
    geo[9], geo[10] = scene.width_mm, scene.height_mm
    geo[11:14] = scene.n_hat
    geo[14:17] = target.center_mm
    geo[17:20] = target.h_hat
    geo[20:23] = target.u_hat
    circle = target.shape == "circle"
    geo[23] = 1.0 if circle else 0.0
    if circle:
        geo[24] = float(target.radius_mm)  # type: ignore[arg-type]
        reach = geo[24]
    else:
        geo[25], geo[26] = float(target.width_mm), float(target.height_mm)  # type: ignore[arg-type]
        reach = 0.5 * float(np.hypot(geo[25], geo[26]))
    geo[27:30] = target.n_hat
    geo[30] = target.area_mm2
    geo[31], geo[32] = nx, ny
    # The aperture's largest distance from the scene plane, its reach from its centre,
    # a pixel's half-diagonal.
    centre_dist = abs(
        float(np.dot(np.asarray(target.center_mm) - np.asarray(scene.origin_mm), scene.n_hat))
    )
    geo[33] = centre_dist + target.extent_along(scene.n_hat)
    geo[34] = reach
    geo[35] = 0.5 * float(np.hypot(scene.width_mm / nx, scene.height_mm / ny))
    geo[36] = centre_dist - target.extent_along(scene.n_hat)
    return geo


def record_views(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An empty ray record array and its ``(n, 10)`` float32 and int32 views."""
    rec = np.empty(n, RAY_DTYPE)
    return (rec, *record_words(rec))


def record_words(rec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ``(n, 10)`` float32 and int32 views of a ray record array (of :data:`RAY_DTYPE`)."""
    width = RAY_DTYPE.itemsize // 4
    n = rec.shape[0]
    return rec.view(np.float32).reshape(n, width), rec.view(np.int32).reshape(n, width)


@nb.njit(cache=True, nogil=True, inline="always")
def ray_at(geo, row, col, a, b, u1, u2):  # pragma: no cover
    """Scene point ``P(row, col, a, b)``, aperture point for ``(u1, u2)``, the unit
    direction between them and ``G = cos θ cos θ_a A_a / r²`` (numba).

    Returns ``(y0, y1, y2, d0, d1, d2, g)``.
    """
    s = ((col + a) / geo[31] - 0.5) * geo[9]
    t = (0.5 - (row + b) / geo[32]) * geo[10]
    x0 = s * geo[3] + t * geo[6] + geo[0]
    x1 = s * geo[4] + t * geo[7] + geo[1]
    x2 = s * geo[5] + t * geo[8] + geo[2]
    if geo[23] > 0.5:
        r = geo[24] * np.sqrt(u1)
        phi = 2.0 * np.pi * u2
        p = r * np.cos(phi)
        q = r * np.sin(phi)
    else:
        p = (u1 - 0.5) * geo[25]
        q = (u2 - 0.5) * geo[26]
    y0 = p * geo[17] + q * geo[20] + geo[14]
    y1 = p * geo[18] + q * geo[21] + geo[15]
    y2 = p * geo[19] + q * geo[22] + geo[16]
    d0 = y0 - x0
    d1 = y1 - x1
    d2 = y2 - x2
    r2 = d0 * d0 + d1 * d1 + d2 * d2
    inv = 1.0 / np.sqrt(r2)
    d0 *= inv
    d1 *= inv
    d2 *= inv
    cos_t = abs(geo[11] * d0 + geo[12] * d1 + geo[13] * d2)
    cos_a = abs(geo[27] * d0 + geo[28] * d1 + geo[29] * d2)
    return y0, y1, y2, d0, d1, d2, cos_t * cos_a * (geo[30] / r2)


@nb.njit(cache=True, nogil=True, inline="always")
def store_record(f32, i32, j, y0, y1, y2, d0, d1, d2, flux, wl, row, col):  # pragma: no cover
    """Ray ``j``'s record in the views of :func:`record_views`: point, direction, flux,
    wavelength, pixel (numba)."""
    f32[j, 0] = y0
    f32[j, 1] = y1
    f32[j, 2] = y2
    f32[j, 3] = d0
    f32[j, 4] = d1
    f32[j, 5] = d2
    f32[j, 6] = flux
    f32[j, 7] = wl
    i32[j, 8] = row
    i32[j, 9] = col

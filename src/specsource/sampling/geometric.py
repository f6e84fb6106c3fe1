"""Geometric weights shared by the samplers: ``G = cos θ · cos θ_a · A_a / r²``.

:func:`ray_geometry` turns scene points and aperture points into the recorded
direction and the weight ``G`` of each ray; :func:`projected_solid_angle` is the
exact integral of the same integrand over the target (its expectation), used to
budget rays before any is drawn.  :func:`pixel_projected_solid_angle` and
:func:`pixel_power` evaluate it at points of pixels given by their flat index, the
pixel's point and the closed form in one compiled pass (threads over blocks of pixels,
no per-pixel temporary; a pixel's result does not depend on the thread or the block
that computes it).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import numpy.typing as npt

import specsource._numba_cache  # noqa: F401 - before the kernels: their cache stamps
from specsource.geometry import Scene, Target
from specsource.parallel.threads import map_ranges

__all__ = ["pixel_power", "pixel_projected_solid_angle", "projected_solid_angle", "ray_geometry"]

#: Points per thread task of the compiled loops.
_BLOCK = 1 << 17

#: Length of the packed geometry of :func:`_psa_vector`.
_PSA_SIZE = 38

# error_model="numpy": a division by zero gives IEEE inf/NaN, as the NumPy formulas did,
# instead of raising.
_jit = nb.njit(cache=True, nogil=True, error_model="numpy")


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
    O(1) per point, computed in float64 by a compiled loop.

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
    out = np.empty(p.shape[0])
    g = _psa_vector(scene, target)
    map_ranges(lambda a, b: _psa_points(g, p, out, a, b), out.size, _BLOCK)
    return out


def pixel_projected_solid_angle(
    scene: Scene,
    target: Target,
    nx: int,
    ny: int,
    pixels: npt.ArrayLike,
    a: float = 0.5,
    b: float = 0.5,
) -> np.ndarray:
    """:func:`projected_solid_angle` from the point ``P(i, j, a, b)`` of each pixel (sr).

    The same as ``projected_solid_angle(scene.pixel_points_mm(nx, ny, rows, cols, a, b),
    scene, target)`` with ``rows, cols = divmod(pixels, nx)``, in one compiled pass
    without the ``(N, 3)`` points.

    Parameters
    ----------
    scene, target
        Geometry.
    nx, ny
        Image width and height in pixels.
    pixels : (N,) array_like of int
        Flat (row-major) pixel indices, ``0 ≤ p < nx·ny``.
    a, b
        The point in every pixel, each in [0, 1): ``a`` along the row, ``b`` down
        (default: the centre).

    Returns
    -------
    (N,) ndarray of float64
    """
    idx = _pixel_index(pixels)
    out = np.empty(idx.size)
    g = _psa_vector(scene, target)
    nx, ny, a, b = int(nx), int(ny), float(a), float(b)
    map_ranges(
        lambda i, j: _psa_pixels(g, nx, ny, idx, a, b, _NO_WEIGHTS, 1.0, out, False, i, j),
        idx.size,
        _BLOCK,
    )
    return out


def pixel_power(
    scene: Scene,
    target: Target,
    nx: int,
    ny: int,
    pixels: npt.ArrayLike,
    radiance: npt.ArrayLike,
    area: float,
    out: np.ndarray,
) -> None:
    """Pixel power through the target, ``out[p] = (L_p · A) · F_p``, written in place.

    ``F_p`` is :func:`pixel_projected_solid_angle` from the pixel centre.  Pixels not
    listed keep their value.

    Parameters
    ----------
    scene, target
        Geometry.
    nx, ny
        Image width and height in pixels.
    pixels : (N,) array_like of int
        Flat pixel indices, ``0 ≤ p < nx·ny``.
    radiance : (N,) array_like of float
        ``L_p``, e.g. W·m⁻²·sr⁻¹ (``∫ L dλ`` over the range).
    area
        The pixel area ``A``, e.g. m².
    out : ndarray of float64, C-contiguous, ``nx·ny`` elements
        Receives the power of the pixels listed (the unit of ``L_p · A`` times sr).
    """
    if out.dtype != np.float64 or not out.flags.c_contiguous or out.size != nx * ny:
        raise ValueError(f"pixel_power: out must be a C-contiguous float64 array of {nx * ny}")
    idx = _pixel_index(pixels)
    weights = np.ascontiguousarray(radiance, np.float64).reshape(-1)
    if weights.size != idx.size:
        raise ValueError(f"pixel_power: {weights.size} radiances for {idx.size} pixels")
    g = _psa_vector(scene, target)
    nx, ny, area, flat = int(nx), int(ny), float(area), out.reshape(-1)
    outside = map_ranges(
        lambda i, j: _psa_pixels(g, nx, ny, idx, 0.5, 0.5, weights, area, flat, True, i, j),
        idx.size,
        _BLOCK,
    )
    if any(outside):
        raise ValueError(f"pixel_power: pixel indices outside 0..{nx * ny - 1}")


_NO_WEIGHTS = np.empty(0)


def _pixel_index(pixels: npt.ArrayLike) -> np.ndarray:
    """Flat pixel indices as a contiguous int32 or int64 array."""
    idx = np.asarray(pixels).reshape(-1)
    if idx.dtype != np.int32:
        idx = idx.astype(np.int64, copy=False)
    return np.ascontiguousarray(idx)


def _psa_vector(scene: Scene, target: Target) -> np.ndarray:
    """Scene and target packed for the kernels, ``(_PSA_SIZE,)`` float64.

    Layout: scene origin, ĥ, û (0–8), width, height (9, 10), n̂ (11–13); target centre
    (14–16), 1 for a circle (17), radius (18), ĥ_a, û_a (19–24), the disk's
    ``α = R² n̂·(ĥ_a × û_a)`` (25), the rectangle's four corners from its centre (26–37).
    """
    g = np.zeros(_PSA_SIZE)
    g[0:3] = scene.origin_mm
    g[3:6] = scene.h_hat
    g[6:9] = scene.u_hat
    g[9], g[10] = scene.width_mm, scene.height_mm
    n = np.asarray(scene.n_hat, np.float64)
    g[11:14] = n
    g[14:17] = target.center_mm
    e1, e2 = target.h_hat, target.u_hat
    g[19:22] = e1
    g[22:25] = e2
    if target.shape == "circle":
        r = float(target.radius_mm)  # type: ignore[arg-type]
        g[17], g[18] = 1.0, r
        g[25] = r * r * float(n @ np.cross(e1, e2))
    else:
        hw, hh = 0.5 * float(target.width_mm), 0.5 * float(target.height_mm)  # type: ignore[arg-type]
        for i, (sx, sy) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
            g[26 + 3 * i : 29 + 3 * i] = sx * hw * e1 + sy * hh * e2
    return g


@nb.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _psa_at(g, w0, w1, w2):  # pragma: no cover - compiled
    """The closed form for ``w = C − x`` (scene point to aperture centre), in float64.

    The operations and their order are those of the NumPy formulas this replaced (kept
    in ``tests/sampling/geometric_reference.py``) on the ``(N, 3)`` Fortran-ordered points
    that :meth:`~specsource.geometry.Scene.pixel_points_mm` gives: ``einsum``'s sums of
    three products left to right for those, ``(x₀y₀ + x₂y₂) + x₁y₁`` for the C-ordered
    cross products; the dot products with the unit frame vectors, BLAS there, left to
    right (bit-identical where the frames are axis-aligned, as by default; else within
    a few units in the last place).
    """
    n0 = g[11]
    n1 = g[12]
    n2 = g[13]
    if g[17] > 0.5:  # circle: ½ |∮| around the rim w + R (cos t ê1 + sin t ê2)
        r = g[18]
        a1 = (w0 * g[19] + w1 * g[20]) + w2 * g[21]
        a2 = (w0 * g[22] + w1 * g[23]) + w2 * g[24]
        big_a = ((w0 * w0 + w1 * w1) + w2 * w2) + r * r  # |v|² = A + B cos t + C sin t
        two_r = 2.0 * r
        big_b = two_r * a1
        big_c = two_r * a2
        m0 = n1 * w2 - n2 * w1  # m = n̂ × w: n̂·(w × e) = e·m
        m1 = n2 * w0 - n0 * w2
        m2 = n0 * w1 - n1 * w0
        beta = r * ((m0 * g[22] + m1 * g[23]) + m2 * g[24])
        gamma = (-r) * ((m0 * g[19] + m1 * g[20]) + m2 * g[21])
        h = math.hypot(big_b, big_c)
        s = math.sqrt((big_a - h) * (big_a + h))
        return math.pi * abs(g[25] / s - (beta * big_b + gamma * big_c) / (s * (s + big_a)))
    # rectangle: Lambert's formula ½ |Σ β_i n̂·ĝ_i| over the edges of w + corners
    total = 0.0
    for i in range(4):
        k = 26 + 3 * i
        m = 26 + 3 * ((i + 1) % 4)
        a0 = w0 + g[k]
        a1 = w1 + g[k + 1]
        a2 = w2 + g[k + 2]
        b0 = w0 + g[m]
        b1 = w1 + g[m + 1]
        b2 = w2 + g[m + 2]
        c0 = a1 * b2 - a2 * b1
        c1 = a2 * b0 - a0 * b2
        c2 = a0 * b1 - a1 * b0
        norm = math.sqrt((c0 * c0 + c2 * c2) + c1 * c1)
        angle = math.atan2(norm, (a0 * b0 + a1 * b1) + a2 * b2)
        total += angle * ((c0 * n0 + c1 * n1) + c2 * n2) / norm
    return 0.5 * abs(total)


@_jit
def _psa_points(g, pts, out, start, stop):  # pragma: no cover - compiled
    """``out[i] = F(pts[i])`` for ``start ≤ i < stop``."""
    for i in range(start, stop):
        out[i] = _psa_at(g, g[14] - pts[i, 0], g[15] - pts[i, 1], g[16] - pts[i, 2])


@_jit
def _psa_pixels(
    g, nx, ny, pixels, a, b, weights, factor, out, scatter, start, stop
):  # pragma: no cover - compiled
    """``F`` from ``P(row, col, a, b)`` of pixels ``start:stop``, times ``weights[i]·factor``
    if given, into ``out[pixels[i]]`` (``scatter``) or ``out[i]``.

    The scene point is :meth:`~specsource.geometry.Scene.pixel_points_mm`'s arithmetic.
    Returns whether a pixel index lay outside the image (``scatter``: skipped).
    """
    size = nx * ny
    weighted = weights.shape[0] > 0
    outside = False
    for i in range(start, stop):
        p = pixels[i]
        if scatter and (p < 0 or p >= size):
            outside = True
            continue
        row = p // nx
        col = p - row * nx
        s = ((col + a) / nx - 0.5) * g[9]
        t = (0.5 - (row + b) / ny) * g[10]
        x0 = (s * g[3] + t * g[6]) + g[0]
        x1 = (s * g[4] + t * g[7]) + g[1]
        x2 = (s * g[5] + t * g[8]) + g[2]
        f = _psa_at(g, g[14] - x0, g[15] - x1, g[16] - x2)
        if weighted:
            f = (weights[i] * factor) * f
        if scatter:
            out[p] = f
        else:
            out[i] = f
    return outside

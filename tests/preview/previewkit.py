"""Helpers of the preview tests: test pictures and an independent quadrature of the rgb3 flux."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from specsource.geometry import Scene, Target

#: rgb3 channel of each render band, bands sorted by wavelength (464, 549, 611 nm).
BAND_CHANNEL = (2, 1, 0)


def write_png(path: Path, pixels: np.ndarray) -> Path:
    """An 8-bit RGB PNG (OpenImageIO, always an (H, W, C) array)."""
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, c, "uint8"))
    assert out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return path


def read_png(path: Path) -> np.ndarray:
    """An 8-bit picture as (H, W, C) uint8."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    try:
        return np.asarray(inp.read_image(0, 0, 0, inp.spec().nchannels, "uint8"))
    finally:
        inp.close()


def asymmetric_image(width: int = 16, height: int = 12, seed: int = 5) -> np.ndarray:
    """Code values 64–255 with no mirror or rotation symmetry (a bright 'L' top left)."""
    rng = np.random.default_rng(seed)
    img = rng.integers(64, 200, (height, width, 3)).astype(np.uint8)
    img[0:5, 0, :] = 255  # vertical bar of the L, left edge
    img[4, 0:4, :] = 255  # its foot
    img[-1, -1, :] = [64, 128, 255]
    return img


def _gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def geometric_weight_moments(
    scene: Scene,
    target: Target,
    nx: int,
    ny: int,
    *,
    n_pixel: int = 6,
    n_r: int = 12,
    n_phi: int = 48,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and mean square, per pixel, of the manual's weight ``G = cos θ · cos θ_a · A_a / r²``.

    The average is over a uniform point in the pixel and a uniform point on the (circular)
    target — exactly what one rgb3 ray samples — computed by Gauss–Legendre quadrature in the
    pixel and in the radius, and the trapezoidal rule (spectrally accurate for a periodic
    integrand) in the angle.  Independent of the sampler and of the renderer.

    Returns
    -------
    mean, mean_square : (ny, nx) ndarray
    """
    assert target.shape == "circle"
    a, wa = _gauss01(n_pixel)
    aa, bb = np.meshgrid(a, a, indexing="ij")
    wpix = np.outer(wa, wa).ravel()
    rows, cols = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    rr = np.repeat(rows.ravel(), aa.size)
    cc = np.repeat(cols.ravel(), aa.size)
    pa = np.tile(aa.ravel(), rows.size)
    pb = np.tile(bb.ravel(), rows.size)
    x = scene.pixel_points_mm(nx, ny, rr, cc, pa, pb)  # (P*q, 3)

    radius = float(target.radius_mm)
    t, wt = _gauss01(n_r)
    r = radius * t
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    rg, pg = np.meshgrid(r, phi, indexing="ij")
    wdisk = (np.outer(wt * r * radius, np.full(n_phi, 2 * np.pi / n_phi))).ravel()
    wdisk /= wdisk.sum()
    u1 = (rg.ravel() / radius) ** 2
    u2 = pg.ravel() / (2 * np.pi)
    y = target.sample_points_mm(u1, u2)  # (m, 3)

    d = y[None, :, :] - x[:, None, :]
    r2 = np.einsum("ijk,ijk->ij", d, d)
    inv_r = 1.0 / np.sqrt(r2)
    cos_t = np.abs(d @ scene.n_hat) * inv_r
    cos_a = np.abs(d @ target.n_hat) * inv_r
    g = cos_t * cos_a * target.area_mm2 / r2
    mean_pt = g @ wdisk
    sq_pt = (g * g) @ wdisk
    n_q = aa.size
    mean = (mean_pt.reshape(-1, n_q) @ wpix).reshape(ny, nx)
    sq = (sq_pt.reshape(-1, n_q) @ wpix).reshape(ny, nx)
    return mean, sq


def rgb3_expected_flux(
    code: np.ndarray, rays_per_pixel: int, scene: Scene, target: Target
) -> tuple[np.ndarray, np.ndarray]:
    """Expected total flux per pixel and channel of an rgb3 source, and its Monte Carlo variance.

    For the default luminance mapping ``L(C) = C/255`` and weights 1, a pixel's channel
    carries ``N = max(1, ⌊C·M/255 + ½⌋)`` rays of flux ``L(C)·G/(π N)``, so its total is
    ``L(C)/π · mean(G over N draws)``: expected ``L/π · E[G]``, variance
    ``(L/π)² · Var(G)/N``.

    Returns
    -------
    mean, variance : (3, ny, nx) ndarray
        Channel-major (R, G, B), in source orientation.
    """
    ny, nx = code.shape[:2]
    eg, eg2 = geometric_weight_moments(scene, target, nx, ny)
    ci = code.astype(np.int64).transpose(2, 0, 1)
    k = (ci / 255.0) / np.pi
    n = np.where(ci > 0, np.maximum(1, (2 * ci * rays_per_pixel + 255) // 510), 0)
    mean = k * eg
    with np.errstate(invalid="ignore", divide="ignore"):
        var = np.where(n > 0, k**2 * (eg2 - eg**2) / n, 0.0)
    return mean, var

"""The compiled planning against the NumPy planning it replaced: same lit pixels, same pixel
power to the last bit (default geometry) or to rounding, the same ray counts.

The references are the former code: ``np.flatnonzero`` of the lit pixels, the pixel centres
and the closed form in NumPy (``geometric_reference.py``), the budget with ``np.partition``
(``budget_reference.py``), the rgb3 plan on ``(H, W, 3)`` arrays.
"""

from __future__ import annotations

import budget_reference
import numpy as np
import pytest
from geometric_reference import pixel_centre_psa_numpy

from specsource.config import build_config
from specsource.geometry import Scene, Target
from specsource.sampling import spectral_plan
from specsource.sampling.options import Rgb3Options
from specsource.sampling.rgb3 import _plan_rgb3_numpy, plan_rgb3, ray_coefficient_max
from specsource.sampling.spectral_plan import _integrated_radiance, lit_pixels, plan_spectral
from specsource.spectra.image_model import upsample_image


def _former_power(pixels, scene, target, range_nm):
    """The former plan_spectral's pixel power (blocks of 2¹⁸ pixels, NumPy throughout)."""
    ny, nx = pixels.shape
    flat, mask = pixels.rgb, pixels.mask
    lit = np.flatnonzero(mask.reshape(-1) & (flat.max(axis=1) > 0)).astype(np.int32)
    area_m2 = scene.pixel_area_mm2(nx, ny) * 1e-6
    power = np.zeros(ny * nx)
    power[lit] = _integrated_radiance(pixels.model, lit, range_nm) * area_m2
    for a in range(0, lit.size, 1 << 18):
        part = lit[a : a + (1 << 18)]
        power[part] *= pixel_centre_psa_numpy(scene, target, nx, ny, part)
    return lit, power


def _hdr_image(ny, nx, seed=2):
    g = np.random.default_rng(seed)
    rgb = g.random((ny, nx, 3)) ** 2 * g.choice([0.0, 1e-3, 0.3, 1.0, 40.0], size=(ny, nx, 1))
    rgb[g.random((ny, nx)) < 0.05, 1] = 0.0  # some channels black
    mask = g.random((ny, nx)) > 0.1
    return rgb, mask


TARGETS = {
    "default": Target(),
    "tilted-disk": Target(center_mm=(300, -200, 50), normal=(0.3, -0.2, 1), radius_mm=40),
    "rectangle": Target(shape="rectangle", width_mm=40, height_mm=30),
    "tilted-rect": Target(
        shape="rectangle", center_mm=(10, 40, 200), normal=(0.5, 0, 1), width_mm=80, height_mm=30
    ),
}


@pytest.mark.parametrize("target", TARGETS.values(), ids=TARGETS.keys())
@pytest.mark.parametrize("options", [{"rays": 50_000}, {"rays-per-pixel": 7, "bands": 5}])
def test_plan_counts_and_power_equal_the_numpy_planning(target, options):
    ny, nx = 150, 230
    rgb, mask = _hdr_image(ny, nx)
    scene = Scene(width_mm=2300, height_mm=1500, origin_mm=(0, 0, -3000))
    cfg = build_config(options)
    pixels = upsample_image(rgb, mask, working_space="sRGB", white_luminance_cd_m2=100.0,
                            options=cfg.upsampling)  # fmt: skip
    plan, info = plan_spectral(pixels, scene=scene, target=target, budget=cfg.budget,
                               wavelengths=cfg.wavelengths, sampling=cfg.sampling, photometric=False)  # fmt: skip
    lit, power = _former_power(pixels, scene, target, cfg.wavelengths.range_nm)
    assert info.lit_pixels == lit.size
    b = cfg.budget
    counts = budget_reference.allocate_rays(
        power.reshape(ny, nx), rays=b.rays, rays_per_pixel=b.mean_rays_per_pixel,
        min_rays_per_pixel=b.min_rays_per_pixel,
    )  # fmt: skip
    np.testing.assert_array_equal(plan.counts, counts)
    if target in (TARGETS["default"],):  # axis-aligned disk: the same operations, bit for bit
        assert info.power_W == power.sum()
    assert info.power_W == pytest.approx(power.sum(), rel=1e-12)


def test_lit_pixels_equal_flatnonzero():
    g = np.random.default_rng(8)
    n = 3 * spectral_plan._BLOCK + 1001  # several blocks
    rgb = g.random((n, 3)).astype(np.float32) * (g.random((n, 1)) < 0.7)
    rgb[g.random(n) < 0.01, 2] = np.nan  # a NaN pixel does not emit (np.max propagates it)
    rgb[g.random(n) < 0.01] = -1.0
    mask = g.random(n) > 0.2
    got = lit_pixels(mask, rgb)
    assert got.dtype == np.int32
    with np.errstate(invalid="ignore"):
        ref = np.flatnonzero(mask & (rgb.max(axis=1) > 0))
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(lit_pixels(mask), np.flatnonzero(mask))
    assert lit_pixels(np.zeros((3, 4), bool), np.ones((12, 3))).size == 0


RGB3_OPTIONS = [
    Rgb3Options(),
    Rgb3Options(rays_per_pixel=7, luminance_gamma=1.7, luminance_scale=3.0),
    Rgb3Options(rays_per_pixel=3, luminance_offset=-0.05, weights=(1.0, 0.0, 0.5)),
]


@pytest.mark.parametrize("options", RGB3_OPTIONS)
@pytest.mark.parametrize("with_alpha", [False, True])
def test_rgb3_plan_equals_the_numpy_plan(options, with_alpha):
    g = np.random.default_rng(3)
    ny, nx = 150, 90  # several blocks of rows
    code = g.integers(0, 256, (ny, nx, 3)).astype(np.uint8)
    code[g.random((ny, nx)) < 0.1] = 0
    alpha = np.where(g.random((ny, nx)) < 0.2, 0.0, g.random((ny, nx))) if with_alpha else None
    got = plan_rgb3(code[:, ::-1], alpha, options)  # a strided view, as a crop gives
    ref = _plan_rgb3_numpy(code[:, ::-1], alpha, options)
    np.testing.assert_array_equal(got.counts, ref.counts)
    np.testing.assert_array_equal(got.radiance, ref.radiance)
    assert got.counts.dtype == ref.counts.dtype and got.radiance.dtype == ref.radiance.dtype
    per_ray = np.divide(
        ref.radiance, np.pi * ref.counts, out=np.zeros(ref.counts.shape), where=ref.counts > 0
    ).max(axis=2)
    np.testing.assert_array_equal(ray_coefficient_max(got), per_ray)
    # other integer dtypes take the NumPy path
    wide = plan_rgb3(code.astype(np.int64), alpha, options)
    np.testing.assert_array_equal(wide.counts, _plan_rgb3_numpy(code, alpha, options).counts)

"""Round trip: image → source (rgb3) → ideal lens → image, within the Monte Carlo noise.

What is compared (rgb3).  The manual's three-colour source gives the rays of pixel ``p`` and
channel ``c`` the flux ``L(C)·G/(π N)`` (``G = cos θ · cos θ_a · A_a / r²``, no pixel area), so
the flux that an ideal lens gathers on the image of pixel ``p`` in band ``c`` is, on average,
``L(C_pc)/π · E_p[G]`` — proportional to the code value, times the projected solid angle of
the target seen from the pixel — with variance ``(L/π)² · Var_p[G] / N_pc`` from the random
points in the pixel and on the target.  ``E_p[G]`` and ``Var_p[G]`` come from an independent
quadrature (``previewkit``).  An ideal lens images every scene point exactly onto its
conjugate, so with ``grid="source"`` each ray lands in the image of its own pixel: the
residuals are the aperture-sampling noise alone, and ``Σ (obs − E)² / Var`` over the pixels
must be ≈ 1 per pixel, with PSNR growing 10 dB per decade of rays.

Orientation (the manual): scene normal (0,0,1) and up (0,1,0) show the picture inverted and
reversed (rotated 180°); up (0,−1,0) shows it upright; normal (0,0,−1) mirrors it (upside
down only).  The test image has no symmetry, so a wrong orientation cannot pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from previewkit import BAND_CHANNEL, asymmetric_image, rgb3_expected_flux, write_png

from specsource import convert
from specsource.config import SceneSpec
from specsource.geometry import Target
from specsource.preview import render

W_PX, H_PX = 16, 12
SCENE_WIDTH_MM = 160.0
SCENE_ORIGIN = (0.0, 0.0, -150.0)
TARGET = Target(center_mm=(0.0, 0.0, 0.0), radius_mm=60.0)
FOCAL_MM = 50.0

ORIENTATIONS = {
    # name: (scene normal, scene up, picture as a function of the source-oriented array)
    "default": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), lambda a: a[..., ::-1, ::-1]),
    "upright": ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), lambda a: a),
    "mirrored": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), lambda a: a[..., ::-1, :]),
}


@pytest.fixture(scope="module")
def image_png(tmp_path_factory):
    path = tmp_path_factory.mktemp("roundtrip") / "asym.png"
    return write_png(path, asymmetric_image(W_PX, H_PX))


def _source(tmp_path, png, normal, up, rays_per_pixel, seed):
    out = tmp_path / f"rays-{rays_per_pixel}-{seed}.npy"
    convert(
        png,
        out,
        scene_width=SCENE_WIDTH_MM,
        scene_origin=",".join(map(str, SCENE_ORIGIN)),
        scene_normal=",".join(map(str, normal)),
        scene_up=",".join(map(str, up)),
        target_center="0,0,0",
        target_radius=TARGET.radius_mm,
        rays_per_pixel=rays_per_pixel,
        seed=seed,
        mode="rgb3",
    )
    return out


def _expected(normal, up, rays_per_pixel):
    scene = SceneSpec(
        width_mm=SCENE_WIDTH_MM, origin_mm=SCENE_ORIGIN, normal=normal, up=up
    ).resolve(W_PX, H_PX)
    target = Target(center_mm=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), radius_mm=TARGET.radius_mm)
    mean, var = rgb3_expected_flux(asymmetric_image(W_PX, H_PX), rays_per_pixel, scene, target)
    return mean[list(BAND_CHANNEL)], var[list(BAND_CHANNEL)]  # band order: 464, 549, 611 nm


def _render(path):
    result = render(path, "ideal", focal_length_mm=FOCAL_MM, grid="source", spectral=True)
    assert result.band_wavelengths_nm.tolist() == [464.0, 549.0, 611.0]
    return result


def _chi2(obs, mean, var):
    lit = var > 0
    return float(np.mean((obs[lit] - mean[lit]) ** 2 / var[lit]))


@pytest.mark.parametrize("orientation", list(ORIENTATIONS))
def test_round_trip_in_the_manuals_orientation(tmp_path, image_png, orientation):
    normal, up, view = ORIENTATIONS[orientation]
    result = _render(_source(tmp_path, image_png, normal, up, 40, seed=11))
    # the grid is the image of the source's pixel grid: |m| = s_i/s_o = 75/150
    assert result.grid.shape == (H_PX, W_PX)
    assert result.grid.pixel_width_mm == pytest.approx(0.5 * SCENE_WIDTH_MM / W_PX, rel=1e-9)
    assert result.grid.pixel_height_mm == pytest.approx(0.5 * SCENE_WIDTH_MM / W_PX, rel=1e-9)
    assert result.stats.n_outside == 0 and result.stats.n_lost == 0
    obs = result.band_flux_image()
    mean, var = _expected(normal, up, 40)
    chi2 = _chi2(obs, view(mean), view(var))
    assert 0.7 < chi2 < 1.4, chi2
    # every other orientation is rejected by orders of magnitude
    for other, (_, _, wrong) in ORIENTATIONS.items():
        if other != orientation:
            assert _chi2(obs, wrong(mean), wrong(var)) > 30 * chi2, other
    # and the picture itself: code values recovered as obs/(E/C), the bright L where it belongs
    code = asymmetric_image(W_PX, H_PX).transpose(2, 0, 1)[list(BAND_CHANNEL)]
    assert np.all(np.abs(obs - view(mean)) < 6 * np.sqrt(view(var)))
    recovered = obs / (view(mean) / view(code))
    np.testing.assert_array_equal(recovered[1] > 227, view(code)[1] == 255)


def _psnr(obs, mean):
    return 10 * math.log10(float(mean.max()) ** 2 / float(np.mean((obs - mean) ** 2)))


@pytest.mark.slow  # three renders of growing ray counts: about 2 s
def test_psnr_grows_ten_db_per_decade_of_rays(tmp_path, image_png):
    normal, up, view = ORIENTATIONS["upright"]
    psnr, predicted = [], []
    for m in (20, 200):
        obs = _render(_source(tmp_path, image_png, normal, up, m, seed=3)).band_flux_image()
        mean, var = _expected(normal, up, m)
        psnr.append(_psnr(obs, view(mean)))
        predicted.append(10 * math.log10(float(mean.max()) ** 2 / float(np.mean(var))))
    for got, want in zip(psnr, predicted, strict=True):
        assert got == pytest.approx(want, abs=1.0)
    assert 8.5 < psnr[1] - psnr[0] < 11.5, psnr


def test_result_does_not_depend_on_chunking(tmp_path, image_png):
    path = _source(tmp_path, image_png, (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), 10, seed=2)
    a = render(path, "ideal", grid="source", spectral=True)
    b = render(path, "ideal", grid="source", spectral=True, chunk_rays=777)
    np.testing.assert_allclose(a.band_irradiance, b.band_irradiance, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(a.ray_count, b.ray_count)
    c = render(path, "ideal", grid="auto", size_px=64)
    d = render(path, "ideal", grid="auto", size_px=64, chunk_rays=999)
    assert c.grid == d.grid
    np.testing.assert_allclose(c.xyz, d.xyz, rtol=1e-12, atol=0)


def _spectral_rms(tmp_path, png, rays_per_pixel, options):
    """RMS error (relative to the peak) of the rendered XYZ against the pixels' XYZ."""
    from previewkit import geometric_weight_moments

    from specsource.formats import read_rays
    from specsource.preview.colour import SRGB_FROM_XYZ

    out = tmp_path / f"spectral-{rays_per_pixel}.npy"
    convert(
        png,
        out,
        mode="spectral",
        scene_width=SCENE_WIDTH_MM,
        scene_origin=",".join(map(str, SCENE_ORIGIN)),
        scene_up="0,-1,0",
        target_center="0,0,0",
        target_radius=TARGET.radius_mm,
        rays_per_pixel=rays_per_pixel,
        seed=1,
        **options,
    )
    assert not set(np.unique(read_rays(out).wavelength_nm).tolist()) <= {464.0, 549.0, 611.0}
    result = render(out, "ideal", focal_length_mm=FOCAL_MM, grid="source")
    code = asymmetric_image(W_PX, H_PX) / 255.0
    linear = np.where(code <= 0.04045, code / 12.92, ((code + 0.055) / 1.055) ** 2.4)
    xyz_in = linear @ np.linalg.inv(SRGB_FROM_XYZ).T  # the PNG is sRGB
    scene = SceneSpec(width_mm=SCENE_WIDTH_MM, origin_mm=SCENE_ORIGIN, up=(0.0, -1.0, 0.0)).resolve(
        W_PX, H_PX
    )
    target = Target(center_mm=(0, 0, 0), radius_mm=TARGET.radius_mm)
    eg, _ = geometric_weight_moments(scene, target, W_PX, H_PX)
    want = xyz_in * eg[..., None]  # upright: the picture is the source, pixel by pixel
    scale = float(np.sum(result.xyz * want) / np.sum(want * want))
    rel = (result.xyz - scale * want) / (scale * want.max())
    return float(np.sqrt(np.mean(rel**2)))


@pytest.mark.parametrize(
    ("options", "rms_200"), [({"bands": 31}, 0.005), ({"continuous": True}, 0.015)]
)
def test_spectral_round_trip_reproduces_the_colours(tmp_path, image_png, options, rms_200):
    """Spectral sources: the rendered XYZ of each pixel equals the pixel's XYZ times one scale
    and the pixel's projected solid angle of the target (band weights are corrected per pixel
    in band mode, DESIGN §5), and the error falls with the ray count (≥ 8 dB per decade; the
    stratified sampler does better than the 10 dB of independent sampling)."""
    rms = [_spectral_rms(tmp_path, image_png, m, options) for m in (20, 200)]
    assert rms[1] < rms_200, rms
    assert 20 * math.log10(rms[0] / rms[1]) > 8.0, rms

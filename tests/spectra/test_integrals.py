"""Per-pixel integrals of the spectral models against the dense 1 nm reference.

``integrated_radiance`` (∫ max(L, 0) dλ) and ``xyz`` (∫ L x̄ȳz̄ dλ) are computed
from tables or closed forms; the reference is the model's own dense spectra on
the 1 nm grid (``integrated_radiance_dense``/``xyz_dense``, the computation
``plan_spectral`` used before).  Tolerances are those of docs/spectral.md.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from specsource.spectra import upsample_coefficients
from specsource.spectra._colorimetry import colorimetry, illuminant_spd
from specsource.spectra.jakob2019 import jakob2019_table

RANGE = (380.0, 780.0)
TOL = 1e-4  # relative, the budget quantities (docs/spectral.md)


def _hdr(n: int = 1500, seed: int = 3) -> np.ndarray:
    g = np.random.default_rng(seed)
    return g.random((n, 3)) ** 3 * g.choice([1e-6, 1e-3, 1.0, 10.0, 1e4], size=(n, 1))


def _model(rgb, method, mode, **opt):
    lum = 100.0 if (mode == "emission" or opt.get("illuminant")) else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return upsample_coefficients(rgb, method, mode=mode, white_luminance_cd_m2=lum, **opt)


def _rel(a, b):
    return float((np.abs(a - b) / np.maximum(np.abs(b), 1e-300)).max())


def _xyz_rel(a, b):
    return float((np.abs(a - b).max(-1) / np.maximum(np.abs(b[..., 1]), 1e-300)).max())


CASES = [
    ("jakob2019", "emission", {}, TOL),
    ("jakob2019", "reflectance", {}, TOL),
    pytest.param("jakob2019", "reflectance", {"illuminant": "A"}, TOL, marks=pytest.mark.slow),
    pytest.param("jakob2019", "reflectance", {"dark": "table"}, TOL, marks=pytest.mark.slow),
    ("jakob2019", "emission", {"refine": 1}, 1e-12),
    ("mallett2019", "emission", {}, 1e-12),
    ("smits1999", "emission", {}, 1e-12),
    ("smits1999", "reflectance", {"illuminant": "A"}, 1e-12),
    ("otsu2018", "reflectance", {"near_black_Y": 0.0}, 1e-12),
]


@pytest.mark.parametrize(("method", "mode", "opt", "tol"), CASES)
def test_integrals_match_dense_reference(method, mode, opt, tol, grid17, colorchecker_rgb):
    for rgb in (grid17, colorchecker_rgb, _hdr()):
        if mode == "reflectance":
            rgb = np.clip(rgb, 0.0, 1.0)
        m = _model(rgb, method, mode, **opt)
        lit = np.flatnonzero(rgb.max(1) > 0)
        got = m.integrated_radiance(RANGE, index=lit)
        assert np.all(np.isfinite(got))
        assert _rel(got, m.integrated_radiance_dense(RANGE, index=lit)) <= tol
        assert _xyz_rel(m.xyz(index=lit), m.xyz_dense(index=lit)) <= max(
            tol, 1e-7
        )  # dark Otsu colours: Y from cancelling terms


def test_other_ranges_and_index_forms():
    rgb = _hdr(300)
    m = _model(rgb, "jakob2019", "emission")
    for rng in ((360.0, 830.0), (450.0, 650.0), (400.5, 700.5)):
        assert _rel(m.integrated_radiance(rng), m.integrated_radiance_dense(rng)) <= TOL
    full = m.integrated_radiance(RANGE)
    assert full.shape == (300,)
    idx = np.array([5, -1, 17])
    np.testing.assert_array_equal(m.integrated_radiance(RANGE, index=idx), full[[5, 299, 17]])
    np.testing.assert_array_equal(m.integrated_radiance(RANGE, index=slice(10, 20)), full[10:20])


def test_extremes_are_finite_and_accurate():
    for v in (1e-9, 1e-3, 1.0, 1e3, 1e10, 1e30):
        rgb = np.array([[v, v / 2, v / 3], [v, v, v], [0, 0, v], [v, 0.1 * v, 0.0], [0, 0, 0]])
        m = _model(rgb, "jakob2019", "emission")
        got = m.integrated_radiance(RANGE)
        ref = m.integrated_radiance_dense(RANGE)
        assert np.all(np.isfinite(got)) and got[-1] == 0.0
        assert _rel(got[:-1], ref[:-1]) <= TOL


def test_grey_closed_form():
    """A grey v is the flat spectrum v·E_w: ∫ L = v · radiance_scale · ∫ E_w dλ."""
    v = np.array([[0.25, 0.25, 0.25], [7.0, 7.0, 7.0]])
    m = _model(v, "jakob2019", "emission")
    lam = np.linspace(380, 780, 401)
    e = illuminant_spd(colorimetry("sRGB").illuminant_name, lam)
    want = v[:, 0] * m.radiance_scale * np.trapezoid(e, lam)
    np.testing.assert_allclose(m.integrated_radiance(RANGE), want, rtol=1e-12)


def test_emission_xyz_is_the_colour():
    """Emission XYZ is M·rgb times the radiance scale (the table's round trip, ~1e-5)."""
    rgb = _hdr(500)
    m = _model(rgb, "jakob2019", "emission")
    want = rgb @ colorimetry("sRGB").rgb_to_xyz.T * m.radiance_scale
    assert _xyz_rel(m.xyz(), want) < 2e-3


def test_otsu_clip_is_exact():
    """Otsu's PCA basis goes negative: those pixels take the dense path (the clip acts)."""
    g = np.random.default_rng(0)
    rgb = g.random((800, 3)) * 0.05  # dark colours: mean and components nearly cancel
    m = _model(rgb, "otsu2018", "reflectance", near_black_Y=0.0)
    neg = m.may_be_negative()
    assert neg.any()
    grid, w = m.radiance_weights(RANGE)
    linear = m._weighted(m.basis_integrals(grid, w), np.arange(len(rgb)))
    clipped = m.integrated_radiance(RANGE)
    np.testing.assert_allclose(clipped, m.integrated_radiance_dense(RANGE), rtol=1e-12, atol=0)
    assert np.all(clipped[neg] >= linear[neg])  # the clip only removes negative area


def test_compiled_lookup_equals_table_lookup():
    """The compiled lookup is the NumPy table lookup, bit for bit."""
    g = np.random.default_rng(5)
    rgb = g.random((3000, 3))
    m = _model(rgb, "jakob2019", "emission")
    t = rgb / (2 * rgb.max(1, keepdims=True))
    np.testing.assert_array_equal(m.coefficients, jakob2019_table("sRGB", "emission").lookup(t))
    m = _model(rgb, "jakob2019", "reflectance", dark="table")
    cube = jakob2019_table("sRGB", "reflectance")
    s = np.minimum(rgb.max(1) / cube.levels[1], 1.0)
    np.testing.assert_array_equal(m.coefficients, cube.lookup(rgb / s[:, None]))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_compiled_evaluate_equals_numpy_blocks(dtype):
    g = np.random.default_rng(6)
    m = _model(g.random((700, 3)) * 5, "jakob2019", "emission", dtype=dtype)
    wl = np.linspace(360, 830, 37)
    got = m.evaluate(wl)
    f = m._factor(wl).astype(m.dtype)
    ctx = m._prepare(wl, f)
    ref = np.empty_like(got)
    m._fill(ctx, slice(0, 700), ref)
    np.testing.assert_array_equal(got, ref)
    idx = np.array([3, 600, 0])
    np.testing.assert_array_equal(m.evaluate(wl, index=idx), ref[idx])


def test_plan_uses_model_integrals():
    from specsource.sampling.spectral_plan import _integrated_radiance, _integrated_radiance_dense

    m = _model(_hdr(400), "jakob2019", "emission")
    lit = np.arange(400)
    assert (
        _rel(_integrated_radiance(m, lit, RANGE), _integrated_radiance_dense(m, lit, RANGE)) <= TOL
    )


@pytest.mark.parametrize(
    ("mode", "opt"), [("emission", {}), ("reflectance", {}), ("reflectance", {"dark": "table"})]
)
def test_compiled_lookup_equals_the_former_kernel(mode, opt, monkeypatch):
    """Coefficients, scales and per-pixel integrals (node expansion and exact quadrature
    alike) are those of the former kernel, bit for bit, with or without an index."""
    from lookup_reference import jakob_lookup_reference

    import specsource.spectra._sigmoid_model as sm

    g = np.random.default_rng(12)
    sat = g.random((500, 3)) ** 6 * g.choice([1e-3, 0.4, 1.0, 50.0], size=(500, 1))  # steep
    rgb = np.concatenate([_hdr(3000), sat, [[0.5, 0.5, 0.5], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    if mode == "reflectance":
        rgb = np.minimum(rgb, 1.0)
    idx = np.arange(len(rgb))[::-3].astype(np.int32)

    def run():
        m = _model(rgb, "jakob2019", mode, **opt)
        out = [m.coefficients, m.scale, m.integrated_radiance(RANGE)]
        out.append(m.integrated_radiance(RANGE, index=idx))
        if mode == "emission":  # (the 3-D table's per-node XYZ take seconds to tabulate)
            out += [m.integrated_radiance((400.0, 700.0), index=idx), m.xyz(), m.xyz(index=idx)]
        return out

    got = run()
    with monkeypatch.context() as mp:  # some pixels take the exact quadrature
        mp.setattr(sm, "SPREAD_MAX", np.inf)
        assert not np.array_equal(run()[2], got[2])
    monkeypatch.setattr(sm, "jakob_lookup", jakob_lookup_reference)
    for a, b in zip(got, run(), strict=True):
        np.testing.assert_array_equal(a, b)

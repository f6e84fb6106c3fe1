"""The measured-spectra model: piecewise linear between the file's samples, exact integrals."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.spectra._colorimetry import K_M_LM_PER_W, cmfs_at, illuminant_spd
from specsource.spectra.measured import (
    MeasuredReport,
    MeasuredSpectra,
    _Store,
    hat_matrix,
    hat_product_integrals,
)

UNEVEN = np.array([380.0, 400.0, 433.0, 500.0, 549.5, 550.0, 550.5, 600.0, 701.0, 780.0])


def _model(
    values: np.ndarray, wl: np.ndarray, *, budget: int = 1 << 30, **kw: object
) -> MeasuredSpectra:
    n, k = values.shape
    store = _Store(n, k, budget)
    for a in range(0, n, 3):  # written in pieces, as the strips come
        store.append(values[a : a + 3])
    store.close_writing()
    return MeasuredSpectra(
        wavelengths_nm=wl, pixel_shape=(1, n), store=store, report=MeasuredReport({}), **kw
    )  # type: ignore[arg-type]


def _values(n: int = 7, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.0, 1.0, (n, UNEVEN.size)).astype(np.float32)
    v[0] = 0.01
    v[0, 5] = 3.0  # a line 1 nm wide at its base
    return v


def _dense(model: MeasuredSpectra, g: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.asarray(model.evaluate(g, index=idx), np.float64)


def test_hat_matrix_interpolates_and_is_zero_outside():
    h = hat_matrix(UNEVEN, [370.0, 380.0, 390.0, 549.75, 780.0, 790.0])
    assert h.shape == (6, UNEVEN.size)
    np.testing.assert_allclose(h.sum(axis=1), [0, 1, 1, 1, 1, 0])
    assert h[2, 0] == pytest.approx(0.5) and h[3, 5] == pytest.approx(0.5)


def test_hat_product_integrals_exact_for_linear_pieces():
    g = np.linspace(360.0, 830.0, 471)
    gv = np.sin(g / 40.0) + 2.0
    w = hat_product_integrals(UNEVEN, g, gv, (390.0, 760.0))
    fine = np.linspace(390.0, 760.0, 370 * 200 + 1)  # reference: fine trapezoid of the product
    ref = np.trapezoid(hat_matrix(UNEVEN, fine) * np.interp(fine, g, gv)[:, None], fine, axis=0)
    np.testing.assert_allclose(w, ref, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("budget", [1 << 30, 0])  # in memory, and in a temporary file
def test_integrals_exact_on_an_uneven_grid(budget):
    v = _values()
    m = _model(v, UNEVEN, budget=budget)
    assert m.store.in_memory is (budget > 0)
    # ∫ L dλ over the whole range: the trapezoid over the file's own samples
    np.testing.assert_allclose(
        m.integrated_radiance((380.0, 780.0), index=np.arange(7)),
        np.trapezoid(v.astype(np.float64), UNEVEN, axis=1),
        rtol=1e-6,
    )
    # a part range, against a fine dense reference (edges inside sample intervals)
    fine = np.linspace(420.0, 650.3, 230301)
    ref = np.trapezoid(_dense(m, fine, np.arange(7)), fine, axis=1)
    np.testing.assert_allclose(
        m.integrated_radiance((420.0, 650.3), index=np.arange(7)), ref, rtol=1e-5
    )
    # XYZ: CMFs integrated against the hats, against the fine reference
    fine = np.linspace(380.0, 780.0, 400 * 50 + 1)
    ref_xyz = np.trapezoid(
        _dense(m, fine, np.arange(7))[:, :, None] * cmfs_at(fine)[None], fine, axis=1
    )
    np.testing.assert_allclose(m.xyz(index=np.arange(7)), ref_xyz, rtol=2e-5)


def test_store_in_a_file_matches_memory():
    v = _values(40, seed=3)
    a, b = _model(v, UNEVEN), _model(v, UNEVEN, budget=0)
    idx = np.array([39, 0, 5, 5, 17])
    lam = np.array([550.0, 550.25, 381.0, 779.9, 433.0])
    np.testing.assert_array_equal(a.evaluate(lam, index=idx), b.evaluate(lam, index=idx))
    np.testing.assert_array_equal(a.evaluate_at(lam, idx), b.evaluate_at(lam, idx))
    np.testing.assert_array_equal(b.store.gather(idx), v[idx])


def test_evaluate_at_agrees_with_evaluate_and_peaks_on_the_line():
    v = _values()
    m = _model(v, UNEVEN)
    lam = np.array([380.0, 450.0, 549.75, 550.0, 600.0, 780.0, 379.0 + 1e-9])
    idx = np.zeros(lam.size, np.int64)
    got = m.evaluate_at(lam[:-1], idx[:-1])
    np.testing.assert_allclose(got, m.evaluate(lam[:-1], index=[0])[0], rtol=1e-6)
    assert got[3] == pytest.approx(3.0) and got[2] == pytest.approx(0.5 * (3.0 + 0.01))
    assert m.evaluate_at([379.5], [0])[0] == 0.0  # zero outside the file's range


def test_reflectance_times_illuminant():
    v = np.clip(_values(), 0, 1)
    scale = 100.0 / K_M_LM_PER_W
    m = _model(v, UNEVEN, radiance_scale=scale, illuminant="A")
    lam = np.array([433.0, 500.0, 610.0])
    expect = np.interp(lam, UNEVEN, v[2]) * illuminant_spd("A", lam) * scale
    np.testing.assert_allclose(m.evaluate_at(lam, [2, 2, 2]), expect, rtol=1e-6)
    # a perfect white reflector has Y = Y_w / 683 (luminance 100 cd/m²)
    white = _model(
        np.ones((1, UNEVEN.size), np.float32), UNEVEN, radiance_scale=scale, illuminant="D65"
    )
    assert white.xyz(index=[0])[0, 1] * K_M_LM_PER_W == pytest.approx(100.0, rel=2e-3)


@pytest.mark.parametrize("budget", [1 << 30, 0])
def test_a_pixels_spectrum_does_not_depend_on_the_pixels_evaluated_with_it(budget):
    """Linear interpolation between the file's samples, rounded once to float32, the same
    for any subset of pixels (a BLAS product with the hat matrix rounded a row by the
    number of rows, and a range's rays by how the range was split)."""
    v = _values(1500, seed=5)
    m = _model(v, UNEVEN, budget=budget, radiance_scale=0.37, illuminant="D65")
    g = np.concatenate([np.arange(370.0, 790.0, 1.0), [550.25, 380.0, 780.0]])
    whole = m.evaluate(g, index=np.arange(1500))
    assert whole.dtype == np.float32
    f = 0.37 * illuminant_spd("D65", g)
    inside = (g >= UNEVEN[0]) & (g <= UNEVEN[-1])
    ref = np.array([np.where(inside, np.interp(g, UNEVEN, r), 0.0) for r in np.float64(v)]) * f
    np.testing.assert_array_equal(whole, ref.astype(np.float32))  # one rounding
    rng = np.random.default_rng(1)
    for n in (1, 2, 3, 5, 16, 333, 1499):
        sub = rng.choice(1500, n, replace=False)
        np.testing.assert_array_equal(m.evaluate(g, index=sub), whole[sub])
    one = _model(v[:, :1], UNEVEN[5:6])  # a single sample: defined at its wavelength only
    got = one.evaluate([549.0, 550.0, 551.0], index=[0, 1])
    np.testing.assert_array_equal(got, [[0.0, v[0, 0], 0.0], [0.0, v[1, 0], 0.0]])

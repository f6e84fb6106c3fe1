"""Property tests (hypothesis): bounds, finiteness and scale for any valid input."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from specsource.spectra import upsample

WL = np.arange(360.0, 831.0, 10.0)
unit = arrays(np.float64, (8, 3), elements=st.floats(0.0, 1.0))
# normal floats (subnormal values underflow when scaled, whatever the method)
hdr = arrays(np.float64, (8, 3), elements=st.one_of(st.just(0.0), st.floats(1e-290, 1e12)))
tiny = arrays(np.float64, (4, 3), elements=st.floats(0.0, 1e-300))


@settings(max_examples=40, deadline=None)
@given(unit)
def test_reflectance_bounded(rgb):
    for method in ("jakob2019", "mallett2019"):
        s = upsample(rgb, method, mode="reflectance", wavelengths_nm=WL)
        assert np.all(s >= 0.0)
        assert np.all(s <= 1.0 + 1e-8)


@settings(max_examples=40, deadline=None)
@given(hdr, st.floats(1e-6, 1e6))
def test_emission_finite_and_scale_exact(rgb, k):
    s = upsample(rgb, wavelengths_nm=WL)
    assert np.all(np.isfinite(s)) and np.all(s >= 0)
    np.testing.assert_allclose(upsample(k * rgb, wavelengths_nm=WL), k * s, rtol=1e-6, atol=0)


@settings(max_examples=20, deadline=None)
@given(tiny)
def test_subnormal_inputs_stay_finite(rgb):
    s = upsample(rgb, wavelengths_nm=WL, refine=1)
    assert np.all(np.isfinite(s)) and np.all(s >= 0)


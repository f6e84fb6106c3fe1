"""Property tests (hypothesis): bounds, finiteness and scale for any valid input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from specsource.spectra import upsample

WL = np.arange(360.0, 831.0, 10.0)
unit = arrays(np.float64, (8, 3), elements=st.floats(0.0, 1.0))
# normal floats (subnormal values underflow when scaled, whatever the method)
hdr = arrays(np.float64, (8, 3), elements=st.one_of(st.just(0.0), st.floats(1e-290, 1e12)))
tiny = arrays(np.float64, (4, 3), elements=st.floats(0.0, 1e-300))


def _assert_bounded(s: np.ndarray) -> None:
    assert np.all(s >= 0.0)
    assert np.all(s <= 1.0 + 1e-8)


@settings(max_examples=40, deadline=None)
@given(rgb=unit)
def test_reflectance_bounded(rgb, small_table):
    """Every path of a reflectance stays within [0, 1]: jakob2019's 3-D table (bright
    colours), its emission slice scaled (dark ones), the paper's lookup everywhere, the
    refinement; mallett2019's basis.  The bound is the sigmoid's and the scale's, whatever
    the table, so the session's cheap 12³ table stands in for the 64³ default (the
    default is checked on the 17³ grid in test_jakob2019.py, and below with -m slow)."""
    for options in ({}, {"dark": "table"}, {"refine": 1}):
        _assert_bounded(
            upsample(rgb, mode="reflectance", wavelengths_nm=WL, table=small_table, **options)
        )
    _assert_bounded(upsample(rgb, "mallett2019", mode="reflectance", wavelengths_nm=WL))


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(rgb=unit)
def test_reflectance_bounded_default_table(rgb, srgb_reflectance_table):
    """As :func:`test_reflectance_bounded` with the default 64³ table (built once a session,
    ~25 s, unless ``$SPECSOURCE_CACHE_DIR`` holds it)."""
    for refine in (0, 1):
        _assert_bounded(upsample(rgb, mode="reflectance", wavelengths_nm=WL, refine=refine))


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

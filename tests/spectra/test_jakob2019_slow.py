"""Slow jakob2019 checks: full-size table builds (run with -m slow)."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.spectra import upsample_coefficients
from specsource.spectra.jakob2019 import build_jakob2019_table, load_table, packaged_table_path

pytestmark = pytest.mark.slow


def test_shipped_table_equals_a_fresh_build():
    shipped = load_table(packaged_table_path("sRGB", "emission", 256))
    fresh = build_jakob2019_table("sRGB", "emission", 256)
    assert shipped.key == fresh.key
    # stored as float32: the rounding of the coefficients, nothing more
    np.testing.assert_allclose(shipped.coefficients, fresh.coefficients, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize(
    ("space", "cname", "illuminant", "lo", "hi"),
    [
        ("Rec.2020", "ITU-R BT.2020", "D65", 0.05, 0.15),  # research: 10.4 % (32³, 20 GN steps)
        ("ACEScg", "ACEScg", "ACES", 0.10, 0.22),  # research: 16.4 %
    ],
)
def test_wide_gamut_reflectance_grid(make_harness, grid17, space, cname, illuminant, lo, hi):
    """A 17³ grid of the space as reflectances: the unreachable share is physics
    (mostly outside the reflectance gamut) and is reported, not hidden."""
    h = make_harness(cname, illuminant)
    model = upsample_coefficients(grid17, colourspace=space, mode="reflectance")
    dE = h.round_trip(model, grid17)
    rep = model.report
    assert rep.n_unreachable == int(np.sum(dE > 1.0))
    assert lo < rep.n_unreachable / len(grid17) < hi
    assert rep.worst_delta_E == pytest.approx(dE.max(), rel=0.02)
    if illuminant != "D65":
        return  # under another white, sRGB's reflectance gamut is not contained
    # colours that sRGB can hold (as D65 reflectances) are reached
    from specsource.spectra._colorimetry import colorimetry

    cm, srgb = colorimetry(space), colorimetry("sRGB")
    inner = np.clip(grid17 * 0.9 + 0.05, 0, 1) @ (cm.xyz_to_rgb @ srgb.rgb_to_xyz).T
    inner = inner[np.all(inner >= 0, -1) & np.all(inner <= 1, -1)]
    assert (
        h.round_trip(
            upsample_coefficients(inner, colourspace=space, mode="reflectance"), inner
        ).max()
        < 1.0
    )

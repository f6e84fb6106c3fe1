"""upsample_image: the image's linear RGB as the model's source, copied only where needed."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.spectra.image_model import upsample_image
from specsource.spectra.options import UpsamplingOptions


def _rgb(h: int = 12, w: int = 9) -> np.ndarray:
    rng = np.random.default_rng(4)
    return rng.uniform(0.0, 3.0, (h, w, 3)).astype(np.float32)  # HDR: above 1 too


def _up(rgb: np.ndarray, mask: np.ndarray, **kw: object):
    return upsample_image(
        rgb, mask, working_space="sRGB", white_luminance_cd_m2=100.0,
        options=UpsamplingOptions(**kw),  # type: ignore[arg-type]
    )  # fmt: skip


def test_an_all_lit_float32_image_is_shared_read_only_and_gives_the_copys_spectra():
    rgb = _rgb()
    before = rgb.copy()
    lit = np.ones(rgb.shape[:2], bool)
    shared = _up(rgb, lit)
    assert np.shares_memory(shared.rgb, rgb)
    assert not shared.rgb.flags.writeable and rgb.flags.writeable
    copied = _up(rgb.astype(np.float64), lit)  # another dtype: a float32 copy
    assert not np.shares_memory(copied.rgb, rgb)
    np.testing.assert_array_equal(copied.rgb, shared.rgb)
    wl = np.array([450.0, 550.0, 650.0])
    np.testing.assert_array_equal(shared.model.evaluate(wl), copied.model.evaluate(wl))
    np.testing.assert_array_equal(
        shared.model.integrated_radiance(), copied.model.integrated_radiance()
    )
    np.testing.assert_array_equal(rgb, before)


@pytest.mark.parametrize("case", ["masked", "reflectance", "strided"])
def test_a_copy_where_pixels_are_zeroed_or_clipped_and_the_input_is_untouched(case):
    rgb = _rgb()
    mask = np.ones(rgb.shape[:2], bool)
    kw: dict[str, object] = {}
    if case == "masked":
        mask[3, 4] = False
    elif case == "reflectance":
        kw["interpretation"] = "reflectance"
        rgb = np.minimum(rgb, 1.5)
    else:
        rgb = _rgb(12, 18)[:, ::2]  # not contiguous
    before = rgb.copy()
    got = _up(rgb, mask, **kw)
    assert not np.shares_memory(got.rgb, rgb)
    np.testing.assert_array_equal(rgb, before)
    want = before.reshape(-1, 3).copy()
    want[~mask.reshape(-1)] = 0.0
    if case == "reflectance":
        want = np.minimum(want, 1.0)
        assert got.clipped_reflectance == int((before.reshape(-1, 3) > 1).any(axis=1).sum()) > 0
    np.testing.assert_array_equal(got.rgb.reshape(-1, 3), want)

"""jakob2019 defers its coefficient lookup until something reads the coefficients.

A plan needs only the per-pixel integrals, which come from the RGB and the tables: the
coefficients (a quarter of a 4K frame's dry run) are looked up when rays are drawn, and
are then bit for bit those of an eager lookup.
"""

from __future__ import annotations

import pickle
import threading

import numpy as np
import pytest

import specsource
from specsource.spectra.jakob2019 import upsample_jakob2019


@pytest.fixture(scope="module")
def rgb():
    rng = np.random.default_rng(11)
    px = rng.random((64, 48, 3)).astype(np.float32) * np.array([1.0, 0.8, 1.3], np.float32)
    px[0, :4] = [[0, 0, 0], [0.5, 0.5, 0.5], [1e-9, 0, 0], [3.0, 0.1, 0.0]]
    return px


def _read_only(a: np.ndarray) -> np.ndarray:
    b = a.copy()
    b.flags.writeable = False
    return b


@pytest.mark.parametrize("mode", ["emission", "reflectance"])
def test_deferred_coefficients_equal_an_eager_lookup_bit_for_bit(rgb, mode, small_table):
    kw = {"mode": mode}
    if mode == "reflectance":  # the 3-D lookup, on a small table (cheap to build)
        rgb, kw = np.clip(rgb, 0, 1), kw | {"table": small_table}
    eager = upsample_jakob2019(rgb.copy(), **kw)  # a writeable array: looked up now
    lazy = upsample_jakob2019(_read_only(rgb), **kw)
    assert not eager.pending and lazy.pending
    assert lazy.nbytes == eager.nbytes
    # the integrals need no coefficients
    np.testing.assert_array_equal(lazy.integrated_radiance(), eager.integrated_radiance())
    np.testing.assert_array_equal(lazy.xyz(), eager.xyz())
    assert lazy.pending
    # the first read of either array runs the lookup
    assert lazy.scale.dtype == eager.scale.dtype
    assert not lazy.pending
    np.testing.assert_array_equal(lazy.coefficients, eager.coefficients)
    np.testing.assert_array_equal(lazy.scale, eager.scale)
    assert lazy.coefficients.dtype == eager.coefficients.dtype
    wl = np.array([400.0, 555.0, 700.0])
    np.testing.assert_array_equal(lazy.evaluate(wl), eager.evaluate(wl))
    assert lazy.nbytes == eager.nbytes


def test_a_model_that_reads_its_coefficients_at_once_does_not_defer(rgb):
    src = _read_only(rgb)
    assert not upsample_jakob2019(src, refine=1).pending  # refined from the lookup
    assert not upsample_jakob2019(src, check_gamut=True).pending  # the report reads them


def test_the_lookup_runs_once_whatever_the_threads(rgb, monkeypatch):
    model = upsample_jakob2019(_read_only(rgb))
    calls = []
    lookup = model.lookup
    assert lookup is not None
    barrier = threading.Barrier(4)

    def counted():
        calls.append(1)
        return lookup()

    object.__setattr__(model, "lookup", counted)
    seen = []

    def read():
        barrier.wait()
        seen.append(model.coefficients)

    threads = [threading.Thread(target=read) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(calls) == 1
    assert all(s is seen[0] for s in seen)


def test_a_pickled_model_carries_its_coefficients_not_the_lookup(rgb):
    model = upsample_jakob2019(_read_only(rgb))
    copy = pickle.loads(pickle.dumps(model))
    assert not model.pending and not copy.pending and copy.lookup is None
    np.testing.assert_array_equal(copy.coefficients, model.coefficients)
    np.testing.assert_array_equal(copy.scale, model.scale)


def test_an_unknown_attribute_is_still_an_attribute_error(rgb):
    model = upsample_jakob2019(_read_only(rgb))
    with pytest.raises(AttributeError, match="no attribute 'coefficent'"):
        model.coefficent  # noqa: B018
    assert model.pending


def test_a_dry_run_never_looks_the_coefficients_up(example_png, tmp_path):
    from specsource.costs import LOOKUP_S

    job = specsource.plan(example_png, rays=5000, seed=2)
    plan = job.estimate("zemax")
    model = job.model.model
    assert model.pending and "coefficients" not in job.timings
    # the estimate counts the lookup still to come
    again = specsource.plan(example_png, rays=5000, seed=2)
    again.model.model.resolve()
    assert plan.remaining_seconds == pytest.approx(
        again.estimate("zemax").remaining_seconds + len(model) * LOOKUP_S
    )
    job.write(tmp_path / "a.sdf")
    assert not model.pending and job.timings["coefficients"] > 0
    # the same file as a job whose lookup ran before the plan
    eager = specsource.plan(example_png, rays=5000, seed=2)
    eager.model.model.resolve()
    eager.write(tmp_path / "b.sdf")
    assert (tmp_path / "a.sdf").read_bytes() == (tmp_path / "b.sdf").read_bytes()

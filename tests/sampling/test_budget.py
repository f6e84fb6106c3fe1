"""Ray budget: largest-remainder allocation in proportion to pixel power."""

from __future__ import annotations

import budget_reference as reference
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from specsource.errors import OptionError
from specsource.sampling import budget
from specsource.sampling.budget import allocate_rays, largest_remainder


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0, 1e6, allow_nan=False, allow_subnormal=False), min_size=1, max_size=40),
    st.integers(0, 10_000),
)
def test_largest_remainder_is_exact_and_within_one_of_the_quota(weights, total):
    w = np.asarray(weights)
    n = largest_remainder(w, total)
    if w.sum() == 0:
        assert n.sum() == 0
        return
    assert n.sum() == total
    quota = w * total / w.sum()
    assert np.all(n >= np.floor(quota) - 1e-9) and np.all(n <= np.ceil(quota) + 1e-9)
    assert np.all(n[w == 0] == 0)


def test_largest_remainder_known_case_and_ties():
    # Hamilton's method on the textbook case: quotas 4.32, 3.24, 2.44 -> 4, 3, 3.
    assert largest_remainder(np.array([432, 324, 244]), 10).tolist() == [4, 3, 3]
    # Equal remainders: the earlier position wins, deterministically.
    assert largest_remainder(np.ones(4), 2).tolist() == [1, 1, 0, 0]


def test_allocate_mean_per_lit_pixel_and_minimum():
    power = np.array([[0.0, 1.0], [3.0, 0.0]])
    counts = allocate_rays(power, rays_per_pixel=10)
    assert counts.tolist() == [[0, 5], [15, 0]]
    counts = allocate_rays(power, rays=8, min_rays_per_pixel=3)
    assert counts.sum() == 8 and counts[0, 1] >= 3 and counts[1, 0] >= 3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "--rays: give exactly one of --rays and --rays-per-pixel"),
        (
            {"rays": 5, "rays_per_pixel": 2},
            "--rays: give exactly one of --rays and --rays-per-pixel",
        ),
        ({"rays_per_pixel": -1}, "--rays-per-pixel: expected a positive number, got -1"),
        (
            {"rays": 3, "min_rays_per_pixel": 2},
            "--min-rays-per-pixel: 2 rays for each of 2 lit pixels needs 4 rays",
        ),
    ],
)
def test_bad_budgets(kwargs, message):
    with pytest.raises(OptionError) as err:
        allocate_rays(np.array([1.0, 2.0, 0.0]), **kwargs)
    assert str(err.value).startswith(message)


def _stable_sort_reference(weights, total):
    """Hamilton's method with a full stable sort (the former implementation)."""
    flat = np.asarray(weights, np.float64).reshape(-1)
    quota = flat / flat.sum() * total
    base = np.floor(quota).astype(np.int64)
    left = int(total - base.sum())
    if left > 0:
        frac = quota - base
        frac[flat == 0] = -1.0
        base[np.argsort(-frac, kind="stable")[:left]] += 1
    return base


@pytest.mark.parametrize("kind", ["random", "ties", "rounded"])
def test_linear_time_selection_equals_the_stable_sort(kind):
    rng = np.random.default_rng({"random": 1, "ties": 2, "rounded": 3}[kind])
    for _ in range(100):
        n = int(rng.integers(1, 3000))
        if kind == "random":
            w = rng.random(n)
        elif kind == "ties":  # many equal remainders and zeros
            w = rng.integers(0, 4, n).astype(float)
        else:
            w = np.round(rng.random(n), 2)
        if w.sum() == 0:
            continue
        total = int(rng.integers(0, 5 * n))
        assert np.array_equal(largest_remainder(w, total), _stable_sort_reference(w, total))


# -- the compiled passes against the NumPy budget they replaced ------------------------------
def _weights(rng, kind, n):
    if kind == "random":
        return rng.random(n)
    if kind == "ties":  # many equal remainders and zeros
        return rng.integers(0, 4, n).astype(float)
    if kind == "rounded":
        return np.round(rng.random(n), 2)
    if kind == "equal":
        return np.ones(n)
    if kind == "sparse":
        return rng.random(n) * (rng.random(n) < 0.05)
    return rng.random(n) ** 8 * 10.0 ** rng.integers(-30, 30, n)  # "wide": 60 decades


KINDS = ["random", "ties", "rounded", "equal", "sparse", "wide"]


@pytest.mark.parametrize("kind", KINDS)
def test_compiled_largest_remainder_equals_the_numpy_reference(kind):
    rng = np.random.default_rng(KINDS.index(kind))
    for _ in range(60):
        n = int(rng.integers(1, 4000))
        w = _weights(rng, kind, n)
        total = int(rng.integers(0, 6 * n))
        np.testing.assert_array_equal(
            largest_remainder(w, total), reference.largest_remainder(w, total)
        )


@pytest.mark.parametrize("kind", KINDS)
def test_compiled_budget_equals_the_numpy_reference_over_many_blocks(kind):
    """Arrays of several blocks (the selection's histogram and ties cross blocks)."""
    rng = np.random.default_rng(10 + KINDS.index(kind))
    n = 3 * budget._BLOCK + 12345  # 798,777 = 3 × 266,259
    p = _weights(rng, kind, n).reshape(3, -1)
    for kwargs in ({"rays_per_pixel": 3.7}, {"rays": 10 * n + 7, "min_rays_per_pixel": 2}):
        np.testing.assert_array_equal(
            allocate_rays(p, **kwargs), reference.allocate_rays(p, **kwargs)
        )


def test_unlit_pixels_weigh_nothing_and_infinite_power_is_refused():
    p = np.array([[1.0, np.nan, -2.0, 0.0, -0.0, 3.0]])
    for kwargs in ({"rays": 11}, {"rays_per_pixel": 2.5, "min_rays_per_pixel": 1}):
        got = allocate_rays(p, **kwargs)
        np.testing.assert_array_equal(got, reference.allocate_rays(p, **kwargs))
        assert got[0, 1:5].tolist() == [0, 0, 0, 0]
    with pytest.raises(ValueError, match="finite"):
        allocate_rays(np.array([1.0, np.inf]), rays=4)
    for bad in ([1.0, np.nan], [1.0, -1.0], [np.inf]):
        with pytest.raises(ValueError, match="finite"):
            largest_remainder(np.array(bad), 4)


def test_as_many_rays_left_as_weights_gives_one_to_each():
    # (1/49)·49 rounds below 1: every floor is 0 and all 49 rays are left over
    w = np.ones(49)
    assert np.floor(w / w.sum() * 49).sum() == 0
    for total in (48, 49, 50):
        got = largest_remainder(w, total)
        np.testing.assert_array_equal(got, reference.largest_remainder(w, total))
        assert got.sum() == total

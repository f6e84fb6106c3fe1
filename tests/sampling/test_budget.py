"""Ray budget: largest-remainder allocation in proportion to pixel power."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from specsource.errors import OptionError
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

"""The bench's error measures against closed forms and colour-science."""

from __future__ import annotations

import math

import numpy as np
import pytest

from specsource.bench.metrics import (
    ciede2000,
    misplaced_fraction,
    pareto_front,
    psnr_db,
    rmse,
    summary,
    xyz_to_lab,
)
from specsource.colourspace._colour import import_colour

# Sharma, Wu & Dalal (2005), Table 1: (L*a*b* 1, L*a*b* 2, ΔE00), including the hue-angle
# and achromatic cases their data set was made to catch.
SHARMA = [
    ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
    ((50.0, 3.1571, -77.2803), (50.0, 0.0, -82.7485), 2.8615),
    ((50.0, 2.8361, -74.0200), (50.0, 0.0, -82.7485), 3.4412),
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.4900, -0.0010), (50.0, -2.4900, 0.0009), 7.1792),
    ((50.0, 2.4900, -0.0010), (50.0, -2.4900, 0.0010), 7.1792),
    ((50.0, 2.4900, -0.0010), (50.0, -2.4900, 0.0011), 7.2195),
    ((50.0, 2.4900, -0.0010), (50.0, -2.4900, 0.0012), 7.2195),
    ((50.0, 2.5000, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ((2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082),
]


@pytest.mark.parametrize(("lab_1", "lab_2", "expected"), SHARMA)
def test_ciede2000_reproduces_sharmas_table(lab_1, lab_2, expected):
    assert float(ciede2000(lab_1, lab_2)) == pytest.approx(expected, abs=5e-5)
    assert float(ciede2000(lab_2, lab_1)) == pytest.approx(expected, abs=5e-5)  # symmetric


def test_ciede2000_equals_colour_science_on_random_pairs():
    colour = import_colour()
    rng = np.random.default_rng(3)
    a = rng.uniform([0, -128, -128], [100, 128, 128], (5000, 3))
    b = np.concatenate(
        [
            a[:2500] + rng.normal(0, 3, (2500, 3)),
            rng.uniform([0, -128, -128], [100, 128, 128], (2500, 3)),
        ]
    )
    b[:10, 1:] = 0.0  # achromatic partners
    np.testing.assert_allclose(ciede2000(a, b), colour.delta_E(a, b, method="CIE 2000"), atol=1e-9)


def test_identical_colours_have_zero_difference():
    lab = np.array([[50.0, 10.0, -20.0], [0.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    np.testing.assert_array_equal(ciede2000(lab, lab), 0.0)


def test_lab_matches_colour_science_and_puts_white_at_100():
    colour = import_colour()
    white = np.array([0.95047, 1.0, 1.08883])
    rng = np.random.default_rng(1)
    xyz = rng.uniform(0, 1.2, (1000, 3))
    xyz[:5] *= 1e-4  # the linear segment near black
    want = colour.XYZ_to_Lab(xyz, colour.XYZ_to_xy(white))
    np.testing.assert_allclose(xyz_to_lab(xyz, white), want, atol=1e-9)
    np.testing.assert_allclose(xyz_to_lab(white, white), [100.0, 0.0, 0.0], atol=1e-12)


def test_psnr_of_a_perfect_image_is_infinite():
    ref = np.random.default_rng(0).random((8, 8, 3))
    assert psnr_db(ref, ref) == math.inf


def test_psnr_of_a_known_error():
    ref = np.zeros((4, 5, 3))
    assert psnr_db(ref + 0.1, ref) == pytest.approx(20.0, abs=1e-12)  # MSE 0.01, peak 1
    assert psnr_db(ref + 0.1, ref, peak=10.0) == pytest.approx(40.0, abs=1e-12)


def test_doubling_the_noise_lowers_psnr_by_six_db():
    rng = np.random.default_rng(2)
    ref = rng.random((32, 32, 3))
    noise = rng.normal(0.0, 0.01, ref.shape)
    drop = psnr_db(ref + noise, ref) - psnr_db(ref + 2 * noise, ref)
    assert drop == pytest.approx(20 * math.log10(2.0), abs=1e-9)  # 6.02 dB


def test_rmse_and_summary():
    assert rmse([1.0, 2.0, 3.0], [1.0, 2.0, 5.0]) == pytest.approx(math.sqrt(4 / 3))
    assert rmse(np.ones(7), np.ones(7)) == 0.0
    mean, p95 = summary(np.arange(101.0))
    assert mean == 50.0 and p95 == pytest.approx(95.0)
    assert all(math.isnan(v) for v in summary([]))


def test_misplaced_fraction():
    p = np.array([0.5, 0.5, 0.0])
    assert misplaced_fraction(p, p) == 0.0
    assert misplaced_fraction([1.0, 0.0], [0.0, 1.0]) == 1.0
    assert misplaced_fraction([0.5, 0.25, 0.25], [0.25, 0.25, 0.5]) == pytest.approx(0.25)


def test_pareto_front_of_a_hand_made_set():
    #            a    b    c    d    e    f    g     h (tie with b)
    cost = [1.0, 2.0, 3.0, 1.5, 4.0, 0.5, np.nan, 2.0]
    error = [5.0, 3.0, 4.0, 6.0, 1.0, 9.0, 0.1, 3.0]
    # f (fastest), a, b and its tie h, e (most accurate); c is beaten by b, d by a; g has no cost
    assert pareto_front(cost, error).tolist() == [True, True, False, False, True, True, False, True]


def test_pareto_front_edge_cases():
    assert pareto_front([], []).tolist() == []
    assert pareto_front([1.0], [1.0]).tolist() == [True]
    assert pareto_front([1.0, 1.0], [2.0, 1.0]).tolist() == [False, True]  # same cost, better error
    with pytest.raises(ValueError, match="equal lengths"):
        pareto_front([1.0, 2.0], [1.0])

"""The vectorised ``% .6E`` formatter against Python's (= C printf's) formatting."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.formats.numtext import E6_WIDTH, format_e6, format_e6_lines, parse_e6_lines


def reference(values: np.ndarray) -> list[bytes]:
    return [("% .6E" % float(v)).encode() for v in values.ravel()]  # noqa: UP031 - printf is the reference


def formatted(values: np.ndarray) -> list[bytes]:
    out = format_e6(values)
    assert out.shape == (*values.shape, E6_WIDTH)
    return [bytes(row) for row in out.reshape(-1, E6_WIDTH)]


def test_random_bit_patterns_exact() -> None:
    """Every finite float32 class: random bit patterns cover all exponents, signs, subnormals."""
    rng = np.random.default_rng(7)
    values = rng.integers(0, 2**32, 200_000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    values = values[np.isfinite(values)]
    assert formatted(values) == reference(values)


def test_wide_magnitudes_exact() -> None:
    rng = np.random.default_rng(8)
    mantissa = rng.uniform(1, 10, 100_000) * rng.choice([-1, 1], 100_000)
    values = (mantissa * 10.0 ** rng.integers(-40, 38, 100_000)).astype(np.float32)
    assert formatted(values) == reference(values)


def test_decade_boundaries_and_ties() -> None:
    """Powers of ten and their float32 neighbours, values that round into the next decade,
    exact decimal ties (rounded half to even, like printf) and the extremes."""
    powers = (10.0 ** np.arange(-45, 39)).astype(np.float32)
    powers = powers[powers > 0]
    special = np.array(
        [0.0, -0.0, 1.0, -1.0, 9.9999995, -9.9999995, 99999995.0, 0.99999994, 9.99999950273831e-33,
         1234567.5, 1234568.5, 12345675.0, 0.5, 0.25, 0.125, 1e-45, -1e-45, 1.1754942e-38,
         1.1754944e-38, 3.4028235e38, -3.4028235e38, 0.1, 0.2, 0.3, 450.0, 0.45, 0.55, 0.65],
        np.float32,
    )  # fmt: skip
    values = np.concatenate(
        [
            special,
            powers,
            np.nextafter(powers, np.float32(np.inf)),
            np.nextafter(powers, np.float32(0)),
            -powers,
        ]
    )
    assert formatted(values) == reference(values)
    # The only float32 values just below a power of ten that round up into it:
    carry = np.array(
        [9.99999950273831e-33, 9.999999579117232e-26, 9.999999506879345e-17], np.float32
    )
    assert formatted(carry) == [b" 1.000000E-32", b" 1.000000E-25", b" 1.000000E-16"]
    assert formatted(-carry[:1]) == [b"-1.000000E-32"]
    assert formatted(np.array([9.9999995], np.float32)) == [b" 9.999999E+00"]  # float32 9.999999
    assert formatted(np.array([1234567.5], np.float32)) == [b" 1.234568E+06"]  # tie to even
    assert formatted(np.array([1234568.5], np.float32)) == [b" 1.234568E+06"]  # tie to even
    assert formatted(np.array([-0.0], np.float32)) == [b"-0.000000E+00"]


def test_every_binade() -> None:
    """A few values in each of the 254 normal binades and near their edges."""
    exponents = np.arange(1, 255, dtype=np.uint32) << 23
    offsets = np.array([0, 1, 2**22, 2**23 - 1, 1234567], np.uint32)
    values = (exponents[:, None] | offsets[None, :]).view(np.float32).ravel()
    assert formatted(values) == reference(values)


def test_shapes_and_lines() -> None:
    assert bytes(format_e6(np.float32(0.25))) == b" 2.500000E-01"
    table = np.array([[0.0, -2.5], [1e10, 4.5e-7]], np.float32)
    lines = format_e6_lines(table)
    assert lines.shape == (2, 14 * 2 + 2)
    assert lines.tobytes() == (b"  0.000000E+00 -2.500000E+00\r\n  1.000000E+10  4.500000E-07\r\n")
    assert format_e6_lines(np.zeros((0, 8), np.float32)).shape == (0, 114)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_rejected(bad: float) -> None:
    with pytest.raises(ValueError, match="finite"):
        format_e6(np.array([1.0, bad], np.float32))
    with pytest.raises(ValueError, match="2-D"):
        format_e6_lines(np.zeros(3, np.float32))


def test_fixed_width_parser_matches_a_general_parser() -> None:
    rng = np.random.default_rng(9)
    mantissa = rng.uniform(1, 10, (20_000, 8)) * rng.choice([-1, 1], (20_000, 8))
    values = (mantissa * 10.0 ** rng.integers(-16, 28, (20_000, 8))).astype(np.float32)
    values[0, :3] = [0.0, -0.0, 1.0]
    data = format_e6_lines(values).tobytes()
    parsed = parse_e6_lines(data, 8)
    assert parsed is not None
    expected = np.array(data.split(), dtype=np.float64).reshape(-1, 8)  # strtod
    np.testing.assert_array_equal(parsed, expected)
    assert np.signbit(parsed[0, 1])
    lf = data.replace(b"\r\n", b"\n")
    np.testing.assert_array_equal(parse_e6_lines(lf, 8), expected)
    # anything else goes to the general parser
    assert parse_e6_lines(data[:-1], 8) is None
    assert parse_e6_lines(data.replace(b"E+", b"e+", 1), 8) is None
    assert parse_e6_lines(data, 7) is None
    assert parse_e6_lines(b"", 8) is None


def test_fixed_width_parser_extreme_exponents_within_one_ulp() -> None:
    rng = np.random.default_rng(10)
    values = (rng.uniform(1, 10, (5000, 8)) * 10.0 ** rng.integers(-44, 38, (5000, 8))).astype(
        np.float32
    )
    data = format_e6_lines(values).tobytes()
    expected = np.array(data.split(), dtype=np.float64).reshape(-1, 8)
    np.testing.assert_allclose(parse_e6_lines(data, 8), expected, rtol=2.3e-16, atol=0)

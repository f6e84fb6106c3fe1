"""Vectorised fixed-width ``%.6E`` text for float32 values (the TracePro writer's number format).

Python's ``'%.6E' % v`` costs about a microsecond per number, far too slow for text
ray files of millions of rays (8 numbers per ray).  :func:`format_e6` produces the
same text for whole arrays at once: the decimal exponent and the seven significant
digits are computed with float64 and integer arithmetic and written into a
``uint8`` byte array through small lookup tables.

The result is *exactly* what C ``printf("% .6E", (double) v)`` and Python's
``'% .6E' % v`` print (correctly rounded, ties to even), including values such as
``9.9999995`` that round up into the next decade: the float64 scaling of a float32
value is accurate to about 2e-9 of a unit in the 7th digit, and the rare values
whose fraction lies within 1e-7 of a rounding tie are re-done with Python's own
formatting, so no value is ever mis-rounded.

Each field is 13 bytes: a sign column (``' '`` or ``'-'``), one digit, ``'.'``, six
digits, ``'E'``, the exponent sign and two exponent digits (float32 decimal
exponents lie within -45..38, so two digits always suffice).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["E6_WIDTH", "format_e6", "format_e6_lines", "parse_e6_lines"]

#: Bytes per formatted number: ``[sign]d.ddddddE[+-]dd``.
E6_WIDTH = 13

_POW_OFFSET = 64
#: Correctly rounded float64 powers of ten, ``_POW10[p + _POW_OFFSET] == 10.0**p``.
_POW10 = np.array([float(f"1e{p}") for p in range(-_POW_OFFSET, _POW_OFFSET + 1)])
_TIE_TOLERANCE = 1e-7
_BLOCK = 1 << 15


def _words(chunks: list[bytes]) -> NDArray[np.uint16]:
    """Two-byte ASCII strings as little-endian uint16 words."""
    return np.frombuffer(b"".join(chunks), "<u2").copy()


# A field is written as 7 two-byte words: [separator, sign] [digit, "."] [dd] [dd] [dd]
# [E, exponent sign] [exponent dd].  Writing whole words through small tables is several
# times faster than scattering single bytes.
_W_SIGN = _words([b"  ", b" -"])
_W_LEAD = _words([b"%d." % d for d in range(10)])
_W_PAIR = _words([b"%02d" % d for d in range(100)])
_W_ESIGN = _words([b"E+", b"E-"])
_W_CRLF = _words([b"\r\n"])[0]


def format_e6(values: ArrayLike) -> NDArray[np.uint8]:
    """Format float32 values as fixed-width ``% .6E`` ASCII text.

    Parameters
    ----------
    values : array_like
        Finite numbers; they are converted to float32 first (the text is that of
        the float32 value, widened exactly to float64).

    Returns
    -------
    ndarray of uint8, shape ``values.shape + (13,)``
        The ASCII bytes, e.g. ``b" 1.234568E+06"`` for 1234567.5 and
        ``b"-1.000000E+01"`` for -9.9999995.

    Raises
    ------
    ValueError
        If a value is NaN or infinite.
    """
    v32 = np.asarray(values, dtype=np.float32)
    words = np.empty((*v32.shape, 7), "<u2")
    _format_words(v32, words)
    return words.view(np.uint8)[..., 1:]


def format_e6_lines(columns: ArrayLike) -> NDArray[np.uint8]:
    """Format a table of float32 values as text lines of ``% .6E`` fields.

    Parameters
    ----------
    columns : (N, C) array_like
        Finite numbers, one row per line.

    Returns
    -------
    ndarray of uint8, shape ``(N, 14·C + 2)``
        Each line is ``C`` fields of a space and a 13-byte :func:`format_e6` number,
        then ``"\\r\\n"``, e.g. ``"  1.000000E+00 -2.500000E-01\\r\\n"``.  ``.tobytes()``
        gives the text of all lines.

    Raises
    ------
    ValueError
        If a value is NaN or infinite, or ``columns`` is not 2-D.
    """
    v32 = np.asarray(columns, dtype=np.float32)
    if v32.ndim != 2:
        raise ValueError(f"format_e6_lines: expected a 2-D table, got shape {v32.shape}")
    n_lines, n_cols = v32.shape
    lines = np.empty((n_lines, 7 * n_cols + 1), "<u2")
    lines[:, -1] = _W_CRLF
    _format_words(v32, lines[:, :-1].reshape(n_lines, n_cols, 7))
    return lines.view(np.uint8)


def _format_words(v32: NDArray[np.float32], out: NDArray[np.uint16]) -> None:
    """Write the 7 words of every value of ``v32`` into ``out`` (shape ``v32.shape + (7,)``)."""
    if not np.isfinite(v32).all():
        raise ValueError("format_e6: values must be finite")
    if v32.ndim == 0:
        _format_block(v32.reshape(1), out.reshape(1, 7))
        return
    # Work in cache-sized blocks along the first axis: the temporaries then stay in
    # cache and are reused instead of being page-faulted in for every array.
    per_row = max(1, int(np.prod(v32.shape[1:], dtype=np.int64)))
    step = max(1, _BLOCK // per_row)
    for start in range(0, v32.shape[0], step):
        _format_block(v32[start : start + step], out[start : start + step])


def _format_block(v32: NDArray[np.float32], out: NDArray[np.uint16]) -> None:
    """Format one block of finite float32 values into its words (see :func:`format_e6`)."""
    a = np.abs(v32).astype(np.float64)
    # The binary exponent from the float32 bits gives the decimal exponent within one:
    # k = floor((e2 + 1)·log10 2) (78913 / 2**18 is log10 2 to 1e-7, exact over this
    # range), so that a < 2**(e2 + 1) <= 10**(k + 1) and the scaled value is below 1e7,
    # or below 1e6 when the exponent is k - 1.
    field = (v32.view(np.int32) >> 23) & 0xFF
    k = ((field - 126) * 78913) >> 18
    scaled = a * _POW10[(6 + _POW_OFFSET) - k]
    low = scaled < 1e6
    k -= low
    scaled *= np.where(low, 10.0, 1.0)
    mantissa = np.rint(scaled)
    # Near-ties (fraction within 1e-7 of .5, where the float64 scaling error of about
    # 2e-9 could flip the rounding) and values the estimate misses (float32 subnormals)
    # are re-done with Python's correctly rounded formatting.
    suspect = np.abs(scaled - mantissa) > 0.5 - _TIE_TOLERANCE
    nonzero = a != 0.0
    suspect |= nonzero & ((scaled < 1e6) | (scaled >= 1e7))
    digits = mantissa.astype(np.int32)
    carry = digits >= 10_000_000  # 9.9999995 -> 1.000000E+01
    digits -= carry * 9_000_000
    k += carry
    k[~nonzero] = 0
    if suspect.any():
        for idx in zip(*np.nonzero(suspect), strict=True):
            text = f"{abs(float(v32[idx])):.6E}"
            digits[idx] = int(text[0] + text[2:8])
            k[idx] = int(text[9:])

    lead = digits // 1_000_000
    rest = digits - lead * 1_000_000
    pair1 = rest // 10_000
    rest -= pair1 * 10_000
    pair2 = rest // 100
    rest -= pair2 * 100

    out[..., 0] = _W_SIGN.take(np.signbit(v32).view(np.uint8))
    out[..., 1] = _W_LEAD.take(lead)
    out[..., 2] = _W_PAIR.take(pair1)
    out[..., 3] = _W_PAIR.take(pair2)
    out[..., 4] = _W_PAIR.take(rest)
    out[..., 5] = _W_ESIGN.take((k < 0).view(np.uint8))
    out[..., 6] = _W_PAIR.take(np.abs(k))


def parse_e6_lines(data: bytes, n_cols: int) -> NDArray[np.float64] | None:
    """Parse text in exactly the :func:`format_e6_lines` layout, vectorised.

    The fast path of the TracePro reader for files specsource wrote (any other text
    goes to a general parser).

    Parameters
    ----------
    data
        Whole lines of ``n_cols`` fields of 14 bytes (a space, a sign column, then
        ``d.ddddddE±dd``), each line ending in CR LF or LF.
    n_cols
        Fields per line.

    Returns
    -------
    (N, n_cols) ndarray of float64, or None
        The values, or None when ``data`` is not in this exact layout.  Values with
        decimal exponents from -16 to 28 are correctly rounded (what ``strtod`` gives);
        outside that range the power of ten is inexact and a value may be one float64
        ulp off, far below the text's 7 significant digits.
    """
    width = 14 * n_cols
    for eol in (b"\r\n", b"\n"):
        line = width + len(eol)
        if not data or len(data) % line:
            continue
        rows = np.frombuffer(data, np.uint8).reshape(-1, line)
        if not (rows[:, width:] == np.frombuffer(eol, np.uint8)).all():
            continue
        out = np.empty((len(rows), n_cols))
        step = max(1, _BLOCK // (8 * n_cols))
        for start in range(0, len(rows), step):
            block = rows[start : start + step, :width].reshape(-1, n_cols, 14)
            if not _parse_block(block, out[start : start + step]):
                return None
        return out
    return None


_DIGIT_COLUMNS = np.array([2, 4, 5, 6, 7, 8, 9, 12, 13])
_DIGIT_WEIGHTS = 10 ** np.arange(6, -1, -1, dtype=np.int64)


def _parse_block(cells: NDArray[np.uint8], out: NDArray[np.float64]) -> bool:
    """Parse (rows, cols, 14) field bytes into ``out``; False if the layout is not exact."""
    sign, exp_sign = cells[..., 1], cells[..., 11]
    if not (
        (cells[..., 0] == ord(" ")).all()
        and (cells[..., 3] == ord(".")).all()
        and (cells[..., 10] == ord("E")).all()
        and ((sign == ord(" ")) | (sign == ord("-"))).all()
        and ((exp_sign == ord("+")) | (exp_sign == ord("-"))).all()
    ):
        return False
    digits = cells[..., _DIGIT_COLUMNS] - np.uint8(ord("0"))  # wraps below "0"
    if not (digits <= 9).all():
        return False
    digits = digits.astype(np.int64)
    mantissa = (digits[..., :7] @ _DIGIT_WEIGHTS).astype(np.float64)
    exponent = digits[..., 7] * 10 + digits[..., 8]
    power = np.where(exp_sign == ord("-"), -exponent, exponent) - 6
    # Exact powers of ten (|power| <= 22) make both branches correctly rounded.
    up = mantissa * _POW10[np.clip(power, 0, _POW_OFFSET) + _POW_OFFSET]
    down = mantissa / _POW10[np.clip(-power, 0, _POW_OFFSET) + _POW_OFFSET]
    values = np.where(power >= 0, up, down)
    out[...] = np.where(sign == ord("-"), -values, values)
    return True

"""CIE 1976 L*a*b* and the CIEDE2000 colour difference: the package's one copy of each.

:func:`xyz_to_lab` is a few NumPy operations, not colour-science's ``XYZ_to_Lab``: it runs
in the inner loop of the Jakob 2019 table build and of its refinement, on a few thousand
colours at a time, where colour-science's argument handling costs 2.5× as much as the
arithmetic (10× on 64 colours).  ``tests/spectra/test_colorimetry.py`` holds it, and
:func:`lab_f_derivative`, to colour-science.  :func:`delta_E_2000` is colour-science's
``delta_E_CIE2000``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from specsource.colourspace._colour import import_colour

__all__ = ["LAB_EPSILON", "LAB_MATRIX", "delta_E_2000", "lab_f_derivative", "xyz_to_lab"]

#: ``(6/29)³``: below this relative tristimulus value CIELAB's cube root becomes a line.
LAB_EPSILON: float = (6.0 / 29.0) ** 3

#: ``L*a*b* = LAB_MATRIX @ f(XYZ / XYZ_n) − (16, 0, 0)``.
LAB_MATRIX: npt.NDArray[np.float64] = np.array(
    [[0.0, 116.0, 0.0], [500.0, -500.0, 0.0], [0.0, 200.0, -200.0]]
)
LAB_MATRIX.flags.writeable = False

_SLOPE = 841.0 / 108.0  # of the line: (29/6)² / 3
_OFFSET = 4.0 / 29.0


def xyz_to_lab(XYZ: npt.ArrayLike, white_XYZ: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """CIE 1976 L*a*b* of tristimulus values relative to a reference white.

    Parameters
    ----------
    XYZ : (..., 3) array_like
        Tristimulus values, on the scale of ``white_XYZ``.
    white_XYZ : (3,) array_like
        The reference white (its ``L*`` is 100), any luminance.

    Returns
    -------
    (..., 3) ndarray
        ``L*`` (0–100 for colours darker than the white), ``a*``, ``b*``: colour-science's
        ``XYZ_to_Lab(XYZ / Y_n, xy_n)``.
    """
    t = np.asarray(XYZ, np.float64) / np.asarray(white_XYZ, np.float64)
    f = np.where(t > LAB_EPSILON, np.cbrt(np.maximum(t, 0.0)), t * _SLOPE + _OFFSET)
    lab = f @ LAB_MATRIX.T
    lab[..., 0] -= 16.0
    return lab


def lab_f_derivative(XYZ: npt.ArrayLike, white_XYZ: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Derivative of CIELAB's ``f(XYZ / XYZ_n)`` with respect to ``XYZ``, per component.

    The Jacobian of :func:`xyz_to_lab` is ``LAB_MATRIX @ diag(lab_f_derivative(XYZ, white))``.

    Parameters
    ----------
    XYZ : (..., 3) array_like
        Tristimulus values, on the scale of ``white_XYZ``.
    white_XYZ : (3,) array_like
        The reference white.

    Returns
    -------
    (..., 3) ndarray
        ``∂f(X/X_n)/∂X``, ``∂f(Y/Y_n)/∂Y``, ``∂f(Z/Z_n)/∂Z``.
    """
    white = np.asarray(white_XYZ, np.float64)
    t = np.asarray(XYZ, np.float64) / white
    d = np.where(t > LAB_EPSILON, 1.0 / (3.0 * np.cbrt(np.maximum(t, 1e-300)) ** 2), _SLOPE)
    return d / white


def delta_E_2000(lab_1: npt.ArrayLike, lab_2: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """CIEDE2000 colour difference (colour-science's; ``k_L = k_C = k_H = 1``).

    Parameters
    ----------
    lab_1, lab_2 : (..., 3) array_like
        CIE L*a*b* colours (broadcast against each other).

    Returns
    -------
    (...) ndarray
        ΔE00 per pair (0 for identical colours; 1 ≈ just noticeable).
    """
    colour = import_colour()
    return np.asarray(colour.difference.delta_E_CIE2000(lab_1, lab_2), np.float64)

"""ITU-T H.273 coding-independent code points (CICP): video tags and PNG ``cICP``.

Colour primaries, transfer characteristics and matrix coefficients are small
integers shared by video streams (H.264/HEVC/AV1 VUI, the ``colr`` atom of
.mov/.mp4) and PNG's ``cICP`` chunk.
"""

from __future__ import annotations

from specsource.colourspace import spaces as sp
from specsource.colourspace import transfer as tf
from specsource.colourspace.spaces import ColourSpace
from specsource.colourspace.transfer import Transfer

__all__ = [
    "MATRIX_NAMES",
    "PRIMARIES",
    "TRANSFERS",
    "UNSPECIFIED",
    "cicp_space",
]

#: The code meaning "unspecified" for primaries, transfer and matrix.
UNSPECIFIED = 2

#: Colour primaries code → (primaries, white, name).
PRIMARIES: dict[int, tuple[sp.Primaries, sp.XY, str]] = {
    1: (sp.P_709, sp.D65, "BT.709"),
    4: (sp.P_470M, sp.ILLUMINANT_C, "BT.470 M"),
    5: (sp.P_470BG, sp.D65, "BT.470 BG"),
    6: (sp.P_240M, sp.D65, "SMPTE 170M"),
    7: (sp.P_240M, sp.D65, "SMPTE 240M"),
    9: (sp.P_2020, sp.D65, "BT.2020"),
    11: (sp.P_P3, sp.DCI_WHITE, "DCI-P3 (SMPTE RP 431-2)"),
    12: (sp.P_P3, sp.D65, "P3-D65 (SMPTE EG 432-1)"),
}

#: Transfer characteristics code → transfer.
TRANSFERS: dict[int, Transfer] = {
    1: tf.REC709,
    4: tf.gamma(2.2),
    5: tf.gamma(2.8),
    6: tf.REC709,
    7: tf.Transfer("smpte240m"),
    8: tf.LINEAR,
    13: tf.SRGB,
    14: tf.REC2020,
    15: tf.REC2020,
    16: tf.PQ,
    18: tf.HLG,
}

#: Matrix coefficients code → name (for messages and metadata).
MATRIX_NAMES: dict[int, str] = {
    0: "identity (RGB)",
    1: "BT.709",
    2: "unspecified",
    4: "FCC",
    5: "BT.470 BG / BT.601",
    6: "SMPTE 170M / BT.601",
    7: "SMPTE 240M",
    9: "BT.2020 non-constant luminance",
    10: "BT.2020 constant luminance",
}


def cicp_space(primaries: int, transfer: int) -> tuple[ColourSpace | None, str]:
    """The colour space the codes name, or ``None`` and why not.

    Returns
    -------
    (ColourSpace or None, str)
        The space (a named one when the codes match it) and, when ``None``, a
        phrase saying which code is unspecified or unsupported.
    """
    p = PRIMARIES.get(primaries)
    t = TRANSFERS.get(transfer)
    if p is None or t is None:
        bad = []
        if p is None:
            bad.append(
                "primaries unspecified"
                if primaries == UNSPECIFIED
                else f"primaries code {primaries} not supported"
            )
        if t is None:
            bad.append(
                "transfer unspecified"
                if transfer == UNSPECIFIED
                else f"transfer code {transfer} not supported"
            )
        return None, ", ".join(bad)
    prim, white, pname = p
    space = sp.custom_space(f"{pname} primaries, {t.name}", prim, white, t)
    return space, ""

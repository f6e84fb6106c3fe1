"""Transfer functions: encoded code values → linear light, with colour-science.

A :class:`Transfer` decodes normalised code values (0–1 for integer files; any
value for float files) into linear light.  Relative transfers (sRGB, gamma,
Rec.709, Rec.2020, ProPhoto/ROMM, ICC curves, linear) give 1.0 for the encoded
white; the absolute ones, PQ (SMPTE ST 2084) and HLG (ITU-R BT.2100, nominal
1000 cd/m² display), give luminance in cd/m², which :func:`~specsource.
colourspace.linearisation.linearise` divides by the reference white luminance.

Negative float values (possible in scene-referred files) are decoded by odd
symmetry, ``f(-x) = -f(x)``, as extended-range sRGB does; ICC tables clamp their
input to [0, 1], as LittleCMS does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from specsource.colourspace._colour import import_colour

__all__ = [
    "HLG",
    "LINEAR",
    "PQ",
    "REC709",
    "REC2020",
    "ROMM",
    "SRGB",
    "Transfer",
    "gamma",
    "icc_parametric",
    "icc_table",
    "per_channel",
    "transfer_difference",
]

#: Parameter counts of the ICC ``para`` curve types 0–4.
PARA_COUNTS = {0: 1, 1: 3, 2: 4, 3: 5, 4: 7}


@dataclass(frozen=True, eq=False)
class Transfer:
    """A transfer function (electro-optical decoding) from code values to linear light.

    Parameters
    ----------
    kind
        ``"linear"``, ``"srgb"``, ``"gamma"``, ``"rec709"``, ``"rec2020"``,
        ``"romm"``, ``"smpte240m"``, ``"pq"``, ``"hlg"``, ``"table"``, ``"para"``
        (ICC curves) or ``"per-channel"``.
    params
        ``(gamma,)`` for ``"gamma"``; the ICC parameters ``(g, a, b, c, d, e, f)``
        (as many as the type has) for ``"para"``, preceded by the type number.
    table
        The ICC ``curv`` table (values 0–1, uniformly spaced input 0–1).
    channels
        One transfer per colour channel, for ``"per-channel"``.
    label
        Human-readable name (generated when empty).
    """

    kind: str
    params: tuple[float, ...] = ()
    table: np.ndarray | None = field(default=None, repr=False)
    channels: tuple[Transfer, ...] = ()
    label: str = ""

    @property
    def name(self) -> str:
        """Human-readable name, e.g. ``"sRGB"``, ``"gamma 2.2"``, ``"PQ (SMPTE ST 2084)"``."""
        if self.label:
            return self.label
        if self.kind == "gamma":
            return f"gamma {_fmt(self.params[0])}"
        if self.kind == "table":
            n = 0 if self.table is None else len(self.table)
            return f"ICC table ({n} entries)"
        if self.kind == "para":
            return f"ICC parametric type {int(self.params[0])} (gamma {_fmt(self.params[1])})"
        if self.kind == "per-channel":
            names = [t.name for t in self.channels]
            if len(set(names)) == 1:
                return names[0]
            return "; ".join(f"{c} {n}" for c, n in zip("RGB", names, strict=False))
        return _NAMES.get(self.kind, self.kind)

    @property
    def absolute(self) -> bool:
        """Whether decoded values are absolute luminance in cd/m² (PQ, HLG)."""
        return self.kind in ("pq", "hlg")

    @property
    def is_linear(self) -> bool:
        """Whether decoding is the identity."""
        if self.kind == "per-channel":
            return all(t.is_linear for t in self.channels)
        return self.kind == "linear" or (self.kind == "gamma" and self.params[0] == 1.0)

    def decode(self, encoded: np.ndarray) -> np.ndarray:
        """Linear values from encoded ones, ``(..., C)``; HLG needs ``C = 3`` (RGB).

        Parameters
        ----------
        encoded : ndarray
            Normalised code values (1.0 = encoded white or full scale).

        Returns
        -------
        ndarray
            Linear light, float64: relative (1.0 = white) or, for PQ and HLG,
            luminance in cd/m².
        """
        return self.finish(self.decode_channels(encoded))

    def decode_channels(self, encoded: np.ndarray) -> np.ndarray:
        """The per-channel part of :meth:`decode` (everything but HLG's OOTF)."""
        x = np.asarray(encoded, dtype=np.float64)
        if self.kind == "per-channel":
            out = np.empty_like(x)
            for i in range(x.shape[-1]):
                out[..., i] = self.channels[min(i, len(self.channels) - 1)].decode_channels(
                    x[..., i]
                )
            return out
        return _DECODERS[self.kind](self, x)

    def finish(self, linear: np.ndarray) -> np.ndarray:
        """The cross-channel part of :meth:`decode`: HLG's OOTF (nits); else the identity."""
        if self.kind != "hlg":
            return linear
        colour = import_colour()
        return np.asarray(
            colour.models.ootf_BT2100_HLG(np.clip(linear, 0.0, None), L_B=0.0, L_W=1000.0),
            dtype=np.float64,
        )

    def lut(self, maximum: int) -> np.ndarray:
        """``decode_channels`` of every code value ``0..maximum`` (for integer images)."""
        return self.decode_channels(np.arange(maximum + 1, dtype=np.float64) / maximum)


def _fmt(v: float) -> str:
    return f"{v:.6g}"


def _odd(f: Any, x: np.ndarray) -> np.ndarray:
    """``f`` applied with odd symmetry: ``sign(x) f(|x|)``."""
    a = np.abs(x)
    return np.copysign(np.asarray(f(a), dtype=np.float64), x)


def _decode_linear(t: Transfer, x: np.ndarray) -> np.ndarray:
    return x.copy()


def _decode_srgb(t: Transfer, x: np.ndarray) -> np.ndarray:
    return _odd(import_colour().models.eotf_sRGB, x)


def _decode_gamma(t: Transfer, x: np.ndarray) -> np.ndarray:
    g = t.params[0]
    return _odd(lambda a: a**g, x)


def _decode_rec709(t: Transfer, x: np.ndarray) -> np.ndarray:
    return _odd(import_colour().models.oetf_inverse_BT709, x)


def _decode_rec2020(t: Transfer, x: np.ndarray) -> np.ndarray:
    return _odd(import_colour().models.oetf_inverse_BT2020, x)


def _decode_romm(t: Transfer, x: np.ndarray) -> np.ndarray:
    return _odd(import_colour().models.cctf_decoding_ProPhotoRGB, x)


def _decode_smpte240m(t: Transfer, x: np.ndarray) -> np.ndarray:
    return _odd(import_colour().models.oetf_inverse_SMPTE240M, x)


def _decode_pq(t: Transfer, x: np.ndarray) -> np.ndarray:
    return np.asarray(import_colour().models.eotf_ST2084(np.clip(x, 0.0, None)), dtype=np.float64)


def _decode_hlg(t: Transfer, x: np.ndarray) -> np.ndarray:
    colour = import_colour()
    return np.asarray(colour.models.oetf_inverse_BT2100_HLG(np.clip(x, 0.0, None)), np.float64)


def _decode_table(t: Transfer, x: np.ndarray) -> np.ndarray:
    assert t.table is not None
    grid = np.linspace(0.0, 1.0, len(t.table))
    return np.interp(np.clip(x, 0.0, 1.0), grid, t.table)


def _para(ftype: int, p: tuple[float, ...], x: np.ndarray) -> np.ndarray:
    """ICC.1 parametricCurveType, for ``x >= 0``."""
    g = p[0]
    if ftype == 0:
        return x**g
    a, b = p[1], p[2]
    if ftype in (1, 2):
        c = p[3] if ftype == 2 else 0.0
        d = -b / a if a != 0 else 0.0
        base = np.clip(a * x + b, 0.0, None)
        return np.where(x >= d, base**g + c, c)
    c, d = p[3], p[4]
    e, f = (p[5], p[6]) if ftype == 4 else (0.0, 0.0)
    base = np.clip(a * x + b, 0.0, None)
    return np.where(x >= d, base**g + e, c * x + f)


def _decode_para(t: Transfer, x: np.ndarray) -> np.ndarray:
    ftype, p = int(t.params[0]), tuple(t.params[1:])
    zero = float(_para(ftype, p, np.zeros(1))[0])
    a = np.abs(x)
    y = _para(ftype, p, a)
    if zero == 0.0:
        return np.copysign(y, x)
    return np.where(x < 0, zero, y)


_DECODERS = {
    "linear": _decode_linear,
    "srgb": _decode_srgb,
    "gamma": _decode_gamma,
    "rec709": _decode_rec709,
    "rec2020": _decode_rec2020,
    "romm": _decode_romm,
    "smpte240m": _decode_smpte240m,
    "pq": _decode_pq,
    "hlg": _decode_hlg,
    "table": _decode_table,
    "para": _decode_para,
}

_NAMES = {
    "linear": "linear",
    "srgb": "sRGB",
    "rec709": "Rec.709",
    "rec2020": "Rec.2020",
    "romm": "ProPhoto (ROMM)",
    "smpte240m": "SMPTE 240M",
    "pq": "PQ (SMPTE ST 2084)",
    "hlg": "HLG (ITU-R BT.2100)",
}

LINEAR = Transfer("linear")
SRGB = Transfer("srgb")
REC709 = Transfer("rec709")
REC2020 = Transfer("rec2020")
ROMM = Transfer("romm")
PQ = Transfer("pq")
HLG = Transfer("hlg")


def gamma(g: float, label: str = "") -> Transfer:
    """Pure power law ``V**g`` (``g = 2.2`` for "gamma 2.2")."""
    if not (math.isfinite(g) and g > 0):
        raise ValueError(f"gamma must be a positive number, got {g!r}")
    return Transfer("gamma", (float(g),), label=label)


def icc_table(values: np.ndarray) -> Transfer:
    """An ICC ``curv`` table (values in 0–1 at uniformly spaced inputs 0–1)."""
    table = np.asarray(values, dtype=np.float64).copy()
    table.flags.writeable = False
    return Transfer("table", table=table)


def icc_parametric(ftype: int, params: tuple[float, ...]) -> Transfer:
    """An ICC ``para`` curve of type 0–4 with its parameters ``(g, a, b, c, d, e, f)``."""
    if ftype not in PARA_COUNTS or len(params) != PARA_COUNTS[ftype]:
        raise ValueError(f"ICC parametric curve type {ftype} with {len(params)} parameters")
    if ftype == 0:
        return Transfer("gamma", (float(params[0]),))
    return Transfer("para", (float(ftype), *map(float, params)))


def per_channel(channels: tuple[Transfer, ...]) -> Transfer:
    """One transfer per channel (collapsed to one when they are all the same)."""
    first = channels[0]
    if all(transfer_difference(first, t) == 0.0 for t in channels[1:]):
        return first
    return Transfer("per-channel", channels=tuple(channels))


def transfer_difference(a: Transfer, b: Transfer, samples: int = 1025) -> float:
    """Largest absolute difference of two relative transfers over code values 0–1.

    Absolute transfers (PQ, HLG) only match themselves (difference 0, else ``inf``).
    """
    if a.absolute or b.absolute:
        return 0.0 if a.kind == b.kind else math.inf
    x = np.linspace(0.0, 1.0, samples)[:, None].repeat(3, axis=1)
    return float(np.max(np.abs(a.decode(x) - b.decode(x))))

"""Named RGB colour spaces: primaries, white point, transfer function, and conversions.

Each named space is backed by colour-science's own definition (its
``colour.RGB_COLOURSPACES`` entry: primaries, white point and RGB ↔ XYZ matrices),
so a conversion here equals colour-science's ``RGB_to_RGB`` with Bradford
adaptation.  Spaces found in files (ICC profiles, PNG cHRM, EXR chromaticities)
that match a named space within the file format's precision are treated as that
space; others become custom spaces with their own primaries (or ICC matrix).

Names are matched case-insensitively, ignoring spaces and punctuation, against
each space's name and aliases (including OpenColorIO's colour interop IDs such as
``lin_ap1_scene``).  Two patterns add custom transfers: ``"gamma 2.4"`` (sRGB /
Rec.709 primaries with a pure power law) or ``"<space> gamma <g>"``, and
``"linear <space>"`` (the space's primaries, linear).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from specsource.colourspace import transfer as tf
from specsource.colourspace._colour import import_colour, normalise_name
from specsource.errors import OptionError

if TYPE_CHECKING:
    from specsource.colourspace.transfer import Transfer

__all__ = [
    "SPACES",
    "SPECTRAL_WHITES",
    "WORKING_SPACES",
    "ColourSpace",
    "conversion_matrix",
    "custom_space",
    "lookup_space",
    "match_primaries",
    "resolve_colourspace",
    "space_names",
    "working_space",
]

Primaries = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
XY = tuple[float, float]

D65: XY = (0.3127, 0.329)
D50: XY = (0.3457, 0.3585)
ACES_WHITE: XY = (0.32168, 0.33767)
DCI_WHITE: XY = (0.314, 0.351)
ILLUMINANT_C: XY = (0.31006, 0.31616)

P_709: Primaries = ((0.64, 0.33), (0.30, 0.60), (0.15, 0.06))
P_2020: Primaries = ((0.708, 0.292), (0.170, 0.797), (0.131, 0.046))
P_P3: Primaries = ((0.680, 0.320), (0.265, 0.690), (0.150, 0.060))
P_ADOBE: Primaries = ((0.64, 0.33), (0.21, 0.71), (0.15, 0.06))
P_PROPHOTO: Primaries = ((0.7347, 0.2653), (0.1596, 0.8404), (0.0366, 0.0001))
P_AP1: Primaries = ((0.713, 0.293), (0.165, 0.830), (0.128, 0.044))
P_AP0: Primaries = ((0.7347, 0.2653), (0.0, 1.0), (0.0001, -0.077))
P_470BG: Primaries = ((0.64, 0.33), (0.29, 0.60), (0.15, 0.06))
P_240M: Primaries = ((0.63, 0.34), (0.31, 0.595), (0.155, 0.07))
P_470M: Primaries = ((0.67, 0.33), (0.21, 0.71), (0.14, 0.08))

#: How close (in CIE xy) primaries and white must be to a named space's to be it.
XY_TOLERANCE = 2e-3

#: How close (largest difference of decoded values) a curve must be to a named transfer.
TRANSFER_TOLERANCE = 2e-3


@dataclass(frozen=True, eq=False)
class ColourSpace:
    """An RGB colour space.

    Parameters
    ----------
    name
        Display name, e.g. ``"Adobe RGB (1998)"``.
    primaries
        CIE 1931 xy of the red, green and blue primaries.
    white
        CIE 1931 xy of the white point.
    transfer
        How code values decode to linear light.
    colour_name
        The colour-science ``RGB_COLOURSPACES`` entry whose matrices it uses, or
        ``None`` for a custom space (matrix derived from ``primaries``/``white``,
        or ``matrix``).
    matrix
        Explicit RGB → XYZ matrix (relative to ``white``, ``Y = 1`` for white),
        e.g. from an ICC profile; ``None`` to use ``colour_name`` or derive it.
    aliases
        Other names it is known by (matched as :func:`lookup_space` says).
    basis
        Identifier shared by spaces with the same primaries and white (between
        them, conversion is the identity).
    """

    name: str
    primaries: Primaries
    white: XY
    transfer: Transfer
    colour_name: str | None = None
    matrix: np.ndarray | None = field(default=None, repr=False)
    aliases: tuple[str, ...] = ()
    basis: str = ""

    def with_transfer(self, transfer: Transfer, name: str | None = None) -> ColourSpace:
        """The same primaries and white with another transfer function.

        Parameters
        ----------
        transfer
            The new transfer function.
        name
            The new space's name; default ``"<primaries> primaries, <transfer>"``.

        Returns
        -------
        ColourSpace
            Without aliases.
        """
        return replace(
            self,
            transfer=transfer,
            name=name or f"{self.primaries_name} primaries, {transfer.name}",
            aliases=(),
        )

    @property
    def primaries_name(self) -> str:
        """Name of the primaries family (``"Rec.709"``, ``"Display P3"``...)."""
        return _BASIS_NAMES.get(self.basis, self.name)

    def colour_object(self) -> object:
        """The colour-science ``RGB_Colourspace`` with this space's matrices.

        Returns
        -------
        colour.RGB_Colourspace
            colour-science's own entry for a named space, else one built from the
            primaries and white (or :attr:`matrix`).
        """
        colour = import_colour()
        if self.colour_name is not None and self.matrix is None:
            return colour.RGB_COLOURSPACES[self.colour_name]
        matrix = self.matrix
        derived = matrix is None
        return colour.RGB_Colourspace(
            self.name,
            np.asarray(self.primaries, dtype=np.float64),
            np.asarray(self.white, dtype=np.float64),
            matrix_RGB_to_XYZ=None if matrix is None else np.asarray(matrix),
            matrix_XYZ_to_RGB=None if matrix is None else np.linalg.inv(matrix),
            use_derived_matrix_RGB_to_XYZ=derived,
            use_derived_matrix_XYZ_to_RGB=derived,
        )

    def rgb_to_xyz(self) -> np.ndarray:
        """RGB → CIE XYZ matrix.

        Returns
        -------
        (3, 3) ndarray
            ``XYZ = M @ rgb`` for linear RGB (white has ``Y = 1``).
        """
        return np.asarray(self.colour_object().matrix_RGB_to_XYZ, dtype=np.float64)  # type: ignore[attr-defined]


def _space(
    name: str,
    primaries: Primaries,
    white: XY,
    transfer: Transfer,
    colour_name: str | None,
    basis: str,
    *aliases: str,
) -> ColourSpace:
    return ColourSpace(name, primaries, white, transfer, colour_name, None, aliases, basis)


_BASIS_NAMES = {
    "rec709": "Rec.709",
    "rec2020": "Rec.2020",
    "p3d65": "Display P3",
    "dcip3": "DCI-P3",
    "adobe": "Adobe RGB (1998)",
    "prophoto": "ProPhoto RGB",
    "ap1": "ACEScg",
    "ap0": "ACES2065-1",
    "470bg": "BT.470 BG (PAL)",
    "240m": "SMPTE 170M/240M",
    "470m": "BT.470 M (NTSC 1953)",
}

#: Every named colour space, in the order they are listed in messages.
SPACES: tuple[ColourSpace, ...] = (
    _space("sRGB", P_709, D65, tf.SRGB, "sRGB", "rec709", "sRGB IEC61966-2.1",
           "srgb_rec709_scene", "srgb_rec709_display", "sRGB Encoded Rec.709 (sRGB)",
           "sRGB - Texture", "sRGB - Display"),
    _space("Linear sRGB", P_709, D65, tf.LINEAR, "sRGB", "rec709", "linear", "lin_srgb",
           "Linear Rec.709", "lin_rec709", "lin_rec709_scene", "Linear Rec.709 (sRGB)",
           "scene-linear Rec.709"),
    _space("Rec.709", P_709, D65, tf.REC709, "ITU-R BT.709", "rec709", "BT.709",
           "ITU-R BT.709", "Rec709"),
    _space("Rec.709 gamma 2.4 (BT.1886)", P_709, D65, tf.gamma(2.4), "ITU-R BT.709", "rec709",
           "BT.1886", "Rec.1886", "g24_rec709", "g24_rec709_scene", "bt1886_rec709_display",
           "Rec.1886 Rec.709 - Display", "Gamma 2.4 Encoded Rec.709"),
    _space("Gamma 2.2 Rec.709", P_709, D65, tf.gamma(2.2), "sRGB", "rec709", "g22_rec709",
           "g22_rec709_scene", "g22_rec709_display", "Gamma 2.2 Encoded Rec.709"),
    _space("Gamma 1.8 Rec.709", P_709, D65, tf.gamma(1.8), "sRGB", "rec709", "g18_rec709",
           "g18_rec709_scene", "Gamma 1.8 Encoded Rec.709"),
    _space("Rec.2020", P_2020, D65, tf.REC2020, "ITU-R BT.2020", "rec2020", "BT.2020",
           "ITU-R BT.2020", "Rec2020"),
    _space("Linear Rec.2020", P_2020, D65, tf.LINEAR, "ITU-R BT.2020", "rec2020",
           "lin_rec2020", "lin_rec2020_scene"),
    _space("Rec.2100 PQ", P_2020, D65, tf.PQ, "ITU-R BT.2020", "rec2020", "PQ", "HDR10",
           "BT.2100 PQ", "ITU-R BT.2100 PQ", "pq_rec2020_display", "Rec.2100-PQ",
           "Rec.2100-PQ - Display", "ST 2084"),
    _space("Rec.2100 HLG", P_2020, D65, tf.HLG, "ITU-R BT.2020", "rec2020", "HLG",
           "BT.2100 HLG", "ITU-R BT.2100 HLG", "hlg_rec2020_display", "Rec.2100-HLG",
           "Rec.2100-HLG - Display", "ARIB STD-B67"),
    _space("Display P3", P_P3, D65, tf.SRGB, "Display P3", "p3d65", "P3", "DisplayP3",
           "Apple Display P3", "sRGB Encoded P3-D65", "srgb_p3d65_scene",
           "srgb_p3d65_display", "Display P3 - Display"),
    _space("Linear P3-D65", P_P3, D65, tf.LINEAR, "Display P3", "p3d65", "lin_p3d65",
           "lin_p3d65_scene", "Linear Display P3"),
    _space("P3-D65 gamma 2.6", P_P3, D65, tf.gamma(2.6), "P3-D65", "p3d65", "P3-D65",
           "g26_p3d65_display", "P3-D65 - Display"),
    _space("DCI-P3", P_P3, DCI_WHITE, tf.gamma(2.6), "DCI-P3", "dcip3", "P3-DCI",
           "g26_p3dci_display"),
    _space("Adobe RGB (1998)", P_ADOBE, D65, tf.gamma(563 / 256), "Adobe RGB (1998)", "adobe",
           "Adobe RGB", "AdobeRGB", "AdobeRGB1998", "Adobe RGB 1998", "compatibleWithAdobeRGB1998",
           "g22_adobergb_scene", "Gamma 2.2 Encoded AdobeRGB"),
    _space("Linear Adobe RGB", P_ADOBE, D65, tf.LINEAR, "Adobe RGB (1998)", "adobe",
           "lin_adobergb", "lin_adobergb_scene", "Linear AdobeRGB"),
    _space("ProPhoto RGB", P_PROPHOTO, D50, tf.ROMM, "ProPhoto RGB", "prophoto", "ProPhoto",
           "ROMM RGB", "ROMM", "ProPhotoRGB"),
    _space("Linear ProPhoto RGB", P_PROPHOTO, D50, tf.LINEAR, "ProPhoto RGB", "prophoto",
           "lin_prophoto", "lin_romm"),
    _space("ACEScg", P_AP1, ACES_WHITE, tf.LINEAR, "ACEScg", "ap1", "lin_ap1",
           "lin_ap1_scene", "ACES - ACEScg", "AP1"),
    _space("ACES2065-1", P_AP0, ACES_WHITE, tf.LINEAR, "ACES2065-1", "ap0", "ACES", "lin_ap0",
           "lin_ap0_scene", "ACES - ACES2065-1", "AP0"),
    _space("BT.601 625 (PAL)", P_470BG, D65, tf.REC709, "ITU-R BT.470 - 625", "470bg",
           "BT.470BG", "BT.601 625", "PAL"),
    _space("BT.601 525 (SMPTE 170M)", P_240M, D65, tf.REC709, "SMPTE 240M", "240m",
           "SMPTE 170M", "BT.601 525", "NTSC"),
    _space("SMPTE 240M", P_240M, D65, tf.Transfer("smpte240m"), "SMPTE 240M", "240m"),
    _space("BT.470 M", P_470M, ILLUMINANT_C, tf.gamma(2.2), "NTSC (1953)", "470m",
           "NTSC 1953"),
)  # fmt: skip

#: Working spaces linear RGB can be produced in: canonical name → its named space.
WORKING_SPACES: dict[str, str] = {
    "sRGB": "Linear sRGB",
    "Rec.2020": "Linear Rec.2020",
    "ACEScg": "ACEScg",
    "Display P3": "Linear P3-D65",
    "ACES2065-1": "ACES2065-1",
}

#: The working spaces with a spectral model (those :mod:`specsource.spectra` upsamples
#: from): canonical name → the illuminant whose spectrum is its white (a name of
#: colour-science's ``SDS_ILLUMINANTS``, or ``"ACES"``: the CIE D series at the ACES white
#: point, as pbrt-v4 does).
SPECTRAL_WHITES: dict[str, str] = {
    "sRGB": "D65",
    "Rec.2020": "D65",
    "ACEScg": "ACES",
    "Display P3": "D65",
}

#: The one alias table of the working spaces: every name (normalised as
#: :func:`~specsource.colourspace._colour.normalise_name` does) → canonical name.
_WORKING_ALIASES = {
    "srgb": "sRGB",
    "linearsrgb": "sRGB",
    "rec709": "sRGB",
    "bt709": "sRGB",
    "iturbt709": "sRGB",
    "linearrec709": "sRGB",
    "linrec709": "sRGB",
    "linrec709scene": "sRGB",
    "linearrec709srgb": "sRGB",
    "rec2020": "Rec.2020",
    "bt2020": "Rec.2020",
    "iturbt2020": "Rec.2020",
    "linearrec2020": "Rec.2020",
    "linrec2020": "Rec.2020",
    "linrec2020scene": "Rec.2020",
    "acescg": "ACEScg",
    "ap1": "ACEScg",
    "linap1": "ACEScg",
    "linap1scene": "ACEScg",
    "displayp3": "Display P3",
    "p3": "Display P3",
    "p3d65": "Display P3",
    "linearp3d65": "Display P3",
    "linp3d65": "Display P3",
    "linp3d65scene": "Display P3",
    "lineardisplayp3": "Display P3",
    "aces20651": "ACES2065-1",
    "aces": "ACES2065-1",
    "ap0": "ACES2065-1",
    "linap0scene": "ACES2065-1",
}

_GAMMA = re.compile(
    r"^\s*(?P<base>.*?)[\s,;:/_-]*gamma[\s=:_-]*(?P<g>\d+(?:\.\d+)?)\s*$", re.IGNORECASE
)
_LINEAR = re.compile(r"^\s*lin(?:ear)?[\s_-]+(?P<base>.+?)\s*$", re.IGNORECASE)


@cache
def _index() -> dict[str, ColourSpace]:
    out: dict[str, ColourSpace] = {}
    for space in SPACES:
        for key in (space.name, *space.aliases):
            out.setdefault(normalise_name(key), space)
    return out


def space_names() -> list[str]:
    """The names of the named spaces.

    Returns
    -------
    list of str
        One name per space of :data:`SPACES` (what :func:`lookup_space` accepts,
        without the aliases).
    """
    return [s.name for s in SPACES]


def lookup_space(name: str, *, option: str = "--colourspace") -> ColourSpace | None:
    """The named space, or ``None`` when the name is not one of ours.

    Parameters
    ----------
    name
        A name or alias (case, spaces and punctuation ignored), ``"gamma G"``,
        ``"<space> gamma G"`` or ``"linear <space>"``.
    option
        The option named in errors (a bad gamma value).

    Returns
    -------
    ColourSpace or None
        The space (a named one, or one derived from it by the patterns).

    Raises
    ------
    OptionError
        For a gamma outside 0.1–10.
    """
    key = normalise_name(name)
    found = _index().get(key)
    if found is not None:
        return found
    m = _GAMMA.match(name)
    if m:
        base_name = m.group("base").strip()
        base = lookup_space(base_name, option=option) if base_name else _index()["srgb"]
        if base is not None:
            g = float(m.group("g"))
            if not 0.1 <= g <= 10.0:
                raise OptionError(option, f"gamma {g:g} is out of range; expected 0.1 to 10")
            transfer = tf.gamma(g)
            for space in SPACES:
                if (
                    space.basis == base.basis
                    and space.transfer.kind == "gamma"
                    and (tf.transfer_difference(space.transfer, transfer) == 0.0)
                ):
                    return space
            return base.with_transfer(transfer, name=f"{base.primaries_name} gamma {g:g}")
    m = _LINEAR.match(name)
    if m:
        base = lookup_space(m.group("base"), option=option)
        if base is not None:
            if base.transfer.is_linear:
                return base
            return base.with_transfer(tf.LINEAR, name=f"Linear {base.primaries_name}")
    return None


def working_space(name: str, *, option: str = "--working-space") -> ColourSpace:
    """The linear working space called ``name``.

    Parameters
    ----------
    name
        ``"sRGB"``, ``"Rec.2020"``, ``"ACEScg"``, ``"Display P3"``, ``"ACES2065-1"`` or
        any alias of them (case, spaces and punctuation ignored).
    option
        The option named in errors.

    Returns
    -------
    ColourSpace
        The linear named space, renamed to the canonical working-space name.

    Raises
    ------
    OptionError
        ``name`` is not a working space; the message lists those that are.
    """
    canonical = _WORKING_ALIASES.get(normalise_name(str(name)))
    if canonical is None:
        valid = ", ".join(WORKING_SPACES)
        raise OptionError(option, f"unknown working space {name!r}; expected one of {valid}")
    return replace(_index()[normalise_name(WORKING_SPACES[canonical])], name=canonical)


def resolve_colourspace(name: str) -> str:
    """The canonical name of a working space with a spectral model.

    Parameters
    ----------
    name
        Any name :func:`working_space` accepts for ``"sRGB"`` (also ``"Rec.709"``),
        ``"Rec.2020"``, ``"ACEScg"`` or ``"Display P3"`` (also ``"P3"``, ``"P3-D65"``);
        case, spaces and punctuation are ignored.

    Returns
    -------
    str
        A key of :data:`SPECTRAL_WHITES`.

    Raises
    ------
    OptionError
        For any other name (option ``colourspace``); the message lists the valid ones.
    """
    canonical = _WORKING_ALIASES.get(normalise_name(str(name)))
    if canonical in SPECTRAL_WHITES:
        return canonical
    valid = ", ".join(SPECTRAL_WHITES)
    if canonical is None:
        message = f"unknown working colour space {name!r}; expected one of {valid}"
    else:
        message = f"working space {name!r} has no spectral model; expected one of {valid}"
    raise OptionError("colourspace", message)


def custom_space(
    name: str | None,
    primaries: Primaries,
    white: XY,
    transfer: Transfer,
    *,
    matrix: np.ndarray | None = None,
) -> ColourSpace:
    """A space found in a file: snapped to a named one when its primaries and white match.

    When the primaries and white match a named space within :data:`XY_TOLERANCE`
    and the transfer matches within :data:`TRANSFER_TOLERANCE`, that named space
    is returned; when only the primaries match, that space's primaries with this
    transfer (named ``name``); otherwise a custom space with ``matrix`` (or the
    matrix derived from the primaries), named ``name`` or, without one,
    ``"custom primaries, <transfer>"``.

    Parameters
    ----------
    name
        What the file calls it, or ``None``.
    primaries
        CIE xy of red, green and blue.
    white
        CIE xy of the white.
    transfer
        How its code values decode.
    matrix
        The file's own RGB → XYZ matrix (an ICC profile's), if any.

    Returns
    -------
    ColourSpace
    """
    family = match_primaries(primaries, white)
    if family is None:
        label = name if name is not None else f"custom primaries, {transfer.name}"
        return ColourSpace(label, primaries, white, transfer, None, matrix, (), "")
    for space in SPACES:
        if space.basis == family.basis and (
            tf.transfer_difference(space.transfer, transfer) <= TRANSFER_TOLERANCE
        ):
            return space
    return family.with_transfer(transfer, name=name or None)


def match_primaries(primaries: Primaries, white: XY) -> ColourSpace | None:
    """The first named space with these primaries and white.

    Parameters
    ----------
    primaries
        CIE xy of red, green and blue.
    white
        CIE xy of the white.

    Returns
    -------
    ColourSpace or None
        The first of :data:`SPACES` within :data:`XY_TOLERANCE` of both, or ``None``.
    """
    p = np.asarray(primaries, dtype=np.float64)
    w = np.asarray(white, dtype=np.float64)
    for space in SPACES:
        if (
            np.max(np.abs(np.asarray(space.primaries) - p)) <= XY_TOLERANCE
            and np.max(np.abs(np.asarray(space.white) - w)) <= XY_TOLERANCE
        ):
            return space
    return None


def conversion_matrix(source: ColourSpace, target: ColourSpace) -> np.ndarray:
    """Linear RGB → linear RGB matrix with Bradford chromatic adaptation.

    Parameters
    ----------
    source, target
        The spaces.

    Returns
    -------
    (3, 3) ndarray
        The identity between spaces of one basis (same primaries and white);
        otherwise colour-science's ``matrix_RGB_to_RGB(source, target, "Bradford")``.
    """
    if source.basis and source.basis == target.basis and source.matrix is None:
        return np.eye(3)
    colour = import_colour()
    return np.asarray(
        colour.matrix_RGB_to_RGB(
            source.colour_object(),
            target.colour_object(),
            chromatic_adaptation_transform="Bradford",
        ),
        dtype=np.float64,
    )


def xy_from_xyz(xyz: np.ndarray) -> XY:
    """CIE xy of an XYZ triple.

    Parameters
    ----------
    xyz : (3,) array_like
        Tristimulus values (not all zero).

    Returns
    -------
    tuple of float
        ``(x, y)``.
    """
    s = float(np.sum(xyz))
    return (float(xyz[0] / s), float(xyz[1] / s))

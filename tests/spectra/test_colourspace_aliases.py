"""Every working-space name accepted before the two alias tables were merged still resolves.

Until the merge, ``spectra._colorimetry`` (the spaces with a spectral model) and
``colourspace.spaces`` (the working spaces of linearisation) had an alias table each.
Both are copied here, as they were, so that the one table that replaced them is held to
both.
"""

from __future__ import annotations

import pytest

from specsource.colourspace.spaces import resolve_colourspace, working_space
from specsource.errors import OptionError
from specsource.spectra._colorimetry import SPECTRAL_COLOURSPACES

#: spectra/_colorimetry.py ``_ALIASES`` (keys: lower case, ASCII letters and digits only).
OLD_SPECTRAL_ALIASES = {
    "srgb": "sRGB",
    "rec709": "sRGB",
    "bt709": "sRGB",
    "linearsrgb": "sRGB",
    "linrec709": "sRGB",
    "rec2020": "Rec.2020",
    "bt2020": "Rec.2020",
    "iturbt2020": "Rec.2020",
    "linearrec2020": "Rec.2020",
    "linrec2020": "Rec.2020",
    "acescg": "ACEScg",
    "ap1": "ACEScg",
    "displayp3": "Display P3",
    "p3": "Display P3",
    "p3d65": "Display P3",
    "linearp3d65": "Display P3",
}

#: colourspace/spaces.py ``_WORKING_ALIASES``.
OLD_WORKING_ALIASES = {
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

#: Spellings as users write them (case, dots, dashes, spaces and underscores ignored).
SPELLINGS = {
    "sRGB": "sRGB",
    "Rec.709": "sRGB",
    "ITU-R BT.709": "sRGB",
    "lin_rec709_scene": "sRGB",
    "Linear Rec.709 (sRGB)": "sRGB",
    "Linear sRGB": "sRGB",
    "ITU-R BT.2020": "Rec.2020",
    "Linear Rec.2020": "Rec.2020",
    "ACES - ACEScg": None,  # not an alias of either table
    "lin_ap1": "ACEScg",
    "Display P3": "Display P3",
    "P3-D65": "Display P3",
    "display p3": "Display P3",
    "Linear P3-D65": "Display P3",
}


@pytest.mark.parametrize(("alias", "canonical"), sorted(OLD_SPECTRAL_ALIASES.items()))
def test_old_spectral_aliases_resolve(alias, canonical):
    assert resolve_colourspace(alias) == canonical
    assert canonical in SPECTRAL_COLOURSPACES


@pytest.mark.parametrize(("alias", "canonical"), sorted(OLD_WORKING_ALIASES.items()))
def test_old_working_aliases_resolve(alias, canonical):
    space = working_space(alias)
    assert space.name == canonical
    assert space.transfer.is_linear
    if canonical in SPECTRAL_COLOURSPACES:  # one table: every working name works for spectra
        assert resolve_colourspace(alias) == canonical
    else:
        with pytest.raises(OptionError, match="no spectral model"):
            resolve_colourspace(alias)


@pytest.mark.parametrize(("name", "canonical"), sorted(SPELLINGS.items()))
def test_spellings(name, canonical):
    if canonical is None:
        with pytest.raises(OptionError):
            resolve_colourspace(name)
        return
    assert resolve_colourspace(name) == canonical
    assert working_space(name).name == canonical


def test_spectral_spaces_are_working_spaces():
    for name in SPECTRAL_COLOURSPACES:
        assert working_space(name).name == name

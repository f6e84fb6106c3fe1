"""Glass dispersion: the built-in Schott Sellmeier table against catalogue values and optiland."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from specsource.errors import OptionError
from specsource.preview.glass import (
    FRAUNHOFER_NM,
    SELLMEIER_SCHOTT,
    abbe_number,
    get_glass,
    refractive_index,
)

HAS_OPTILAND = importlib.util.find_spec("optiland") is not None

# Schott catalogue n_d and V_d
CATALOGUE = {"N-BK7": (1.51680, 64.17), "F2": (1.62004, 36.37), "N-SF11": (1.78472, 25.68)}


@pytest.mark.parametrize("name", list(SELLMEIER_SCHOTT))
def test_builtin_table_matches_the_catalogue(name):
    glass = get_glass(name, source="builtin")
    n_d, v_d = CATALOGUE[name]
    assert glass.source == "builtin"
    assert glass.n_d == pytest.approx(n_d, abs=2e-5)
    assert glass.abbe_number == pytest.approx(v_d, abs=0.02)
    # normal dispersion: the index falls with wavelength
    n = glass.n(np.linspace(400, 800, 41))
    assert np.all(np.diff(n) < 0)


@pytest.mark.skipif(not HAS_OPTILAND, reason="optiland (the verify extra) is not installed")
@pytest.mark.parametrize("name", list(SELLMEIER_SCHOTT))
def test_builtin_table_matches_optilands_database(name):
    wl = np.linspace(380, 1000, 63)
    ours = refractive_index(name, wl, source="builtin")
    theirs = refractive_index(name, wl, source="optiland")
    np.testing.assert_allclose(ours, theirs, atol=2e-6)
    assert get_glass(name).source == "optiland"  # auto prefers optiland when installed


def test_names_catalogues_and_errors():
    assert get_glass("nbk7", source="builtin").name == "N-BK7"
    assert get_glass("F2:schott", source="builtin").name == "F2"
    assert refractive_index("N-SF11", 587.5618, source="builtin") == pytest.approx(
        1.78472, abs=2e-5
    )
    assert abbe_number(get_glass("N-BK7", source="builtin")) == pytest.approx(64.17, abs=0.02)
    with pytest.raises(
        OptionError, match=r"--glass: unknown glass 'unobtainium'.*N-BK7, F2, N-SF11"
    ):
        get_glass("unobtainium", source="builtin")
    with pytest.raises(OptionError, match="--glass: unknown glass 'F2:ohara'"):
        get_glass("F2:ohara", source="builtin")
    with pytest.raises(OptionError, match="--glass"):
        get_glass("")
    with pytest.raises(OptionError, match="index source"):
        get_glass("F2", source="somewhere")
    assert set(FRAUNHOFER_NM) == {"F", "d", "C", "e"}

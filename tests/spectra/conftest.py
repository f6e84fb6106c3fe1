"""Fixtures of the spectral tests: an independent colorimetric harness built
straight from colour-science (the oracle), test colour sets, and one table cache
per session."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from specsource.colourspace._colour import import_colour


@pytest.fixture(scope="session", autouse=True)
def table_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Tables built during the tests go to one directory per session.

    A cache directory given in ``$SPECSOURCE_CACHE_DIR`` (CI can keep one
    between runs) is used as it is, so the 64³ table is built at most once.
    """
    env = os.environ.get("SPECSOURCE_CACHE_DIR")
    if env:
        yield Path(env)
        return
    path = tmp_path_factory.mktemp("specsource-cache")
    os.environ["SPECSOURCE_CACHE_DIR"] = str(path)
    try:
        yield path
    finally:
        os.environ.pop("SPECSOURCE_CACHE_DIR", None)


@pytest.fixture(scope="session")
def colour():
    """colour-science, imported without its "no Matplotlib" notice."""
    return import_colour()


class Harness:
    """Reference colorimetry from colour-science alone (not from specsource).

    CIE 1931 2° at 1 nm over 360–780 nm, the space's illuminant from colour's
    tables (D65) aligned to 1 nm, the RGB → XYZ matrix from colour's primaries
    and the white of the integrated illuminant, CIEDE2000 from colour.
    """

    def __init__(self, colour, space: str = "sRGB", illuminant: str = "D65") -> None:
        self.colour = colour
        shape = colour.SpectralShape(360, 780, 1)
        self.wl = np.arange(360.0, 781.0, 1.0)
        self.cmfs = (
            colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape).values
        )
        if illuminant == "ACES":
            xy = colour.RGB_COLOURSPACES["ACEScg"].whitepoint
            ill = colour.sd_CIE_illuminant_D_series(xy).copy().align(shape).values
        else:
            ill = colour.SDS_ILLUMINANTS[illuminant].copy().align(shape).values
        self.ill = ill / np.sum(ill * self.cmfs[:, 1])
        self.W = self.ill[:, None] * self.cmfs
        self.white = self.W.sum(0)
        self.white_xy = self.white[:2] / self.white.sum()
        primaries = colour.RGB_COLOURSPACES[space].primaries
        self.M = np.asarray(colour.normalised_primary_matrix(primaries, self.white_xy))

    def xyz_reflectance(self, spectra: np.ndarray) -> np.ndarray:
        """XYZ of reflectances sampled on :attr:`wl` (white reflector Y = 1)."""
        return spectra @ self.W

    def xyz_emission(self, spectra: np.ndarray) -> np.ndarray:
        """XYZ of radiance sampled on :attr:`wl` (Σ L ȳ · 1 nm)."""
        return spectra @ self.cmfs

    def rgb_to_xyz(self, rgb: np.ndarray) -> np.ndarray:
        return np.asarray(rgb, float) @ self.M.T

    def delta_E(self, XYZ_a: np.ndarray, XYZ_b: np.ndarray) -> np.ndarray:
        c = self.colour
        return np.asarray(
            c.difference.delta_E_CIE2000(
                c.XYZ_to_Lab(XYZ_a, self.white_xy), c.XYZ_to_Lab(XYZ_b, self.white_xy)
            )
        )

    def round_trip(self, model, rgb: np.ndarray) -> np.ndarray:
        """ΔE00 of a model's spectra against its input; emission is normalised
        to the target's Y = 1 (a scale-free, stringent metric)."""
        spectra = model.evaluate(self.wl).reshape(-1, len(self.wl)).astype(float)
        want = self.rgb_to_xyz(np.reshape(rgb, (-1, 3)))
        if model.mode == "emission":
            got = self.xyz_emission(spectra) / model.radiance_scale
            y = np.where(want[:, 1] > 0, want[:, 1], 1.0)[:, None]
            return self.delta_E(got / y, want / y)
        return self.delta_E(self.xyz_reflectance(spectra), want)


@pytest.fixture(scope="session")
def harness(colour) -> Harness:
    """The sRGB / D65 reference harness."""
    return Harness(colour)


@pytest.fixture(scope="session")
def make_harness(colour) -> Callable[..., Harness]:
    """Build a harness for another space: ``make_harness("ITU-R BT.2020")``."""
    return lambda space, illuminant="D65": Harness(colour, space, illuminant)


@pytest.fixture(scope="session")
def grid17() -> np.ndarray:
    """The 17³ grid of the unit RGB cube (4913 colours)."""
    g = np.linspace(0.0, 1.0, 17)
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


@pytest.fixture(scope="session")
def colorchecker_rgb(colour, harness) -> np.ndarray:
    """The 24 ColorChecker colours: measured Ohta reflectances under D65 → sRGB,
    clipped to [0, 1] (only "cyan" leaves the cube)."""
    cc = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    wl5 = np.arange(380.0, 781.0, 5.0)
    shape = colour.SpectralShape(380, 780, 5)
    refl = np.array([cc[name].copy().align(shape).values for name in cc])
    refl_1nm = np.array([np.interp(harness.wl, wl5, r) for r in refl])
    rgb = harness.xyz_reflectance(refl_1nm) @ np.linalg.inv(harness.M).T
    return np.clip(rgb, 0.0, 1.0)


@pytest.fixture(scope="session")
def srgb_reflectance_table():
    """The default 64³ sRGB reflectance table (built once per session: ~15 s)."""
    from specsource.spectra.jakob2019 import jakob2019_table

    return jakob2019_table("sRGB", "reflectance")


@pytest.fixture(scope="session")
def small_table():
    """A 12³ sRGB reflectance table: cheap, for oracle and mechanics tests."""
    from specsource.spectra.jakob2019 import build_jakob2019_table

    return build_jakob2019_table("sRGB", "reflectance", 12)

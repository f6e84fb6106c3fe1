"""colour-science's data on the planning path comes from the table cache (no colour import)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from specsource.spectra import _colorimetry as cz

_PLAN = """
import sys, warnings
import specsource
warnings.simplefilter("ignore")  # the assumed colour space
job = specsource.plan(sys.argv[1], rays=500, seed=1)
print(job.n_rays, 'colour' in sys.modules)
"""


def _run(code: str, cache: Path, image: Path) -> str:
    env = dict(os.environ, SPECSOURCE_CACHE_DIR=str(cache))
    proc = subprocess.run(
        [sys.executable, "-c", code, str(image)],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    )
    return proc.stdout.strip()


@pytest.mark.slow  # two fresh interpreters planning a frame: about 5 s
def test_a_second_plan_never_imports_colour_science(tmp_path):
    import OpenImageIO as oiio

    image = tmp_path / "frame.exr"
    rgb = np.random.default_rng(0).uniform(0.05, 2.0, (8, 12, 3)).astype(np.float32)
    out = oiio.ImageOutput.create(str(image))
    out.open(str(image), oiio.ImageSpec(12, 8, 3, oiio.HALF))
    out.write_image(rgb)
    out.close()
    cache = tmp_path / "cache"
    first = _run(_PLAN, cache, image)
    assert first.endswith("True")  # built with colour-science, then cached
    names = sorted(p.name.split("-")[1] for p in cache.glob("colour-*.npz"))
    assert names == ["cmfs", "colourspace", "illuminant"]
    second = _run(_PLAN, cache, image)
    assert second.endswith("False")
    assert second.split()[0] == first.split()[0]  # the same plan


def test_cached_data_are_colour_sciences_values_bit_for_bit(tmp_path, monkeypatch, colour):
    monkeypatch.setenv("SPECSOURCE_CACHE_DIR", str(tmp_path))
    built = cz._colour_data("probe-bits", lambda: {"values": np.array([1.0, np.pi])})
    read = cz._colour_data("probe-bits", lambda: pytest.fail("rebuilt a cached table"))
    assert read["values"].tobytes() == built["values"].tobytes()
    assert not read["values"].flags.writeable
    # what the package uses equals colour-science's own table exactly
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    aligned = cmfs.copy().align(colour.SpectralShape(360, 830, 1)).values
    assert np.array_equal(cz._cmfs_1nm(), aligned)
    wl, values = cz._cmf_table()
    assert np.array_equal(wl, cmfs.wavelengths) and np.array_equal(values, cmfs.values)
    cm = cz.colorimetry("sRGB")
    assert np.array_equal(cm.primaries, colour.RGB_COLOURSPACES["sRGB"].primaries)
    npm = colour.normalised_primary_matrix(cm.primaries, cm.white_xy)
    assert np.array_equal(cm.rgb_to_xyz, npm)


def test_a_stale_or_foreign_file_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("SPECSOURCE_CACHE_DIR", str(tmp_path))
    cz._colour_data("probe", lambda: {"values": np.arange(3.0)})
    (path,) = tmp_path.glob("colour-probe-*.npz")
    path.write_bytes(b"not a zip")
    again = cz._colour_data("probe", lambda: {"values": np.arange(4.0)})
    assert again["values"].tolist() == [0.0, 1.0, 2.0, 3.0]


def test_a_read_only_cache_only_costs_a_rebuild(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv("SPECSOURCE_CACHE_DIR", str(blocked / "cache"))  # cannot be created
    got = cz._colour_data("probe", lambda: {"values": np.ones(2)})
    assert got["values"].tolist() == [1.0, 1.0]

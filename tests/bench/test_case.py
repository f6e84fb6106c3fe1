"""One setting's measurement: the staged pipeline is convert's, and the round trip's errors."""

from __future__ import annotations

import numpy as np
import pytest

from specsource import convert
from specsource.bench.case import accuracy, run_case, staged_run
from specsource.bench.grid import Setting
from specsource.bench.scene import GEOMETRY_OPTIONS, write_scene
from specsource.formats import read_rays


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    return write_scene(tmp_path_factory.mktemp("bench-scene"), 2)  # 12 x 10 pixels


@pytest.mark.parametrize(
    "setting",
    [
        Setting("rgb3", 3),
        Setting("spectral", 5, "jakob2019", 8, "stratified"),
        Setting("spectral", 5, "otsu2018", None, "random"),
    ],
    ids=lambda s: s.key,
)
def test_staged_run_writes_what_convert_writes(tmp_path, scene, setting):
    """The stage timings come from the pieces convert runs, run the same way: same rays."""
    options = {**GEOMETRY_OPTIONS, **setting.convert_options(), "seed": 4}
    convert(scene, tmp_path / "convert.npy", **options)
    stages, plan, img = staged_run(
        setting, scene, tmp_path / "staged.npy", seed=4, geometry=GEOMETRY_OPTIONS
    )
    a, b = read_rays(tmp_path / "convert.npy"), read_rays(tmp_path / "staged.npy")
    for field in ("x_mm", "y_mm", "z_mm", "l", "m", "n", "flux", "wavelength_nm"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert set(stages) == {"decode_s", "upsample_s", "generate_s", "write_s"}
    assert all(v >= 0 for v in stages.values())
    assert plan.n_rays == len(a) and img.width == 12


def test_round_trip_errors(tmp_path, scene):
    """Many rays in 31 bands: the colour is exact up to the geometric noise; rgb3 is exact to
    its own three lines and far from the true colour."""
    bands = Setting("spectral", 200, "jakob2019", 31, "stratified")
    options = {**GEOMETRY_OPTIONS, **bands.convert_options(), "seed": 1}
    convert(scene, tmp_path / "bands.npy", **options)
    _, plan, img = staged_run(bands, scene, tmp_path / "s.npy", seed=1, geometry=GEOMETRY_OPTIONS)
    got = accuracy(
        tmp_path / "bands.npy", bands, plan, img, seed=1, geometry=GEOMETRY_OPTIONS, patch_px=2
    )
    assert got["de2000_limit_mean"] < 1e-4  # exact band colour
    assert got["de2000_mean"] == got["de2000_true_mean"] < 0.5
    assert got["de2000_patch_mean"] <= got["de2000_mean"] + 1e-9
    assert got["psnr_db"] > 40

    rgb3 = Setting("rgb3", 20)
    convert(
        scene, tmp_path / "rgb3.npy", **{**GEOMETRY_OPTIONS, **rgb3.convert_options(), "seed": 1}
    )
    _, plan3, _ = staged_run(rgb3, scene, tmp_path / "s3.npy", seed=1, geometry=GEOMETRY_OPTIONS)
    got3 = accuracy(tmp_path / "rgb3.npy", rgb3, plan3, img, seed=1, geometry=GEOMETRY_OPTIONS)
    assert got3["de2000_mean"] < 0.5  # against its own three-line colour: sampling only
    assert got3["de2000_true_mean"] > 10  # against the true colour: the three lines' bias
    assert got3["de2000_limit_mean"] == pytest.approx(got3["de2000_true_mean"], abs=0.5)


def test_run_case_row(tmp_path, scene):
    setting = Setting("spectral", 2, "mallett2019", None, "stratified")
    row = run_case(
        {
            "setting": setting.to_dict(),
            "image": str(scene),
            "work_dir": str(tmp_path),
            "suffix": ".npy",
            "geometry": GEOMETRY_OPTIONS,
            "patch_px": 2,
        }
    )
    for key in (
        "n_rays",
        "seconds",
        "rays_per_s",
        "peak_mb",
        "file_mb",
        "decode_s",
        "upsample_s",
        "generate_s",
        "write_s",
        "de2000_mean",
        "de2000_p95",
        "psnr_db",
        "de2000_patch_max",
    ):
        assert key in row, key
    assert row["n_rays"] == 240 and row["seconds"] > 0 and row["peak_mb"] > 50
    assert list(tmp_path.iterdir()) == []  # nothing left behind

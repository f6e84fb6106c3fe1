"""The settings grid."""

from __future__ import annotations

import pytest

from specsource.bench.grid import (
    BASELINE,
    Setting,
    full_grid,
    make_grid,
    parse_mode,
    quick_grid,
    select_grid,
)
from specsource.errors import OptionError
from specsource.spectra import UPSAMPLE_METHODS


def test_full_grid_covers_every_axis_once():
    grid = full_grid()
    methods = len(UPSAMPLE_METHODS)
    assert len(grid) == 3 + methods * 6 * 2 * 3  # rgb3 once per ray count
    assert len({s.key for s in grid}) == len(grid)
    assert {s.method for s in grid if s.mode == "spectral"} == set(UPSAMPLE_METHODS)
    assert {s.mode_label for s in grid} == {
        "rgb3",
        "bands3",
        "bands8",
        "bands16",
        "bands31",
        "bands81",
        "continuous",
    }
    assert {s.rays_per_pixel for s in grid} == {1, 10, 100}
    assert BASELINE in grid


def test_each_method_runs_in_an_interpretation_it_supports():
    for s in full_grid():
        if s.mode == "rgb3":
            assert s.method is None and s.sampler == "random" and s.interpretation is None
            continue
        assert s.interpretation in UPSAMPLE_METHODS[s.method].modes
    otsu = Setting("spectral", 10, "otsu2018", None, "stratified")
    assert otsu.interpretation == "reflectance"
    assert otsu.convert_options()["interpretation"] == "reflectance"
    assert "interpretation" not in BASELINE.convert_options()


def test_convert_options():
    assert Setting("rgb3", 150).convert_options() == {"mode": "rgb3", "rays_per_pixel": 150}
    s = Setting("spectral", 10, "jakob2019", 31, "random")
    assert s.convert_options() == {
        "mode": "spectral",
        "rays_per_pixel": 10,
        "method": "jakob2019",
        "sampler": "random",
        "bands": 31,
    }
    assert BASELINE.convert_options()["continuous"] is True
    assert Setting.from_dict(s.to_dict()) == s
    assert s.key == "jakob2019-bands31-random-10" and s.label == "jakob2019 bands31 random 10"


def test_parse_mode():
    assert parse_mode("rgb3") == ("rgb3", None)
    assert parse_mode("Continuous") == ("spectral", None)
    assert parse_mode("bands31") == ("spectral", 31)
    assert parse_mode("8") == ("spectral", 8)
    for bad in ("bands0", "bands", "rgb4", "-3"):
        with pytest.raises(OptionError, match="--modes"):
            parse_mode(bad)


def test_bad_axes_are_option_errors():
    with pytest.raises(OptionError, match="--methods"):
        make_grid(["nope"], ["continuous"], ["random"], [1])
    with pytest.raises(OptionError, match="--samplers"):
        make_grid(["jakob2019"], ["continuous"], ["sobol"], [1])
    with pytest.raises(OptionError, match="--rays-per-pixel"):
        make_grid(["jakob2019"], ["continuous"], ["random"], ["0"])
    with pytest.raises(OptionError, match="--rays-per-pixel"):
        make_grid(["jakob2019"], ["continuous"], ["random"], ["ten"])
    with pytest.raises(OptionError, match="--mode"):
        Setting("rgb3", 1, method="jakob2019")
    with pytest.raises(OptionError, match="--method"):
        Setting("spectral", 1)


def test_quick_and_selected_grids():
    quick = quick_grid()
    assert select_grid(quick=True) == quick
    assert {s.rays_per_pixel for s in quick} == {1, 10}
    assert {s.sampler for s in quick if s.mode == "spectral"} == {"random", "stratified"}
    assert {s.method for s in quick if s.mode == "spectral"} == set(UPSAMPLE_METHODS)
    picked = select_grid(
        methods="mallett2019", modes="rgb3,bands8", samplers="random", rays_per_pixel="2"
    )
    assert [s.key for s in picked] == ["rgb3-2", "mallett2019-bands8-random-2"]
    assert len(select_grid()) == len(full_grid())
    with pytest.raises(OptionError, match="--methods"):
        select_grid(methods=",")

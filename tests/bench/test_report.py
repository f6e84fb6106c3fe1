"""The report: JSON rows, their schema, the fronts, the markdown and the chart."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from specsource.bench.grid import BASELINE, Setting
from specsource.bench.report import (
    DEFINITIONS,
    FRONTS,
    add_fronts,
    markdown_report,
    sort_rows,
    to_json,
)
from specsource.bench.runner import ROW_FIELDS

REQUIRED = (
    "method",
    "mode",
    "bands",
    "sampler",
    "rays_per_pixel",
    "seconds",
    "rays_per_s",
    "peak_mb",
    "de2000_mean",
    "de2000_p95",
    "psnr_db",
    "spectral_rmse",
)


def _row(setting: Setting, seconds: float, de: float, psnr: float | None, **extra) -> dict:
    return {
        "method": setting.method,
        "mode": setting.mode,
        "bands": setting.bands,
        "sampler": setting.sampler,
        "rays_per_pixel": setting.rays_per_pixel,
        "seconds": seconds,
        "rays_per_s": 1e6,
        "peak_mb": 250.0,
        "de2000_mean": de,
        "de2000_p95": 2 * de,
        "psnr_db": psnr,
        "spectral_rmse": None if setting.mode == "rgb3" else 0.1,
        "key": setting.key,
        "mode_label": setting.mode_label,
        "continuous": setting.continuous,
        "interpretation": setting.interpretation,
        "n_rays": 1000,
        "time_ratio": seconds / 0.5,
        "de2000_true_mean": de if setting.mode == "spectral" else 19.0,
        "de2000_true_p95": 3.0,
        "dispersion_error": None,
        **extra,
    }


@pytest.fixture
def result() -> dict:
    rows = [
        _row(Setting("rgb3", 10), 0.1, 0.01, 70.0, dispersion_error=0.94),
        _row(BASELINE, 0.5, 5.0, 30.0, dispersion_error=0.06),
        _row(
            Setting("spectral", 100, "jakob2019", None, "stratified"),
            2.0,
            1.0,
            math.inf,
            dispersion_error=0.01,
        ),
        _row(
            Setting("spectral", 10, "mallett2019", 8, "random"),
            0.6,
            9.0,
            20.0,
            dispersion_error=0.8,
        ),
    ]
    return {
        "specsource": "0",
        "created": "now",
        "quick": True,
        "seed": 1,
        "repeat": 1,
        "format": "sdf",
        "machine": {
            "cpu": "CPU",
            "cores": 2,
            "memory_gib": 8.0,
            "load_average": [1.0, 1.0, 1.0],
            "python": "3.11",
            "numpy": "2",
        },
        "scene": {"patch_px": 4, "width_px": 24, "height_px": 20, "pixels": 480},
        "baseline": {
            "setting": BASELINE.key,
            "seconds": 0.5,
            "seconds_before": 0.5,
            "seconds_after": 0.6,
            "n_rays": 4800,
        },
        "import_peak_mb": 190.0,
        "colour_api": None,
        "manual": None,
        "dispersion": {"available": True, "reference_floor": 0.003, "dispersion_mm": 8.8},
        "rows": rows,
        "seconds": 10.0,
    }


def test_row_fields_are_the_issue_s():
    assert ROW_FIELDS == REQUIRED
    assert set(ROW_FIELDS) <= set(DEFINITIONS)


def test_fronts(result):
    fronts = add_fronts(result)
    assert result["pareto"] is fronts
    assert fronts["de2000_true_mean"] == [
        "rgb3-10",
        BASELINE.key,
        "jakob2019-continuous-stratified-100",
    ]
    assert fronts["psnr_db"] == ["rgb3-10", "jakob2019-continuous-stratified-100"]  # inf is best
    assert set(fronts) == {f for f, _ in FRONTS}


def test_json_is_strict_and_complete(result):
    add_fronts(result)
    data = json.loads(to_json(result))  # allow_nan=False inside: infinities become null
    assert data["rows"][2]["psnr_db"] is None
    for row in data["rows"]:
        assert set(REQUIRED) <= set(row)
    assert data["definitions"]["psnr_db"].startswith("10 log10")


def test_markdown_has_the_table_and_every_definition(result):
    text = markdown_report(result, chart="pareto.png")
    assert "![time against error](pareto.png)" in text
    assert text.count("| jakob2019 |") == 2 and "| — | rgb3 | (random) | 10 |" in text
    for field in DEFINITIONS:
        assert f"`{field}`" in text
    assert "190 MB" in text and "0.0030" in text


def test_rows_sort_by_mode_then_method():
    rows = [
        {
            "mode_label": "continuous",
            "method": "jakob2019",
            "sampler": "random",
            "rays_per_pixel": 1,
            "bands": None,
        },
        {
            "mode_label": "bands8",
            "method": "smits1999",
            "sampler": "random",
            "rays_per_pixel": 1,
            "bands": 8,
        },
        {
            "mode_label": "bands8",
            "method": "jakob2019",
            "sampler": "stratified",
            "rays_per_pixel": 1,
            "bands": 8,
        },
        {
            "mode_label": "rgb3",
            "method": None,
            "sampler": "random",
            "rays_per_pixel": 10,
            "bands": None,
        },
    ]
    order = [(r["mode_label"], r["method"]) for r in sort_rows(rows)]
    assert order == [
        ("rgb3", None),
        ("bands8", "jakob2019"),
        ("bands8", "smits1999"),
        ("continuous", "jakob2019"),
    ]


def test_chart(tmp_path, result):
    import OpenImageIO as oiio

    from specsource.bench.chart import pareto_chart
    from specsource.errors import SpecsourceError

    path = pareto_chart(
        result["rows"], tmp_path / "chart.png", title="test", panel_size_px=(400, 300)
    )
    spec = oiio.ImageInput.open(str(path)).spec()
    assert (spec.width, spec.height, spec.nchannels) == (800, 300 + 36 + 64, 3)
    pixels = np.asarray(oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8))
    assert pixels.min() < 50 and pixels.max() == 255  # drawn on white
    one = pareto_chart(result["rows"], tmp_path / "one.png", panels=[("de2000_mean", "x")])
    assert oiio.ImageInput.open(str(one)).spec().width == 600  # the default panel width
    with pytest.raises(SpecsourceError, match="no row"):
        pareto_chart(result["rows"], tmp_path / "none.png", panels=[("nothing", "x")])
    with pytest.raises(SpecsourceError):
        pareto_chart(result["rows"], tmp_path / "missing" / "c.png")
    assert not list(tmp_path.glob("*.tmp*"))

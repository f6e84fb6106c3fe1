"""The ``--quick`` bench, end to end in separate processes (the CI smoke test; slow: ~40 s)."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json

import pytest

from specsource.bench.runner import ROW_FIELDS

pytestmark = pytest.mark.slow

HAS_OPTILAND = importlib.util.find_spec("optiland") is not None


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    from specsource.cli.main import main

    out = tmp_path_factory.mktemp("quick")
    md, png, js = out / "quick.md", out / "quick.png", out / "quick.json"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as exit_:
        main(["bench", "--quick", "--json", "-q", "-o", str(md), "--png", str(png)])
    assert exit_.value.code in (0, None)
    js.write_text(buf.getvalue())
    return json.loads(buf.getvalue()), md, png


def test_quick_run_is_quick_and_complete(quick):
    report, md, png = quick
    assert report["seconds"] < 120, report["seconds"]  # the issue: under two minutes on 2 cores
    assert md.is_file() and png.is_file()
    rows = report["rows"]
    assert len(rows) == 13
    for row in rows:
        for field in ROW_FIELDS:
            assert field in row, field
        assert row["seconds"] > 0 and row["rays_per_s"] > 0
        assert row["peak_mb"] >= report["import_peak_mb"] * 0.9  # its own process, imports included
        assert row["de2000_mean"] >= 0 and row["de2000_p95"] >= 0 and row["psnr_db"] is not None
        assert (row["spectral_rmse"] is None) == (row["mode"] == "rgb3")
        if HAS_OPTILAND:
            assert 0 <= row["dispersion_error"] <= 1
    assert report["manual"]["n_rays"] == 2_792_529
    assert {m["method"] for m in report["colour_api"]["methods"]} >= {"jakob2019", "mallett2019"}
    assert all(m["speedup"] > 10 for m in report["colour_api"]["methods"])


def _by(rows, **match):
    return {r["key"]: r for r in rows if all(r.get(k) == v for k, v in match.items())}


def test_more_rays_give_a_higher_psnr(quick):
    rows = quick[0]["rows"]
    for mode in ("rgb3", "spectral"):
        for r10 in _by(rows, mode=mode, rays_per_pixel=10).values():
            if r10["method"] not in (None, "jakob2019"):
                continue
            r1 = next(r for r in rows if r["key"] == r10["key"].rsplit("-", 1)[0] + "-1")
            assert r10["psnr_db"] > r1["psnr_db"], r10["key"]
            if mode == "spectral":
                assert r10["de2000_mean"] < r1["de2000_mean"], r10["key"]


def test_stratified_is_at_least_as_good_as_random(quick):
    rows = quick[0]["rows"]
    for r in _by(rows, mode="spectral", sampler="stratified", method="jakob2019").values():
        rnd = next(x for x in rows if x["key"] == r["key"].replace("stratified", "random"))
        slack = 1.0 if r["rays_per_pixel"] == 1 else 0.0  # one ray: nothing to stratify
        assert r["psnr_db"] >= rnd["psnr_db"] - slack, r["key"]
        if r["rays_per_pixel"] >= 10 and "continuous" in r["key"]:
            # Continuous mode: stratified wavelengths and points beat independent ones.  (In
            # band mode every pixel's power and colour are exact whatever the sampler —
            # constant flux per (pixel, band) group — so its rendered image is the same.)
            assert r["psnr_db"] > rnd["psnr_db"] + 3, r["key"]


def test_rgb3_is_exact_to_its_lines_and_far_from_the_true_colour(quick):
    for r in _by(quick[0]["rows"], mode="rgb3").values():
        assert r["de2000_mean"] < 1.0
        assert r["de2000_true_mean"] > 10.0

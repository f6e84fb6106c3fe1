"""``specsource bench``: exit codes and outputs, on a tiny grid run in-process (fast)."""

from __future__ import annotations

import json

import pytest

from specsource.bench.runner import ROW_FIELDS

TINY = (
    "bench",
    "--methods",
    "mallett2019",
    "--modes",
    "rgb3,bands8",
    "--samplers",
    "stratified",
    "--rays-per-pixel",
    "1,4",
    "--patch-px",
    "2",
    "--no-dispersion",
    "--no-baselines",
    "--in-process",
    "-q",
)


def test_json_rows(cli):
    r = cli(*TINY, "--json")
    assert r.code == 0, r.err
    report = json.loads(r.out)
    rows = report["rows"]
    assert [row["key"] for row in rows] == [
        "rgb3-1",
        "rgb3-4",
        "mallett2019-bands8-stratified-1",
        "mallett2019-bands8-stratified-4",
    ]
    for row in rows:
        assert list(row)[: len(ROW_FIELDS)] == list(ROW_FIELDS)
        assert row["peak_mb"] is None  # in-process: no per-setting memory
        assert row["seconds"] > 0 and row["rays_per_s"] > 0 and row["time_ratio"] > 0
        assert row["de2000_mean"] >= 0 and row["psnr_db"] > 0
    assert rows[0]["spectral_rmse"] is None and rows[2]["spectral_rmse"] > 0
    assert report["baseline"]["setting"] == "jakob2019-continuous-stratified-10"
    assert report["dispersion"] == {"available": False, "reason": "--no-dispersion"}
    assert set(report["pareto"]) >= {"de2000_true_mean", "psnr_db"}
    assert "definitions" in report


def test_report_and_chart_files(cli, tmp_path):
    md, png = tmp_path / "report.md", tmp_path / "pareto.png"
    r = cli(*TINY, "-o", md, "--png", png)
    assert r.code == 0, r.err
    assert "wrote" in r.out and md.is_file() and png.stat().st_size > 1000
    text = md.read_text()
    assert "![time against error](pareto.png)" in text and "| mallett2019 | bands8 |" in text


def test_markdown_on_stdout_by_default(cli):
    r = cli(*TINY[:-1])
    assert r.code == 0, r.err
    assert r.out.startswith("# specsource bench") and "## Definitions" in r.out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--modes", "rgb4"), "--modes"),
        (("--methods", "nope"), "--methods"),
        (("--samplers", "sobol"), "--samplers"),
        (("--rays-per-pixel", "0"), "--rays-per-pixel"),
        (("--format", "dat"), "--format"),
        (("--patch-px", "0"), "--patch-px"),
        (("--repeat", "0"), "--repeat"),
        (("-o", "/nonexistent-dir/r.md"), "--output"),
        (("--png", "/nonexistent-dir/p.png"), "--png"),
        (("--work-dir", "/nonexistent-dir"), "--work-dir"),
    ],
)
def test_bad_options_exit_2(cli, args, message):
    r = cli("bench", "--modes", "rgb3", "--rays-per-pixel", "1", "--in-process", "-q", *args)
    assert r.code == 2, (r.code, r.err)
    assert r.err.startswith("specsource: error: ") and message in r.err
    assert r.out == ""


def test_help_lists_bench(cli):
    r = cli("--help")
    assert r.code == 0 and "bench" in r.out
    r = cli("bench", "--help")
    assert r.code == 0 and "--quick" in r.out and "--png" in r.out

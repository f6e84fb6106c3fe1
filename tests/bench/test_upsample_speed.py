"""Upsampling speed against colour-science's per-colour API (a small, quick run)."""

from __future__ import annotations

from specsource.bench.timing import best_time
from specsource.bench.upsample_speed import benchmark_upsampling


def test_benchmark_runs_small():
    r = benchmark_upsampling(2048, chunk=512, repeats=1, colour_api_colours=20)
    methods = {row["method"] for row in r["rows"]}
    assert methods == {"jakob2019", "mallett2019", "otsu2018", "smits1999"}
    assert all(row["colours_per_s"] > 0 for row in r["rows"])
    assert {a["method"] for a in r["colour_api"]} == methods


def test_best_time_calls_at_least_once():
    calls = []
    assert best_time(lambda: calls.append(1), 0) >= 0.0
    assert best_time(lambda: calls.append(1), 3) >= 0.0
    assert len(calls) == 4

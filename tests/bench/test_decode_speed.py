"""Decode + linearise throughput against OpenImageIO's bare read (slow: writes 4K files)."""

from __future__ import annotations

import pytest


@pytest.mark.slow
def test_benchmark_runs_and_reports(tmp_path, capsys):
    from specsource.bench.decode_speed import benchmark_decoding

    rows = benchmark_decoding(tmp_path, repeat=2)
    assert [r["file"] for r in rows] == ["bench_4k.png", "bench_4k.exr", "bench_1080p.mp4"]
    for r in rows:
        assert r["bare_mpx_s"] > 0 and r["specsource_mpx_s"] > 0
    with capsys.disabled():
        for r in rows:
            print(r)

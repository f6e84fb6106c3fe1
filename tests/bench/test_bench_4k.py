"""``benchmarks/bench_4k.py --quick``: the 4K benchmark's smoke test (slow: ~30 s, fresh processes)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]


def test_bench_4k_quick_runs_every_case_and_prints_the_tables(tmp_path):
    js = tmp_path / "4k.json"
    env = os.environ | {
        "PYTHONPATH": os.pathsep.join([str(REPO / "src"), os.environ.get("PYTHONPATH", "")])
    }
    proc = subprocess.run(
        [sys.executable, str(REPO / "benchmarks" / "bench_4k.py"), "--quick", "--json", str(js)],
        capture_output=True, text=True, env=env, check=False, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "dry-run ÷ floor" in proc.stdout and "| spectral --rays 2000 |" in proc.stdout
    res = json.loads(js.read_text())
    assert res["size"] == [640, 360]
    assert res["floor"]["process_s"] > 0 and res["dry_run"]["code"] == 0
    cases = [r["case"] for r in res["rows"]]
    assert cases[:2] == ["spectral --rays 2000", "spectral --rays 200000"] and cases[2].startswith(
        "rgb3"
    )
    for r in res["rows"]:
        assert {"decode", "region", "allocate", "generate", "write"} <= set(r["timings"])
        assert (
            r["peak_mb"] > 0 and abs(r["bytes"] - r["estimate_bytes"]) < 100_000
        )  # .sdf: 32 bytes a ray + header
        assert 0.2 < r["estimate_s"] / r["real_s"] < 5

"""Benchmark the upsampling methods against colour-science's per-colour API, same colours.

The measurement is :func:`specsource.bench.upsample_speed.benchmark_upsampling` (every
method, float32 and float64, the refined jakob2019 path, optionally the table builds, and
colour-science's functions on a subset of the same colours in the same run); figures in
docs/spectra.md.  This script prints the result as a table, or as JSON.

Usage::

    python benchmarks/bench_upsample.py                    # 2^20 colours
    python benchmarks/bench_upsample.py --colours 65536 --build-tables
    python benchmarks/bench_upsample.py --json out.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from specsource.bench.upsample_speed import benchmark_upsampling


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark with the command line's sizes and print (or write) the result."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--colours", type=int, default=1 << 20, help="random colours")
    parser.add_argument("--repeat", type=int, default=2, help="runs per case (best kept)")
    parser.add_argument("--api-colours", type=int, default=500, help="colours for colour-science")
    parser.add_argument("--build-tables", action="store_true", help="also time the table builds")
    parser.add_argument("--json", type=Path, help="also write the result as JSON")
    args = parser.parse_args(argv)
    result = benchmark_upsampling(
        args.colours,
        repeats=args.repeat,
        colour_api_colours=args.api_colours,
        build_tables=args.build_tables,
    )
    print(f"{result['n_colours']} colours, {result['wavelengths']} wavelengths")
    print(f"{'method':<12} {'mode':<12} {'dtype':<8} {'Mcolours/s':>11}  path")
    for r in result["rows"]:
        print(f"{r['method']:<12} {r['mode']:<12} {r['dtype']:<8} "
              f"{r['colours_per_s'] / 1e6:>11.2f}  {r['path']}")  # fmt: skip
    for a in result["colour_api"]:
        print(f"{a['method']}: {a['speedup']:.0f}x colour-science's per-colour API")
    for name, seconds in result.get("build_s", {}).items():
        print(f"build {name}: {seconds:.1f} s")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()

"""Benchmark the settings: what each method, mode, sampler and ray count costs and gets.

The same measurement as ``specsource bench`` (:mod:`specsource.bench`): every setting of
the grid in its own process on the bundled scene (ColorChecker + saturated primaries),
with the baselines measured in the same run; writes the markdown report, the Pareto chart
and the JSON rows.  ``docs/settings.md`` was made with::

    python benchmarks/bench_settings.py -o docs/settings-bench.md --png docs/settings-pareto.png \\
        --json docs/settings-bench.json

Usage::

    python benchmarks/bench_settings.py --quick                 # the CI smoke run (< 2 min)
    python benchmarks/bench_settings.py --modes bands31,continuous --rays-per-pixel 10,100
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def _measure(args: argparse.Namespace) -> dict:
    """Run the bench with the command line's grid."""
    from specsource.bench.grid import QUICK, select_grid
    from specsource.bench.runner import run_bench

    settings = select_grid(
        quick=args.quick,
        methods=args.methods,
        modes=args.modes,
        samplers=args.samplers,
        rays_per_pixel=args.rays_per_pixel,
    )

    def progress(done: int, total: int, what: str) -> None:
        print(f"[{done}/{total}] {what}", file=sys.stderr, flush=True)

    return run_bench(
        settings,
        patch_px=args.patch_px or (QUICK["patch_px"] if args.quick else 25),
        suffix="." + args.format.lstrip("."),
        seed=args.seed,
        repeat=args.repeat,
        dispersion=not args.no_dispersion,
        baselines=not args.no_baselines,
        quick=args.quick,
        progress=progress,
    )


def main(argv: list[str] | None = None) -> int:
    from specsource.bench.chart import pareto_chart
    from specsource.bench.report import add_fronts, format_summary, markdown_report, to_json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the quick sub-grid on a small scene")
    parser.add_argument("--methods", help="comma-separated upsampling methods (default: all)")
    parser.add_argument("--modes", help="rgb3, bandsN, continuous (default: the full list)")
    parser.add_argument("--samplers", help="random, stratified (default: both)")
    parser.add_argument("--rays-per-pixel", help="comma-separated ray counts (default: 1,10,100)")
    parser.add_argument(
        "--patch-px", type=int, help="scene patch side, pixels (default 25; quick 4)"
    )
    parser.add_argument("--format", default="sdf", help="ray file format: sdf, npy, txt, ray")
    parser.add_argument(
        "--repeat", type=int, default=1, help="conversions per setting (fastest kept)"
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-dispersion", action="store_true", help="skip the prism pass")
    parser.add_argument(
        "--no-baselines", action="store_true", help="skip colour-science and the manual's job"
    )
    parser.add_argument("-o", "--output", type=Path, help="markdown report (default: print it)")
    parser.add_argument("--png", type=Path, help="Pareto chart")
    parser.add_argument("--json", type=Path, help="the whole report as JSON")
    parser.add_argument(
        "--from-json", type=Path, help="format a saved --json report again (no measuring)"
    )
    args = parser.parse_args(argv)

    if args.from_json:
        result = json.loads(args.from_json.read_text(encoding="utf-8"))
    else:
        result = _measure(args)
    add_fronts(result)
    chart = None
    if args.png:
        pareto_chart(result["rows"], args.png, title=format_summary(result))
        chart = os.path.relpath(args.png, args.output.parent) if args.output else str(args.png)
    report = markdown_report(result, chart=chart)
    if args.output:
        args.output.write_text(report, encoding="utf-8")
    else:
        print(report)
    if args.json:
        args.json.write_text(to_json(result) + "\n", encoding="utf-8")
    print(format_summary(result), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

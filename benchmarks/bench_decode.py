"""Benchmark decode + linearise against OpenImageIO's (or PyAV's) bare read of the same file.

The measurement is :func:`specsource.bench.decode_speed.benchmark_decoding`: it writes a 4K
8-bit PNG with an Adobe RGB ICC profile, a 4K half-float OpenEXR and a 1080p H.264 frame,
and times both paths in the same run (figures in docs/colour.md and docs/performance.md).
This script prints the table.

Usage::

    python benchmarks/bench_decode.py [DIR]
"""

from __future__ import annotations

import sys
import tempfile

from specsource.bench.decode_speed import benchmark_decoding


def main(argv: list[str]) -> None:
    """Print the table for files written to ``argv[0]`` (a temporary folder by default)."""
    with tempfile.TemporaryDirectory() as tmp:
        rows = benchmark_decoding(argv[0] if argv else tmp)
    print(f"{'file':<20} {'Mpx':>6} {'bare Mpx/s':>11} {'ours Mpx/s':>11} {'ours/bare time':>15}")
    for r in rows:
        print(f"{r['file']:<20} {r['megapixels']:>6} {r['bare_mpx_s']:>11} "
              f"{r['specsource_mpx_s']:>11} {r['ratio']:>15}")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])

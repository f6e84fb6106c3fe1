"""Benchmark decode + linearise against OpenImageIO's (or PyAV's) bare read of the same file.

A thin entry point for :mod:`specsource.imaging.benchmark`, which writes a 4K 8-bit PNG with an
Adobe RGB ICC profile, a 4K half-float OpenEXR and a 1080p H.264 frame, and times both paths
in the same run (figures in docs/colour.md and docs/performance.md).

Usage::

    python benchmarks/bench_decode.py [DIR]
"""

from __future__ import annotations

import sys

from specsource.imaging.benchmark import main

if __name__ == "__main__":
    main(sys.argv[1:])

#!/usr/bin/env python3
"""Build the Jakob & Hanika (2019) coefficient tables that specsource ships or caches.

The package ships one table: the sRGB emission slice (2-D, 256², float32,
about 2.2 MB compressed) in ``src/specsource/spectra/data/`` — the default
path (emission, sRGB) then needs no build.  Every other table (the sRGB 3-D
reflectance table, all tables of Rec.2020, ACEScg and Display P3) is built on
first use and cached in the user cache directory (``$SPECSOURCE_CACHE_DIR``);
``--cache`` builds them ahead of time.

Each file stores the hash of everything it was built from (algorithm,
colorimetry arrays, size, tolerances); specsource ignores a shipped or cached
table whose hash no longer matches, and ``tests/spectra`` fails if the shipped
one is stale.  Rerun this script after changing the solver or the colorimetry:

    python data/make_jakob_tables.py            # the shipped sRGB emission table
    python data/make_jakob_tables.py --cache    # also prebuild the cache
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from specsource.spectra import SPECTRAL_COLOURSPACES
    from specsource.spectra.jakob2019 import (
        build_jakob2019_table,
        jakob2019_table,
        packaged_table_path,
        save_table,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--cache", action="store_true", help="prebuild every cached table too")
    args = ap.parse_args(argv)

    t = time.perf_counter()
    table = build_jakob2019_table("sRGB", "emission", 256)
    path = packaged_table_path("sRGB", "emission", 256)
    save_table(table, path, dtype=np.float32)
    print(
        f"{path}: {path.stat().st_size / 1e6:.2f} MB, key {table.key}, worst node ΔE76 "
        f"{table.worst_residual:.2g}, {time.perf_counter() - t:.1f} s"
    )
    if args.cache:
        for cs in SPECTRAL_COLOURSPACES:
            for kind in ("reflectance", "emission"):
                t = time.perf_counter()
                tab = jakob2019_table(cs, kind)
                print(
                    f"{cs} {kind} {tab.size}: worst node ΔE76 {tab.worst_residual:.3g}, "
                    f"{time.perf_counter() - t:.1f} s"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())

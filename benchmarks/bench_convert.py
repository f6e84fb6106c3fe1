"""Benchmark ``convert`` on the manual's example (150 × 100 pixels, 150 rays per pixel).

Each case runs in a fresh Python process so that its peak resident memory is its own.
In the same run, two baselines are measured the same way:

* ``numpy-write``: NumPy writing as many bytes as the ray file has (``ndarray.tofile``),
  the floor for any writer of that file;
* ``import``: a process that only imports specsource, NumPy and OpenImageIO (the memory
  floor of every case).

Results are reported as rays/s and as the ratio of each case's time to the numpy-write
baseline of the same size, measured in the same run (this machine is shared and noisy:
compare ratios, not seconds).

Usage::

    python benchmarks/bench_convert.py                 # the two cases of the issue
    python benchmarks/bench_convert.py --large         # plus 1500 rays/pixel (28 M rays)
    python benchmarks/bench_convert.py --spectral      # plus 31 bands and continuous, every format
    python benchmarks/bench_convert.py --json out.json --repeat 3
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
IMAGE = REPO / "data" / "examples" / "colorchecker.png"
WIZARD = REPO / "data" / "examples" / "manual_example.toml"

_CONVERT = textwrap.dedent(
    """
    import json, resource, sys, time
    from specsource import convert
    from specsource.config import build_config, load_toml
    image, wizard, out, m, extra = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), json.loads(sys.argv[5])
    wiz = load_toml(wizard)
    if extra.get("mode") == "spectral":  # the wizard's three wavelengths and weights are rgb3's
        wiz = {k: v for k, v in wiz.items() if k not in ("wavelengths-nm", "weights")}
    cfg = build_config(wiz | {"rays-per-pixel": m} | extra)
    t = time.perf_counter()
    r = convert(image, out, cfg)
    dt = time.perf_counter() - t
    print(json.dumps({"seconds": dt, "n_rays": r.n_rays,
                      "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """
)

_NUMPY_WRITE = textwrap.dedent(
    """
    import json, os, resource, sys, time
    import numpy as np
    out, nbytes = sys.argv[1], int(sys.argv[2])
    data = np.ones(nbytes, np.uint8)
    t = time.perf_counter()
    with open(out, "wb") as f:
        data.tofile(f)
        f.flush()
        os.fsync(f.fileno())
    dt = time.perf_counter() - t
    print(json.dumps({"seconds": dt, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """
)

_IMPORT = textwrap.dedent(
    """
    import json, resource
    import numpy, OpenImageIO, specsource.source, specsource.formats  # noqa: F401
    print(json.dumps({"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """
)


def _run(code: str, *args: str) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        raise SystemExit(f"benchmark child failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def machine() -> str:
    """A one-line description of this machine (:func:`specsource.bench.machine.machine_line`)."""
    from specsource.bench.machine import describe_machine, machine_line

    return machine_line(describe_machine())


#: Spectral cases: the wizard's geometry, the mode switched to spectral.
SPECTRAL_31 = {"mode": "spectral", "bands": 31}
SPECTRAL_CONTINUOUS = {"mode": "spectral"}


_FORMATS = {
    ".sdf": "zemax",
    ".txt": "tracepro",
    ".npy": "npy",
    ".dat": "zemax-flux",
    ".tm25ray": "tm25",
    ".ray": "lighttools",
}


def _label(extra: dict) -> str:
    if extra.get("mode") != "spectral":
        return "rgb3"
    return f"{extra['bands']} bands" if "bands" in extra else "continuous"


def bench(cases: list[tuple[str, int, dict]], repeat: int) -> dict:
    """Run every case ``repeat`` times (best time kept) with its same-size numpy baseline."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="specsource-bench-") as tmp:
        floor = _run(_IMPORT)["peak_mb"]
        for suffix, m, extra in cases:
            out = Path(tmp) / f"rays{suffix}"
            best = None
            for _ in range(repeat):
                r = _run(_CONVERT, str(IMAGE), str(WIZARD), str(out), str(m), json.dumps(extra))
                if best is None or r["seconds"] < best["seconds"]:
                    best = r
            nbytes = out.stat().st_size
            out.unlink()
            base = min(
                (
                    _run(_NUMPY_WRITE, str(Path(tmp) / "base.bin"), str(nbytes))
                    for _ in range(repeat)
                ),
                key=lambda b: b["seconds"],
            )
            (Path(tmp) / "base.bin").unlink()
            (Path(tmp) / f"rays{suffix}.json").unlink(missing_ok=True)
            rows.append(
                {
                    "mode": _label(extra),
                    "format": _FORMATS[suffix],
                    "rays_per_pixel": m,
                    "n_rays": best["n_rays"],
                    "bytes": nbytes,
                    "seconds": best["seconds"],
                    "rays_per_s": best["n_rays"] / best["seconds"],
                    "peak_mb": best["peak_mb"],
                    "numpy_write_seconds": base["seconds"],
                    "ratio_to_numpy_write": best["seconds"] / base["seconds"],
                    "numpy_write_peak_mb": base["peak_mb"],
                }
            )
    return {"machine": machine(), "import_peak_mb": floor, "repeat": repeat, "rows": rows}


def markdown(result: dict) -> str:
    """The result as a markdown table."""
    lines = [
        f"Machine: {result['machine']}; best of {result['repeat']}; "
        f"import-only process peak {result['import_peak_mb']:.0f} MB.",
        "",
        "| mode | format | rays/pixel | rays | file MB | seconds | rays/s | × numpy write of same bytes "
        "| × rgb3 time (same format) | peak MB |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    rgb3 = {(r["format"], r["rays_per_pixel"]): r for r in result["rows"] if r["mode"] == "rgb3"}
    for r in result["rows"]:
        base = rgb3.get((r["format"], r["rays_per_pixel"]))
        vs = "—"
        if base is not None and r["mode"] != "rgb3":
            vs = f"{(r['seconds'] / r['n_rays']) / (base['seconds'] / base['n_rays']):.2f}"
        lines.append(
            f"| {r['mode']} | {r['format']} | {r['rays_per_pixel']} | {r['n_rays']:,} | {r['bytes'] / 1e6:.1f} | "
            f"{r['seconds']:.2f} | {r['rays_per_s'] / 1e6:.2f} M | {r['ratio_to_numpy_write']:.1f} | {vs} | "
            f"{r['peak_mb']:.0f} |"
        )
    lines.append("")
    lines.append(
        "× rgb3 time is per ray: the spectral case's seconds per ray over rgb3's, same format, same run."
    )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2, help="runs per case (best kept)")
    parser.add_argument(
        "--large",
        action="store_true",
        help="add 1500 rays/pixel to Zemax (about 28 M rays, 0.9 GB)",
    )
    parser.add_argument(
        "--spectral",
        action="store_true",
        help="add the spectral cases (31 bands, continuous) per format",
    )
    parser.add_argument("--json", type=Path, help="also write the results as JSON")
    args = parser.parse_args()
    cases: list[tuple[str, int, dict]] = [(".sdf", 150, {}), (".txt", 150, {})]
    if args.spectral:
        # The manual's example at 31 bands and continuous (the wizard's mean of 150 rays per lit pixel).
        for suffix in (".sdf", ".tm25ray", ".ray", ".npy", ".txt"):
            if suffix not in (".sdf", ".txt"):
                cases.append((suffix, 150, {}))
            cases.append((suffix, 150, SPECTRAL_31))
            cases.append((suffix, 150, SPECTRAL_CONTINUOUS))
    if args.large:
        cases.append((".sdf", 1500, {}))
        if args.spectral:
            cases.append((".sdf", 1500, SPECTRAL_CONTINUOUS))
    result = bench(cases, args.repeat)
    print(markdown(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

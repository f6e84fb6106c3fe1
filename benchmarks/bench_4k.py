"""Benchmark a 4K HDR frame: every stage of a conversion against a floor, with peak memory.

A synthetic 3840 × 2160 half-float OpenEXR (sky gradient, colour patches, lamps and a sun
up to 20,000 × the patches' white, per-pixel noise so that no two pixels are alike) is
written to a temporary folder, then each case runs in a fresh Python process (its peak
resident memory, ``ru_maxrss``, is its own):

* ``floor``: read the same EXR with OpenImageIO and apply one 3 × 3 matrix per pixel — what
  any per-pixel pipeline costs at least;
* ``dry-run``: ``specsource convert FRAME -o out.sdf --dry-run`` (spectral, defaults): the
  planning a user waits for before the first ray;
* ``spectral`` and ``rgb3``: a :class:`specsource.job.Job` run stage by stage to Zemax
  ``.sdf`` — decode, linearise, crop, upsample, allocate, generate, write — for each
  ``--rays`` (rgb3 takes the integer ``--rays-per-pixel`` closest to it: at least one ray per
  lit channel), with the estimate :meth:`Job.estimate` gives after planning (what ``convert``
  prints) against the real time.

Seconds are wall times (``process`` includes interpreter start-up and imports; the stage
columns are :attr:`Job.timings`, which include each stage's first-use imports).  The machine
is shared: compare ratios measured in the same run, not seconds across runs.

Usage::

    python benchmarks/bench_4k.py                        # 3840 × 2160, --rays 2000 20000000
    python benchmarks/bench_4k.py --quick                # 640 × 360, --rays 2000 200000 (CI smoke)
    python benchmarks/bench_4k.py --rays 2000 --no-rgb3  # just the planning-dominated case
    python benchmarks/bench_4k.py --json out.json --image my.exr
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

#: Aims of the issue ("Real image sizes"): dry-run ÷ floor, and peak memory at any ray count.
AIM_RATIO, GOAL_RATIO, AIM_PEAK_MB = 4.0, 2.0, 1536.0

STAGES = (
    "decode", "linearise", "region", "upsample", "allocate", "coefficients", "generate", "write",
)  # fmt: skip


def make_frame(path: Path, width: int, height: int, seed: int = 0) -> Path:
    """Write the synthetic HDR scene as a half-float OpenEXR.

    Parameters
    ----------
    path
        The ``.exr`` file.
    width, height
        Pixels.
    seed
        Of the per-pixel noise.

    Returns
    -------
    pathlib.Path
    """
    import numpy as np
    import OpenImageIO as oiio

    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    u, v = x / width, y / height
    img = np.empty((height, width, 3), np.float32)
    # sky: a blue-to-warm gradient, 0.05 .. 0.8
    img[..., 0] = 0.05 + 0.5 * v
    img[..., 1] = 0.1 + 0.4 * v
    img[..., 2] = 0.8 - 0.4 * v
    # a 6 × 4 grid of colour patches in the lower half (reflectances 0.03 .. 0.9)
    patches = rng.uniform(0.03, 0.9, (4, 6, 3)).astype(np.float32)
    lower = v > 0.5
    pi = np.clip(((v - 0.5) * 8).astype(int), 0, 3)
    pj = np.clip((u * 6).astype(int), 0, 5)
    img[lower] = patches[pi[lower], pj[lower]]
    # lamps: 12 discs at 50 .. 2000, and a sun at 20,000 (half floats reach 65,504)
    for _ in range(12):
        cx, cy, r = rng.uniform(0.05, 0.95), rng.uniform(0.05, 0.45), rng.uniform(0.005, 0.02)
        disc = (u - cx) ** 2 + ((v - cy) * height / width) ** 2 < r**2
        img[disc] = rng.uniform(50, 2000) * rng.uniform(0.6, 1.0, 3)
    sun = (u - 0.8) ** 2 + ((v - 0.12) * height / width) ** 2 < 0.01**2
    img[sun] = (20000.0, 19000.0, 17000.0)
    img *= rng.uniform(0.97, 1.03, img.shape).astype(np.float32)  # no two pixels alike
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise SystemExit(f"cannot write {path}: {oiio.geterror()}")
    spec = oiio.ImageSpec(width, height, 3, "half")
    spec.attribute("compression", "zip")
    out.open(str(path), spec)
    out.write_image(img)
    out.close()
    return path


_FLOOR = textwrap.dedent(
    """
    import json, resource, sys, time
    t0 = time.perf_counter()
    import numpy as np, OpenImageIO as oiio
    t1 = time.perf_counter()
    inp = oiio.ImageInput.open(sys.argv[1])
    px = inp.read_image(0, 0, 0, 3, "float")
    inp.close()
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]], np.float32)
    xyz = px.reshape(-1, 3) @ m.T
    t2 = time.perf_counter()
    print(json.dumps({"work_s": t2 - t1, "import_s": t1 - t0, "checksum": float(xyz[:, 1].sum()),
                      "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """
)

_DRY_RUN = textwrap.dedent(
    """
    import atexit, json, resource, sys, time
    t0 = time.perf_counter()
    def report():  # the program ends in main(), as `specsource` does; its atexit handlers run
        print()
        print(json.dumps({"in_process_s": time.perf_counter() - t0,
                          "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}),
              flush=True)
    atexit.register(report)
    from specsource.cli.main import main
    sys.argv = ["specsource", *sys.argv[1:]]
    main()
    """
)

_RGB3_SIZE = textwrap.dedent(
    """
    import json, sys, warnings
    from specsource.imaging import read_image
    from specsource.sampling.rgb3 import rays_per_channel
    warnings.simplefilter("ignore")
    code = read_image(sys.argv[1]).code_values_8bit()
    out = {}
    for target in json.loads(sys.argv[2]):
        lo, hi = 1, 1
        n = lambda m: int(rays_per_channel(code, m).sum())
        while n(hi) < target and hi < 1 << 16:
            lo, hi = hi, hi * 2
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if n(mid) < target else (lo, mid)
        out[str(target)] = min((lo, hi), key=lambda m: abs(n(m) - target))
    print(json.dumps(out))
    """
)

_STAGED = textwrap.dedent(
    """
    import json, resource, sys, time, warnings
    from pathlib import Path
    from specsource._hugepages import prefer_base_pages
    prefer_base_pages()  # as the command line does, before NumPy is imported
    from specsource.job import Job
    warnings.simplefilter("ignore")
    image, out, options = sys.argv[1], Path(sys.argv[2]), json.loads(sys.argv[3])
    peaks = {}
    def on_stage(stage, done, total):
        if done >= total and stage != "write":
            peaks[stage] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    job = Job(image, on_stage=on_stage, **options)
    fmt = job.output_format(out)
    plan = job.estimate(fmt, out)   # runs the planning stages, as convert() does
    planned = time.perf_counter() - t0
    result = job.write(out)
    real = time.perf_counter() - t0
    size = out.stat().st_size
    out.unlink()
    if result.sidecar is not None:
        result.sidecar.unlink(missing_ok=True)
    print(json.dumps({"timings": job.timings, "n_rays": result.n_rays, "kind": job.kind,
                      "estimate_s": plan.estimated_seconds(), "planned_s": planned, "real_s": real,
                      "estimate_bytes": plan.estimated_bytes, "bytes": size, "stage_peak_mb": peaks,
                      "pixels": job.image.width * job.image.height,
                      "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """
)


def _child(
    code: str, *args: str, timeout: float | None = None, env: dict[str, str] | None = None
) -> tuple[dict[str, Any], float, str]:
    """Run ``code`` in a fresh interpreter: its last stdout line as JSON, wall seconds, stdout.

    The child may write byte-code caches (``PYTHONDONTWRITEBYTECODE`` is dropped): an
    installed package has them, and compiling specsource's sources on every start is not
    what a user waits for.  ``env`` adds variables.
    """
    child_env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    t = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,
        env=child_env | (env or {}),
    )
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"benchmark child failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    lines = proc.stdout.strip().splitlines()
    data = json.loads(lines[-1]) | {"code": proc.returncode}
    return data, wall, "\n".join(lines[:-1])


def run(
    image: Path,
    rays: list[int],
    work: Path,
    *,
    rgb3: bool = True,
    floor_repeat: int = 3,
    log: Any = None,
) -> dict[str, Any]:
    """Measure every case on ``image``; the results as a JSON-able dict.

    Parameters
    ----------
    image
        An EXR (from :func:`make_frame`).
    rays
        Ray counts of the staged cases.
    work
        Folder for the ray files (deleted as they are measured).
    rgb3
        Also the rgb3 cases.
    floor_repeat
        Runs of the floor (per page setting) and of the dry run; the best of each is kept,
        as the machine is shared.
    log
        Called with a line of progress, or None.
    """

    def say(text: str) -> None:
        if log is not None:
            log(text)

    say(
        f"floor: read the EXR + one 3x3 matrix per pixel (best of {floor_repeat} with NumPy's "
        "huge pages and as many with base pages, as the command line asks)"
    )
    floors = [
        _child(_FLOOR, str(image), env={"NUMPY_MADVISE_HUGEPAGE": pages})
        for _ in range(max(1, floor_repeat))
        for pages in ("1", "0")
    ]
    floor, floor_wall, _ = min(floors, key=lambda f: f[1])
    say(f"  {floor_wall:.2f} s")
    say(f"convert --dry-run (best of {floor_repeat}, as the floor)")
    dry, dry_wall, dry_out = min(
        (
            _child(
                _DRY_RUN, "convert", str(image), "-o", str(work / "dry.sdf"), "--dry-run", "--json"
            )
            for _ in range(max(1, floor_repeat))
        ),
        key=lambda d: d[1],
    )
    report = json.loads(dry_out) if dry_out.strip() else {}
    say(f"  {dry_wall:.2f} s")
    cases: list[tuple[str, dict[str, Any]]] = [
        (f"spectral --rays {n}", {"rays": n, "seed": 1}) for n in rays
    ]
    if rgb3:
        sizes, _, _ = _child(_RGB3_SIZE, str(image), json.dumps(rays))
        seen: set[int] = set()
        for n in rays:
            m = int(sizes[str(n)])
            if m not in seen:
                seen.add(m)
                cases.append(
                    (f"rgb3 --rays-per-pixel {m}", {"mode": "rgb3", "rays_per_pixel": m, "seed": 1})
                )
    rows = []
    for label, options in cases:
        say(f"{label} -> .sdf")
        r, wall, _ = _child(_STAGED, str(image), str(work / "rays.sdf"), json.dumps(options))
        r |= {"case": label, "process_s": wall}
        say(
            f"  {r['n_rays']} rays, {wall:.1f} s, estimate {r['estimate_s']:.1f} s, peak {r['peak_mb']:.0f} MB"
        )
        rows.append(r)
    from specsource.bench.machine import describe_machine, machine_line

    return {
        "machine": machine_line(describe_machine()),
        "image": {"path": str(image), "bytes": image.stat().st_size},
        "floor": floor | {"process_s": floor_wall, "repeat": len(floors)},
        "dry_run": dry
        | {
            "process_s": dry_wall,
            "repeat": max(1, floor_repeat),
            "estimated_seconds": report.get("estimated_seconds"),
            "n_rays": report.get("n_rays"),
        },
        "rows": rows,
    }


def markdown(res: dict[str, Any], width: int, height: int) -> str:
    """The results as markdown tables."""
    fl, dr = res["floor"], res["dry_run"]
    ratio = dr["process_s"] / fl["process_s"]
    work_ratio = dr["in_process_s"] / fl["work_s"]
    lines = [
        f"{width} × {height} half-float EXR ({res['image']['bytes'] / 1e6:.1f} MB); {res['machine']}",
        "",
        "| | process s | in-process s | peak MB |",
        "|---|---:|---:|---:|",
        f"| floor: OpenImageIO read + 3 × 3 matrix (best of {fl.get('repeat', 1)}) | {fl['process_s']:.2f} | {fl['work_s']:.2f} | {fl['peak_mb']:.0f} |",
        f"| `convert --dry-run` (spectral, defaults: {dr['n_rays']} rays; best of {dr.get('repeat', 1)}) | {dr['process_s']:.2f} | "
        f"{dr['in_process_s']:.2f} | {dr['peak_mb']:.0f} |",
        f"| **dry-run ÷ floor** | **{ratio:.1f} ×** | {work_ratio:.1f} × | |",
        "",
        f"The dry run's estimate for writing its {dr['n_rays']:,} rays: "
        f"{dr['estimated_seconds'] or float('nan'):.0f} s.",
        "",
        "| case → `.sdf` | rays | " + " | ".join(STAGES) + " | total s | estimate s | est ÷ real "
        "| file MB | est MB | peak MB |",
        "|---|---:|" + "---:|" * len(STAGES) + "---:|---:|---:|---:|---:|---:|",
    ]
    for r in res["rows"]:
        t = r["timings"]
        cells = [f"{t[s]:.2f}" if s in t else "—" for s in STAGES]
        lines.append(
            f"| {r['case']} | {r['n_rays']:,} | " + " | ".join(cells) + f" | {r['real_s']:.1f} | "
            f"{r['estimate_s']:.1f} | {r['estimate_s'] / r['real_s']:.2f} | {r['bytes'] / 1e6:.1f} | "
            f"{r['estimate_bytes'] / 1e6:.1f} | {r['peak_mb']:.0f} |"
        )
    peak = max([dr["peak_mb"], *(r["peak_mb"] for r in res["rows"])])
    est = [r["estimate_s"] / r["real_s"] for r in res["rows"]]
    lines += [
        "",
        f"- dry-run ÷ floor {ratio:.1f} ×: aim ≤ {AIM_RATIO:g} × {'met' if ratio <= AIM_RATIO else '**not met**'}, "
        f"goal ≤ {GOAL_RATIO:g} × {'met' if ratio <= GOAL_RATIO else '**not met**'}",
        f"- peak memory {peak:.0f} MB: aim ≤ {AIM_PEAK_MB:g} MB "
        f"{'met' if peak <= AIM_PEAK_MB else '**not met**'}",
        f"- estimate ÷ real {min(est):.2f} – {max(est):.2f}: aim within 2 × "
        f"{'met' if all(0.5 <= e <= 2 for e in est) else '**not met**'}",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="640 × 360 and --rays 2000 200000 (a smoke test)"
    )
    ap.add_argument("--rays", type=int, nargs="+", help="ray counts of the staged cases")
    ap.add_argument(
        "--size", type=int, nargs=2, metavar=("W", "H"), help="frame size (default 3840 2160)"
    )
    ap.add_argument("--image", type=Path, help="use this EXR instead of the synthetic frame")
    ap.add_argument("--no-rgb3", action="store_true", help="skip the rgb3 cases")
    ap.add_argument("--json", type=Path, help="also write the results as JSON")
    ap.add_argument(
        "--floor-repeat",
        type=int,
        default=3,
        help="runs of the floor (per page setting) and of the dry run, best kept (default 3)",
    )
    args = ap.parse_args(argv)
    width, height = args.size or ((640, 360) if args.quick else (3840, 2160))
    rays = args.rays or ([2000, 200_000] if args.quick else [2000, 20_000_000])

    def log(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory(prefix="specsource-4k-") as tmp:
        work = Path(tmp)
        image = args.image
        if image is None:
            log(f"writing a {width} x {height} half-float EXR")
            image = make_frame(work / "frame.exr", width, height)
        else:
            import OpenImageIO as oiio

            inp = oiio.ImageInput.open(str(image))
            if inp is None:
                raise SystemExit(f"cannot read {image}: {oiio.geterror()}")
            width, height = inp.spec().width, inp.spec().height
            inp.close()
        res = run(image, rays, work, rgb3=not args.no_rgb3, floor_repeat=args.floor_repeat, log=log)
    res["size"] = [width, height]
    if args.json is not None:
        args.json.write_text(json.dumps(res, indent=1))
    print(markdown(res, width, height))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Run the bench: every setting in its own process, the baselines, the prism, and the rows.

:func:`run_bench` is what ``specsource bench`` and ``benchmarks/bench_settings.py`` call.
Each setting runs in a fresh Python process (:mod:`specsource.bench.case`), one after the
other, so that its peak memory is its own and timings do not compete.  Around them, in
the same run: the import-only memory floor, the speed baseline (the default conversion,
measured before and after the grid; the faster is kept), colour-science's per-colour
upsampling API and the manual's own job (:mod:`specsource.bench.baselines`), and the prism
pass (:mod:`specsource.bench.dispersion`, in this process).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from specsource.errors import OptionError, SpecsourceError

__all__ = ["ROW_FIELDS", "SUFFIXES", "run_bench"]

#: The fields every JSON row has (more follow them, see :mod:`specsource.bench.report`).
ROW_FIELDS = (
    "method",
    "mode",
    "bands",
    "sampler",
    "rays_per_pixel",
    "seconds",
    "rays_per_s",
    "peak_mb",
    "de2000_mean",
    "de2000_p95",
    "psnr_db",
    "spectral_rmse",
)

#: Ray file formats the bench can write and read back (suffix → name).
SUFFIXES = {".sdf": "Zemax OpticStudio", ".npy": "native", ".txt": "TracePro", ".ray": "LightTools"}

Progress = Callable[[int, int, str], None]


#: Longest a case or baseline process may run, seconds.
CHILD_TIMEOUT_S = 1800.0


def _child(args: list[str], what: str, timeout_s: float = CHILD_TIMEOUT_S) -> dict[str, Any]:
    try:
        proc = subprocess.run(
            [sys.executable, *args],
            capture_output=True,
            text=True,
            check=False,
            timeout=timeout_s,
        )
    except subprocess.TimeoutExpired:
        raise SpecsourceError(f"bench: {what} did not finish in {timeout_s:.0f} s") from None
    if proc.returncode != 0:
        tail = " | ".join(proc.stderr.strip().splitlines()[-3:])
        raise SpecsourceError(f"bench: {what} failed (exit {proc.returncode}): {tail}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _case(
    setting: Any, spec: dict[str, Any], work: Path, accuracy: bool = True, isolate: bool = True
) -> dict[str, Any]:
    if not isolate:
        from specsource.bench.case import run_case

        row = run_case({**spec, "setting": setting.to_dict(), "accuracy": accuracy})
        row["peak_mb"] = None  # the high-water mark of this whole process: not the setting's
        return row
    path = work / f"case-{setting.key}.json"
    path.write_text(json.dumps({**spec, "setting": setting.to_dict(), "accuracy": accuracy}))
    try:
        return _child(["-m", "specsource.bench.case", str(path)], f"setting {setting.label}")
    finally:
        path.unlink(missing_ok=True)


def _row(setting: Any, measured: dict[str, Any]) -> dict[str, Any]:
    from specsource.bench.spectral_error import colorchecker_rmse

    row: dict[str, Any] = {
        "method": setting.method,
        "mode": setting.mode,
        "bands": setting.bands,
        "sampler": setting.sampler,
        "rays_per_pixel": setting.rays_per_pixel,
        "seconds": measured["seconds"],
        "rays_per_s": measured["rays_per_s"],
        "peak_mb": measured["peak_mb"],
        "de2000_mean": measured.get("de2000_mean"),
        "de2000_p95": measured.get("de2000_p95"),
        "psnr_db": measured.get("psnr_db"),
        "spectral_rmse": colorchecker_rmse(
            setting.method, setting.bands, rgb3=setting.mode == "rgb3"
        ),
        "key": setting.key,
        "mode_label": setting.mode_label,
        "continuous": setting.continuous,
        "interpretation": setting.interpretation,
    }
    row.update({k: v for k, v in measured.items() if k not in row})
    return row


def run_bench(
    settings: Sequence[Any],
    *,
    patch_px: int = 25,
    suffix: str = ".sdf",
    seed: int = 1,
    repeat: int = 1,
    dispersion: bool = True,
    baselines: bool = True,
    quick: bool = False,
    isolate: bool = True,
    work_dir: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Measure every setting and the baselines; return the report as a JSON-friendly dict.

    Parameters
    ----------
    settings
        :class:`~specsource.bench.grid.Setting` objects (see :mod:`specsource.bench.grid`).
    patch_px
        Side of a scene patch, pixels (the scene is 6 × 5 patches).
    suffix
        Ray file format of the conversions (a key of :data:`SUFFIXES`).
    seed
        Seed of every conversion.
    repeat
        Conversions per setting; the fastest is kept.
    dispersion
        Also score every setting through the F2 prism (needs optiland; skipped without).
    baselines
        Also measure colour-science's per-colour API and the manual's own job.
    quick
        Smaller baselines (fewer colours for colour-science's API).
    isolate
        Each setting in its own process (default).  False runs them in this process:
        faster for a few settings, but ``peak_mb`` is then unknown (None), and so is the
        import-only floor.
    work_dir
        Where the temporary files go (default: the system's temporary directory).
    progress
        Called with ``(done, total, what)`` after each step.

    Returns
    -------
    dict
        ``rows`` (one per setting, :data:`ROW_FIELDS` first), ``baseline``,
        ``import_peak_mb``, ``colour_api``, ``manual``, ``dispersion``, ``scene``,
        ``machine``, ``seconds``... (:mod:`specsource.bench.report` formats it).

    Raises
    ------
    OptionError
        Bad format, patch size or repeat count.
    SpecsourceError
        A case failed.
    """
    from specsource._version import __version__
    from specsource.bench.grid import BASELINE
    from specsource.bench.machine import describe_machine
    from specsource.bench.scene import GEOMETRY_OPTIONS, SLIT_SIZE_PX, write_scene

    if suffix not in SUFFIXES:
        raise OptionError(
            "--format", f"expected one of {', '.join(s[1:] for s in SUFFIXES)}, got {suffix[1:]!r}"
        )
    if patch_px < 1:
        raise OptionError("--patch-px", f"expected a positive number of pixels, got {patch_px}")
    if repeat < 1:
        raise OptionError("--repeat", f"expected a positive number, got {repeat}")
    if not settings:
        raise OptionError("--modes", "no settings to measure")
    if work_dir is not None and not Path(work_dir).is_dir():
        raise OptionError("--work-dir", f"{work_dir}: not a directory")
    start = time.perf_counter()
    machine = describe_machine()
    # import floor, the speed baseline twice, the settings, two baselines, the prism pass
    steps = 3 + len(settings) + (2 if baselines else 0) + (len(settings) if dispersion else 0)
    done = 0

    def step(what: str) -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, steps, what)

    with tempfile.TemporaryDirectory(prefix="specsource-bench-", dir=work_dir) as tmp:
        work = Path(tmp)
        image = write_scene(work, patch_px)
        spec = {
            "image": str(image),
            "work_dir": str(work),
            "suffix": suffix,
            "seed": seed,
            "repeat": repeat,
            "geometry": GEOMETRY_OPTIONS,
            "patch_px": patch_px,
        }
        floor = (
            _child(["-m", "specsource.bench.baselines", "import"], "the import baseline")
            if isolate
            else {"peak_mb": None}
        )
        step("import baseline")
        first = _case(BASELINE, spec, work, accuracy=False, isolate=isolate)
        step("speed baseline")
        rows = []
        for s in settings:
            rows.append(_row(s, _case(s, spec, work, isolate=isolate)))
            step(s.label)
        last = _case(BASELINE, spec, work, accuracy=False, isolate=isolate)
        step("speed baseline (again)")
        colour_api = manual = None
        if baselines:
            from specsource.bench import baselines as base

            n, m = (1 << 14, 50) if quick else (1 << 18, 300)
            colour_api = (
                _child(
                    ["-m", "specsource.bench.baselines", "colour-api", str(n), str(m)],
                    "the colour-science baseline",
                )
                if isolate
                else base.colour_api(n, m)
            )
            step("colour-science baseline")
            manual = (
                _child(
                    ["-m", "specsource.bench.baselines", "manual", str(work)], "the manual's job"
                )
                if isolate
                else base.manual_example(str(work))
            )
            if not isolate:
                manual["peak_mb"] = None
            step("manual's job")
        disp_info: dict[str, Any] = {"available": False, "reason": "--no-dispersion"}
        if dispersion:
            from specsource.bench.dispersion import dispersion_errors

            def disp_progress(k: int, n: int) -> None:
                step(f"prism {settings[k - 1].label}")

            errors, disp_info = dispersion_errors(
                settings, work / "prism", seed=seed, progress=disp_progress
            )
            for s, row in zip(settings, rows, strict=True):
                row["dispersion_error"] = errors.get(s.key)
            if not disp_info.get("available"):
                for _ in settings:
                    step("prism (skipped)")
    base_s = min(first["seconds"], last["seconds"])
    for row in rows:
        row["time_ratio"] = row["seconds"] / base_s if base_s > 0 else None
        row.setdefault("dispersion_error", None)
    ny, nx = 5 * patch_px, 6 * patch_px
    return {
        "specsource": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine,
        "quick": quick,
        "isolated": isolate,
        "seed": seed,
        "repeat": repeat,
        "format": suffix[1:],
        "scene": {
            "patch_px": patch_px,
            "width_px": nx,
            "height_px": ny,
            "pixels": nx * ny,
            "geometry": GEOMETRY_OPTIONS,
            "slit_px": list(SLIT_SIZE_PX),
        },
        "baseline": {
            "setting": BASELINE.key,
            "seconds": base_s,
            "seconds_before": first["seconds"],
            "seconds_after": last["seconds"],
            "n_rays": first["n_rays"],
            "rays_per_s": first["n_rays"] / base_s if base_s > 0 else None,
            "peak_mb": first["peak_mb"],
        },
        "import_peak_mb": floor["peak_mb"],
        "colour_api": colour_api,
        "manual": manual,
        "dispersion": disp_info,
        "fields": list(ROW_FIELDS),
        "rows": rows,
        "seconds": time.perf_counter() - start,
    }

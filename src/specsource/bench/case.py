"""One setting, measured in its own process: costs, then the round trip's accuracy.

Run as ``python -m specsource.bench.case SPEC.json``; prints one JSON object (a partial
row).  Its own process, so that its peak resident memory is its own (as in
``benchmarks/bench_convert.py``).  In order:

1. **warm-up** — the same conversion of a 2 × 2 crop, so that imports (colour-science,
   about 2 s), upsampling tables and caches are loaded before any timing;
2. **convert** — :func:`specsource.convert` of the scene (best of ``repeat``): ``seconds``,
   ``rays_per_s``, ``file_mb``; ``peak_mb`` is the process's peak resident memory
   right after (imports included: compare with the import-only baseline);
3. **stages** — the same job run as a :class:`specsource.job.Job`, whose stages time
   themselves: ``decode_s`` (``job.image``), ``upsample_s`` (``job.linear``, ``job.region``,
   ``job.model`` and ``job.allocation``: linearisation, upsampling, pixel power, ray budget,
   bands; in rgb3 the manual's count rule), ``generate_s`` (time spent inside the ray
   generator) and ``write_s`` (the file-order shuffle and the writer);
4. **accuracy** — the converted file rendered through the ideal lens on the source grid
   (:func:`specsource.preview.render`) and compared with the references of
   :mod:`specsource.bench.reference`.
"""

from __future__ import annotations

import json
import math
import resource
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["accuracy", "run_case", "staged_run"]


def _config(setting: Any, geometry: dict[str, Any], seed: int, **extra: Any) -> Any:
    from specsource.config import build_config

    return build_config({**geometry, **setting.convert_options(), "seed": seed, **extra})


def staged_run(
    setting: Any, image: Path, out: Path, *, seed: int, geometry: dict[str, Any]
) -> tuple[dict[str, float], Any, Any]:
    """The conversion as a :class:`specsource.job.Job`, timed by stage.

    Returns
    -------
    stages : dict
        ``decode_s``, ``upsample_s``, ``generate_s``, ``write_s``.
    plan
        The rgb3 or spectral plan (the spectral one holds the per-pixel model).
    image
        The decoded :class:`~specsource.imaging.image.Image`.
    """
    from specsource.job import Job

    cfg = _config(setting, geometry, seed)
    job = Job(image, cfg)
    job.allocation  # noqa: B018 - the planning stages, timed by the job
    written = job.write(out)
    if written.sidecar is not None:  # the timed copy needs no provenance record
        written.sidecar.unlink(missing_ok=True)
    t = job.timings
    stages = {
        "decode_s": t["decode"],
        "upsample_s": t.get("linearise", 0.0)
        + t["region"]
        + t.get("upsample", 0.0)
        + t["allocate"]
        + t.get("coefficients", 0.0),
        "generate_s": t["generate"],
        "write_s": t["write"],
    }
    plan = job.allocation
    img = job.image
    return stages, plan, img


def accuracy(
    rayfile: Path,
    setting: Any,
    plan: Any,
    img: Any,
    *,
    seed: int,
    geometry: dict[str, Any],
    patch_px: int | None = None,
) -> dict[str, Any]:
    """Render ``rayfile`` through the ideal lens on the source grid and measure its errors.

    Returns
    -------
    dict
        ``de2000_mean``, ``de2000_p95`` (against the mode's reference: the true colour in
        spectral mode, the manual's three-line colour in rgb3), ``de2000_true_mean``,
        ``de2000_true_p95`` (against the true colour), ``de2000_limit_mean`` (the
        infinite-ray limit against the true colour: the setting's bias), ``psnr_db``
        (against the limit, peak = the white's ``Y``), ``render_s``; with ``patch_px``
        also ``de2000_patch_mean`` and ``de2000_patch_max`` (each patch's mean colour
        against its true colour).
    """
    from specsource.bench import metrics, reference
    from specsource.errors import SpecsourceError
    from specsource.preview import render

    cfg = _config(setting, geometry, seed)
    code = img.code_values_8bit()
    ny, nx = code.shape[:2]
    scene = cfg.scene.resolve(nx, ny)
    result = render(rayfile, "ideal", grid="source")
    if result.xyz.shape[:2] != (ny, nx):
        raise SpecsourceError(
            f"{rayfile}: render grid {result.xyz.shape[:2]} is not the source grid {(ny, nx)}"
        )
    f = reference.mean_projected_solid_angle(scene, cfg.target, nx, ny)
    truth = reference.true_colour(code)
    d65 = reference.white_xyz()
    lab_true = metrics.xyz_to_lab(truth, d65)
    if setting.mode == "rgb3":
        limit, white3, white_y = reference.rgb3_colour(code, cfg.rgb3)
        got = reference.render_colour(
            result.xyz, result.grid.pixel_area_m2, f, rgb3_white_y=white_y
        )
        de_ref = metrics.ciede2000(
            metrics.xyz_to_lab(got, white3), metrics.xyz_to_lab(limit, white3)
        )
    else:
        limit = reference.spectral_limit(plan)
        got = reference.render_colour(
            result.xyz,
            result.grid.pixel_area_m2,
            f,
            scene_pixel_area_m2=scene.pixel_area_mm2(nx, ny) * 1e-6,
            radiance_scale=float(plan.model.radiance_scale),
        )
        de_ref = None
    lit = truth[..., 1] > 0
    de_true = metrics.ciede2000(metrics.xyz_to_lab(got, d65), lab_true)[lit]
    de_ref = de_true if de_ref is None else de_ref[lit]
    de_limit = metrics.ciede2000(metrics.xyz_to_lab(limit, d65), lab_true)[lit]
    mean, p95 = metrics.summary(de_ref)
    tmean, tp95 = metrics.summary(de_true)
    psnr = metrics.psnr_db(got[lit], limit[lit])
    out: dict[str, Any] = {
        "de2000_mean": mean,
        "de2000_p95": p95,
        "de2000_true_mean": tmean,
        "de2000_true_p95": tp95,
        "de2000_limit_mean": metrics.summary(de_limit)[0],
        "psnr_db": psnr if math.isfinite(psnr) else None,
        "render_s": result.seconds,
    }
    if patch_px:
        p = int(patch_px)
        shape = (ny // p, p, nx // p, p, 3)
        mean_got = got[: shape[0] * p, : shape[2] * p].reshape(shape).mean(axis=(1, 3))
        mean_true = truth[: shape[0] * p, : shape[2] * p].reshape(shape).mean(axis=(1, 3))
        de_patch = metrics.ciede2000(
            metrics.xyz_to_lab(mean_got, d65), metrics.xyz_to_lab(mean_true, d65)
        )
        out["de2000_patch_mean"] = float(np.mean(de_patch))
        out["de2000_patch_max"] = float(np.max(de_patch))
    if setting.mode == "spectral" and plan.bands is not None:
        out["inexact_pixels"] = int(sum(m.unmatched for m in plan.match))
    return out


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_case(spec: dict[str, Any]) -> dict[str, Any]:
    """Measure one setting (see the module docstring).

    Parameters
    ----------
    spec
        ``setting`` (a :meth:`Setting.to_dict`), ``image``, ``work_dir``, ``suffix``
        (ray file suffix), ``seed``, ``repeat``, ``geometry`` (convert options),
        ``patch_px`` (the scene's patch size, for the per-patch colour) and ``accuracy``
        (False: costs only).
    """
    from specsource import convert
    from specsource.bench.grid import Setting

    setting = Setting.from_dict(spec["setting"])
    image = Path(spec["image"])
    work = Path(spec["work_dir"])
    suffix = spec.get("suffix", ".sdf")
    seed = int(spec.get("seed", 1))
    geometry = dict(spec["geometry"])
    options = {**geometry, **setting.convert_options(), "seed": seed}

    convert(image, work / f"warm-up{suffix}", crop="0,0,2,2", **options)
    out = work / f"{setting.key}{suffix}"
    seconds = math.inf
    n_rays = 0
    for _ in range(max(1, int(spec.get("repeat", 1)))):
        t = time.perf_counter()
        result = convert(image, out, **options)
        seconds = min(seconds, time.perf_counter() - t)
        n_rays = result.n_rays
    row: dict[str, Any] = {
        "n_rays": n_rays,
        "seconds": seconds,
        "rays_per_s": n_rays / seconds if seconds > 0 else None,
        "peak_mb": _peak_mb(),
        "file_mb": out.stat().st_size / 1e6,
    }
    staged = work / f"{setting.key}-staged{suffix}"
    stages, plan, img = staged_run(setting, image, staged, seed=seed, geometry=geometry)
    staged.unlink(missing_ok=True)
    row.update(stages)
    if spec.get("accuracy", True):
        row.update(
            accuracy(
                out,
                setting,
                plan,
                img,
                seed=seed,
                geometry=geometry,
                patch_px=spec.get("patch_px"),
            )
        )
    for p in (out, work / f"warm-up{suffix}"):
        p.unlink(missing_ok=True)
        p.with_name(p.name + ".json").unlink(missing_ok=True)  # its sidecar
    return row


def main(argv: list[str] | None = None) -> None:
    """``python -m specsource.bench.case SPEC.json``: print the row as one JSON line."""
    args = sys.argv[1:] if argv is None else argv
    spec = json.loads(Path(args[0]).read_text(encoding="utf-8"))
    row = run_case(spec)
    sys.stdout.write(json.dumps(row, allow_nan=False) + "\n")


if __name__ == "__main__":
    main()

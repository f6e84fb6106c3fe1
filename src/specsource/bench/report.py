"""The bench's outputs: JSON rows, the Pareto fronts and the markdown report.

Every row has :data:`~specsource.bench.runner.ROW_FIELDS` first, then the extras below;
:data:`DEFINITIONS` says precisely what each one measures (the report prints it).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

__all__ = [
    "DEFINITIONS",
    "FRONTS",
    "add_fronts",
    "format_summary",
    "markdown_report",
    "sort_rows",
    "to_json",
]

#: What each row field means.
DEFINITIONS: dict[str, str] = {
    "method": "upsampling method (null in rgb3); otsu2018 runs in the reflectance interpretation under D65, the others in emission",
    "mode": "rgb3 (the manual's three lines 611/549/464 nm, flux proportional to code value) or spectral",
    "bands": "--bands N, or null (continuous spectrum, or rgb3)",
    "sampler": "stratified (Latin hypercube per pixel) or random (independent; rgb3 is always random)",
    "rays_per_pixel": "--rays-per-pixel: in rgb3 the manual's maximum per pixel and channel, in spectral mode the mean over lit pixels",
    "seconds": "wall time of specsource.convert() on the scene, imports and tables loaded (a warm-up conversion of a 2 x 2 crop first); best of --repeat",
    "rays_per_s": "rays written / seconds",
    "peak_mb": "peak resident memory of the case's own process (MB, 2^20 bytes) right after the conversion; includes the imports (see the import-only floor)",
    "de2000_mean": "mean CIEDE2000 over the pixels of the ideal-lens round trip (grid = the source grid) against the mode's reference: spectral, the true colour (the pixel's expected XYZ); rgb3, the colour the manual's three lines make of it (sum over channels of w_c L(C_c) xyz-bar(lambda_c), its own white = L* 100), so that it measures the sampling alone",
    "de2000_p95": "95th percentile of the same",
    "psnr_db": "10 log10(1 / MSE) of the round trip's XYZ (white Y = 1) against the setting's infinite-ray limit, all pixels and components: the sampling noise (null in JSON when the render equals the limit exactly)",
    "spectral_rmse": "mean over the 24 ColorChecker patches of the RMSE (380-780 nm, 5 nm) between the spectrum the rays carry (reflectance interpretation; N bands: the band averages) and colour-science's measured reflectance (ColorChecker N Ohta); null for rgb3",
    "key": "setting identifier",
    "mode_label": "rgb3, bandsN or continuous",
    "continuous": "a continuous spectrum (every ray its own wavelength)",
    "interpretation": "emission or reflectance (null in rgb3)",
    "n_rays": "rays written",
    "file_mb": "ray file size, MB (10^6 bytes)",
    "decode_s": "stage time: read_image (decode the PNG)",
    "upsample_s": "stage time: linearise, crop, upsample and allocate (pixel power, ray budget, bands); rgb3: the manual's count rule",
    "generate_s": "stage time: inside the ray generator (points, directions, wavelengths, fluxes)",
    "write_s": "stage time: the file-order shuffle and the writer",
    "time_ratio": "seconds / the default conversion's seconds (jakob2019, continuous, stratified, 10 rays per pixel) measured in the same run, before and after the grid (the faster kept)",
    "de2000_true_mean": "mean CIEDE2000 of the round trip against the true colour (the sRGB-decoded code values' XYZ, D65 white): the user's question; equal to de2000_mean in spectral mode",
    "de2000_true_p95": "95th percentile of the same",
    "de2000_limit_mean": "mean CIEDE2000 of the setting's infinite-ray limit against the true colour: its bias (what more rays cannot fix)",
    "de2000_patch_mean": "mean CIEDE2000 over the 30 patches of each patch's mean round-trip colour against its true colour (what a measurement over a patch sees)",
    "de2000_patch_max": "the worst patch of the same",
    "inexact_pixels": "band mode: pixels whose rays could not be matched to their exact XYZ (too few rays for the bands their colour needs) and kept unbiased but inexact weights",
    "render_s": "time of the ideal-lens render (not part of the cost)",
    "dispersion_error": "misplaced fraction of a white slit through the F2 prism: 1/2 sum |p_k - r_k| over 80 bins of 5 nm of the reference continuous spectrum (jakob2019, stratified, 2000 rays per pixel; bins cut at the heights where 380, 385 ... 780 nm land) plus the light outside them",
}

#: Pareto fronts reported: (error field, title); cost = time_ratio.
FRONTS: tuple[tuple[str, str], ...] = (
    ("de2000_true_mean", "colour (mean CIEDE2000 against the true colour)"),
    ("de2000_patch_mean", "patch colour (mean CIEDE2000 of the patches' mean colours)"),
    ("psnr_db", "noise (PSNR against the infinite-ray limit)"),
    ("dispersion_error", "dispersion (misplaced fraction through the prism)"),
)

_MODE_ORDER = ("rgb3", "bands3", "bands8", "bands16", "bands31", "bands81", "continuous")


def sort_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows by mode (rgb3, bands ascending, continuous), method, sampler, rays per pixel."""
    from specsource.bench.grid import method_names

    methods = {m: i for i, m in enumerate(method_names())}

    def key(r: dict[str, Any]) -> tuple:
        label = r["mode_label"]
        mode = (
            _MODE_ORDER.index(label)
            if label in _MODE_ORDER
            else len(_MODE_ORDER) + (r["bands"] or 0)
        )
        return (mode, methods.get(r["method"] or "", -1), r["sampler"], r["rays_per_pixel"])

    return sorted(rows, key=key)


def add_fronts(result: dict[str, Any]) -> dict[str, list[str]]:
    """Compute the Pareto fronts (time_ratio against each error) into ``result["pareto"]``."""
    from specsource.bench.metrics import pareto_front

    rows = result["rows"]
    fronts = {}
    for field, _ in FRONTS:
        cost = [_num(r.get("time_ratio")) for r in rows]
        err = [_num(r.get(field)) for r in rows]
        if field == "psnr_db":  # higher is better: minimise its negative
            err = [-e for e in err]
        # an infinite PSNR (a perfect image) is the best there is, not a missing value
        err = [max(min(e, 1e300), -1e300) if not math.isnan(e) else e for e in err]
        mask = pareto_front(cost, err)
        fronts[field] = [r["key"] for r, m in zip(rows, mask, strict=True) if m]
    result["pareto"] = fronts
    return fronts


def _num(v: Any) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def to_json(result: dict[str, Any]) -> str:
    """The report as JSON (non-finite numbers as null), with the definitions."""
    payload = dict(result)
    payload["definitions"] = DEFINITIONS
    return json.dumps(_clean(payload), indent=2, allow_nan=False)


def _f(v: Any, fmt: str = ".2f", none: str = "—") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return none
    return format(v, fmt)


def _g(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if v == 0:
        return "0"
    return f"{v:.{digits}g}" if abs(v) < 10**digits else f"{v:,.0f}"


def _de(v: Any) -> str:
    if isinstance(v, int | float) and 0 < v < 0.001:
        return "<0.001"
    return _g(v)


def _setting_cells(r: dict[str, Any]) -> str:
    method = r["method"] or "—"
    sampler = r["sampler"] if r["mode"] == "spectral" else "(random)"
    return f"{method} | {r['mode_label']} | {sampler} | {r['rays_per_pixel']}"


def table(rows: Sequence[dict[str, Any]], fronts: dict[str, list[str]] | None = None) -> str:
    """The markdown table of the rows (sorted), with the Pareto front marks."""
    marks = {
        "de2000_true_mean": "C",
        "de2000_patch_mean": "P",
        "psnr_db": "N",
        "dispersion_error": "D",
    }
    lines = [
        "| method | mode | sampler | rays/px | rays | s | × default | M rays/s | peak MB | file MB "
        "| decode / upsample / generate / write s | ΔE00 mean / p95 | ΔE00 true mean / p95 "
        "| ΔE00 patches mean / max | ΔE00 ∞ rays | PSNR dB | spectral RMSE | prism misplaced | front |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|---|---:|---:|---:|---:|---|",
    ]
    for r in sort_rows(rows):
        front = "".join(m for f, m in marks.items() if fronts and r["key"] in fronts.get(f, []))
        stages = " / ".join(
            _f(r.get(k), ".3f") for k in ("decode_s", "upsample_s", "generate_s", "write_s")
        )
        lines.append(
            f"| {_setting_cells(r)} | {r.get('n_rays', 0):,} | {_f(r['seconds'], '.3f')} "
            f"| {_f(r.get('time_ratio'), '.2f')} | {_f((r['rays_per_s'] or 0) / 1e6, '.2f')} "
            f"| {_f(r['peak_mb'], '.0f')} | {_f(r.get('file_mb'), '.2f')} | {stages} "
            f"| {_de(r['de2000_mean'])} / {_de(r['de2000_p95'])} "
            f"| {_de(r.get('de2000_true_mean'))} / {_de(r.get('de2000_true_p95'))} "
            f"| {_de(r.get('de2000_patch_mean'))} / {_de(r.get('de2000_patch_max'))} "
            f"| {_de(r.get('de2000_limit_mean'))} | {_f(r['psnr_db'], '.1f')} "
            f"| {_f(r['spectral_rmse'], '.4f')} | {_f(r.get('dispersion_error'), '.3f')} | {front} |"
        )
    return "\n".join(lines)


def format_summary(result: dict[str, Any]) -> str:
    """One line: settings, run time, where the default conversion stands."""
    b = result["baseline"]
    return (
        f"{len(result['rows'])} settings in {result['seconds']:.0f} s; default conversion "
        f"({b['setting']}) {b['seconds']:.3f} s for {b['n_rays']:,} rays"
    )


def markdown_report(result: dict[str, Any], *, chart: str | None = None) -> str:
    """The whole report: run, baselines, table, fronts, definitions."""
    from specsource.bench.baselines import MANUAL_STATED
    from specsource.bench.machine import machine_line

    fronts = result.get("pareto") or add_fronts(result)
    sc = result["scene"]
    b = result["baseline"]
    out = [
        "# specsource bench",
        "",
        f"specsource {result['specsource']}, {result['created']}; "
        f"{'quick sub-grid' if result['quick'] else 'grid'} of {len(result['rows'])} settings "
        f"in {result['seconds']:.0f} s.",
        "",
        f"Machine: {machine_line(result['machine'])}.",
        "",
        f"Scene: {sc['width_px']} × {sc['height_px']} pixels ({sc['pixels']:,}): the 24 ColorChecker "
        f"patches (measured reflectances under D65) and the six sRGB primaries and secondaries, "
        f"{sc['patch_px']} × {sc['patch_px']} pixels each, 8-bit sRGB; the manual's geometry "
        "(3000 mm wide at 10 m, target radius 50 mm at z = 8 mm), picture upright. "
        f"Ray files: {result['format']}; seed {result['seed']}; best of {result['repeat']}.",
        "",
        "## Baselines (same run)",
        "",
        f"- **Speed**: the default conversion ({b['setting']}) took {b['seconds']:.3f} s "
        f"({b['n_rays']:,} rays; {b['seconds_before']:.3f} s before the grid, "
        f"{b['seconds_after']:.3f} s after). Column *× default* divides by it.",
    ]
    if result.get("import_peak_mb") is not None:
        out.append(
            f"- **Memory floor**: a process that only imports what a case imports peaks at "
            f"{result['import_peak_mb']:.0f} MB."
        )
    else:
        out.append("- **Memory**: not measured (the settings ran in one process, --in-process).")
    manual = result.get("manual")
    if manual:
        out.append(
            f"- **The manual's own job** (its 150 × 100 example at {manual['rays_per_pixel']} rays per "
            f"pixel, TracePro text): {manual['n_rays']:,} rays in {manual['seconds']:.2f} s "
            f"({manual['rays_per_s'] / 1e6:.2f} M rays/s), {manual['file_mb']:.0f} MB, peak "
            f"{_f(manual['peak_mb'], '.0f')} MB. The manual states about {MANUAL_STATED['rays'] / 1e6:.1f} "
            f'million rays in "{MANUAL_STATED["time"]}" and about {MANUAL_STATED["text_file_mb"]:.0f} MB: '
            f"at least {MANUAL_STATED['seconds_at_least'] / manual['seconds']:.0f}× faster if "
            "several minutes means two."
        )
    api = result.get("colour_api")
    if api:
        out += [
            f"- **colour-science's per-colour recovery API** against specsource's vectorised "
            f"upsampling, on the same random colours ({api['n_colours']:,} for specsource, the "
            f"first {api['api_colours']} for colour-science; {api['wavelengths']} wavelengths out):",
            "",
            "  | method | specsource colours/s | colour-science colours/s | ratio |",
            "  |---|---:|---:|---:|",
        ]
        for m in api["methods"]:
            out.append(
                f"  | {m['method']} | {m['colours_per_s']:,.0f} | {m['colour_api_colours_per_s']:,.0f} "
                f"| {m['speedup']:,.0f}× |"
            )
        out.append("")
    d = result.get("dispersion") or {}
    if d.get("available"):
        out.append(
            f"- **Prism reference**: its own floor (a second reference, another seed) is a misplaced "
            f"fraction of {d['reference_floor']:.4f}; the 380–780 nm spectrum spans "
            f"{d['dispersion_mm']:.2f} mm on the camera's image plane."
        )
    else:
        out.append(f"- **Prism**: not measured ({d.get('reason', 'unavailable')}).")
    out += ["", "## Results", ""]
    if chart:
        out += [f"![time against error]({chart})", ""]
    out += [
        "Front: the setting is on the Pareto front (time against error) of C colour "
        "(ΔE00 true mean), P patch colour, N noise (PSNR), D dispersion.",
        "",
        table(result["rows"], fronts),
        "",
        "## Pareto fronts (× default time against error)",
        "",
    ]
    by_key = {r["key"]: r for r in result["rows"]}
    for field, title in FRONTS:
        keys = sorted(fronts.get(field, []), key=lambda k: by_key[k].get("time_ratio") or 0)
        if not keys:
            continue
        items = ", ".join(
            f"{k} ({_f(by_key[k].get('time_ratio'), '.2f')}×, {_g(by_key[k].get(field))})"
            for k in keys
        )
        out.append(f"- {title}: {items}")
    out += ["", "## Definitions", ""]
    out += [f"- `{k}`: {v}." for k, v in DEFINITIONS.items()]
    return "\n".join(out) + "\n"

"""The Pareto chart: time against error, one point per setting, the front highlighted.

One panel per error measure (log–log), drawn without Matplotlib with the line and disk
helpers of :mod:`specsource.spectra.plot` (NumPy, 2× supersampling), text by OpenImageIO,
written by :func:`specsource.preview.colour.write_png` (atomically).  Point colour = the
mode, filled = stratified sampler, ring = random (rgb3 is random), size = rays per pixel;
the front (:func:`specsource.bench.metrics.pareto_front`) is joined by a black step line
and its points are outlined and labelled (where the labels do not overlap): ``bands31 S100`` is 31 bands, stratified, 100
rays per pixel (R: random), followed by the method when it is not jakob2019.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DEFAULT_PANELS", "MODE_COLOURS", "pareto_chart"]

#: (row field, panel title) of the default panels.
DEFAULT_PANELS: tuple[tuple[str, str], ...] = (
    ("de2000_true_mean", "pixel colour: mean CIEDE2000 vs true colour"),
    ("de2000_patch_mean", "patch colour: mean CIEDE2000 of patch means"),
    ("dispersion_error", "prism: misplaced fraction, white slit"),
)

#: Point colour of each mode (linear-ish sRGB in [0, 1]).
MODE_COLOURS: dict[str, tuple[float, float, float]] = {
    "rgb3": (0.85, 0.10, 0.15),
    "bands3": (0.60, 0.30, 0.10),
    "bands8": (0.90, 0.50, 0.05),
    "bands16": (0.75, 0.70, 0.05),
    "bands31": (0.20, 0.65, 0.20),
    "bands81": (0.05, 0.60, 0.65),
    "continuous": (0.15, 0.35, 0.85),
}
_OTHER = (0.55, 0.25, 0.65)


def _log_range(values: np.ndarray) -> tuple[float, float]:
    v = values[np.isfinite(values) & (values > 0)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = math.floor(math.log10(v.min())), math.ceil(math.log10(v.max()))
    return float(lo), float(max(hi, lo + 1))


def _tick_label(exponent: int) -> str:
    value = 10.0**exponent
    return f"{value:g}" if -3 <= exponent <= 4 else f"1e{exponent}"


def _short(row: dict[str, Any]) -> str:
    """``bands31 S100`` (S stratified, R random), the method when not jakob2019."""
    if row["mode_label"] == "rgb3":
        return f"rgb3 {row['rays_per_pixel']}"
    text = f"{row['mode_label']} {str(row['sampler'])[:1].upper()}{row['rays_per_pixel']}"
    if row.get("method") not in (None, "jakob2019"):
        text += f" {row['method']}"
    return text


def pareto_chart(
    rows: Sequence[dict[str, Any]],
    path: str | os.PathLike[str],
    *,
    panels: Sequence[tuple[str, str]] = DEFAULT_PANELS,
    cost: str = "time_ratio",
    cost_label: str = "time (x the default conversion, same run)",
    title: str | None = None,
    panel_size_px: tuple[int, int] = (600, 540),
) -> Path:
    """Draw time against error for every row; write a PNG.

    Parameters
    ----------
    rows
        Bench rows (:func:`specsource.bench.runner.run_bench`).
    path
        Output PNG.
    panels
        ``(field, title)`` per panel; a field that no row has is left out.
    cost
        The row field on the horizontal axis (log scale).
    cost_label
        Its axis label.
    title
        A line above the panels.
    panel_size_px
        Width and height of each panel.

    Returns
    -------
    pathlib.Path
        The PNG.

    Raises
    ------
    SpecsourceError
        No panel has data, or the PNG cannot be written.
    """
    import OpenImageIO as oiio

    from specsource.bench.metrics import pareto_front
    from specsource.errors import SpecsourceError
    from specsource.preview.colour import write_png
    from specsource.spectra.plot import _SS, _polyline, _segment

    def value(row: dict[str, Any], key: str) -> float:
        v = row.get(key)
        return float(v) if isinstance(v, int | float) and v is not None else math.nan

    used = [(k, t) for k, t in panels if any(math.isfinite(value(r, k)) for r in rows)]
    if not used:
        raise SpecsourceError(f"{path}: no row has any of {', '.join(k for k, _ in panels)}")
    pw, ph = panel_size_px
    head = 36
    legend_h = 64
    width, height = pw * len(used), ph + head + legend_h
    canvas = np.ones((height * _SS, width * _SS, 3))
    texts: list[tuple[int, int, str, int]] = []
    left, right, top, bottom = 70, 20, 30, 50
    x_all = np.array([value(r, cost) for r in rows])
    xlo, xhi = _log_range(x_all)
    grey, black = np.full(3, 0.85), np.zeros(3)

    for p, (key, ptitle) in enumerate(used):
        y_all = np.array([value(r, key) for r in rows])
        ylo, yhi = _log_range(y_all)
        ox, oy = p * pw, head

        def to_px(
            x: float, y: float, ox: int = ox, oy: int = oy, ylo: float = ylo, yhi: float = yhi
        ) -> tuple[float, float]:
            lx = (math.log10(max(x, 1e-300)) - xlo) / (xhi - xlo)
            ly = (math.log10(max(y, 1e-300)) - ylo) / (yhi - ylo)
            px = ox + left + lx * (pw - left - right)
            py = oy + top + (1.0 - ly) * (ph - top - bottom)
            return px * _SS, py * _SS

        for e in range(int(xlo), int(xhi) + 1):
            for m in (1, 2, 5) if e < xhi else (1,):
                x = m * 10.0**e
                _segment(
                    canvas,
                    to_px(x, 10**ylo),
                    to_px(x, 10**yhi),
                    grey if m == 1 else np.full(3, 0.93),
                    _SS,
                )
            px, _ = to_px(10.0**e, 10**ylo)
            texts.append((int(px / _SS) - 10, oy + ph - bottom + 18, _tick_label(e), 13))
        for e in range(int(ylo), int(yhi) + 1):
            for m in (1, 2, 5) if e < yhi else (1,):
                y = m * 10.0**e
                _segment(
                    canvas,
                    to_px(10**xlo, y),
                    to_px(10**xhi, y),
                    grey if m == 1 else np.full(3, 0.93),
                    _SS,
                )
            _, py = to_px(10**xlo, 10.0**e)
            texts.append((ox + 8, int(py / _SS) + 5, _tick_label(e), 13))
        corners = [
            (10**xlo, 10**ylo),
            (10**xhi, 10**ylo),
            (10**xhi, 10**yhi),
            (10**xlo, 10**yhi),
            (10**xlo, 10**ylo),
        ]
        _polyline(canvas, np.array([to_px(*c) for c in corners]), black, 1.5 * _SS, (1.0, 0.0))

        ok = np.isfinite(x_all) & np.isfinite(y_all) & (x_all > 0) & (y_all > 0)
        front = pareto_front(np.where(ok, x_all, np.nan), np.where(ok, y_all, np.nan))
        order = [i for i in np.argsort(x_all) if front[i]]
        if len(order) > 1:
            steps = []
            for a, b in itertools.pairwise(order):
                steps += [to_px(x_all[a], y_all[a]), to_px(x_all[b], y_all[a])]
            steps.append(to_px(x_all[order[-1]], y_all[order[-1]]))
            _polyline(canvas, np.array(steps), black, 1.5 * _SS, (1.0, 0.0))
        for i in np.argsort(-np.array([r["rays_per_pixel"] for r in rows])):  # big first
            if not ok[i]:
                continue
            r = rows[i]
            c = np.array(MODE_COLOURS.get(r["mode_label"], _OTHER))
            radius = (3.0 + 1.6 * math.log10(max(1, r["rays_per_pixel"]))) * _SS
            centre = to_px(x_all[i], y_all[i])
            if front[i]:
                _segment(canvas, centre, centre, black, 2 * radius + 3 * _SS)
            _segment(canvas, centre, centre, c, 2 * radius)
            if r["sampler"] != "stratified":
                _segment(canvas, centre, centre, np.ones(3), max(radius, 2 * radius - 5.0 * _SS))
        placed: list[tuple[float, float, float, float]] = []
        for i in order:  # label the front, skipping labels that would overlap
            px, py = (v / _SS for v in to_px(x_all[i], y_all[i]))
            text = _short(rows[i])
            w = 6.0 * len(text)
            for side, dy in ((1, -8), (1, 16), (1, 4), (-1, -8), (-1, 16)):
                x0 = px + 9 if side > 0 else px - 9 - w
                box = (x0, py + dy - 11, x0 + w, py + dy + 2)
                if (
                    box[0] >= ox + left
                    and box[2] <= ox + pw
                    and not any(
                        box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3]
                        for b in placed
                    )
                ):
                    placed.append(box)
                    texts.append((int(box[0]), int(py + dy), text, 11))
                    break
        texts.append((ox + left, oy + 20, ptitle, 14))
        texts.append((ox + left + (pw - left - right) // 2 - 130, oy + ph - 10, cost_label, 13))

    # legend: modes, samplers, ray counts
    ly = head + ph + 22
    lx = 20
    modes = [label for label in MODE_COLOURS if any(r["mode_label"] == label for r in rows)]
    for label in modes:
        centre = (lx * _SS, ly * _SS)
        _segment(canvas, centre, centre, np.array(MODE_COLOURS[label]), 12 * _SS)
        texts.append((lx + 10, ly + 5, label, 13))
        lx += 30 + 8 * len(label)
    lx += 20
    for sampler, filled in (("stratified", True), ("random", False)):
        centre = (lx * _SS, ly * _SS)
        _segment(canvas, centre, centre, np.full(3, 0.3), 12 * _SS)
        if not filled:
            _segment(canvas, centre, centre, np.ones(3), 7 * _SS)
        texts.append((lx + 10, ly + 5, sampler, 13))
        lx += 30 + 8 * len(sampler)
    lx += 20
    for rays in sorted({int(r["rays_per_pixel"]) for r in rows}):
        radius = (3.0 + 1.6 * math.log10(max(1, rays))) * _SS
        centre = (lx * _SS, ly * _SS)
        _segment(canvas, centre, centre, np.full(3, 0.3), 2 * radius)
        texts.append((lx + 12, ly + 5, f"{rays} rays/px", 13))
        lx += 100
    centre = (lx * _SS, ly * _SS)
    _segment(canvas, centre, centre, black, 15 * _SS)
    _segment(canvas, centre, centre, np.full(3, 0.6), 12 * _SS)
    texts.append((lx + 12, ly + 5, "Pareto front", 13))
    if title:
        texts.append((left, 22, title, 15))

    image = canvas.reshape(height, _SS, width, _SS, 3).mean(axis=(1, 3)).astype(np.float32)
    buf = oiio.ImageBuf(oiio.ImageSpec(width, height, 3, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(0, width, 0, height, 0, 1, 0, 3), image)
    for x, y, text, size in texts:
        if not oiio.ImageBufAlgo.render_text(buf, int(x), int(y), text, size, "", (0.1, 0.1, 0.1)):
            raise SpecsourceError(f"{path}: cannot draw text ({oiio.geterror() or buf.geterror()})")
    pixels = np.asarray(buf.get_pixels(oiio.FLOAT)).reshape(height, width, 3)
    return write_png(Path(path), np.round(np.clip(pixels, 0.0, 1.0) * 255.0).astype(np.uint8))

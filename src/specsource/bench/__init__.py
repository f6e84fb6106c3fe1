"""The speed/accuracy trade: what each setting costs and what it gets (``specsource bench``).

=========================  ===================================================================
:mod:`.grid`               the settings: method × mode × sampler × rays per pixel
:mod:`.scene`              the bundled scene (ColorChecker + saturated primaries) and the slit
:mod:`.case`               one setting in its own process: costs, stages, round-trip accuracy
:mod:`.reference`          true colour, the manual's three-line colour, infinite-ray limits
:mod:`.metrics`            CIE L*a*b*, CIEDE2000, PSNR, RMSE, misplaced fraction, Pareto front
:mod:`.spectral_error`     RMSE against the measured ColorChecker reflectances
:mod:`.dispersion`         a white slit through the F2 prism against a continuous reference
:mod:`.baselines`          import floor, colour-science's per-colour API, the manual's own job
:mod:`.upsample_speed`     colours per second of each upsampling method against colour-science
:mod:`.decode_speed`       decode + linearise against OpenImageIO's (PyAV's) bare decode
:mod:`.timing`             best-of-N wall-clock timing
:mod:`.runner`             :func:`run_bench`: all of the above, the rows
:mod:`.report`             JSON, definitions, Pareto fronts, the markdown report
:mod:`.chart`              the Pareto chart (PNG, no Matplotlib)
:mod:`.machine`            the machine's description
=========================  ===================================================================

All benchmark code of the library lives here; the scripts that run it and print tables are
in ``benchmarks/`` (``bench_settings.py``, ``bench_convert.py``, ``bench_render.py``,
``bench_decode.py``, ``bench_upsample.py``).  Names load on first use, so
``import specsource.bench`` stays light.
"""

from __future__ import annotations

from specsource._lazy import lazy_exports

__all__ = [
    "ROW_FIELDS",
    "Setting",
    "full_grid",
    "markdown_report",
    "pareto_chart",
    "quick_grid",
    "run_bench",
    "to_json",
]

_LAZY = {
    "ROW_FIELDS": "specsource.bench.runner",
    "run_bench": "specsource.bench.runner",
    "Setting": "specsource.bench.grid",
    "full_grid": "specsource.bench.grid",
    "quick_grid": "specsource.bench.grid",
    "markdown_report": "specsource.bench.report",
    "to_json": "specsource.bench.report",
    "pareto_chart": "specsource.bench.chart",
}


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)

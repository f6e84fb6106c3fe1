"""How long the rest of a conversion will take: per-ray and per-pixel costs, by mode and format.

:meth:`specsource.job.Job.estimate` adds these parts:

* the planning stages already run (decode, linearise, crop/downsample, upsample, allocate):
  measured, from :attr:`Job.timings <specsource.job.Job.timings>`;
* generation and writing, still to come, from this module's model::

      seconds = FIXED_S[kind] + min(pixels, rays) · PIXEL_S[kind]
                + rays · (GENERATE_S[kind] + WRITE_S[format])

  where ``kind`` is ``rgb3``, ``continuous`` or ``bands`` and ``pixels`` the lit pixels of
  the region converted (``min(pixels, rays)``: at most that many get a ray).  Band mode's
  per-pixel term is the colour correction of each pixel's band weights; rgb3's, the cache
  misses of its per-ray look-ups on a large image;
* a jakob2019 model's deferred coefficient lookup (the ``coefficients`` stage, run when
  the first rays are drawn): ``pixels · LOOKUP_S`` (:func:`lookup_seconds`).

The constants below were measured by ``benchmarks/bench_4k.py`` and
``benchmarks/bench_convert.py`` on the reference machine of ``docs/performance.md`` (a
shared 2-core virtual machine: rather slow).  Each machine then refines its per-ray costs
from its own conversions: after every conversion of at least :data:`LEARN_MIN_RAYS` rays,
:func:`learn` stores the measured generate and write costs per ray in ``costs-v2.json``
under the cache directory of the spectra tables (``$SPECSOURCE_CACHE_DIR``, see
:func:`specsource.spectra._cache.cache_dir`), and later estimates use them.  Nothing is ever
run to calibrate: a small conversion costs nothing more, and a failure to read or write the
file only means the constants are used.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

__all__ = [
    "FIXED_S",
    "GENERATE_S",
    "LEARN_MIN_RAYS",
    "LOOKUP_S",
    "PIXEL_S",
    "WRITE_S",
    "Costs",
    "learn",
    "load_costs",
    "lookup_seconds",
    "remaining_seconds",
]

#: Seconds per ray to generate, by kind of job.
GENERATE_S: dict[str, float] = {"rgb3": 0.06e-6, "continuous": 0.15e-6, "bands": 0.15e-6}

#: Seconds per pixel that gets rays, by kind of job.
PIXEL_S: dict[str, float] = {"rgb3": 0.6e-6, "continuous": 0.0, "bands": 1.2e-6}

#: Seconds per ray to check, pack and write, by format.
WRITE_S: dict[str, float] = {
    "zemax": 0.1e-6,
    "tm25": 0.1e-6,
    "lighttools": 0.1e-6,
    "npy": 0.12e-6,
    "tracepro": 0.35e-6,
}

#: Seconds any write takes, by kind of job (sidecar, writer start-up, the generator's
#: threads and, in band mode, its tables).
FIXED_S: dict[str, float] = {"rgb3": 0.05, "continuous": 0.1, "bands": 0.15}

#: Seconds per pixel of a deferred jakob2019 coefficient lookup (the ``coefficients`` stage,
#: run when rays are first drawn: a plan needs only the per-pixel integrals).
LOOKUP_S = 0.03e-6

#: Conversions with fewer rays teach :func:`learn` nothing (fixed costs would dominate).
LEARN_MIN_RAYS = 1_000_000

_FILE = "costs-v2.json"


class Costs:
    """Per-ray costs on this machine: the module's constants, overridden by learned values.

    Parameters
    ----------
    generate, write
        Seconds per ray, by kind (``rgb3``, ``continuous``, ``bands``) and by format.
    """

    def __init__(
        self, generate: Mapping[str, float] | None = None, write: Mapping[str, float] | None = None
    ):
        self.generate: dict[str, float] = GENERATE_S | dict(generate or {})
        self.write: dict[str, float] = WRITE_S | dict(write or {})

    def as_dict(self) -> dict[str, dict[str, float]]:
        """The costs as stored in the cache file."""
        return {"generate": dict(self.generate), "write": dict(self.write)}


def _path() -> Path:
    from specsource.spectra._cache import cache_dir

    return cache_dir() / _FILE


def load_costs() -> Costs:
    """This machine's costs: learned ones where there are, else the constants.

    Returns
    -------
    Costs
    """
    try:
        data = json.loads(_path().read_text())
        gen = {str(k): float(v) for k, v in data.get("generate", {}).items() if float(v) > 0}
        wri = {str(k): float(v) for k, v in data.get("write", {}).items() if float(v) > 0}
    except (OSError, ValueError, TypeError, AttributeError):
        return Costs()
    return Costs(gen, wri)


def remaining_seconds(
    kind: str, fmt: str, n_rays: int, n_pixels: int, costs: Costs | None = None
) -> float:
    """Seconds generation and writing will take.

    Parameters
    ----------
    kind
        ``rgb3``, ``continuous`` or ``bands``.
    fmt
        Output format name.
    n_rays
        Rays to generate.
    n_pixels
        Lit pixels of the region converted.
    costs
        Default: :func:`load_costs`.

    Returns
    -------
    float
    """
    c = load_costs() if costs is None else costs
    per_ray = c.generate.get(kind, GENERATE_S["bands"]) + c.write.get(fmt, WRITE_S["tracepro"])
    return _fixed(kind, n_rays, n_pixels) + n_rays * per_ray


def lookup_seconds(n_pixels: int) -> float:
    """Seconds the deferred coefficient lookup of ``n_pixels`` pixels will take
    (:data:`LOOKUP_S` each; 0 for none)."""
    return max(0, int(n_pixels)) * LOOKUP_S


def _fixed(kind: str, n_rays: int, n_pixels: int) -> float:
    """The part of the time that does not grow with the ray count (beyond ``n_pixels``)."""
    return FIXED_S.get(kind, FIXED_S["bands"]) + min(n_pixels, n_rays) * PIXEL_S.get(
        kind, PIXEL_S["bands"]
    )


def learn(
    kind: str, fmt: str, n_rays: int, n_pixels: int, generate_s: float, write_s: float
) -> None:
    """Fold one conversion's measured costs into this machine's (half old, half new).

    Parameters
    ----------
    kind, fmt, n_rays, n_pixels
        As :func:`remaining_seconds`.
    generate_s, write_s
        The conversion's ``generate`` and ``write`` timings, seconds.
    """
    if n_rays < LEARN_MIN_RAYS:
        return
    old = load_costs()
    gen = max(generate_s - _fixed(kind, n_rays, n_pixels), 0.0) / n_rays
    wri = max(write_s, 0.0) / n_rays
    new = Costs(old.generate, old.write)
    if gen > 0:
        new.generate[kind] = 0.5 * (old.generate.get(kind, gen) + gen)
    if wri > 0:
        new.write[fmt] = 0.5 * (old.write.get(fmt, wri) + wri)
    path = _path()
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".costs-", dir=path.parent)
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(new.as_dict(), f, indent=1)
            os.replace(tmp, path)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(tmp)

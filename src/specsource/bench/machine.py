"""A description of the machine a bench ran on (CPU, cores, memory, load, versions)."""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

__all__ = ["describe_machine", "machine_line"]


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gib() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) / 1024**2
    except (OSError, ValueError, IndexError):
        pass
    return None


def describe_machine() -> dict[str, Any]:
    """CPU model, usable cores, memory, load average and library versions."""
    import numpy as np

    from specsource._version import __version__

    cores: int | None
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count()
    try:
        load = [round(v, 2) for v in os.getloadavg()]
    except OSError:  # pragma: no cover - not Unix
        load = None
    return {
        "cpu": _cpu(),
        "cores": cores,
        "memory_gib": _memory_gib(),
        "load_average": load,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "specsource": __version__,
        "platform": platform.platform(),
        "threads": os.environ.get("SPECSOURCE_THREADS"),
    }


def machine_line(info: dict[str, Any]) -> str:
    """One line: ``AMD EPYC..., 2 cores, 23 GiB, Python 3.11.7, NumPy 2.4.6, load 1.2, 1.0, 0.9``."""
    mem = f", {info['memory_gib']:.0f} GiB" if info.get("memory_gib") else ""
    load = info.get("load_average")
    load_text = f", load average {', '.join(f'{v:.1f}' for v in load)}" if load else ""
    return (
        f"{info['cpu']}, {info['cores']} cores{mem}, Python {info['python']}, "
        f"NumPy {info['numpy']}{load_text}"
    )

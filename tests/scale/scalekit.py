"""Helpers of the scale-out tests (small inputs, file checks)."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

W, H = 32, 24

#: Job options under which a 2.5·10¹⁴ mm scene in rgb3 mode sends ~25 % of its 44 471 rays
#: with a flux below float32's smallest subnormal (0 once written: dropped), in every range of
#: :data:`UNDERFLOW_TASK_RAYS`.
UNDERFLOW = {"mode": "rgb3", "rays-per-pixel": 1, "seed": 1, "chunk-rays": 250,
             "scene-width": 2.5e14}  # fmt: skip
#: Rays of :data:`UNDERFLOW` and the range tasks that split them in 9.
UNDERFLOW_RAYS, UNDERFLOW_TASK_RAYS = 44_471, 5_000


def dropped_note(dropped: int, planned: int, output: Path, held: int) -> str:
    """The note of a conversion whose writer dropped ``dropped`` zero-flux rays."""
    return (
        f"{dropped} of {planned} rays carried a flux too small for float32 (0 once written) and "
        f"were dropped; {output} holds {held} rays"
    )


def sha(path: Path) -> str:
    """The sha256 of a file."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def leftovers(directory: Path) -> list[str]:
    """Temporary files a writer would leave (``.NAME.PID.N.tmp``)."""
    return sorted(p.name for p in Path(directory).iterdir() if p.name.endswith(".tmp"))


def write_exr(path: Path, level: float) -> Path:
    """A small scene-linear EXR: a horizontal ramp scaled by ``level``."""
    import OpenEXR

    x = np.linspace(0.05, 1.0, W, dtype=np.float32)[None, :] * np.ones((H, 1), np.float32)
    channels = {
        "R": level * x,
        "G": level * x[:, ::-1].copy(),
        "B": np.full((H, W), 0.2 * level, np.float32),
    }
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, channels).write(str(path))
    return path


def no_dask_env() -> dict[str, str]:
    """The environment for a subprocess (the source tree on the path)."""
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


class KillOnce:
    """A range-task hook that ends its worker process the first time a range at or past
    ``start`` runs (a marker file makes it once per test), as a crash or an OOM kill would."""

    def __init__(self, marker: Path, start: int = 1) -> None:
        self.marker = str(marker)
        self.start = start

    def __call__(self, frame: int, start: int, stop: int) -> None:
        if start >= self.start and not os.path.exists(self.marker):
            with open(self.marker, "w") as fh:
                fh.write(f"{frame} {start}:{stop} {os.getpid()}\n")
            os._exit(1)


@contextmanager
def inprocess_client(n_workers: int) -> Iterator[Any]:
    """A client of a local cluster of ``n_workers`` one-thread workers in this process."""
    import distributed

    with (
        distributed.LocalCluster(
            processes=False, n_workers=n_workers, threads_per_worker=1, dashboard_address=":0",
            silence_logs=50,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        yield client

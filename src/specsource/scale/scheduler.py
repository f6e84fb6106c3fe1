"""``--scheduler``: where the frames and range tasks of a conversion run.

``threads`` (the default) converts in this process, frame after frame, generating each
frame on the generator threads (what ``convert`` always did).  ``local:N`` starts a
:class:`dask.distributed.LocalCluster` of ``N`` worker processes for the job (closed at
the end); ``tcp://HOST:PORT`` connects to a running scheduler (``dask scheduler`` and
``dask worker``, or dask-jobqueue).  A :class:`distributed.Client` may also be passed
from Python.  Dask is imported only here, when a distributed scheduler is asked for.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from specsource.errors import OptionError

__all__ = ["INSTALL_HINT", "Scheduler", "connect", "parse_scheduler"]

#: What to install for a distributed scheduler.
INSTALL_HINT = "pip install 'specsource[dask]' (dask[distributed])"

_LOCAL = re.compile(r"^local:(\d+)$")
_ADDRESS = re.compile(r"^(tcp|tls|ws|wss|inproc|ucx)://\S+$")


@dataclass(frozen=True)
class Scheduler:
    """A parsed ``--scheduler`` value.

    Attributes
    ----------
    kind
        ``threads``, ``local``, ``address`` or ``client``.
    workers
        ``local``: worker processes.
    address
        ``address``: the scheduler's address.
    client
        ``client``: the :class:`distributed.Client` given.
    """

    kind: str
    workers: int = 0
    address: str = ""
    client: Any = None

    @property
    def distributed(self) -> bool:
        """True for every scheduler but ``threads``."""
        return self.kind != "threads"


def parse_scheduler(value: object) -> Scheduler:
    """Parse ``threads``, ``local:N``, ``tcp://HOST:PORT`` or a :class:`distributed.Client`.

    Raises
    ------
    OptionError
        (``--scheduler``) anything else.
    """
    if value is None or value == "threads":
        return Scheduler("threads")
    if not isinstance(value, str):
        if hasattr(value, "submit") and hasattr(value, "scheduler_info"):
            return Scheduler("client", client=value)
        raise OptionError(
            "--scheduler", f"expected a string or a distributed.Client, got {type(value).__name__}"
        )
    text = value.strip()
    if m := _LOCAL.match(text):
        n = int(m.group(1))
        if n < 1:
            raise OptionError("--scheduler", f"local:N needs at least one worker, got {text!r}")
        return Scheduler("local", workers=n)
    if _ADDRESS.match(text):
        return Scheduler("address", address=text)
    raise OptionError(
        "--scheduler",
        f"expected threads, local:N (N worker processes) or tcp://HOST:PORT; got {value!r}",
    )


def _require_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise OptionError(
            "--scheduler", f"a distributed scheduler needs Dask: {INSTALL_HINT}"
        ) from None
    return distributed


@contextmanager
def connect(scheduler: Scheduler, *, announce: bool = True) -> Iterator[Any]:
    """A :class:`distributed.Client` for a distributed scheduler, closed (with the cluster
    it started) on exit.

    Parameters
    ----------
    scheduler
        Not ``threads``.
    announce
        Print the dashboard address of a ``local:N`` cluster to standard error.

    Raises
    ------
    OptionError
        (``--scheduler``) Dask is not installed, or the scheduler cannot be reached.
    """
    if scheduler.kind == "client":
        yield scheduler.client
        return
    distributed = _require_distributed()
    if scheduler.kind == "local":
        threads = max(1, (os.cpu_count() or 1) // scheduler.workers)
        cluster = distributed.LocalCluster(
            n_workers=scheduler.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address="127.0.0.1:0",
            host="127.0.0.1",
            silence_logs=40,
            env={"SPECSOURCE_THREADS": str(threads)},
        )
        try:
            client = distributed.Client(cluster)
            try:
                if announce:
                    print(
                        f"dask: {scheduler.workers} workers, dashboard {client.dashboard_link}",
                        file=sys.stderr,
                    )
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
        return
    try:
        client = distributed.Client(scheduler.address, timeout="20s")
    except OSError as exc:
        raise OptionError(
            "--scheduler", f"cannot reach the scheduler at {scheduler.address}: {exc}"
        ) from None
    try:
        yield client
    finally:
        client.close()


def n_workers(client: Any) -> int:
    """Workers the client's scheduler has now (at least 1).

    ``Client.nthreads()`` lists every worker; ``scheduler_info()`` listed only the first 5
    in some distributed releases (its ``n_workers=5`` default)."""
    try:
        return max(1, len(client.nthreads()))
    except Exception:  # pragma: no cover - a scheduler that cannot say
        return 1

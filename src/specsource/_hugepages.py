"""Whether NumPy asks the kernel for transparent huge pages (the command line's choice).

NumPy calls ``madvise(MADV_HUGEPAGE)`` on every array of 4 MiB or more.  Where transparent
huge pages are ``madvise`` mode (most Linux distributions) the first touch of such an array
then waits for the kernel to find, compact or zero 2 MiB pages: on the shared VMs we measure
on, a 4K frame's planning spent 4.8 s of its 8.4 s in the kernel this way, against 1.2 s of
5.5 s with base pages, and a 20 M-ray conversion 6.5 s against 3.7 s (docs/performance.md,
"Huge pages").  The planning and the ray kernels gained nothing from the larger pages.  The
command line therefore turns NumPy's advice off unless the user set
``NUMPY_MADVISE_HUGEPAGE`` (``=1`` restores NumPy's default).
"""

from __future__ import annotations

import os
import sys

__all__ = ["HUGEPAGE_ENV", "prefer_base_pages"]

#: NumPy's switch, read once when NumPy is imported.
HUGEPAGE_ENV = "NUMPY_MADVISE_HUGEPAGE"


def prefer_base_pages() -> bool:
    """Ask NumPy for base pages, unless the user chose or NumPy is already imported.

    Sets ``NUMPY_MADVISE_HUGEPAGE=0`` in this process's environment (so worker processes
    it starts inherit it).

    Returns
    -------
    bool
        True if the setting was made here.
    """
    if HUGEPAGE_ENV in os.environ or "numpy" in sys.modules:
        return False
    os.environ[HUGEPAGE_ENV] = "0"
    return True

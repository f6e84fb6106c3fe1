"""What a planning run loads before its first pixel: numba starts beside the decode."""

from __future__ import annotations

import subprocess
import sys

_PROBE = """
import sys
import specsource.config, specsource.spectra
from specsource.job import Job
print('numba' in sys.modules)
job = Job(sys.argv[1], seed=3)  # starts the warm-up thread, which imports numba
import threading
warm = [t for t in threading.enumerate() if t.name == "specsource-numba-warmup"]
for t in warm:
    t.join()
from specsource.parallel._touch import touch
print(len(warm), len(touch.signatures), job.seed)
"""


def test_the_job_modules_load_no_compiled_code_and_a_job_warms_numba_up(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, str(tmp_path / "never-read.png")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert proc.stdout.split() == ["False", "1", "1", "3"]


def test_the_warm_up_starts_once():
    from specsource.parallel import warmup

    warmup.start_warmup()  # started here or by an earlier job of this process
    assert warmup.start_warmup() is None
    assert warmup._STARTED.is_set()

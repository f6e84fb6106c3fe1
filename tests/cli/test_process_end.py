"""The program ends without the interpreter's teardown, but with its exit code, its output
and its atexit handlers (specsource.cli.main._end_process)."""

from __future__ import annotations

import subprocess
import sys

_PROGRAM = """
import atexit, sys, threading, time
atexit.register(lambda: print("atexit ran", flush=True))
class Teardown:
    def __del__(self):
        print("interpreter teardown", flush=True)
kept = Teardown()  # freed only by the interpreter's teardown
if sys.argv[1] == "busy":  # a non-daemon thread still working: the usual exit waits for it
    threading.Thread(target=lambda: (time.sleep(0.3), print("thread done", flush=True))).start()
sys.argv = ["specsource", *sys.argv[2:]]
print("buffered line, not flushed")
from specsource.cli.main import main
main()
"""


def _program(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _PROGRAM, *args], capture_output=True, text=True, check=False
    )


def test_exit_code_output_and_atexit_handlers_survive(tmp_path):
    proc = _program("idle", "info", str(tmp_path / "missing.png"))
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1].startswith("specsource: error: ")
    assert "missing.png" in proc.stderr
    # the teardown (0.3 s with numba loaded) was skipped
    assert proc.stdout.splitlines() == ["buffered line, not flushed", "atexit ran"]


def test_success_exits_zero_with_its_output():
    proc = _program("idle", "--version")
    assert proc.returncode == 0
    assert proc.stdout.splitlines()[1].startswith("specsource ")


def test_a_running_thread_is_waited_for():
    proc = _program("busy", "--version")
    assert proc.returncode == 0
    lines = proc.stdout.splitlines()
    assert lines.index("thread done") < lines.index("atexit ran")
    assert lines[-1] == "interpreter teardown"  # the usual exit

"""Every command in README.md and docs/*.md runs, verbatim, from (a copy of) the repository root.

The commands are read from the documents themselves: every line of a ```sh block (a trailing
``\\`` joins the next line) and every ``$ `` line of a ```console or plain ``` block.  Each
document's commands run in order (a later one may read what an earlier one wrote) in a copy of
the repository root under ``tmp_path``, with specsource's cache directory there too, so nothing
is written outside the test's folder.

What a word of a command means here:

* ``specsource`` and ``.venv/bin/specsource`` are the console script: ``python -m specsource``
  with this interpreter, importing the same ``specsource`` as the test (``.venv`` is the
  virtual environment the install commands create; the test's own stands in for it);
* ``python``, ``python3`` and ``.venv/bin/python`` are this interpreter; ``.venv/bin/ruff`` and
  ``.venv/bin/mypy`` this environment's tools;
* ``VAR=value`` before a command sets it in the environment, as a shell would.

Tiers:

* **default** (fast): the cheap commands (:data:`DEFAULT_RUN`), with ray counts shrunk so that
  they take a second or two: ``--rays-per-pixel N`` → 2, ``--rays N`` → 20000 and
  ``--min-rays-per-pixel N`` → 1.  Nothing else of the command changes.
* **slow** (``-m slow``): every command that is not skipped, exactly as written, and for
  ``console`` blocks the printed lines are compared with the document's (times and ``...``
  elisions aside).  Those needing optiland (the ``verify`` extra) run only where it imports.
* **skipped**, each with its reason (:data:`SKIPPED`): installs, the test suite itself, the
  long benchmarks.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCUMENTS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]

#: (pattern, reason): commands that are not run, and why.
SKIPPED: list[tuple[str, str]] = [
    (r"pip install|-m venv", "installs into a new virtual environment"),
    (r"-m pytest", "runs the test suite (this test is part of it)"),
    (r"bench_convert\.py", "a long benchmark (minutes; docs/performance.md)"),
    (r"bench_settings\.py -o", "the full settings grid: 147 settings, ~10 min"),
    (
        r"bench_settings\.py --from-json",
        "re-formats the report.json of the full settings grid (the skipped command above it)",
    ),
    (r"specsource bench -o report\.md", "the full settings grid: 147 settings, ~10 min"),
    (r"specsource bench --quick", "the quick grid: tests/bench/test_quick.py runs it (slow run)"),
    (
        r"--scheduler|^dask (scheduler|worker)",
        "needs a Dask cluster and the user's frames (tests/scale runs these paths)",
    ),
    (r"specsource bench --modes", "a sub-grid of the benchmark (minutes of measurement)"),
]

#: Commands that need optiland (real optical systems): run under -m slow where it imports.
NEEDS_OPTILAND = re.compile(r"study dispersion|render .*--system (singlet|prism|triplet)")

#: The cheap commands, run by default (shrunk): (document, pattern).  One of each kind, so the
#: default run stays near 10 s of CPU (each command starts Python and imports colour-science
#: and numba: about 1.5 s); the others run under -m slow.
DEFAULT_RUN: list[tuple[str, str]] = [
    ("README.md", r"^specsource (convert \S+ -o photo\.sdf |inspect photo\.sdf)"),
    ("walkthrough.md", r"^specsource convert .* --mode rgb3 "),
    ("preview.md", r"^specsource (convert|render manual\.sdf --grid source$)"),
    ("colour.md", r"^specsource info "),
    ("installation.md", r"--help$"),
]

_SHRINK = {"--rays-per-pixel": "2", "--rays": "20000", "--min-rays-per-pixel": "1"}


@dataclass(frozen=True)
class Command:
    """One documented command: where it is, its text, and what the document says it prints."""

    document: str
    line: int
    text: str
    expected: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"{self.document}:{self.line}: {self.text}"


def extract(path: Path) -> list[Command]:
    """The commands of ```sh blocks and the ``$`` lines of ```console and plain blocks."""
    lines = path.read_text(encoding="utf-8").splitlines()
    commands: list[Command] = []
    i = 0
    while i < len(lines):
        fence = re.match(r"^\s*```(\w*)\s*$", lines[i])
        if not fence:
            i += 1
            continue
        kind = fence.group(1)
        body: list[tuple[int, str]] = []
        i += 1
        while i < len(lines) and not re.match(r"^\s*```\s*$", lines[i]):
            body.append((i + 1, lines[i].strip()))
            i += 1
        i += 1
        if kind in ("sh", "bash", "shell"):
            commands += _sh_commands(path.name, body)
        elif kind in ("console", ""):
            commands += _console_commands(path.name, body)
    return commands


def _joined(body: list[tuple[int, str]], k: int) -> tuple[str, int]:
    """The command starting at ``body[k]`` with its ``\\`` continuations, and the next index."""
    text = body[k][1]
    while text.endswith("\\") and k + 1 < len(body):
        k += 1
        text = text[:-1].rstrip() + " " + body[k][1]
    return text, k + 1


def _sh_commands(doc: str, body: list[tuple[int, str]]) -> list[Command]:
    out, k = [], 0
    while k < len(body):
        line = body[k][0]
        text, k = _joined(body, k)
        if text and not text.startswith("#"):
            out.append(Command(doc, line, text))
    return out


def _console_commands(doc: str, body: list[tuple[int, str]]) -> list[Command]:
    out, k = [], 0
    while k < len(body):
        if not body[k][1].startswith("$ "):
            k += 1
            continue
        line = body[k][0]
        text, k = _joined(body, k)
        expected = []
        while k < len(body) and not body[k][1].startswith("$ "):
            expected.append(body[k][1])
            k += 1
        out.append(Command(doc, line, text[2:], tuple(expected)))
    return out


ALL = [c for d in DOCUMENTS for c in extract(d)]


def skip_reason(c: Command) -> str | None:
    """Why ``c`` is not run, or None."""
    return next((why for pattern, why in SKIPPED if re.search(pattern, c.text)), None)


def in_default_run(c: Command) -> bool:
    """Whether ``c`` is one of the cheap commands of the default run."""
    return skip_reason(c) is None and any(
        c.document == doc and re.search(pattern, c.text) for doc, pattern in DEFAULT_RUN
    )


# --------------------------------------------------------------------------- running


def _argv(tokens: list[str]) -> tuple[list[str], dict[str, str]]:
    env: dict[str, str] = {}
    while tokens and re.match(r"^[A-Z_][A-Z0-9_]*=", tokens[0]):
        key, _, value = tokens.pop(0).partition("=")
        env[key] = value
    head, rest = tokens[0], tokens[1:]
    bindir = Path(sys.executable).parent
    if head in ("specsource", ".venv/bin/specsource"):
        return [sys.executable, "-m", "specsource", *rest], env
    if head in ("python", "python3", ".venv/bin/python"):
        return [sys.executable, *rest], env
    if head in (".venv/bin/ruff", ".venv/bin/mypy"):
        tool = bindir / Path(head).name
        if not tool.exists():
            pytest.skip(f"{Path(head).name} is not installed beside {sys.executable}")
        return [str(tool), *rest], env
    raise AssertionError(f"no rule for running {head!r}")


def _shrunk(tokens: list[str]) -> list[str]:
    out = list(tokens)
    for j, t in enumerate(out[:-1]):
        if t in _SHRINK and out[j + 1].isdigit():
            out[j + 1] = str(min(int(out[j + 1]), int(_SHRINK[t])))
    return out


def _normalise(line: str) -> str:
    line = re.sub(r"about [\d.]+ (s|min)", "about T", line.strip())
    return re.sub(r", [\d.]+ s$", ", T s", line)


def _check_output(c: Command, output: str) -> None:
    if "--json" in c.text or not c.expected:
        return  # documents abridge JSON
    got = [_normalise(line) for line in output.splitlines() if line.strip()]
    for want in c.expected:
        if not want:
            continue
        pattern = ".*".join(re.escape(part) for part in _normalise(want).split("..."))
        assert any(re.fullmatch(pattern, g) for g in got), (
            f"{c}\n  the document says: {want}\n  it printed:\n    " + "\n    ".join(got)
        )


def _repo_copy(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    shutil.copytree(
        REPO,
        root,
        ignore=shutil.ignore_patterns(
            ".git",
            ".venv",
            "__pycache__",
            "*.egg-info",
            ".mypy_cache",
            ".ruff_cache",
            ".pytest_cache",
        ),
    )
    return root


def run_documented(c: Command, cwd: Path, *, shrink: bool, timeout: float = 600) -> str:
    """Run ``c`` in ``cwd``; returns what it printed (fails on a non-zero exit)."""
    import specsource

    env = dict(os.environ)
    src = str(Path(specsource.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.pop("COLUMNS", None)
    # specsource's cache (spectral tables, learned stage costs) stays in the test's folder too,
    # unless the run already chose one (tests/spectra/conftest.py, or CI keeping one).
    env.setdefault("SPECSOURCE_CACHE_DIR", str(cwd.parent / "specsource-cache"))
    printed = []
    for part in re.split(r"\s*&&\s*", c.text):
        argv, extra = _argv(shlex.split(part, comments=True))
        if shrink:
            argv = _shrunk(argv)
        run_env = env | {
            k: (src if k == "PYTHONPATH" and v == "src" else v) for k, v in extra.items()
        }
        r = subprocess.run(
            argv, cwd=cwd, env=run_env, capture_output=True, text=True, timeout=timeout, check=False
        )
        assert r.returncode == 0, f"{c}\nexit {r.returncode}\n{r.stdout}\n{r.stderr}"
        printed.append(r.stdout + r.stderr)
    return "\n".join(printed)


def _optiland() -> bool:
    import importlib.util

    return importlib.util.find_spec("optiland") is not None


# --------------------------------------------------------------------------- tests


def test_the_documents_hold_commands_and_every_one_is_run_or_skipped_for_a_reason():
    assert len(ALL) > 30
    docs = {c.document for c in ALL}
    assert {"README.md", "walkthrough.md", "preview.md", "studies.md", "spectral.md"} <= docs
    for pattern, _ in SKIPPED:  # no stale rule
        assert any(re.search(pattern, c.text) for c in ALL), pattern
    for doc, pattern in DEFAULT_RUN:
        assert any(c.document == doc and re.search(pattern, c.text) for c in ALL), (doc, pattern)
    # Files the commands read exist in the repository (run from its root).
    for c in ALL:
        if skip_reason(c) is None:
            for word in shlex.split(c.text, comments=True):
                if word.startswith("data/"):
                    assert (REPO / word).exists(), f"{c}: {word} is not in the repository"


DEFAULT_DOCS = [
    d if d == "walkthrough.md" else pytest.param(d, marks=pytest.mark.slow)
    for d in sorted({c.document for c in ALL if in_default_run(c)})
]


@pytest.mark.parametrize("document", DEFAULT_DOCS)
def test_documented_commands_run(document, tmp_path):
    """The cheap commands of each document, ray counts shrunk (see the module docstring)."""
    root = _repo_copy(tmp_path)
    for c in ALL:
        if c.document == document and in_default_run(c):
            run_documented(c, root, shrink=True, timeout=120)


SLOW_DOCS = sorted({c.document for c in ALL if skip_reason(c) is None})


@pytest.mark.slow
@pytest.mark.parametrize("document", SLOW_DOCS)
def test_documented_commands_run_verbatim_and_print_what_the_document_says(document, tmp_path):
    """Every command that is not skipped, as written; console blocks' output compared."""
    root = _repo_copy(tmp_path)
    left_out = []
    for c in ALL:
        if c.document != document or skip_reason(c) is not None:
            continue
        if NEEDS_OPTILAND.search(c.text) and not _optiland():
            left_out.append(str(c))
            continue
        _check_output(c, run_documented(c, root, shrink=False))
    if left_out:
        pytest.skip(
            "optiland (pip install 'specsource[verify]') not installed: " + "; ".join(left_out)
        )

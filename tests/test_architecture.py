"""The shape of the package: stages import one way, no cycles, small modules.

The import graph is read from the source with :mod:`ast`, counting every import — those
inside functions and under ``TYPE_CHECKING`` too — so that a cycle cannot hide behind a
deferred import.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "specsource"


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


@functools.cache
def import_graph() -> dict[str, set[str]]:
    """Module → the specsource modules it imports (anywhere in its body)."""
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for mod, path in MODULES.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package
                    for _ in range(node.level - 1):
                        up = up.rpartition(".")[0]
                    base = f"{up}.{base}" if base else up
                names = [base, *(f"{base}.{a.name}" for a in node.names)]
            else:
                continue
            for name in names:
                target = _resolve(name) if name.startswith("specsource") else None
                if target is not None and target != mod:
                    graph[mod].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _package(mod: str) -> str:
    return ".".join(mod.split(".")[:2])


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles_between_modules():
    assert cycles(import_graph()) == []


def test_no_import_cycles_between_packages():
    graph: dict[str, set[str]] = {}
    for mod, deps in import_graph().items():
        graph.setdefault(_package(mod), set()).update(
            _package(d) for d in deps if _package(d) != _package(mod)
        )
    for deps in graph.values():
        for d in deps:
            graph.setdefault(d, set())
    assert cycles(graph) == []


@pytest.mark.parametrize(
    ("stage", "later"),
    [
        ("specsource.imaging", ("colourspace", "spectra", "sampling", "formats", "job", "config")),
        ("specsource.colourspace", ("spectra", "sampling", "formats", "job", "config")),
        ("specsource.spectra", ("sampling", "formats", "job", "config")),
        ("specsource.sampling", ("formats", "job", "config")),
        ("specsource.formats", ("imaging", "colourspace", "spectra", "sampling", "job", "config")),
    ],
)
def test_stages_import_only_earlier_stages(stage, later):
    """Data flows one way (DESIGN.md §2): a stage never imports a later one, nor the config."""
    graph = import_graph()
    bad = sorted(
        f"{m} -> {d}"
        for m, deps in graph.items()
        if m == stage or m.startswith(stage + ".")
        for d in deps
        if any(d == f"specsource.{x}" or d.startswith(f"specsource.{x}.") for x in later)
    )
    assert bad == []


def test_the_library_never_imports_the_cli():
    graph = import_graph()
    bad = sorted(
        f"{m} -> {d}"
        for m, deps in graph.items()
        if not m.startswith("specsource.cli") and m != "specsource.__main__"  # entry points
        for d in deps
        if d.startswith("specsource.cli")
    )
    assert bad == []


def test_no_module_over_1000_lines():
    sizes = {m: len(p.read_text(encoding="utf-8").splitlines()) for m, p in MODULES.items()}
    assert {m: n for m, n in sizes.items() if n > 1000} == {}

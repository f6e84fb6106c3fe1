"""numba's on-disk cache, kept fresh for kernels that inline code from other modules.

numba keys a cached kernel by its own source file only (a SHA-256 of its contents in numba
0.68; its size and modification time before). Our kernels inline functions of other modules
(``inline="always"``: :mod:`specsource.sampling.order`, :mod:`~specsource.sampling.rng`,
:mod:`~specsource.sampling.kernels` …) and freeze the module constants they read. A change
to one of those leaves the kernels of the unchanged files stale: they would go on loading
the old machine code and write the old bytes. That happens to a developer who edits
``order.py``, and to a user whose upgrade changes ``order.py`` but not ``spectral.py``: pip
leaves the ``.nbi``/``.nbc`` files in ``__pycache__`` behind, and the unchanged file's hash
still matches.

:func:`register` puts locators in front of numba's own for the files of this package:
the same cache folders, with a stamp that adds :func:`sources_digest`: a SHA-256 of every
specsource module the file imports, and, through the imported modules that hold numba code,
of theirs in turn. Every module with a cached kernel imports this one before decorating it.
numba's locator list is internal (``numba.core.caching.CacheImpl._locator_classes``,
``_CacheImpl`` before 0.68); where it is missing numba keeps its own behaviour.
"""

from __future__ import annotations

import hashlib
import re
from functools import cache
from pathlib import Path
from typing import Any

__all__ = ["dependency_digest", "register", "sources_digest"]

_PACKAGE = Path(__file__).resolve().parent
_PLAIN = re.compile(r"^\s*import\s+specsource((?:\.\w+)+)", re.M)
_FROM = re.compile(r"^\s*from\s+specsource((?:\.\w+)*)\s+import\s+(\([^)]*\)|[^\n]*)", re.M)
_NAME = re.compile(r"(\w+)(?:\s+as\s+\w+)?")
_NUMBA = re.compile(r"^\s*(?:import numba|from numba)", re.M)


def _module_path(dotted: str, root: Path) -> Path | None:
    """The file of module ``specsource<dotted>`` under ``root`` (a module or a package's
    ``__init__``), or None."""
    base = root.joinpath(*dotted.strip(".").split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported(text: str, root: Path) -> set[Path]:
    """The package's modules a source imports (``import specsource.a``, ``from
    specsource.a import b``: ``a``, and ``a.b`` where that is a module)."""
    found = {_module_path(m, root) for m in _PLAIN.findall(text)}
    for module, names in _FROM.findall(text):
        if module:
            found.add(_module_path(module, root))
        names = names.split("#", 1)[0] if not names.startswith("(") else names
        for line in names.strip("()").splitlines():
            for name in _NAME.findall(line.split("#", 1)[0]):
                found.add(_module_path(f"{module}.{name}", root))
    return {p for p in found if p is not None}


def sources_digest(
    py_file: Path, root: Path, known: dict[Path, tuple[str, set[Path], bool]] | None = None
) -> str:
    """SHA-256 of the sources a module's kernels may depend on: the module, the
    specsource modules it imports, and in turn those imported by the imported modules
    that hold numba code (whose inlined functions and frozen constants reach its kernels).

    Parameters
    ----------
    py_file
        A module of the package.
    root
        The package's folder (``specsource/``).
    known
        Files already read, by path: their text, the modules they import and whether they
        hold numba code (filled in; default: read every file anew).

    Returns
    -------
    str
        Hex digest over the root-relative names and contents of those files.
    """
    known = {} if known is None else known

    def read(path: Path) -> tuple[str, set[Path], bool]:
        if path not in known:
            text = path.read_text(encoding="utf-8")
            known[path] = (text, _imported(text, root), _NUMBA.search(text) is not None)
        return known[path]

    todo = [py_file]
    seen = {py_file}
    while todo:
        for dep in read(todo.pop())[1]:
            if dep not in seen:
                seen.add(dep)
                if read(dep)[2]:
                    todo.append(dep)
    h = hashlib.sha256()
    for dep in sorted(seen):
        h.update(dep.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(read(dep)[0].encode())
        h.update(b"\0")
    return h.hexdigest()


@cache
def dependency_digest(py_file: str) -> str:
    """:func:`sources_digest` of a module of this package (once per process).

    Parameters
    ----------
    py_file
        The module's file.

    Returns
    -------
    str
    """
    return sources_digest(Path(py_file).resolve(), _PACKAGE, _KNOWN)


#: The package's sources read so far in this process: the kernel modules share most of
#: their dependencies (order.py, rng.py, kernels.py …), read and parsed once.
_KNOWN: dict[Path, tuple[str, set[Path], bool]] = {}


def _inside(py_file: str) -> bool:
    try:
        Path(py_file).resolve().relative_to(_PACKAGE)
    except (OSError, ValueError):
        return False
    return True


class _DependencyStamp:
    """Mixin for numba's source-file locators: our files only, stamped with their
    dependencies' digest."""

    _specsource = True
    _py_file: str

    def get_source_stamp(self) -> Any:
        return (super().get_source_stamp(), dependency_digest(self._py_file))  # type: ignore[misc]

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _inside(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


@cache
def register() -> bool:
    """Put the dependency-stamped locators first in numba's list (once per process).

    Returns
    -------
    bool
        Whether they are in place (False where numba's internals differ).
    """
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba is a dependency
        return False

    def named(name: str) -> Any:  # numba 0.68's names, or the older underscored ones
        return getattr(caching, name, None) or getattr(caching, "_" + name, None)

    impl = named("CacheImpl")
    classes = getattr(impl, "_locator_classes", None)
    bases = [
        named(n) for n in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    ]
    if not isinstance(classes, list) or not all(isinstance(b, type) for b in bases):
        return False  # pragma: no cover - another numba
    if not any(getattr(c, "_specsource", False) for c in classes):
        ours = [
            type(f"Specsource{b.__name__}", (_DependencyStamp, b), {"__module__": __name__})
            for b in bases
        ]
        classes[:0] = ours
    return True


register()

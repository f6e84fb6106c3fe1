"""numba's cache of our kernels is stamped with the sources they inline (specsource._numba_cache)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import specsource
import specsource._numba_cache as numba_cache

PACKAGE = Path(specsource.__file__).resolve().parent


def _tree(root: Path, files: dict[str, str]) -> Path:
    pkg = root / "specsource"
    for name, text in files.items():
        path = pkg / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    return pkg


FAKE = {
    "__init__.py": "",
    "kern.py": """
        import numba
        from specsource.lib import helper
        from specsource.sub import (
            inner,  # a submodule by name
            other as renamed,
        )
        import specsource.plain
        """,
    "lib.py": "import numba\nfrom specsource.deep import X\n",  # numba: its imports count
    "deep.py": "from specsource.far import Y\nX = 1\n",  # no numba: its imports do not
    "far.py": "Y = 2\n",
    "sub/__init__.py": "",
    "sub/inner.py": "A = 1\n",
    "sub/other.py": "B = 1\n",
    "plain.py": "C = 1\n",
    "unrelated.py": "D = 1\n",
}


def test_the_digest_covers_the_imports_and_the_numba_modules_imports(tmp_path):
    pkg = _tree(tmp_path, FAKE)
    kern = pkg / "kern.py"
    first = numba_cache.sources_digest(kern, pkg)
    assert re.fullmatch(r"[0-9a-f]{64}", first)
    changed = {}
    for name in FAKE:
        path = pkg / name
        before = path.read_text()
        path.write_text(before + "\n# edited\n")
        changed[name] = numba_cache.sources_digest(kern, pkg) != first
        path.write_text(before)
    assert numba_cache.sources_digest(kern, pkg) == first  # a pure function of the contents
    assert changed == {
        "__init__.py": False,  # nothing imports the package itself
        "kern.py": True,
        "lib.py": True,
        "deep.py": True,  # imported by a numba module
        "far.py": False,  # imported by a module without numba code
        "sub/__init__.py": True,  # ``from specsource.sub import …`` imports the package
        "sub/inner.py": True,
        "sub/other.py": True,
        "plain.py": True,
        "unrelated.py": False,
    }


def test_every_module_with_cached_kernels_registers_the_stamp_before_its_kernels():
    marker = "import specsource._numba_cache"
    with_kernels = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        first = re.search(r"^[^#\n]*njit\([^\n]*cache=True", text, re.M)  # a decorator
        if first is None or path.name == "_touch.py":  # the warm-up thread's: no imports
            continue
        with_kernels.append(path.relative_to(PACKAGE).as_posix())
        assert marker in text, path
        assert text.index(marker) < first.start(), path
    assert "sampling/spectral.py" in with_kernels and len(with_kernels) >= 12


def test_our_kernels_are_stamped_with_their_dependencies():
    from specsource.sampling import order, spectral

    loc = spectral._continuous._cache._impl.locator
    assert isinstance(loc, numba_cache._DependencyStamp)
    _own, deps = loc.get_source_stamp()
    assert deps == numba_cache.sources_digest(Path(spectral.__file__).resolve(), PACKAGE)
    assert deps != numba_cache.dependency_digest(order.__file__)
    assert loc.get_cache_path() == str(Path(spectral.__file__).parent / "__pycache__")


KERNEL = """
    import numba
    import specsource._numba_cache  # noqa: F401
    from specsource.helper import value

    @numba.njit(cache=True)
    def kernel():
        return value() + 1
"""
HELPER = """
    import numba

    @numba.njit(inline="always")
    def value():
        return {v}
"""


def test_a_changed_inlined_helper_recompiles_the_kernel_that_inlines_it(tmp_path):
    """The stale case numba alone does not catch: ``kernel.py`` unchanged, its cache index
    present, the helper it inlines edited (as a developer's edit or an upgrade does)."""
    pkg = _tree(tmp_path, {"__init__.py": "", "kernel.py": KERNEL, "helper.py": HELPER.format(v=1)})
    shutil.copy(numba_cache.__file__, pkg / "_numba_cache.py")
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(tmp_path)
    script = (
        "from specsource import kernel; "
        "print(type(kernel.kernel._cache._impl.locator).__name__, kernel.kernel())"
    )

    def run() -> str:
        done = subprocess.run(
            [sys.executable, "-c", script], env=env, cwd=tmp_path, capture_output=True,
            text=True, timeout=120, check=True,
        )  # fmt: skip
        return done.stdout.split()[-2] + " " + done.stdout.split()[-1]

    assert run() == "SpecsourceInTreeCacheLocator 2"
    assert list((pkg / "__pycache__").glob("kernel.kernel-*.nbi"))
    (pkg / "helper.py").write_text(textwrap.dedent(HELPER.format(v=41)), encoding="utf-8")
    assert run() == "SpecsourceInTreeCacheLocator 42"

"""The compile step of the kernels: ``njit`` with an on-disk cache that notices callee changes.

Every compiled function of :mod:`vp_model.kernels` is decorated with :func:`njit` (numba's
``njit(cache=True, nogil=True)``), so each helper is defined once and called from every
kernel that needs it (numba links a callee's code into its caller).

**Stale caches.**  numba keys a function's on-disk cache entry on the modification time
and size of the function's *own* source file only: a caller compiled with an old version
of a helper in another module would be loaded from the cache after the helper changed.
This module fixes that with a cache locator of its own (:class:`_StageLocator`, put first
in numba's locator list for the files of this package): the source stamp of a function is
the SHA-256 of the source text of its module *and of every module of this package that
module imports* (transitively, read from the import statements), so editing a helper
invalidates exactly the kernels that can call it, and nothing else.  The cache files sit
in ``vp_model/kernels/__pycache__`` (or under ``NUMBA_CACHE_DIR`` when that is set), as
numba's default would put them.

**Compiled or loaded.**  :func:`status` tells for named kernels whether numba compiled
them in this process or loaded them from the cache (numba's dispatcher statistics, not
timings), which :func:`vp_model.backend.record` puts in every result.

Importing this module imports numba: only :mod:`vp_model.backend`'s ``"numba"`` decision
leads here.
"""

from __future__ import annotations

import ast
import hashlib
import os

import numba
from numba.core import caching, config

__all__ = ["njit", "register", "status", "source_stamp", "KERNELS"]

_PKG_DIR = os.path.dirname(os.path.abspath(__file__))
_PKG_NAME = __name__.rsplit(".", 1)[0]  # "vp_model.kernels"
_STAMPS: dict = {}
#: name -> dispatcher of the kernels that drivers call (the entries of :func:`status`)
KERNELS: dict = {}
_SEEN: dict = {}
#: (path, mtime ns, size) -> the package files its module imports (:func:`_package_imports`)
_IMPORTS: dict = {}


def _module_file(name: str) -> str | None:
    """The source file of a module of this package (``vp_model.kernels.x``), or None."""
    if not name.startswith(_PKG_NAME + "."):
        return None
    rel = name[len(_PKG_NAME) + 1 :].split(".")
    path = os.path.join(_PKG_DIR, *rel) + ".py"
    if os.path.exists(path):
        return path
    path = os.path.join(_PKG_DIR, *rel, "__init__.py")
    return path if os.path.exists(path) else None


def _package_imports(path: str) -> set:
    """Files of this package that the module at ``path`` imports (relative or absolute); each file
    is parsed once per process and version (:data:`_IMPORTS`, keyed on its modification time and
    size: the stamps of the kernels share most of their imports; 285 parses without it for the
    package's 39 files, 2.6 s on a loaded 2-core machine, against 0.55 s)."""
    st = os.stat(path)
    key = (path, st.st_mtime_ns, st.st_size)
    got = _IMPORTS.get(key)
    if got is None:
        got = _IMPORTS[key] = frozenset(_parse_imports(path))
    return set(got)


def _parse_imports(path: str) -> set:
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), path)
    here = os.path.relpath(os.path.dirname(path), _PKG_DIR)
    parts = [] if here == "." else here.split(os.sep)
    base = [_PKG_NAME] + parts
    out = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                mod = ".".join(pkg + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names.append(mod)
            names.extend(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.extend(a.name for a in node.names)
        for n in names:
            f = _module_file(n)
            if f is not None:
                out.add(os.path.abspath(f))
    return out


def source_stamp(path: str) -> str:
    """SHA-256 (hex) of the module at ``path`` and of every package module it imports, transitively."""
    path = os.path.abspath(path)
    stamp = _STAMPS.get(path)
    if stamp is None:
        todo, seen = [path], set()
        while todo:
            p = todo.pop()
            if p in seen:
                continue
            seen.add(p)
            todo.extend(_package_imports(p) - seen)
        h = hashlib.sha256()
        for p in sorted(seen):
            h.update(os.path.relpath(p, _PKG_DIR).encode())
            with open(p, "rb") as fh:
                h.update(fh.read())
        stamp = _STAMPS[path] = h.hexdigest()
    return stamp


class _StageLocator(caching._CacheLocator):
    """numba cache locator for this package: source stamp = :func:`source_stamp` (see module text)."""

    def __init__(self, py_func, py_file):
        self._py_file = os.path.abspath(py_file)
        self._lineno = py_func.__code__.co_firstlineno
        if config.CACHE_DIR:
            self._cache_path = os.path.join(config.CACHE_DIR, self.get_suitable_cache_subpath(py_file))
        else:
            self._cache_path = os.path.join(os.path.dirname(self._py_file), "__pycache__")

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return source_stamp(self._py_file)

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        path = os.path.abspath(py_file)
        if not path.startswith(_PKG_DIR + os.sep) or not os.path.exists(path):
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


if _StageLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, _StageLocator)


def _announce() -> None:
    """The compile notice asked for before the kernels were imported (vp_model.backend)."""
    from .notice_request import REQUEST

    if REQUEST:
        from .compile_notice import install

        install(*REQUEST[0])


_announce()


def njit(fn=None, **options):
    """``numba.njit(cache=True, nogil=True, **options)`` for the functions of this package.

    Every function compiled here is registered under ``"<module>.<name>"`` (for example
    ``"static_newton.newton"``) for :func:`status`."""
    opts = {"cache": True, "nogil": True, "fastmath": False}
    opts.update(options)
    if fn is None:
        return lambda f: njit(f, **options)
    return register(f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__name__}", numba.njit(**opts)(fn))


def register(name: str, dispatcher):
    """Name a compiled function (its compile/load status appears in results)."""
    KERNELS[name] = dispatcher
    return dispatcher


def status(names=None) -> dict:
    """name -> ``"compiled"`` / ``"loaded"`` / ``"in memory"`` / ``"not run"`` for registered kernels.

    ``names=None``: every kernel this process has run so far.  From numba's dispatcher
    statistics: a cache miss in this process means numba compiled the kernel here; a hit
    means it was loaded from the on-disk cache.  A kernel reported once is ``"in memory"``
    afterwards (its later calls neither compile nor load).
    """
    if names is None:
        names = [n for n, d in KERNELS.items() if n in _SEEN or d.overloads]  # (not the signatures list)
    out = {}
    for n in names:
        d = KERNELS.get(n)
        if d is None:
            out[n] = "not registered"
            continue
        if n in _SEEN:
            out[n] = "in memory"
            continue
        st = d.stats
        misses = sum(st.cache_misses.values())
        hits = sum(st.cache_hits.values())
        if misses:
            out[n] = _SEEN[n] = "compiled"
        elif hits:
            out[n] = _SEEN[n] = "loaded"
        elif d.signatures:
            out[n] = _SEEN[n] = "compiled"  # compiled without the cache (cache disabled or unwritable)
        else:
            out[n] = "not run"
    return out

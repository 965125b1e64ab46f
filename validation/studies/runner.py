"""A small cached, resumable grid runner.

Each grid point's result is one JSON file, written atomically (temporary file in the
same directory, then :func:`os.replace`), in ``cache_dir/<study>/`` under a name keyed by
a hash of the study name, the point's parameters and a fingerprint of the code and the
design.  A rerun loads finished points and computes only the missing ones, so an
interrupted study resumes where it stopped; a code or design change starts afresh
(old files stay, unused).

With ``workers > 1`` the missing points of a grid run in a process pool (spawn start
method, so a worker imports the package afresh; one pool per runner, reused across grids
and closed by :meth:`GridRunner.close`).  The parent writes each point's record as its
result arrives, so an interrupted parallel run resumes like a serial one, and the results
come back in the order of ``points`` whatever the order of completion.  The point function
must then be picklable (a module-level function or a :func:`functools.partial` of one);
a grid whose function is not (a lambda or closure), or that is marked ``serial=True``
(timed points, memory-heavy points), runs serially in the parent, and
:attr:`GridRunner.serial_grids` says which and why.

A point function returns a JSON-serialisable dict.  Failures *inside* a point are the
point function's business (stability studies record them as data); an exception that
escapes is recorded as ``{"error": ...}`` and cached as well, unless it is a
:class:`KeyboardInterrupt`, which stops the run with finished points kept.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
import traceback
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable

from vp_model.results import to_jsonable

__all__ = ["GridRunner", "code_fingerprint", "point_key", "default_cache_dir", "CacheWarning", "SCHEMA_VERSION"]

#: Version of a cached point's record layout (``{"_schema", "params", ...}``); a record of
#: another version, of another shape, or unreadable is named in a warning and recomputed.
SCHEMA_VERSION = 1


class CacheWarning(UserWarning):
    """A cache entry was damaged or of the wrong shape and is recomputed."""


def default_cache_dir() -> Path:
    """The grid-point cache shared by ``vpfea validate`` and ``vpfea select``:
    ``$VPFEA_CACHE/validation`` if the variable is set, else ``~/.cache/vpfea/validation``."""
    base = os.environ.get("VPFEA_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "vpfea")
    return Path(base) / "validation"

#: Packages (and files) whose source text keys the cache: the models, the model adapter and
#: the cases.  The studies' aggregation code is not part of the key (editing a table does not
#: recompute the grid); a study that changes what a point computes changes its point
#: parameters (which key its cache entries).
FINGERPRINT_PACKAGES = ("vp_model", "fea_reference", "meshes", "validation/registry.py", "validation/cases.py")


def code_fingerprint(root: str | Path | None = None, packages: Iterable[str] = FINGERPRINT_PACKAGES) -> str:
    """sha256 (16 hex) over the ``*.py`` files of the model packages and the studies."""
    root = Path(root) if root else Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for pkg in packages:
        base = root / pkg
        files = [base] if base.is_file() else sorted(base.rglob("*.py"))
        for f in files:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def point_key(study: str, params: dict, fingerprint: str) -> str:
    blob = json.dumps({"study": study, "params": to_jsonable(params), "fp": fingerprint}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _call_point(fn: Callable[[dict], dict], p: dict) -> dict:
    """Run one point (in the parent or a worker), recording an escaping exception as data."""
    t0 = time.perf_counter()
    try:
        res = dict(fn(dict(p)))
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # recorded, never hidden
        res = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(limit=3)}
    res.setdefault("point_wall_time_s", time.perf_counter() - t0)
    return to_jsonable(res)


def _picklable(obj) -> str | None:
    """None if ``obj`` pickles (so a spawned worker can run it), else the reason."""
    import pickle

    try:
        pickle.dumps(obj)
    except Exception as exc:  # noqa: BLE001 -- pickling raises many kinds
        return f"{type(exc).__name__}: {exc}"
    return None


def _atomic_write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(to_jsonable(data), fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class GridRunner:
    """Run ``fn(point)`` over a list of parameter dicts with a per-point JSON cache.

    ``cache_dir`` None disables caching.  ``progress`` is a callable
    ``progress(iterable, total=, desc=)`` (e.g. tqdm) or None.
    Counters ``computed`` and ``loaded`` say what the last :meth:`run` did.
    """

    def __init__(self, cache_dir: str | Path | None, fingerprint: str | None = None, progress=None,
                 workers: int = 1):
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = workers
        self._pool = None
        #: (study, desc, reason) of every grid that ran serially although workers > 1
        self.serial_grids: list[tuple[str, str, str]] = []
        self.cache_dir = Path(cache_dir) if cache_dir else None
        self.fingerprint = fingerprint if fingerprint is not None else code_fingerprint()
        self.progress = progress
        self.computed = 0
        self.loaded = 0
        #: totals over every run of this runner
        self.total_computed = 0
        self.total_loaded = 0

    def path(self, study: str, params: dict) -> Path | None:
        if self.cache_dir is None:
            return None
        return self.cache_dir / study / f"{point_key(study, params, self.fingerprint)}.json"

    def artifact_path(self, study: str, params: dict, suffix: str) -> Path | None:
        """Where a grid point keeps a file beside its JSON record (None without a cache)."""
        p = self.path(study, params)
        if p is None:
            return None
        p.parent.mkdir(parents=True, exist_ok=True)
        return p.with_suffix(suffix)

    @staticmethod
    def _read(path: Path, params: dict) -> dict | None:
        """A cached record, or None (with a :class:`CacheWarning` naming the file) if it is
        unreadable, not a record of this point, or of another schema version."""
        try:
            with open(path, encoding="utf-8") as fh:
                rec = json.load(fh)
        except (OSError, ValueError) as exc:         # ValueError: bad JSON, bad bytes
            why = f"unreadable ({type(exc).__name__})"
        else:
            if not isinstance(rec, dict):
                why = f"a JSON {type(rec).__name__}, not a record"
            elif rec.get("_schema") != SCHEMA_VERSION:
                why = f"schema {rec.get('_schema')!r}, expected {SCHEMA_VERSION}"
            elif rec.get("params") != to_jsonable(params):
                why = "a record of another grid point"
            else:
                return rec
        warnings.warn(f"cache entry {path} is {why}; recomputing it", CacheWarning, stacklevel=3)
        return None

    def _executor(self):
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             mp_context=multiprocessing.get_context("spawn"))
        return self._pool

    def close(self) -> None:
        """Shut the worker pool down (a later parallel run starts a new one)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _store(self, study: str, p: dict, res: dict) -> dict:
        rec = to_jsonable({"_schema": SCHEMA_VERSION, "params": p, **res})
        path = self.path(study, p)
        if path is not None:
            _atomic_write_json(path, rec)
        self.computed += 1
        self.total_computed += 1
        return rec

    def run(self, study: str, points: list[dict], fn: Callable[[dict], dict], desc: str | None = None,
            serial: bool = False) -> list[dict]:
        """Results in the order of ``points``; each is ``{"params": point, **fn(point)}``.

        ``serial=True`` keeps this grid out of the worker pool (points that are timed, or
        too big in memory to run two at once)."""
        self.computed = self.loaded = 0
        out: list[dict | None] = [None] * len(points)
        todo: list[int] = []
        for i, p in enumerate(points):
            path = self.path(study, p)
            if path is not None and path.exists():
                rec = self._read(path, p)
                if rec is not None:
                    out[i] = rec
                    self.loaded += 1
                    self.total_loaded += 1
                    continue
            todo.append(i)
        parallel = self.workers > 1 and len(todo) > 1
        if parallel:
            why = "marked serial" if serial else _picklable(fn)
            if why:
                self.serial_grids.append((study, desc or study, why))
                parallel = False
        bar = None
        if self.progress is not None:
            bar = self.progress(range(len(points)), total=len(points), desc=desc or study, leave=False)
        if bar is not None and hasattr(bar, "update"):      # tqdm: count as points finish
            ticks = None

            def tick(n: int = 1) -> None:
                if n > 0:
                    bar.update(n)
        else:
            ticks = iter(bar) if bar is not None else None

            def tick(n: int = 1) -> None:
                if ticks is not None:
                    for _ in range(n):
                        next(ticks, None)

        tick(len(points) - len(todo))
        if not parallel:
            for i in todo:
                out[i] = self._store(study, points[i], _call_point(fn, points[i]))
                tick()
        else:
            from concurrent.futures import as_completed

            pool = self._executor()
            futures = {pool.submit(_call_point, fn, points[i]): i for i in todo}
            try:
                for fut in as_completed(futures):
                    i = futures[fut]
                    try:
                        res = fut.result()
                    except Exception as exc:  # a worker that died (e.g. killed for memory)
                        res = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(limit=3)}
                        out[i] = to_jsonable({"_schema": SCHEMA_VERSION, "params": points[i], **res})
                        self.computed += 1
                        self.total_computed += 1     # not cached: a rerun tries it again
                    else:
                        out[i] = self._store(study, points[i], res)
                    tick()
            except BaseException:
                for f in futures:
                    f.cancel()
                self.close()
                raise
        if ticks is not None:
            tick(len(points))       # exhaust the bar so it closes
        elif bar is not None and hasattr(bar, "close"):
            bar.close()
        return out  # type: ignore[return-value]

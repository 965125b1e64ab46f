"""A small cached, resumable grid runner: :class:`GridRunner`.

The runner looks every point up in the point cache (:mod:`validation.execution.cache`: one
JSON record per point, keyed by the study, the point's parameters and a fingerprint of the
code and the design) and computes only the missing ones, so an interrupted study resumes
where it stopped.

Where the missing points run is an executor (:mod:`validation.execution.executors`):
serially in this process (the default), a local process pool (``workers > 1``, spawn start
method, one pool per runner reused across grids), or Dask (``executor=DaskExecutor(...)``,
:mod:`validation.execution.dask_executor`: a LocalCluster or an existing scheduler).
Whichever it is, the client process writes each
point's record as its result arrives, so an interrupted parallel run resumes like a serial
one, and the results come back in the order of ``points`` whatever the order of completion.
The point function must then be picklable (a module-level function or a
:func:`functools.partial` of one); a grid whose function is not (a lambda or closure), that
is marked ``serial=True`` (timed points: they run alone in the client so their timings are
not distorted), or whose ``memory_gb`` the executor cannot place, runs serially in the
parent, and :attr:`GridRunner.serial_grids` says which and why.

A point function returns a JSON-serialisable dict.  Failures *inside* a point are the
point function's business (stability studies record them as data); an exception that
escapes is recorded as ``{"error": ...}`` and cached as well, unless it is a
:class:`KeyboardInterrupt`, which stops the run with finished points kept (pending pool or
Dask tasks are cancelled).  A point computed in this process while a signal was pending (its
:class:`KeyboardInterrupt` swallowed by a library, see :mod:`validation.execution.interrupts`)
is not cached either: the run stops before it.  A point that never comes back (its worker process died, a Dask
task ended in ``KilledWorker`` after its retries) is recorded as ``{"error": ...}`` in the
results but not cached, so a rerun tries it again: no point is ever lost.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from vp_model.results import to_jsonable

from . import interrupts
from .cache import SCHEMA_VERSION, atomic_write_json, code_fingerprint, point_key, read_record
from .executors import Executor, ProcessExecutor, SerialExecutor, call_point
from .interrupts import sigint_deferred

__all__ = ["GridRunner"]


def _picklable(obj) -> str | None:
    """None if ``obj`` pickles (so a spawned worker can run it), else the reason."""
    import pickle

    try:
        pickle.dumps(obj)
    except Exception as exc:  # noqa: BLE001 -- pickling raises many kinds
        return f"{type(exc).__name__}: {exc}"
    return None


class GridRunner:
    """Run ``fn(point)`` over a list of parameter dicts with a per-point JSON cache.

    ``cache_dir`` None disables caching.  ``progress`` is a callable
    ``progress(iterable, total=, desc=)`` (e.g. tqdm) or None.  ``executor`` says where
    missing points run (:mod:`validation.execution.executors`); without it ``workers > 1`` is
    a local process pool and ``workers == 1`` serial.  The runner owns the executor and
    closes it in :meth:`close` (or at the end of a ``with`` block).
    Counters ``computed`` and ``loaded`` say what the last :meth:`run` did.
    """

    def __init__(
        self,
        cache_dir: str | Path | None,
        fingerprint: str | None = None,
        progress=None,
        workers: int = 1,
        executor: Executor | None = None,
    ):
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        if executor is None:
            executor = ProcessExecutor(workers) if workers > 1 else SerialExecutor()
        self.executor = executor
        self.workers = getattr(executor, "workers", None) or getattr(executor, "n_workers", None) or workers
        #: (study, desc, reason) of every grid that ran serially although the executor is parallel
        self.serial_grids: list[tuple[str, str, str]] = []
        self.cache_dir = Path(cache_dir) if cache_dir else None
        self.fingerprint = fingerprint if fingerprint is not None else code_fingerprint()
        self.progress = progress
        self.computed = 0
        self.loaded = 0
        #: totals over every run of this runner
        self.total_computed = 0
        self.total_loaded = 0
        #: points that never came back (dead worker) over every run: recorded, not cached
        self.total_lost = 0
        #: the open study's progress bar (:meth:`study_progress`): grids count into it
        self._study: dict | None = None
        #: called (in order) by every :meth:`close` before the executor shuts down (:meth:`on_close`)
        self._on_close: list[Callable[[], None]] = []

    @property
    def _pool(self):
        """The process pool, if the executor is one and it is running (None otherwise)."""
        return getattr(self.executor, "_pool", None)

    @property
    def parallel(self) -> bool:
        return bool(self.executor.parallel)

    def describe(self) -> str:
        """Where the points run, as a phrase ("in a pool of 2 worker processes", ...)."""
        return self.executor.describe()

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

    @contextmanager
    def study_progress(self, desc: str):
        """One progress bar for a whole study: every grid run inside the block adds its points to
        it (the grid's name shown after the counts), instead of a bar per grid.  The bar opens at
        the first grid with points (a study that runs none shows none); a study run inside
        another (``ctx.need``) counts into the outer study's bar."""
        if self.progress is None or self._study is not None:
            yield
            return
        st = self._study = {"desc": desc, "bar": None, "plain": False}
        try:
            yield
        finally:
            bar = st["bar"]
            self._study = None
            if bar is not None and hasattr(bar, "close"):
                bar.close()

    def _study_bar(self, n_points: int, desc: str | None):
        """The open study's bar, grown by ``n_points`` (None without one, or if it cannot grow)."""
        st = self._study
        if st is None or st["plain"] or n_points == 0:
            return None
        bar = st["bar"]
        if bar is None:
            bar = self.progress(None, total=n_points, desc=st["desc"], leave=True)
            if not hasattr(bar, "update"):  # a plain iterator wrapper cannot grow: a bar per grid
                st["plain"] = True
                return None
            if hasattr(bar, "unit"):
                bar.unit = " points"
            st["bar"] = bar
        else:
            bar.total = (bar.total or 0) + n_points
        if hasattr(bar, "set_postfix_str"):
            bar.set_postfix_str(desc or "", refresh=False)
        if hasattr(bar, "refresh"):
            bar.refresh()
        return bar

    def on_close(self, fn: Callable[[], None]) -> None:
        """Call ``fn()`` at every :meth:`close`, before the executor shuts down (``vpfea validate``
        waits there for the figures written in a worker process: the report closes its runner
        before it reads them)."""
        self._on_close.append(fn)

    def close(self) -> None:
        """Run the :meth:`on_close` hooks, shut the executor's pool or cluster down (a later
        parallel run starts a new one)."""
        try:
            for fn in self._on_close:
                fn()
        finally:
            self.executor.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _store(self, study: str, p: dict, res: dict) -> dict:
        rec = to_jsonable({"_schema": SCHEMA_VERSION, "params": p, **res})
        path = self.path(study, p)
        if path is not None:
            with sigint_deferred():  # a Ctrl-C mid-write lands after it: no stray temporary file
                atomic_write_json(path, rec)
        self.computed += 1
        self.total_computed += 1
        return rec

    def _lost(self, p: dict, exc: BaseException) -> dict:
        """A point that never came back: recorded as a failure, not cached (a rerun retries it)."""
        tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__, limit=3))
        self.computed += 1
        self.total_computed += 1
        self.total_lost += 1
        return to_jsonable(
            {
                "_schema": SCHEMA_VERSION,
                "params": p,
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": tb,
                "lost": True,
            }
        )

    def _plan(
        self, study: str, desc: str | None, fn, serial: bool, memory_gb: float | None, n_todo: int
    ) -> tuple[bool, dict | None]:
        """(send the missing points to the executor?, the Dask resources their tasks need)."""
        ex = self.executor
        if not ex.parallel or n_todo < ex.min_points:
            return False, None
        why = "marked serial" if serial else _picklable(fn)
        resources = None
        if not why:
            why, resources = ex.placement(memory_gb)
        if why:
            self.serial_grids.append((study, desc or study, why))
            return False, None
        return True, resources

    def run(
        self,
        study: str,
        points: list[dict],
        fn: Callable[[dict], dict],
        desc: str | None = None,
        serial: bool = False,
        memory_gb: float | None = None,
    ) -> list[dict]:
        """Results in the order of ``points``; each is ``{"params": point, **fn(point)}``.

        ``serial=True`` keeps this grid in the client process, one point at a time (timed
        points, whose timings a busy machine would distort).  ``memory_gb`` declares what one
        point needs in memory (solid meshes): the executor places at most as many at once as
        its workers declare room for, or runs the grid in the client (see
        :mod:`validation.execution.executors`)."""
        self.computed = self.loaded = 0
        out: list[dict | None] = [None] * len(points)
        todo: list[int] = []
        for i, p in enumerate(points):
            path = self.path(study, p)
            if path is not None and path.exists():
                rec = read_record(path, p)
                if rec is not None:
                    out[i] = rec
                    self.loaded += 1
                    self.total_loaded += 1
                    continue
            todo.append(i)
        parallel, resources = self._plan(study, desc, fn, serial, memory_gb, len(todo))
        bar = own = None
        if self._study is not None:  # inside a study: its one bar counts this grid's points
            bar = self._study_bar(len(points), desc or study)
        plain = self._study is None or self._study["plain"]
        if bar is None and plain and self.progress is not None and points:
            bar = own = self.progress(range(len(points)), total=len(points), desc=desc or study, leave=False)
        if bar is not None and hasattr(bar, "update"):  # tqdm: count as points finish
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
                interrupts.check()  # a Ctrl-C whose exception a library swallowed stops here
                res = call_point(fn, points[i])
                interrupts.check()  # computed while an interrupt was pending: not cached
                out[i] = self._store(study, points[i], res)
                tick()
        else:
            jobs = [(i, f"vpfea-{study}-{point_key(study, points[i], self.fingerprint)}", fn, points[i]) for i in todo]
            try:
                for i, res in self.executor.run(jobs, resources):  # as points finish
                    if isinstance(res, BaseException):
                        out[i] = self._lost(points[i], res)
                    else:
                        out[i] = self._store(study, points[i], res)
                    tick()
            except BaseException:
                self.executor.abort()
                raise
        if ticks is not None:
            tick(len(points))  # exhaust the bar so it closes
        elif own is not None and hasattr(own, "close"):  # a study's bar is closed by study_progress
            own.close()
        return out  # type: ignore[return-value]

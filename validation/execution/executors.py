"""Where a grid's missing points run: the executor protocol, this process, a local process pool.

:class:`~validation.execution.runner.GridRunner` owns the cache; an executor only computes.
It receives jobs ``(job_id, key, fn, point)`` and yields ``(job_id, outcome)`` as points
*finish* (any order), where ``outcome`` is the dict :func:`call_point` returned (an
exception inside the point function is already recorded there as ``{"error": ...}``) or an
exception instance when the point never came back (its worker died, it was cancelled).
The runner writes every finished point into the cache itself, in the client process,
atomically, so whichever executor ran it a run can be interrupted, resumed and split
between machines sharing the cache directory.

Executors
---------
:class:`SerialExecutor`
    Nothing leaves this process (the default; a fresh install needs no cluster).
:class:`ProcessExecutor`
    A ``spawn`` :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers`` processes on
    this machine (one pool per runner, started at the first parallel grid).
:class:`~validation.execution.dask_executor.DaskExecutor`
    Grid points as Dask tasks on an existing scheduler or on a LocalCluster started here
    (retries, dead workers and worker resources: :mod:`validation.execution.dask_executor`).

Memory-heavy grids (``GridRunner.run(..., memory_gb=G)``)
--------------------------------------------------------
A grid that declares the memory ``G`` (GB) one point needs is placed by the executor's
:meth:`Executor.placement`: in a process pool if ``workers * G`` fits in this machine's
physical memory, else serially in the parent; on Dask by the worker resource ``MEMORY_GB``
(:mod:`validation.execution.dask_executor`).
"""

from __future__ import annotations

import os
import time
import traceback
from collections.abc import Callable, Iterator
from typing import Any

from vp_model.results import to_jsonable

from .interrupts import interrupted, requested, sigint_deferred

__all__ = ["call_point", "Executor", "SerialExecutor", "ProcessExecutor", "ExecutorError", "physical_memory_gb"]

Job = tuple[Any, str, Callable[[dict], dict], dict]  # (job_id, key, fn, point)


class ExecutorError(ValueError):
    """An executor that cannot be used (no scheduler at the address, bad worker count).
    ``flag`` names the command-line flag that asked for it (set by the CLI helper)."""

    def __init__(self, message: str, flag: str | None = None):
        super().__init__(message)
        self.flag = flag


def call_point(fn: Callable[[dict], dict], p: dict) -> dict:
    """Run one point (in the client, a pool process or a Dask worker), recording an
    escaping exception as data (``{"error", "traceback"}``); ``point_wall_time_s`` is set."""
    t0 = time.perf_counter()
    try:
        res = dict(fn(dict(p)))
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # recorded, never hidden
        if interrupted(exc):  # a wrapped Ctrl-C, or any failure while a signal is pending
            raise (requested() or KeyboardInterrupt()) from exc
        res = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(limit=3)}
    res.setdefault("point_wall_time_s", time.perf_counter() - t0)
    return to_jsonable(res)


def physical_memory_gb() -> float | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e9
    except (ValueError, OSError, AttributeError):
        return None


class Executor:
    """Base: ``parallel`` False means the runner computes the points itself, in order."""

    name = "serial"
    parallel = False
    #: fewer missing points than this run in the client (a pool or cluster is not started
    #: for one point)
    min_points = 2

    def describe(self) -> str:
        return "serially in this process"

    def placement(self, memory_gb: float | None) -> tuple[str | None, dict | None]:
        """``(reason, resources)``: a reason to run a grid needing ``memory_gb`` per point
        in the client instead (None: send it out), and the Dask resources its tasks need."""
        return None, None

    def run(self, jobs: list[Job], resources: dict | None = None) -> Iterator[tuple[Any, Any]]:
        raise NotImplementedError

    def abort(self) -> None:
        """Cancel what is pending (after an interrupt); finished points are already stored."""

    def close(self) -> None:
        """Release the pool or cluster (a later parallel grid starts a new one)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SerialExecutor(Executor):
    """Every point in the client process, in point order."""


class ProcessExecutor(Executor):
    """A ``spawn`` process pool of ``workers`` processes on this machine."""

    name = "processes"
    parallel = True

    def __init__(self, workers: int):
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ExecutorError(f"workers must be an integer >= 1, got {workers!r}", "--workers")
        self.workers = workers
        self._pool = None
        self._futures: list = []

    def describe(self) -> str:
        return f"in a pool of {self.workers} worker processes"

    def placement(self, memory_gb):
        mem = physical_memory_gb()
        if memory_gb and mem is not None and self.workers * memory_gb > mem:
            return (f"memory: {self.workers} workers x {memory_gb:g} GB > {mem:.0f} GB of RAM", None)
        return None, None

    def _executor(self):
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"), initializer=_ignore_sigint
            )
        return self._pool

    def run(self, jobs, resources=None):
        from concurrent.futures import as_completed

        pool = self._executor()
        futures = {pool.submit(call_point, fn, p): jid for jid, _key, fn, p in jobs}
        self._futures = list(futures)
        broken = False
        for fut in as_completed(futures):
            try:
                out = fut.result()
            except Exception as exc:  # a worker that died (e.g. killed for memory): the pool is broken
                out, broken = exc, True
            yield futures[fut], out
        self._futures = []
        if broken:  # the next grid gets a fresh pool
            self.close()

    def abort(self) -> None:
        """Cancel the queued points and stop the workers at once (their running points are lost,
        not cached: a rerun computes them)."""
        for f in self._futures:
            f.cancel()
        self._futures = []
        pool = self._pool
        if pool is not None:
            for proc in list((getattr(pool, "_processes", None) or {}).values()):
                try:
                    proc.terminate()
                except Exception:  # noqa: BLE001 -- already gone
                    pass
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            with sigint_deferred():  # a second Ctrl-C waits for the pool to stop
                self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _ignore_sigint() -> None:
    """Initializer of the pool's processes: a terminal's Ctrl-C reaches the whole process group;
    the parent stops the pool, while a worker taking it would print a traceback of its own."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)

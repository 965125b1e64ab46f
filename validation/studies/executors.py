"""Where a grid's missing points run: this process, a local process pool, or Dask.

:class:`~validation.studies.runner.GridRunner` owns the cache; an executor only computes.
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
:class:`DaskExecutor`
    A :class:`distributed.Client` to an existing scheduler (``address``; e.g. one started
    with ``dask scheduler`` / ``dask worker`` or by dask-jobqueue), or to a
    ``LocalCluster(n_workers=N, threads_per_worker=1, processes=True)`` that the executor
    starts at the first parallel grid and closes in :meth:`close`.  Each point is one task
    whose Dask key is ``vpfea-<study>-<cache key>``: the same point is never two tasks, even
    when two clients share a scheduler.  ``retries`` re-runs a task that raised on the worker
    side (e.g. the point function could not be unpickled there); a task whose worker *died*
    is rescheduled by the scheduler up to ``distributed.scheduler.allowed-failures`` times
    (default 3; the executor sets it for the LocalCluster it starts, an external scheduler
    keeps its own configuration), then comes back as ``KilledWorker``, which the runner
    records as a failure of that point and does not cache (a rerun tries again).  The
    scheduler counts a death against every task the worker was holding, so a point queued
    behind one that kills its worker may end as ``KilledWorker`` too: it is recorded the same
    way, never dropped.

Memory-heavy grids (``GridRunner.run(..., memory_gb=G)``)
--------------------------------------------------------
A grid that declares the memory ``G`` (GB) one point needs is placed as follows:

* Dask: the tasks require the worker resource ``{"MEMORY_GB": G}``, so a worker declaring
  ``MEMORY_GB=M`` runs at most ``floor(M / G)`` of them at once.  The LocalCluster started
  here declares ``MEMORY_GB`` = its per-worker memory limit.  Workers of an external
  cluster declare it with ``dask worker ... --resources MEMORY_GB=16``.  A task that
  requires a resource no worker has would wait forever, so before submitting the executor
  reads ``client.scheduler_info()``: if no connected worker declares ``MEMORY_GB >= G``, the
  grid runs in the client process instead, one point at a time (listed in
  ``GridRunner.serial_grids`` with the reason).  Workers that join later are not waited for;
  a grid whose only capable worker dies waits until another one joins.
* process pool: the grid runs in the pool if ``workers * G`` fits in this machine's
  physical memory, else serially in the parent.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
import traceback
import warnings
from typing import Any, Callable, Iterable, Iterator

from vp_model.results import to_jsonable

__all__ = ["call_point", "Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "ExecutorError",
           "dask_available", "physical_memory_gb"]

Job = tuple[Any, str, Callable[[dict], dict], dict]         # (job_id, key, fn, point)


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
        if _interrupted(exc):
            raise KeyboardInterrupt from exc
        res = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(limit=3)}
    res.setdefault("point_wall_time_s", time.perf_counter() - t0)
    return to_jsonable(res)


def _interrupted(exc: BaseException) -> bool:
    """Is a Ctrl-C behind ``exc``?  A KeyboardInterrupt raised inside a callback of compiled code
    comes back wrapped: numba's dispatcher reports "SystemError: ... returned a result with an
    exception set" with the interrupt as its context (a Ctrl-C while a cached kernel unpickles
    its constants).  Recording that as a failed point would swallow the Ctrl-C."""
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


@contextlib.contextmanager
def _sigint_deferred(mask: bool = False):
    """Hold Ctrl-C back during a blocking Dask call (a result fetch, a cluster start): an
    interrupt inside one leaves half-done state that distributed reports with a traceback.
    A Ctrl-C meanwhile is raised as :class:`KeyboardInterrupt` when the block ends.  With
    ``mask`` SIGINT is also blocked at the thread level, so the processes and threads started
    meanwhile (a LocalCluster's workers) inherit the blocked signal and a terminal's Ctrl-C,
    which reaches the whole process group, does not kill them: the client shuts them down."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list = []
    old_handler = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    old_mask = None
    if mask and hasattr(signal, "pthread_sigmask"):
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if old_mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)     # a pending SIGINT lands in `caught`
        signal.signal(signal.SIGINT, old_handler)
    if caught:
        raise KeyboardInterrupt


def dask_available() -> bool:
    """True if ``distributed`` imports (the ``auto`` executor then uses a LocalCluster)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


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

            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             mp_context=multiprocessing.get_context("spawn"))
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
        if broken:          # the next grid gets a fresh pool
            self.close()

    def abort(self) -> None:
        for f in self._futures:
            f.cancel()
        self._futures = []
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor(Executor):
    """Grid points as Dask tasks, on an existing scheduler or a LocalCluster started here.

    ``address`` (e.g. ``tcp://10.0.0.5:8786``) connects to a running scheduler, waiting at
    most ``timeout`` seconds for it to answer (:class:`ExecutorError` otherwise); without
    it a ``LocalCluster`` of ``n_workers`` single-threaded worker processes is started at the
    first parallel grid (or by :meth:`connect`) and closed by :meth:`close`.  See the module
    docstring for retries, dead workers and memory-heavy grids.
    """

    name = "dask"
    parallel = True

    def __init__(self, address: str | None = None, n_workers: int | None = None, timeout: float = 10.0,
                 retries: int = 2, allowed_failures: int = 3):
        if address is None:
            n_workers = 1 if n_workers is None else n_workers
            if not isinstance(n_workers, int) or isinstance(n_workers, bool) or n_workers < 1:
                raise ExecutorError(f"workers must be an integer >= 1, got {n_workers!r}", "--workers")
        if not dask_available():
            raise ExecutorError("the Dask executor needs dask[distributed] (pip install 'dask[distributed]')",
                                "--scheduler" if address else "--executor")
        self.address = address
        self.n_workers = n_workers
        self.timeout = timeout
        self.retries = retries
        self.allowed_failures = allowed_failures
        self.client = None
        self.cluster = None
        self._futures: list = []
        self._failed: dict[str, int] = {}         # cache key -> times its task failed
        self._warned_empty = False
        # a one-point grid still goes to an external cluster (this machine may be a small login
        # node); a LocalCluster is not started for one point
        self.min_points = 2 if address is None else 1

    def describe(self) -> str:
        if self.address:
            return f"as Dask tasks on the scheduler at {self.address}"
        return f"as Dask tasks on a LocalCluster of {self.n_workers} worker processes"

    def connect(self):
        """The :class:`distributed.Client` (connecting, or starting the LocalCluster, once)."""
        if self.client is not None:
            return self.client
        import dask
        from distributed import Client, LocalCluster

        if self.address:
            self._probe()
            try:
                with _sigint_deferred(mask=True):
                    self.client = Client(self.address, timeout=self.timeout, set_as_default=False)
            except Exception as exc:  # noqa: BLE001 -- answered the probe, then failed the handshake
                raise ExecutorError(f"cannot connect a Dask client to {self.address} ({type(exc).__name__}: "
                                    f"{_first_line(exc)})", "--scheduler") from None
        else:
            mem = physical_memory_gb()
            per_worker = (mem / self.n_workers) if mem else None
            kwargs: dict = {}
            if per_worker:
                kwargs["resources"] = {"MEMORY_GB": round(per_worker, 3)}
            with _sigint_deferred(mask=True):
                with dask.config.set({"distributed.scheduler.allowed-failures": self.allowed_failures}):
                    # silence_logs: the workers' and scheduler's warnings (a cancelled task at Ctrl-C,
                    # a port taken) would interleave with the progress bars; errors still show
                    self.cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                                silence_logs=logging.ERROR,
                                                # no dashboard; its HTTP routes on a free port (8787 may be taken)
                                                dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                                                **kwargs)
                self.client = Client(self.cluster, set_as_default=False)
        return self.client

    def _probe(self) -> None:
        """Open one connection to the scheduler (so a wrong address fails fast and clearly,
        without a half-built Client)."""
        import asyncio

        from distributed.comm import connect, parse_address

        try:
            parse_address(self.address, strict=True)
        except (ValueError, TypeError) as exc:
            raise ExecutorError(f"{self.address!r} is not a scheduler address ({_first_line(exc)}); "
                                f"expected e.g. tcp://127.0.0.1:8786", "--scheduler") from None

        async def probe():
            comm = await connect(self.address, timeout=self.timeout)
            await comm.close()

        try:
            asyncio.run(probe())
        except Exception as exc:  # noqa: BLE001 -- OSError, TimeoutError, CommClosedError
            raise ExecutorError(f"no Dask scheduler answered at {self.address} within {self.timeout:g} s "
                                f"({type(exc).__name__}: {_first_line(exc)})", "--scheduler") from None

    def workers_info(self) -> dict:
        return dict(self.connect().scheduler_info(n_workers=-1).get("workers", {}))

    def placement(self, memory_gb):
        if not memory_gb:
            return None, None
        caps = [float((w.get("resources") or {}).get("MEMORY_GB", 0)) for w in self.workers_info().values()]
        if any(c >= memory_gb for c in caps):
            return None, {"MEMORY_GB": memory_gb}
        have = f"the largest declares {max(caps):g}" if any(caps) else "none declares it"
        return (f"memory: no Dask worker declares MEMORY_GB >= {memory_gb:g} ({have}; "
                f"start workers with --resources MEMORY_GB=<GB>)", None)

    def run(self, jobs, resources=None):
        from distributed import as_completed

        client = self.connect()
        if self.address and not self._warned_empty and not self.workers_info():
            self._warned_empty = True
            warnings.warn(f"no Dask worker is connected to {self.address} yet; the points wait for one",
                          RuntimeWarning, stacklevel=3)
        by_key: dict[str, list] = {}
        first: dict[str, tuple] = {}
        for jid, key, fn, p in jobs:
            by_key.setdefault(key, []).append(jid)
            first.setdefault(key, (fn, p))
        futures = {}
        for key, (fn, p) in first.items():
            # a key that failed before may still be known (erred) to the scheduler: a fresh one
            task_key = key if key not in self._failed else f"{key}-retry{self._failed[key]}"
            fut = client.submit(call_point, fn, p, key=task_key, pure=False, retries=self.retries,
                                resources=resources)
            futures[fut] = (key, by_key[key])
        self._futures = list(futures)
        pending = as_completed(futures, loop=client.loop)
        for fut in pending:
            if fut.status not in ("finished", "error", "cancelled"):
                # "lost": it finished on a worker that died before the result was fetched; the
                # scheduler computes it again (the client still wants it), so wait for it again
                pending.add(fut)
                continue
            with _sigint_deferred():          # Ctrl-C waits for this fetch, then stops the loop
                if fut.status == "finished":
                    try:
                        out = fut.result()
                    except Exception as exc:  # noqa: BLE001 -- the result could not be fetched
                        out = exc
                elif fut.status == "error":
                    out = fut.exception()     # KilledWorker after repeated worker deaths, a worker-side error
                    if not isinstance(out, BaseException):
                        out = RuntimeError(f"task {fut.key} failed")
                else:
                    out = RuntimeError(f"task {fut.key} {fut.status}")
            key, jids = futures[fut]
            if isinstance(out, BaseException):
                self._failed[key] = self._failed.get(key, 0) + 1
            for jid in jids:
                yield jid, out
            fut.release()
        self._futures = []

    def abort(self) -> None:
        if self.client is not None and self._futures:
            try:
                self.client.cancel(self._futures)
            except Exception:  # noqa: BLE001 -- the connection may be gone already
                pass
        self._futures = []

    def close(self) -> None:
        self.abort()
        if self.client is not None:
            try:
                self.client.close()
            finally:
                self.client = None
        if self.cluster is not None:
            try:
                self.cluster.close()
            finally:
                self.cluster = None

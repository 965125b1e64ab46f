"""The Dask executor: grid points as Dask tasks, on an existing scheduler or a LocalCluster.

:class:`DaskExecutor` follows the protocol of :mod:`validation.execution.executors`.  It holds a
:class:`distributed.Client` to an existing scheduler (``address``; e.g. one started with
``dask scheduler`` / ``dask worker`` or by dask-jobqueue), or to a
``LocalCluster(n_workers=N, threads_per_worker=1, processes=True)`` that the executor starts at
the first parallel grid and closes in :meth:`~DaskExecutor.close`.  Each point is one task whose
Dask key is ``vpfea-<study>-<cache key>``: the same point is never two tasks, even when two
clients share a scheduler.  ``retries`` re-runs a task that raised on the worker side (e.g. the
point function could not be unpickled there); a task whose worker *died* is rescheduled by the
scheduler up to ``distributed.scheduler.allowed-failures`` times (default 3; the executor sets it
for the LocalCluster it starts, an external scheduler keeps its own configuration), then comes
back as ``KilledWorker``, which the runner records as a failure of that point and does not cache
(a rerun tries again).  The scheduler counts a death against every task the worker was holding,
so a point queued behind one that kills its worker may end as ``KilledWorker`` too: it is
recorded the same way, never dropped.

Memory-heavy grids (``GridRunner.run(..., memory_gb=G)``): the tasks require the worker
resource ``{"MEMORY_GB": G}``, so a worker declaring ``MEMORY_GB=M`` runs at most
``floor(M / G)`` of them at once.  The LocalCluster started here declares ``MEMORY_GB`` = its
per-worker memory limit.  Workers of an external cluster declare it with
``dask worker ... --resources MEMORY_GB=16``.  A task that requires a resource no worker has
would wait forever, so before submitting the executor reads ``client.scheduler_info()``: if no
connected worker declares ``MEMORY_GB >= G``, the grid runs in the client process instead, one
point at a time (listed in ``GridRunner.serial_grids`` with the reason).  Workers that join
later are not waited for; a grid whose only capable worker dies waits until another one joins.
"""

from __future__ import annotations

import logging
import warnings

from .executors import Executor, ExecutorError, call_point, physical_memory_gb
from .interrupts import sigint_deferred

__all__ = ["DaskExecutor", "dask_available", "MAX_RESUBMISSIONS"]

#: times a task that comes back "cancelled" without this run cancelling it is submitted again
#: under a fresh key before it counts as lost
MAX_RESUBMISSIONS = 3


def dask_available() -> bool:
    """True if ``distributed`` imports (the ``auto`` executor then uses a LocalCluster)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


class _ShutdownHeartbeat(logging.Filter):
    """Drop a LocalCluster worker's "Failed to communicate with scheduler during heartbeat"
    record: that scheduler lives in the client process, so the failure is the client's own
    shutdown (a Ctrl-C, SIGTERM) racing the heartbeat (dask/distributed#7192), and its traceback
    would follow the command's one-line message."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("Failed to communicate with scheduler during heartbeat")


def dask_setup(worker) -> None:
    """Preload of the LocalCluster's workers (``preload=[this module]``): ignore SIGINT and drop
    the heartbeat record of a closing scheduler (:class:`_ShutdownHeartbeat`).  A terminal's
    Ctrl-C reaches the whole process group; the client cancels the tasks and its nannies stop
    the workers, while a worker that took the signal itself would die printing its event loop's
    KeyboardInterrupt traceback after the command's one-line message."""
    import signal
    import threading

    logging.getLogger("distributed.worker").addFilter(_ShutdownHeartbeat())
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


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

    def __init__(
        self,
        address: str | None = None,
        n_workers: int | None = None,
        timeout: float = 10.0,
        retries: int = 2,
        allowed_failures: int = 3,
    ):
        if address is None:
            n_workers = 1 if n_workers is None else n_workers
            if not isinstance(n_workers, int) or isinstance(n_workers, bool) or n_workers < 1:
                raise ExecutorError(f"workers must be an integer >= 1, got {n_workers!r}", "--workers")
        if not dask_available():
            raise ExecutorError(
                "the Dask executor needs dask[distributed] (pip install 'dask[distributed]')",
                "--scheduler" if address else "--executor",
            )
        self.address = address
        self.n_workers = n_workers
        self.timeout = timeout
        self.retries = retries
        self.allowed_failures = allowed_failures
        self.client = None
        self.cluster = None
        self._futures: list = []
        self._failed: dict[str, int] = {}  # cache key -> times its task failed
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
                with sigint_deferred(mask=True):
                    self.client = Client(self.address, timeout=self.timeout, set_as_default=False)
            except Exception as exc:  # noqa: BLE001 -- answered the probe, then failed the handshake
                raise ExecutorError(
                    f"cannot connect a Dask client to {self.address} ({type(exc).__name__}: {_first_line(exc)})",
                    "--scheduler",
                ) from None
        else:
            mem = physical_memory_gb()
            per_worker = (mem / self.n_workers) if mem else None
            kwargs: dict = {}
            if per_worker:
                kwargs["resources"] = {"MEMORY_GB": round(per_worker, 3)}
            with sigint_deferred(mask=True):
                with dask.config.set({"distributed.scheduler.allowed-failures": self.allowed_failures}):
                    # silence_logs: the workers' and scheduler's warnings (a cancelled task at Ctrl-C,
                    # a port taken) would interleave with the progress bars; errors still show
                    self.cluster = LocalCluster(
                        n_workers=self.n_workers,
                        threads_per_worker=1,
                        processes=True,
                        silence_logs=logging.ERROR,
                        # no dashboard; its HTTP routes on a free port (8787 may be taken)
                        dashboard_address=None,
                        scheduler_kwargs={"dashboard_address": ":0"},
                        # the workers ignore SIGINT (dask_setup below): a terminal's Ctrl-C reaches the
                        # whole process group, and a worker would print its asyncio traceback
                        preload=[__name__],
                        **kwargs,
                    )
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
            raise ExecutorError(
                f"{self.address!r} is not a scheduler address ({_first_line(exc)}); expected e.g. tcp://127.0.0.1:8786",
                "--scheduler",
            ) from None

        async def probe():
            comm = await connect(self.address, timeout=self.timeout)
            await comm.close()

        try:
            asyncio.run(probe())
        except Exception as exc:  # noqa: BLE001 -- OSError, TimeoutError, CommClosedError
            raise ExecutorError(
                f"no Dask scheduler answered at {self.address} within {self.timeout:g} s "
                f"({type(exc).__name__}: {_first_line(exc)})",
                "--scheduler",
            ) from None

    def workers_info(self) -> dict:
        return dict(self.connect().scheduler_info(n_workers=-1).get("workers", {}))

    def placement(self, memory_gb):
        if not memory_gb:
            return None, None
        caps = [float((w.get("resources") or {}).get("MEMORY_GB", 0)) for w in self.workers_info().values()]
        if any(c >= memory_gb for c in caps):
            return None, {"MEMORY_GB": memory_gb}
        have = f"the largest declares {max(caps):g}" if any(caps) else "none declares it"
        return (
            f"memory: no Dask worker declares MEMORY_GB >= {memory_gb:g} ({have}; "
            f"start workers with --resources MEMORY_GB=<GB>)",
            None,
        )

    def _task_key(self, key: str) -> str:
        """The Dask key of a point's task: its cache key, with a fresh suffix once a task of that
        key failed, was cancelled or was aborted (the scheduler may still hold the old one, in
        state "erred" or "cancelled", and would hand that back to a resubmission)."""
        n = self._failed.get(key, 0)
        return key if n == 0 else f"{key}-retry{n}"

    def run(self, jobs, resources=None):
        from distributed import as_completed

        client = self.connect()
        if self.address and not self._warned_empty and not self.workers_info():
            self._warned_empty = True
            warnings.warn(
                f"no Dask worker is connected to {self.address} yet; the points wait for one",
                RuntimeWarning,
                stacklevel=3,
            )
        by_key: dict[str, list] = {}
        first: dict[str, tuple] = {}
        for jid, key, fn, p in jobs:
            by_key.setdefault(key, []).append(jid)
            first.setdefault(key, (fn, p))
        futures = {}

        def submit(key):
            fn, p = first[key]
            fut = client.submit(
                call_point, fn, p, key=self._task_key(key), pure=False, retries=self.retries, resources=resources
            )
            futures[fut] = (key, by_key[key])
            self._futures.append(fut)
            return fut

        self._futures = []
        for key in first:
            submit(key)
        resubmitted: dict[str, int] = {}
        pending = as_completed(list(futures), loop=client.loop)
        for fut in pending:
            key, jids = futures[fut]
            if fut.status not in ("finished", "error", "cancelled"):
                # "lost": it finished on a worker that died before the result was fetched; the
                # scheduler computes it again (the client still wants it), so wait for it again
                pending.add(fut)
                continue
            if fut.status == "cancelled" and resubmitted.get(key, 0) < MAX_RESUBMISSIONS:
                # not cancelled by this run (abort() ends it): a task of the same key cancelled an
                # instant ago (a Ctrl-C, another client) -- compute it again under a fresh key
                resubmitted[key] = resubmitted.get(key, 0) + 1
                self._failed[key] = self._failed.get(key, 0) + 1
                pending.add(submit(key))
                continue
            with sigint_deferred():  # Ctrl-C waits for this fetch, then stops the loop
                if fut.status == "finished":
                    try:
                        out = fut.result()
                    except Exception as exc:  # noqa: BLE001 -- the result could not be fetched
                        out = exc
                elif fut.status == "error":
                    out = fut.exception()  # KilledWorker after repeated worker deaths, a worker-side error
                    if not isinstance(out, BaseException):
                        out = RuntimeError(f"task {fut.key} failed")
                else:
                    out = RuntimeError(
                        f"task {fut.key} was cancelled by the scheduler {MAX_RESUBMISSIONS + 1} times "
                        "(another client cancelling the same points?)"
                    )
            if isinstance(out, BaseException):
                self._failed[key] = self._failed.get(key, 0) + 1
            for jid in jids:
                yield jid, out
            fut.release()
        self._futures = []

    def abort(self) -> None:
        """Cancel the pending tasks (after an interrupt); their keys get fresh names in a later
        run, so a resubmission right away computes them instead of returning "cancelled"."""
        futures, self._futures = self._futures, []
        if self.client is not None and futures:
            for fut in futures:
                key = str(fut.key).split("-retry")[0]
                self._failed[key] = self._failed.get(key, 0) + 1
            try:
                with sigint_deferred():  # a second Ctrl-C waits for the cancellation
                    self.client.cancel(futures)
            except Exception:  # noqa: BLE001 -- the connection may be gone already
                pass

    def close(self) -> None:
        """Cancel what is pending and shut the client (and a LocalCluster started here) down;
        Ctrl-C and SIGTERM wait for it (a half-closed cluster reports with tracebacks)."""
        with sigint_deferred():
            self.abort()
            try:
                if self.client is not None:
                    try:
                        self.client.close()
                    finally:
                        self.client = None
            finally:
                if self.cluster is not None:
                    try:
                        self.cluster.close()
                    finally:
                        self.cluster = None

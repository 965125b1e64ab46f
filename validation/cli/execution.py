"""Where grid points run, for every command that runs a grid (``vpfea validate``, ``vpfea sweep``).

Stable API for the commands::

    from .execution import add_execution_args, make_runner

    add_execution_args(parser)                    # --workers N, --scheduler ADDRESS, --executor KIND
    ...
    with make_runner(args, cache_dir, fingerprint=fp, progress=bar) as runner:
        rows = runner.run("study", points, fn, desc="...", serial=False, memory_gb=None)

:func:`make_runner` returns a :class:`~validation.execution.runner.GridRunner` (a context
manager: leaving the block closes its pool or cluster).  Flag semantics:

``--executor auto`` (default)
    ``--scheduler ADDRESS`` given: Dask tasks on that scheduler.  Else ``--workers N`` with
    N > 1: a Dask ``LocalCluster`` of N single-threaded worker processes on this machine if
    ``distributed`` imports, else a process pool of N.  Else (the default, ``--workers 1``):
    serial, in this process.  So a fresh install needs no cluster.
``--executor serial``
    Every point in this process (``--workers`` > 1 or ``--scheduler`` is refused).
``--executor processes``
    A spawn process pool of ``--workers`` processes (``--scheduler`` is refused).
``--executor dask``
    ``--scheduler ADDRESS`` if given, else a LocalCluster of ``--workers`` workers.

``--workers N`` above this machine's cores is announced (a warning line: they share the cores),
above what its memory holds (:data:`WORKER_MEMORY_GB` each) refused.
``--workers`` together with ``--scheduler`` is refused: the scheduler's workers are the ones
that run.  A scheduler that does not answer within ``--scheduler-timeout`` seconds (default
10) is an error naming ``--scheduler`` (exit 2), before any point runs.  Whatever the
executor, finished points land in the same content-addressed cache (written by this
process, atomically), so a run can be interrupted (Ctrl-C cancels pending tasks and keeps
finished points), resumed, or split between machines that share the cache directory;
timed grids always run in this process.
"""

from __future__ import annotations

import argparse

from .common import CLIError, positive_float, positive_int

__all__ = ["add_execution_args", "make_runner", "make_executor", "EXECUTORS"]

EXECUTORS = ("auto", "serial", "processes", "dask")


def add_execution_args(parser: argparse.ArgumentParser, workers_default: str | None = None) -> None:
    """Add ``--workers N``, ``--scheduler ADDRESS``, ``--scheduler-timeout S`` and
    ``--executor {auto,serial,processes,dask}`` to ``parser``.  ``workers_default``: the help
    text of a command whose ``--workers`` default is decided later (the flag then defaults to
    None, see :func:`default_workers`); else the default is 1."""
    g = parser.add_argument_group("execution (where grid points run; results are cached either way)")
    g.add_argument(
        "--workers",
        metavar="N",
        type=positive_int,
        default=None if workers_default else 1,
        help="run the grid points on N worker processes on this machine: a Dask LocalCluster "
        "(a process pool if dask.distributed is not installed); "
        + (workers_default or "default 1 = serially in this process")
        + ". Timed points always run serially",
    )
    g.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run the grid points as tasks on an existing Dask scheduler (e.g. tcp://host:8786, "
        "started with `dask scheduler` and `dask worker ADDRESS`, or by dask-jobqueue); "
        "this process writes the results into the cache",
    )
    g.add_argument(
        "--scheduler-timeout",
        metavar="SECONDS",
        type=positive_float,
        default=10.0,
        help="how long to wait for --scheduler to answer (default 10)",
    )
    g.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="auto",
        help="auto (default): dask with --scheduler, a LocalCluster with --workers N>1, else serial; "
        "serial: all in this process; processes: a local process pool of --workers; "
        "dask: --scheduler or a LocalCluster of --workers",
    )


def available_cores() -> int:
    """CPUs this process may run on (the affinity mask where the OS has one)."""
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return os.cpu_count() or 1


#: the most worker processes a default run starts (each holds its own copy of the models)
MAX_DEFAULT_WORKERS = 8


def default_workers(args: argparse.Namespace, parallel: bool) -> None:
    """Resolve ``--workers`` left at None: with ``parallel`` (and no ``--scheduler``) a process
    pool on every available core (at most :data:`MAX_DEFAULT_WORKERS`; ``--executor auto``
    becomes ``processes``: no Dask cluster to start), else 1."""
    if getattr(args, "workers", 1) is not None:
        return
    n = min(available_cores(), MAX_DEFAULT_WORKERS)
    kind = getattr(args, "executor", "auto") or "auto"
    if parallel and n > 1 and not getattr(args, "scheduler", None) and kind in ("auto", "processes"):
        args.workers, args.executor = n, "processes"
    else:
        args.workers = 1


#: memory of one worker process with the models imported and a point running (GB; a VP or rods
#: point peaks at 0.2-0.35 GB measured, a solid point declares its own with ``memory_gb``)
WORKER_MEMORY_GB = 0.3


def check_workers(workers: int, local: bool = True) -> None:
    """``--workers N`` on this machine: more processes than its memory holds are refused; more
    than its cores are announced (a warning: they share the cores, each point runs slower and
    the run is not faster)."""
    import warnings

    from validation.execution.executors import physical_memory_gb

    if not local or workers <= 1:
        return
    mem = physical_memory_gb()
    if mem is not None and workers * WORKER_MEMORY_GB > mem:
        raise CLIError(
            f"--workers {workers}: {workers} worker processes need about {workers * WORKER_MEMORY_GB:.0f} GB "
            f"({WORKER_MEMORY_GB:g} GB each), this machine has {mem:.0f} GB; use --workers "
            f"{max(1, min(available_cores(), int(mem / WORKER_MEMORY_GB)))} or fewer"
        )
    cores = available_cores()
    if workers > cores:
        warnings.warn(
            f"--workers {workers} on {cores} core(s): the workers share them, so the run is not faster "
            f"than with --workers {cores}; use --scheduler to run on more machines",
            RuntimeWarning,
            stacklevel=2,
        )


def make_executor(args: argparse.Namespace):
    """The executor the flags ask for (see the module docstring); :class:`CLIError` naming
    the flag for a bad combination or a scheduler that does not answer."""
    from validation.execution.dask_executor import DaskExecutor, dask_available
    from validation.execution.executors import ExecutorError, ProcessExecutor, SerialExecutor

    workers = getattr(args, "workers", 1)
    if workers is None:
        workers = 1
    address = getattr(args, "scheduler", None) or None
    kind = getattr(args, "executor", "auto") or "auto"
    timeout = getattr(args, "scheduler_timeout", 10.0) or 10.0
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise CLIError(f"--workers: must be an integer >= 1, got {workers!r}")
    if kind not in EXECUTORS:
        raise CLIError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {kind!r}")
    if address is not None and kind in ("serial", "processes"):
        raise CLIError(f"--scheduler: runs the points on Dask; it cannot be combined with --executor {kind}")
    if address is not None and workers > 1:
        raise CLIError(
            "--workers: with --scheduler the scheduler's workers run the points; "
            "start more with `dask worker ADDRESS` instead"
        )
    if kind == "serial" and workers > 1:
        raise CLIError(
            f"--executor serial: runs every point in this process; it cannot be combined with --workers {workers}"
        )
    check_workers(workers, local=address is None and kind != "serial")
    if kind == "auto":
        if address is not None:
            kind = "dask"
        elif workers > 1:
            kind = "dask" if dask_available() else "processes"
        else:
            kind = "serial"
    try:
        if kind == "serial":
            return SerialExecutor()
        if kind == "processes":
            return ProcessExecutor(workers)
        ex = DaskExecutor(address=address, n_workers=None if address else workers, timeout=timeout)
        if address is not None:
            ex.connect()  # fail now, naming --scheduler, not after the first study
        return ex
    except ExecutorError as exc:
        raise CLIError(f"{exc.flag or '--executor'}: {exc}") from None


def make_runner(args: argparse.Namespace, cache_dir, fingerprint: str | None = None, progress=None):
    """A :class:`~validation.execution.runner.GridRunner` over ``cache_dir`` whose executor the
    flags of :func:`add_execution_args` choose; use it as a context manager (it closes its
    pool or cluster).  ``fingerprint`` None is the code fingerprint; a command whose points
    depend on a design must append the design's fingerprint itself."""
    from validation.execution.runner import GridRunner

    ex = make_executor(args)
    try:
        return GridRunner(cache_dir, fingerprint, progress, executor=ex)
    except BaseException:
        ex.close()
        raise

"""Leaf studies computed by a second process while this one runs the others: :class:`StudyPrefetch`.

``vpfea validate`` with a serial grid runner (the quick report's default: one process, every point
in it) leaves the second core to the figure worker alone.  The studies of :data:`PREFETCH` read
no other study's result and have long serial grids: they start at once in one spawned process, in
that order, while this process runs the others in the report's order.  The process has its own
:class:`~validation.execution.runner.GridRunner` over the same point cache with the parent's
fingerprint (taken once, so a source file edited meanwhile cannot split the two), no progress bar,
and writes its points into the cache as any runner does (one atomic record per point).  When the
report reaches such a study and it has finished there (else after the other studies, or when a
study reads it: ``Context.need``), :meth:`StudyPrefetch.take` hands it the process's
:class:`~validation.studies.StudyResult` (tables, notes, data, its wall time and point counts); a
study that failed there (an exception, a dead process) runs here as before, its finished points
read from the cache.  Timed points record where they were timed (``timed_in``: "worker process").
"""

from __future__ import annotations

__all__ = ["PREFETCH", "StudyPrefetch", "run_remote"]

#: the studies started in the prefetch process, in this order: they read no other study's result
#: and no other study reads theirs (a study that did would take it through ``Context.need``).  The
#: two are about as long as the studies left here (measured side by side: 18-31 s against 20-31 s
#: on the loaded 2-core machine); friction as well made this process the longer one.
PREFETCH = ("actuated_dynamics", "ladder")


def _init() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's to handle (as the grid pool's)


def run_remote(name: str, quick: bool, cache_dir, fingerprint: str, design):
    """Prefetch side: study ``name`` through a serial runner over ``cache_dir`` with ``fingerprint``."""
    from validation.execution.runner import GridRunner
    from validation.studies import Context, run_study

    ctx = Context(quick=quick, cache_dir=cache_dir, design=design)
    ctx._runner = GridRunner(cache_dir, fingerprint)
    try:
        return run_study(name, ctx)
    finally:
        ctx.close()


class StudyPrefetch:
    """Starts ``names`` (those of :data:`PREFETCH` among them) in one spawned process."""

    def __init__(self, names, quick: bool, cache_dir, fingerprint: str, design):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self._futures = {}
        #: the studies handed over (:meth:`take`), in that order
        self.taken: list[str] = []
        todo = [n for n in PREFETCH if n in names]
        self._pool = None
        if not todo:
            return
        self._pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"), initializer=_init)
        for n in todo:
            self._futures[n] = self._pool.submit(run_remote, n, quick, cache_dir, fingerprint, design)

    def has(self, name: str) -> bool:
        """Whether study ``name`` was prefetched and not taken yet."""
        return name in self._futures

    def ready(self, name: str) -> bool:
        """Whether study ``name``'s prefetch has finished (or failed)."""
        return name in self._futures and self._futures[name].done()

    def take(self, name: str):
        """The prefetched result of study ``name`` (waits for it); None if it was not prefetched or
        failed there (the caller runs it)."""
        fut = self._futures.pop(name, None)
        if fut is None:
            return None
        try:
            res = fut.result()
        except Exception:  # noqa: BLE001 -- run here instead: its exception, if any, is raised there
            return None
        res.notes.append(
            "This study was computed by a second process of vpfea validate while the studies before it ran "
            "here (validation.execution.study_prefetch): its wall time overlaps theirs."
        )
        self.taken.append(name)
        return res

    def close(self, wait: bool = True) -> None:
        """Shut the process down (``wait=False``: cancel what has not started, do not wait)."""
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            if not wait:
                from .figure_saves import stop_now

                stop_now(self._pool)
            self._pool = None

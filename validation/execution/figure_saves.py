"""Figure PNGs written by a second process while this one goes on: :func:`figure_saves`.

Writing a figure (``savefig``: the constrained layout's two passes, the text layout, the Agg
raster and the PNG encoding) was about two thirds of the quick report's figure time, all in the
process that also computes the studies.  Inside ``with figure_saves():``
:func:`validation.figstyle.save` pickles the figure (with the rcParams in force) and hands it to
one spawned worker process that draws and writes the PNG, so the drawing overlaps the next
study's solves on a second core; the PNG is the same figure (same artists, same rcParams, same
DPI).  A figure that does not pickle is written in this process as before; a write that fails in
the worker is redone here at :meth:`FigureSaver.flush`, so its exception is the one a direct
``savefig`` raises.  :meth:`FigureSaver.flush` waits for every pending PNG: call it before
anything reads the files (``vpfea validate`` flushes when the report closes its grid runner,
before it writes report.md and report.html).

The same worker also runs whole jobs (:meth:`FigureSaver.call`): ``vpfea validate`` draws each
study's figures and renders there (:mod:`validation.report_drawing`), in submission order, while
this process runs the next study; a study this process draws itself meanwhile (taken from the
worker's queue) writes its PNGs here, within :func:`saves_here`.
"""

from __future__ import annotations

import pickle
from contextlib import contextmanager

__all__ = ["FigureSaver", "figure_saves", "active_saver", "saves_here"]

_ACTIVE: FigureSaver | None = None


def active_saver() -> FigureSaver | None:
    """The saver of the innermost ``with figure_saves():`` block (None: write in this process)."""
    return _ACTIVE


@contextmanager
def saves_here():
    """Within the block :func:`validation.figstyle.save` writes in this process even inside a
    ``with figure_saves():`` block (a study drawn here while the worker is busy drawing others:
    its PNGs are not queued behind the worker's jobs)."""
    global _ACTIVE
    prev, _ACTIVE = _ACTIVE, None
    try:
        yield
    finally:
        _ACTIVE = prev


def _init_worker() -> None:
    import os
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's to handle (as the grid pool's)
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot  # noqa: F401  (imported once, not per figure)


def _write(blob: bytes, path: str, dpi: float, rc: dict) -> str:
    """Worker side: unpickle the figure, write it at ``dpi`` under the sender's rcParams."""
    import matplotlib as mpl
    import matplotlib.pyplot as plt

    with mpl.rc_context(rc):
        fig = pickle.loads(blob)
        try:
            fig.savefig(path, dpi=dpi)
        finally:
            plt.close(fig)
    return path


def _rc() -> dict:
    import matplotlib as mpl

    rc = dict(mpl.rcParams)
    rc.pop("backend", None)  # the worker keeps Agg
    return rc


class FigureSaver:
    """One worker process writing pickled figures (started on the first figure)."""

    def __init__(self) -> None:
        self._pool = None
        self._pending: list = []  # (future, blob, path, dpi, rc)
        self.written_in_worker = 0
        self.written_here = 0

    def _worker(self):
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(
                1, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
            )
        return self._pool

    def call(self, fn, *args):
        """Run the picklable ``fn(*args)`` in the worker (after what is queued); returns its future."""
        return self._worker().submit(fn, *args)

    def submit(self, fig, path, dpi: float) -> bool:
        """Queue ``fig`` for ``path``; False if it cannot go to the worker (write it here)."""
        try:
            blob = pickle.dumps(fig)
        except Exception:  # noqa: BLE001 -- an unpicklable artist: the caller writes it
            return False
        self._worker()
        rc = _rc()
        self._pending.append((self._pool.submit(_write, blob, str(path), dpi, rc), blob, str(path), dpi, rc))
        return True

    def flush(self) -> None:
        """Wait for every queued PNG; one the worker failed to write is written here (its error raised)."""
        pending, self._pending = self._pending, []
        redo = []
        for fut, blob, path, dpi, rc in pending:
            try:
                fut.result()
                self.written_in_worker += 1
            except Exception:  # noqa: BLE001 -- redone below, where the error shows as in a direct save
                redo.append((blob, path, dpi, rc))
        for blob, path, dpi, rc in redo:
            _write(blob, path, dpi, rc)
            self.written_here += 1

    def close(self, wait: bool = True) -> None:
        """Flush and shut the worker down; ``wait=False`` (an exception or Ctrl-C is on its way):
        drop the queued figures, do not wait for the worker."""
        try:
            if wait:
                self.flush()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=wait, cancel_futures=not wait)
                if not wait:
                    stop_now(self._pool)
                self._pool = None


def stop_now(pool, timeout_s: float = 5.0) -> None:
    """After ``pool.shutdown(wait=False)`` (a Ctrl-C or an exception on its way): terminate the
    pool's processes and join its management thread (at most ``timeout_s`` s).  Left running, that
    thread closes its wake-up pipe while the interpreter's exit hook of
    :mod:`concurrent.futures.process` writes to it, which Python 3.11 reports as a traceback
    ("Exception ignored in threading._shutdown ... Bad file descriptor") after the one-line
    interrupt message."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.terminate()
        except Exception:  # noqa: BLE001 -- already gone
            pass
    thread = getattr(pool, "_executor_manager_thread", None)
    if thread is not None and thread.is_alive():
        thread.join(timeout_s)


@contextmanager
def figure_saves():
    """Within the block :func:`validation.figstyle.save` writes PNGs in a worker process; leaving
    it waits for them (and shuts the worker down; leaving by an exception does not wait)."""
    global _ACTIVE
    prev, saver = _ACTIVE, FigureSaver()
    _ACTIVE = saver
    try:
        yield saver
    except BaseException:
        _ACTIVE = prev
        saver.close(wait=False)
        raise
    _ACTIVE = prev
    saver.close()

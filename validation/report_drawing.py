"""Each study's figures drawn while the next study runs: :class:`FigureDrawer`.

:func:`validation.report.build_report` hands every finished study to a :class:`FigureDrawer`.
Inside ``vpfea validate`` (a :func:`~validation.execution.figure_saves.figure_saves` block) the
study's figures and renders (:func:`validation.report_figures.study_figures`, drawing only) are
drawn and written by the figure worker process, in study order, from the same
:class:`~validation.studies.StudyResult` (pickled when the study ends), so the drawing overlaps the
next studies' solves on the second core; without a worker they are drawn here at once, as before.
The worker starts when the drawer is made and imports matplotlib and pyvista and opens VTK's
off-screen GL context there (:func:`warm_worker`: about 1.2 s on its first render, paid while the
first study runs).  :meth:`FigureDrawer.collect` waits for every study's files and notes; a study
whose drawing failed in the worker (or whose result does not pickle) is drawn again here, so its
exception is the one a direct draw raises.  The figures are the same artists either way: the same
functions on the same data under the same rcParams.

Work stealing: the studies wait in a queue here and only one drawing at a time is in the worker's
hands (the next one is sent when it finishes, from the future's done-callback), so at
:meth:`FigureDrawer.collect` every study the worker has not started is still ours: this process
draws them, from the back of the queue, while the worker goes on from the front (each study
writes its own files; a stolen study's PNGs are written here, not queued behind the worker,
:func:`~validation.execution.figure_saves.saves_here`).  The worker thus draws a prefix of the
studies, whose pickles carry every result that prefix reads.  The PNGs are the same bytes
wherever a study is drawn (measured: the 28 figures and renders of ``vpfea validate --quick``).
It steals when a core is to spare at collect (``VPFEA_FIGURE_STEAL`` unset:
:func:`idle_core`, the 1-minute load average below the cores + 0.5; ``1`` always, ``0`` never,
or ``steal=``): on the quiet 2-core machine a second run of ``vpfea validate --quick`` (every
study cached: the drawing is the critical path) took 14.3 / 17.7 s against 18.3 / 25.0 s
without it (alternating), the first run (empty grid cache) 28.2 / 32.9 against 32.3 / 31.5 s;
on the loaded machine (load 3.5-6.5) two processes drawing at once each drew 2-3 times slower
and the median cached run went from 29 s to 34 s (11 runs each): there it does not steal, and
sends every queued study to the worker at collect.
"""

from __future__ import annotations

import os
import pickle
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["FigureDrawer", "draw_study", "warm_worker", "FigureContext"]

#: results of earlier studies seen by this (worker) process: a study's figures may read them
_SEEN: dict = {}


@dataclass
class FigureContext:
    """What :func:`~validation.report_figures.study_figures` reads of a study context in the worker:
    the design and the other studies' results (``need``)."""

    design: Any
    results: dict = field(default_factory=dict)

    def need(self, name: str):
        if name not in self.results:
            raise KeyError(f"figures: the result of study {name!r} was not sent to the figure worker")
        return self.results[name]


def _draw(name: str, res, ctx, figdir: Path, render: bool, draw=None) -> tuple[list[str], list[str], float]:
    if draw is None:
        from .report_figures import study_figures as draw

    notes: list[str] = []
    t0 = time.perf_counter()
    files = draw(name, res, ctx, figdir, render, notes)
    return files, notes, time.perf_counter() - t0


def draw_study(name: str, blob: bytes, figdir: str, render: bool) -> tuple[list[str], list[str], float]:
    """Worker side: (figure files, figure notes, seconds) of study ``name``; ``blob`` pickles
    (the study's result, the design, the results of studies not sent before)."""
    res, design, others = pickle.loads(blob)
    _SEEN.update(others)
    _SEEN[name] = res
    return _draw(name, res, FigureContext(design, _SEEN), Path(figdir), render)


def warm_worker(render: bool) -> float:
    """Worker side: import the drawing modules and, with ``render``, open the off-screen GL context
    with a tiny render (what the first real render would pay); returns the seconds it took.  A
    failure is not raised: a failing render is reported by the render itself."""
    t0 = time.perf_counter()
    from . import plots, report_figures  # noqa: F401

    if render:
        try:
            from .render import offscreen_backend

            offscreen_backend()
            import pyvista as pv

            pl = pv.Plotter(off_screen=True, window_size=[16, 16])
            pl.add_mesh(pv.Sphere(theta_resolution=8, phi_resolution=8))
            pl.render()
            pl.close()
        except Exception:  # noqa: BLE001 -- the real render reports its failure in the report's notes
            pass
    return time.perf_counter() - t0


@dataclass
class _Job:
    """A study to draw: its result, its pickle for the worker (None: drawn here), the worker's
    future once sent, and the drawing (files, notes, seconds) once done here."""

    name: str
    res: Any
    blob: bytes | None = None
    fut: Any = None
    done: tuple | None = None
    carries: tuple = ()  # the results in ``blob`` (this study's and the ones not sent before)
    key: str | None = None  # its figure-cache key (:class:`~validation.execution.figure_cache.FigureCache`)


def steal_default() -> bool | None:
    """Whether :meth:`FigureDrawer.collect` draws here what the worker has not started: the
    environment variable ``VPFEA_FIGURE_STEAL`` ``1`` (True), ``0`` (False), unset or other (None:
    when :func:`idle_core` says so at collect)."""
    v = os.environ.get("VPFEA_FIGURE_STEAL", "").strip()
    return True if v == "1" else False if v == "0" else None


def idle_core() -> bool:
    """A core to spare: at least 2 cores and the 1-minute load average below the cores + 0.5
    (this process and the figure worker are about 1-2 of it; False where there is no load average)."""
    n = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return False
    return n >= 2 and load < n + 0.5


class FigureDrawer:
    """Draws each study's figures: in the figure worker of ``saver`` (a
    :class:`~validation.execution.figure_saves.FigureSaver`), else here at :meth:`submit`.
    ``draw`` (default :func:`~validation.report_figures.study_figures`, the worker's): another
    function is called here, never in the worker.  ``steal`` (default :func:`steal_default`): at
    :meth:`collect` this process draws the studies the worker has not started (None: when
    :func:`idle_core`)."""

    #: drawings in the worker's hands at once (the rest stay here, to be stolen at collect)
    in_flight = 1

    def __init__(
        self, ctx, figdir: Path, render: bool, saver=None, draw=None, steal: bool | None = None, figure_cache=None
    ):
        from .report_figures import study_figures

        if draw is not None and draw is not study_figures:
            saver = figure_cache = None  # the cache's key holds study_figures' inputs, not another function's
        #: a :class:`~validation.execution.figure_cache.FigureCache` (None: every study drawn)
        self.figure_cache = figure_cache
        self.draw = draw
        self.ctx, self.figdir, self.render, self.saver = ctx, Path(figdir), render, saver
        self.steal = steal_default() if steal is None else bool(steal)  # (None: decided at collect)
        self._jobs: dict[str, _Job] = {}
        self._sent: set[str] = set()
        self._queue: deque[_Job] = deque()  # pickled, not yet sent to the worker (steal)
        self._lock = threading.RLock()  # the queue is fed from the worker's done-callbacks too
        self._busy = 0  # of the worker's drawings not finished
        self._feeding = True
        #: the studies drawn here at collect (stolen from the worker's queue)
        self.stolen: list[str] = []
        if saver is not None:
            saver.call(warm_worker, render)

    def submit(self, name: str, res) -> None:
        """Draw study ``name``'s figures from ``res`` (in the worker if there is one)."""
        from .report_figures import FIGURE_NEEDS

        for other in FIGURE_NEEDS.get(name, ()):  # run (or read from the cache) here, as a direct draw would
            self.ctx.need(other)
        job = self._jobs[name] = _Job(name, res)
        if self.figure_cache is not None:  # drawn before from the same inputs: its PNGs copied
            needs = {o: self.ctx.need(o) for o in FIGURE_NEEDS.get(name, ())}
            job.key = self.figure_cache.key(name, res, self.ctx.design, needs, self.render)
            job.done = self.figure_cache.load(job.key, self.figdir)
            if job.done is not None:
                return
        if self.saver is not None:
            others = {k: v for k, v in self.ctx.results.items() if k not in self._sent and k != name}
            try:
                job.blob = pickle.dumps((res, self.ctx.design, others))
            except Exception:  # noqa: BLE001 -- what does not pickle is drawn here
                job.blob = None
            if job.blob is not None:
                job.carries = (*others, name)
                self._sent.update(job.carries)
                if self.steal is not False:  # queued here: the worker holds one at a time
                    with self._lock:
                        self._queue.append(job)
                        self._feed()
                    return
                job.fut = self._send(job)
                return
        job.done = _draw(name, res, self.ctx, self.figdir, self.render, self.draw)

    def _send(self, job: _Job):
        return self.saver.call(draw_study, job.name, job.blob, str(self.figdir), self.render)

    def _feed(self) -> None:
        """Send the front of the queue while fewer than :attr:`in_flight` drawings are in the
        worker (a worker that takes no more leaves them here, drawn at :meth:`collect`)."""
        with self._lock:
            while self._feeding and self._queue and self._busy < self.in_flight:
                job = self._queue.popleft()
                try:
                    job.fut = self._send(job)
                except Exception:  # noqa: BLE001 -- the pool is shut down or broken: drawn here at collect
                    self._queue.appendleft(job)
                    self._feeding = False
                    return
                self._busy += 1
                job.fut.add_done_callback(self._finished)

    def _finished(self, _fut) -> None:
        """Done-callback (the executor's thread): the worker is free, send it the next study."""
        with self._lock:
            self._busy -= 1
            self._feed()

    def _steal(self) -> _Job | None:
        with self._lock:
            return self._queue.pop() if self._queue else None

    def collect(self) -> dict[str, tuple[list[str], list[str], float]]:
        """study -> (figure files, figure notes, drawing seconds), once every drawing is done
        (in study order); with :attr:`steal` the studies not sent to the worker are drawn here."""
        from .execution.figure_saves import saves_here

        if not (self.steal if self.steal is not None else idle_core()):
            with self._lock:  # no core to spare: every queued study to the worker now
                self.in_flight = 1 << 30
                self._feed()
        try:
            while (job := self._steal()) is not None:  # from the back, the worker goes on from the front
                self.stolen.append(job.name)
                with saves_here():  # written here: the worker is busy with its own studies
                    job.done = _draw(job.name, job.res, self.ctx, self.figdir, self.render, self.draw)
        except BaseException:
            with self._lock:
                self._feeding = False
                self._queue.clear()
            raise
        if self.stolen:  # what the worker holds: the results of the studies it was sent
            self._sent = {k for j in self._jobs.values() if j.fut is not None for k in j.carries}
        out = {}
        for name, job in self._jobs.items():
            if job.done is None:
                try:
                    job.done = job.fut.result()
                except Exception:  # noqa: BLE001 -- drawn again here: the exception a direct draw raises
                    job.done = _draw(name, job.res, self.ctx, self.figdir, self.render, self.draw)
            out[name] = job.done
        if self.figure_cache is not None:
            for job in self._jobs.values():
                if job.key is not None and job.key not in self.figure_cache.hits:
                    self.figure_cache.store(job.key, self.figdir, job.done[0], job.done[1])
        return out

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
"""

from __future__ import annotations

import pickle
import time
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


class FigureDrawer:
    """Draws each study's figures: in the figure worker of ``saver`` (a
    :class:`~validation.execution.figure_saves.FigureSaver`), else here at :meth:`submit`.
    ``draw`` (default :func:`~validation.report_figures.study_figures`, the worker's): another
    function is called here, never in the worker."""

    def __init__(self, ctx, figdir: Path, render: bool, saver=None, draw=None):
        from .report_figures import study_figures

        if draw is not None and draw is not study_figures:
            saver = None
        self.draw = draw
        self.ctx, self.figdir, self.render, self.saver = ctx, Path(figdir), render, saver
        self._jobs: dict[str, tuple[Any, Any, tuple | None]] = {}
        self._sent: set[str] = set()
        if saver is not None:
            saver.call(warm_worker, render)

    def submit(self, name: str, res) -> None:
        """Draw study ``name``'s figures from ``res`` (in the worker if there is one)."""
        from .report_figures import FIGURE_NEEDS

        for other in FIGURE_NEEDS.get(name, ()):  # run (or read from the cache) here, as a direct draw would
            self.ctx.need(other)
        fut = None
        if self.saver is not None:
            others = {k: v for k, v in self.ctx.results.items() if k not in self._sent and k != name}
            try:
                blob = pickle.dumps((res, self.ctx.design, others))
            except Exception:  # noqa: BLE001 -- what does not pickle is drawn here
                blob = None
            if blob is not None:
                fut = self.saver.call(draw_study, name, blob, str(self.figdir), self.render)
                self._sent.update(others)
                self._sent.add(name)
        done = None if fut is not None else _draw(name, res, self.ctx, self.figdir, self.render, self.draw)
        self._jobs[name] = (fut, res, done)

    def collect(self) -> dict[str, tuple[list[str], list[str], float]]:
        """study -> (figure files, figure notes, drawing seconds), once every drawing is done."""
        out = {}
        for name, (fut, res, done) in self._jobs.items():
            if fut is not None:
                try:
                    done = fut.result()
                except Exception:  # noqa: BLE001 -- drawn again here: the exception a direct draw raises
                    done = _draw(name, res, self.ctx, self.figdir, self.render, self.draw)
            out[name] = done
        return out

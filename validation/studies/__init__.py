"""The validation studies: each a function over a parameter grid returning tables.

Every study module exposes ``NAME``, ``TITLE`` and ``run(ctx) -> StudyResult``; the order
of :data:`STUDIES` is the order of the report (later studies reuse earlier ones' cached
points through the same :class:`~validation.execution.runner.GridRunner`, never by
recomputing them).  Computation only: plots and renders are made by the report from the
tables.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["STUDIES", "Context", "StudyResult", "get_study", "run_study", "model_availability"]

#: study name -> module (report order)
STUDIES = {
    "friction": "validation.studies.friction",
    "convergence": "validation.studies.convergence",
    "actuated": "validation.studies.actuated",
    "actuated_dynamics": "validation.studies.actuated_dynamics",
    "speed": "validation.studies.speed",
    "scaling": "validation.studies.scaling",
    "ladder": "validation.studies.ladder",
    "stability": "validation.studies.stability",
    "discrepancy": "validation.studies.discrepancy",
    "selection": "validation.studies.selection",
    "reproduction": "validation.studies.reproduction",
}


@dataclass
class Context:
    """What a study needs: grid size, cache, progress bars, the design."""

    quick: bool = False
    cache_dir: str | Path | None = None
    progress: Any = None  # tqdm-like callable or None
    design: Any = None  # RobotDesign; None = the prototype
    fingerprint: str | None = None
    #: worker processes for the grid points (1 = serial, in this process); see
    #: :class:`~validation.execution.runner.GridRunner` for what runs in the pool
    workers: int = 1
    #: results of studies run earlier in this session (name -> StudyResult)
    results: dict = field(default_factory=dict)
    #: studies computed by a second process meanwhile (:class:`~validation.execution.study_prefetch.StudyPrefetch`)
    prefetch: Any = None
    _runner: Any = None

    def __post_init__(self) -> None:
        if self.design is None:
            from vp_model.design import prototype

            self.design = prototype()

    @property
    def runner(self):
        if self._runner is None:
            from validation.execution.cache import code_fingerprint
            from validation.execution.runner import GridRunner

            fp = self.fingerprint or code_fingerprint()
            self._runner = GridRunner(
                self.cache_dir, f"{fp}-{self.design.fingerprint()}", self.progress, workers=self.workers
            )
        return self._runner

    def grid(
        self,
        study: str,
        points: list[dict],
        fn,
        desc: str | None = None,
        serial: bool = False,
        memory_gb: float | None = None,
    ) -> list[dict]:
        """``fn`` over ``points`` through the cached runner; ``serial=True`` keeps the grid
        in this process (timed points); ``memory_gb`` declares one point's memory (solid
        meshes) so the executor does not run more at once than fit."""
        return self.runner.run(study, points, fn, desc, serial=serial, memory_gb=memory_gb)

    def close(self) -> None:
        """Shut the runner's worker pool or cluster down."""
        if self._runner is not None:
            self._runner.close()

    def need(self, name: str) -> StudyResult:
        """Another study's result (the prefetch process's, or run now, from its cache, if not run yet)."""
        if name not in self.results:
            res = self.prefetch.take(name) if self.prefetch is not None else None
            self.results[name] = res if res is not None else run_study(name, self)
        return self.results[name]


@dataclass
class StudyResult:
    """Tables (name -> list of row dicts), notes, and what could not be computed."""

    name: str
    title: str
    tables: dict[str, list[dict]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: what was skipped, with the reason (e.g. the solid model not available)
    skipped: list[str] = field(default_factory=list)
    #: what other studies and the figures read: a record of :mod:`validation.studies.data`
    data: Any = None
    wall_time_s: float = 0.0
    #: time the report spent drawing this study's figures (s)
    figure_time_s: float = 0.0
    points_computed: int = 0
    points_cached: int = 0


def get_study(name: str):
    if name not in STUDIES:
        raise KeyError(f"unknown study {name!r}; choose one of: {', '.join(STUDIES)}")
    return importlib.import_module(STUDIES[name])


def run_study(name: str, ctx: Context) -> StudyResult:
    import time

    mod = get_study(name)
    t0 = time.perf_counter()
    r0c, r0l = _counts(ctx)
    with ctx.runner.study_progress(name):  # one progress bar per study, its grids' points counted in it
        res = mod.run(ctx)
    res.wall_time_s = time.perf_counter() - t0
    c, l = _counts(ctx)
    res.points_computed, res.points_cached = c - r0c, l - r0l
    ctx.results[name] = res
    return res


def _counts(ctx: Context) -> tuple[int, int]:
    r = ctx.runner
    return getattr(r, "total_computed", 0), getattr(r, "total_loaded", 0)


def model_availability(*names: str) -> dict[str, str]:
    """:func:`validation.registry.availability` of the named models only (name -> "available" or
    why its module does not import): a study imports the models it asks about, not every
    registered one (the report states them all)."""
    from validation.registry import availability

    return availability(*names)

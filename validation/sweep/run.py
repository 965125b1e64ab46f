"""Running the design sweep: plan, the main grid, the solid subset, the tributary grid, rows.

:func:`run_sweep` validates every design first (:func:`~validation.sweep.sampling.plan_sweep`:
nothing is submitted if one is impossible), then runs the grids through a
:class:`~validation.execution.runner.GridRunner` (cached, resumable; ``workers > 1`` or a Dask
scheduler run the points in parallel) and turns the records into rows
(:func:`~validation.sweep.tables.design_row`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .adaptive import ADAPTIVE_MAX, ADAPTIVE_VERSION, QUICK_ADAPTIVE_MAX, adaptive_point
from .points import POINT_VERSION, TRIBUTARY_VERSION, design_point, solid_point, tributary_point
from .protocol import ACTUATED_CASES, LADDER, QUICK_LADDER, _ok
from .sampling import QUICK_MAX_DISKS, SEED, SweepPlan, plan_sweep
from .space import PARAMS
from .tables import design_row

__all__ = ["NAME", "TITLE", "DEFAULT_DESIGNS", "DEFAULT_SOLID", "SweepResult", "default_design_count", "run_sweep"]

NAME = "design_sweep"
TITLE = "Design sweep: where the VP model holds 1 %"


class _Missing:
    def exists(self) -> bool:
        return False


@dataclass
class SweepResult:
    plan: SweepPlan
    rows: list
    records: list
    computed: int
    loaded: int
    wall_time_s: float
    ladder: dict
    solid_ids: list = field(default_factory=list)
    serial_grids: list = field(default_factory=list)


def default_design_count(quick: bool) -> int:
    return 6 if quick else DEFAULT_DESIGNS


#: designs of the default run: the issue's "few hundred".  Measured (Dec 2026, this default: 300
#: valid designs of 525 sampled, 2 workers on the 2-core machine shared with other work at
#: nice 0): 3831 s wall (64 min); 23 s per design per worker on average, very uneven --
#: median 1.4 s, 3 segments median 43 s, the slowest 1706 s -- because the rods reference of a
#: three-segment robot is spatial (its rod layout has no mirror plane).  Thousands of designs are
#: ``--designs N --scheduler ADDRESS`` (6.4 worker-hours per 1000 designs).
DEFAULT_DESIGNS = 300
DEFAULT_SOLID = 2


def run_sweep(
    runner,
    n: int | None = None,
    *,
    quick: bool = False,
    explicit: list[dict] | None = None,
    solid: int | None = None,
    seed: int = SEED,
    point_fn=None,
    cached_only: bool = False,
    tributary: bool | None = None,
    adaptive: bool | None = None,
) -> SweepResult:
    """Plan (validate every design first), then run the grid through ``runner`` (a
    :class:`~validation.execution.runner.GridRunner`; resumable from its cache).

    ``tributary`` (default: not when quick): also run :func:`tributary_point` on every design
    (the VP with tributary wire lumping, a grid of its own); ``adaptive`` (default: unless
    ``point_fn`` is given): :func:`~validation.sweep.adaptive.adaptive_point`, today's default VP
    refined by its error estimate to ``--tol 1%``.  ``point_fn`` replaces
    :func:`design_point` (tests).  ``solid``: how many designs (the
    smallest of the plan) also run the solid model, serially (default :data:`DEFAULT_SOLID`, 0
    when quick or cached-only).  ``cached_only``: use only the designs whose points are in the
    cache (an interrupted run's), computing none of the main grid."""
    t0 = time.perf_counter()
    plan = plan_sweep(
        n if n is not None else default_design_count(quick),
        explicit,
        seed,
        max_disks=QUICK_MAX_DISKS if quick else None,
    )
    ladder = QUICK_LADDER if quick else LADDER
    points = [{"v": POINT_VERSION, **d, "ladder": {k: list(v) for k, v in ladder.items()}} for d in plan.designs]
    if cached_only:  # chart what an interrupted run finished, computing nothing
        points = [q for q in points if (runner.path(NAME, q) or _Missing()).exists()]
        plan.designs = [d for d in plan.designs if any(q["id"] == d["id"] for q in points)]
    recs = runner.run(NAME, points, point_fn or design_point, desc="design sweep")
    computed, loaded = runner.computed, runner.loaded
    k = (0 if quick or cached_only else DEFAULT_SOLID) if solid is None else solid
    solid_recs: dict = {}
    solid_ids = []
    if k > 0 and point_fn is None:
        # the designs nearest the prototype's size first: the solid mesh grows with the robot
        order = sorted(points, key=lambda q: q["n_segments"] * q["disks_per_segment"])[:k]
        srecs = runner.run(
            NAME + "_solid",
            [{"v": POINT_VERSION, "solid": True, **{kk: q[kk] for kk in ("id", *PARAMS)}} for q in order],
            solid_point,
            desc="solid subset",
            serial=True,
        )
        computed += runner.computed
        loaded += runner.loaded
        for q, r in zip(order, srecs):
            solid_recs[q["id"]] = r
            solid_ids.append(q["id"])
    trib_recs: dict = {}
    if (not quick and point_fn is None if tributary is None else tributary) and points:

        def ref_tips(r):
            return {c: (r[f"{c}|rods"]["tip_m"] if _ok(r.get(f"{c}|rods")) else None) for c in ACTUATED_CASES}

        tq = [
            {
                "v": TRIBUTARY_VERSION,
                "tributary": True,
                **{kk: q[kk] for kk in ("id", *PARAMS)},
                "ladder": list(ladder["coupled"]),
                "ref_tips": ref_tips(r),
            }
            for q, r in zip(points, recs)
        ]
        trs = runner.run(NAME + "_tributary", tq, tributary_point, desc="VP tributary lumping")
        computed += runner.computed
        loaded += runner.loaded
        trib_recs = {q["id"]: r for q, r in zip(points, trs)}
    adapt_recs: dict = {}
    if (point_fn is None if adaptive is None else adaptive) and points:
        top = QUICK_ADAPTIVE_MAX if quick else ADAPTIVE_MAX
        aq = [
            {"v": ADAPTIVE_VERSION, "adaptive": True, "max": top, **{kk: q[kk] for kk in ("id", *PARAMS)}}
            for q in points
        ]
        ars = runner.run(NAME + "_adaptive", aq, adaptive_point, desc="VP default, --tol 1%")
        computed += runner.computed
        loaded += runner.loaded
        adapt_recs = {q["id"]: r for q, r in zip(points, ars)}
    rows = [
        design_row(q, r, solid_recs.get(q["id"]), trib=trib_recs.get(q["id"]), adapt=adapt_recs.get(q["id"]))
        for q, r in zip(points, recs)
    ]
    return SweepResult(
        plan=plan,
        rows=rows,
        records=recs,
        computed=computed,
        loaded=loaded,
        wall_time_s=time.perf_counter() - t0,
        ladder=ladder,
        solid_ids=solid_ids,
        serial_grids=list(getattr(runner, "serial_grids", [])),
    )

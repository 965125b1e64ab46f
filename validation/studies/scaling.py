"""Study: cost against robot size, and the exponent p of time ~ C n^p per model (issue 25).

The prototype is scaled (:func:`~validation.studies.scaling_points.scaled_design`: disks per
segment, segments; the VP also in its subsegments per spacing) and every model's static solve
(rod 1-1 at 10 N plus gravity; gravity only for the beam and the solid, which take no rod
tension) is timed warm on each scaled design (:func:`~validation.studies.scaling_points.measure`).
n is each model's own number of unknowns (VP generalised coordinates, with the coupled
contact's rod coordinates, span lengths and multipliers; the rods reference's shooting
unknowns; the beam's and the solid's free DOFs).  Per model and size axis,
:func:`fit_exponent` fits log t = log C + p log n by least squares.

Axes (a point belongs to every axis it lies on, so it is measured once):

* ``disks``: 2 segments, disks per segment varied, 1 subsegment;
* ``segments``: 4 disks per segment, segments varied, 1 subsegment;
* ``subsegments``: the prototype (2 x 4 disks), VP subsegments per spacing varied (the VP
  models only: the references have no subsegments).

Grids (:func:`grid`): ``"full"`` (the benchmark, ``python -m validation.bench scaling``):
disks 4-64, segments 1-4, subsegments 1-8, the solid on disks <= 32; ``"quick"``: disks 4-16,
segments 1-2, subsegments 1-4, the solid on disks <= 8; ``"report"`` (this study in the full
``vpfea validate``, about 10-15 s with warm kernels on 2 loaded cores): disks 4, 8, 16 (the
solid 4, 8), subsegments 1, 2, 4 for the two VP models, no segments axis (its 3- and
4-segment designs are spatial and take the rods reference seconds each).  ``--quick`` skips
the study (its times would be those of a loaded machine's few points anyway).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vp_model.results import InputError

from . import Context, StudyResult
from .scaling_points import MODEL_LABELS, MODELS, measure, point

__all__ = [
    "NAME",
    "TITLE",
    "AXES",
    "GRIDS",
    "ScalingRow",
    "ExponentFit",
    "ScalingData",
    "fit_exponent",
    "grid",
    "axes_of",
    "rows_from_records",
    "fits_of",
    "compute",
    "run",
    "LINEAR_ALGEBRA",
]

NAME = "scaling"
TITLE = "Cost against robot size (time ~ C n^p)"
AXES = ("disks", "segments", "subsegments")
#: grid name -> (disks per segment, segments, subsegments, largest disks per segment of the solid)
GRIDS = {
    "full": ((4, 8, 16, 32, 64), (1, 2, 3, 4), (1, 2, 4, 8), 32),
    "quick": ((4, 8, 16), (1, 2), (1, 2, 4), 8),
    "report": ((4, 8, 16), (2,), (1, 2, 4), 8),
}
#: what each model's linear algebra implies for the exponent (a sentence per model)
LINEAR_ALGEBRA = {
    "vp-paper": "chain recursion O(n) per residual, but the partials G (dense lower triangle) and "
    "Q = G^T F are O(n^2), the complex-step Jacobian takes n such lanes (O(n^3)), dense Gauss O(n^3); "
    "plus per lane each tensioned rod's contact least squares (3 + n_c)^3 in the disks it passes: up to 3",
    "vp-coupled": "coloured complex-step lanes (core + one rod's unknowns) x O(n) residual: O(n^2); the "
    "Newton step solves each rod's dense block (size ~ its disks) and the core's Schur complement: "
    "O(R b^3 + S^3), up to 3 when the disks grow; the dense n x n Jacobian: O(n^2) memory",
    "rods": "sparse (banded) shooting Jacobian by coloured complex step, SuperLU: 1",
    "beam": "sparse banded stiffness, direct solve: 1 (assembly O(n))",
    "solid": "sparse Cholesky (CHOLMOD) of a slender mesh, fill bounded by the cross-section: 1 (assembly O(n))",
}


@dataclass(frozen=True)
class ScalingRow:
    """One model on one scaled design: size, unknowns, warm median time (s)."""

    model: str
    disks_per_segment: int
    segments: int
    subsegments: int
    n_disks: int
    #: the model's own number of unknowns
    n: int
    median_s: float
    first_call_s: float
    repeats: int
    converged: bool
    iterations: int | None
    #: planar/spatial (VP, rods), the solid's factorisation, "linear" (beam)
    path: str
    #: the solid's mesh time (s), 0 for the others (not in median_s)
    mesh_s: float
    machine: str
    #: the axes this point lies on (:func:`axes_of`)
    axes: tuple[str, ...]


@dataclass(frozen=True)
class ExponentFit:
    """p and C of t = C n^p fitted on ``points`` sizes from n_min to n_max."""

    model: str
    axis: str
    p: float
    #: C (s) of t = C n^p
    c_s: float
    n_min: int
    n_max: int
    points: int
    #: coefficient of determination of the log-log fit (-)
    r2: float
    #: p of the two largest sizes alone (the local slope at the top of the range)
    p_top: float


@dataclass(frozen=True)
class ScalingData:
    rows: tuple[ScalingRow, ...]
    fits: tuple[ExponentFit, ...]
    machine: str


def fit_exponent(n, t, *, model: str = "", axis: str = "") -> ExponentFit:
    """Least-squares fit of log t = log C + p log n (``n`` > 0 unknowns, ``t`` > 0 s; at least
    two distinct n)."""
    n = np.asarray(n, dtype=float)
    t = np.asarray(t, dtype=float)
    if n.shape != t.shape or n.ndim != 1:
        raise InputError(f"n and t must be 1-D of one length, got {n.shape} and {t.shape}", field="n")
    if not (np.all(np.isfinite(n)) and np.all(n > 0) and np.all(np.isfinite(t)) and np.all(t > 0)):
        raise InputError("n and t must be finite and > 0 (a log-log fit)", field="t")
    if np.unique(n).size < 2:
        raise InputError(f"the fit needs at least two distinct n, got {np.unique(n).size}", field="n")
    x, y = np.log(n), np.log(t)
    p, b = np.polyfit(x, y, 1)
    res = y - (p * x + b)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res**2)) / ss if ss > 0 else 1.0
    o = np.argsort(n)
    i, j = o[-2], o[-1]
    p_top = float((y[j] - y[i]) / (x[j] - x[i])) if n[j] != n[i] else float("nan")
    return ExponentFit(model, axis, float(p), float(math.exp(b)), int(n.min()), int(n.max()), int(n.size), r2, p_top)


def axes_of(disks_per_segment: int, segments: int, subsegments: int, model: str = "vp-paper") -> tuple[str, ...]:
    """The axes a size of ``model`` lies on (module text; the subsegments axis is the VP's only)."""
    out = []
    if segments == 2 and subsegments == 1:
        out.append("disks")
    if disks_per_segment == 4 and subsegments == 1:
        out.append("segments")
    if disks_per_segment == 4 and segments == 2 and model.startswith("vp"):
        out.append("subsegments")
    return tuple(out)


def grid(name: str = "report", models=MODELS, *, repeats: int = 3, budget_s: float | None = 1.0) -> list[dict]:
    """The points of grid ``name`` (:data:`GRIDS`) for ``models``, each measured once."""
    if name not in GRIDS:
        raise InputError(f"grid must be one of {', '.join(GRIDS)}, got {name!r}", field="grid")
    bad = [m for m in models if m not in MODELS]
    if bad:
        raise InputError(f"unknown model(s) {', '.join(bad)}; choose from {', '.join(MODELS)}", field="models")
    disks, segs, subs, solid_max = GRIDS[name]
    sizes = [(n, 2, 1) for n in disks] + [(4, s, 1) for s in segs] + [(4, 2, k) for k in subs]
    sizes = list(dict.fromkeys(sizes))
    timing = {"repeats": repeats, "budget_s": budget_s}
    pts = []
    for m in models:
        for n, s, k in sizes:
            if k > 1 and not m.startswith("vp"):
                continue
            if m == "solid" and n > solid_max:
                continue
            pts.append(point(m, n, s, k, **timing))
    return pts


def rows_from_records(records: list[dict]) -> list[ScalingRow]:
    """Rows of the measured records (``{"params": point, **measure(point)}``); records with an
    ``error`` are left out (:func:`compute` and :func:`run` report them)."""
    rows = []
    for rec in records:
        if "error" in rec:
            continue
        p = rec["params"]
        n, s, k = int(p["disks_per_segment"]), int(p["segments"]), int(p["subsegments"])
        rows.append(
            ScalingRow(
                model=p["model"],
                disks_per_segment=n,
                segments=s,
                subsegments=k,
                n_disks=int(rec["n_disks"]),
                n=int(rec["n"]),
                median_s=float(rec["median_s"]),
                first_call_s=float(rec["first_call_s"]),
                repeats=int(rec["repeats"]),
                converged=bool(rec["converged"]),
                iterations=rec.get("iterations"),
                path=str(rec.get("path", "")),
                mesh_s=float(rec.get("mesh_s", 0.0)),
                machine=str(rec.get("machine", "")),
                axes=axes_of(n, s, k, p["model"]),
            )
        )
    return rows


def fits_of(rows: list[ScalingRow]) -> list[ExponentFit]:
    """One fit per model and axis with at least two distinct n."""
    out = []
    for m in MODELS:
        for ax in AXES:
            rs = [r for r in rows if r.model == m and ax in r.axes]
            if len({r.n for r in rs}) >= 2:
                out.append(fit_exponent([r.n for r in rs], [r.median_s for r in rs], model=m, axis=ax))
    return out


def compute(points: list[dict], progress=None) -> tuple[ScalingData, list[str]]:
    """Measure ``points`` in this process, uncached (the benchmark, the tests): the data and the
    errors (one line per failed point)."""
    from validation.metrics import machine_description

    recs, errors = [], []
    it = points if progress is None else progress(points)
    for p in it:
        try:
            recs.append({"params": p, **measure(p)})
        except Exception as exc:  # noqa: BLE001 -- a failed size is reported, the others kept
            errors.append(f"{p['model']} {p['segments']}x{p['disks_per_segment']} sub {p['subsegments']}: {exc}")
    rows = rows_from_records(recs)
    return ScalingData(tuple(rows), tuple(fits_of(rows)), machine_description()), errors


def fit_table(fits) -> list[dict]:
    """The fits as table rows, with what each model's linear algebra implies."""
    return [
        {
            "model": f.model,
            "label": MODEL_LABELS[f.model],
            "axis": f.axis,
            "p": f.p,
            "p_top": f.p_top,
            "C_s": f.c_s,
            "n_min": f.n_min,
            "n_max": f.n_max,
            "points": f.points,
            "r2": f.r2,
            "linear_algebra": LINEAR_ALGEBRA[f.model],
        }
        for f in fits
    ]


def row_table(rows) -> list[dict]:
    """The rows as table rows (times in ms)."""
    return [
        {
            "model": r.model,
            "segments": r.segments,
            "disks_per_segment": r.disks_per_segment,
            "subsegments": r.subsegments,
            "n_disks": r.n_disks,
            "n": r.n,
            "median_ms": r.median_s * 1e3,
            "first_call_ms": r.first_call_s * 1e3,
            "repeats": r.repeats,
            "converged": r.converged,
            "iterations": r.iterations,
            "path": r.path,
            "axes": " ".join(r.axes),
        }
        for r in rows
    ]


def run(ctx: Context) -> StudyResult:
    res = StudyResult(NAME, TITLE)
    if ctx.quick:
        res.skipped.append("cost against robot size: skipped in --quick (timed solves; the full run has it)")
        return res
    from validation.metrics import machine_description
    from validation.registry import is_available

    models = [m for m in MODELS if m != "solid" or is_available("solid")]
    if "solid" not in models:
        res.skipped.append("solid: not available (scikit-fem/gmsh)")
    recs = ctx.grid(NAME, grid("report", models), measure, desc="scaling (timed)", serial=True)
    for rec in recs:
        if "error" in rec:
            p = rec["params"]
            res.skipped.append(f"{p['model']} {p['segments']}x{p['disks_per_segment']}: {rec['error']}")
    rows = rows_from_records(recs)
    fits = fits_of(rows)
    machines = sorted({r.machine for r in rows if r.machine}) or [machine_description()]
    res.data = ScalingData(tuple(rows), tuple(fits), "; ".join(machines))
    res.tables["points"] = row_table(rows)
    res.tables["exponents"] = fit_table(fits)
    disks, _, subs, solid_max = GRIDS["report"]
    res.notes.append(
        f"Sizes: 2 segments x {', '.join(map(str, disks))} disks per segment (the solid up to {solid_max}), and the "
        f"prototype at {', '.join(map(str, subs))} VP subsegments per spacing; every segment 0.12 m long, thinner "
        "disks as they get denser (same disk mass per length). Load: rod 1-1 at 10 N plus gravity (VP, rods); "
        "gravity only (beam, solid: they take no rod tension). The solid is a coarse P1 mesh (cost only). "
        "`python -m validation.bench scaling` runs the full grid (disks 4-64, segments 1-4, subsegments 1-8)."
    )
    res.notes.append(
        "Times are warm: one warm-up call (numba compilation or cache loading; the column first_call_ms), then the "
        "median of up to 3 solves within a 1 s budget per point, serially; a cached point keeps the times of the run "
        f"that computed it. Machine: {res.data.machine}."
    )
    for f in fits:
        if f.axis == "disks":
            res.notes.append(
                f"{MODEL_LABELS[f.model]}: p = {f.p:.2f} over n = {f.n_min}-{f.n_max} (top pair {f.p_top:.2f}); "
                f"its linear algebra: {LINEAR_ALGEBRA[f.model]}."
            )
    return res

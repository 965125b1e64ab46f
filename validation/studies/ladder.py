"""Study: the model ladder -- speed against accuracy of every rung on both robots (issue 23).

"Model no more than a scene needs": every model of the suite that can take the scene, from the
cheapest a robotics user reaches for to the exact reference, on the same load cases, each with
its time per solve and its tip error against the finest reference.

* **Tendon robot** -- the benchmark of Rao, Peyron, Lilge, Burgner-Kahrs (Front. Robot. AI 7,
  2021; :func:`vp_model.shipped.rao2021`, or the study's design if it is a tendon robot), no
  gravity, its load cases :data:`~validation.studies.ladder_cases.BENCHMARK_CASES` (tendon 1-1 at
  2, 4, 6, 8 N, three tendon pairs, a 0.5 N tip force).  Rungs
  (:func:`~validation.studies.ladder_cases.tendon_rungs`): the Cosserat rod per subsegment with the
  tendons straight between the disks (``cosserat-subsegment``: the finest, the reference), the VP
  at 1, 2, 4, 8 subsegments per spacing (n = 1 *is* the benchmark's piecewise constant curvature
  model, PCC: one constant-curvature arc per spacing, the tendon forces at the disks, the statics
  from the virtual power -- the same model, listed as "vp n=1 (PCC)"), constant curvature per
  segment (``cc``, mechanics-based: refuses tip loads, "not applicable" there), the pseudo-rigid
  body at 1, 2, 4 joints per subsegment (``prb``), the Cosserat rod per segment with distributed
  tendon loads (``cosserat-segment``, Rucker & Webster 2011) and PyElastica (the peers extra).
* **Rod-driven prototype** (:func:`vp_model.design.prototype`, or the study's design if it has
  rods), g = 9.81 m/s^2, frictionless: zero actuation, rod 1-1 at 10 N, rod 2-2 at 10 N.  Rungs
  (:func:`~validation.studies.ladder_cases.prototype_rungs`): the exact multi-backbone rods with
  free holes (the reference), the VP with the paper's and the coupled contact at 1, 2, 4
  subsegments, the beam and PyElastica at zero actuation only.  The rods and VP points are the
  actuated study's points (:mod:`validation.studies.actuated`, the same parameters under its name
  in the point cache), so a report computes each once.

Tables: ``ladder_rao2021`` and ``ladder_prototype`` (one row per rung and case:
:func:`~validation.studies.ladder_table.ladder_row`; errors in mm, in % of the tip's distance from
the base -- the benchmark's measure -- and in % of the tip deflection), ``ladder_summary`` (per
robot and rung: median and max error over the cases, median time, the Pareto front:
:func:`~validation.studies.ladder_table.summarize`).  ``vpfea select --robot rao2021 --tol PCT``
answers from the tendon table (:func:`~validation.studies.ladder_table.select_rung`).

Quick mode (``vpfea validate --quick``): every benchmark case on the fast rungs only (vp n = 1, 2;
cc; prb joints = 1; the reference), and the prototype's rod 2-2 at 10 N with the VP at one
subsegment (both contacts) against the rods (points the actuated study's quick grid already holds).
Every point is a serial, timed grid point (:mod:`validation.studies.ladder_points`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

from . import Context, StudyResult
from .ladder_cases import (
    BENCHMARK_CASES,
    PROTOTYPE_CASES,
    QUICK_PROTOTYPE_CASES,
    Rung,
    prototype_rungs,
    tendon_rungs,
)
from .ladder_points import POINT_VERSION, QUICK_TIMING_REPEATS, gravity_point, tendon_point
from .ladder_table import ladder_row, summarize

__all__ = ["NAME", "TITLE", "LadderData", "tendon_design", "rod_design", "tendon_ladder", "rod_ladder", "run"]

NAME = "ladder"
TITLE = "The model ladder: speed against accuracy on the tendon benchmark and the prototype"
#: table name -> robot key of its rows
TABLES = {"ladder_rao2021": "rao2021", "ladder_prototype": "prototype"}
#: rungs timed by one call (seconds to minutes per solve): the tendon robot's reference and PyElastica
SINGLE_CALL_MODELS = ("cosserat-subsegment", "pyelastica")
PUBLISHED_NOTE = (
    "The published benchmark's numbers (Rao et al. 2021: its models' tip errors and run times) are not "
    "available to the suite (neither the paper's tables nor tdcr-modeling's outputs are shipped), so the "
    "ladder is measured against the suite's own finest reference only; the published comparison is not made."
)


@dataclass(frozen=True)
class LadderData:
    """What the figures read: per robot key ("rao2021", "prototype") the design's name, the
    reference rung's label and the cases run."""

    robots: dict = field(default_factory=dict)


def tendon_design(ctx: Context):
    """The tendon robot of the ladder: the study's design if it has tendons and no rods, else rao2021."""
    d = ctx.design
    if d is not None and d.tendons and not d.rods:
        return d
    from vp_model.shipped import rao2021

    return rao2021()


def rod_design(ctx: Context):
    """The rod-driven robot of the ladder: the study's design if it has rods, else the prototype."""
    d = ctx.design
    if d is not None and d.rods:
        return d
    from vp_model.design import prototype

    return prototype()


def _robot_context(ctx: Context, design) -> tuple[Context, bool]:
    """``ctx`` if it runs ``design``, else a context of its own for it (the point cache is keyed by
    the runner's design); the flag says whether the caller must close it."""
    if ctx.design is not None and ctx.design.fingerprint() == design.fingerprint():
        return ctx, False
    sub = Context(
        quick=ctx.quick, cache_dir=ctx.cache_dir, progress=ctx.progress, design=design, fingerprint=ctx.fingerprint
    )
    return sub, True


def _available(rungs: list[Rung], robot: str, tendons: bool) -> tuple[list[Rung], list[str]]:
    """The rungs whose model is registered, importable and static; the rest with their reason."""
    from validation.registry import MODELS
    from validation.studies import model_availability

    av = model_availability(*dict.fromkeys(r.model for r in rungs))
    keep, skipped = [], []
    for r in rungs:
        a = av.get(r.model) or f"not registered (validation.registry has no model {r.model!r})"
        if not a.startswith("available"):
            skipped.append(f"ladder, {robot}: {r.label}: {a}")
        elif not MODELS[r.model].can("static"):
            skipped.append(f"ladder, {robot}: {r.label}: the registered model has no static solve")
        elif tendons and not MODELS[r.model].can("tendons") and not MODELS[r.model].can("tip-load"):
            skipped.append(
                f"ladder, {robot}: {r.label}: registered without the 'tendons' and 'tip-load' capabilities "
                "(it takes no load of the benchmark)"
            )
        else:
            keep.append(r)
    return keep, skipped


def _timing(r: Rung) -> str:
    return "single" if r.reference or r.model in SINGLE_CALL_MODELS else "warm"


def tendon_ladder(ctx: Context, design=None) -> tuple[list[dict], list[str]]:
    """(rows of ``ladder_rao2021``, skipped) for the tendon robot ``design`` (default
    :func:`tendon_design`), through ``ctx``'s runner (cached, serial timed points)."""
    design = design if design is not None else tendon_design(ctx)
    robot = "rao2021"
    rungs, skipped = _available(tendon_rungs(ctx.quick), robot, tendons=True)
    cases = [c for c in BENCHMARK_CASES.values() if all(t in design.tendon_names for t, _ in c.tensions_n)]
    skipped += [
        f"ladder, {robot}: case {c.name}: the design has no tendon {', '.join(t for t, _ in c.tensions_n)}"
        for c in BENCHMARK_CASES.values()
        if c not in cases
    ]
    ref = next((r for r in rungs if r.reference), None)
    if ref is None:
        skipped.append(f"ladder, {robot}: the reference (cosserat-subsegment) is not available: no errors measured")
    pts = [
        {
            "v": POINT_VERSION,
            "kind": "tendon",
            "model": r.model,
            "options": r.options,
            "case": c.name,
            "timing": _timing(r),
            # quick: one warm call after the warm-up (the full run's points keep their keys)
            **({"repeats": QUICK_TIMING_REPEATS} if ctx.quick and _timing(r) == "warm" else {}),
        }
        for r in rungs
        for c in cases
        if not r.cases or c.name in r.cases
    ]
    sub, own = _robot_context(ctx, design)
    try:
        recs = sub.grid(
            NAME, pts, functools.partial(tendon_point, design=design), desc="ladder, tendon robot", serial=True
        )
    finally:
        _release(ctx, sub, own)
    by = {(p["model"], repr(p["options"]), p["case"]): r for p, r in zip(pts, recs)}
    rows = []
    for c in cases:
        ref_rec = by.get((ref.model, repr(ref.options), c.name)) if ref is not None else None
        for r in rungs:
            rec = by.get((r.model, repr(r.options), c.name)) or _not_run(r, c.load(), design)
            rows.append(ladder_row(robot, r, c.name, rec, ref_rec, design.length_m, c.has_tip_load))
    return rows, skipped


def _release(ctx: Context, sub: Context, own: bool) -> None:
    """Close a context of :func:`_robot_context` and count its points in ``ctx``'s (the report's counts)."""
    if not own:
        return
    if sub._runner is not None:
        for k in ("total_computed", "total_loaded"):
            if hasattr(ctx.runner, k):
                setattr(ctx.runner, k, getattr(ctx.runner, k) + getattr(sub._runner, k, 0))
    sub.close()


def _not_run(rung: Rung, load, design) -> dict:
    """The record of a rung not run on a case: "not applicable" with the registry's reason where the
    model refuses the load, else "not run" with the rung's own reason."""
    from validation.registry import get_model

    try:
        get_model(rung.model).check_load(load, design)
    except Exception as exc:  # noqa: BLE001 -- the message is the reason
        return {"status": f"not applicable: {exc}", "converged": False}
    return {"status": f"not run: {rung.cases_note or 'not part of this rung'}", "converged": False}


def _actuated_record(rec: dict) -> dict:
    """An actuated-study record as a ladder record (its tip)."""
    out = dict(rec)
    if rec.get("converged") and rec.get("disk_positions_m") is not None:
        out["tip_m"] = list(rec["disk_positions_m"][-1])
    return out


def rod_ladder(ctx: Context, design=None) -> tuple[list[dict], list[str]]:
    """(rows of ``ladder_prototype``, skipped) for the rod-driven ``design`` (default
    :func:`rod_design`): the rods reference and the VP variants as the actuated study's points, the
    beam and PyElastica at zero actuation as this study's."""
    from . import actuated as act

    design = design if design is not None else rod_design(ctx)
    robot = "prototype"
    rungs, skipped = _available(prototype_rungs(ctx.quick), robot, tendons=False)
    cases = list(QUICK_PROTOTYPE_CASES if ctx.quick else PROTOTYPE_CASES)
    ref = next((r for r in rungs if r.reference), None)
    if ref is None:
        skipped.append(f"ladder, {robot}: the rods reference is not available: no errors measured")
    scene = {"gravity": 9.81, "mu": 0.0}
    recs: dict = {}
    sub, own = _robot_context(ctx, design)
    try:
        plan = []  # (rung, case, study, point)
        for r in rungs:
            for c in cases:
                if r.cases and c not in r.cases:
                    continue
                if r.model == "rods":
                    p = {"v": act.POINT_VERSION, "kind": "rods", "case": c, **scene, "holes": r.options["holes"]}
                    plan.append((r, c, "actuated:rods", p))
                elif r.model == "vp":
                    p = {"v": act.POINT_VERSION, "kind": "vp", "case": c, **scene, **r.options}
                    plan.append((r, c, "actuated:vp", p))
                else:
                    p = {"v": POINT_VERSION, "kind": "gravity", "model": r.model, "options": r.options, "case": c}
                    plan.append((r, c, "ladder", {**p, "timing": _timing(r)}))
        fns = {
            "actuated:rods": ("actuated", functools.partial(act._ref_point, design=design)),
            "actuated:vp": ("actuated", functools.partial(act._vp_point, design=design)),
            "ladder": (NAME, functools.partial(gravity_point, design=design)),
        }
        for kind, (study, fn) in fns.items():
            group = [(r, c, p) for r, c, k, p in plan if k == kind]
            if not group:
                continue
            out = sub.grid(study, [p for _, _, p in group], fn, desc=f"ladder, {robot}", serial=True)
            for (r, c, _), rec in zip(group, out):
                recs[(r.label, c)] = _actuated_record(rec) if study == "actuated" else rec
    finally:
        _release(ctx, sub, own)
    from validation.cases import get_case

    rows = []
    for c in cases:
        ref_rec = recs.get((ref.label, c)) if ref is not None else None
        for r in rungs:
            rec = recs.get((r.label, c)) or _not_run(r, get_case(c).load, design)
            rows.append(ladder_row(robot, r, c, rec, ref_rec, design.length_m, tip_load=False))
    return rows, skipped


def _timing_note(rows: list[dict]) -> str:
    machines = sorted({r.get("machine", "") for r in rows if r.get("machine")})
    return (
        "Times per solve: warm rungs (timing = warm): one warm-up call (numba compilation or cache loading, "
        "its time the column first_call_s, made once per rung, kind of load and process: empty on the points "
        "after it), then the median of up to 3 solves, fewer once 0.3 s were spent; "
        "the tendon robot's reference and PyElastica (timing = single, PyElastica up to minutes per solve): one "
        "timed call. This study's points run serially in the main process; the prototype's rods and VP points "
        "are the actuated study's (up to 3 warm solves within 0.5 s, timed where that study ran them). A "
        "cached point keeps the times of the run that computed it."
        + (f" Machine: {'; '.join(machines)}." if machines else "")
    )


def _agreement_note(rows: list[dict]) -> str | None:
    """The finest VP against the reference on the tendon robot (issue 23's target)."""
    vp = [r for r in rows if r["model"] == "vp" and r["tip_error_mm"] is not None]
    if not vp:
        return None
    finest = max(vp, key=lambda r: int(r["options"].split("=")[-1]) if "=" in r["options"] else 0)["rung"]
    rs = [r for r in vp if r["rung"] == finest]
    w = max(rs, key=lambda r: r["tip_error_mm"])
    return (
        f"VP with tendons against the reference on the tendon robot: {finest} is within "
        f"{w['tip_error_mm']:.3g} mm ({w['tip_error_pct_distance']:.3g} % of the tip's distance from the base, "
        f"{w['tip_error_pct_deflection']:.3g} % of the deflection; worst case {w['case']}) over {len(rs)} cases."
    )


def run(ctx: Context) -> StudyResult:
    res = StudyResult(NAME, TITLE)
    td, rd = tendon_design(ctx), rod_design(ctx)
    t_rows, t_skip = tendon_ladder(ctx, td)
    p_rows, p_skip = rod_ladder(ctx, rd)
    res.tables["ladder_rao2021"] = t_rows
    res.tables["ladder_prototype"] = p_rows
    res.tables["ladder_summary"] = summarize(t_rows + p_rows)
    res.skipped.extend(t_skip + p_skip)

    def ref_label(rows):
        return next((r["rung"] for r in rows if r["reference"]), "none")

    res.data = LadderData(
        robots={
            "rao2021": {"design": td.name, "reference": ref_label(t_rows), "cases": len({r["case"] for r in t_rows})},
            "prototype": {"design": rd.name, "reference": ref_label(p_rows), "cases": len({r["case"] for r in p_rows})},
        }
    )
    res.notes.append(PUBLISHED_NOTE)
    res.notes.append(
        "vp n=1 (PCC): the benchmark's piecewise constant curvature model (one arc per disk spacing, the "
        "tendon forces at the disks from the eyelet geometry) is the VP with tendons at one subsegment per "
        "spacing -- the same model, so it is not a separate rung."
    )
    res.notes.append(
        "Errors against the finest reference of each robot (the Cosserat rod per subsegment, tendons straight "
        "between disks; the exact multi-backbone rods with free holes): tip_error_pct_distance = |p - p_ref| / "
        "|p_ref| x 100 (the benchmark's measure, % of the tip's distance from the base), "
        "tip_error_pct_deflection = |p - p_ref| / |p_ref - (0, 0, L)| x 100 (vpfea select's measure). "
        "'not applicable' rows are loads a model cannot take (cc: tip loads; beam, PyElastica: rod tensions)."
    )
    agree = _agreement_note(t_rows)
    if agree:
        res.notes.append(agree)
    if ctx.quick:
        res.notes.append(
            "Quick run: the tendon robot's cases on the fast rungs only (vp n=1, 2; cc; prb joints=1; the "
            "reference) and the prototype's rod22-10N on the VP at one subsegment; the full run has every rung. "
            f"Its warm rungs are timed by {QUICK_TIMING_REPEATS} warm solve after the warm-up (no median)."
        )
    res.notes.append(_timing_note(t_rows + p_rows))
    return res

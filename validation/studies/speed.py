"""Study 3: speed versus accuracy, with the Pareto front.

Every model and discretisation of the convergence study is a point (median wall time of
repeated warm solves measured in one run of that point, after one warm-up call whose time --
numba compilation or cache loading, mesh loading -- is its own column ``first_call_s``; error
against the best converged reference).  The reference is the solid model's Richardson limit when the solid
refinement ran, else the beam model's converged ``sliding`` answer (the FE model with
the VP's rod assumption).  Errors below 1e-10 % are plotted at that floor.
"""

from __future__ import annotations

import numpy as np

from validation.metrics import pareto_front

from . import Context, StudyResult
from .data import SpeedData

NAME = "speed"
TITLE = "Speed versus accuracy (Pareto front)"
ERROR_FLOOR_PCT = 1e-10
#: (quantity, cost column) pairs charted
TARGETS = (("f1_hz", "time_modes_s"), ("tip_sag_mm", "time_static_s"))


def reference(conv) -> tuple[str, dict]:
    """The solid's converged answers when its refinement is trustworthy, else the beam's (sliding)."""
    from .convergence import trusted

    lim = conv.data.limits
    if "solid" in lim:
        vals = {q: trusted(conv, "solid", q) for q, _ in TARGETS}
        if all(lab.endswith("(converged)") for _, lab in vals.values()):
            return "solid (converged)", {q: v for q, (v, _) in vals.items()}
    return "beam-sliding (converged)", lim["beam-sliding"]


def actuated_pareto(act) -> list[dict]:
    """Cost against error on the actuated cases: per model (VP variant, rods tied/free), the
    median over the scenes of each scene's warm solve time (``first_call_s``: the slowest warm-up
    call over the scenes, where compilation or cache loading shows) and the worst tip error (% of
    the free-hole reference deflection); a model that failed on any scene is kept with ``failures`` > 0 and
    its worst error over the scenes it solved (and says so in its label).  The reference itself
    is left out (zero error by definition)."""
    rows = act.tables.get("tip_errors", []) if act is not None else []
    reps_all = sorted({int(r["repeats"]) for r in rows if r.get("repeats")})
    n_all = "?" if not reps_all else (str(reps_all[0]) if len(reps_all) == 1 else f"{reps_all[0]} to {reps_all[-1]}")
    out = []
    for model in dict.fromkeys(r["model"] for r in rows):
        if "reference" in model:  # the reference is not measured against itself
            continue
        rs = [r for r in rows if r["model"] == model]
        errs = [r["tip_error_pct"] for r in rs if r["tip_error_pct"] is not None]
        times = [r["wall_time_s"] for r in rs if r["wall_time_s"] is not None]
        if not errs or not times:
            continue
        e = max(errs)
        fails = sum(not r["converged"] for r in rs)
        firsts = [r["first_call_s"] for r in rs if r.get("first_call_s") is not None]
        reps = sorted({int(r["repeats"]) for r in rs if r.get("repeats")})
        warm = all(r.get("timing") == "warm" for r in rs)
        timing = (
            f"warm: per scene the median of {n_all} solves after a warm-up call (one per solver and worker "
            "process; the first call, compilation or cache loading, is the table's first_call_s, not drawn), "
            "the median over the scenes drawn"
            if warm
            else "median over the scenes of one solve each (no warm-up: first calls included)"
        )
        out.append(
            {
                "model": "rods" if model.startswith("rods") else "vp",
                "level": model + (f" ({fails} of {len(rs)} failed)" if fails else ""),
                "scenes": len(rs),
                "failures": fails,
                "wall_time_s": float(np.median(times)),
                "first_call_s": float(max(firsts)) if firsts else float("nan"),
                "repeats": reps[-1] if reps else None,
                "timing": timing,
                "machine": "; ".join(sorted({r["machine"] for r in rs if r.get("machine")})),
                "error_pct": e,
                "error_pct_plotted": max(e, ERROR_FLOOR_PCT),
            }
        )
    # the front among the models that solved every scene (a model with failures is drawn, never on it)
    ok = [r for r in out if r["failures"] == 0]
    front = pareto_front([r["wall_time_s"] for r in ok], [r["error_pct_plotted"] for r in ok])
    for r in out:
        r["pareto"] = False
    for r, f in zip(ok, front):
        r["pareto"] = bool(f)
    return out


def run(ctx: Context) -> StudyResult:
    conv = ctx.need("convergence")
    res = StudyResult(NAME, TITLE)
    ref_name, ref = reference(conv)
    for q, cost in TARGETS:
        rows = []
        for p in conv.tables["points"]:
            err = abs(p[q] - ref[q]) / abs(ref[q]) * 100.0
            rows.append(
                {
                    "model": p["family"],
                    "level": p["level"],
                    "dofs": p["dofs"],
                    "wall_time_s": p[cost],
                    "first_call_s": p.get(cost.replace("time_", "first_call_", 1), float("nan")),
                    "repeats": p.get("repeats"),
                    "machine": p.get("machine", ""),
                    q: p[q],
                    "error_pct": err,
                    "error_pct_plotted": max(err, ERROR_FLOOR_PCT),
                }
            )
        front = pareto_front([r["wall_time_s"] for r in rows], [r["error_pct_plotted"] for r in rows])
        for r, f in zip(rows, front):
            r["pareto"] = bool(f)
        res.tables[f"pareto_{q}"] = rows
    act = actuated_pareto(ctx.need("actuated"))
    if act:
        res.tables["pareto_actuated_tip"] = act
    else:
        res.skipped.append("actuated Pareto: no actuated cross-validation data")
    res.data = SpeedData(reference=ref_name, reference_values=ref)
    if "solid" in conv.data.limits and not ref_name.startswith("solid"):
        from .convergence import trusted

        res.notes.append(
            "The solid refinement is not used as the reference: "
            + "; ".join(trusted(conv, "solid", q)[1] for q, _ in TARGETS)
        )
    res.notes.append(
        f"Reference: {ref_name}: f1 = {ref['f1_hz']:.6g} Hz, tip sag = {ref['tip_sag_mm']:.6g} mm. "
        "Times are warm: one warm-up call first (its time, numba compilation or cache loading and mesh "
        "loading, is the column first_call_s), then the median of repeated solves measured within one run "
        "of each point, serially; a cached point keeps the times (and the machine) of the run that computed it."
        + (
            " Quick mode: one warm solve per point, no median (repeats = 1 in the tables)."
            if any(p.get("repeats") == 1 for p in conv.tables["points"])
            else ""
        )
    )
    if conv.skipped:
        res.skipped.extend(conv.skipped)
    return res

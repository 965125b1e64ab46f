"""Study 3: speed versus accuracy, with the Pareto front.

Every model and discretisation of the convergence study is a point (median wall time of
repeated solves measured in one run of that point, error against the best converged
reference).  The reference is the solid model's Richardson limit when the solid
refinement ran, else the beam model's converged ``sliding`` answer (the FE model with
the VP's rod assumption).  Errors below 1e-10 % are plotted at that floor.
"""

from __future__ import annotations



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


def run(ctx: Context) -> StudyResult:
    conv = ctx.need("convergence")
    res = StudyResult(NAME, TITLE)
    ref_name, ref = reference(conv)
    for q, cost in TARGETS:
        rows = []
        for p in conv.tables["points"]:
            err = abs(p[q] - ref[q]) / abs(ref[q]) * 100.0
            rows.append({"model": p["family"], "level": p["level"], "dofs": p["dofs"], "wall_time_s": p[cost],
                         q: p[q], "error_pct": err, "error_pct_plotted": max(err, ERROR_FLOOR_PCT)})
        front = pareto_front([r["wall_time_s"] for r in rows], [r["error_pct_plotted"] for r in rows])
        for r, f in zip(rows, front):
            r["pareto"] = bool(f)
        res.tables[f"pareto_{q}"] = rows
    res.data = SpeedData(reference=ref_name, reference_values=ref)
    if "solid" in conv.data.limits and not ref_name.startswith("solid"):
        from .convergence import trusted

        res.notes.append("The solid refinement is not used as the reference: "
                         + "; ".join(trusted(conv, "solid", q)[1] for q, _ in TARGETS))
    res.notes.append(f"Reference: {ref_name}: f1 = {ref['f1_hz']:.6g} Hz, tip sag = {ref['tip_sag_mm']:.6g} mm. "
                     "Times are medians of repeated solves measured within one run of each point; a cached point "
                     "keeps the times of the run that computed it.")
    if conv.skipped:
        res.skipped.extend(conv.skipped)
    return res

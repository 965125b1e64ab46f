"""Study 7: model selection -- "model no more than a scene needs".

For a scene (load case, output wanted, tolerance in %) pick the cheapest model and
discretisation whose *measured* error (from the convergence data, against the best
converged reference) meets the tolerance; never one whose measured error exceeds it.

Outputs: ``f1`` (first gravity-plane bending frequency; zero actuation), ``tip`` (tip
position: the sag under gravity for zero actuation; for tension cases the tip error in % of
the tip deflection).  Tension cases are measured against the exact rods reference
(:mod:`validation.studies.actuated`, free holes, frictionless, g = 9.81): the candidates are
the VP variants and the rods model with tied holes; the reference itself is never a
candidate (a model is not measured against itself).  A tension case the actuated study did
not run falls back to the VP against its own Richardson limit in subsegments, and says so.
"""

from __future__ import annotations

import math

from . import Context, StudyResult

NAME = "selection"
TITLE = "Model selection: the cheapest model that meets a tolerance"
OUTPUTS = ("f1", "tip")
DEFAULT_SCENES = (
    [("zero-actuation", "f1", t) for t in (10.0, 1.0, 0.1, 1e-3)]
    + [("zero-actuation", "tip", t) for t in (10.0, 1.0, 0.1)]
    + [("rod22-10N", "tip", t) for t in (1.0, 0.1, 0.01, 1e-3)]
)


def actuated_candidates(act, case: str, mu: float = 0.0, gravity: float = 9.81) -> list[dict]:
    """Candidates of a tension case from the actuated cross-validation (empty if it lacks the case)."""
    rows = act.tables.get("tip_errors", []) if act is not None else []
    out = []
    for r in rows:
        if r["case"] != case or r["mu"] != mu or r["gravity_m_s2"] != gravity or "reference" in r["model"]:
            continue
        model, _, level = r["model"].partition(",")
        out.append(
            {
                "model": "vp" if model.startswith("VP") else "rods",
                "level": r["model"],
                "dofs": r["dofs"],
                "cost_s": r["wall_time_s"],
                "error_pct": r["tip_error_pct"] if r["tip_error_pct"] is not None else math.inf,
                "reference": "rods, free holes (exact multi-backbone reference)",
            }
        )
    return out


def candidates(conv, case: str, output: str, act=None) -> list[dict]:
    """(model, level, error %, cost s, dofs) for every discretisation that answers the scene;
    tension cases from ``act`` (the actuated study) when it has the case."""
    from .speed import reference

    if output not in OUTPUTS:
        raise ValueError(f"output must be one of {', '.join(OUTPUTS)}, got {output!r}")
    out = []
    if case == "zero-actuation":
        ref_name, ref = reference(conv)
        ref_family = ref_name.split(" ")[0]
        q, cost = ("f1_hz", "time_modes_s") if output == "f1" else ("tip_sag_mm", "time_static_s")
        for p in conv.tables["points"]:
            if p["family"] == ref_family:  # never a model measured against its own limit
                continue
            out.append(
                {
                    "model": p["family"],
                    "level": p["level"],
                    "dofs": p["dofs"],
                    "cost_s": p[cost],
                    "error_pct": abs(p[q] - ref[q]) / abs(ref[q]) * 100,
                    "reference": ref_name,
                }
            )
        return out
    if output != "tip":
        raise ValueError(f"case {case!r}: only output 'tip' is available for tension cases")
    act_rows = actuated_candidates(act, case)
    if not act_rows:
        cases = sorted({r["case"] for r in (act.tables.get("tip_errors", []) if act is not None else [])})
        raise ValueError(
            f"case {case!r} is not in the actuated cross-validation data (cases: "
            f"{', '.join(cases) or 'none'}; the full grid has every paper case)"
        )
    return act_rows


#: costs within this fraction of the cheapest are a tie (timing noise must not flip a choice);
#: ties go to the fewest dofs, then the name
COST_MARGIN = 0.25


def select(conv, case: str, output: str, tol_pct: float, act=None) -> dict:
    """The cheapest candidate with measured error <= tol_pct (``choice`` None if none)."""
    if not (tol_pct > 0):
        raise ValueError(f"--tol must be > 0 (%), got {tol_pct!r}")
    cands = candidates(conv, case, output, act)
    ok = [c for c in cands if c["error_pct"] <= tol_pct]
    choice = None
    if ok:
        cheapest = min(c["cost_s"] for c in ok)
        ties = [c for c in ok if c["cost_s"] <= cheapest * (1 + COST_MARGIN)]
        choice = min(ties, key=lambda c: (c["dofs"], str(c["model"]), str(c["level"])))
    message = ""
    if choice is None:
        message = f"no model in the data meets {tol_pct:g} %"
        if cands and cands[0]["reference"].startswith("rods"):
            message += (
                " against the rods reference; only the reference itself (vpfea static --model rods) "
                "answers this scene to that tolerance"
            )
    return {
        "case": case,
        "output": output,
        "tol_pct": tol_pct,
        "choice": choice,
        "candidates": cands,
        "message": message,
    }


def run(ctx: Context) -> StudyResult:
    conv = ctx.need("convergence")
    act = ctx.need("actuated")
    res = StudyResult(NAME, TITLE)
    rows = []
    scenes = list(DEFAULT_SCENES) + [(c, "tip", t) for c in ("rod11-30N", "rod22-30N") for t in (10.0, 5.0, 1.0)]
    for case, out, tol in scenes:
        s = select(conv, case, out, tol, act)
        c = s["choice"] or {}
        rows.append(
            {
                "case": case,
                "output": out,
                "tol_pct": tol,
                "model": c.get("model", "none"),
                "level": c.get("level"),
                "expected_error_pct": c.get("error_pct"),
                "cost_s": c.get("cost_s"),
                "dofs": c.get("dofs"),
                "reference": c.get("reference", ""),
                "message": s["message"],
            }
        )
    res.tables["choices"] = rows
    res.notes.append(
        "level = VP subsegments or beam elements per spacing (or solid element length in m); cost = "
        "median wall time of one solve. Errors are measured against the reference, so a model's "
        "own modelling error counts: the VP with the paper's lumping never meets 1 % on f1."
    )
    return res

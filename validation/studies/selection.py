"""Study 7: model selection -- "model no more than a scene needs".

For a scene (load case, output wanted, tolerance in %) pick the cheapest model and
discretisation whose *measured* error (from the convergence data, against the best
converged reference) meets the tolerance; never one whose measured error exceeds it.

Outputs: ``f1`` (first gravity-plane bending frequency; zero actuation), ``tip`` (tip
position: the sag under gravity for zero actuation, the paper's % measure for tension
cases).  Tension cases have only the VP model (the FE models take gravity only), whose
reference is its own Richardson limit in subsegments.
"""

from __future__ import annotations

import math

import numpy as np

from . import Context, StudyResult

NAME = "selection"
TITLE = "Model selection: the cheapest model that meets a tolerance"
OUTPUTS = ("f1", "tip")
DEFAULT_SCENES = [("zero-actuation", "f1", t) for t in (10.0, 1.0, 0.1, 1e-3)] + \
                 [("zero-actuation", "tip", t) for t in (10.0, 1.0, 0.1)] + \
                 [("rod22-10N", "tip", t) for t in (1.0, 0.1, 0.01, 1e-3)]


def candidates(conv, case: str, output: str) -> list[dict]:
    """(model, level, error %, cost s, dofs) for every discretisation that answers the scene."""
    from .speed import reference

    if output not in OUTPUTS:
        raise ValueError(f"output must be one of {', '.join(OUTPUTS)}, got {output!r}")
    out = []
    if case == "zero-actuation":
        ref_name, ref = reference(conv)
        q, cost = ("f1_hz", "time_modes_s") if output == "f1" else ("tip_sag_mm", "time_static_s")
        for p in conv.tables["points"]:
            out.append({"model": p["family"], "level": p["level"], "dofs": p["dofs"], "cost_s": p[cost],
                        "error_pct": abs(p[q] - ref[q]) / abs(ref[q]) * 100, "reference": ref_name})
        return out
    if output != "tip":
        raise ValueError(f"case {case!r}: only output 'tip' (VP statics) is available for tension cases")
    lim = conv.data.limits["vp"]
    kx, kz = f"{case}_tip_x_mm", f"{case}_tip_z_mm"
    if kx not in lim:
        raise ValueError(f"case {case!r} is not in the convergence data (tracked: "
                         f"{', '.join(k[:-9] for k in lim if k.endswith('_tip_x_mm'))})")
    ref = np.array([lim[kx], lim[kz]])
    for r in conv.data.raw:
        if r.get("family") != "vp" or "tension" not in r:
            continue
        t = r["tension"][case]
        tip = np.asarray(t["disk_positions_m"])[-1] * 1e3
        err = float(np.linalg.norm(tip[[0, 2]] - ref) / np.linalg.norm(ref) * 100)
        out.append({"model": "vp", "level": r["level"], "dofs": t["dofs"], "cost_s": t["wall_time_s"],
                    "error_pct": err if t["converged"] else math.inf, "reference": "vp (Richardson limit)"})
    return out


def select(conv, case: str, output: str, tol_pct: float) -> dict:
    """The cheapest candidate with measured error <= tol_pct (``choice`` None if none)."""
    if not (tol_pct > 0):
        raise ValueError(f"--tol must be > 0 (%), got {tol_pct!r}")
    cands = candidates(conv, case, output)
    ok = [c for c in cands if c["error_pct"] <= tol_pct]
    choice = min(ok, key=lambda c: (c["cost_s"], c["dofs"])) if ok else None
    return {"case": case, "output": output, "tol_pct": tol_pct, "choice": choice, "candidates": cands,
            "message": "" if choice else f"no model in the convergence data meets {tol_pct:g} %"}


def run(ctx: Context) -> StudyResult:
    conv = ctx.need("convergence")
    res = StudyResult(NAME, TITLE)
    rows = []
    for case, out, tol in DEFAULT_SCENES:
        s = select(conv, case, out, tol)
        c = s["choice"] or {}
        rows.append({"case": case, "output": out, "tol_pct": tol, "model": c.get("model", "none"),
                     "level": c.get("level"), "expected_error_pct": c.get("error_pct"), "cost_s": c.get("cost_s"),
                     "dofs": c.get("dofs"), "reference": c.get("reference", ""), "message": s["message"]})
    res.tables["choices"] = rows
    res.notes.append("level = VP subsegments or beam elements per spacing (or solid element length in m); cost = "
                     "median wall time of one solve. Errors are measured against the reference, so a model's "
                     "own modelling error counts: the VP with the paper's lumping never meets 1 % on f1.")
    return res

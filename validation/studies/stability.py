"""Study 4: where the methods fail -- maps of success, iterations and error.

Maps (every failure is a row with ``converged = False`` and the solver's message, never
a silent number):

* ``straight``: k -> 0 starts.  The paper starts zero-actuation runs from beta = -0.001 1/m
  to dodge the k = 0 singularity (Sec. 6.1); our kinematics is exact at k = 0, so starts
  at exactly 0, 1e-12, 1e-6 and -0.001 1/m (planar and spatial solves) must all reach
  the same equilibrium.
* ``tension``: rod 1-1 and rod 2-2 tensions up to failure of the static solve (or of
  the model: k r_h -> 1 makes a rod's radius of curvature vanish, Eq. (26)), with the
  Euler load of a core span between disks (pinned, pi^2 E J / L_0^2) as the buckling mark
  for the compressed core.
* ``friction``: contraction of the contact/friction fixed-point iteration against mu
  (median ratio of successive Table-2 errors; >= 1 means it stopped contracting).
* ``regularization``: the contact least squares' condition number and the effect of the
  Tikhonov weight (``Friction.contact_regularization``) against tension, including the
  gravity-free case where consecutive arcs have equal curvature and the problem is
  exactly singular.
* ``solid``: P1 vs P2 on one coarse mesh (locking), full run only, solid model present.
* explicit vs implicit integrators against d_sat and mu: waits for VP dynamics.

What one grid point of each map computes is in :mod:`validation.studies.stability_points`;
this module lays out the grids and turns their records into rows and verdicts.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from . import Context, StudyResult
from .stability_points import (
    contact_matrix_condition,  # noqa: F401  (re-exported)
    coupled_point,
    integrator_point,
    regularization_point,
    solid_point,
    straight_point,
    tension_point,
)

NAME = "stability"
TITLE = "Stability maps: where the solvers and models fail"


# --- straight starts ----------------------------------------------------------------------


def straight_map(ctx: Context) -> list[dict]:
    cases = (
        ["zero-actuation", "rod11-10N", "rod22-10N"]
        if ctx.quick
        else ["zero-actuation", "rod11-10N", "rod22-10N", "rod11-30N", "rod11-25N-rod22-10N"]
    )
    pts = [
        {"map": "straight", "case": c, "beta0": b, "planar": pl}
        for c in cases
        for b in (0.0, 1e-12, 1e-6, -1e-3)
        for pl in ("auto", "spatial")
    ]
    rows = ctx.grid(NAME, pts, functools.partial(straight_point, design=ctx.design), desc="k->0 starts")
    out = []
    ref = {}
    for r in rows:
        p = r["params"]
        if p["beta0"] == 0.0 and p["planar"] == "auto" and r.get("converged"):
            ref[p["case"]] = np.asarray(r["tip_mm"])
    for r in rows:
        p = r["params"]
        d = (
            float(np.linalg.norm(np.asarray(r["tip_mm"]) - ref[p["case"]]))
            if r.get("converged") and p["case"] in ref
            else math.nan
        )
        out.append(
            {
                "case": p["case"],
                "beta0_per_m": p["beta0"],
                "solve": p["planar"],
                "converged": bool(r.get("converged")),
                "newton_iterations": r.get("iterations"),
                "tip_change_mm": d,
                "message": r.get("message", r.get("error", "")),
            }
        )
    return out


# --- tension sweep ---------------------------------------------------------------------------


def tension_map(ctx: Context) -> list[dict]:
    from vp_model.design import prototype  # noqa: F401

    tens = [10.0, 100.0, 300.0] if ctx.quick else [5.0, 10.0, 20.0, 30.0, 50.0, 75.0, 100.0, 150.0, 200.0, 300.0, 500.0]
    pts = [{"map": "tension", "rod": rod, "tension_n": t} for rod in ("1-1", "2-2") for t in tens]
    rows = ctx.grid(NAME, pts, functools.partial(tension_point, design=ctx.design), desc="tension sweep")
    seg = ctx.design.segments[0]
    p_span = math.pi**2 * seg.core.bending_stiffness_n_m2 / seg.disk_spacing_m**2
    out = []
    for r in rows:
        p = r["params"]
        ok = bool(r.get("converged")) and r.get("finite", False)
        verdict = "ok"
        if not ok:
            verdict = "static solve failed"
        elif r["max_k_rh"] >= 0.5:
            verdict = "k r_h >= 0.5: rod radius of curvature within 2 r_h (model near its limit)"
        if p["tension_n"] >= p_span:
            verdict += "; tension above the core span's Euler load (buckling between disks possible)"
        out.append(
            {
                "rod": p["rod"],
                "tension_n": p["tension_n"],
                "converged": ok,
                "newton_iterations": r.get("iterations"),
                "attempts": r.get("steps"),
                "tip_x_mm": r.get("tip_mm", [math.nan])[0],
                "max_k_rh": r.get("max_k_rh"),
                "max_contact_n": r.get("max_contact_n"),
                "span_euler_load_n": p_span,
                "verdict": verdict,
                "message": r.get("message", r.get("error", "")),
            }
        )
    # a converged point whose tip jumps relative to its neighbours: a branch switch, not a trend
    from validation.diagnostics import sweep_jumps

    for rod in ("1-1", "2-2"):
        pts_ok = [(i, r) for i, r in enumerate(out) if r["rod"] == rod and r["converged"]]
        ok_rows = [rows[i] for i, _ in pts_ok]
        if len(pts_ok) >= 5:  # a jump needs neighbours on both sides at a fine enough spacing
            jumps = sweep_jumps([r["tension_n"] for _, r in pts_ok], [np.asarray(o["tip_mm"]) * 1e-3 for o in ok_rows])
            for j in jumps:
                out[pts_ok[j][0]]["verdict"] += "; tip jumps from the previous tension (suspect branch)"
    return out


# --- friction contraction ----------------------------------------------------------------------


def friction_map(ctx: Context) -> list[dict]:
    from . import friction

    mus = [0.0, 0.2, 0.5, 1.0, 2.0, 4.0] if ctx.quick else [0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0]
    out = []
    for col in friction.COLUMNS:
        for r in friction.evaluate(ctx, col, mus):
            err = r.get("errors_pct") or []
            rho = r.get("contraction")
            last = err[-1] if err else math.nan
            if "error" in r:
                verdict = f"failed: {r['error']}"
            elif r["params"]["mu"] == 0:
                verdict = "no friction: one contact solve"
            elif rho is not None and np.isfinite(rho) and rho < 1 and last < 1e-2:
                verdict = "contracting"
            else:
                verdict = "not contracting (fixed-point iteration stalls or diverges)"
            out.append(
                {
                    "column": col,
                    "mu": r["params"]["mu"],
                    "converged": r.get("converged"),
                    "contraction_ratio": rho,
                    "error_it1_pct": err[0] if err else math.nan,
                    "error_it9_pct": last,
                    "verdict": verdict,
                }
            )
    return out


# --- contact regularization and conditioning ----------------------------------------------------


def regularization_map(ctx: Context) -> list[dict]:
    regs = [0.0, 1e-3, 1e-1] if ctx.quick else [0.0, 1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 1e-1]
    tens = [30.0] if ctx.quick else [1.0, 3.0, 10.0, 30.0]
    pts = [
        {"map": "regularization", "tension_n": t, "gravity": g, "reg": reg}
        for g in (9.81, 0.0)
        for t in tens
        for reg in regs
    ]
    rows = ctx.grid(
        NAME, pts, functools.partial(regularization_point, design=ctx.design), desc="contact regularization"
    )
    ref, ref_reg = {}, {}
    for r in sorted(rows, key=lambda r: r["params"]["reg"]):
        p = r["params"]
        key = (p["tension_n"], p["gravity"])
        if key not in ref and r.get("converged"):  # the smallest weight that converged
            ref[key] = np.asarray(r["tip_mm"])
            ref_reg[key] = p["reg"]
    out = []
    for r in rows:
        p = r["params"]
        key = (p["tension_n"], p["gravity"])
        d = float(np.linalg.norm(np.asarray(r["tip_mm"]) - ref[key])) if r.get("converged") and key in ref else math.nan
        out.append(
            {
                "tension_n": p["tension_n"],
                "gravity_m_s2": p["gravity"],
                "regularization": p["reg"],
                "converged": bool(r.get("converged")),
                "cond_A": r.get("cond_A"),
                "max_contact_n": r.get("max_contact_n"),
                "tip_change_mm_vs_smallest_converged": d,
                "reference_regularization": ref_reg.get(key),
                "message": r.get("message", r.get("error", "")),
            }
        )
    return out


# --- solid: P1 vs P2 locking ------------------------------------------------------------------------


def solid_map(ctx: Context, res: StudyResult) -> list[dict]:
    from validation.studies import model_availability

    av = model_availability("solid")["solid"]
    if ctx.quick:
        res.skipped.append("solid P1 vs P2 / coarse meshes: skipped in --quick")
        return []
    if not av.startswith("available"):
        res.skipped.append(f"solid P1 vs P2 / coarse meshes: {av}")
        return []
    pts = [{"map": "solid", "order": o, "h": 8e-3, "circ": 6} for o in (1, 2)]
    # memory: the P2 point (70 800 DOFs) peaks at 0.8 GB RSS in its process (P1: 0.25 GB)
    rows = ctx.grid(NAME, pts, functools.partial(solid_point, design=ctx.design), desc="solid P1/P2", memory_gb=1.0)
    conv = ctx.need("convergence").data.limits.get("solid", {})
    ref = conv.get("f1_hz", math.nan)
    out = []
    for r in rows:
        p = r["params"]
        f1 = r.get("f1_hz", math.nan)
        out.append(
            {
                "order": p["order"],
                "element_length_mm": p["h"] * 1e3,
                "circumferential": p["circ"],
                "dofs": r.get("dofs"),
                "f1_hz": f1,
                "f1_error_pct_vs_solid_limit": (f1 - ref) / ref * 100 if np.isfinite(ref) else math.nan,
                "message": r.get("error", ""),
            }
        )
    return out


# --- dynamics: explicit vs implicit against d_sat and mu ------------------------------------------


def dynamics_map(ctx: Context, res: StudyResult) -> list[dict]:
    from validation.studies import model_availability

    av = model_availability("vp")["vp"]
    label = "explicit vs implicit integrators against d_sat and mu"
    if ctx.quick:
        res.skipped.append(f"{label}: skipped in --quick")
        return []
    if not av.startswith("available"):
        res.skipped.append(f"{label}: {av}")
        return []
    pts = [
        {"map": "integrators", "method": m, "d_sat": d, "mu": mu, "t_end": 0.1}
        for m in ("RK45", "Radau")
        for d in (0.05, 0.005)
        for mu in (0.22,)
    ]
    rows = ctx.grid(NAME, pts, functools.partial(integrator_point, design=ctx.design), desc="integrators")
    out = []
    for r in rows:
        p = r["params"]
        out.append(
            {
                "method": p["method"],
                "d_sat_m_s": p["d_sat"],
                "mu": p["mu"],
                "t_end_s": p["t_end"],
                "converged": bool(r.get("success")),
                "nfev": r.get("nfev"),
                "steps": r.get("steps"),
                "wall_time_s": r.get("wall_time_s"),
                "tip_x_end_mm": r.get("tip_x_end_mm"),
                "message": r.get("error", ""),
            }
        )
    return out


# --- the coupled contact: convergence over tension, mu and the hole model ---------------------------


def coupled_map(ctx: Context) -> list[dict]:
    """Does the coupled contact converge everywhere the reference does?  Tension sweeps to 100 N
    per rod, both hole models, frictionless and at the suite's mu, with and without gravity."""
    from validation.cases import PAPER_MU_ESTIMATE

    tens = [10.0, 30.0, 100.0] if ctx.quick else [5.0, 10.0, 20.0, 30.0, 50.0, 75.0, 100.0]
    holes = ("free",) if ctx.quick else ("free", "tied")
    grav = (9.81,) if ctx.quick else (9.81, 0.0)
    pts = [
        {"map": "coupled", "rod": rod, "tension_n": t, "holes": h, "mu": mu, "gravity": g}
        for rod in ("1-1", "2-2")
        for h in holes
        for mu in (0.0, PAPER_MU_ESTIMATE)
        for g in grav
        for t in tens
    ]
    rows = ctx.grid(NAME, pts, functools.partial(coupled_point, design=ctx.design), desc="coupled contact")
    out = []
    for r in rows:
        p = r["params"]
        out.append(
            {
                "rod": p["rod"],
                "tension_n": p["tension_n"],
                "holes": p["holes"],
                "mu": p["mu"],
                "gravity_m_s2": p["gravity"],
                "converged": bool(r.get("converged")),
                "newton_iterations": r.get("iterations"),
                "residual": r.get("residual"),
                "tip_x_mm": (r.get("tip_mm") or [None])[0] if r.get("converged") else None,
                "wall_time_s": r.get("wall_time_s"),
                "message": r.get("message", r.get("error", "")),
            }
        )
    return out


def run(ctx: Context) -> StudyResult:
    res = StudyResult(NAME, TITLE)
    res.tables["coupled_contact"] = coupled_map(ctx)
    res.tables["straight_starts"] = straight_map(ctx)
    res.tables["tension_sweep"] = tension_map(ctx)
    res.tables["friction_contraction"] = friction_map(ctx)
    res.tables["contact_regularization"] = regularization_map(ctx)
    solid = solid_map(ctx, res)
    if solid:
        res.tables["solid_p1_p2"] = solid
    dyn = dynamics_map(ctx, res)
    if dyn:
        res.tables["integrators"] = dyn
    fails = [t for t, rows in res.tables.items() for r in rows if r.get("converged") is False]
    res.notes.append(
        f"{len(fails)} failed points detected and listed (converged = False) across the maps"
        + (f": {', '.join(sorted(set(fails)))}" if fails else ".")
    )
    bad = [r for r in res.tables["straight_starts"] if r["converged"] and not (r["tip_change_mm"] < 1e-6)]
    if bad:
        res.notes.append(f"{len(bad)} straight starts converged to a different tip (> 1e-6 mm).")
    return res

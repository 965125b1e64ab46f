"""Study: actuated cross-validation -- the VP model against the exact multi-backbone rods reference.

Where the robot is used (rod tensions, large deflection, contact) the beam and solid
models cannot follow (they take gravity only); the reference is
:mod:`fea_reference.rods`, every backbone its own Kirchhoff rod.  Per scene (a paper case,
with and without gravity, frictionless and at the suite's mu):

* the reference tip with ``holes="free"`` (the physical default: the rod's slope through
  the thin disk is free) and ``holes="tied"`` (rods along the disk normals: the VP's
  kinematic assumption);
* every VP variant (contact regularization, subsegments per spacing, direct or iterative
  contact solve): tip error in mm and in % of the reference tip deflection, converged or
  not, wall time;
* the decomposition: VP vs the tied reference (the VP's contact-solution and
  discretisation error, same kinematic assumption) and tied vs free (the cost of the
  assumption itself).

The paper's own % measure (|p - p_ref| / |p_ref| per disk) is reported too, for the
reproduction table's Sec. 6.6 rows.

Every VP variant runs with the VP's default lumping (:data:`LUMPING`, ``Lumping()``: geometry
masses, tributary wire, the lumping that converges to the references): a comparison with the
reference, not a reproduction of the paper's numbers.  The rows name it (``lumping``).

Every solve (reference and VP) is timed warm (:func:`~validation.metrics.warm_timed`): one
warm-up call first, whose time (numba compilation or cache loading, first-touch allocations)
is the record's ``first_call_s``, then ``wall_time_s`` = the median of up to
:data:`TIMING_REPEATS` further calls, fewer once :data:`TIMING_BUDGET_S` were spent (a
seconds-long solve, the rods reference or the iterative contact, is timed once after its
warm-up).  The warm-up is made once per code path (:func:`warm_key`: the solver and its
options, friction on or off, gravity on or off, in or out of plane) and worker process; the
points after it in that process are warm already, and their ``first_call_s`` is None
(``warm_up`` "earlier point").  The record says how (``timing``, ``repeats``), where (``machine``) and whether it ran
in a worker process (``timed_in``: with ``--workers`` > 1 other points load the machine).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from validation.cases import PAPER_MU_ESTIMATE, STATIC_CASES
from validation.registry import get_model

from . import Context, StudyResult
from .data import ActuatedData

NAME = "actuated"
TITLE = "Actuated cross-validation: VP against the exact rods reference"

#: every actuated case of the paper (Secs. 6.2, 6.6)
CASES = (
    "rod11-10N",
    "rod11-20N",
    "rod11-30N",
    "rod22-5N",
    "rod22-10N",
    "rod22-15N",
    "rod22-30N",
    "rod11-25N-rod22-5N",
    "rod11-25N-rod22-10N",
    "rod11-25N-rod22-15N",
)
QUICK_CASES = ("rod11-30N", "rod22-10N", "rod22-30N", "rod11-25N-rod22-5N")  # Table 2 and Sec. 6.6 cases
#: out-of-plane scenes (not the paper's): rod 2-1 (hole at 90 deg, off the gravity plane) bends the
#: robot out of plane and gravity twists it -- the case of the VP's torsion (issue 22); full run only
SPATIAL_CASES = {"rod21-30N": {"2-1": 30.0}}
#: the default VP refined by its own error estimate (:func:`vp_model.refinement.solve_static_refined`):
#: the issue's target "within 1 % of the deflection or 0.2 mm, whichever is larger, at --tol 1%"
TOL_VARIANT = {"contact": "coupled", "holes": "free", "tol": "1%|0.2mm", "subsegments": 1}
HOLES = ("free", "tied")
#: the paper's VP as the suite ran it before the coupled contact: regularization 1e-3, 1 subsegment, direct
VP_DEFAULT = {"contact": "paper", "contact_regularization": 1e-3, "subsegments": 1, "contact_method": "direct"}
REGULARIZATIONS = (0.0, 1e-9, 1e-6, 1e-3)
#: scenes whose reference tip moves less than this (mm) are left out of "worst %" summaries
MIN_DEFLECTION_MM = 10.0
SUBSEGMENTS = (1, 2, 4, 8)

#: version of a point's record (part of its cache key): 2 = warm times (a warm-up call outside
#: the timing, the median of repeats) plus ``first_call_s``, ``timing``, ``repeats``, ``machine``;
#: version-1 records (one cold solve, compilation included) are not reused; 3 = the VP with the
#: default lumping (tributary, geometry masses; Table 1's masses and paper wire before) and its name
POINT_VERSION = 3
#: the VP's lumping in this study (a preset of :data:`vp_model.lumping.LUMPINGS`): the default
LUMPING = "tributary"
#: warm timed calls per solve after the warm-up (:data:`TIMING_BUDGET_S` stops earlier)
TIMING_REPEATS = 3
#: the warm repeats of one solve stop once they took this long together (s): 40 scenes x 14 VP
#: variants in the full run, so a slow solve (rods reference, iterative contact) is timed once
TIMING_BUDGET_S = 0.5


#: the well-posed contact (rod elasticity in the rod equilibrium, contact forces as multipliers)
COUPLED = (
    {"contact": "coupled", "holes": "tied", "subsegments": 1},
    {"contact": "coupled", "holes": "tied", "subsegments": 4},
    {"contact": "coupled", "holes": "free", "subsegments": 1},
    {"contact": "coupled", "holes": "free", "subsegments": 2},
)


def _paper(reg: float, n: int, method: str = "direct") -> dict:
    return {"contact": "paper", "contact_regularization": reg, "subsegments": n, "contact_method": method}


def vp_variants(quick: bool) -> list[dict]:
    """The paper's contact: the regularization sweep at n = 1, the subsegment sweep at
    regularization 0 and 1e-3, the iterative solve at 0 and 1e-3; and the coupled contact
    (tied at n = 1 and 4, free at n = 1 and 2)."""
    if quick:
        return [_paper(0.0, 1), _paper(1e-3, 1), COUPLED[0], COUPLED[2], dict(TOL_VARIANT)]
    out = [_paper(r, 1) for r in REGULARIZATIONS]
    out += [_paper(r, n) for r in (0.0, 1e-3) for n in SUBSEGMENTS[1:]]
    out += [_paper(r, 1, "iterative") for r in (0.0, 1e-3)]
    return out + [dict(v) for v in COUPLED] + [dict(TOL_VARIANT)]


def variant_label(v: dict) -> str:
    if "tol" in v:
        return f"VP default, --tol {v['tol']}"
    if v.get("contact", "paper") == "coupled":
        return f"VP coupled, {v['holes']} holes, n={v['subsegments']}"
    return f"VP reg {v['contact_regularization']:g}, n={v['subsegments']}" + (
        "" if v["contact_method"] == "direct" else ", iterative"
    )


def scenes(ctx: Context) -> list[dict]:
    """(case, gravity m/s^2, mu) of the grid."""
    if ctx.quick:
        return [{"case": c, "gravity": 9.81, "mu": 0.0} for c in QUICK_CASES]
    cases = CASES + tuple(SPATIAL_CASES)
    return [{"case": c, "gravity": g, "mu": mu} for c in cases for g in (9.81, 0.0) for mu in (0.0, PAPER_MU_ESTIMATE)]


def _load(scene: dict):
    from dataclasses import replace

    from vp_model import LoadCase

    c = scene["case"]
    base = LoadCase(tensions_n=SPATIAL_CASES[c], name=c) if c in SPATIAL_CASES else STATIC_CASES[c].load
    return replace(base, gravity_m_s2=scene["gravity"], name="")


def warm_key(p: dict) -> tuple:
    """The code path of a grid point, for :func:`~validation.metrics.warm_timed`: every
    parameter but the case, with whether the case is out of plane (spatial kernels), friction
    on and gravity on (their kernels and branches).  The paper's contact out of plane runs on
    the numpy path (its torsion; ``result.backend``): nothing to compile, so friction and
    gravity share its warm-up."""
    rest = tuple(sorted((k, repr(v)) for k, v in p.items() if k not in ("case", "gravity", "mu")))
    spatial = p["case"] in SPATIAL_CASES
    if spatial and p.get("kind") == "vp" and p.get("contact", "paper") == "paper":
        return (NAME, rest, spatial)
    return (NAME, rest, spatial, p.get("mu", 0.0) > 0, p.get("gravity", 0.0) != 0)


def _timed(fn, key=None) -> tuple:
    """(result, timing fields of the record) (:func:`~validation.metrics.warm_record`); ``key``
    (:func:`warm_key`): one warm-up per code path and worker process."""
    from validation.metrics import warm_record

    return warm_record(fn, TIMING_REPEATS, TIMING_BUDGET_S, key)


def _ref_point(p: dict, design) -> dict:
    rods = get_model("rods")
    r, timing = _timed(lambda: rods.solve_static(design, _load(p), holes=p["holes"], mu=p["mu"]), warm_key(p))
    return {
        "converged": r.converged,
        "disk_positions_m": r.disk_positions_m,
        **timing,
        "dofs": r.dofs,
        "iterations": r.iterations,
        "residual": r.residual,
        "message": r.message,
        "contact_forces_n": r.contact_forces_n,
        "backbones_m": r.details.get("backbones_m"),
        "disk_rotations": r.details.get("disk_rotations"),
        "curvatures_per_m": r.curvatures_per_m,
    }


def _vp_point(p: dict, design) -> dict:
    from vp_model import Friction, Lumping

    if "tol" in p:
        return _tol_point(p, design)
    vp = get_model("vp")
    lump = Lumping.named(LUMPING)
    if p.get("contact", "paper") == "coupled":
        kw = {"contact": "coupled", "holes": p["holes"], "friction": Friction(mu=p["mu"])}
    else:
        kw = {
            "contact": "paper",
            "friction": Friction(mu=p["mu"], contact_regularization=p["contact_regularization"]),
            "contact_method": p["contact_method"],
        }
    r, timing = _timed(
        lambda: vp.solve_static(design, _load(p), subsegments=p["subsegments"], lumping=lump, **kw), warm_key(p)
    )
    return {
        "converged": r.converged,
        "lumping": lump.name,
        "disk_positions_m": r.disk_positions_m,
        **timing,
        "dofs": r.dofs,
        "iterations": r.iterations,
        "residual": r.residual,
        "message": r.message,
        "curvatures_per_m": r.curvatures_per_m,
    }


def _tol_point(p: dict, design) -> dict:
    """The default VP (coupled, free holes, default lumping and torsion) refined to ``p["tol"]``."""
    from vp_model import Friction, Lumping, VPOptions
    from vp_model.refinement import solve_static_refined

    lump = Lumping.named(LUMPING)
    opts = VPOptions(contact="coupled", holes=p["holes"], friction=Friction(mu=p["mu"]), lumping=lump)
    r, timing = _timed(lambda: solve_static_refined(design, _load(p), opts, tol=p["tol"]), warm_key(p))
    res = r.result
    return {
        "converged": bool(res.converged and r.met),
        "disk_positions_m": res.disk_positions_m,
        **timing,
        "dofs": res.dofs,
        "iterations": res.iterations,
        "residual": res.residual,
        "message": r.message,
        "curvatures_per_m": res.curvatures_per_m,
        "lumping": lump.name,
        "level": int(r.estimate.level),
        "estimate_mm": float(r.estimate.estimate_m) * 1e3,
        "estimate_pct": float(r.estimate.estimate_pct),
        "torsion": bool(res.details.get("torsion", False)),
    }


def tip_deflection_m(design, tip) -> float:
    """|tip - straight tip| (m): the scale of the % errors."""
    straight = np.array([0.0, 0.0, design.length_m])
    return float(np.linalg.norm(np.asarray(tip) - straight))


def error_row(design, scene: dict, model: str, rec: dict, ref: dict) -> dict:
    """One model's tip error against a reference record (mm and % of the reference deflection)."""
    ok = bool(rec.get("converged")) and "error" not in rec and bool(ref.get("converged"))
    row = {
        "case": scene["case"],
        "gravity_m_s2": scene["gravity"],
        "mu": scene["mu"],
        "model": model,
        "lumping": rec.get("lumping"),
        "converged": bool(rec.get("converged")),
        "wall_time_s": rec.get("wall_time_s"),
        "first_call_s": rec.get("first_call_s"),
        "repeats": rec.get("repeats"),
        "timing": rec.get("timing", "cold"),
        "machine": rec.get("machine", ""),
        "timed_in": rec.get("timed_in", ""),
        "dofs": rec.get("dofs"),
        "tip_x_mm": None,
        "tip_y_mm": None,
        "tip_z_mm": None,
        "tip_error_mm": None,
        "tip_error_pct": None,
        "paper_pct_tip": None,
        "message": rec.get("message", rec.get("error", "")),
    }
    if "level" in rec:  # the --tol variant: the level its estimate asked for, and the estimate
        row["vp_level"] = rec["level"]
        row["vp_estimate_mm"] = rec.get("estimate_mm")
    if rec.get("converged") and "error" not in rec:
        tip = np.asarray(rec["disk_positions_m"])[-1]
        row.update({"tip_x_mm": tip[0] * 1e3, "tip_y_mm": tip[1] * 1e3, "tip_z_mm": tip[2] * 1e3})
    if ok:
        tip, rtip = np.asarray(rec["disk_positions_m"])[-1], np.asarray(ref["disk_positions_m"])[-1]
        e = float(np.linalg.norm(tip - rtip))
        row["tip_error_mm"] = e * 1e3
        row["tip_error_pct"] = e / tip_deflection_m(design, rtip) * 100.0
        row["paper_pct_tip"] = e / float(np.linalg.norm(rtip)) * 100.0
    return row


def run(ctx: Context) -> StudyResult:
    from validation.studies import model_availability

    res = StudyResult(NAME, TITLE)
    av = model_availability("rods")["rods"]
    if not av.startswith("available"):
        res.skipped.append(f"actuated cross-validation: rods reference {av}")
        res.data = ActuatedData(scenes=[], reference={}, vp={}, variants=[])
        return res
    d = ctx.design
    sc = scenes(ctx)
    variants = vp_variants(ctx.quick)
    ref_pts = [{"v": POINT_VERSION, "kind": "rods", **s, "holes": h} for s in sc for h in HOLES]
    ref_rows = ctx.grid(NAME, ref_pts, functools.partial(_ref_point, design=d), desc="rods reference")
    vp_pts = [{"v": POINT_VERSION, "kind": "vp", **s, **v} for s in sc for v in variants]
    vp_rows = ctx.grid(NAME, vp_pts, functools.partial(_vp_point, design=d), desc="VP variants")

    def key(s):
        return (s["case"], s["gravity"], s["mu"])

    ref = {(key(p), p["holes"]): r for p, r in zip(ref_pts, ref_rows)}
    vp = {(key(p), variant_label(p)): r for p, r in zip(vp_pts, vp_rows)}
    table, decomposition = [], []
    for s in sc:
        free, tied = ref[(key(s), "free")], ref[(key(s), "tied")]
        table.append(error_row(d, s, "rods free (reference)", free, free))
        table.append(error_row(d, s, "rods tied", tied, free))
        for v in variants:
            lab = variant_label(v)
            row = error_row(d, s, lab, vp[(key(s), lab)], free)
            tied_row = error_row(d, s, lab, vp[(key(s), lab)], tied)
            row["tip_error_vs_tied_mm"] = tied_row["tip_error_mm"]
            row["tip_error_vs_tied_pct"] = tied_row["tip_error_pct"]
            table.append(row)
        default = vp[(key(s), variant_label(VP_DEFAULT))] if (key(s), variant_label(VP_DEFAULT)) in vp else None
        kin = error_row(d, s, "tied vs free", tied, free)
        dec = {
            "case": s["case"],
            "gravity_m_s2": s["gravity"],
            "mu": s["mu"],
            "reference_tip_deflection_mm": (
                tip_deflection_m(d, np.asarray(free["disk_positions_m"])[-1]) * 1e3 if free.get("converged") else None
            ),
            "kinematic_assumption_mm (tied vs free)": kin["tip_error_mm"],
            "kinematic_assumption_pct": kin["tip_error_pct"],
        }
        if default is not None:
            e_tied = error_row(d, s, "", default, tied)
            e_free = error_row(d, s, "", default, free)
            dec.update(
                {
                    "vp_default_vs_tied_mm (contact solution + discretisation)": e_tied["tip_error_mm"],
                    "vp_default_vs_tied_pct": e_tied["tip_error_pct"],
                    "vp_default_vs_free_mm (total)": e_free["tip_error_mm"],
                    "vp_default_vs_free_pct": e_free["tip_error_pct"],
                }
            )
        for v in COUPLED:
            lab = variant_label(v)
            if v["subsegments"] == 1 and (key(s), lab) in vp:
                same = ref[(key(s), v["holes"])]
                e = error_row(d, s, lab, vp[(key(s), lab)], same)
                dec[f"coupled_{v['holes']}_vs_same_hole_mm"] = e["tip_error_mm"]
                dec[f"coupled_{v['holes']}_vs_same_hole_pct"] = e["tip_error_pct"]
        decomposition.append(dec)
    res.tables["tip_errors"] = table
    res.tables["decomposition"] = decomposition
    res.data = ActuatedData(
        scenes=sc,
        reference={f"{k[0][0]}|{k[0][1]}|{k[0][2]}|{k[1]}": r for k, r in ref.items()},
        vp={f"{k[0][0]}|{k[0][1]}|{k[0][2]}|{k[1]}": r for k, r in vp.items()},
        variants=variants,
    )
    res.notes.append(default_contact_note(table))
    failed = [r for r in table if not r["converged"]]
    worst = max(
        (r for r in table if r["model"] == variant_label(VP_DEFAULT) and r["tip_error_pct"] is not None),
        key=lambda r: r["tip_error_pct"],
        default=None,
    )
    if worst is not None:
        res.notes.append(
            f"The VP default ({variant_label(VP_DEFAULT)}) is furthest from the free-hole reference on "
            f"{worst['case']} (g = {worst['gravity_m_s2']:g}, mu = {worst['mu']:g}): "
            f"{worst['tip_error_mm']:.2f} mm, {worst['tip_error_pct']:.1f} % of the tip deflection."
        )
    res.notes.append(
        f"{len(failed)} of {len(table)} solves did not converge (rows with converged = false; the "
        "error columns are empty there, never a number from a non-converged answer)."
    )
    res.notes.append(timing_note(table))
    res.notes.append(
        "tip_error_pct = |tip - tip_ref| / |tip_ref - straight tip| x 100 against the free-hole reference; "
        "paper_pct_tip = |tip - tip_ref| / |tip_ref| x 100, the paper's Sec. 6.6 measure."
    )
    return res


def timing_note(table: list[dict]) -> str:
    """How this run's wall_time_s were taken and where, from the rows' timing fields."""
    warm = [r for r in table if r.get("timing") == "warm"]
    reps = sorted({int(r["repeats"]) for r in warm if r.get("repeats")})
    machines = sorted({r["machine"] for r in table if r.get("machine")})
    where = sorted({r["timed_in"] for r in table if r.get("timed_in")})
    n = "?" if not reps else (str(reps[0]) if len(reps) == 1 else f"{reps[0]}-{reps[-1]}")
    how = (
        f"wall_time_s is the warm median of {n} solves (up to {TIMING_REPEATS}, fewer once "
        f"{TIMING_BUDGET_S:g} s were spent, so a solve of {TIMING_BUDGET_S:g} s or more is timed once) "
        "after one warm-up call whose time, numba compilation or cache loading, is the column first_call_s; "
        "the warm-up is made once per solver, options and worker process, so first_call_s is empty on the "
        "rows that ran after it, already warm"
    )
    if len(warm) < len(table):
        how += f"; {len(table) - len(warm)} of {len(table)} rows were timed cold (records without a warm timing)"
    return (
        f"Times: {how}; timed in the {' and '.join(where) or 'unrecorded process'} (a worker process "
        f"shares the machine with other points). Machine: {'; '.join(machines) or 'not recorded'}."
    )


def default_contact_note(table: list[dict]) -> str:
    """Which VP contact ``vpfea static`` uses by default and why, in this run's numbers."""
    import statistics

    def stats(model):
        rs = [r for r in table if r["model"] == model]
        done = [r for r in rs if r["tip_error_pct"] is not None and r["tip_error_pct"] > 0]
        ok = sum(r["converged"] for r in rs)
        if not done:
            return f"{model}: no converged scene"
        e = [r["tip_error_pct"] for r in done]
        # % of the deflection inflates where the tip hardly moves: the worst % over scenes that
        # deflect at least MIN_DEFLECTION_MM, the worst mm over all
        big = [r["tip_error_pct"] for r in done if r["tip_error_mm"] / r["tip_error_pct"] * 100 >= MIN_DEFLECTION_MM]
        return (
            f"{model}: median {statistics.median(e):.2f} %, worst {max(big, default=float('nan')):.1f} % "
            f"(scenes deflecting >= {MIN_DEFLECTION_MM:g} mm) and {max(r['tip_error_mm'] for r in done):.2f} mm, "
            f"{ok} of {len(rs)} converged"
        )

    coupled = variant_label({"contact": "coupled", "holes": "free", "subsegments": 1})
    return (
        "Default of vpfea static: the coupled contact with free holes (the paper's formulation stays "
        "available as --contact-model paper, and is the default of modes, dynamic and the Python API). "
        f"In this run, {stats(coupled)}; {stats(variant_label(VP_DEFAULT))}; "
        f"{stats(variant_label(_paper(0.0, 1)))}."
    )


def reference_tip(data: ActuatedData, case: str, gravity: float = 9.81, mu: float = 0.0, holes: str = "free"):
    """The reference tip (m) of a scene, or None."""
    r = data.reference.get(f"{case}|{gravity}|{mu}|{holes}")
    if not r or not r.get("converged"):
        return None
    return np.asarray(r["disk_positions_m"])[-1]


def finite(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)

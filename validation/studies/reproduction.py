"""Study 1: the reproduction table -- every published number beside this suite's answer.

One row per :data:`validation.cases.PUBLISHED` record: the paper's value, ours, the
difference, the tolerance and our own uncertainty, and a verdict with its reason.  Verdicts
(:func:`validation.studies.reproduction_verdicts.judge`):

* ``reproduced`` -- ours +- our uncertainty lies within the paper's value +- its tolerance (the
  published precision, half a unit in the last printed digit; for an FFT answer half a bin);
* ``differs`` -- the two intervals are disjoint; the reason says by how much and, where known, why;
* ``inconclusive`` -- they overlap: our own number (an unsettled dynamic record) is not known
  well enough to decide;
* ``input`` -- a Table 1 / Sec. 6.6 value the design holds (checked, not computed);
* ``not available`` -- needs a run this report did not make or a solve that did not converge
  (the reason names it);
* ``not reproducible`` -- needs data the paper did not publish (experimental shapes).

No "ours" is computed from a published number.  The steady state of a dynamic run is
:func:`dynamic_summary`'s (every disk coordinate's final value by
:func:`validation.step_response.step_response`, with how far it moves between the whole record
and its second half as its uncertainty), not the mean of the record's last half.

This module runs the grids (the VP statics and dynamics of the cases, the shapes of the
figures, the solid's render mesh) and assembles the study; the comparison of each published
number with them, and its verdict, is :mod:`validation.studies.reproduction_verdicts`.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from validation.cases import STATIC_CASES

from . import Context, StudyResult
from .data import ReproductionData, ShapeRecord
from .reproduction_verdicts import VP_AS_BUILT, published_rows, vp_vs_exact_pct  # noqa: F401  (vp_vs_exact_pct re-exported)

NAME = "reproduction"
TITLE = "Reproduction table: every published number"
#: dynamic-record length of the dynamic comparisons (s) (Figs. 8-12 show about 2.5 s); the steady
#: state of a record is :func:`dynamic_summary`'s, not the mean of its last half
T_DYNAMIC_S = 2.56


def _final_value(t: np.ndarray, x: np.ndarray) -> tuple[float, str]:
    """(final value, rule) of one coordinate of a step response by :func:`validation.step_response.step_response`
    (settled: the mean of the last period; decaying: the offset of a damped-sinusoid fit; undamped:
    the centre over the largest integer number of dominant periods); a coordinate that does not move
    (below 1e-12 m, as y in a planar run): its value."""
    from validation.step_response import step_response

    if not np.ptp(x) > 1e-12:
        return float(np.mean(x)), "constant"
    r = step_response(t, x, t0=float(t[0]))
    return r.final_value, r.final_value_method.split(" (")[0]


def dynamic_summary(t, disk_positions_m) -> dict:
    """The steady state and tip statistics of a dynamic record (``t`` s, disk positions (n, disks, 3) m).

    ``steady_m``: every disk coordinate's final value by :func:`_final_value`, over the whole record;
    ``steady_half_m``: the same over its second half; ``steady_uncertainty_m`` (per disk, m): their
    distance -- how far the answer still moves with the record (0 for a settled or undamped-periodic
    record, large for an unsettled one).  ``tip_x_p2p_m``: max - min of the tip's x over the record,
    with ``tip_x_p2p_sampling_m``, the bound 2 A (1 - cos(pi f dt)) on what sampling at dt misses
    of a sinusoid's extremes (A the half range, f the dominant frequency)."""
    from validation.step_response import step_response

    t = np.asarray(t, dtype=float)
    p = np.asarray(disk_positions_m, dtype=float)
    second = t >= t[0] + 0.5 * (t[-1] - t[0])
    ss, ss2 = np.empty(p.shape[1:]), np.empty(p.shape[1:])
    rules: dict = {}
    for i in range(p.shape[1]):
        for j in range(p.shape[2]):
            ss[i, j], rule = _final_value(t, p[:, i, j])
            ss2[i, j], _ = _final_value(t[second], p[second, i, j])
            rules[rule] = rules.get(rule, 0) + 1
    tipx = p[:, -1, 0]
    tip = step_response(t, tipx, t0=float(t[0]))
    f, dt = tip.dominant_frequency_hz, float(np.mean(np.diff(t)))
    unc = np.linalg.norm(ss - ss2, axis=1)
    rule = (
        "steady state: each disk coordinate's final value by validation.step_response ("
        + ", ".join(f"{k} {n}" for k, n in sorted(rules.items()))
        + f" of {ss.size}; tip x {f:.3f} Hz, {tip.settling_note}), uncertainty: whole record vs its second half"
    )
    return {
        "steady_m": ss,
        "steady_half_m": ss2,
        "steady_uncertainty_m": unc,
        "steady_rule": rule,
        "tip_x_p2p_m": float(np.ptp(tipx)),
        "tip_x_p2p_sampling_m": float(np.ptp(tipx) * (1 - np.cos(np.pi * f * dt))),
        "tip_x_centre_m": float(ss[-1, 0]),
        "tip_x_centre_uncertainty_m": float(abs(ss[-1, 0] - ss2[-1, 0])),
        "dominant_frequency_hz": f,
    }


def _dyn_point(p: dict, design) -> dict:
    from vp_model.contact import Friction
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    case = STATIC_CASES[p["case"]]
    start = "straight" if p["case"] == "zero-actuation" else "equilibrium"
    extra = {"contact": "paper", **{k: p[k] for k in ("contact", "holes") if k in p}}  # coupled: its points
    rec = get_model("vp").simulate(
        design,
        case.load,
        T_DYNAMIC_S,
        start=start,
        friction=Friction(mu=p["mu"]),
        lumping=Lumping(*p["lumping"]),
        method="Radau",
        **extra,
    )
    n = rec.t.size
    tipx = rec.disk_positions_m[:, -1, 0]
    step = max(1, n // 600)
    out = {
        "success": bool(rec.success),
        "message": str(getattr(rec, "message", "")),
        "warnings": [str(w) for w in getattr(rec, "warnings", ())],
        "wall_time_s": rec.wall_time_s,
        "history_t_s": rec.t[::step],
        "history_tip_x_m": tipx[::step],
    }
    if rec.success and np.all(np.isfinite(rec.disk_positions_m)):  # no steady state of a failed run
        out.update(dynamic_summary(rec.t, rec.disk_positions_m))
    q = getattr(rec, "q", None)
    if q is not None:
        out["history_beta"] = np.asarray(q)[::step, :, 0]
        out["history_gamma"] = np.asarray(q)[::step, :, 1]
    return out


def _static_point(p: dict, design) -> dict:
    from vp_model.contact import Friction
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    extra = {"contact": "paper", **{k: p[k] for k in ("contact", "holes") if k in p}}
    r = get_model("vp").solve_static(
        design, STATIC_CASES[p["case"]].load, friction=Friction(mu=p["mu"]), lumping=Lumping(*p["lumping"]), **extra
    )
    return {"converged": r.converged, "message": r.message, "disk_positions_m": r.disk_positions_m, "dofs": r.dofs}


#: the paper's actuated cases drawn as VP static shapes (Figs. 11-12, 16-19)
SHAPE_CASES = (
    "rod11-10N",
    "rod11-20N",
    "rod11-30N",
    "rod22-5N",
    "rod22-10N",
    "rod22-15N",
    "rod11-25N-rod22-5N",
    "rod11-25N-rod22-10N",
    "rod11-25N-rod22-15N",
)
SHAPE_CASES_QUICK = ("rod11-10N", "rod11-30N", "rod22-10N", "rod11-25N-rod22-5N")


def _shape_point(p: dict, design) -> dict:
    from vp_model.contact import Friction
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    # the paper's figures: its contact and its lumping (Table 1's masses), by name
    r = get_model("vp").solve_static(
        design, STATIC_CASES[p["case"]].load, contact="paper", friction=Friction(mu=p["mu"]), lumping=Lumping.paper()
    )
    return {"converged": r.converged, "disk_positions_m": r.disk_positions_m, "curvatures_per_m": r.curvatures_per_m}


def _solid_vtu_point(p: dict, design, path) -> dict:
    from vp_model.loadcase import LoadCase

    from validation.registry import get_model

    r = get_model("solid").solve_static(design, LoadCase(), export=str(path))
    return {"vtu": str(path), "converged": r.converged, "dofs": r.dofs}


def shapes(ctx: Context, mu: float) -> tuple[dict, ShapeRecord]:
    """The VP static shapes of the paper's cases at ``mu`` and of zero actuation (cached points)."""
    cases = SHAPE_CASES_QUICK if ctx.quick else SHAPE_CASES
    pts = [{"kind": "shape", "case": c, "mu": mu} for c in ("zero-actuation",) + tuple(cases)]
    rows = ctx.grid(NAME, pts, functools.partial(_shape_point, design=ctx.design), desc="reproduction shapes")
    recs = {
        p["case"]: ShapeRecord(
            p["case"], p["mu"], bool(r.get("converged")), r.get("disk_positions_m"), r.get("curvatures_per_m")
        )
        for p, r in zip(pts, rows)
        if "error" not in r
    }
    return {c: recs[c] for c in cases if c in recs}, recs.get("zero-actuation")


def solid_render_mesh(ctx: Context) -> tuple[str, str]:
    """(path of the solid's deformed mesh under gravity, note): a cached grid point (full run only)."""
    import tempfile

    from validation.studies import model_availability

    if ctx.quick:
        return "", "solid deformed-mesh render: skipped in --quick"
    av = model_availability("solid")["solid"]
    if not av.startswith("available"):
        return "", f"solid deformed-mesh render: {av}"
    pt = {"kind": "solid-vtu", "mesh": "default"}
    path = ctx.runner.artifact_path(NAME, pt, ".vtu") or Path(tempfile.mkdtemp()) / "solid_gravity.vtu"
    (r,) = ctx.grid(NAME, [pt], lambda p: _solid_vtu_point(p, ctx.design, path), desc="solid render mesh")
    if "error" in r:
        return "", f"solid deformed-mesh render: {r['error']}"
    if not Path(r["vtu"]).exists():  # the JSON survived, the mesh file did not: recompute it
        _solid_vtu_point(pt, ctx.design, r["vtu"])
    return r["vtu"], ""


def run(ctx: Context) -> StudyResult:
    from validation.studies import model_availability

    res = StudyResult(NAME, TITLE)
    av = model_availability("vp")
    d = ctx.design
    fric = ctx.need("friction")
    conv = ctx.need("convergence")
    disc = ctx.need("discrepancy")
    stab = ctx.need("stability")
    act = ctx.need("actuated")
    mu_suite = fric.data.mu_suite
    built = VP_AS_BUILT  # the VP as the paper built it (Table 1's masses and inertia, the paper's wire)
    statics = {
        c: r
        for c, r in zip(
            ["zero-actuation", "rod22-10N", "rod11-10N", "rod11-30N", "rod11-25N-rod22-5N"],
            ctx.grid(
                NAME,
                [
                    {"kind": "static", "case": c, "mu": mu_suite, "lumping": built}
                    for c in ["zero-actuation", "rod22-10N", "rod11-10N", "rod11-30N", "rod11-25N-rod22-5N"]
                ],
                functools.partial(_static_point, design=d),
                desc="reproduction statics",
            ),
        )
    }
    use_dyn = (not ctx.quick) and av["vp"].startswith("available")
    dyn = {}
    if use_dyn:
        pts = [
            {"kind": "dynamic", "case": c, "mu": mu_suite, "lumping": built}
            for c in ("zero-actuation", "rod11-10N", "rod22-10N")
        ]
        dyn = {
            p["case"]: r
            for p, r in zip(pts, ctx.grid(NAME, pts, functools.partial(_dyn_point, design=d), desc="dynamics"))
        }
    # Sec. 6.4 / Table 3 with the coupled contact (tied holes, the paper's own hole assumption)
    coupled = {"contact": "coupled", "holes": "tied"}
    dyn_c, statics_c = {}, {}
    if use_dyn:
        cases_c = ("rod11-10N", "rod22-10N")
        pts = [
            {"kind": "dynamic", "case": c, "mu": mu_suite, "lumping": built, **coupled}
            for c in ("zero-actuation",) + cases_c
        ]
        dyn_c = {
            p["case"]: r
            for p, r in zip(
                pts, ctx.grid(NAME, pts, functools.partial(_dyn_point, design=d), desc="dynamics, coupled contact")
            )
        }
        pts = [{"kind": "static", "case": c, "mu": mu_suite, "lumping": built, **coupled} for c in cases_c]
        statics_c = {
            p["case"]: r
            for p, r in zip(
                pts, ctx.grid(NAME, pts, functools.partial(_static_point, design=d), desc="statics, coupled contact")
            )
        }
    dyn_reason = "skipped in --quick" if ctx.quick else av["vp"]
    rows = published_rows(
        d,
        fric=fric,
        conv=conv,
        disc=disc,
        stab=stab,
        act=act,
        statics=statics,
        dyn=dyn,
        statics_c=statics_c,
        dyn_c=dyn_c,
        dyn_reason=dyn_reason,
    )
    res.tables["reproduction"] = rows
    shape_recs, zero = shapes(ctx, mu_suite)
    vtu, vtu_note = solid_render_mesh(ctx)
    res.data = ReproductionData(
        statics={c: r.get("disk_positions_m") for c, r in statics.items()},
        dynamics=dyn,
        dynamics_reason="" if dyn else dyn_reason,
        shapes=shape_recs,
        zero_shape=zero,
        solid_vtu=vtu,
        solid_note=vtu_note,
    )
    res.tables["statics"] = [
        {
            "case": c,
            "disk": k + 1,
            "beta_per_m": float(s.curvatures_per_m[k][0]),
            "gamma_per_m": float(s.curvatures_per_m[k][1]),
            "x_mm": float(s.disk_positions_m[k][0] * 1e3),
            "z_mm": float(s.disk_positions_m[k][2] * 1e3),
        }
        for c, s in shape_recs.items()
        for k in range(len(s.disk_positions_m))
    ]
    counts = {}
    for r in rows:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    res.notes.append(
        "Verdicts: " + ", ".join(f"{v} {n}" for v, n in sorted(counts.items())) + f" of {len(rows)} published numbers."
    )
    return res

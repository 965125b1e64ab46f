"""Study 2: convergence versus discretisation, with fitted orders and Richardson limits.

Families (h = the discretisation length):

* ``vp``: VP subsegments per disk spacing n (h = L_0 / n), the default lumping (``Lumping()``
  = ``Lumping.named("tributary")``: geometry masses, wire mass tributary to every frame: the VP
  model that can converge to the continuum); outputs f1..f3, the zero-actuation tip
  sag, and the tip of the tension cases (VP only: the FE models take gravity only).
* ``vp-paper``: the same refinement with the paper's lumping (``Lumping.paper()``: Table 1
  masses at the disks, massless intermediate frames) -- it converges too, to a different limit.

Every point and row of a VP family names its lumping (``lumping``: the preset's name).
* ``beam-sliding`` / ``beam-smeared``: beam elements per spacing (h = L_0 / n).
* ``solid``: P2 structured tetrahedra, element length along the wire and circumferential
  count refined together (full run only,
  when :mod:`fea_reference.solid` exists).

f1..f3 are the first three bending modes in the gravity plane (x0-z0: what the paper's
FFT of the disks' x displacements sees).  Each point also times its solves warm
(:func:`~validation.metrics.warm_timed`: one warm-up call first, then the median of repeats in
the same run), which the speed study reuses; the warm-up call's time (numba compilation or
cache loading, mesh loading) is recorded separately as ``first_call_*_s``.  The solid's warm-up
is its mesh's generation or loading alone, and its static and modal solves are timed once each
(seconds per solve, little relative noise; the modes reuse the static solve's assembly and count
its time).
"""

from __future__ import annotations

import math

import numpy as np

from validation.cases import STATIC_CASES
from validation.metrics import fit_convergence, machine_description, median_timed, warm_timed

from . import Context, StudyResult
from .data import ConvergenceData

NAME = "convergence"
TITLE = "Convergence versus discretisation"

#: solid refinement: circumferential elements N = SOLID_N_TIMES_H_M / h (6, 12, 24 at 6, 3, 1.5 mm)
SOLID_N_TIMES_H_M = 0.036

#: tension cases tracked by the VP refinement
TENSION_CASES = ("rod11-10N", "rod22-10N", "rod11-30N")
QUANTITIES = ("f1_hz", "f2_hz", "f3_hz", "tip_sag_mm")

#: version of a point's record (part of its cache key): 2 = warm times (a warm-up call outside the
#: timing) plus the first call's time in ``first_call_static_s`` / ``first_call_modes_s`` and the
#: timing machine; version-1 records (cold first calls inside the median) are not reused; 3 = the
#: solid's first call is its mesh's generation or loading (a warm-up static solve before)
POINT_VERSION = 3


def levels(ctx: Context, family: str) -> list:
    if family.startswith("vp"):
        return [1, 2, 4] if ctx.quick else [1, 2, 4, 8, 16]
    if family.startswith("beam"):
        return [1, 2, 4] if ctx.quick else [1, 2, 4, 8, 16]
    if family == "solid":
        # paired refinement: element length along the wire and the cross-section size
        # (2 pi r / N) are halved together -- refining h at fixed N converges to the fixed-N
        # limit, about 3 % off (split-prism P2 errors fall with both sizes)
        return [] if ctx.quick else [6e-3, 3e-3, 1.5e-3]
    raise KeyError(family)


#: timed solves repeat (for a median) until they took this long together (s): seconds-long
#: solves (VP at 16 subsegments, fine beam meshes) are timed once or twice, not five times
TIMING_BUDGET_S = 2.0


#: warm timed calls per solve of the full run (the median survives two calls disturbed by a loaded
#: machine; a median of two is their mean) and of the quick run (one warm call: the quick report is
#: a fast check, its times are single warm solves, which its notes say)
FULL_REPEATS = 5
QUICK_REPEATS = 1


def repeats(ctx: Context) -> int:
    """Warm timed calls per solve after the warm-up (:data:`TIMING_BUDGET_S` stops earlier):
    :data:`FULL_REPEATS` in the full run, :data:`QUICK_REPEATS` in ``--quick`` (measured: the
    repeats were two thirds of the quick convergence study's time)."""
    return QUICK_REPEATS if ctx.quick else FULL_REPEATS


def bending_x(modal, k: int = 3) -> list[float]:
    """The first k gravity-plane bending frequencies (Hz), NaN-padded."""
    f = [float(fr) for fr, lab in zip(modal.frequencies_hz, modal.labels) if lab == "bending-x"]
    return (f + [math.nan] * k)[:k]


def _vp_lumping(family: str):
    from vp_model.lumping import Lumping

    return Lumping() if family == "vp" else Lumping.paper()


def spacing_m(design) -> float:
    """The design's largest disk spacing L_0 (m): h = L_0 / n for the VP and beam families."""
    return float(np.max(design.disk_spacings_m))


def _point(p: dict, design, reps: int) -> dict:
    from meshes.params import MeshParams
    from vp_model.loadcase import LoadCase

    from validation.registry import get_model

    vp, beam, solid = get_model("vp"), get_model("beam"), get_model("solid")
    fam, lev = p["family"], p["level"]
    zero = LoadCase()
    out: dict = {"family": fam, "level": lev}
    if fam.startswith("vp"):
        lump = _vp_lumping(fam)
        st, ts, _, fs = warm_timed(
            lambda: vp.solve_static(design, zero, contact="paper", subsegments=lev, lumping=lump), reps, TIMING_BUDGET_S
        )
        md, tm, _, fm = warm_timed(
            lambda: vp.solve_modes(design, zero, 8, contact="paper", subsegments=lev, lumping=lump),
            reps,
            TIMING_BUDGET_S,
        )
        out["h_m"] = spacing_m(design) / lev
        out["lumping"] = lump.label
        out["tension"] = {}
        if fam == "vp":
            from vp_model.contact import Friction

            from validation.cases import PAPER_MU_ESTIMATE

            for name in TENSION_CASES:
                case = STATIC_CASES[name]
                r, tt, _, ft = warm_timed(
                    lambda: vp.solve_static(
                        design,
                        case.load,
                        subsegments=lev,
                        lumping=lump,
                        contact="paper",
                        friction=Friction(mu=PAPER_MU_ESTIMATE),
                    ),
                    reps,
                    TIMING_BUDGET_S,
                )
                out["tension"][name] = {
                    "converged": r.converged,
                    "disk_positions_m": r.disk_positions_m,
                    "wall_time_s": tt,
                    "first_call_s": ft,
                    "dofs": r.dofs,
                }
    elif fam.startswith("beam"):
        rods = fam.split("-", 1)[1]
        st, ts, _, fs = warm_timed(
            lambda: beam.solve_static(design, zero, rods=rods, elements_per_spacing=lev), reps, TIMING_BUDGET_S
        )
        md, tm, _, fm = warm_timed(
            lambda: beam.solve_modes(design, zero, 10, rods=rods, elements_per_spacing=lev), reps, TIMING_BUDGET_S
        )
        out["h_m"] = spacing_m(design) / lev
    elif fam == "solid":
        mesh = MeshParams(
            order=2, element_length_m=lev, circumferential=int(round(SOLID_N_TIMES_H_M / lev)), disk_size_m=4e-3
        )
        from fea_reference.solid import reuse_assembly

        # warm-up: the mesh's generation or loading (gmsh, minutes for a new fine mesh), its time the
        # solid's first call; not a static solve (12 s at the finest level: a third of the study)
        from meshes.cache import get_mesh

        _, fs, _ = median_timed(lambda: get_mesh(design, mesh), 1)
        fm = math.nan
        with reuse_assembly():  # one K, M for both solves; the modes' time still counts the assembly
            st, ts, _ = median_timed(lambda: solid.solve_static(design, zero, mesh=mesh), 1)
            md, tm, _ = median_timed(lambda: solid.solve_modes(design, zero, 6, mesh=mesh), 1)
        if md.details.get("assembly_reused"):
            tm += md.details["assembly_time_s"]
        out["h_m"] = lev
        out["elements"] = md.details.get("elements")
    else:
        raise KeyError(fam)
    f = bending_x(md)
    out.update(
        {
            "f1_hz": f[0],
            "f2_hz": f[1],
            "f3_hz": f[2],
            "frequencies_hz": md.frequencies_hz,
            "mode_labels": list(md.labels),
            "mode_shapes": md.mode_shapes[:2],
            "tip_sag_mm": float(-st.tip_position_m[0] * 1e3),
            "disk_positions_m": st.disk_positions_m,
            "static_converged": st.converged,
            "dofs_static": st.dofs,
            "dofs_modes": md.dofs,
            "time_static_s": ts,
            "time_modes_s": tm,
            "first_call_static_s": fs,
            "first_call_modes_s": fm,
            "repeats": reps,
            "timing": "warm",
            "machine": machine_description(),
        }
    )
    return out


#: a Richardson limit is trusted as a reference only if the finest level is this close to it
TRUST_FINEST_ERROR = 5e-3


def trusted(conv, family: str, quantity: str) -> tuple[float, str]:
    """(value, label) of a family's converged answer: its Richardson limit when the fit is
    asymptotic and the finest level within :data:`TRUST_FINEST_ERROR` of it (or round-off
    converged), else the finest computed value labelled as not converged (NaN if none)."""
    fits = {(f["family"], f["quantity"]): f for f in conv.tables["fits"]}
    f = fits.get((family, quantity))
    if f is None:
        return math.nan, f"{family}: no data"
    if f["status"] == "round-off" or (f["status"] == "asymptotic" and f["finest_error"] <= TRUST_FINEST_ERROR):
        return f["limit"], f"{family} (converged)"
    return f["finest"], (
        f"{family} (finest mesh, NOT converged: {f['status']}, order {f['order']:.2f}, "
        f"Richardson estimate {f['limit']:.4g}, finest off by ~{f['finest_error'] * 100:.1f} %)"
    )


def families(ctx: Context) -> list[str]:
    fams = ["vp", "vp-paper", "beam-sliding", "beam-smeared"]
    from validation.registry import is_available

    if not ctx.quick and is_available("solid"):
        fams.append("solid")
    return fams


def run(ctx: Context) -> StudyResult:
    from validation.studies import model_availability

    res = StudyResult(NAME, TITLE)
    avail = model_availability("solid")
    if ctx.quick:
        res.skipped.append("solid refinement: skipped in --quick (tens of seconds per mesh)")
    elif not avail["solid"].startswith("available"):
        res.skipped.append(f"solid refinement: {avail['solid']}")
    reps = repeats(ctx)
    pts = [
        {"v": POINT_VERSION, "family": f, "level": lev, "repeats": reps}
        for f in families(ctx)
        for lev in levels(ctx, f)
    ]
    # timed points (medians of repeats): never in the worker pool, so no parallel load distorts them
    rows = ctx.grid(NAME, pts, lambda p: _point(p, ctx.design, reps), desc="convergence", serial=True)
    points, fits = [], []
    by_fam: dict[str, list[dict]] = {}
    for r in rows:
        if "error" in r:
            res.notes.append(f"{r['params']}: failed: {r['error']}")
            continue
        by_fam.setdefault(r["family"], []).append(r)
        points.append(
            {
                "family": r["family"],
                "level": r["level"],
                "lumping": r.get("lumping"),
                "h_mm": r["h_m"] * 1e3,
                "dofs": r["dofs_modes"],
                "f1_hz": r["f1_hz"],
                "f2_hz": r["f2_hz"],
                "f3_hz": r["f3_hz"],
                "tip_sag_mm": r["tip_sag_mm"],
                "time_modes_s": r["time_modes_s"],
                "time_static_s": r["time_static_s"],
                "first_call_modes_s": r.get("first_call_modes_s", math.nan),
                "first_call_static_s": r.get("first_call_static_s", math.nan),
                "repeats": r.get("repeats"),
                "machine": r.get("machine", ""),
            }
        )
    limits: dict = {}
    for fam, rs in by_fam.items():
        rs = sorted(rs, key=lambda r: -r["h_m"])
        h = [r["h_m"] for r in rs]
        for q in QUANTITIES:
            fit = fit_convergence(h, [r[q] for r in rs])
            limits.setdefault(fam, {})[q] = fit.limit
            fits.append({"family": fam, "quantity": q, **fit.to_dict()})
        if fam == "vp":
            for case in TENSION_CASES:
                tips = [np.asarray(r["tension"][case]["disk_positions_m"])[-1] for r in rs]
                for ax, lab in ((0, "x"), (2, "z")):
                    fit = fit_convergence(h, [t[ax] * 1e3 for t in tips])
                    fits.append({"family": fam, "quantity": f"{case}_tip_{lab}_mm", **fit.to_dict()})
                    limits[fam][f"{case}_tip_{lab}_mm"] = fit.limit
    res.tables["points"] = points
    res.tables["fits"] = fits
    res.data = ConvergenceData(limits=limits, raw=rows)
    if reps == 1:
        res.notes.append(
            "Quick mode: every time is one warm solve after the warm-up call (no median of repeats; the "
            f"full run takes the median of up to {FULL_REPEATS} within {TIMING_BUDGET_S:g} s per solve), so "
            "it carries the noise of a single run on this machine."
        )
    res.notes.append(
        "Status 'round-off' means the change between the two finest levels is below 1e-9 "
        "relative: the beam's Hermite elements with nodes at the disks are exact for the "
        "piecewise-cubic static field, so sag and f1 converge at the first level."
    )
    return res

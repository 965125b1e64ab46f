"""Study: actuated dynamics -- the VP's frequencies and step responses against the rods reference.

The paper's dynamic results are actuated (Sec. 6.4, Table 3; Figs. 9-12), and its two contact
formulations give different stiffness about an actuated pose.  This study measures both against
the exact multi-backbone rods reference with mass (:mod:`fea_reference.rods`):

* **frequencies vs tension**: rods 1-1, 2-2 and 2-1 at 0 ... 30 N with the paper's gravity, the
  first two natural frequencies (four for rod 2-1, out of plane), from the rods reference (free
  holes: the reference; tied holes: the VP's kinematic assumption), the VP with the paper's and
  with the coupled contact at 1, 2 (and 4) subsegments per spacing, and the beam model at 0 N
  (it takes no tension); each with its stability (the VP's flag computed from its linearisation,
  :mod:`validation.studies.actuated_dynamics_points`) and runtime; errors against the reference;
* **step responses**: the paper's actuated runs (rod 1-1 and rod 2-2 stepped to 10 N from the
  zero-tension equilibrium, ``DYNAMIC_CASES``) from the reference and each VP variant,
  frictionless and at the suite's mu: final value, overshoot, dominant frequency, settling time
  (:mod:`validation.step_response`, on the disk-8 x displacement), the steady state against the
  model's own statics (Table 3's measure), trajectories;
* **dynamic Pareto**: runtime per simulated second against frequency and step-response error;
* **verdict** (:func:`verdict`): per contact model how far it is from the reference, and which
  VP variant to trust for dynamics up to which tension, from the table's numbers.

Without a rods model that can compute modes (``get_model("rods").can("modes")``) the VP and beam
rows are computed and the error columns stay empty (no verdict); the same for step responses
and ``can("dynamics")``.
"""

from __future__ import annotations

import functools
import math
import statistics
from dataclasses import dataclass, field

from validation.cases import DYNAMIC_CASES, PAPER_MU_ESTIMATE
from validation.registry import get_model, is_available

from . import Context, StudyResult
from .actuated_dynamics_points import (  # noqa: F401  (label, matched, trajectory_error_pct: re-exported)
    N_MODES,
    N_MODES_DEFAULT,
    POINT_VERSION,
    QUICK_TIMING_REPEATS,
    REFERENCE,
    frequency_rows,
    label,
    matched,
    modes_point,
    step_point,
    step_rows,
    trajectory_error_pct,
)

NAME = "actuated_dynamics"
TITLE = "Actuated dynamics: VP frequencies and step responses against the rods reference"

RODS = ("1-1", "2-2", "2-1")
QUICK_RODS = ("1-1", "2-1")
TENSIONS_N = (0.0, 5.0, 10.0, 20.0, 30.0)
QUICK_TENSIONS_N = (0.0, 10.0)
CONTACTS = ("paper", "coupled")
SUBSEGMENTS = (1, 2, 4)
QUICK_SUBSEGMENTS = (1,)
#: modes computed beyond the compared ones (the references' torsion modes are skipped)
SPARE_MODES = 6
#: the rods reference's dynamics discretisation (elements per disk spacing): at rod 2-2 and 2-1
#: 30 N, 4 is within 0.06 % (f1) and 0.12 % (f4) of 8 (measured; 2 within 0.3 % and 0.5 %)
RODS_ELEMENTS = 8
QUICK_RODS_ELEMENTS = 4
#: ... and of its transients: 4 (2.56 s in about a minute here); 2 is within 0.03 % in the dominant
#: frequency and 0.3 % in the final tip x of the 10 N step of rod 1-1 (measured, 0.64 s records)
STEP_RODS_ELEMENTS = 4
QUICK_STEP_RODS_ELEMENTS = 2
STEP_CASES = ("rod11-10N", "rod22-10N")
QUICK_STEP_CASES = ("rod11-10N",)
STEP_T_END_S = 2.56
#: the quick record: about three periods of the 9.2 Hz response (the cost is linear in it: the
#: reference's transient was most of the quick study); truncating the 0.64 s records to 0.32 s moved
#: the dominant frequency by < 0.02 %, the final value by < 0.1 % of the step and the VP's frequency
#: and final-value errors against the reference by < 0.03 percentage points (measured, rod11-10N)
QUICK_STEP_T_END_S = 0.32
STEP_MUS = (0.0, PAPER_MU_ESTIMATE)
QUICK_STEP_MUS = (0.0,)
STEP_SUBSEGMENTS = (1, 2)
#: a VP variant is trusted at a tension where every rod's frequencies are within this of the reference
FREQ_TOL_PCT = 5.0
#: the step responses' final value and frequency are called close within this
STEP_TOL_PCT = 5.0


def gravity_m_s2() -> float:
    """The paper's gravity: the one of its dynamic cases (:data:`validation.cases.DYNAMIC_CASES`)."""
    return float(DYNAMIC_CASES["rod11-10N"].load.gravity_m_s2)


@dataclass
class DynamicsData:
    """What the figures read: the tables' rows plus the step trajectories (t s, tip m, disk x m)."""

    frequencies: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    trajectories: dict = field(default_factory=dict)
    verdict: dict = field(default_factory=dict)
    rods_modes: bool = False
    rods_dynamics: bool = False


def _rods_can(capability: str) -> bool:
    return is_available("rods") and get_model("rods").can(capability)


# --- grids -----------------------------------------------------------------------------------


def modal_points(ctx: Context, rods_ok: bool) -> list[dict]:
    rods = QUICK_RODS if ctx.quick else RODS
    tens = QUICK_TENSIONS_N if ctx.quick else TENSIONS_N
    subs = QUICK_SUBSEGMENTS if ctx.quick else SUBSEGMENTS
    g = gravity_m_s2()
    # spare modes: the references' torsion (or axial) modes are not compared (the VP has none)
    nm = max(N_MODES.get(r, N_MODES_DEFAULT) for r in rods) + SPARE_MODES
    loads = list(dict.fromkeys((r if t else "-", t) for r in rods for t in tens))  # 0 N: one load
    base = {"v": POINT_VERSION, "kind": "modes", "gravity": g, "n_modes": nm}
    fast = {"repeats": QUICK_TIMING_REPEATS} if ctx.quick else {}  # quick: one warm call, no median
    pts = []
    for rod, t in loads:
        for c in CONTACTS:
            holes = "free" if c == "coupled" else "tied"
            vp = {**base, **fast, "model": "vp", "rod": rod, "tension_n": t, "contact": c, "holes": holes}
            pts += [{**vp, "subsegments": n} for n in subs]
        if rods_ok:
            el = QUICK_RODS_ELEMENTS if ctx.quick else RODS_ELEMENTS
            pts += [
                {**base, "model": "rods", "rod": rod, "tension_n": t, "holes": h, "elements": el}
                for h in ("free", "tied")
            ]
    pts.append({**base, **fast, "model": "beam", "rod": "-", "tension_n": 0.0})
    return pts


def step_points(ctx: Context, rods_ok: bool) -> list[dict]:
    cases = QUICK_STEP_CASES if ctx.quick else STEP_CASES
    t_end = QUICK_STEP_T_END_S if ctx.quick else STEP_T_END_S
    mus = QUICK_STEP_MUS if ctx.quick else STEP_MUS
    subs = QUICK_SUBSEGMENTS if ctx.quick else STEP_SUBSEGMENTS
    base = {"v": POINT_VERSION, "kind": "step", "t_end": t_end}
    pts = []
    for case in cases:
        for mu in mus:
            if rods_ok and mu == 0:  # the rods reference's transients are frictionless (it refuses mu > 0)
                el = QUICK_STEP_RODS_ELEMENTS if ctx.quick else STEP_RODS_ELEMENTS
                pts.append({**base, "model": "rods", "case": case, "mu": mu, "holes": "free", "elements": el})
            for c in CONTACTS:
                holes = "free" if c == "coupled" else "tied"
                pts += [
                    {**base, "model": "vp", "case": case, "mu": mu, "contact": c, "holes": holes, "subsegments": n}
                    for n in subs
                ]
    return pts


# --- tables ----------------------------------------------------------------------------------


# --- verdict ---------------------------------------------------------------------------------


def _trusted_up_to(rows: list[dict], tensions: list[float], tol: float, col: str = "f12_max_abs_error_pct"):
    """The largest tension T of the grid such that at every tension <= T every rod's row is
    converged, stable as the reference is, and its ``col`` within ``tol`` % (None: not even at the
    lowest tension)."""
    best = None
    for t in tensions:
        at = [r for r in rows if r["tension_n"] <= t]
        good = all(
            r["converged"] and r["stability_agrees"] is not False and r.get(col) is not None and r[col] <= tol
            for r in at
        )
        if not (at and good):
            break
        best = t
    return best


def _worst(rs: list[dict], col: str):
    rs = [r for r in rs if r.get(col) is not None]
    return max(rs, key=lambda r: r[col]) if rs else None


def _by_tension(rs: list[dict]) -> dict:
    out = {}
    for r in rs:
        if r.get("f12_max_abs_error_pct") is not None:
            out.setdefault(r["tension_n"], []).append(r["f12_max_abs_error_pct"])
    return dict(sorted(out.items()))


def _variant(lab: str, rs: list[dict], steps, tensions, tol: float) -> dict | None:
    errs = [r["f12_max_abs_error_pct"] for r in rs if r.get("f12_max_abs_error_pct") is not None]
    if not errs:
        return None
    w12, wall = _worst(rs, "f12_max_abs_error_pct"), _worst(rs, "max_abs_error_pct")
    st = [s for s in steps if s["model"] == lab and s["mu"] == 0 and s.get("frequency_error_pct") is not None]
    unstable = [r for r in rs if r["stable"] is False]
    return {
        "variant": lab,
        "contact": rs[0]["contact"],
        "subsegments": rs[0]["subsegments"],
        "f12_median_abs_error_pct": statistics.median(errs),
        "f12_max_abs_error_pct": w12["f12_max_abs_error_pct"],
        "f12_worst_at": f"rod {w12['rod']} {w12['tension_n']:g} N",
        "all_modes_max_abs_error_pct": wall["max_abs_error_pct"] if wall else None,
        "all_modes_worst_at": f"rod {wall['rod']} {wall['tension_n']:g} N" if wall else "",
        "points_measured": len(errs),
        "unstable_points": len(unstable),
        "unstable_at": ", ".join(f"rod {r['rod']} {r['tension_n']:g} N" for r in unstable),
        "trusted_up_to_n": _trusted_up_to(rs, tensions, tol),
        "f12_worst_by_tension": ", ".join(f"{t:g} N: {max(e):.3g} %" for t, e in _by_tension(rs).items()),
        "step_max_abs_frequency_error_pct": max((abs(s["frequency_error_pct"]) for s in st), default=None),
        "step_max_abs_final_error_pct": max((abs(s["final_error_pct"]) for s in st), default=None),
        "step_max_error_pct": max((s["step_error_pct"] for s in st), default=None),
        "best_of_contact": False,
    }


def verdict(freq: list[dict], steps: list[dict] = (), tol_pct: float = FREQ_TOL_PCT) -> dict:
    """Per VP variant: its frequency errors against the reference (the first two modes, which a
    step response excites, and every compared mode), unstable points, the tension up to which its
    first two modes are within ``tol_pct`` at every rod, its frictionless step-response errors; per
    contact model its best variant; and the variant to trust (largest trusted tension, then fewer
    subsegments: the cheapest variant that reaches it, then the smaller worst error).  Returns
    ``{"rows", "trusted_contact", "trusted_variant", "trusted_up_to_n", "text"}``
    (``trusted_contact`` None without reference numbers)."""
    vp = [r for r in freq if r["model"].startswith("VP")]
    tensions = sorted({r["tension_n"] for r in freq})
    rows = []
    for lab in dict.fromkeys(r["model"] for r in vp):
        v = _variant(lab, [r for r in vp if r["model"] == lab], steps, tensions, tol_pct)
        if v is not None:
            rows.append(v)

    def key(v):  # the furthest trusted tension, then the cheapest variant reaching it, then the smaller error
        t = v["trusted_up_to_n"]
        return (-math.inf if t is None else t, -v["subsegments"], -v["f12_max_abs_error_pct"])

    best = {}
    for v in rows:
        if v["contact"] not in best or key(v) > key(best[v["contact"]]):
            best[v["contact"]] = v
    for v in best.values():
        v["best_of_contact"] = True
    if not best:
        text = "No verdict (dynamics): no VP frequency was measured against the rods reference."
        return {"rows": rows, "trusted_contact": None, "trusted_variant": None, "trusted_up_to_n": None, "text": text}
    top = max(best.values(), key=key)
    return {
        "rows": rows,
        "trusted_contact": top["contact"],
        "trusted_variant": top["variant"],
        "trusted_up_to_n": top["trusted_up_to_n"],
        "text": _verdict_text(top, best, tol_pct, max(tensions)),
    }


def _describe(v: dict, tol: float) -> str:
    t = v["trusted_up_to_n"]
    s = (
        f"{v['variant']}: first two frequencies median {v['f12_median_abs_error_pct']:.2g} %, worst "
        f"{v['f12_max_abs_error_pct']:.3g} % ({v['f12_worst_at']}) from the reference, "
        + (f"within {tol:g} % up to {t:g} N" if t is not None else f"not within {tol:g} % even at the lowest tension")
    )
    s += f" (worst rod at {v['f12_worst_by_tension']})"
    if v["all_modes_max_abs_error_pct"] is not None and v["all_modes_max_abs_error_pct"] > v["f12_max_abs_error_pct"]:
        s += f"; all compared modes worst {v['all_modes_max_abs_error_pct']:.3g} % ({v['all_modes_worst_at']})"
    if v["unstable_points"]:
        s += f"; linearisation unstable (complex or negative eigenvalues) at {v['unstable_at']}"
    if v["step_max_abs_frequency_error_pct"] is not None:
        s += (
            f"; 10 N step responses: frequency within {v['step_max_abs_frequency_error_pct']:.2g} %, final value "
            f"within {v['step_max_abs_final_error_pct']:.2g} % of the step, first-period trajectory RMS "
            f"{v['step_max_error_pct']:.3g} % of the step"
        )
    return s


def _verdict_text(top: dict, best: dict, tol: float, t_max: float) -> str:
    t = top["trusted_up_to_n"]
    if t is None:
        head = (
            f"Verdict (dynamics): no VP variant has its first two frequencies within {tol:g} % of the rods "
            "reference at every rod, even at the lowest tension"
        )
    else:
        reach = f"the whole grid (to {t:g} N)" if t >= t_max else f"tensions up to {t:g} N (not beyond)"
        head = (
            f"Verdict (dynamics): trust the {top['contact']} contact ({top['variant']}) for {reach}: its first two "
            f"frequencies are within {tol:g} % of the rods reference for every rod there"
        )
    per = "; ".join(f"{c} contact, best variant {_describe(v, tol)}" for c, v in sorted(best.items()))
    return f"{head}. Per contact model: {per}."


# --- the study -------------------------------------------------------------------------------


def run(ctx: Context) -> StudyResult:
    res = StudyResult(NAME, TITLE)
    d = ctx.design
    rods_modes, rods_dyn = _rods_can("modes"), _rods_can("dynamics")
    if not rods_modes:
        res.skipped.append("rods reference rows of the frequencies: the rods model cannot compute modes here")
    if not rods_dyn:
        res.skipped.append("rods reference step responses: the rods model cannot integrate in time here")
    mpts = modal_points(ctx, rods_modes)
    mrec = ctx.grid(NAME, mpts, functools.partial(modes_point, design=d), desc="modes vs tension")
    rods = QUICK_RODS if ctx.quick else RODS
    tens = QUICK_TENSIONS_N if ctx.quick else TENSIONS_N
    freq = frequency_rows(mpts, mrec, rods, tens)
    spts = step_points(ctx, rods_dyn)
    srec = ctx.grid(NAME, spts, functools.partial(step_point, design=d), desc="step responses", serial=True)
    steps, traj = step_rows(spts, srec)
    v = verdict(freq, steps)
    res.tables["frequencies"] = freq
    res.tables["step_responses"] = steps
    if v["rows"]:
        res.tables["verdict"] = v["rows"]
    res.data = DynamicsData(freq, steps, traj, v, rods_modes, rods_dyn)
    res.notes.append(v["text"])
    res.notes += notes(freq, steps, ctx.quick)
    return res


def notes(freq: list[dict], steps: list[dict], quick: bool) -> list[str]:
    out = []
    bad = [r for r in freq if r["stable"] is False]
    if bad:
        worst = max(bad, key=lambda r: r["max_growth_rate_per_s"] or 0)
        out.append(
            f"{len(bad)} of {len(freq)} linearisations are unstable (complex pairs: flutter, or negative "
            f"omega^2); their frequencies are the real parts and are not to be read as natural frequencies. "
            f"Fastest growth: {worst['model']}, rod {worst['rod']} {worst['tension_n']:g} N, "
            f"{worst['max_growth_rate_per_s']:.4g} 1/s."
        )
    src = sorted({r["stability_source"] for r in freq if r["model"].startswith("VP") and r["stability_source"]})
    if src:
        out.append(f"VP stability flag: {src[0]}.")
    failed = [r for r in freq + steps if not r["converged"]]
    out.append(f"{len(failed)} solves failed (converged = false; their numbers are empty, never zero).")
    out.append(
        "Frequency errors: (f - f_ref) / f_ref x 100 mode by mode against the rods reference with free holes at "
        "the same rod and tension (max_abs_error_vs_tied_pct: against tied holes, the VP's kinematic "
        "assumption). Step metrics on the disk-8 x displacement (mm); final_error_pct, step_error_pct (RMS "
        "of the trajectory difference over the reference's first period) and trajectory_rms_error_pct (over the "
        "whole record: frequency errors add a phase drift) in % of the reference's step."
    )
    out.append(
        "Times: modal solves are warm medians (a warm-up call first, its time first_call_s); a step run is "
        "timed once after a short warm-up run of the same model (first_call_s), one point at a time in one "
        "process (the main process, or in vpfea validate with serial grids the second process that computes "
        "this study meanwhile; the figure worker may draw on the other core); "
        "runtime_per_simulated_s = wall_time_s / t_end_s. The VP's frictionless runs include their energies "
        "(the Newmark step is refined until their balance closes); its runs with friction compute none "
        "(no energy control applies: the coupled rods' energies would cost 2-4 s of a 2.56 s run)."
    )
    if any(r["mu"] > 0 for r in steps):
        out.append(
            "The rods reference's transients are frictionless (it refuses mu > 0: no Coulomb friction in a "
            "linearisation, no stick-slip in its transient), so the VP's runs with friction have no reference "
            "(their error columns are empty); they show what friction does to the VP's step responses."
        )
    out.append(
        "Modes compared by shape: each model's k-th mode against the reference mode of the most similar disk "
        "translations (f{k}_ref_hz; MAC, one-to-one; min_mac the poorest match of a row): under tension the "
        "models order their modes differently, and the references have torsion modes the VP has none of."
    )
    if quick:
        out.append(
            f"Quick mode: rods {', '.join(QUICK_RODS)} at {', '.join(f'{t:g}' for t in QUICK_TENSIONS_N)} N, "
            f"n = 1, step records of {QUICK_STEP_T_END_S:g} s of {', '.join(QUICK_STEP_CASES)} frictionless, "
            f"the reference at {QUICK_RODS_ELEMENTS} (modes) and {QUICK_STEP_RODS_ELEMENTS} (transients) elements "
            f"per spacing; VP and beam modal times one warm solve after the warm-up ({QUICK_TIMING_REPEATS} "
            "repeat, no median)."
        )
    return out

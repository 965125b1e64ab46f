"""The sweep's third VP grid: the default VP refined by its own error estimate (issue 22).

:func:`adaptive_point` runs, on one design, the VP as a user gets it today (``VPOptions()``: the
coupled contact with free holes, tributary lumping, the core's torsion on every spatial solve)
through :func:`vp_model.refinement.solve_static_refined` at ``--tol 1%`` on the gravity case and
the three actuated cases, keeping every level's tip, time and the Richardson estimate.
:func:`adaptive_columns` compares them with the main grid's rods reference
(:func:`~validation.sweep.points.design_point`):

* ``adapt_<case>_level``: the level the estimate asked for; ``adapt_<case>_est_pct`` the estimate
  (% of the VP's deflection); ``adapt_<case>_true_pct`` the tip error against the rods reference at
  that level (% of the reference deflection, :func:`~validation.sweep.protocol.tip_error_pct`);
  ``adapt_<case>_bracket``: estimate >= true error (the estimate is an honest upper bound there).
  The estimate is of the discretisation error only: a model-form error (missing physics) is
  invisible to it, which is what the bracketing rate measures.
* ``adapt_<case>_safe_pct``: the same error over max(net deflection, gravity-only sag of the
  reference): where the tensions nearly cancel the gravity sag (two-segment robots with 2-3 disks:
  net deflections of 0.02-0.5 mm from a 0.5-9 mm sag, :mod:`validation.studies.model_form`) the
  % of the net deflection divides by a cancelled difference; both measures are kept.
* ``adapt_act_pct`` (worst of the three actuated cases), ``adapt_act_ok`` (<= 1 %),
  ``adapt_time_s`` (all levels of the three cases) and ``adapt_speed_ratio`` (the rods reference's
  time on the three cases over it: the speed ratio at equal accuracy).
"""

from __future__ import annotations

import time

import numpy as np

from .protocol import ACTUATED_CASES, TOL_PCT, _ok, load_cases, tip_error_pct
from .space import PARAMS, build_design

__all__ = [
    "ADAPTIVE_VERSION",
    "ADAPTIVE_TOL",
    "ADAPTIVE_MAX",
    "QUICK_ADAPTIVE_MAX",
    "adaptive_summary",
    "adaptive_markdown",
    "adaptive_point",
    "adaptive_columns",
]

#: bump when the point computes something else (keys the cache with the params)
ADAPTIVE_VERSION = 1
#: the tolerance of the refinement (the issue's --tol 1%)
ADAPTIVE_TOL = "1%"
#: the finest level the refinement may reach (subsegments per spacing)
ADAPTIVE_MAX = 8
#: the same in a quick run
QUICK_ADAPTIVE_MAX = 4
CASES = ("zero",) + ACTUATED_CASES


def adaptive_point(p: dict) -> dict:
    """The default VP refined to ``--tol 1%`` on the gravity and the three actuated cases."""
    import warnings

    from vp_model import VPOptions
    from vp_model.refinement import solve_static_refined

    design = build_design({k: p[k] for k in PARAMS})
    cases = load_cases(design, p["tension_fraction"])
    out: dict = {}
    for c in CASES:
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                r = solve_static_refined(
                    design,
                    cases[c],
                    VPOptions(),
                    tol=p.get("tol", ADAPTIVE_TOL),
                    max_subsegments=p.get("max", ADAPTIVE_MAX),
                )
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # a failure is data
            out[c] = {"converged": False, "error": f"{type(exc).__name__}: {exc}"[:300]}
            continue
        est = r.estimate
        out[c] = {
            "converged": bool(r.result.converged),
            "met": bool(r.met),
            "message": r.message[:300],
            "level": int(est.level),
            "levels": [int(n) for n in est.levels],
            "tips_m": [np.asarray(t, dtype=float).tolist() for t in est.tips_m],
            "times_s": [float(t) for t in est.times_s],
            "tip_m": np.asarray(r.result.tip_position_m, dtype=float).tolist(),
            "estimate_m": float(est.estimate_m),
            "estimate_pct": float(est.estimate_pct),
            "order": float(est.order),
            "wall_time_s": time.perf_counter() - t0,
            "torsion": bool(r.result.details.get("torsion", False)),
            "backend": (r.result.backend or {}).get("ran"),
        }
        if not r.result.converged:
            out[c]["error"] = f"not converged: {r.result.message}"[:300]
    return out


def _level_rec(rec: dict, k: int) -> dict:
    return {"converged": True, "tip_m": rec["tips_m"][k]}


def adaptive_columns(p: dict, main: dict, adapt: dict | None, tol: float = TOL_PCT) -> dict:
    """The adaptive grid's columns of one design's row (module text); empty without a record."""
    if not adapt:
        return {}
    L = p["n_segments"] * p["disks_per_segment"] * p["spacing_m"]
    straight = np.array([0.0, 0.0, L])
    zr = main.get("zero|rods")
    sag = float(np.linalg.norm(np.asarray(zr["tip_m"]) - straight)) if _ok(zr) else 0.0
    row: dict = {}
    trues, safes, t_vp = [], [], 0.0
    for c in CASES:
        rec = adapt.get(c) or {}
        ref = zr if c == "zero" else main.get(f"{c}|rods")
        key = f"adapt_{c}"
        row[f"{key}_level"] = rec.get("level")
        row[f"{key}_est_pct"] = rec.get("estimate_pct")
        row[f"{key}_met"] = rec.get("met")
        true = tip_error_pct(L, rec, ref) if rec.get("converged") and "error" not in rec else None
        row[f"{key}_true_pct"] = true
        row[f"{key}_bracket"] = row[f"{key}_safe_pct"] = row[f"{key}_n1_pct"] = None
        if true is not None and rec.get("levels"):
            k = rec["levels"].index(rec["level"])
            # the first level's true error (n = 1 of the default VP) beside the chosen one
            if rec["levels"][0] == 1:
                row[f"{key}_n1_pct"] = tip_error_pct(L, _level_rec(rec, 0), ref)
            ref_tip = np.asarray(ref["tip_m"])
            err_m = float(np.linalg.norm(np.asarray(rec["tips_m"][k]) - ref_tip))
            defl = float(np.linalg.norm(ref_tip - straight))
            row[f"{key}_true_mm"] = err_m * 1e3
            scale = max(defl, sag)
            row[f"{key}_safe_pct"] = err_m / scale * 100.0 if scale > 0 else None
            row[f"{key}_bracket"] = bool(rec["estimate_m"] >= err_m)
        if c != "zero":
            t_vp += float(rec.get("wall_time_s") or 0.0)
            trues.append(true)
            safes.append(row[f"{key}_safe_pct"])
    complete = all(e is not None for e in trues)
    row["adapt_act_pct"] = max(trues) if complete else None
    row["adapt_act_ok"] = (max(trues) <= tol) if complete else None
    row["adapt_act_safe_pct"] = max(safes) if all(e is not None for e in safes) else None
    brackets = [row.get(f"adapt_{c}_bracket") for c in ACTUATED_CASES]
    row["adapt_act_bracket"] = all(brackets) if all(b is not None for b in brackets) else None
    row["adapt_max_level"] = max((row.get(f"adapt_{c}_level") or 0) for c in ACTUATED_CASES) or None
    row["adapt_time_s"] = t_vp
    t_rods = sum(main[f"{c}|rods"]["wall_time_s"] for c in ACTUATED_CASES if f"{c}|rods" in main)
    row["adapt_speed_ratio"] = t_rods / t_vp if t_vp > 0 and t_rods > 0 else None
    row["adapt_torsion_cases"] = ",".join(c for c in CASES if (adapt.get(c) or {}).get("torsion"))
    return row


def _median(vals) -> float | None:
    v = sorted(x for x in vals if x is not None)
    return None if not v else (v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2]))


def adaptive_summary(rows: list[dict], tol: float = TOL_PCT) -> dict | None:
    """The adaptive grid's numbers for the report: within ``tol`` at the level the estimate asked
    for (all designs and by segment count; the plain and the cancellation-safe measure), how often
    the estimate brackets the true error, the levels chosen, and the speed ratio at that accuracy."""
    rs = [r for r in rows if r.get("rods_converged") and "adapt_act_ok" in r]
    if not rs:
        return None

    def frac(cond, among):
        k = sum(1 for r in among if cond(r))
        return {"count": k, "of": len(among), "fraction": (k / len(among)) if among else None}

    done = [r for r in rs if r.get("adapt_act_ok") is not None]
    per_case = {
        c: frac(
            lambda r, c=c: bool(r.get(f"adapt_{c}_bracket")), [r for r in rs if r.get(f"adapt_{c}_bracket") is not None]
        )
        for c in CASES
    }
    return {
        "designs": len(rs),
        "complete": len(done),
        "within_tol": frac(lambda r: bool(r.get("adapt_act_ok")), done),
        "within_tol_safe": frac(
            lambda r: r.get("adapt_act_safe_pct") is not None and r["adapt_act_safe_pct"] <= tol, done
        ),
        "within_tol_by_segments": {
            str(N): frac(lambda r: bool(r.get("adapt_act_ok")), [r for r in done if r.get("N") == N]) for N in (1, 2, 3)
        },
        "bracket_actuated": frac(
            lambda r: bool(r.get("adapt_act_bracket")), [r for r in done if r.get("adapt_act_bracket") is not None]
        ),
        "bracket_per_case": per_case,
        "levels": {str(n): sum(1 for r in done if r.get("adapt_max_level") == n) for n in (2, 4, 8)},
        "unmet": sum(1 for r in done for c in ACTUATED_CASES if r.get(f"adapt_{c}_met") is False),
        "median_error_pct": _median([r.get("adapt_act_pct") for r in done]),
        "median_speed_ratio": _median([r.get("adapt_speed_ratio") for r in done]),
        "median_time_s": _median([r.get("adapt_time_s") for r in done]),
        "sag_n1_median_pct": _median([r.get("adapt_zero_n1_pct") for r in rs]),
        "sag_n1_within_half_pct": frac(
            lambda r: r.get("adapt_zero_n1_pct") is not None and r["adapt_zero_n1_pct"] <= 0.5,
            [r for r in rs if r.get("adapt_zero_n1_pct") is not None],
        ),
    }


def adaptive_markdown(s: dict | None, tol: float = TOL_PCT) -> list[str]:
    """Report lines of :func:`adaptive_summary` (empty without the grid)."""
    if not s:
        return []

    def f(d):
        return "n/a" if not d or d["fraction"] is None else f"{d['count']} of {d['of']} ({100 * d['fraction']:.0f} %)"

    def g(x, unit=""):
        return "n/a" if x is None else f"{x:.3g}{unit}"

    by = s["within_tol_by_segments"]
    return [
        "",
        f"The default VP (coupled contact, free holes, tributary lumping, torsion on spatial solves) refined by "
        f"its own error estimate to --tol {tol:g} % (levels 1, 2, 4, 8; validation.sweep.adaptive):",
        f"- actuated tip within {tol:g} % of the rods reference at the level the estimate asked for: "
        f"{f(s['within_tol'])} (1 segment {f(by['1'])}, 2 segments {f(by['2'])}, 3 segments {f(by['3'])}); "
        f"median worst-case error {g(s['median_error_pct'], ' %')}",
        f"- with the cancellation-safe scale max(net deflection, gravity sag): {f(s['within_tol_safe'])}",
        f"- the estimate brackets the true error (estimate >= |tip - reference tip|) on all three actuated cases: "
        f"{f(s['bracket_actuated'])}; per case: " + ", ".join(f"{c} {f(d)}" for c, d in s["bracket_per_case"].items()),
        f"- levels chosen (finest of the three cases): {s['levels']}; tolerance not met at n = 8 in {s['unmet']} "
        f"case(s)",
        f"- gravity sag at n = 1 vs the rods reference: median {g(s['sag_n1_median_pct'], ' %')}, within 0.5 % on "
        f"{f(s['sag_n1_within_half_pct'])}",
        f"- cost: median {g(s['median_time_s'], ' s')} per design for the three cases (all levels); speed ratio "
        f"rods reference / VP at this accuracy: median {g(s['median_speed_ratio'], 'x')}",
    ]

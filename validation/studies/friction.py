"""Study 6: the friction iteration of Sec. 6.2 against Table 2, and a fit of mu.

For T_1-1 = 30 N and T_2-2 = 30 N (planar) the static equilibrium is solved with 10
contact/friction iterations (:class:`vp_model.contact.Friction` ``iterations=10``); at that
equilibrium the recorded magnitudes after each iteration f_k give the paper's error

    e_k = max_c |f_k,c - f_10,c| / max_c |f_10,c| * 100 %    (c over the rod's contacts).

Table 1's mu was lost.  mu is fitted to one column by least squares on log10(e_k / e_k,paper)
over the iterations whose published error is >= ``FIT_FLOOR_PCT`` (below it both sides
approach the round-off of a 10-iteration reference), then the other column is *predicted*
with that mu and the mismatch reported as it is -- both directions.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from validation.cases import FRICTION_CASES, TABLE2

from . import Context, StudyResult
from .data import FrictionData

NAME = "friction"
TITLE = "Friction iterations (Table 2) and the fitted friction coefficient"

#: published errors below this (%) are not used in the fit
FIT_FLOOR_PCT = 1e-4
#: contact/friction iterations of the reference (Table 2: "relative to the final result at iteration 10")
REFERENCE_ITERATIONS = 10
COLUMNS = ("T11", "T22")
ROD = {"T11": "1-1", "T22": "2-2"}


def _point(p: dict) -> dict:
    from vp_model.contact import Friction
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    case = FRICTION_CASES[f"{p['column']}-30N"]
    fric = Friction(mu=p["mu"], iterations=REFERENCE_ITERATIONS)
    # Table 2 reproduced: the paper's contact and its lumping (Table 1's masses), by name
    res = get_model("vp").solve_static(p["_design"], case.load, contact="paper", friction=fric, lumping=Lumping.paper())
    c = res.details["contact_forces"].get(ROD[p["column"]], {})
    h = np.asarray(c.get("history_n", []), float)
    out = {
        "converged": res.converged,
        "newton_iterations": res.iterations,
        "message": res.message,
        "wall_time_s": res.wall_time_s,
    }
    if p["mu"] == 0 and h.ndim == 2 and h.shape[0] >= 1:
        out.update(
            {
                "errors_pct": [0.0] * (REFERENCE_ITERATIONS - 1),
                "contact_forces_n": h[-1].tolist(),
                "disks": c.get("disks"),
                "T_end_n": c.get("T_end_n"),
                "contraction": 0.0,
                "note": "mu = 0: no friction, one contact solve is exact",
            }
        )
        return out
    if h.ndim != 2 or h.shape[0] < REFERENCE_ITERATIONS:
        out["error"] = f"friction history has {h.shape[0] if h.ndim == 2 else 0} rows, expected 10"
        return out
    ref = h[-1]
    err = np.max(np.abs(h[:-1] - ref), axis=1) / np.max(np.abs(ref)) * 100.0
    ratios = err[1:] / np.where(err[:-1] > 0, err[:-1], np.nan)
    out.update(
        {
            "errors_pct": err.tolist(),
            "contact_forces_n": ref.tolist(),
            "disks": c.get("disks"),
            "T_end_n": c.get("T_end_n"),
            "contraction": float(np.nanmedian(ratios[:4])) if np.any(np.isfinite(ratios[:4])) else math.nan,
        }
    )
    return out


def evaluate(ctx: Context, column: str, mus) -> list[dict]:
    pts = [{"column": column, "mu": round(float(m), 5)} for m in mus]
    # a partial of a module-level function pickles, so the points can run in worker processes
    fn = functools.partial(_point_on, ctx.design)
    return ctx.grid(NAME, pts, fn, desc=f"friction {column}")


def _point_on(design, p: dict) -> dict:
    return _point({**p, "_design": design})


def objective(errors_pct, column: str) -> float:
    """RMS of log10(ours / paper) over the fitted iterations (inf if undefined)."""
    paper = np.asarray(TABLE2[column])
    ours = np.asarray(errors_pct, float)[: paper.size]
    use = paper >= FIT_FLOOR_PCT
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.log10(ours[use] / paper[use])
    if not np.all(np.isfinite(d)):
        return math.inf
    return float(np.sqrt(np.mean(d * d)))


def fit_mu(ctx: Context, column: str) -> tuple[float, list[dict]]:
    """Grid scan then golden-section refinement of mu for one column."""
    grid = np.round(np.geomspace(0.03, 2.0, 8 if ctx.quick else 24), 5)
    rows = evaluate(ctx, column, grid)
    obj = [objective(r.get("errors_pct", []), column) if "errors_pct" in r else math.inf for r in rows]
    k = int(np.argmin(obj))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    g = (math.sqrt(5) - 1) / 2
    f = lambda m: (lambda r: objective(r.get("errors_pct", []), column) if "errors_pct" in r else math.inf)(  # noqa: E731
        evaluate(ctx, column, [m])[0]
    )
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(7 if ctx.quick else 16):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    mu = round(float(c if fc < fd else d), 4)
    scan = [
        {
            "column": column,
            "mu": r["params"]["mu"],
            "objective_log10_rms": o,
            "contraction": r.get("contraction"),
            "converged": r.get("converged"),
        }
        for r, o in zip(rows, obj)
    ]
    return mu, scan


def iterations_for(errors_pct, threshold_pct: float = 1.0) -> int:
    """First iteration whose error is below ``threshold_pct`` (the paper's criterion)."""
    for k, e in enumerate(errors_pct, start=1):
        if e < threshold_pct:
            return k
    return -1


def run(ctx: Context) -> StudyResult:
    res = StudyResult(NAME, TITLE)
    fits = {col: fit_mu(ctx, col) for col in COLUMNS}
    mu = {col: fits[col][0] for col in COLUMNS}
    curves = {}
    for fit_col in COLUMNS:
        for col in COLUMNS:
            r = evaluate(ctx, col, [mu[fit_col]])[0]
            curves[(fit_col, col)] = r.get("errors_pct", [math.nan] * 9)
    table = []
    for k in range(9):
        row = {"iteration": k + 1}
        for col in COLUMNS:
            other = "T22" if col == "T11" else "T11"
            row[f"paper_{col}_pct"] = TABLE2[col][k]
            row[f"fitted_{col}_pct"] = curves[(col, col)][k]
            row[f"predicted_{col}_pct"] = curves[(other, col)][k]
        table.append(row)
    fit_rows = []
    for col in COLUMNS:
        other = "T22" if col == "T11" else "T11"
        fit_rows.append(
            {
                "fitted_to": col,
                "mu": mu[col],
                "fit_log10_rms": objective(curves[(col, col)], col),
                "predicted_column": other,
                "prediction_log10_rms": objective(curves[(col, other)], other),
                "prediction_factor": 10 ** objective(curves[(col, other)], other),
                f"iterations_below_1pct_{col}": iterations_for(curves[(col, col)]),
                f"iterations_below_1pct_{other}": iterations_for(curves[(col, other)]),
            }
        )
    best = min(fit_rows, key=lambda r: r["fit_log10_rms"])
    res.tables["table2"] = table
    res.tables["mu_fit"] = fit_rows
    res.tables["mu_scan"] = fits["T11"][1] + fits["T22"][1]
    res.data = FrictionData(
        mu=mu,
        curves={f"{a}->{b}": v for (a, b), v in curves.items()},
        paper=TABLE2,
        mu_suite=float(best["mu"]),
        mu_suite_column=best["fitted_to"],
    )
    res.notes.append(
        f"mu fitted to T_1-1: {mu['T11']:.4g}; fitted to T_2-2: {mu['T22']:.4g}. One mu cannot match both "
        f"columns to better than a factor {max(r['prediction_factor'] for r in fit_rows):.3g} (RMS over the "
        f"iterations with published error >= {FIT_FLOOR_PCT:g} %): the paper's contraction per iteration "
        "differs from ours, so the lost mu is not pinned down by Table 2 alone."
    )
    res.notes.append(
        f"The suite uses mu = {best['mu']:.3g} (the column one mu reproduces best: {best['fitted_to']}, "
        f"RMS {best['fit_log10_rms']:.2f} decades); validation.cases.PAPER_MU_ESTIMATE holds it."
    )
    res.notes.append(
        "Errors at the equilibrium solved with 10 iterations, as Table 2 ('relative to the "
        "final result at iteration 10'); direct (closed-form) contact least squares."
    )
    return res

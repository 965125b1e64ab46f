"""The design sweep's headline numbers: counts, error statistics and costs of its design rows
(:func:`summarize`), and the same in words (:func:`summary_markdown`, ``sweep_summary.md``).
"""

from __future__ import annotations

import numpy as np

from .adaptive import adaptive_markdown, adaptive_summary
from .protocol import TOL_PCT
from .targets import rules_markdown
from .trust_rules import Rule


def _stats(vals) -> dict:
    v = np.array([x for x in vals if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"n": 0}
    return {
        "n": int(v.size),
        "median": float(np.median(v)),
        "p90": float(np.percentile(v, 90)),
        "max": float(v.max()),
        "min": float(v.min()),
        "mean": float(v.mean()),
    }


def summarize(rows: list[dict], tol: float = TOL_PCT) -> dict:
    """Counts, error statistics and costs of a sweep's design rows (numbers for the report)."""
    ok = [r for r in rows if "point_error" not in r]
    ref = [r for r in ok if r.get("rods_converged")]
    n_ref = len(ref)

    def frac(cond, among):
        k = sum(1 for r in among if cond(r))
        return {"count": k, "of": len(among), "fraction": (k / len(among)) if among else None}

    by_n = {}
    for N in (1, 2, 3):
        rs = [r for r in ok if r["N"] == N]
        by_n[str(N)] = {
            "designs": len(rs),
            "point_time_s": _stats([r.get("time_point_s") for r in rs]),
            "coupled_n1_ok": frac(lambda r: r.get("min_n_coupled") == 1, [r for r in rs if r.get("rods_converged")]),
        }
    out = {
        "designs": len(rows),
        "point_errors": len(rows) - len(ok),
        "with_reference": n_ref,
        "reference_failed": frac(lambda r: not r.get("rods_converged"), ok),
        "coupled": {
            f"n<={n}": frac(lambda r, n=n: r.get("min_n_coupled") is not None and r["min_n_coupled"] <= n, ref)
            for n in (1, 2, 4)
        },
        "coupled_misses_at_every_level": frac(lambda r: r.get("min_n_coupled") is None, ref),
        "coupled_failed_to_converge": frac(lambda r: bool(r.get("coupled_failed")), ok),
        "paper_n1_ok": frac(lambda r: r.get("act_paper_n1_pct") is not None and r["act_paper_n1_pct"] <= tol, ref),
        "paper_failed_to_converge": frac(lambda r: bool(r.get("paper_failed")), ok),
        "errors_pct": {
            "coupled_n1": _stats([r.get("act_coupled_n1_pct") for r in ref]),
            "coupled_best": _stats([r.get("act_coupled_best_pct") for r in ref]),
            "paper_n1": _stats([r.get("act_paper_n1_pct") for r in ref]),
            "sag_n1_vs_rods": _stats([r.get("sag_n1_pct") for r in ok]),
            "sag_n4_vs_rods": _stats([r.get("sag_n4_pct") for r in ok]),
            "sag_n1_vs_beam": _stats([r.get("sag_beam_n1_pct") for r in ok]),
            "beam_vs_rods_sag": _stats([r.get("beam_vs_rods_sag_pct") for r in ok]),
            "f1_n1_vs_beam": _stats([r.get("f1_n1_pct") for r in ok]),
            "trib_coupled_n1": _stats([r.get("act_trib_coupled_n1_pct") for r in ref]),
            "trib_sag_n1_vs_rods": _stats([r.get("trib_sag_n1_pct") for r in ok]),
            "trib_sag_n4_vs_rods": _stats([r.get("trib_sag_n4_pct") for r in ok]),
            "trib_f1_n1_vs_beam": _stats([r.get("trib_f1_n1_pct") for r in ok]),
        },
        "trib_coupled_n1_ok": frac(
            lambda r: r.get("act_trib_coupled_n1_pct") is not None and r["act_trib_coupled_n1_pct"] <= tol,
            [r for r in ref if "act_trib_coupled_n1_pct" in r],
        ),
        "trib_coupled": {
            f"n<={n}": frac(
                lambda r, n=n: r.get("min_n_trib") is not None and r["min_n_trib"] <= n,
                [r for r in ref if "act_trib_coupled_n1_pct" in r],
            )
            for n in (1, 2, 4)
        },
        "trib_sag_n1_ok": frac(
            lambda r: r.get("trib_sag_n1_pct") is not None and r["trib_sag_n1_pct"] <= tol,
            [r for r in ok if "trib_sag_n1_pct" in r],
        ),
        "sag_n1_ok": frac(lambda r: r.get("sag_n1_pct") is not None and r["sag_n1_pct"] <= tol, ok),
        "f1_n1_ok": frac(lambda r: r.get("f1_n1_pct") is not None and r["f1_n1_pct"] <= tol, ok),
        "speed_ratio": {
            k: _stats([r.get(k) for r in ok])
            for k in (
                "speed_ratio_actuated",
                "speed_ratio_paper",
                "speed_ratio_sag",
                "speed_ratio_sag_rods",
                "speed_ratio_f1",
                "speed_ratio_trib",
            )
        },
        "time_s": {
            k: _stats([r.get(k) for r in ok])
            for k in (
                "time_point_s",
                "time_rods_s",
                "time_coupled_n1_s",
                "time_paper_n1_s",
                "time_beam_static_s",
                "time_beam_modes_s",
                "time_vp_static_n1_s",
                "time_vp_modes_n1_s",
                "time_rods_zero_s",
            )
        },
        "by_segments": by_n,
    }
    solid = [r for r in ok if r.get("solid_f1_hz") is not None or r.get("solid_sag_mm") is not None]
    if solid:
        out["solid"] = {
            "designs": len(solid),
            **{
                k: _stats([r.get(k) for r in solid])
                for k in (
                    "beam_vs_solid_sag_pct",
                    "beam_vs_solid_f1_pct",
                    "vp_vs_solid_sag_pct",
                    "vp_vs_solid_f1_pct",
                    "time_solid_s",
                )
            },
        }
    out["adaptive"] = adaptive_summary(rows, tol)
    return out


def summary_markdown(summary: dict, rules: list[Rule], tol: float = TOL_PCT) -> str:
    """The sweep's headline numbers in words: size, time, what the VP can be trusted with."""

    def f(d):
        return "-" if not d or d.get("fraction") is None else f"{d['count']} of {d['of']} ({100 * d['fraction']:.0f} %)"

    def st(d, unit="%"):
        if not d or not d.get("n"):
            return "-"
        return f"median {d['median']:.3g} {unit}, 90th percentile {d['p90']:.3g} {unit}, max {d['max']:.3g} {unit}"

    e, t, sp = summary["errors_pct"], summary["time_s"], summary["speed_ratio"]
    lines = [
        "# Design sweep: where the VP model holds 1 %",
        "",
        f"{summary['designs']} designs ({summary.get('designs_sampled', '?')} sampled from the Sobol sequence, "
        f"{summary.get('designs_dropped', '?')} dropped before submission: {summary.get('dropped_by_parameter', {})}); "
        f"computed {summary.get('computed', '?')}, from the cache {summary.get('loaded', '?')}; "
        f"{summary.get('wall_time_s', 0):.0f} s wall with {summary.get('workers', 1)} worker(s).",
        "",
        "## Cost",
        "",
        f"- one design (every model and case): {st(t['time_point_s'], 's')}",
        f"- rods reference, three actuated cases: {st(t['time_rods_s'], 's')}",
        f"- VP coupled n = 1, three cases: {st(t['time_coupled_n1_s'], 's')}; VP paper n = 1: "
        f"{st(t['time_paper_n1_s'], 's')}",
        f"- beam FE static {st(t['time_beam_static_s'], 's')}; modes {st(t['time_beam_modes_s'], 's')}",
    ]
    for N, b in summary["by_segments"].items():
        lines.append(
            f"- {N} segment(s): {b['designs']} designs, one design {st(b['point_time_s'], 's')}; coupled "
            f"n = 1 within {tol:g} %: {f(b['coupled_n1_ok'])}"
        )
    pr = summary.get("projection")
    if pr:
        lines.append(
            f"- projection: {pr['mean_point_s']:.1f} s per design per worker on average: "
            f"{pr['designs_in_10_min_per_worker']:.0f} designs in 10 minutes per worker, "
            f"{pr['hours_for_1000_designs_per_worker']:.1f} worker-hours for 1000 designs"
        )
    lines += [
        "",
        "## Speed ratio (reference wall time / VP wall time)",
        "",
        f"- rods / VP coupled n = 1 (actuated): {st(sp['speed_ratio_actuated'], 'x')}",
        f"- rods / VP paper n = 1 (actuated): {st(sp['speed_ratio_paper'], 'x')}",
        f"- beam FE / VP (gravity static): {st(sp['speed_ratio_sag'], 'x')}; rods / VP: "
        f"{st(sp['speed_ratio_sag_rods'], 'x')}",
        f"- beam FE modes / VP modes: {st(sp['speed_ratio_f1'], 'x')}",
        "",
        "## What the VP can be trusted with",
        "",
        f"Actuated tip (worst of the proximal, distal and mixed cases, % of the reference tip deflection, "
        f"against the exact rods reference with free holes; {summary['with_reference']} designs with a "
        f"converged reference, {f(summary['reference_failed'])} without; the paper's lumping, Lumping.paper(), "
        "unless the line says tributary):",
        "",
        f"- VP coupled contact within {tol:g} % at n = 1: {f(summary['coupled']['n<=1'])}; at n <= 2: "
        f"{f(summary['coupled']['n<=2'])}; at n <= 4: {f(summary['coupled']['n<=4'])}; at no level tried: "
        f"{f(summary['coupled_misses_at_every_level'])}",
        f"- VP coupled n = 1 error: {st(e['coupled_n1'])}; the best level tried: {st(e['coupled_best'])}",
        f"- VP paper contact within {tol:g} % at n = 1: {f(summary['paper_n1_ok'])}; error {st(e['paper_n1'])}",
        f"- did not converge on at least one case: paper contact {f(summary['paper_failed_to_converge'])}, "
        f"coupled contact {f(summary['coupled_failed_to_converge'])}",
        "",
        "Gravity only (zero actuation):",
        "",
        f"- tip sag, VP (paper lumping) n = 1 vs the rods model under gravity: {st(e['sag_n1_vs_rods'])} (n = 4: "
        f"{st(e['sag_n4_vs_rods'])}); within {tol:g} %: {f(summary['sag_n1_ok'])}",
        f"- tip sag, VP (paper lumping) n = 1 vs the beam FE: {st(e['sag_n1_vs_beam'])}; the beam FE vs the "
        f"rods model: {st(e['beam_vs_rods_sag'])}",
        f"- f1, VP (paper lumping) n = 1 vs the beam FE: {st(e['f1_n1_vs_beam'])}; within {tol:g} %: "
        f"{f(summary['f1_n1_ok'])}",
        "",
        "The VP with tributary wire lumping (Lumping.named('tributary'), the VP's default: each arc's wire split "
        "between its two frames, instead of the paper's one spacing per disk):",
        "",
        f"- tip sag n = 1 vs rods: {st(e['trib_sag_n1_vs_rods'])} (n = 4: {st(e['trib_sag_n4_vs_rods'])}); "
        f"within {tol:g} %: {f(summary['trib_sag_n1_ok'])}",
        f"- f1 n = 1 vs beam FE: {st(e['trib_f1_n1_vs_beam'])}",
        f"- actuated tip, coupled contact n = 1: {st(e['trib_coupled_n1'])}; within {tol:g} % at n = 1: "
        f"{f(summary['trib_coupled']['n<=1'])}, n <= 2: {f(summary['trib_coupled']['n<=2'])}, n <= 4: "
        f"{f(summary['trib_coupled']['n<=4'])}",
    ]
    if "solid" in summary:
        s = summary["solid"]
        lines += [
            "",
            f"Solid model subset ({s['designs']} designs): beam vs solid sag {st(s['beam_vs_solid_sag_pct'])}, "
            f"f1 {st(s['beam_vs_solid_f1_pct'])}; VP vs solid sag {st(s['vp_vs_solid_sag_pct'])}, f1 "
            f"{st(s['vp_vs_solid_f1_pct'])}; solid time {st(s['time_solid_s'], 's')}",
        ]
    lines += adaptive_markdown(summary.get("adaptive"), tol)
    lines += [
        "",
        "## Rules (fitted on the training designs, checked on the held-out designs)",
        "",
        rules_markdown(rules),
    ]
    return "\n".join(lines) + "\n"

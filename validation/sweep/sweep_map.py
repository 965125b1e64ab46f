"""The trust map of the design sweep: targets, rules (fitted on a training split, checked on
held-out designs), the map file, and its prediction for a design the sweep has not seen.

The map file (JSON, written by ``vpfea sweep``) holds the sweep's parameter ranges, every
design's parameters, dimensionless groups and errors, the rules with their training and
held-out numbers, and the sweep's typical nearest-neighbour distance (to say when a design
lies in a region with few samples).  :func:`predict` answers for a design and load case:
which rules contain it, what its k nearest sweep designs needed, and whether it extrapolates
(a parameter outside the ranges, or a design outside the sweep's family).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .protocol import ACTUATED_CASES, TOL_PCT
from .space import (
    DISK_MARGIN_M,
    DISK_THICKNESS_M,
    GROUPS,
    HOLE_CLEARANCE_M,
    PARAMS,
    SPACE,
    groups,
    out_of_range,
    params_of_design,
)
from .trust_rules import Rule, describe, evaluate, fit_rule, nearest, rule_mask

MAP_VERSION = 1
#: the groups the rules may use: actuated outputs, and gravity-only outputs (no tension)
ACT_FEATURES = ("L0/r_h", "tau", "n_d", "N", "d_r/d_c", "L/r_h", "theta_sp", "theta", "sag/L", "sag/theta")
GRAV_FEATURES = ("L0/r_h", "n_d", "N", "d_r/d_c", "L/r_h", "L_mm", "sag/L")
#: nearest sweep designs consulted by :func:`predict`
K_NEAREST = 5


def _le(x, tol) -> bool | None:
    return None if x is None else bool(x <= tol)


def targets(tol: float) -> list[dict]:
    """key, sentence, features, value(row) -> True / False / None (None: not measurable), and
    ``negative``: also fit the region where the claim fails."""

    def act(fn):
        return lambda r: fn(r) if r.get("rods_converged") else None

    return [
        {
            "key": "coupled_n1",
            "claim": f"VP (coupled contact, free holes) at n = 1 within {tol:g} % of the rods "
            "reference on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(lambda r: r.get("min_n_coupled") == 1),
            "negative": True,
        },
        {
            "key": "coupled_n2",
            "claim": f"VP (coupled contact) at n <= 2 within {tol:g} % on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(lambda r: r.get("min_n_coupled") in (1, 2)),
            "negative": True,
        },
        {
            "key": "paper_n1",
            "claim": f"VP (the paper's contact) at n = 1 within {tol:g} % on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(lambda r: bool(r.get("act_paper_n1_pct") is not None and r["act_paper_n1_pct"] <= tol)),
            "negative": False,
        },
        {
            "key": "paper_converges",
            "claim": "VP (the paper's contact) converges on all three actuated cases",
            "features": ACT_FEATURES,
            "value": lambda r: None if r.get("paper_failed") is None else not r["paper_failed"],
            "negative": True,
        },
        {
            "key": "sag_n1",
            "claim": f"VP at n = 1 within {tol:g} % of the gravity tip sag (exact rods model under gravity)",
            "features": GRAV_FEATURES,
            "value": lambda r: _le(r.get("sag_n1_pct"), tol),
            "negative": True,
        },
        {
            "key": "f1_n1",
            "claim": f"VP at n = 1 within {tol:g} % of the beam FE's f1",
            "features": GRAV_FEATURES,
            "value": lambda r: _le(r.get("f1_n1_pct"), tol),
            "negative": False,
        },
        {
            "key": "trib_coupled_n1",
            "claim": f"VP (coupled contact, tributary wire lumping) at n = 1 within {tol:g} % "
            "on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(
                lambda r: (
                    None
                    if "act_trib_coupled_n1_pct" not in r
                    else bool(r["act_trib_coupled_n1_pct"] is not None and r["act_trib_coupled_n1_pct"] <= tol)
                )
            ),
            "negative": True,
        },
        {
            "key": "trib_coupled_n2",
            "claim": f"VP (coupled contact, tributary wire lumping) at n <= 2 within {tol:g} % "
            "on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(lambda r: None if "act_trib_coupled_n1_pct" not in r else r.get("min_n_trib") in (1, 2)),
            "negative": True,
        },
        {
            "key": "trib_sag_n1",
            "claim": f"VP (tributary wire lumping) at n = 1 within {tol:g} % of the gravity tip sag",
            "features": GRAV_FEATURES,
            "value": lambda r: _le(r.get("trib_sag_n1_pct"), tol),
            "negative": True,
        },
    ]


def _X(rows, features) -> dict:
    return {g: np.array([float(r[g]) for r in rows]) for g in features}


#: a rule's region must hold this 95 % Wilson lower bound of training precision
RULE_MIN_PRECISION = 0.8


def fit_rules(
    rows: list[dict], train: set, held: set, tol: float = TOL_PCT, min_precision: float = RULE_MIN_PRECISION
) -> list[Rule]:
    """Every target's rule (and the region where it fails, for the targets marked negative),
    fitted on ``train`` and measured on ``held`` (sets of design ids): the largest box of <= 2
    thresholds whose training precision's 95 % Wilson lower bound is >= ``min_precision``."""
    out = []
    for t in targets(tol):
        vals = [(r, t["value"](r)) for r in rows]
        tr = [(r, v) for r, v in vals if v is not None and r["id"] in train]
        he = [(r, v) for r, v in vals if v is not None and r["id"] in held]
        for positive in (True, False) if t["negative"] else (True,):
            claim = t["claim"] if positive else "NOT: " + t["claim"]
            key = t["key"] if positive else t["key"] + ":fails"
            ytr = [v == positive for _, v in tr]
            rule = fit_rule(
                key,
                claim,
                _X([r for r, _ in tr], t["features"]),
                ytr,
                t["features"],
                min_precision=min_precision,
                wilson=True,
            )
            evaluate(rule, _X([r for r, _ in he], t["features"]), [v == positive for _, v in he])
            out.append(rule)
    return out


def rules_markdown(rules: list[Rule]) -> str:
    lines = [
        "| claim | region | train: designs inside, precision | held-out: designs inside, precision | "
        "held-out recall | base rate (held-out) |",
        "|---|---|---|---|---|---|",
    ]

    def pct(x):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.0f} %"

    for r in rules:
        region = describe(r.conditions) if r.conditions else f"none ({r.note})"
        if r.conditions and r.train_support == r.train_designs:
            region = f"everywhere in the sweep ({region})"
        base = pct(r.held_positives / r.held_designs) if r.held_designs else "-"
        lines.append(
            f"| {r.claim} | {region} | {r.train_support} of {r.train_designs}, {pct(r.train_precision)} | "
            f"{r.held_support} of {r.held_designs}, {pct(r.held_precision)} | {pct(r.held_recall)} | "
            f"{base} |"
        )
    return "\n".join(lines) + "\n"


# --- the map file ----------------------------------------------------------------------------------


def unit_coords(p: dict, use_tau: bool = True) -> np.ndarray:
    """A design's parameters in the unit cube of :data:`SPACE` (log for tau); may lie outside."""
    out = []
    for k, (lo, hi, kind) in SPACE.items():
        if k == "tension_fraction" and not use_tau:
            continue
        v = float(p[k])
        if kind == "log":
            v = max(v, 1e-300)
            out.append((math.log(v) - math.log(lo)) / (math.log(hi) - math.log(lo)))
        else:
            out.append((v - lo) / (hi - lo))
    return np.array(out)


#: the row columns kept in the map file
MAP_COLUMNS = (
    "id",
    *PARAMS,
    *GROUPS,
    "sag_n1_pct",
    "sag_n2_pct",
    "sag_n4_pct",
    "f1_n1_pct",
    "min_n_sag",
    "trib_sag_n1_pct",
    "trib_sag_n4_pct",
    "trib_f1_n1_pct",
    "act_trib_coupled_n1_pct",
    "min_n_trib",
    "rods_converged",
    "min_n_coupled",
    "act_paper_n1_pct",
    "act_coupled_n1_pct",
    "act_coupled_best_pct",
    "paper_failed",
    "coupled_failed",
    "speed_ratio_actuated",
    "speed_ratio_sag",
    "speed_ratio_f1",
    *[f"{c}|coupled_n{n}_pct" for c in ACTUATED_CASES for n in (1, 2, 4)],
    *[f"{c}|paper_n1_pct" for c in ACTUATED_CASES],
)


def make_map(
    rows: list[dict],
    rules: list[Rule],
    train: set,
    held: set,
    ladder: dict,
    tol: float = TOL_PCT,
    meta: dict | None = None,
) -> dict:
    kept = [{c: r.get(c) for c in MAP_COLUMNS} for r in rows if "point_error" not in r]
    typical = {}
    for use_tau in (True, False):
        U = np.array([unit_coords(r, use_tau) for r in kept]) if kept else np.zeros((0, 1))
        nn = []
        for i in range(len(U)):
            d = np.sqrt(((U - U[i]) ** 2).sum(1))
            d[i] = np.inf
            nn.append(d.min())
        typical["with_tau" if use_tau else "without_tau"] = float(np.median(nn)) if len(nn) > 1 else None
    return {
        "version": MAP_VERSION,
        "tol_pct": tol,
        "space": {k: list(v) for k, v in SPACE.items()},
        "ladder": {k: list(v) for k, v in ladder.items()},
        "designs": kept,
        "train_ids": sorted(train),
        "held_ids": sorted(held),
        "rules": [r.to_dict() for r in rules],
        "typical_nn_distance": typical,
        "k_nearest": K_NEAREST,
        "family": {
            "disk_margin_m": DISK_MARGIN_M,
            "hole_clearance_m": HOLE_CLEARANCE_M,
            "disk_thickness_m": DISK_THICKNESS_M,
            "rods_per_segment": 3,
            "wires": "steel A228",
            "tension": "T_E = pi^2 E_c J_c / (4 L0^2); tau = largest rod tension / T_E",
        },
        **(meta or {}),
    }


def load_map(path) -> dict:
    path = Path(path)
    with path.open(encoding="utf-8") as fh:
        m = json.load(fh)
    if not isinstance(m, dict) or m.get("version") != MAP_VERSION or "designs" not in m:
        raise ValueError(f"{path}: not a design-sweep map of version {MAP_VERSION}")
    return m


def _min_level(row: dict, case_keys: list[str], levels, tol: float):
    """Smallest level whose error <= tol on every case key pattern (``{c}|coupled_n{n}_pct``)."""
    need = []
    for c in case_keys:
        ok = [n for n in levels if row.get(f"{c}|coupled_n{n}_pct") is not None and row[f"{c}|coupled_n{n}_pct"] <= tol]
        need.append(min(ok) if ok else None)
    return None if any(x is None for x in need) else max(need)


def predict(m: dict, design, load, output: str = "tip", tol: float | None = None) -> dict:
    """What the map says about ``design`` under ``load`` (a LoadCase).

    Returns ``extrapolation`` (list of reasons; empty when inside the sweep), ``sparse`` (the
    nearest sweep design is farther than twice the sweep's typical spacing, or fewer than 3 lie
    within it), ``rules`` (each relevant rule: does the design lie in its region, its held-out
    precision), ``neighbours`` and ``recommendation``."""
    tol = m["tol_pct"] if tol is None else tol
    if tol < m["tol_pct"]:
        raise ValueError(
            f"the sweep map was built at {m['tol_pct']:g} %; it cannot answer --tol {tol:g} % "
            "(finer levels were not computed where a coarser one met the map's tolerance)"
        )
    tensions = {k: v for k, v in load.tensions_n.items() if v}
    actuated = bool(tensions)
    p, family = params_of_design(design, max(tensions.values()) if actuated else None)
    extrap = out_of_range(p) + family
    if actuated and len(tensions) > 2:
        extrap.append(f"{len(tensions)} tensioned rods (the sweep's cases pull one or two)")
    g = groups({**p, "tension_fraction": p["tension_fraction"] if actuated else 0.0}, design)
    rows = m["designs"]
    use_tau = actuated
    U = np.array([unit_coords(r, use_tau) for r in rows])
    uq = unit_coords(p, use_tau) if actuated else unit_coords({**p, "tension_fraction": 1.0}, False)
    typ = m["typical_nn_distance"]["with_tau" if use_tau else "without_tau"] or 0.0
    idx, dist, near = nearest(uq, U, k=m.get("k_nearest", K_NEAREST), radius=2 * typ)
    sparse = bool(len(dist) == 0 or dist[0] > 2 * typ or near < 3)
    keys = (
        ("coupled_n1", "coupled_n2", "paper_n1", "paper_converges", "trib_coupled_n1")
        if actuated
        else (("sag_n1", "trib_sag_n1") if output == "tip" else ("f1_n1",))
    )
    rules = []
    for r in m["rules"]:
        base = r["target"].split(":")[0]
        if base not in keys:
            continue
        inside = bool(r["conditions"]) and bool(
            rule_mask([tuple(c) for c in r["conditions"]], {k: np.array([v]) for k, v in g.items()})[0]
        )
        rules.append(
            {
                "claim": r["claim"],
                "region": describe([tuple(c) for c in r["conditions"]]),
                "inside": inside,
                "held_precision": r["held_precision"],
                "held_support": r["held_support"],
            }
        )
    neigh = []
    ladder = m["ladder"]
    for i, d in zip(idx, dist):
        row = rows[int(i)]
        item = {"id": row["id"], "distance": float(d)}
        if actuated:
            item["min_n_coupled"] = (
                _min_level(row, list(ACTUATED_CASES), ladder["coupled"], tol)
                if row.get("rods_converged")
                else "no reference"
            )
            item["act_coupled_n1_pct"] = row.get("act_coupled_n1_pct")
            item["act_paper_n1_pct"] = row.get("act_paper_n1_pct")
            item["act_trib_coupled_n1_pct"] = row.get("act_trib_coupled_n1_pct")
            item["min_n_trib"] = row.get("min_n_trib")
        elif output == "tip":
            item["min_n_sag"] = next(
                (n for n in ladder["sag"] if row.get(f"sag_n{n}_pct") is not None and row[f"sag_n{n}_pct"] <= tol), None
            )
            item["sag_n1_pct"] = row.get("sag_n1_pct")
            item["trib_sag_n1_pct"] = row.get("trib_sag_n1_pct")
        else:
            item["f1_n1_pct"] = row.get("f1_n1_pct")
        neigh.append(item)
    rec = _recommend(neigh, actuated, output, ladder, tol)
    return {
        "mode": "sweep map",
        "tol_pct": tol,
        "params": p,
        "groups": g,
        "extrapolation": extrap,
        "sparse": sparse,
        "nearest_distance": float(dist[0]) if len(dist) else None,
        "typical_distance": typ,
        "designs_nearby": near,
        "rules": rules,
        "neighbours": neigh,
        "recommendation": rec,
    }


def _recommend(neigh, actuated, output, ladder, tol) -> dict:
    """The conservative reading of the nearest designs: the largest level any of them needed."""
    if not neigh:
        return {"model": None, "level": None, "why": "the map holds no designs"}

    def trib_ok(key):
        v = [n.get(key) for n in neigh]
        return bool(v) and all(x is not None and x <= tol for x in v)

    tv = [n.get("min_n_trib") for n in neigh]
    if actuated and tv and all(v is not None for v in tv) and max(tv) > 1:
        return {
            "model": "vp",
            "level": f"coupled contact, free holes, tributary wire lumping, n = {max(tv)}",
            "subsegments": max(tv),
            "lumping": "tributary",
            "why": f"the largest n the {len(neigh)} nearest designs needed with it",
        }
    if actuated and trib_ok("act_trib_coupled_n1_pct"):
        return {
            "model": "vp",
            "level": "coupled contact, free holes, tributary wire lumping, n = 1",
            "subsegments": 1,
            "lumping": "tributary",
            "why": f"all {len(neigh)} nearest designs met {tol:g} % with it",
        }
    if not actuated and output == "tip" and trib_ok("trib_sag_n1_pct"):
        return {
            "model": "vp",
            "level": "tributary wire lumping, n = 1",
            "subsegments": 1,
            "lumping": "tributary",
            "why": f"all {len(neigh)} nearest designs met {tol:g} % with it",
        }
    if actuated:
        vals = [n["min_n_coupled"] for n in neigh if n["min_n_coupled"] != "no reference"]
        if not vals:
            return {"model": "rods", "level": None, "why": "the nearest sweep designs have no converged reference"}
        if any(v is None for v in vals):
            return {
                "model": "rods",
                "level": None,
                "why": f"{sum(v is None for v in vals)} of the {len(vals)} nearest designs missed {tol:g} % at "
                f"every VP level tried (n = {', '.join(map(str, ladder['coupled']))}): use the rods reference",
            }
        return {
            "model": "vp",
            "level": f"coupled contact, free holes, n = {max(vals)}",
            "subsegments": max(vals),
            "why": f"the largest n the {len(vals)} nearest designs needed",
        }
    if output == "tip":
        vals = [n["min_n_sag"] for n in neigh]
        if any(v is None for v in vals):
            return {"model": "beam", "level": None, "why": f"some nearest designs missed {tol:g} % at every VP level"}
        return {
            "model": "vp",
            "level": f"n = {max(vals)}",
            "subsegments": max(vals),
            "why": f"the largest n the {len(vals)} nearest designs needed",
        }
    errs = [n["f1_n1_pct"] for n in neigh]
    if any(e is None or e > tol for e in errs):
        return {
            "model": "beam",
            "level": None,
            "why": f"the VP's f1 (n = 1) missed {tol:g} % on {sum(e is None or e > tol for e in errs)} of the "
            f"{len(errs)} nearest designs (its lumping, not its discretisation)",
        }
    return {"model": "vp", "level": "n = 1", "subsegments": 1, "why": "every nearest design met the tolerance"}


# --- the headline numbers -------------------------------------------------------------------------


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
        f"converged reference, {f(summary['reference_failed'])} without):",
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
        f"- tip sag, VP n = 1 vs the rods model under gravity: {st(e['sag_n1_vs_rods'])} (n = 4: "
        f"{st(e['sag_n4_vs_rods'])}); within {tol:g} %: {f(summary['sag_n1_ok'])}",
        f"- tip sag, VP n = 1 vs the beam FE: {st(e['sag_n1_vs_beam'])}; the beam FE vs the rods model: "
        f"{st(e['beam_vs_rods_sag'])}",
        f"- f1, VP n = 1 vs the beam FE: {st(e['f1_n1_vs_beam'])}; within {tol:g} %: {f(summary['f1_n1_ok'])}",
        "",
        "The VP with tributary wire lumping (Lumping(wire='tributary'): each arc's wire split between "
        "its two frames, instead of the paper's one spacing per disk):",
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
    lines += [
        "",
        "## Rules (fitted on the training designs, checked on the held-out designs)",
        "",
        rules_markdown(rules),
    ]
    return "\n".join(lines) + "\n"

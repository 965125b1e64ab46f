"""The trust map of the design sweep: the map file, and its prediction for a design the sweep
has not seen.

The map file (JSON, written by ``vpfea sweep``) holds the sweep's parameter ranges, every
design's parameters, dimensionless groups and errors, the rules with their training and
held-out numbers, and the sweep's typical nearest-neighbour distance (to say when a design
lies in a region with few samples).  :func:`predict` answers for a design and load case:
which rules contain it, what its k nearest sweep designs needed, and whether it extrapolates
(a parameter outside the ranges, or a design outside the sweep's family).

The claims and their rules (fitted on a training split, checked on held-out designs) are in
:mod:`validation.sweep.targets`, the headline numbers in :mod:`validation.sweep.summary`;
their names are importable from here too.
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
from .summary import summarize, summary_markdown
from .targets import ACT_FEATURES, GRAV_FEATURES, RULE_MIN_PRECISION, fit_rules, rules_markdown, targets
from .trust_rules import Rule, describe, nearest, rule_mask

__all__ = [
    "ACT_FEATURES",
    "GRAV_FEATURES",
    "K_NEAREST",
    "MAP_COLUMNS",
    "MAP_VERSION",
    "RULE_MIN_PRECISION",
    "fit_rules",
    "load_map",
    "make_map",
    "predict",
    "rules_markdown",
    "summarize",
    "summary_markdown",
    "targets",
    "unit_coords",
]

MAP_VERSION = 1
#: nearest sweep designs consulted by :func:`predict`
K_NEAREST = 5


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

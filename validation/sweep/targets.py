"""The claims the design sweep's rules are fitted for, the fitting, and the rules table.

Each target (:func:`targets`) is a sentence about the VP model ("within 1 % of the rods
reference at n = 1 on all three actuated cases", ...), the dimensionless groups its rule may
use, and how to read it from a design's row of errors.  :func:`fit_rules` fits every target's
rule on the training designs and measures it on the held-out ones
(:mod:`validation.sweep.trust_rules` does the box search); :func:`rules_markdown` is the table
of the result.
"""

from __future__ import annotations

import math

import numpy as np

from .protocol import TOL_PCT
from .trust_rules import Rule, describe, evaluate, fit_rule

#: the groups the rules may use: actuated outputs, and gravity-only outputs (no tension)
ACT_FEATURES = ("L0/r_h", "tau", "n_d", "N", "d_r/d_c", "L/r_h", "theta_sp", "theta", "sag/L", "sag/theta")
GRAV_FEATURES = ("L0/r_h", "n_d", "N", "d_r/d_c", "L/r_h", "L_mm", "sag/L")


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
            "claim": f"VP (coupled contact, free holes, paper lumping) at n = 1 within {tol:g} % of the rods "
            "reference on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(lambda r: r.get("min_n_coupled") == 1),
            "negative": True,
        },
        {
            "key": "coupled_n2",
            "claim": f"VP (coupled contact, paper lumping) at n <= 2 within {tol:g} % on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(lambda r: r.get("min_n_coupled") in (1, 2)),
            "negative": True,
        },
        {
            "key": "paper_n1",
            "claim": f"VP (the paper's contact and lumping) at n = 1 within {tol:g} % on all three actuated cases",
            "features": ACT_FEATURES,
            "value": act(lambda r: bool(r.get("act_paper_n1_pct") is not None and r["act_paper_n1_pct"] <= tol)),
            "negative": False,
        },
        {
            "key": "paper_converges",
            "claim": "VP (the paper's contact and lumping) converges on all three actuated cases",
            "features": ACT_FEATURES,
            "value": lambda r: None if r.get("paper_failed") is None else not r["paper_failed"],
            "negative": True,
        },
        {
            "key": "sag_n1",
            "claim": f"VP (paper lumping) at n = 1 within {tol:g} % of the gravity tip sag (exact rods model "
            "under gravity)",
            "features": GRAV_FEATURES,
            "value": lambda r: _le(r.get("sag_n1_pct"), tol),
            "negative": True,
        },
        {
            "key": "f1_n1",
            "claim": f"VP (paper lumping) at n = 1 within {tol:g} % of the beam FE's f1",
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

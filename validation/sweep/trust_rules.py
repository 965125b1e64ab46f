"""Readable trust rules fitted on the design sweep, checked on held-out designs (numpy only).

A rule is a box of at most two threshold conditions on dimensionless groups, e.g.
``theta_sp <= 0.05 and L0/r_h >= 1.8``: "inside this region the VP at n = 1 is within 1 %".
:func:`fit_rule` searches every single condition and every pair of conditions on different
groups (thresholds at the training values' quantiles, rounded to two significant digits so
that the table reads) and keeps the region with the most training designs whose training
precision -- the fraction of the designs inside that really meet the target -- is at least
``min_precision``, with at least ``min_support`` designs inside.  With ``wilson=True`` (what
the sweep uses) the precision tested is the lower end of its 95 % Wilson interval, so that a
small region (8 of 8 designs: lower bound 0.68) does not pass for a sure one: the first fit of
the sweep, on raw training precision >= 0.95, chose such boxes and held 17 % on held-out
designs.  :func:`evaluate` measures the
same rule on designs it was not fitted on: the held-out precision is the number to trust.

:func:`nearest` is the map's local answer for a design it has not seen: the k nearest sweep
designs in the unit cube of the sweep's parameters, and how many lie near it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Rule", "fit_rule", "evaluate", "rule_mask", "round_sig", "describe", "nearest", "wilson_lower"]


def round_sig(x: float, sig: int = 2) -> float:
    if x == 0 or not math.isfinite(x):
        return float(x)
    return float(round(x, -int(math.floor(math.log10(abs(x)))) + sig - 1))


@dataclass
class Rule:
    #: the target's key and its sentence
    target: str
    claim: str
    #: [(group, ">=" | "<=", threshold)]
    conditions: list
    train_support: int
    train_precision: float
    train_recall: float
    train_positives: int
    train_designs: int
    held_support: int = 0
    held_precision: float | None = None
    held_recall: float | None = None
    held_positives: int = 0
    held_designs: int = 0
    #: "" or why no rule met the precision (then conditions is empty and the region is void)
    note: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def rule_mask(conditions, X: dict) -> np.ndarray:
    n = len(next(iter(X.values()))) if X else 0
    m = np.ones(n, dtype=bool)
    for g, op, t in conditions:
        x = np.asarray(X[g], dtype=float)
        m &= (x >= t) if op == ">=" else (x <= t)
    return m


def describe(conditions) -> str:
    if not conditions:
        return "(no region)"
    return " and ".join(f"{g} {op} {t:g}" for g, op, t in conditions)


def _candidates(X: dict, features, n_q: int) -> list[tuple[str, str, float]]:
    out = []
    for g in features:
        x = np.asarray(X[g], dtype=float)
        x = x[np.isfinite(x)]
        if x.size == 0:
            continue
        u = np.unique(x)
        ts = u if u.size <= n_q else np.unique(np.quantile(x, np.linspace(0.04, 0.96, n_q)))
        for t in ts:
            t = round_sig(float(t))
            out += [(g, ">=", t), (g, "<=", t)]
    return list(dict.fromkeys(out))


def wilson_lower(k, n, z: float = 1.96):
    """Lower end of the Wilson score interval of k successes in n (array-friendly)."""
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(n > 0, k / n, 0.0)
        den = 1 + z * z / n
        c = p + z * z / (2 * n)
        r = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        return np.where(n > 0, (c - r) / den, 0.0)


def fit_rule(
    target: str,
    claim: str,
    X: dict,
    y,
    features,
    min_precision: float = 0.95,
    min_support: int | None = None,
    n_q: int = 24,
    max_conditions: int = 2,
    wilson: bool = False,
) -> Rule:
    """The largest region (by training support) of <= ``max_conditions`` thresholds whose
    training precision (``wilson``: its 95 % Wilson lower bound) is >= ``min_precision``."""
    y = np.asarray(y, dtype=bool)
    n, pos = y.size, int(y.sum())
    if min_support is None:
        min_support = max(3, int(math.ceil(0.05 * n)))
    cands = _candidates(X, features, n_q)
    base = Rule(target, claim, [], 0, float("nan"), 0.0, pos, n)
    if n == 0 or not cands:
        base.note = "no training designs"
        return base
    C = np.array([rule_mask([c], X) for c in cands], dtype=np.float64)  # (k, n)
    yf = y.astype(np.float64)
    best = None

    def score(tp, sup):
        return float(wilson_lower(tp, sup)) if wilson else tp / sup

    def consider(conds, sup, tp):
        nonlocal best
        if sup < min_support or score(tp, sup) < min_precision:
            return
        key = (sup, tp / sup, -len(conds))
        if best is None or key > best[0]:
            best = (key, conds, sup, tp)

    sup1, tp1 = C.sum(1), C @ yf
    for i, c in enumerate(cands):
        consider([c], int(sup1[i]), int(tp1[i]))
    if max_conditions >= 2:
        S = C @ C.T  # pair supports
        TP = (C * yf) @ C.T  # pair true positives
        feat = np.array([c[0] for c in cands])
        with np.errstate(divide="ignore", invalid="ignore"):
            prec = wilson_lower(TP, S) if wilson else np.where(S > 0, TP / S, 0.0)
        ok = (S >= min_support) & (prec >= min_precision) & (feat[:, None] != feat[None, :])
        ii, jj = np.nonzero(np.triu(ok, 1))
        for i, j in zip(ii, jj):
            consider([cands[i], cands[j]], int(S[i, j]), int(TP[i, j]))
    if best is None:
        base.note = (
            f"no region of <= {max_conditions} thresholds holds >= {min_support} training designs at "
            f"{'a Wilson lower bound of ' if wilson else ''}precision >= {min_precision:g}"
        )
        return base
    _, conds, sup, tp = best
    conds = sorted(conds)
    return Rule(target, claim, conds, sup, tp / sup, tp / pos if pos else float("nan"), pos, n)


def evaluate(rule: Rule, X: dict, y) -> Rule:
    """Fill the rule's held-out numbers from designs it was not fitted on."""
    y = np.asarray(y, dtype=bool)
    rule.held_designs, rule.held_positives = int(y.size), int(y.sum())
    if not rule.conditions or y.size == 0:
        return rule
    m = rule_mask(rule.conditions, X)
    rule.held_support = int(m.sum())
    tp = int((m & y).sum())
    rule.held_precision = tp / rule.held_support if rule.held_support else None
    rule.held_recall = tp / rule.held_positives if rule.held_positives else None
    return rule


def nearest(u_query: np.ndarray, U: np.ndarray, k: int = 5, radius: float = 0.25) -> tuple[np.ndarray, np.ndarray, int]:
    """Indices and distances of the ``k`` nearest rows of ``U`` (unit-cube coordinates) to
    ``u_query``, and how many rows lie within ``radius``."""
    U = np.asarray(U, dtype=float)
    if U.size == 0:
        return np.array([], dtype=int), np.array([]), 0
    d = np.sqrt(((U - np.asarray(u_query, dtype=float)) ** 2).sum(1))
    idx = np.argsort(d, kind="stable")[:k]
    return idx, d[idx], int((d <= radius).sum())

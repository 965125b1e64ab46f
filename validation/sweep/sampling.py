"""Sampling the sweep's designs: a scrambled Sobol sequence mapped to the design space.

:func:`sample_designs` draws along a scrambled Sobol sequence (:class:`scipy.stats.qmc.Sobol`,
fixed seed :data:`SEED`: deterministic, and nested in the design count) until enough designs
pass :func:`~validation.sweep.space.design_from_params`; the refused ones are counted with the
reason in :class:`SweepPlan`.  :func:`plan_sweep` takes an explicit list instead (refusing an
impossible one, before anything is submitted); :func:`split` is the fixed train / held-out
split of the designs that the trust rules are fitted and checked on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vp_model.results import InputError

from .space import SPACE, design_from_params

__all__ = ["SEED", "QUICK_MAX_DISKS", "SweepPlan", "unit_to_params", "sample_designs", "plan_sweep", "split"]

#: the Sobol sequence's scrambling seed (deterministic sampling)
SEED = 20140414


def unit_to_params(u: np.ndarray) -> dict:
    """One point of [0, 1)^d mapped to the parameter ranges (integers by equal-width bins)."""
    p = {}
    for x, (k, (lo, hi, kind)) in zip(u, SPACE.items()):
        if kind == "int":
            p[k] = int(min(hi, lo + math.floor(x * (hi - lo + 1))))
        elif kind == "log":
            p[k] = float(round(math.exp(math.log(lo) + x * (math.log(hi) - math.log(lo))), 9))
        else:
            p[k] = float(round(lo + x * (hi - lo), 9))
    return p


@dataclass
class SweepPlan:
    """The designs of a sweep (validated) and the sampled ones that were dropped, with why."""

    #: parameter dicts, each a valid design of the sweep, with an ``id`` ("d0007")
    designs: list = field(default_factory=list)
    #: (id, params, reason, parameter) of each dropped sample
    dropped: list = field(default_factory=list)
    #: samples drawn
    drawn: int = 0

    def drop_counts(self) -> dict:
        out: dict = {}
        for _, _, _, fieldname in self.dropped:
            out[fieldname] = out.get(fieldname, 0) + 1
        return out


def _sobol(size: int, seed: int) -> np.ndarray:
    """The first ``size`` points of a scrambled Sobol sequence (a prefix: nested in ``size``)."""
    from scipy.stats import qmc

    m = max(1, math.ceil(math.log2(max(size, 2))))
    return qmc.Sobol(d=len(SPACE), scramble=True, seed=seed).random_base2(m)[:size]


#: the quick run keeps designs of at most this many disks (the rods reference's cost grows
#: fast with the disks of a three-segment robot: minutes for 30 disks)
QUICK_MAX_DISKS = 12


def sample_designs(n: int, seed: int = SEED, max_draws: int | None = None, max_disks: int | None = None) -> SweepPlan:
    """``n`` valid designs from a scrambled Sobol sequence (:class:`scipy.stats.qmc.Sobol`,
    fixed seed: deterministic, and nested: the designs of a smaller ``n`` are the first of a
    larger one's, so a bigger run reuses the cached points of a smaller one).

    Impossible samples are *dropped* and counted with the reason (:attr:`SweepPlan.dropped`:
    id, parameters, message, parameter at fault); samples are drawn along the sequence until
    ``n`` are valid or ``max_draws`` (default 4 n) have been tried."""
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InputError(f"--designs must be an integer >= 1, got {n!r}", field="designs")
    max_draws = max_draws or 4 * n
    u = _sobol(max_draws, seed)
    plan = SweepPlan(drawn=0)
    for i, row in enumerate(u):
        plan.drawn += 1
        p = unit_to_params(row)
        try:
            design_from_params(p)
            if max_disks is not None and p["n_segments"] * p["disks_per_segment"] > max_disks:
                raise InputError(
                    f"{p['n_segments'] * p['disks_per_segment']} disks: the quick run keeps designs of "
                    f"at most {max_disks}",
                    field="disks_per_segment",
                )
        except InputError as exc:
            plan.dropped.append((f"d{i:04d}", p, str(exc), exc.field))
            continue
        plan.designs.append({"id": f"d{i:04d}", **p})
        if len(plan.designs) == n:
            break
    return plan


def plan_sweep(
    n: int | None = None, explicit: list[dict] | None = None, seed: int = SEED, max_disks: int | None = None
) -> SweepPlan:
    """Sampled designs, or the ``explicit`` list (each refused with an :class:`InputError` naming
    the design and the parameter if impossible: nothing is submitted)."""
    if explicit is None:
        return sample_designs(n or 1, seed, max_disks=max_disks)
    plan = SweepPlan(drawn=len(explicit))
    for i, p in enumerate(explicit):
        q = {k: v for k, v in p.items() if k != "id"}
        try:
            design_from_params(q)
        except InputError as exc:
            raise InputError(f"design {p.get('id', i)}: {exc}", field=exc.field) from None
        plan.designs.append({"id": p.get("id", f"x{i:04d}"), **q})
    return plan


def split(ids: list[str], holdout: float = 0.3, seed: int = SEED) -> tuple[set, set]:
    """A deterministic train / held-out split of design ids."""
    rng = np.random.default_rng(seed)
    order = list(rng.permutation(len(ids)))
    k = int(round(holdout * len(ids)))
    held = {ids[i] for i in order[:k]}
    return set(ids) - held, held

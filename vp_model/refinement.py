"""A-posteriori error estimate of a VP static tip and uniform refinement to a tolerance.

The VP discretises each disk spacing into ``subsegments`` circular arcs (Eqs. (6)-(8)); its
tip converges at second order in the arc length (the error falls about 4x per doubling of the
subsegments, measured against the rods reference).  With the tips x_n, x_2n of two levels the
Richardson estimate of the finer level's error is

    e_2n = |x_2n - x_n| / (r^p - 1),   r = 2 (the refinement ratio),

the order p fitted from the last three levels, p = log2(|x_n - x_2n| / |x_2n - x_4n|), when the
fit lies in [:data:`MIN_ORDER`, :data:`MAX_ORDER`] and the differences are above the solver's
noise, and capped at the nominal order (a fit above it from pre-asymptotic levels underestimates,
:func:`estimate_from_levels`); else (and with two levels only) the nominal p =
:data:`NOMINAL_ORDER` (2).  The estimate is of the discretisation error only (the distance
from the VP's own converged limit), not of the model's error against a reference.

:func:`solve_static_refined` solves at n0, 2 n0, 4 n0, ... until the estimate of the finest
level is within the :class:`Tolerance` and returns that level; the estimate of level n needs
level n/2 as well, so at least two levels are solved.  :func:`estimate_from_levels` is the
estimate alone, for tips already computed (the design sweep).
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from dataclasses import dataclass

import numpy as np

from .options import VPOptions, _is_int, _is_real
from .results import InputError, StaticResult

__all__ = [
    "Tolerance",
    "ErrorEstimate",
    "RefinedStatic",
    "estimate_from_levels",
    "solve_static_refined",
    "REFINE_MODES",
    "NOMINAL_ORDER",
]

#: The VP's nominal order in the arc length (Sec. 4: constant curvature per arc).
NOMINAL_ORDER = 2.0
#: A fitted order outside [MIN_ORDER, MAX_ORDER] is not trusted (pre-asymptotic levels).
MIN_ORDER, MAX_ORDER = 1.0, 4.0
#: Tip differences below this fraction of the robot length are round-off (the order is not fitted).
ROUND_OFF_REL = 1e-9
#: How the finer levels start, per contact model (``details["error_estimate"]["start_note"]``).
WARM_NOTE = {
    "paper": "each finer level from the coarser equilibrium (arc curvatures repeated, contact from the start)",
    "coupled": "every level from its own start: the coupled contact's solve takes no initial coordinates",
}
#: Refinement strategies: every spacing refined alike.
REFINE_MODES = ("uniform",)

_UNITS_M = {"m": 1.0, "mm": 1e-3}
_PART = re.compile(r"\s*([+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)\s*(%|mm|m)\s*")
_FORMS = (
    "'0.5%' (percent of the tip deflection), '0.2mm' or '2e-4m' (absolute), or two joined by '|', "
    "'1%|0.2mm' (whichever is larger)"
)


@dataclass(frozen=True)
class Tolerance:
    """A tip tolerance: ``pct`` (% of the tip deflection) and/or ``abs_m`` (m); with both, the
    larger of the two applies ("within 1 % of the deflection or 0.2 mm, whichever is larger")."""

    pct: float | None = None
    abs_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("pct", "abs_m"):
            v = getattr(self, name)
            if v is not None and not (_is_real(v) and math.isfinite(v) and v > 0):
                raise InputError(f"Tolerance.{name} must be a finite number > 0 or None, got {v!r}", field="tol")
        if self.pct is None and self.abs_m is None:
            raise InputError(f"a tolerance needs a percentage or an absolute value: {_FORMS}", field="tol")

    @classmethod
    def parse(cls, text) -> Tolerance:
        """``"0.5%"``, ``"0.2mm"``, ``"2e-4m"`` or ``"1%|0.2mm"`` (a :class:`Tolerance` passes through);
        anything else raises :class:`InputError` (field ``"tol"``) with the allowed forms."""
        if isinstance(text, cls):
            return text
        if not isinstance(text, str):
            raise InputError(f"tol must be a string such as {_FORMS}; got {text!r}", field="tol")
        pct = abs_m = None
        for part in text.split("|"):
            m = _PART.fullmatch(part)
            if m is None:
                raise InputError(f"tol {text!r}: {part.strip()!r} is not a tolerance; allowed: {_FORMS}", field="tol")
            value, unit = float(m.group(1)), m.group(2)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"tol {text!r}: the value must be a finite number > 0; allowed: {_FORMS}", field="tol")
            if unit == "%":
                if pct is not None:
                    raise InputError(f"tol {text!r}: two percentages; allowed: {_FORMS}", field="tol")
                pct = value
            else:
                if abs_m is not None:
                    raise InputError(f"tol {text!r}: two absolute values; allowed: {_FORMS}", field="tol")
                abs_m = value * _UNITS_M[unit]
        return cls(pct=pct, abs_m=abs_m)

    def allowed_m(self, deflection_m: float) -> float:
        """The allowed tip error (m) for a tip deflection (m): the larger of the parts given."""
        parts = []
        if self.pct is not None:
            parts.append(self.pct / 100.0 * abs(float(deflection_m)))
        if self.abs_m is not None:
            parts.append(self.abs_m)
        return max(parts)

    def describe(self) -> str:
        """The tolerance in words ("1 % of the tip deflection or 0.2 mm, whichever is larger")."""
        parts = []
        if self.pct is not None:
            parts.append(f"{self.pct:g} % of the tip deflection")
        if self.abs_m is not None:
            parts.append(f"{self.abs_m * 1e3:g} mm")
        return " or ".join(parts) + (", whichever is larger" if len(parts) == 2 else "")

    def to_dict(self) -> dict:
        return {"pct": self.pct, "abs_m": self.abs_m, "text": self.describe()}


@dataclass(frozen=True)
class ErrorEstimate:
    """The Richardson estimate of the tip error of the finest level of a refinement sequence."""

    #: Subsegments of the level whose error is estimated (the finest solved).
    level: int
    #: Estimated tip error of that level (m): |x_fine - x_coarse| / (r^p - 1).
    estimate_m: float
    #: The same in % of that level's tip deflection |tip - straight tip|.
    estimate_pct: float
    #: Order p used: fitted from three levels, or the nominal 2.
    order: float
    #: "fitted" or "nominal".
    order_source: str
    #: Subsegment counts solved, coarse to fine.
    levels: tuple
    #: Tip position (m) of every level, (3,) each.
    tips_m: tuple
    #: Wall time of every level's solve (s); empty when not known.
    times_s: tuple = ()
    #: Total wall time (s) of the refinement (the solves and the estimate).
    wall_time_s: float = 0.0
    #: Tip deflection (m) of the estimated level.
    deflection_m: float = 0.0
    #: Why the order is what it is (the fitted value, round-off, too few levels).
    note: str = ""
    #: The order fitted from the last three levels before any cap (None: not fitted).
    order_fitted: float | None = None

    def to_dict(self) -> dict:
        return {
            "level": int(self.level),
            "estimate_m": float(self.estimate_m),
            "estimate_mm": float(self.estimate_m) * 1e3,
            "estimate_pct": float(self.estimate_pct),
            "order": float(self.order),
            "order_source": self.order_source,
            "order_fitted": None if self.order_fitted is None else float(self.order_fitted),
            "note": self.note,
            "levels": [int(n) for n in self.levels],
            "tips_m": [np.asarray(t, dtype=float).tolist() for t in self.tips_m],
            "times_s": [float(t) for t in self.times_s],
            "wall_time_s": float(self.wall_time_s),
            "deflection_m": float(self.deflection_m),
            "kind": "estimated (Richardson, discretisation error of the VP only)",
        }


@dataclass(frozen=True)
class RefinedStatic:
    """:func:`solve_static_refined`'s answer."""

    #: The static result at the returned level (``details["error_estimate"]`` holds the estimate).
    result: StaticResult
    estimate: ErrorEstimate
    tolerance: Tolerance
    #: Is the estimate within the tolerance?
    met: bool
    message: str

    @property
    def allowed_m(self) -> float:
        """The allowed tip error (m) at the returned level's deflection."""
        return self.tolerance.allowed_m(self.estimate.deflection_m)

    def to_dict(self) -> dict:
        return {
            "result": self.result.to_dict(),
            "estimate": self.estimate.to_dict(),
            "tolerance": self.tolerance.to_dict(),
            "allowed_m": self.allowed_m,
            "met": bool(self.met),
            "message": self.message,
        }


def fitted_order(
    d_coarse: float, d_fine: float, ratio: float, noise_m: float, max_order: float = NOMINAL_ORDER
) -> tuple[float, str, str, float | None]:
    """(p used, "fitted"/"nominal", note, p fitted or None) from the differences of three levels
    |x_n - x_rn|, |x_rn - x_r2n|: the fit in [:data:`MIN_ORDER`, :data:`MAX_ORDER`] and above the
    noise, capped at ``max_order`` (default the nominal order, see :func:`estimate_from_levels`)."""
    if d_coarse <= noise_m or d_fine <= noise_m:
        return NOMINAL_ORDER, "nominal", f"tip differences at round-off (<= {noise_m:.2g} m): nominal order", None
    p = math.log(d_coarse / d_fine) / math.log(ratio)
    if not (MIN_ORDER <= p <= MAX_ORDER):
        note = f"fitted order {p:.3g} outside [{MIN_ORDER:g}, {MAX_ORDER:g}]: nominal order"
        return NOMINAL_ORDER, "nominal", note, p
    if p > max_order * (1 + 1e-6):  # beyond round-off of the cap itself
        note = f"fitted order {p:.3g} above {max_order:g}: capped (a pre-asymptotic fit above it underestimates)"
        return float(max_order), "nominal" if max_order == NOMINAL_ORDER else "fitted", note, p
    return min(p, max_order), "fitted", f"order fitted from the last three levels: {p:.3g}", p


def estimate_from_levels(
    tips_m,
    levels,
    straight_tip_m,
    *,
    times_s=(),
    wall_time_s: float | None = None,
    noise_m: float | None = None,
    max_order: float = NOMINAL_ORDER,
) -> ErrorEstimate:
    """The Richardson estimate of the finest level's tip error from the tips of two or more levels.

    ``tips_m`` (k, 3) m, ``levels`` the k subsegment counts (increasing; the estimate uses the last
    two, the order fit the last three when their two ratios are equal), ``straight_tip_m`` (3,) m
    (the undeflected tip, (0, 0, L)).  ``noise_m``: tip differences below it are round-off (default
    :data:`ROUND_OFF_REL` x |straight tip|).  See the module text for the formula.

    ``max_order`` caps the fitted order (default the nominal 2; :data:`MAX_ORDER` lets a fit up to
    4 stand).  Why: on the coupled contact the coarse levels are pre-asymptotic, and a fit from
    them above 2 underestimates the error (prototype, rods 1-1 25 N + 2-2 15 N with gravity: the
    fit from n = 1, 2, 4 gives p = 3.24 and 0.44x the true error of n = 4; capped at 2, 1.2x).  A
    fitted order below 2 (a slower convergence than nominal) is used as it is (a larger estimate).
    """
    tips = np.asarray(tips_m, dtype=float)
    lv = tuple(levels)
    if tips.ndim != 2 or tips.shape[1] != 3 or tips.shape[0] != len(lv):
        raise InputError(
            f"tips_m must be (k, 3) with one row per level, got shape {tips.shape} for {len(lv)} levels",
            field="tips_m",
        )
    if len(lv) < 2 or not all(_is_int(n) and n >= 1 for n in lv) or any(b <= a for a, b in zip(lv, lv[1:])):
        raise InputError(
            f"levels must be two or more increasing integers >= 1 (subsegments), got {lv!r}", field="levels"
        )
    if not np.all(np.isfinite(tips)):
        raise InputError("tips_m must be finite", field="tips_m")
    straight = np.asarray(straight_tip_m, dtype=float).reshape(3)
    noise = ROUND_OFF_REL * float(np.linalg.norm(straight)) if noise_m is None else float(noise_m)
    ratio = lv[-1] / lv[-2]
    d_fine = float(np.linalg.norm(tips[-1] - tips[-2]))
    if len(lv) >= 3 and math.isclose(lv[-2] / lv[-3], ratio):
        d_coarse = float(np.linalg.norm(tips[-2] - tips[-3]))
        p, source, note, p_fit = fitted_order(d_coarse, d_fine, ratio, noise, max_order)
    elif len(lv) >= 3:
        p, source, note, p_fit = NOMINAL_ORDER, "nominal", "unequal refinement ratios: nominal order", None
    else:
        p, source, note, p_fit = NOMINAL_ORDER, "nominal", "two levels: nominal order", None
    est = d_fine / (ratio**p - 1.0)
    defl = float(np.linalg.norm(tips[-1] - straight))
    pct = est / defl * 100.0 if defl > 0 else (0.0 if est == 0 else math.inf)
    return ErrorEstimate(
        level=int(lv[-1]),
        estimate_m=est,
        estimate_pct=pct,
        order=float(p),
        order_source=source,
        levels=lv,
        tips_m=tuple(np.array(t) for t in tips),
        times_s=tuple(float(t) for t in times_s),
        wall_time_s=float(sum(times_s)) if wall_time_s is None else float(wall_time_s),
        deflection_m=defl,
        note=note,
        order_fitted=p_fit,
    )


def _no_estimate(levels, tips, times, wall, straight, note: str) -> ErrorEstimate:
    defl = float(np.linalg.norm(tips[-1] - straight)) if tips else math.nan
    return ErrorEstimate(
        int(levels[-1]) if levels else 0, math.nan, math.nan, NOMINAL_ORDER, "nominal", tuple(levels), tuple(tips),
        tuple(times), wall, defl, note,
    )  # fmt: skip


def warm_start(q_coarse, factor: int) -> np.ndarray:
    """Curvatures (S factor, 2) of a ``factor`` times finer level: each arc's curvature repeated
    ``factor`` times (its spacing's arcs k n .. k n + n - 1 are consecutive)."""
    return np.repeat(np.asarray(q_coarse, dtype=float), int(factor), axis=0)


def _check_inputs(opts: VPOptions, max_subsegments, start, refine) -> int:
    if not _is_int(max_subsegments) or max_subsegments < 1:
        raise InputError(
            f"max_subsegments must be an integer >= 1 (the finest level, subsegments per spacing), "
            f"got {max_subsegments!r}",
            field="max_subsegments",
        )
    if start is not None and (not _is_int(start) or start < 1):
        raise InputError(f"start must be None or an integer >= 1 (subsegments), got {start!r}", field="start")
    if not isinstance(refine, str) or refine not in REFINE_MODES:
        raise InputError(f"refine must be one of {', '.join(REFINE_MODES)}, got {refine!r}", field="refine")
    n0 = int(opts.subsegments if start is None else start)
    if 2 * n0 > max_subsegments:
        raise InputError(
            f"max_subsegments {max_subsegments} leaves no second level: the estimate of level n needs level n/2, "
            f"so it must be >= 2 x the start level ({2 * n0})",
            field="max_subsegments",
        )
    return n0


def _level_options(opts: VPOptions, n: int, n0: int) -> VPOptions:
    """The options of level n: ``subsegments`` n; a fixed ``rod_subsegments`` scaled alike."""
    over: dict = {"subsegments": n}
    if opts.rod_subsegments is not None:
        over["rod_subsegments"] = max(2, opts.rod_subsegments * n // n0)
    return dataclasses.replace(opts, **over)


def _solve_level(solve_static, design, load, lo: VPOptions, coarser, factor: int):
    """(result, how it started) of a level: the paper contact from the ``factor`` times coarser
    equilibrium with contact from the start (the two-step start's contact-free first step would
    leave it), a failure re-run cold; else (and the first level) as the options say."""
    if coarser is not None and lo.contact == "paper" and coarser.curvatures_per_m is not None:
        warm = dataclasses.replace(lo, two_step=False, raise_on_failure=False)
        res = solve_static(design, load, warm, q0=warm_start(coarser.curvatures_per_m, factor))
        if res.converged:
            return res, "warm"
        return solve_static(design, load, lo), "cold (the warm start failed)"
    return solve_static(design, load, lo), "cold"


def solve_static_refined(
    design,
    load=None,
    options: VPOptions | None = None,
    tol="1%",
    *,
    max_subsegments: int = 16,
    start: int | None = None,
    refine: str = "uniform",
) -> RefinedStatic:
    """The VP static equilibrium refined until its estimated tip error is within ``tol``.

    Solves at n0 = ``start`` (default ``options.subsegments``), then 2 n0, 4 n0, ... up to
    ``max_subsegments``; after each new level the tip error of the finest level is estimated by
    Richardson (module text: the fitted order from the last three levels, else the nominal 2).
    The estimate of level n needs level n/2 as well, so at least n0 and 2 n0 are solved; the
    level returned is the first whose estimate is within the tolerance (the smallest refinement
    the estimate asks for).  ``tol``: a :class:`Tolerance` or its text (``"1%"``, ``"0.2mm"``,
    ``"1%|0.2mm"``).  ``refine``: ``"uniform"`` (every spacing refined alike; the only mode).

    Warm start: the paper contact starts each finer level from the coarser equilibrium (each
    arc's curvature repeated, ``q0`` of :func:`~vp_model.statics.solve.solve_static`, without the
    contact-free first step, which would leave it: 2-3 Newton iterations instead of 6-8 on the
    prototype's rod cases, the same tip to 1e-12 m; a failed warm solve is re-run cold); the coupled
    contact's solve does not take a start (``q0`` is not passed on to
    :func:`~vp_model.coupled.statics.solve_static_coupled`), so its levels start as usual.  A set
    ``rod_subsegments`` is scaled with the level.

    Returns a :class:`RefinedStatic`: ``met`` False with a message naming the level, the estimate
    and the tolerance when ``max_subsegments`` is reached first (never silently), or when a level
    does not converge (the message then is that solve's).  The returned result carries the
    estimate in ``details["error_estimate"]``.  Bad input raises :class:`InputError` before any
    solve.
    """
    from .statics.solve import solve_static

    t0 = time.perf_counter()
    opts = VPOptions.resolve(options)
    tolerance = Tolerance.parse(tol)
    n0 = _check_inputs(opts, max_subsegments, start, refine)
    straight = np.array([0.0, 0.0, float(design.length_m)])
    noise = max(ROUND_OFF_REL * design.length_m, opts.tol * design.length_m**2 / 2)
    levels: list[int] = []
    tips: list[np.ndarray] = []
    times: list[float] = []
    result = None
    est = None
    met = False
    message = ""
    n = n0
    starts: list[str] = []
    while n <= max_subsegments:
        ts = time.perf_counter()
        lo = _level_options(opts, n, n0)
        res, how = _solve_level(solve_static, design, load, lo, result, n // levels[-1] if levels else 1)
        times.append(time.perf_counter() - ts)
        starts.append(how)
        levels.append(n)
        tips.append(np.array(res.tip_position_m, dtype=float))
        result = res
        if not res.converged:
            message = f"level {n} subsegments did not converge: {res.message}"
            break
        if len(levels) >= 2:
            est = estimate_from_levels(tips, levels, straight, times_s=times, noise_m=noise)
            if est.estimate_m <= tolerance.allowed_m(est.deflection_m):
                met = True
                break
        n *= 2
    wall = time.perf_counter() - t0
    if est is None or est.level != levels[-1]:  # the last level failed, or only one level
        est = _no_estimate(levels, tips, times, wall, straight, message or "fewer than two levels")
    else:
        est = dataclasses.replace(est, wall_time_s=wall)
    allowed = tolerance.allowed_m(est.deflection_m) if math.isfinite(est.deflection_m) else math.nan
    summary = (
        f"level {est.level} subsegments: estimated tip error {est.estimate_m * 1e3:.3g} mm "
        f"({est.estimate_pct:.3g} % of the deflection), tolerance {tolerance.describe()} = {allowed * 1e3:.3g} mm"
    )
    if met:
        message = f"{summary}: met"
    elif not message:
        message = f"{summary}: NOT met at max_subsegments {max_subsegments} (raise max_subsegments or the tolerance)"
    record = {
        **est.to_dict(),
        "tolerance": tolerance.to_dict(),
        "allowed_m": allowed,
        "met": met,
        "message": message,
        "starts": starts,
        "start_note": WARM_NOTE[opts.contact],
    }
    result = dataclasses.replace(result, details={**result.details, "error_estimate": record})
    return RefinedStatic(result=result, estimate=est, tolerance=tolerance, met=met, message=message)

"""The span drivers of :func:`vp_model.dynamics.simulation.simulate`: solve_ivp and Newmark.

A driver integrates the first-order form Eq. (58), X = [q; q-dot], X-dot = [q-dot; M_wgt^-1
V_wgt] (Eqs. (53)-(57): :class:`vp_model.dynamics.system.VPDynamics`), over one span [a, b]
between tension breakpoints and returns a :class:`Span`; :class:`RunSettings` are the
integrator settings of one :func:`~vp_model.dynamics.simulation.simulate` call.  The drivers
are registered by name in :mod:`vp_model.dynamics.integrator_registry`.

* :func:`solve_ivp_run`: a :func:`scipy.integrate.solve_ivp` method (RK45 is the analogue of
  the paper's ode45); RK45 and Radau run scipy's own step algorithm compiled around the planar
  kernel (:mod:`vp_model.kernels.ivp`) where it applies (constant tensions on the span).
* :func:`newmark_run`: the fixed-step implicit trapezoidal Newmark / generalised-alpha solver of
  :mod:`vp_model.dynamics.integrators`, its loop compiled (:mod:`vp_model.kernels.newmark`)
  where the planar kernel applies; :func:`newmark_report` is its ``details["integrator"]``.

scipy and the kernels are imported on first use: importing this module does not load them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .system import VPDynamics

__all__ = [
    "RANGES",
    "START_RULES",
    "in_range",
    "RunSettings",
    "Span",
    "solve_ivp_run",
    "newmark_run",
    "newmark_report",
]


#: The sane ranges of the integrator settings (closed intervals unless said): what
#: :class:`RunSettings` accepts, refused with :class:`~vp_model.results.InputError` otherwise.
RANGES = {
    "rtol": (1e-12, 0.1),
    # (0, 0.05]: above it fewer than ~8 steps per period of mode 1, where the small-step period
    # error h = sqrt(12 tol) / omega_1 no longer holds (vpfea dynamic --period-tol: the same range)
    "period_tol": (0.0, 0.05),
    "atol": (0.0, 1e-2),  # (0, 0.01] (1/m, 1/(m s)): the prototype's curvatures are 0.1-10 1/m
    "newton_tol": (1e-14, 1e-4),
    "rho_inf": (0.0, 1.0),
    "energy_tol": (0.0, 0.1),  # (0, 0.1]
    "step_factor": (0.0, 1.0),  # (0, 1]
}


def in_range(name: str, value, unit: str = "", open_low: bool = False) -> float:
    from ..results import InputError

    lo, hi = RANGES[name]
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    v = float(value) if ok else float("nan")
    if not (ok and np.isfinite(v) and (v > lo if open_low else v >= lo) and v <= hi):
        raise InputError(
            f"{name} must be a number in {'(' if open_low else '['}{lo:g}, {hi:g}]{unit}, got {value!r}", field=name
        )
    return v


#: Initial states: released from straight, or from the zero-actuation equilibrium (Sec. 6.1).
START_RULES = ("straight", "equilibrium")


@dataclass(frozen=True)
class RunSettings:
    """The integrator settings of one :func:`simulate` call (see its parameters), checked at
    construction (before any work): :data:`RANGES`, positive steps, booleans that are booleans;
    a setting out of range is an :class:`~vp_model.results.InputError` naming it."""

    rtol: float
    atol: float | np.ndarray
    max_step: float
    first_step: float | None
    jac: bool
    rho_inf: float
    period_tol: float
    newton_tol: float
    #: Newmark: the step of the period rule times this factor (the energy control's refinement)
    step_factor: float = 1.0
    #: Newmark: None, or the output spacing (s) the step is aligned to (a whole fraction of it)
    step_align: float | None = None

    def __post_init__(self) -> None:
        from ..results import InputError

        in_range("rtol", self.rtol)
        in_range("rho_inf", self.rho_inf)
        in_range("period_tol", self.period_tol, " (relative period error of mode 1)", open_low=True)
        in_range("newton_tol", self.newton_tol, " (relative to the largest |q-ddot|)")
        in_range("step_factor", self.step_factor, open_low=True)
        try:
            a = np.asarray(self.atol, dtype=float)
        except (TypeError, ValueError):
            a = np.array(np.nan)
        lo, hi = RANGES["atol"]
        if isinstance(self.atol, (bool, np.bool_)) or a.size == 0 or not np.all(np.isfinite(a) & (a > lo) & (a <= hi)):
            raise InputError(f"atol must be in ({lo:g}, {hi:g}] (1/m, 1/(m s)), got {self.atol!r}", field="atol")
        ms = self.max_step
        if isinstance(ms, (bool, np.bool_)) or not isinstance(ms, (int, float, np.integer, np.floating)) or not ms > 0:
            raise InputError(f"max_step must be > 0 (s; inf: no cap), got {ms!r}", field="max_step")
        fs = self.first_step
        if fs is not None and (
            isinstance(fs, (bool, np.bool_))
            or not isinstance(fs, (int, float, np.integer, np.floating))
            or not (np.isfinite(fs) and fs > 0)
        ):
            raise InputError(f"first_step must be None or a finite step > 0 (s), got {fs!r}", field="first_step")
        if not isinstance(self.jac, (bool, np.bool_)):
            raise InputError(f"jac must be True or False, got {self.jac!r}", field="jac")


@dataclass
class Span:
    """What an integrator returns for one span [a, b] between tension breakpoints."""

    #: States at the requested output times of the span (len, 2 n).
    Y: np.ndarray
    #: State at the end of the span.
    X_end: np.ndarray
    nfev: int
    njev: int
    nlu: int
    steps: int
    success: bool
    message: str
    #: Last time reached (b on success).
    t_reached: float
    #: Solver objects that report details (``details["integrator"]``).
    solvers: list = field(default_factory=list)
    #: The fixed-step solvers' own step times (s) and states (their energy balance is the scheme's,
    #: not the dense output's); None for the error-controlled solve_ivp methods.
    t_steps: np.ndarray | None = None
    Y_steps: np.ndarray | None = None


def solve_ivp_run(method: str, implicit: bool):
    """The driver of the solve_ivp ``method`` (``implicit``: it takes the Jacobian)."""

    def run(system: VPDynamics, span, X, t_eval, s: RunSettings) -> Span:
        a, b = span
        if method in ("RK45", "Radau") and getattr(system, "kernel", None) is not None:
            from ..kernels import ivp as kernels_ivp  # the same algorithm compiled with the planar kernel

            if kernels_ivp.supported(system, span, s, method):
                r = kernels_ivp.run(method, system, span, X, t_eval, s)
                return Span(r.Y, r.X_end, r.nfev, r.njev, r.nlu, r.steps, r.success, r.message, r.t_reached)
        kw = dict(rtol=s.rtol, atol=s.atol, dense_output=True, max_step=s.max_step)
        if s.first_step is not None:
            kw["first_step"] = s.first_step
        if implicit and s.jac:
            kw["jac"] = system.jac
        from scipy.integrate import solve_ivp

        sol = solve_ivp(system.rhs, span, X, method=method, **kw)
        Y = np.empty((t_eval.size, X.size))
        if sol.sol is not None and t_eval.size:
            Y[:] = sol.sol(np.clip(t_eval, a, sol.t[-1])).T
        return Span(
            Y,
            sol.y[:, -1],
            sol.nfev,
            sol.njev,
            sol.nlu,
            sol.t.size - 1,
            bool(sol.success),
            sol.message,
            float(sol.t[-1]),
        )

    return run


def newmark_run(system: VPDynamics, span, X, t_eval, s: RunSettings) -> Span:
    """The fixed-step driver: same steps as solve_ivp(method=GeneralizedAlpha), less overhead."""
    kw = dict(
        rtol=s.rtol,
        atol=s.atol,
        max_step=s.max_step,
        rho_inf=s.rho_inf,
        period_tol=s.period_tol,
        newton_tol=s.newton_tol,
        step_factor=s.step_factor,
        step_align=s.step_align,
    )
    if s.first_step is not None:
        kw["first_step"] = s.first_step
    if s.jac:
        kw["jac"] = system.jac
    from .integrators import integrate_fixed

    kw.update(getattr(system, "newmark_options", {}))  # a system's own Newton settings
    kernels_newmark = None
    if getattr(system, "kernel", None) is not None:
        from ..kernels import newmark as kernels_newmark

    if kernels_newmark is not None and kernels_newmark.supported(system, span, s):  # the same loop, compiled
        from .integrators import GeneralizedAlpha

        solver = GeneralizedAlpha(system.rhs, span[0], X, span[1], **kw)
        Y, sv, ts, ys = kernels_newmark.integrate_planar(solver, system, t_eval)
    else:
        Y, sv, ts, ys = integrate_fixed(system.rhs, span, X, t_eval, **kw)
    return Span(
        Y,
        ys[-1],
        sv.nfev,
        sv.njev,
        sv.nlu,
        ts.size - 1,
        True,
        "fixed-step generalised-alpha: reached the end of the span",
        float(span[1]),
        [sv],
        ts,
        ys,
    )


def newmark_report(solvers: list) -> dict | None:
    """``details["integrator"]`` of the Newmark solvers of all spans (``None``: no span ran)."""
    if not solvers:
        return None
    info = dict(solvers[0].info)
    info["segments"] = [
        {"t0_s": float(sv.t_start), "step_s": sv.info["step_s"], "steps": sv.nsteps_planned} for sv in solvers
    ]
    info["newton_iterations"] = int(sum(sv.newton_iterations for sv in solvers))
    info["jacobian_refreshes"] = int(sum(sv.jac_refreshes for sv in solvers))
    info["step_halvings"] = int(sum(sv.halvings for sv in solvers))
    info["inner_solve_failures"] = int(sum(getattr(sv, "inner_failures", 0) for sv in solvers))
    return info

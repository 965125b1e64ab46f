"""scipy's RK45 and Radau compiled with the planar right-hand side: error control without the
interpreter.

:func:`scipy.integrate.solve_ivp` spends, per step of the prototype's planar model, about
15-20 us of Python around each 3-5 us call of the compiled right-hand side
(:mod:`vp_model.kernels.planar`): a released robot excites its 900 Hz mode, which an explicit method
must resolve (about 14,000 RK45 steps for 2.56 s), so the bookkeeping, not the physics, set the
cost.  :func:`run` takes the same algorithms -- scipy's own ``_step_impl`` of
:class:`scipy.integrate.RK45` (Dormand-Prince 5(4), error norm, safety factor, step limits,
``min_step``) and of :class:`scipy.integrate.Radau` (Radau IIA, order 5: simplified Newton on the
transformed collocation system with a real and a complex LU, the error estimate, the
Hairer-Wanner step predictor, Jacobian reuse) with their dense outputs -- into one compiled loop
each (:func:`vp_model.kernels.rk45_loop.rk45_loop`, :func:`vp_model.kernels.radau_loop.radau_loop`) for a span with
constant tensions.  The scipy solver object is constructed as usual and gives the start:
validated tolerances, f(t0), the initial step of ``select_initial_step``, the first Jacobian and
Radau's Newton tolerance; the Butcher and transformation coefficients are read from scipy, so
there is one source of them.  The steps equal scipy's to round-off (LU pivots by modulus
instead of LAPACK's |Re| + |Im|; sums in loop order instead of BLAS's), which the tests check
(same accepted steps, states to 1e-9 relative over a short run).

Not compiled (solve_ivp as before): other methods, spans whose tensions vary, the spatial
chain, Radau without the exact Jacobian (``jac=False``: scipy's finite differences).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..newton import COMPLEX_STEP
from .planar import PlanarKernel
from .radau_loop import radau_loop
from .rk45_loop import rk45_loop

__all__ = ["METHODS", "IVPRun", "supported", "run"]

#: The solve_ivp methods that have a compiled loop here.
METHODS = ("RK45", "Radau")


@dataclass
class IVPRun:
    """What :func:`run` returns for one span (the fields of :class:`vp_model.dynamics.simulation.Span`)."""

    #: states at the requested output times (len, 2 n)
    Y: np.ndarray
    #: state at the last accepted step
    X_end: np.ndarray
    nfev: int
    njev: int
    nlu: int
    #: accepted steps
    steps: int
    success: bool
    message: str
    #: last time reached (s)
    t_reached: float


def constant_kernel_span(system, span) -> np.ndarray | None:
    """The tension vector (N) if ``system`` has the planar kernel and its tensions are constant on
    ``span`` and inside the kernel's closed form, else None (shared with the Newmark loop).
    Tensions are piecewise linear between the breakpoints that cut the spans, so the ends and the
    midpoint decide."""
    k = getattr(system, "kernel", None)
    if k is None or not isinstance(k, PlanarKernel):
        return None
    a, b = span
    T = np.asarray(system.tension(a), dtype=float)
    for t in (0.5 * (a + b), b):
        if not np.array_equal(np.asarray(system.tension(t), dtype=float), T):
            return None
    return T if k.supports(T) else None


def supported(system, span, settings, method: str) -> bool:
    """Can ``method`` run compiled on this span?  RK45: the planar kernel with constant tensions;
    Radau: also the exact (complex-step) Jacobian, ``settings.jac``."""
    if method not in METHODS or (method == "Radau" and not settings.jac):
        return False
    return constant_kernel_span(system, span) is not None


def run(method: str, system, span, X, t_eval, settings, t_steps: np.ndarray | None = None):
    """Integrate ``span`` with the compiled ``method`` loop; returns an :class:`IVPRun` with the states at
    ``t_eval`` (the dense output, as solve_ivp's ``sol``).  ``t_steps``: an array
    that receives the first accepted step ends (a diagnostic for the tests)."""
    from scipy.integrate import RK45, Radau
    from scipy.integrate._ivp import radau as _radau

    a, b = span
    k = system.kernel
    T = np.asarray(system.tension(a), dtype=float)
    kw = dict(rtol=settings.rtol, atol=settings.atol, max_step=settings.max_step)
    if settings.first_step is not None:
        kw["first_step"] = settings.first_step
    if method == "Radau":
        kw["jac"] = system.jac
    solver = (RK45 if method == "RK45" else Radau)(system.rhs, a, np.asarray(X, dtype=float), b, **kw)
    n = solver.n
    atol = np.ascontiguousarray(np.broadcast_to(np.asarray(solver.atol, dtype=float), (n,)))
    te = np.clip(np.ascontiguousarray(t_eval, dtype=float), a, b)
    Y = np.full((te.size, n), np.nan)
    state = np.empty(2 + n)
    if t_steps is None:
        t_steps = np.empty(0)
    y0 = np.ascontiguousarray(solver.y, dtype=float)
    f0 = np.ascontiguousarray(solver.f, dtype=float)
    if method == "RK45":
        counters = np.zeros(4)
        status = rk45_loop(
            y0,
            f0,
            float(a),
            float(b),
            float(solver.h_abs),
            float(solver.max_step),
            float(solver.rtol),
            atol,
            RK45.A,
            RK45.B,
            RK45.C,
            RK45.E,
            RK45.P,
            te,
            Y,
            T,
            k.args,
            counters,
            state,
            t_steps,
        )
        nfev = solver.nfev + int(counters[0])
        njev = nlu = 0
        steps = int(counters[1])
    else:
        counters = np.zeros(6)
        status = radau_loop(
            y0,
            f0,
            np.ascontiguousarray(solver.J, dtype=float),
            float(a),
            float(b),
            float(solver.h_abs),
            float(solver.max_step),
            float(solver.rtol),
            atol,
            float(solver.newton_tol),
            _radau.C,
            _radau.E,
            _radau.T,
            _radau.TI,
            _radau.P,
            float(_radau.MU_REAL),
            complex(_radau.MU_COMPLEX),
            te,
            Y,
            T,
            k.args,
            COMPLEX_STEP,
            counters,
            state,
            t_steps,
        )
        nfev = solver.nfev + int(counters[0])
        njev = solver.njev + int(counters[1])
        nlu = solver.nlu + int(counters[2])
        steps = int(counters[3])
    if hasattr(system, "stats"):
        system.stats["rhs_calls"] += nfev - solver.nfev
        system.stats["rhs_lanes"] += nfev - solver.nfev
    t_reached = float(state[0])
    success = status == 0
    message = (
        "The solver successfully reached the end of the integration interval."
        if success
        else f"Required step size is less than spacing between numbers (compiled {method}: t = {t_reached:.6g} s)."
    )
    return IVPRun(Y, state[2:].copy(), nfev, njev, nlu, steps, success, message, t_reached if not success else float(b))

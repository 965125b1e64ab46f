"""The fixed-step generalised-alpha (Newmark) loop compiled with the planar right-hand side.

:func:`vp_model.dynamics.integrators.integrate_fixed` steps :class:`~vp_model.dynamics.integrators.GeneralizedAlpha`
in Python: per Newton iteration a call into the compiled right-hand side (a few microseconds)
and about as much again in interpreter overhead, per step the bookkeeping of ``_step_impl``.
:func:`integrate_planar` runs the same algorithm -- the same step grid, predictor, modified
Newton with its convergence rule, Jacobian refresh rule, step halving and resumption -- in one
compiled loop (:func:`vp_model.kernels.newmark_loop.newmark_loop`) around the planar right-hand side and
complex-step Jacobian, for a span whose tensions are constant.  The solver object is constructed as usual
(initial acceleration, Jacobian, step rule and :attr:`~GeneralizedAlpha.info`), the loop starts
from its state and writes its counters back, so reports are unchanged.  The iteration matrix
is factored by an LU with partial pivoting in the loop (LAPACK's getrf in the Python path):
the answers agree to round-off amplified by the Newton tolerance (the tests hold them to
1e-9 m), not bit for bit.
"""

from __future__ import annotations

import numpy as np

from ..newton import COMPLEX_STEP
from .newmark_loop import newmark_loop

__all__ = ["integrate_planar", "supported"]


def supported(system, span, settings) -> bool:
    """Can the span run in the compiled loop?  The planar kernel supports the (constant) tensions,
    the exact Jacobian is used and the scheme is the plain one (no solver subclass)."""
    from .ivp import constant_kernel_span

    return bool(settings.jac) and constant_kernel_span(system, span) is not None


def integrate_planar(solver, system, t_eval):
    """Run ``solver`` (a freshly constructed :class:`GeneralizedAlpha` on ``system.rhs``) to its
    end in the compiled loop; returns (Y at ``t_eval``, solver, step times, states) as
    :func:`vp_model.dynamics.integrators.integrate_fixed`."""
    from ..dynamics.integrators import NewtonConvergenceError, hermite_quintic

    k = system.kernel
    T = np.asarray(system.tension(solver.t), dtype=float)
    # step-end buffers: a guess first; the loop copies its inputs, so a full buffer (-3: more halved
    # steps than guessed, as in a stick-slip run) is run again with twice the rows, up to the most
    # the halving rule can take (every planned step cut 2^max_halvings times)
    n_max = min(solver.nsteps_planned * (solver.max_halvings + 2) + 2, 64 * solver.nsteps_planned + 2)
    n_cap = solver.nsteps_planned * 2 ** min(solver.max_halvings, 16) + 2
    n2 = solver.n
    a_prev = solver._a_prev if solver._a_prev is not None else solver.a
    h_prev = solver._h_prev if solver._a_prev is not None else 0.0
    while True:
        ts, Ys, As = np.empty(n_max), np.empty((n_max, n2)), np.empty((n_max, solver.nq))
        counters, fail = np.zeros(7), np.zeros(4)
        cnt = _loop(solver, k, T, a_prev, h_prev, ts, Ys, As, counters, fail)
        if cnt != -3 or n_max >= n_cap:
            break
        n_max = min(2 * n_max, n_cap)
    solver.newton_iterations += int(counters[0])
    solver.jac_refreshes += int(counters[1])
    solver.halvings += int(counters[2])
    solver.nfev += int(counters[3])
    solver.njev += int(counters[4])
    solver.nlu += int(counters[5])
    if cnt < 0:
        if cnt == -1:
            raise NewtonConvergenceError(
                f"GeneralizedAlpha: Newton did not converge at t = {fail[0]:.6g} s after {int(fail[1])} iterations "
                f"with a fresh Jacobian and the step halved {solver.max_halvings} times (contraction rate "
                f"{fail[2]:.3g}, residual max|r| = {fail[3]:.3e} in units of q-ddot); reduce the step "
                "(first_step / max_step) or add dissipation (rho_inf < 1)",
                float(fail[0]),
                int(fail[1]),
                float(fail[3]),
            )
        why = "singular iteration matrix" if cnt == -2 else f"step buffer full ({n_max} step ends)"
        raise NewtonConvergenceError(
            f"GeneralizedAlpha (compiled loop): {why} at t = {fail[0]:.6g} s", float(fail[0]), 0, np.inf
        )
    solver.a_scale = float(counters[6])
    Tt, Y, A = ts[:cnt], Ys[:cnt], As[:cnt]
    solver.t, solver.y, solver.a = float(Tt[-1]), Y[-1].copy(), A[-1].copy()
    solver.status = "finished"
    if Tt.size < 2:
        return np.broadcast_to(Y[0], (np.size(t_eval), n2)).copy(), solver, Tt, Y
    return hermite_quintic(Tt, Y, A, t_eval), solver, Tt, Y


def _loop(solver, k, T, a_prev, h_prev, ts, Ys, As, counters, fail) -> int:
    """One run of :func:`newmark_loop` from the solver's state into the given buffers."""
    return newmark_loop(
        np.ascontiguousarray(solver.y, dtype=float),
        solver.a.copy(),
        solver.ah.copy(),
        np.array(a_prev, dtype=float),
        float(h_prev),
        np.ascontiguousarray(solver._J, dtype=float),
        float(solver.t),
        float(solver.t_bound),
        float(solver.h),
        int(solver.nsteps_planned),
        solver.am,
        solver.af,
        solver.gamma,
        solver.beta,
        solver.newton_tol,
        int(solver.max_newton),
        int(solver.max_halvings),
        int(solver.refresh_iterations),
        float(solver.a_scale),
        T,
        k.args,
        COMPLEX_STEP,
        ts,
        Ys,
        As,
        counters,
        fail,
    )

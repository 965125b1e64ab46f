"""Structure-preserving implicit integrators for M(q) q-ddot = V(q, q-dot), as solve_ivp solvers.

:class:`GeneralizedAlpha` integrates a second-order system given in the first-order form of
Eq. (58), y = [q; q-dot], y-dot = f(t, y) = [q-dot; a(t, q, q-dot)] with a = M^-1 V, with
the generalised-alpha method in the form of Arnold & Bruls (2007, Multibody Syst. Dyn. 18),
which for ``rho_inf = 1`` is Newmark's average-acceleration (trapezoidal) rule.  It is an
:class:`scipy.integrate.OdeSolver`, so ``solve_ivp(fun, span, y0, method=GeneralizedAlpha,
jac=..., rho_inf=..., period_tol=...)`` treats it like RK45 or Radau.

The scheme
----------
With the true acceleration a_n (the equation holds at every step end, a_{n+1} = a(t_{n+1},
q_{n+1}, v_{n+1})) and the pseudo-acceleration ah_n::

    (1 - alpha_m) ah_{n+1} + alpha_m ah_n = (1 - alpha_f) a_{n+1} + alpha_f a_n
    q_{n+1} = q_n + h v_n + h^2 (1/2 - beta) ah_n + h^2 beta ah_{n+1}
    v_{n+1} = v_n + h (1 - gamma) ah_n + h gamma ah_{n+1}

alpha_m = (2 rho - 1)/(rho + 1), alpha_f = rho/(rho + 1), gamma = 1/2 + alpha_f - alpha_m,
beta = (gamma + 1/2)^2 / 4: second order, unconditionally stable for linear systems, spectral
radius ``rho_inf`` at h omega -> infinity.  ``rho_inf = 1``: alpha_m = alpha_f = 1/2, ah = a,
gamma = 1/2, beta = 1/4, the trapezoidal rule: no numerical dissipation, the energy of a
linear undamped system is conserved exactly and that of a nonlinear one to O(h^2) without
drift (the tests fit the order).

Newton: the unknown is a_{n+1}; the residual r(a) = a - a(t_{n+1}, q(a), v(a)) has Jacobian
I - c (beta h^2 A_q + gamma h A_v), c = (1 - alpha_f)/(1 - alpha_m), with A_q = da/dq, A_v =
da/dv the lower blocks of the first-order Jacobian (``jac``: the dynamic model's exact
complex-step Jacobian).  Modified Newton: the LU of that matrix is kept over iterations and
steps and refreshed only when the contraction rate degrades; convergence is tested on the
estimated remaining error theta/(1 - theta) |delta a| (Hairer & Wanner's rule).  A step whose
Newton iteration fails with a fresh Jacobian raises :class:`NewtonConvergenceError` (time,
iterations, residual): never a silently wrong step.

Step size: fixed, chosen from the lowest mode
---------------------------------------------
The trapezoidal rule maps a mode omega to the discrete frequency Omega = (2/h) arctan(omega h /
2): its period is elongated by (omega h)^2/12 to leading order, and no mode is unstable.  h is
chosen so that the *lowest* mode's period error is ``period_tol`` (default 1e-3):
h = sqrt(12 period_tol) / omega_1, omega_1^2 the smallest positive eigenvalue of -A_q at the
initial state; the span is then cut into equal steps.  Modes with omega h >~ 1 are not
resolved but aliased to lower frequencies with their amplitude (and energy) kept: the
trade-off against an error-controlled method, which must resolve them all (the VP model of
the prototype has modes up to ~900 Hz).  ``first_step`` overrides h; ``max_step`` caps it;
``step_factor`` / ``step_align`` scale it and align it to the output spacing (the energy control
of :func:`~vp_model.dynamics.simulation.simulate`: a tension step needs ~1/6 of the rule's h).
:attr:`GeneralizedAlpha.info` reports h, omega_1, the period error of every linearised mode
and its aliased frequency.

Failure handling: a step whose Newton iteration does not converge with a fresh Jacobian is
halved (up to ``max_halvings`` times; the grid step is resumed one level per completed grid
step); the tension step with friction needs this at t = 0+ (the friction law's saturation
band makes V_wgt non-smooth in q-dot).  Beyond that :class:`NewtonConvergenceError` is raised.

Dense output: the quintic Hermite interpolant of q through (q, v, a) at both ends of a step
(v its derivative), one order above the method.  Note that energies evaluated *between* step
points see the interpolant of the aliased high modes, not the scheme: the scheme's energy
error at the step points is O(h^2) and small, the interpolated samples' larger (the tests
fit the order).

This module holds the solver (:class:`GeneralizedAlpha`, its Jacobian, Newton iteration and
step halving) and its fixed-step driver (:func:`integrate_fixed`); the scheme's constants,
step rule and dense output, which both use, are in :mod:`vp_model.dynamics.newmark_scheme`
(importable from here).

Accuracy and speed against tight references (DOP853 / Radau at rtol 1e-8) and the solve_ivp
methods, for the prototype's zero-actuation and rod 1-1 cases: ``python -m validation.bench
dynamics`` prints them (mean, peak-to-peak, FFT peak and pointwise errors of tip x).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import OdeSolver
from scipy.linalg.lapack import dgetrf as _dgetrf
from scipy.linalg.lapack import dgetrs as _dgetrs

from ..results import ConvergenceError
from .newmark_scheme import (
    HermiteQuintic,
    NewtonConvergenceError,
    alpha_parameters,
    hermite_quintic,
    newton_verdict,
    period_error,
    step_for_period_error,
    trapezoidal_frequency,
)

__all__ = [
    "GeneralizedAlpha",
    "NewtonConvergenceError",
    "alpha_parameters",
    "trapezoidal_frequency",
    "step_for_period_error",
    "period_error",
    "hermite_quintic",
    "integrate_fixed",
]


class GeneralizedAlpha(OdeSolver):
    """Generalised-alpha / Newmark fixed-step solver for y = [q; q-dot] (see the module text).

    Options (beyond OdeSolver's): ``rho_inf`` (1: trapezoidal Newmark, energy-conserving;
    < 1: high-frequency dissipation), ``period_tol`` (period error of the lowest mode that
    fixes h), ``newton_tol`` (on the estimated remaining Newton error of a, relative to the
    largest |a| met and at least omega_1^2 max|q0|, the acceleration of a mode-1 swing as large as
    the start's deformation), ``max_newton`` (iterations per attempt), ``max_halvings`` (how often a
    step whose Newton iteration fails with a fresh Jacobian is halved before
    :class:`NewtonConvergenceError` is raised; the grid step is resumed, one level per completed
    grid step, afterwards), ``refresh_iterations`` (the Jacobian is refreshed after a step that
    needed more Newton iterations than this; a system whose Jacobian costs several right-hand
    sides, such as the coupled contact's, sets it higher), ``monitor`` (a list the solver
    appends itself to, for its :attr:`info` and counters after solve_ivp returns), ``step_factor``
    (the rule's step times this, in (0, 1]: :func:`~vp_model.dynamics.simulation.simulate`'s
    energy control; not applied to a given ``first_step``), ``step_align`` (None, or the output
    spacing (s): the step is then the largest step_align / m, m integer, not above the rule's, so
    that output samples a whole number of spacings from the span's start are step points).  ``rtol``/``atol`` do not set
    the step (it is fixed); they are accepted for solve_ivp compatibility.
    """

    def __init__(
        self,
        fun,
        t0,
        y0,
        t_bound,
        max_step=np.inf,
        rtol=1e-3,
        atol=1e-6,
        jac=None,
        vectorized=False,
        first_step=None,
        rho_inf: float = 1.0,
        period_tol: float = 1e-3,
        newton_tol: float = 1e-8,
        max_newton: int = 8,
        max_halvings: int = 10,
        monitor: list | None = None,
        refresh_iterations: int = 4,
        step_factor: float = 1.0,
        step_align: float | None = None,
        **extraneous,
    ):
        if extraneous:
            import warnings

            warnings.warn(f"GeneralizedAlpha: options not used: {', '.join(extraneous)}", stacklevel=2)
        super().__init__(fun, t0, y0, t_bound, vectorized, support_complex=False)
        self.t_start = t0
        if monitor is not None:
            monitor.append(self)
        if self.n % 2:
            raise ValueError("GeneralizedAlpha needs y = [q; q-dot] with an even number of states")
        if not (period_tol > 0):
            raise ValueError(f"period_tol must be > 0, got {period_tol!r}")
        if not (0 < step_factor <= 1):
            raise ValueError(f"step_factor must be in (0, 1], got {step_factor!r}")
        if not (newton_tol > 0):
            raise ValueError(f"newton_tol must be > 0, got {newton_tol!r}")
        if not (isinstance(max_newton, (int, np.integer)) and max_newton >= 2):
            raise ValueError(f"max_newton must be an integer >= 2, got {max_newton!r}")
        if not (isinstance(refresh_iterations, (int, np.integer)) and refresh_iterations >= 1):
            raise ValueError(f"refresh_iterations must be an integer >= 1, got {refresh_iterations!r}")
        self.nq = nq = self.n // 2
        self.rho_inf = float(rho_inf)
        self.am, self.af, self.gamma, self.beta = alpha_parameters(self.rho_inf)
        self.newton_tol = float(newton_tol)
        self.max_newton = int(max_newton)
        self._jac_user = jac
        f0 = self.fun(self.t, self.y)
        if not np.allclose(f0[:nq], self.y[nq:], rtol=1e-12, atol=0):
            raise ValueError(
                "GeneralizedAlpha integrates second-order systems: fun(t, y)[:n] must equal "
                "y[n:] (y = [q; q-dot], Eq. (58))"
            )
        self.a = f0[nq:].copy()
        self.ah = self.a.copy()
        J = self._jacobian(self.t, self.y, f0)
        span = abs(t_bound - t0)
        # lowest mode of the linearisation at the start: omega^2 = eigenvalues of -A_q
        lam = np.linalg.eigvals(-J[nq:, :nq])
        w2 = np.sort(np.real(lam[(np.real(lam) > 0) & (np.abs(np.imag(lam)) <= 1e-6 * np.abs(lam))]))
        omegas = np.sqrt(w2)
        # the Newton tolerance's scale: the largest |a| met, at least omega_1^2 max|q0| (a mode-1
        # swing as large as the start's deformation): at rest (the static equilibrium) |a0| is
        # round-off and 1e-8 of it unreachable (0.03 s: 399 steps, 134 halvings for 150 planned)
        a_floor = float(w2[0] * np.max(np.abs(self.y[:nq]))) if w2.size and nq else 0.0
        self.a_scale = max(float(np.max(np.abs(self.a))), a_floor, 1e-300)
        if first_step is not None:
            if not (first_step > 0):
                raise ValueError(f"first_step must be > 0, got {first_step!r}")
            h = float(first_step)
            rule = "given (first_step)"
        elif omegas.size:
            h = step_for_period_error(omegas[0], period_tol)
            rule = f"period error {period_tol:g} of the lowest mode"
        elif np.isfinite(max_step):
            h = float(max_step)
            rule = "max_step (no oscillatory mode at the start)"
        else:
            raise ValueError(
                "GeneralizedAlpha: no oscillatory mode at the initial state to size the step; "
                "give first_step or max_step"
            )
        h_rule = h
        if first_step is None and step_factor != 1:  # the energy control's refinement (simulate)
            h *= float(step_factor)
            rule += f", x {step_factor:.4g} (refined until the energy balance closes)"
        if first_step is None and step_align is not None:  # every output sample a step point
            if not (step_align > 0):
                raise ValueError(f"step_align must be > 0 (s), got {step_align!r}")
            m = max(1, int(np.ceil(step_align / h * (1 - 1e-12))))
            h = float(step_align) / m
            rule += f", aligned to the output spacing {step_align:g} s / {m}"
        h = min(h, float(max_step))
        if span > 0:
            nsteps = max(1, int(np.ceil(span / h * (1 - 1e-12))))
            h = span / nsteps
        else:
            nsteps = 0
        self.h = h
        self.h_abs = h
        self.nsteps_planned = nsteps
        self._k = 0
        self.info = {
            "scheme": "trapezoidal Newmark (average acceleration)"
            if self.rho_inf == 1
            else f"generalised-alpha (Arnold-Bruls), rho_inf {self.rho_inf:g}",
            "rho_inf": self.rho_inf,
            "alpha_m": self.am,
            "alpha_f": self.af,
            "gamma": self.gamma,
            "beta": self.beta,
            "step_s": h,
            "step_rule": rule,
            "step_factor": float(step_factor) if first_step is None else 1.0,
            "rule_step_s": float(h_rule),
            "steps_planned": nsteps,
            "modes_hz": omegas / (2 * np.pi),
            "modes_aliased_hz": trapezoidal_frequency(omegas, h) / (2 * np.pi),
            "period_error": period_error(omegas, h),
            "newton_tol": self.newton_tol,
            "newton_scale_floor": a_floor,
            "max_newton": int(max_newton),  # iterations per attempt
            "refresh_iterations": int(refresh_iterations),
        }
        self._lu = None
        self._J = J
        self._J_fresh = True
        self.newton_iterations = 0
        self.jac_refreshes = 0
        self._a_prev = None
        self._h_prev = h
        self._lu_h = None
        self._level = 0
        self.halvings = 0
        self.refresh_iterations = int(refresh_iterations)  # refresh J after a step needing more iterations
        self.max_halvings = int(max_halvings)
        #: attempts whose right-hand side raised ConvergenceError (an inner solve), and the last message
        self.inner_failures = 0
        self.last_inner_failure = None

    # --- Jacobian ------------------------------------------------------------------------------
    def _jacobian(self, t, y, f=None):
        self.njev += 1
        jac = self._jac_user
        if callable(jac):
            return np.asarray(jac(t, y), dtype=float)
        if jac is not None:
            return np.asarray(jac, dtype=float)
        # forward differences on the acceleration rows
        if f is None:
            f = self.fun(t, y)
        n = self.n
        J = np.zeros((n, n))
        J[: self.nq, self.nq :] = np.eye(self.nq)
        for k in range(n):
            dy = 1.49e-8 * max(1.0, abs(y[k]))
            yk = y.copy()
            yk[k] += dy
            J[:, k] = (self.fun(t, yk) - f) / dy
        return J

    def _factor(self, h):
        nq, c = self.nq, (1 - self.af) / (1 - self.am)
        J = self._J
        G = np.eye(nq) - c * (self.beta * h * h * J[nq:, :nq] + self.gamma * h * J[nq:, nq:])
        lu, piv, info = _dgetrf(G)
        if info != 0:
            raise NewtonConvergenceError(
                f"GeneralizedAlpha: singular iteration matrix at t = {self.t:.6g} s (LAPACK getrf info {info})",
                self.t,
                0,
                np.inf,
            )
        self._lu = (lu, piv)
        self._lu_h = h
        self.nlu += 1

    # --- one step -------------------------------------------------------------------------------
    def _step_impl(self):
        t, y = self.t, self.y
        H = self.h
        last = self._k >= self.nsteps_planned - 1
        t_target = self.t_bound if last else self.t_start + (self._k + 1) * H
        while True:
            hs = H / 2**self._level
            t_new = t + hs
            if t_new >= t_target - 1e-9 * hs:
                t_new = t_target
            h = t_new - t
            ok, it, rate, res, out = self._attempt(t, y, h, t_new)
            if ok:
                break
            if self._level >= self.max_halvings:
                raise NewtonConvergenceError(
                    f"GeneralizedAlpha: Newton did not converge at t = {t_new:.6g} s after {it} iterations "
                    f"with a fresh Jacobian and the step halved {self._level} times to h = {h:.4g} s "
                    f"(contraction rate {rate:.3g}, residual max|r| = {res:.3e} in units of q-ddot, tolerance "
                    f"{self.newton_tol:g} x {self.a_scale:.3e}); reduce the step (first_step / max_step) or add "
                    f"dissipation (rho_inf < 1)"
                    + (
                        f"; the right-hand side's inner solve failed {self.inner_failures} times, last: "
                        f"{self.last_inner_failure}"
                        if self.inner_failures
                        else ""
                    ),
                    t_new,
                    it,
                    res,
                )
            self._level += 1
            self.halvings += 1
        a_new, ahn, y_new = out
        self._dense = (t, y.copy(), self.a.copy(), t_new, y_new, a_new.copy())
        self._a_prev, self._h_prev = self.a, h
        self.a, self.ah = a_new, ahn
        self.a_scale = max(self.a_scale, float(np.max(np.abs(a_new))))
        self.t_old, self.t, self.y = t, t_new, y_new
        if t_new == t_target:
            self._k += 1
            self._level = max(self._level - 1, 0)
        # keep the factorisation while Newton contracts fast; refresh J after a slow step
        self._J_fresh = False
        if it > self.refresh_iterations:
            self._refresh(t_new, y_new)
        return True, None

    def _refresh(self, t, y):
        self._J = self._jacobian(t, y)
        self._J_fresh = True
        self._lu = None
        self.jac_refreshes += 1

    def _attempt(self, t, y, h, t_new):
        """One step of size h from (t, y): (ok, iterations, rate, residual, (a, ah, y) at t_new)."""
        nq = self.nq
        q, v, a, ah = y[:nq], y[nq:], self.a, self.ah
        am, af, g, b = self.am, self.af, self.gamma, self.beta
        c = (1 - af) / (1 - am)
        # the parts of q_{n+1}, v_{n+1} independent of a_{n+1}
        ah_base = (af * a - am * ah) / (1 - am)
        q_base = q + h * v + h * h * ((0.5 - b) * ah + b * ah_base)
        v_base = v + h * ((1 - g) * ah + g * ah_base)
        a_pred = self._predict(a, h)
        for _attempt in range(2):
            if self._lu is None or abs(h - self._lu_h) > 1e-3 * h:
                self._factor(h)  # (round-off changes of h keep the factorisation: modified Newton)
            a_new = a_pred.copy()
            try:
                ok, it, rate, res = self._newton(t_new, a_new, q_base, v_base, c * b * h * h, c * g * h)
            except NewtonConvergenceError:
                raise
            except ConvergenceError as exc:  # an inner solve of the right-hand side failed (the
                self.inner_failures += 1  # coupled contact's rods): a failed attempt, so the
                self.last_inner_failure = str(exc)  # step is halved like any other
                ok, it, rate, res = False, 0, np.inf, np.inf
            self.newton_iterations += it
            if ok or self._J_fresh:
                break
            self._refresh(t, y)  # stale Jacobian: refresh at the start of the step and retry
        if not ok:
            return False, it, rate, res, None
        ahn = ah_base + c * a_new
        y_new = np.concatenate([q_base + (c * b * h * h) * a_new, v_base + (c * g * h) * a_new])
        return True, it, rate, res, (a_new, ahn, y_new)

    def _predict(self, a, h):
        """Start of the Newton iteration on a_{n+1}: a_{n-1}, the acceleration two step ends back.

        The trapezoidal rule maps a mode with omega h >> 1 to Omega h -> pi (see the module
        docstring): its acceleration changes sign every step, so a_{n+1} ~ a_{n-1} for the
        unresolved high modes that a step load (the paper's tension steps) excites, while linear
        extrapolation 2 a_n - a_{n-1} triples their error.  Measured on the 0.5 s rod 1-1 10 N run
        (trapezoidal, mu = 0): 1965 Newton iterations and 19 step halvings with this predictor
        against 3882 and 186 with linear extrapolation (paper contact), 1184 / 0 against 1984 / 73
        (coupled contact); with friction (mu 0.22) 2661 / 26 against 2349 / 29.  Fewer halvings
        also keep the answer on the planned step grid."""
        return a if self._a_prev is None else self._a_prev

    def _newton(self, t_new, a_new, q_base, v_base, kq, kv):
        """Modified Newton on a_{n+1} in place; (converged, iterations, rate, max|residual|)."""
        nq = self.nq
        tol = self.newton_tol * self.a_scale
        y = np.empty(self.n)
        rate, dn_old, res = 0.0, None, np.inf
        for it in range(1, self.max_newton + 1):
            y[:nq] = q_base + kq * a_new
            y[nq:] = v_base + kv * a_new
            f = self.fun(t_new, y)
            r = a_new - f[nq:]
            res = float(np.max(np.abs(r)))
            if not np.isfinite(res):
                return False, it, np.inf, res
            da, _ = _dgetrs(self._lu[0], self._lu[1], r)
            a_new -= da
            dn = float(np.max(np.abs(da)))
            done, ok, rate = newton_verdict(dn, dn_old, tol, rate)
            if done:
                return ok, it, rate, res
            dn_old = dn
        return False, self.max_newton, rate, res

    def _dense_output_impl(self):
        t, y, a, t_new, y_new, a_new = self._dense
        return HermiteQuintic(t, t_new, y, a, y_new, a_new)


def integrate_fixed(fun, t_span, y0, t_eval, **options):
    """Drive :class:`GeneralizedAlpha` over ``t_span`` without solve_ivp's per-step overhead.

    Returns (Y at ``t_eval`` (len, 2 n), the solver, step times (N+1,), states (N+1, 2 n)).
    Same steps and answers as ``solve_ivp(fun, t_span, y0, method=GeneralizedAlpha,
    dense_output=True)`` (the tests check it); only the bookkeeping is cheaper (``solver_class``: a subclass).
    """
    solver = (options.pop("solver_class", None) or GeneralizedAlpha)(fun, t_span[0], y0, t_span[1], **options)
    ts, ys, acc = [solver.t], [solver.y.copy()], [solver.a.copy()]
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            raise NewtonConvergenceError(f"GeneralizedAlpha failed: {msg}", solver.t, 0, np.inf)
        ts.append(solver.t)
        ys.append(solver.y)
        acc.append(solver.a)
    T, Y, A = np.array(ts), np.array(ys), np.array(acc)
    if T.size < 2:
        return np.broadcast_to(Y[0], (np.size(t_eval), Y.shape[1])).copy(), solver, T, Y
    return hermite_quintic(T, Y, A, t_eval), solver, T, Y

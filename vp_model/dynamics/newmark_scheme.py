"""The generalised-alpha / Newmark scheme's rules: its constants, its step rule, its dense output.

What :class:`vp_model.dynamics.integrators.GeneralizedAlpha` (the solver) and
:func:`~vp_model.dynamics.integrators.integrate_fixed` (its fixed-step driver) share, for
M(q) q-ddot = V(q, q-dot) in the first-order form of Eq. (58) (see the text of
:mod:`vp_model.dynamics.integrators` for the scheme):

* :func:`alpha_parameters`: (alpha_m, alpha_f, gamma, beta) of the Arnold & Bruls (2007)
  form for the spectral radius ``rho_inf`` (1: the trapezoidal rule, Newmark's average
  acceleration);
* the step rule: the trapezoidal rule's discrete frequency Omega = (2/h) arctan(omega h / 2)
  (:func:`trapezoidal_frequency`), its period elongation (:func:`period_error`) and the step
  h that gives the lowest mode omega_1 (rad/s) the period error ``period_tol``
  (:func:`step_for_period_error`);
* the dense output: the quintic Hermite interpolant of q through (q, v, a) at both ends of a
  step, one step (:class:`HermiteQuintic`, scipy's DenseOutput) or vectorised over all
  output times (:func:`hermite_quintic`), with one set of coefficients
  (:func:`quintic_coefficients`);
* :class:`NewtonConvergenceError`, raised when a step's Newton iteration fails.

All are importable from :mod:`vp_model.dynamics.integrators`; SI units (s, rad/s).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import DenseOutput

from ..results import ConvergenceError

__all__ = [
    "STEP_BUDGET",
    "newton_verdict",
    "HermiteQuintic",
    "NewtonConvergenceError",
    "alpha_parameters",
    "hermite_quintic",
    "period_error",
    "quintic_coefficients",
    "step_for_period_error",
    "trapezoidal_frequency",
]

#: (max_newton, refresh_iterations): Newton iterations per attempt and the refresh threshold the
#: VP's Newmark steps take where their measurements chose them over GeneralizedAlpha's 8 / 4 (a
#: refresh costs tens of iterations there): the planar paper contact
#: (:attr:`vp_model.dynamics.system.VPDynamics.newmark_options`) and the coupled contact's
#: frictionless monolithic steps, planar and spatial (:mod:`vp_model.coupled.newmark`,
#: :mod:`vp_model.coupled.newmark_spatial`; their docs give the measurements)
STEP_BUDGET = (16, 12)


class NewtonConvergenceError(ConvergenceError):
    """The implicit step's Newton iteration did not converge (time, iterations, residual)."""

    def __init__(self, message: str, t: float, iterations: int, residual: float):
        super().__init__(message, iterations, residual)
        self.t = t


def alpha_parameters(rho_inf: float) -> tuple[float, float, float, float]:
    """(alpha_m, alpha_f, gamma, beta) of the generalised-alpha method for ``rho_inf`` in [0, 1]."""
    if not (0.0 <= rho_inf <= 1.0):
        raise ValueError(f"rho_inf must be in [0, 1], got {rho_inf!r}")
    am = (2 * rho_inf - 1) / (rho_inf + 1)
    af = rho_inf / (rho_inf + 1)
    g = 0.5 + af - am
    b = 0.25 * (g + 0.5) ** 2
    return am, af, g, b


def trapezoidal_frequency(omega, h: float):
    """Discrete angular frequency Omega = (2/h) arctan(omega h / 2) of the trapezoidal rule."""
    return 2.0 / h * np.arctan(0.5 * np.asarray(omega) * h)


def period_error(omega, h: float):
    """Relative period elongation T_h/T - 1 = omega / Omega - 1 of the trapezoidal rule."""
    omega = np.asarray(omega, dtype=float)
    return omega / trapezoidal_frequency(omega, h) - 1.0


def step_for_period_error(omega1: float, period_tol: float) -> float:
    """h with the trapezoidal rule's period error of mode omega1 equal to ``period_tol`` (exact)."""
    # omega/Omega = 1 + e  <=>  arctan(omega h/2) = omega h / (2 (1 + e))
    from scipy.optimize import brentq

    x0 = np.sqrt(12 * period_tol)  # leading-order answer omega h
    fun = lambda x: x / (2 * np.arctan(x / 2)) - 1 - period_tol  # noqa: E731
    x = brentq(fun, 0.5 * x0, 2 * x0) if fun(2 * x0) > 0 else x0
    return x / omega1


def quintic_coefficients(q0, v0, a0, q1, v1, a1, h):
    """(d0, dd0, c3, c4, c5): q(s) = q0 + d0 s + dd0 s^2 / 2 + c3 s^3 + c4 s^4 + c5 s^5 on s in
    [0, 1] (t = t0 + s h) through q, v, a at both ends (derivatives in s carry h, h^2)."""
    d0, dd0, d1, dd1 = h * v0, h * h * a0, h * v1, h * h * a1
    dq = q1 - q0
    c3 = 10 * dq - 6 * d0 - 4 * d1 - 1.5 * dd0 + 0.5 * dd1
    c4 = -15 * dq + 8 * d0 + 7 * d1 + 1.5 * dd0 - dd1
    c5 = 6 * dq - 3 * d0 - 3 * d1 - 0.5 * dd0 + 0.5 * dd1
    return d0, dd0, c3, c4, c5


class HermiteQuintic(DenseOutput):
    """q(t) quintic Hermite through (q, v, a) at both ends; v(t) its derivative."""

    def __init__(self, t_old, t, y_old, a_old, y_new, a_new):
        super().__init__(t_old, t)
        n = y_old.size // 2
        self.n = n
        self.h = h = t - t_old
        q0, v0, q1, v1 = y_old[:n], y_old[n:], y_new[:n], y_new[n:]
        d0, dd0, c3, c4, c5 = quintic_coefficients(q0, v0, a_old, q1, v1, a_new, h)
        self.c = np.array([q0, d0, 0.5 * dd0, c3, c4, c5])  # (6, n)

    def _call_impl(self, t):
        s = (np.atleast_1d(t) - self.t_old) / self.h
        P = s[None, :] ** np.arange(6)[:, None]  # (6, m)
        dP = np.arange(6)[:, None] * np.vstack([np.zeros_like(s), s[None, :] ** np.arange(5)[:, None]])
        q = self.c.T @ P
        v = (self.c.T @ dP) / self.h
        y = np.vstack([q, v])
        return y[:, 0] if np.ndim(t) == 0 else y


def hermite_quintic(t_steps, Y, A, t_eval):
    """Evaluate the step-wise quintic Hermite interpolant (q through q, v, a; v its derivative).

    ``t_steps`` (N+1,), ``Y`` (N+1, 2 n) = [q, v], ``A`` (N+1, n) accelerations; returns
    (len(t_eval), 2 n).  The same interpolant as :class:`HermiteQuintic` (the solver's dense
    output), vectorised over all output times.
    """
    t_steps = np.asarray(t_steps, dtype=float)
    t_eval = np.asarray(t_eval, dtype=float)
    n = A.shape[1]
    k = np.clip(np.searchsorted(t_steps, t_eval, side="right") - 1, 0, t_steps.size - 2)
    h = (t_steps[k + 1] - t_steps[k])[:, None]
    s = (t_eval[:, None] - t_steps[k][:, None]) / h
    q0, v0, q1, v1 = Y[k, :n], Y[k, n:], Y[k + 1, :n], Y[k + 1, n:]
    d0, dd0, c3, c4, c5 = quintic_coefficients(q0, v0, A[k], q1, v1, A[k + 1], h)
    q = q0 + s * (d0 + s * (0.5 * dd0 + s * (c3 + s * (c4 + s * c5))))
    v = (d0 + s * (dd0 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h
    return np.hstack([q, v])


def newton_verdict(dn: float, dn_old, tol: float, rate: float):
    """The modified Newton's verdict after a correction of max-norm ``dn`` that followed one of
    ``dn_old`` (None at the first): (done, converged, contraction rate).  Converged when the
    estimated remaining error rate / (1 - rate) dn is within ``tol`` (at the first correction:
    dn <= 1e-3 tol), failed when the rate reaches 1 (the loops of
    :class:`~vp_model.dynamics.integrators.GeneralizedAlpha` and the coupled monolithic step)."""
    if dn_old is not None:
        rate = dn / dn_old if dn_old > 0 else 0.0
        if rate >= 1:
            return True, False, rate
        if rate / (1 - rate) * dn <= tol:
            return True, True, rate
    elif dn <= 1e-3 * tol:
        return True, True, rate
    return dn == 0, True, rate

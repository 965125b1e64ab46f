"""scipy's RK45 (Dormand-Prince 5(4)) step loop around the planar right-hand side, compiled.

:class:`scipy.integrate.RK45`'s ``_step_impl`` transcribed (:mod:`vp_model.kernels.ivp` drives
it; the Butcher tableau A, B, C, E and the dense-output matrix P are read from scipy): the
same error norm, safety factor 0.9, step factors 0.2..10 and ``min_step`` rule, with the
dense output written at the requested times.

=====================  =====================================================================
stage                  scipy twin
=====================  =====================================================================
:func:`rms_norm`       the RMS error norm of ``scipy.integrate._ivp.rk.norm``
:func:`rk_stages`      ``rk_step``: the stages K, y_new and the scaled error norm
:func:`rk_dense`       ``RkDenseOutput``: y_old + h Q [x, x^2, x^3, x^4], Q = K^T P
:func:`rk45_loop`      ``RK45._step_impl`` repeated to ``t_bound``
=====================  =====================================================================

``P`` (the model argument) is the planar kernel's constants tuple
(:attr:`vp_model.kernels.planar.PlanarKernel.args`).
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit
from .planar import _planar_rhs

__all__ = ["rms_norm", "error_scale", "min_step_at", "trial_step", "store_state", "rk_stages", "rk_dense", "rk45_loop"]


@njit
def rms_norm(x, scale):
    """sqrt(mean((x / scale)^2)) (scipy's error norm)."""
    s = 0.0
    for i in range(x.shape[0]):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s / x.shape[0])


@njit(inline="always")
def error_scale(y, y_new, atol, rtol, scale):
    """scale = atol + max(|y|, |y_new|) rtol (scipy's error scale of a step)."""
    for i in range(y.shape[0]):
        scale[i] = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol


@njit(inline="always")
def min_step_at(t):
    """scipy's ``min_step`` at t: 10 |nextafter(t, inf) - t| (s)."""
    return 10.0 * abs(np.nextafter(t, np.inf) - t)


@njit(inline="always")
def trial_step(t, h_abs, t_bound):
    """(t_new, h, |h|) of a trial step of size ``h_abs`` from t, clipped at ``t_bound`` (scipy's ``_step_impl``)."""
    t_new = t + h_abs
    if t_new > t_bound:
        t_new = t_bound
    h = t_new - t
    return t_new, h, abs(h)


@njit(inline="always")
def store_state(t, h_abs, y, state):
    """state = [t, h_abs, y] where a loop stopped."""
    state[0] = t
    state[1] = h_abs
    for i in range(y.shape[0]):
        state[2 + i] = y[i]


@njit
def rk_stages(y, f, h, A, B, E, rtol, atol, T, P, K, ytmp, y_new, err, scale):
    """One explicit Runge-Kutta step of size ``h`` from (y, f): the stages into ``K`` (ns + 1, n),
    the solution into ``y_new`` and the return value, the error norm (scipy's ``rk_step`` and
    the norm of ``_step_impl``)."""
    n = y.shape[0]
    ns = B.shape[0]
    for i in range(n):
        K[0, i] = f[i]
    for s in range(1, ns):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += K[j, i] * A[s, j]
            ytmp[i] = y[i] + acc * h
        K[s] = _planar_rhs(ytmp, T, P)
    for i in range(n):
        acc = 0.0
        for j in range(ns):
            acc += K[j, i] * B[j]
        y_new[i] = y[i] + h * acc
    K[ns] = _planar_rhs(y_new, T, P)
    for i in range(n):
        acc = 0.0
        for j in range(ns + 1):
            acc += K[j, i] * E[j]
        err[i] = acc * h
    error_scale(y, y_new, atol, rtol, scale)
    return rms_norm(err, scale)


@njit
def rk_dense(y, t, h, K, Pd, t_eval, ie, t_new, Yout):
    """Dense output of the step (t, t + h) at ``t_eval[ie:]`` up to ``t_new`` into ``Yout``;
    returns the next output index."""
    n = y.shape[0]
    ns1 = K.shape[0]
    while ie < t_eval.shape[0] and t_eval[ie] <= t_new:
        x = (t_eval[ie] - t) / h
        for i in range(n):
            acc = 0.0
            for m in range(Pd.shape[1]):
                qm = 0.0
                for j in range(ns1):
                    qm += K[j, i] * Pd[j, m]
                acc += qm * x ** (m + 1)
            Yout[ie, i] = y[i] + h * acc
        ie += 1
    return ie


@njit
def rk45_loop(
    y0, f0, t0, t_bound, h_abs0, max_step, rtol, atol, A, B, C, E, Pd, t_eval, Yout, T, P, counters, state, t_steps
):
    """scipy.integrate.RK45's ``_step_impl`` (Dormand-Prince 5(4), the same error norm, safety 0.9,
    factors 0.2..10, ``min_step`` rule) with its dense output (``Pd``) at ``t_eval``.  Returns 0 on
    reaching ``t_bound``, -1 if the step fell below ``min_step`` (``state`` = t, h, y then).
    ``counters`` = [nfev, accepted steps, rejected steps, outputs written]; the first
    ``t_steps.size`` accepted step ends are written to ``t_steps`` (a diagnostic)."""
    n = y0.shape[0]
    ns = B.shape[0]
    K = np.empty((ns + 1, n))
    y = y0.copy()
    f = f0.copy()
    y_new = np.empty(n)
    ytmp = np.empty(n)
    scale = np.empty(n)
    err = np.empty(n)
    t = t0
    h_abs = h_abs0
    ie = int(counters[3])
    exponent = -1.0 / 5.0
    status = 0
    while t < t_bound:
        min_step = min_step_at(t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        h = 0.0
        t_new = t
        while not accepted:
            if h_abs < min_step:
                status = -1
                break
            t_new, h, h_abs = trial_step(t, h_abs, t_bound)
            en = rk_stages(y, f, h, A, B, E, rtol, atol, T, P, K, ytmp, y_new, err, scale)
            counters[0] += ns
            if en < 1.0:
                if en == 0.0:
                    factor = 10.0
                else:
                    factor = min(10.0, 0.9 * en**exponent)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                if np.isfinite(en):
                    h_abs *= max(0.2, 0.9 * en**exponent)
                else:
                    h_abs *= 0.2
                rejected = True
                counters[2] += 1
        if status != 0:
            break
        ie = rk_dense(y, t, h, K, Pd, t_eval, ie, t_new, Yout)
        for i in range(n):
            y[i] = y_new[i]
            f[i] = K[ns, i]
        t = t_new
        if counters[1] < t_steps.shape[0]:
            t_steps[int(counters[1])] = t
        counters[1] += 1
    counters[3] = ie
    store_state(t, h_abs, y, state)
    return status

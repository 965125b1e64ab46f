"""scipy's Radau IIA (order 5) step loop around the planar right-hand side, compiled.

:class:`scipy.integrate.Radau`'s ``_step_impl`` transcribed (:mod:`vp_model.kernels.ivp`
drives it; the coefficients C, E, T, TI, P, MU_REAL, MU_COMPLEX are read from scipy): the
simplified Newton on the transformed collocation system with one real and one complex LU
(:func:`vp_model.kernels.linalg.lu_factor`), the error estimate, the Hairer-Wanner step
predictor, Jacobian reuse, and the dense output at the requested times.  The Jacobian is
the planar kernel's complex step (:func:`vp_model.kernels.planar._planar_jac`).

===========================  ====================================================================
stage                        scipy twin (``scipy.integrate._ivp.radau``)
===========================  ====================================================================
:func:`radau_factor`         ``predict_factor``
:func:`collocation_matrices` the two LU factorisations of ``_step_impl``
:func:`collocation_solve`    ``solve_collocation_system``
:func:`radau_predictor`      the Newton start Z0 of ``_step_impl`` (the last dense output)
:func:`radau_error`          the error estimate of ``_step_impl`` (with the rejected-step rerun)
:func:`radau_dense`          ``RadauDenseOutput``: y_old + Q [x, x^2, x^3], Q = Z^T P
:func:`radau_loop`           ``Radau._step_impl`` repeated to ``t_bound``
===========================  ====================================================================

``P`` (the model argument) is the planar kernel's constants tuple
(:attr:`vp_model.kernels.planar.PlanarKernel.args`).
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit
from .linalg import lu_factor, lu_solve
from .planar import _planar_jac, _planar_rhs
from .rk45_loop import error_scale, min_step_at, rms_norm, store_state, trial_step

__all__ = [
    "radau_factor",
    "collocation_matrices",
    "collocation_solve",
    "radau_predictor",
    "radau_error",
    "radau_dense",
    "radau_loop",
]

#: Newton iterations of the collocation system (scipy's NEWTON_MAXITER)
MAXIT = 6


@njit
def radau_factor(h_abs, h_abs_old, error_norm, error_norm_old):
    """scipy's ``predict_factor`` (Hairer-Wanner IV.8); ``h_abs_old`` < 0 means None."""
    if error_norm_old < 0.0 or h_abs_old < 0.0 or error_norm == 0.0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** 0.25
    if error_norm == 0.0:
        return np.inf
    return min(1.0, multiplier) * error_norm**-0.25


@njit
def collocation_matrices(J, h, mu_re, mu_c, LUr, pr, LUc, pc):
    """LU of mu_re / h I - J (real) and mu_c / h I - J (complex), in place."""
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            LUr[i, j] = -J[i, j]
            LUc[i, j] = -J[i, j]
        LUr[i, i] += mu_re / h
        LUc[i, i] += mu_c / h
    lu_factor(LUr, pr)
    lu_factor(LUc, pc)


@njit
def collocation_solve(
    y, h, Z0, scale, newton_tol, mu_re, mu_c, TT, TI, LUr, pr, LUc, pc, T, P, Z, work, fc, dwc, counters
):
    """scipy's ``solve_collocation_system``: the simplified Newton from ``Z0`` (3, n) into ``Z``;
    returns (converged, iterations, rate; rate < 0 means None).  ``work`` (12, n) real work rows,
    ``fc``, ``dwc`` (n,) complex work; ``counters[0]`` counts evaluations."""
    n = y.shape[0]
    W = work[0:3]
    F = work[3:6]
    dW = work[6:9]
    ytmp = work[9]
    fr = work[10]
    dwr = work[11]
    m_re = mu_re / h
    m_c = mu_c / h
    for k in range(3):
        for i in range(n):
            acc = 0.0
            for j in range(3):
                acc += TI[k, j] * Z0[j, i]
            W[k, i] = acc
            Z[k, i] = Z0[k, i]
    dn_old = -1.0
    rate = -1.0
    converged = False
    n_it = 0
    for it in range(MAXIT):
        n_it = it + 1
        finite = True
        for k in range(3):
            for i in range(n):
                ytmp[i] = y[i] + Z[k, i]
            fk = _planar_rhs(ytmp, T, P)
            for i in range(n):
                F[k, i] = fk[i]
                if not np.isfinite(fk[i]):
                    finite = False
        counters[0] += 3
        if not finite:
            break
        for i in range(n):
            fr[i] = F[0, i] * TI[0, 0] + F[1, i] * TI[0, 1] + F[2, i] * TI[0, 2] - m_re * W[0, i]
            fc[i] = (
                F[0, i] * (TI[1, 0] + 1j * TI[2, 0])
                + F[1, i] * (TI[1, 1] + 1j * TI[2, 1])
                + F[2, i] * (TI[1, 2] + 1j * TI[2, 2])
            ) - m_c * (W[1, i] + 1j * W[2, i])
        lu_solve(LUr, pr, fr, dwr)
        lu_solve(LUc, pc, fc, dwc)
        s2 = 0.0
        for i in range(n):
            dW[0, i] = dwr[i]
            dW[1, i] = dwc[i].real
            dW[2, i] = dwc[i].imag
            for k in range(3):
                v = dW[k, i] / scale[i]
                s2 += v * v
        dn = math.sqrt(s2 / (3 * n))
        if dn_old >= 0.0:
            rate = dn / dn_old
        if rate >= 0.0 and (rate >= 1.0 or rate ** (MAXIT - it) / (1.0 - rate) * dn > newton_tol):
            break
        for k in range(3):
            for i in range(n):
                W[k, i] += dW[k, i]
        for k in range(3):
            for i in range(n):
                Z[k, i] = TT[k, 0] * W[0, i] + TT[k, 1] * W[1, i] + TT[k, 2] * W[2, i]
        if dn == 0.0 or (rate >= 0.0 and rate / (1.0 - rate) * dn < newton_tol):
            converged = True
            break
        dn_old = dn
    return converged, n_it, rate


@njit
def radau_error(y, f, Z, E, h, rtol, atol, rejected, LUr, pr, T, P, y_new, scale, ze, rhs_e, error, ytmp, counters):
    """The error estimate of ``_step_impl`` (y_new into ``y_new``): the norm of
    (mu_re / h - J)^-1 (f + Z^T E / h), rerun at y + error after a rejection with norm > 1."""
    n = y.shape[0]
    for i in range(n):
        y_new[i] = y[i] + Z[2, i]
        ze[i] = (Z[0, i] * E[0] + Z[1, i] * E[1] + Z[2, i] * E[2]) / h
        rhs_e[i] = f[i] + ze[i]
    lu_solve(LUr, pr, rhs_e, error)
    error_scale(y, y_new, atol, rtol, scale)
    error_norm = rms_norm(error, scale)
    if rejected and error_norm > 1.0:
        for i in range(n):
            ytmp[i] = y[i] + error[i]
        fe = _planar_rhs(ytmp, T, P)
        counters[0] += 1
        for i in range(n):
            rhs_e[i] = fe[i] + ze[i]
        lu_solve(LUr, pr, rhs_e, error)
        error_norm = rms_norm(error, scale)
    return error_norm


@njit
def radau_predictor(y, t, h, Cc, have_sol, ts_old, hs, Qs, ys_old, Z0):
    """The Newton start Z0 (3, n) of ``_step_impl``: zero on the first step, else the previous
    step's dense output at the collocation points t + C h, less y."""
    n = y.shape[0]
    if not have_sol:
        for k in range(3):
            for i in range(n):
                Z0[k, i] = 0.0
        return
    for k in range(3):
        x = (t + h * Cc[k] - ts_old) / hs
        for i in range(n):
            Z0[k, i] = ys_old[i] + Qs[i, 0] * x + Qs[i, 1] * x * x + Qs[i, 2] * x * x * x - y[i]


@njit
def radau_dense(y, t, t_new, Z, PP, t_eval, ie, Yout, Qs, ys_old):
    """``RadauDenseOutput`` of the step (t, t_new): Q = Z^T P into ``Qs`` (n, 3), y into
    ``ys_old``; writes ``t_eval[ie:]`` up to ``t_new`` into ``Yout``, returns the next index."""
    n = y.shape[0]
    for i in range(n):
        for m in range(3):
            Qs[i, m] = Z[0, i] * PP[0, m] + Z[1, i] * PP[1, m] + Z[2, i] * PP[2, m]
        ys_old[i] = y[i]
    hs = t_new - t
    while ie < t_eval.shape[0] and t_eval[ie] <= t_new:
        x = (t_eval[ie] - t) / hs
        for i in range(n):
            Yout[ie, i] = ys_old[i] + Qs[i, 0] * x + Qs[i, 1] * x * x + Qs[i, 2] * x * x * x
        ie += 1
    return ie


@njit
def radau_loop(
    y0,
    f0,
    J0,
    t0,
    t_bound,
    h_abs0,
    max_step,
    rtol,
    atol,
    newton_tol,
    Cc,
    E,
    TT,
    TI,
    PP,
    mu_re,
    mu_c,
    t_eval,
    Yout,
    T,
    P,
    hc,
    counters,
    state,
    t_steps,
):
    """scipy.integrate.Radau's ``_step_impl`` (the stages of the module text) with its dense output
    at ``t_eval``.  Returns 0 on reaching ``t_bound``, -1 if the step fell below ``min_step``.
    ``counters`` = [nfev, njev, nlu, accepted steps, rejected steps, outputs written]; the first
    ``t_steps.size`` accepted step ends go to ``t_steps``."""
    n = y0.shape[0]
    y = y0.copy()
    f = f0.copy()
    J = J0.copy()
    t = t0
    h_abs = h_abs0
    h_abs_old_s = -1.0
    err_old_s = -1.0
    LUr = np.empty((n, n))
    LUc = np.empty((n, n), dtype=np.complex128)
    pr = np.empty(n, dtype=np.int64)
    pc = np.empty(n, dtype=np.int64)
    have_lu = False
    current_jac = True
    have_sol = False
    Qs = np.empty((n, 3))
    ys_old = np.empty(n)
    ts_old = 0.0
    hs = 1.0
    Z = np.zeros((3, n))
    Z0 = np.empty((3, n))
    work = np.empty((12, n))
    fc = np.empty(n, dtype=np.complex128)
    dwc = np.empty(n, dtype=np.complex128)
    ytmp = np.empty(n)
    y_new = np.empty(n)
    scale = np.empty(n)
    ze = np.empty(n)
    rhs_e = np.empty(n)
    error = np.empty(n)
    ie = int(counters[5])
    status = 0
    while t < t_bound:
        min_step = min_step_at(t)
        h_abs_stored = h_abs  # scipy's self.h_abs (before clipping): next h_abs_old
        if h_abs > max_step:
            h_abs = max_step
            h_abs_old = -1.0
            err_old = -1.0
        elif h_abs < min_step:
            h_abs = min_step
            h_abs_old = -1.0
            err_old = -1.0
        else:
            h_abs_old = h_abs_old_s
            err_old = err_old_s
        rejected = False
        accepted = False
        n_it = 0
        rate = -1.0
        error_norm = 0.0
        safety = 0.9
        h = 0.0
        t_new = t
        while not accepted:
            if h_abs < min_step:
                status = -1
                break
            t_new, h, h_abs = trial_step(t, h_abs, t_bound)
            radau_predictor(y, t, h, Cc, have_sol, ts_old, hs, Qs, ys_old, Z0)
            for i in range(n):
                scale[i] = atol[i] + abs(y[i]) * rtol
            converged = False
            while not converged:
                if not have_lu:
                    collocation_matrices(J, h, mu_re, mu_c, LUr, pr, LUc, pc)
                    counters[2] += 2
                    have_lu = True
                converged, n_it, rate = collocation_solve(
                    y, h, Z0, scale, newton_tol, mu_re, mu_c, TT, TI, LUr, pr, LUc, pc, T, P, Z, work, fc, dwc, counters
                )
                if not converged:
                    if current_jac:
                        break
                    J = _planar_jac(y, T, P, hc)
                    counters[1] += 1
                    current_jac = True
                    have_lu = False
            if not converged:
                h_abs *= 0.5
                have_lu = False
                counters[4] += 1
                continue
            error_norm = radau_error(
                y, f, Z, E, h, rtol, atol, rejected, LUr, pr, T, P, y_new, scale, ze, rhs_e, error, ytmp, counters
            )
            safety = 0.9 * (2 * MAXIT + 1) / (2 * MAXIT + n_it)
            if error_norm > 1.0 or not np.isfinite(error_norm):
                factor = radau_factor(h_abs, h_abs_old, error_norm, err_old)
                if np.isfinite(factor):
                    h_abs *= max(0.2, safety * factor)
                else:
                    h_abs *= 0.2
                have_lu = False
                rejected = True
                counters[4] += 1
            else:
                accepted = True
        if status != 0:
            break
        recompute_jac = n_it > 2 and rate > 1e-3
        factor = min(10.0, safety * radau_factor(h_abs, h_abs_old, error_norm, err_old))
        if not recompute_jac and factor < 1.2:
            factor = 1.0
        else:
            have_lu = False
        f_new = _planar_rhs(y_new, T, P)
        counters[0] += 1
        if recompute_jac:
            J = _planar_jac(y_new, T, P, hc)
            counters[1] += 1
            current_jac = True
        else:
            current_jac = False
        h_abs_old_s = h_abs_stored
        err_old_s = error_norm
        ie = radau_dense(y, t, t_new, Z, PP, t_eval, ie, Yout, Qs, ys_old)
        ts_old = t
        hs = t_new - t
        have_sol = True
        h_abs = h_abs * factor
        for i in range(n):
            y[i] = y_new[i]
            f[i] = f_new[i]
        t = t_new
        if counters[3] < t_steps.shape[0]:
            t_steps[int(counters[3])] = t
        counters[3] += 1
    counters[5] = ie
    store_state(t, h_abs, y, state)
    return status

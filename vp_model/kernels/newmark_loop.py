"""The fixed-step generalised-alpha (Newmark) loop around the planar right-hand side, compiled.

:meth:`vp_model.dynamics.integrators.GeneralizedAlpha._step_impl` with its ``_attempt`` and
``_newton`` transcribed (:mod:`vp_model.kernels.newmark` drives it): the same step grid,
predictor a_{n-1}, modified Newton on the accelerations of Eq. (58) with the same
convergence rule, Jacobian refresh rule, step halving and resumption.  The iteration matrix
I - c (beta h^2 J_qa + gamma h J_va) is factored by :func:`vp_model.kernels.linalg.lu_factor`.

========================  ================================================================
stage                     Python twin (:class:`~vp_model.dynamics.integrators.GeneralizedAlpha`)
========================  ================================================================
:func:`iteration_matrix`  the LU of the Newton matrix (``_attempt``)
:func:`newton_solve`      ``_newton``: the accelerations of one step
:func:`newmark_loop`      ``_step_impl`` / ``_attempt``: steps, halvings, Jacobian refreshes
========================  ================================================================

``P`` is the planar kernel's constants tuple (:attr:`vp_model.kernels.planar.PlanarKernel.args`).
"""

from __future__ import annotations

import numpy as np

from .jit import njit
from .linalg import lu_factor, lu_solve
from .planar import _planar_jac, _planar_rhs

__all__ = ["iteration_matrix", "newton_solve", "newmark_loop"]


@njit(inline="always")
def iteration_matrix(J, c, beta, gamma, h, LU, piv):
    """LU (in place, pivots ``piv``) of I - c (beta h^2 J[nq:, :nq] + gamma h J[nq:, nq:]); False if singular."""
    nq = LU.shape[0]
    for i in range(nq):
        for j in range(nq):
            LU[i, j] = -c * (beta * h * h * J[nq + i, j] + gamma * h * J[nq + i, nq + j])
        LU[i, i] += 1.0
    return lu_factor(LU, piv)


@njit(inline="always")
def newton_solve(q_base, v_base, kq, kv, a_new, LU, piv, T, P, tol, max_newton, Y, r, da, counters):
    """Modified Newton on r(a) = a - f(q_base + kq a, v_base + kv a)[nq:] from ``a_new`` (updated in
    place): returns (converged, iterations, contraction rate, max |r|).  ``counters[3]`` counts
    the right-hand side's evaluations."""
    nq = a_new.shape[0]
    rate = 0.0
    dn_old = -1.0
    res = np.inf
    ok = False
    it = max_newton
    for it_ in range(1, max_newton + 1):
        for i in range(nq):
            Y[i] = q_base[i] + kq * a_new[i]
            Y[nq + i] = v_base[i] + kv * a_new[i]
        f = _planar_rhs(Y, T, P)
        counters[3] += 1
        res = 0.0
        finite = True
        for i in range(nq):
            r[i] = a_new[i] - f[nq + i]
            v = abs(r[i])
            if not np.isfinite(v):
                finite = False
            elif v > res:
                res = v
        if not finite:
            it = it_
            rate = np.inf
            res = np.inf
            ok = False
            break
        lu_solve(LU, piv, r, da)
        dn = 0.0
        for i in range(nq):
            a_new[i] -= da[i]
            if abs(da[i]) > dn:
                dn = abs(da[i])
        it = it_
        if dn_old >= 0.0:
            rate = dn / dn_old if dn_old > 0 else 0.0
            if rate >= 1:
                ok = False
                break
            if rate / (1 - rate) * dn <= tol:
                ok = True
                break
        elif dn <= 1e-3 * tol:
            ok = True
            break
        dn_old = dn
        if dn == 0:
            ok = True
            break
    return ok, it, rate, res


@njit
def newmark_loop(
    y0,
    a0,
    ah0,
    a_prev0,
    h_prev0,
    J0,
    t0,
    t_bound,
    H,
    nsteps,
    am,
    af,
    gamma,
    beta,
    newton_tol,
    max_newton,
    max_halvings,
    refresh_iterations,
    a_scale0,
    T,
    P,
    hc,
    ts,
    Ys,
    As,
    counters,
    fail,
):
    """The loop of :meth:`GeneralizedAlpha._step_impl` / ``_attempt`` / ``_newton``; returns the
    number of step ends written (``ts``, ``Ys``, ``As`` row 0 is the start), -1 on Newton failure
    (``fail`` = t, iterations, rate, residual), -2 on a singular iteration matrix, -3 when the
    buffers are full.  ``counters`` = [newton iterations, Jacobian refreshes, halvings, function
    evaluations, Jacobian evaluations, LU factorisations, final a_scale]."""
    n2 = y0.shape[0]
    nq = n2 // 2
    y = y0.copy()
    a = a0.copy()
    ah = ah0.copy()
    a_prev = a_prev0.copy()
    have_prev = h_prev0 > 0.0
    J = J0.copy()
    J_fresh = True
    lu_ok = False
    lu_h = 0.0
    LU = np.empty((nq, nq))
    piv = np.empty(nq, dtype=np.int64)
    a_scale = a_scale0
    level = 0
    c = (1 - af) / (1 - am)
    t = t0
    k = 0
    ts[0] = t
    for i in range(n2):  # row writes as loops (a slice assignment compiles the shape-error machinery)
        Ys[0, i] = y[i]
    for i in range(nq):
        As[0, i] = a[i]
    count = 1
    a_new = np.empty(nq)
    ah_base = np.empty(nq)
    q_base = np.empty(nq)
    v_base = np.empty(nq)
    Y = np.empty(n2)
    da = np.empty(nq)
    r = np.empty(nq)
    while k < nsteps:
        last = k >= nsteps - 1
        t_target = t_bound if last else t0 + (k + 1) * H
        while True:
            hs = H / 2.0**level
            t_new = t + hs
            if t_new >= t_target - 1e-9 * hs:
                t_new = t_target
            h = t_new - t
            # ---- _attempt
            for i in range(nq):  # scalar loops: array expressions compile numba's broadcasting checks
                ahb = (af * a[i] - am * ah[i]) / (1 - am)
                ah_base[i] = ahb
                q_base[i] = y[i] + h * y[nq + i] + h * h * ((0.5 - beta) * ah[i] + beta * ahb)
                v_base[i] = y[nq + i] + h * ((1 - gamma) * ah[i] + gamma * ahb)
            kq = c * beta * h * h
            kv = c * gamma * h
            ok = False
            it = 0
            rate = 0.0
            res = np.inf
            for _attempt in range(2):  # the second with a fresh Jacobian
                if (not lu_ok) or abs(h - lu_h) > 1e-3 * h:
                    if not iteration_matrix(J, c, beta, gamma, h, LU, piv):
                        fail[0] = t
                        fail[1] = 0
                        fail[2] = np.inf
                        fail[3] = np.inf
                        return -2
                    lu_ok = True
                    lu_h = h
                    counters[5] += 1
                for i in range(nq):  # predictor: a_{n-1} (GeneralizedAlpha._predict)
                    a_new[i] = a_prev[i] if have_prev else a[i]
                ok, it, rate, res = newton_solve(
                    q_base, v_base, kq, kv, a_new, LU, piv, T, P, newton_tol * a_scale, max_newton, Y, r, da, counters
                )
                counters[0] += it
                if ok or J_fresh:
                    break
                J = _planar_jac(y, T, P, hc)
                counters[4] += 1
                counters[1] += 1
                J_fresh = True
                lu_ok = False
            if ok:
                break
            if level >= max_halvings:
                fail[0] = t_new
                fail[1] = it
                fail[2] = rate
                fail[3] = res
                return -1
            level += 1
            counters[2] += 1
        # ---- accept
        for i in range(nq):
            y[i] = q_base[i] + kq * a_new[i]
            y[nq + i] = v_base[i] + kv * a_new[i]
        for i in range(nq):
            a_prev[i] = a[i]
        have_prev = True
        for i in range(nq):
            a[i] = a_new[i]
            ah[i] = ah_base[i] + c * a_new[i]
            if abs(a_new[i]) > a_scale:
                a_scale = abs(a_new[i])
        t = t_new
        if count >= ts.shape[0]:
            return -3
        ts[count] = t
        for i in range(n2):
            Ys[count, i] = y[i]
        for i in range(nq):
            As[count, i] = a[i]
        count += 1
        if t_new == t_target:
            k += 1
            level = max(level - 1, 0)
        J_fresh = False
        if it > refresh_iterations:
            J = _planar_jac(y, T, P, hc)
            counters[4] += 1
            counters[1] += 1
            J_fresh = True
            lu_ok = False
    counters[6] = a_scale
    return count

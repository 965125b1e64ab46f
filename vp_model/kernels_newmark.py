"""The fixed-step generalised-alpha (Newmark) loop compiled with the planar right-hand side.

:func:`vp_model.integrators.integrate_fixed` steps :class:`~vp_model.integrators.GeneralizedAlpha`
in Python: per Newton iteration a call into the compiled right-hand side (a few microseconds)
and about as much again in interpreter overhead, per step the bookkeeping of ``_step_impl``.
:func:`integrate_planar` runs the same algorithm -- the same step grid, predictor, modified
Newton with its convergence rule, Jacobian refresh rule, step halving and resumption -- in one
compiled loop around :mod:`vp_model.kernels`' planar right-hand side and complex-step
Jacobian, for a span whose tensions are constant.  The solver object is constructed as usual
(initial acceleration, Jacobian, step rule and :attr:`~GeneralizedAlpha.info`), the loop starts
from its state and writes its counters back, so reports are unchanged.  The iteration matrix
is factored by an LU with partial pivoting in the loop (LAPACK's getrf in the Python path):
the answers agree to round-off amplified by the Newton tolerance (the tests hold them to
1e-9 m), not bit for bit.
"""

from __future__ import annotations

import time

import numpy as np

from . import kernels as _kernels
from .newton import COMPLEX_STEP

__all__ = ["integrate_planar", "supported"]


def _lu_factor(G, piv):
    n = G.shape[0]
    for k in range(n):
        p = k
        big = abs(G[k, k])
        for i in range(k + 1, n):
            if abs(G[i, k]) > big:
                big = abs(G[i, k])
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = G[k, j]
                G[k, j] = G[p, j]
                G[p, j] = tmp
        for i in range(k + 1, n):
            G[i, k] /= G[k, k]
            f = G[i, k]
            for j in range(k + 1, n):
                G[i, j] -= f * G[k, j]
    return True


def _lu_solve(LU, piv, b, out):
    n = LU.shape[0]
    for i in range(n):
        out[i] = b[i]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = out[k]
            out[k] = out[p]
            out[p] = tmp
    for i in range(n):
        for j in range(i):
            out[i] -= LU[i, j] * out[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            out[i] -= LU[i, j] * out[j]
        out[i] /= LU[i, i]


def _loop(y0, a0, ah0, a_prev0, h_prev0, J0, t0, t_bound, H, nsteps, am, af, gamma, beta, newton_tol, max_newton,
          max_halvings, refresh_iterations, a_scale0, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc,
          rod_contact, mu, n_iter, d_sat, reg, mat, hc, ts, Ys, As, counters, fail):
    """The loop of :meth:`GeneralizedAlpha._step_impl` / ``_attempt`` / ``_newton``; returns the
    number of step ends written (``ts``, ``Ys``, ``As`` row 0 is the start) or -1 on failure
    (``fail`` = t, iterations, rate, residual).  ``counters`` = [newton iterations, Jacobian
    refreshes, halvings, function evaluations, Jacobian evaluations, LU factorisations]."""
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
    Ys[0] = y
    As[0] = a
    count = 1
    a_new = np.empty(nq)
    Y = np.empty(n2)
    da = np.empty(nq)
    r = np.empty(nq)
    while k < nsteps:
        last = k >= nsteps - 1
        t_target = t_bound if last else t0 + (k + 1) * H
        while True:
            hs = H / 2.0 ** level
            t_new = t + hs
            if t_new >= t_target - 1e-9 * hs:
                t_new = t_target
            h = t_new - t
            # ---- _attempt
            ah_base = (af * a - am * ah) / (1 - am)
            q_base = y[:nq] + h * y[nq:] + h * h * ((0.5 - beta) * ah + beta * ah_base)
            v_base = y[nq:] + h * ((1 - gamma) * ah + gamma * ah_base)
            kq = c * beta * h * h
            kv = c * gamma * h
            ok = False
            it = 0
            rate = 0.0
            res = np.inf
            for attempt in range(2):
                if (not lu_ok) or abs(h - lu_h) > 1e-3 * h:
                    for i in range(nq):
                        for j in range(nq):
                            LU[i, j] = -c * (beta * h * h * J[nq + i, j] + gamma * h * J[nq + i, nq + j])
                        LU[i, i] += 1.0
                    if not _lu_factor(LU, piv):
                        fail[0] = t
                        fail[1] = 0
                        fail[2] = np.inf
                        fail[3] = np.inf
                        return -2
                    lu_ok = True
                    lu_h = h
                    counters[5] += 1
                for i in range(nq):     # predictor: a_{n-1} (GeneralizedAlpha._predict)
                    a_new[i] = a_prev[i] if have_prev else a[i]
                # ---- _newton
                tol = newton_tol * a_scale
                rate = 0.0
                dn_old = -1.0
                res = np.inf
                ok = False
                it = max_newton
                for it_ in range(1, max_newton + 1):
                    for i in range(nq):
                        Y[i] = q_base[i] + kq * a_new[i]
                        Y[nq + i] = v_base[i] + kv * a_new[i]
                    f = _RHS(Y, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc,
                                        rod_contact, mu, n_iter, d_sat, reg, mat)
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
                    _lu_solve(LU, piv, r, da)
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
                counters[0] += it
                if ok or J_fresh:
                    break
                J = _JAC(y, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                                    mu, n_iter, d_sat, reg, mat, hc)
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
        ahn = ah_base + c * a_new
        for i in range(nq):
            y[i] = q_base[i] + kq * a_new[i]
            y[nq + i] = v_base[i] + kv * a_new[i]
        for i in range(nq):
            a_prev[i] = a[i]
        have_prev = True
        for i in range(nq):
            a[i] = a_new[i]
            ah[i] = ahn[i]
            if abs(a_new[i]) > a_scale:
                a_scale = abs(a_new[i])
        t = t_new
        if count >= ts.shape[0]:
            return -3
        ts[count] = t
        Ys[count] = y
        As[count] = a
        count += 1
        if t_new == t_target:
            k += 1
            level = max(level - 1, 0)
        J_fresh = False
        if it > refresh_iterations:
            J = _JAC(y, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                                mu, n_iter, d_sat, reg, mat, hc)
            counters[4] += 1
            counters[1] += 1
            J_fresh = True
            lu_ok = False
    counters[6] = a_scale
    return count


_LOOP = None
_RHS = None
_JAC = None
COMPILE_S: dict = {}


def _compiled():
    global _LOOP, _RHS, _JAC
    if _LOOP is None:
        nb = _kernels._numba()
        if nb is None:
            raise RuntimeError(_kernels.unavailable_reason())
        f = _kernels._compiled()
        _RHS, _JAC = f["rhs"], f["jac"]
        jit = nb.njit(cache=True, fastmath=False, nogil=True)
        g = globals()
        g["_lu_factor"] = jit(_lu_factor)
        g["_lu_solve"] = jit(_lu_solve)
        t0 = time.perf_counter()
        _LOOP = jit(_loop)
        COMPILE_S["newmark_loop_jit_s"] = time.perf_counter() - t0
    return _LOOP


def supported(system, span, settings) -> bool:
    """Can the span run in the compiled loop?  The planar kernel supports the (constant) tensions,
    the exact Jacobian is used and the scheme is the plain one (no solver subclass)."""
    k = getattr(system, "kernel", None)
    if k is None or not isinstance(k, _kernels.PlanarKernel) or not settings.jac:
        return False
    a, b = span
    T = np.asarray(system.tension(a), dtype=float)
    for t in (0.5 * (a + b), b):
        if not np.array_equal(np.asarray(system.tension(t), dtype=float), T):
            return False
    return bool(k.supports(T))


def integrate_planar(solver, system, t_eval):
    """Run ``solver`` (a freshly constructed :class:`GeneralizedAlpha` on ``system.rhs``) to its
    end in the compiled loop; returns (Y at ``t_eval``, solver, step times, states) as
    :func:`vp_model.integrators.integrate_fixed`."""
    from .integrators import NewtonConvergenceError, hermite_quintic

    loop = _compiled()
    k = system.kernel
    T = np.asarray(system.tension(solver.t), dtype=float)
    n_max = solver.nsteps_planned * (solver.max_halvings + 2) + 2
    n_max = min(n_max, 64 * solver.nsteps_planned + 2)
    n2 = solver.n
    ts = np.empty(n_max)
    Ys = np.empty((n_max, n2))
    As = np.empty((n_max, solver.nq))
    counters = np.zeros(7)
    fail = np.zeros(4)
    a_prev = solver._a_prev if solver._a_prev is not None else solver.a
    h_prev = solver._h_prev if solver._a_prev is not None else 0.0
    cnt = loop(np.ascontiguousarray(solver.y, dtype=float), solver.a.copy(), solver.ah.copy(),
               np.array(a_prev, dtype=float), float(h_prev), np.ascontiguousarray(solver._J, dtype=float),
               float(solver.t), float(solver.t_bound), float(solver.h), int(solver.nsteps_planned),
               solver.am, solver.af, solver.gamma, solver.beta, solver.newton_tol, int(solver.max_newton),
               int(solver.max_halvings), int(solver.refresh_iterations), float(solver.a_scale), T, *k.args,
               COMPLEX_STEP, ts, Ys, As, counters, fail)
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
                "(first_step / max_step) or add dissipation (rho_inf < 1)", float(fail[0]), int(fail[1]), float(fail[3]))
        raise NewtonConvergenceError(f"GeneralizedAlpha (compiled loop): {'singular iteration matrix' if cnt == -2 else 'step buffer full'} "
                                     f"at t = {fail[0]:.6g} s", float(fail[0]), 0, np.inf)
    solver.a_scale = float(counters[6])
    Tt, Y, A = ts[:cnt], Ys[:cnt], As[:cnt]
    solver.t, solver.y, solver.a = float(Tt[-1]), Y[-1].copy(), A[-1].copy()
    solver.status = "finished"
    if Tt.size < 2:
        return np.broadcast_to(Y[0], (np.size(t_eval), n2)).copy(), solver, Tt, Y
    return hermite_quintic(Tt, Y, A, t_eval), solver, Tt, Y

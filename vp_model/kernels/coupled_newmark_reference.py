"""The monolithic Newmark step's previous compiled iteration: complex lanes (the reference path).

:func:`newton_loop_reference` and :func:`run_steps_reference` are
:func:`vp_model.kernels.coupled_newmark.newton_loop` and ``run_steps`` as they were before the
lean iteration: per Newton iteration the coupled residual on a complex lane with zero imaginary
part (:func:`~vp_model.kernels.coupled_jacobian.residual_lane0`, the Jacobian's own lane) and
the core terms likewise (:func:`~vp_model.kernels.coupled_core.core_terms`), the block solve
over every block position (:func:`~vp_model.kernels.coupled_newmark.arrow_apply`).  Kept so that
the bench and the tests time and hold the default against it
(:func:`vp_model.coupled.newmark_refresh.set_fast` ``(False)``); a separate entry point, so it
is compiled only when selected (linking the complex lanes into the default chunk kernel cost
~8 s of its cold compilation, measured).  Units: SI.
"""

from __future__ import annotations

import numpy as np

from .coupled_core import core_terms
from .coupled_jacobian import LOCAL_ROWS, residual_lane0
from .coupled_newmark import _friction, arrow_apply
from .coupled_newton import lu_solve as gauss_in_place
from .coupled_stages import CORE_ROWS, ROD_ROWS
from .jit import njit

__all__ = ["newton_loop_reference", "run_steps_reference"]


@njit
def newton_loop_reference(
    a,
    X,
    q_base,
    v_base,
    kq,
    kv,
    tol,
    max_newton,
    T,
    g,
    DT,
    Cb,
    Z,
    Sinv,
    blk,
    pad,
    fric,
    mu,
    dsat,
    Dmat,
    arc_span,
    a_end,
    phi,
    stiff,
    cL,
    cmass,
    cIyy,
    cg2,
    ckstiff,
    cmat,
    Lc,
    mass,
    kstiff,
    df,
    rx,
    ei,
    end,
    m,
    curv,
    lenx,
    ptx,
    ptz,
    tan0,
):
    """Modified Newton on (a (nk,), X[nk:]) in place from the step's bases q_base, v_base and
    factors k_q = c beta h^2, k_v = c gamma h; ``DT ... pad`` the joint matrix's block-arrow factors
    (:func:`arrow_apply`), ``fric ... phi`` the friction (on, mu, d_sat, Dmat, arc_span, a_end, phi
    work), ``stiff ... cmat`` (L E_c J_c, the :func:`~vp_model.kernels.coupled_core.core_terms`
    arguments), ``Lc ... tan0`` the coupled residual's layout; ``tol`` on the estimated remaining
    error of a (q-ddot units).  (converged, iterations, contraction rate, max|r_a|).  The arguments
    are flat (no tuples: large heterogeneous tuples cost ~10 s of cold compilation here, measured)."""
    n = X.size
    nk = a.size
    S = Lc.size
    R = rx.size
    A_max = max(curv.shape[1], 1)
    ct = np.complex128
    xl = np.empty(n, ct)
    o = np.empty(n, ct)
    locc = np.empty((LOCAL_ROWS, S), ct)
    core0 = np.empty((CORE_ROWS, S), ct)
    locr = np.empty((R, LOCAL_ROWS, A_max), ct)
    rod0 = np.empty((R, ROD_ROWS, A_max), ct)
    cw = np.empty((3, S), ct)
    rw = np.empty((3, A_max), ct)
    sw = np.empty((3, max(S, A_max)), ct)
    B = np.empty((1, nk), ct)
    Bd = np.empty((1, nk), ct)
    M = np.empty((1, nk, nk), ct)
    V = np.empty((1, nk), ct)
    Mr = np.empty((nk, nk))
    F = np.empty((nk, 1))
    v = np.empty(nk)
    r = np.empty(n)
    d = np.zeros(n)
    w = np.empty(blk.shape)
    t = np.empty(nk)
    rate, dn_old, res = 0.0, -1.0, np.inf
    for it in range(1, max_newton + 1):
        for i in range(nk):
            X[i] = q_base[i] + kq * a[i]
            v[i] = v_base[i] + kv * a[i]
            B[0, i] = X[i]
            Bd[0, i] = v[i]
        if fric:
            _friction(X, v, Dmat, mu, dsat, arc_span, a_end, m, curv, lenx, ptx, ptz, phi)
        for i in range(n):
            xl[i] = X[i]
        residual_lane0(
            xl, o, locc, core0, locr, rod0, cw, rw, sw, T, g, phi, fric, Lc, mass, kstiff, df, rx, ei, end, m,
            curv, lenx, ptx, ptz, tan0,
        )  # fmt: skip
        core_terms(B, Bd, cL, cmass, cIyy, cg2, ckstiff, cmat, M, V)
        for i in range(nk):
            F[i, 0] = V[0, i].real + o[i].real + stiff[i] * X[i]
            for k in range(nk):
                Mr[i, k] = M[0, i, k].real
        if not gauss_in_place(Mr, F, nk, nk - nk + 1):  # (a runtime 1: one compiled signature)
            return False, it, np.inf, np.inf
        res = 0.0
        for i in range(nk):
            r[i] = a[i] - F[i, 0]
            if not abs(r[i]) <= res:
                res = abs(r[i])
        ok = np.isfinite(res)
        for i in range(nk, n):
            r[i] = o[i].real
            if not np.isfinite(r[i]):
                ok = False
        if not ok:
            return False, it, np.inf, res
        arrow_apply(DT, Cb, Z, Sinv, blk, pad, r, d, w, t)
        dn = 0.0
        for i in range(nk):
            a[i] -= d[i]
            dn = max(dn, abs(d[i]))
        for i in range(nk, n):
            X[i] -= d[i]
        if dn_old >= 0.0:
            rate = dn / dn_old if dn_old > 0 else 0.0
            if rate >= 1:
                return False, it, rate, res
            if rate / (1 - rate) * dn <= tol:
                return True, it, rate, res
        elif dn <= 1e-3 * tol:
            return True, it, rate, res
        dn_old = dn
        if dn == 0:
            return True, it, rate, res
    return False, max_newton, rate, res


@njit
def run_steps_reference(
    st,
    ist,
    y,
    a,
    ah,
    a_prev,
    X,
    am,
    af,
    gm,
    bt,
    newton_tol,
    max_newton,
    refresh_it,
    T,
    g,
    DT,
    Cb,
    Z,
    Sinv,
    blk,
    pad,
    fric,
    mu,
    dsat,
    Dmat,
    arc_span,
    a_end,
    phi,
    stiff,
    cL,
    cmass,
    cIyy,
    cg2,
    ckstiff,
    cmat,
    Lc,
    mass,
    kstiff,
    df,
    rx,
    ei,
    end,
    m,
    curv,
    lenx,
    ptx,
    ptz,
    tan0,
    out,
):
    """Grid steps of :class:`~vp_model.dynamics.integrators.GeneralizedAlpha` (level 0: no halving)
    with the kept factors, from st = [t, t_start, t_bound, H, h of the factors, a_scale] and
    ist = [k, planned steps, a_prev given], state y (2 nk), a, ah, a_prev, rods X, all updated in
    place per accepted step; am, af, gm, bt the scheme's alpha_m, alpha_f, gamma, beta; ``out`` (m, 1 + 4 nk + n)
    <- rows [t, y, a, ah, X] of the accepted steps.  Stops after a step that needed more than
    ``refresh_it`` iterations (status 1: refresh the Jacobian), before a step whose attempt
    fails (status 2: the Python step takes it, the state is that step's start) or whose h
    differs from the factors' (4: likewise), at the span's end (0) or when ``out`` is full (3).  (accepted steps,
    status, Newton iterations including a failed attempt's)."""
    nk = a.size
    c = (1 - af) / (1 - am)
    ah_base = np.empty(nk)
    q_base = np.empty(nk)
    v_base = np.empty(nk)
    an = np.empty(nk)
    Xn = X.copy()
    total = 0
    for s in range(out.shape[0]):
        k, nsteps = ist[0], ist[1]
        if k >= nsteps:
            return s, 0, total
        t, t_start, t_bound, H, lu_h = st[0], st[1], st[2], st[3], st[4]
        t_target = t_bound if k >= nsteps - 1 else t_start + (k + 1) * H
        t_new = t + H
        if t_new >= t_target - 1e-9 * H:
            t_new = t_target
        h = t_new - t
        if abs(h - lu_h) > 1e-3 * h or t_new != t_target:
            return s, 4, total
        for i in range(nk):
            ah_base[i] = (af * a[i] - am * ah[i]) / (1 - am)
            q_base[i] = y[i] + h * y[nk + i] + h * h * ((0.5 - bt) * ah[i] + bt * ah_base[i])
            v_base[i] = y[nk + i] + h * ((1 - gm) * ah[i] + gm * ah_base[i])
            an[i] = a_prev[i] if ist[2] else a[i]
        for i in range(X.size):
            Xn[i] = X[i]
        ok, it, rate, res = newton_loop_reference(
            an,
            Xn,
            q_base,
            v_base,
            c * bt * h * h,
            c * gm * h,
            newton_tol * st[5],
            max_newton,
            T,
            g,
            DT,
            Cb,
            Z,
            Sinv,
            blk,
            pad,
            fric,
            mu,
            dsat,
            Dmat,
            arc_span,
            a_end,
            phi,
            stiff,
            cL,
            cmass,
            cIyy,
            cg2,
            ckstiff,
            cmat,
            Lc,
            mass,
            kstiff,
            df,
            rx,
            ei,
            end,
            m,
            curv,
            lenx,
            ptx,
            ptz,
            tan0,
        )
        total += it
        if not ok:
            return s, 2, total
        amax = st[5]
        for i in range(nk):
            a_prev[i] = a[i]
            y[i] = q_base[i] + c * bt * h * h * an[i]
            y[nk + i] = v_base[i] + c * gm * h * an[i]
            ah[i] = ah_base[i] + c * an[i]
            a[i] = an[i]
            amax = max(amax, abs(an[i]))
            Xn[i] = y[i]
        for i in range(X.size):
            X[i] = Xn[i]
        st[0], st[5] = t_new, amax
        ist[0], ist[2] = k + 1, 1
        out[s, 0] = t_new
        for i in range(2 * nk):
            out[s, 1 + i] = y[i]
        for i in range(nk):
            out[s, 1 + 2 * nk + i] = a[i]
            out[s, 1 + 3 * nk + i] = ah[i]
        for i in range(X.size):
            out[s, 1 + 4 * nk + i] = X[i]
        if it > refresh_it:
            return s + 1, 1, total
    return out.shape[0], 3, total

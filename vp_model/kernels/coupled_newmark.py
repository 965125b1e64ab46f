"""The monolithic Newmark step's Newton iteration for the planar coupled contact, compiled.

:func:`newton_loop` is :meth:`vp_model.coupled.newmark.MonolithicNewmark._newton_python` (its
numpy twin; the tests hold them together) in one call, :func:`run_steps` a run of grid steps on
it: the modified Newton iteration on the core's accelerations a_{n+1} and the rods' unknowns
y_{n+1} of one step with the kept factors of the joint iteration matrix (its block-arrow
structure, :func:`arrow_lean`).  Per iteration: the coupled residual with gravity off in real
arithmetic (:func:`vp_model.kernels.coupled_newmark_real.residual_recurrent`: the stages of
:mod:`vp_model.kernels.coupled_stages` with the chains' cosines and sines by recurrence, equal to
the complex lane of :class:`~vp_model.kernels.coupled_fast.PlanarCoupledFast`'s residual to
round-off), the core's
own terms M_wgt, V_wgt (Eqs. (56)-(57), :func:`~vp_model.kernels.coupled_newmark_real.core_real`),
r_a = a - M_wgt^-1 (V_wgt + R_core + L E_c J_c q) and the block-arrow solve over each block's
unpadded positions; with friction, Eq. (45)'s phi = mu |f_n| sat(d-dot / d_sat) from the
iterate's multipliers and core rates (as
:meth:`vp_model.coupled.condensed_rods.CondensedRods.normal_forces` and ``friction_forces``,
:func:`_friction`).  ~8 us per iteration on the prototype against ~17 us for the previous
complex-lane iteration (:mod:`vp_model.kernels.coupled_newmark_reference`, kept as its own entry
point; measured side by side on a chunk of the rod 1-1 10 N run, the same iterates to round-off).
Units: SI.
"""

from __future__ import annotations

import numpy as np

from .arrow import arrow_apply, arrow_lean, last_unknowns
from .chain_planar import CHAIN_ROWS
from .coupled_newmark_real import TRIG_ROWS, core_real, residual_recurrent
from .coupled_newton import lu_solve as gauss_in_place
from .jit import njit

__all__ = ["arrow_apply", "arrow_lean", "newton_loop", "run_steps"]


@njit
def _friction(X, v, Dmat, mu, dsat, arc_span, a_end, m, curv, lenx, ptx, ptz, phi):
    """phi (R, e) <- mu |f_n| sat(d-dot / d_sat) at the rods X (n,) and core rates v (nk,)."""
    R, e = ptx.shape
    A = curv.shape[1]
    for j in range(R):
        th, k = 0.0, 0
        for a in range(A):
            ci, li = curv[j, a], lenx[j, arc_span[a]]
            if ci >= 0 and li >= 0:
                th += X[ci] * X[li] / m
            if k < e and a == a_end[k]:
                fn = 0.0
                if ptx[j, k] >= 0:
                    fn = abs(X[ptx[j, k]] * np.cos(th) - X[ptz[j, k]] * np.sin(th))
                u = 0.0
                for i in range(v.size):
                    u += Dmat[j, k, i] * v[i]
                u /= dsat
                phi[j, k] = mu * fn * min(max(u, -1.0), 1.0)
                k += 1
        for kk in range(k, phi.shape[1]):
            phi[j, kk] = 0.0


@njit
def newton_loop(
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
    error of a (q-ddot units); the residual and core terms in real arithmetic
    (:mod:`vp_model.kernels.coupled_newmark_real`), the block solve over the unpadded positions
    (:func:`arrow_lean`; the previous path, complex lanes:
    :mod:`vp_model.kernels.coupled_newmark_reference`).  (converged, iterations, contraction
    rate, max|r_a|).  The arguments are flat (no tuples: large heterogeneous tuples cost ~10 s of
    cold compilation here, measured)."""
    n = X.size
    nk = a.size
    S = Lc.size
    A_max = max(curv.shape[1], 1)
    o = np.empty(n)
    kc = np.empty((TRIG_ROWS, S))
    kw = np.empty((3, S))
    kr = np.empty((TRIG_ROWS, A_max))
    krw = np.empty((3, A_max))
    ksw = np.empty((3, max(S, A_max)))
    qr = np.empty(nk)
    Vr = np.empty(nk)
    cW = np.empty((CHAIN_ROWS, nk))
    cG = np.empty((2 * nk, nk))
    cF = np.empty(2 * nk)
    cQ = np.empty(nk)
    cM = np.zeros(nk)
    Mr = np.empty((nk, nk))
    F = np.empty((nk, 1))
    v = np.empty(nk)
    r = np.empty(n)
    d = np.zeros(n)
    w = np.empty(blk.shape)
    t = np.empty(nk)
    nv = last_unknowns(pad)  # past each block's last unpadded position
    rate, dn_old, res = 0.0, -1.0, np.inf
    for it in range(1, max_newton + 1):
        for i in range(nk):
            X[i] = q_base[i] + kq * a[i]
            v[i] = v_base[i] + kv * a[i]
            qr[i] = X[i]
        if fric:
            _friction(X, v, Dmat, mu, dsat, arc_span, a_end, m, curv, lenx, ptx, ptz, phi)
        for i in range(n):
            o[i] = 0.0
        residual_recurrent(
            X, o, T, g, phi, fric, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, kc, kw, kr, krw,
            ksw,
        )  # fmt: skip
        core_real(qr, v, cL, cmass, cIyy, cg2, ckstiff, cmat, Mr, Vr, cW, cG, cF, cQ, cM)
        for i in range(nk):
            F[i, 0] = Vr[i] + o[i] + stiff[i] * X[i]
        if not gauss_in_place(Mr, F, nk, nk - nk + 1):  # (a runtime 1: one compiled signature)
            return False, it, np.inf, np.inf
        res = 0.0
        for i in range(nk):
            r[i] = a[i] - F[i, 0]
            if not abs(r[i]) <= res:
                res = abs(r[i])
        ok = np.isfinite(res)
        for i in range(nk, n):
            r[i] = o[i]
            if not np.isfinite(r[i]):
                ok = False
        if not ok:
            return False, it, np.inf, res
        arrow_lean(DT, Cb, Z, Sinv, blk, pad, r, d, w, t, nv)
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
def run_steps(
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
        ok, it, rate, res = newton_loop(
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

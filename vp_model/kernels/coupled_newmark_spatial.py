"""The spatial monolithic Newmark step's Newton iteration and grid steps, compiled, on real lanes.

:func:`newton_loop` (one attempt) is :meth:`vp_model.coupled.newmark.MonolithicNewmark._newton_python`
on :class:`vp_model.coupled.newmark_spatial.SpatialMonolithicNewmark`'s residual (its numpy
twin; the tests hold them together) in one compiled call, :func:`run_steps` a run of grid steps on
it (as the planar :func:`vp_model.kernels.coupled_newmark.run_steps`); both are Python faces of one
compiled function, :func:`newton_steps` (``mode`` 0 and 1, and 2: one attempt with the two-step
verdict of the retry, :mod:`vp_model.coupled.newmark_spatial_refresh`; a separate compiled step loop calling
the compiled attempt cost ~4 s more cold compile, numba optimising the callee's code again
inside the caller).  Per iteration

* the coupled residual R(X) with gravity off on one real lane (:func:`residual_real`: the stages
  of :mod:`vp_model.kernels.coupled_spatial_stages` in float64, a second compiled
  specialisation of each; ``mode`` 0 of :func:`vp_model.kernels.coupled_spatial.spatial_kernel`
  runs them on complex lanes, and a real lane there still pays complex arithmetic; the real
  lane's values are the complex lane's real parts, the tests hold them together at round-off),
* the core's own terms M_wgt, V_wgt (Eqs. (53)-(57),
  :func:`vp_model.kernels.coupled_core_spatial.spatial_core_terms`),
* r_a = a - M_wgt^-1 (V_wgt + R_core + L E_c J_c q) (:func:`~vp_model.kernels.coupled_spatial_step.gauss_solve`)
  and the block-arrow solve with the kept factors over each block's unknowns
  (:mod:`vp_model.kernels.arrow`, shared with the planar chunks; numpy twin
  :meth:`MonolithicNewmark._solve`),

and the modified Newton's verdict of :func:`vp_model.dynamics.newmark_scheme.newton_verdict`.
Frictionless only (friction keeps the Python iteration).  The work arrays are allocated once
per call, not per residual.  Cold compile (the 0.005 s spatial step response, fresh cache, the
same load): ~+14 s CPU for the real stages, the iteration and the steps.  Units: SI.
"""

from __future__ import annotations

import numpy as np

from .arrow import arrow_lean, arrow_solve, last_unknowns
from .coupled_core_spatial import spatial_core_terms
from .coupled_spatial_stages import arc_locals, chain_run, core_rows, hole_rows, rod_rows, suffix_forces
from .coupled_spatial_step import gauss_solve
from .jit import njit

__all__ = ["arrow_solve", "newton_loop", "newton_steps", "residual_real", "residual_work", "run_steps"]


def residual_work(S, R, A):
    """The float64 work arrays of :func:`residual_real` for S core arcs, R rods of up to A arcs
    (numpy; :func:`newton_loop` allocates the same inline): (v3 (5, S, 3), m3 (6, S, 3, 3), rv
    (2, R, A, 3), rm (6, R, A, 3, 3), av (3, A, 3), eye (2, 3, 3) two identities, p0 (2, 3), Lr (A,))."""
    A = max(A, 1)
    eye = np.zeros((2, 3, 3))
    eye[:] = np.eye(3)
    return (np.zeros((5, S, 3)), np.zeros((6, S, 3, 3)), np.zeros((2, R, A, 3)), np.zeros((6, R, A, 3, 3)),
            np.zeros((3, A, 3)), eye, np.zeros((2, 3)), np.zeros(A))  # fmt: skip


@njit(error_model="numpy")
def residual_real(
    x, o, T, g, phi, has_phi, Lc, mass, stiff, ci, cidx, ridx, df, rl, ei, end, m, curv, lenx, pt, tan, M, limit,
    v3, m3, rv, rm, av, eye, p0, Lr,
):  # fmt: skip
    """o (n,) <- R(x) at real x (n,): ``mode`` 0 of
    :func:`~vp_model.kernels.coupled_spatial.spatial_kernel` on one float64 lane (the same
    stages in the same order); ``v3 ... Lr`` the work of :func:`residual_work`."""
    S = Lc.size
    R = rl.shape[0]
    nq = ci.shape[1]
    i0 = S - S  # runtime integers and flags, never literals (one compiled signature per stage)
    i1 = i0 + 1
    i3 = i0 + 3
    yes = i0 == 0
    no = i0 != 0
    clp, cp, Fc, Mc, Qc = v3[0], v3[1], v3[2], v3[3], v3[4]
    clR, cldp, clw, cR, cOm, cP = m3[0], m3[1], m3[2], m3[3], m3[4], m3[5]
    rlp, rp = rv[0], rv[1]
    rlR, rldp, rlw, rR, rOm, rP = rm[0], rm[1], rm[2], rm[3], rm[4], rm[5]
    Fr, Mr, Q = av[0], av[1], av[2]
    arc_locals(x, cidx, Lc, m, no, M, limit, i0, S, clp, clR, cldp, clw)
    chain_run(eye, p0, i0, i0, S, clp, clR, cldp, clw, nq, cp, cR, cOm, cP)
    for k in range(S):
        for i in range(3):
            Fc[k, i] = mass[k] * g[i]
            Mc[k, i] = 0.0
    for j in range(R):
        e = end[j]
        na = e * m
        arc_locals(x, ridx[j], Lr, m, yes, M, limit, i0, na, rlp[j], rlR[j], rldp[j], rlw[j])
        for i in range(3):
            p0[1, i] = rl[j, i]
        chain_run(eye, p0, i1, i0, na, rlp[j], rlR[j], rldp[j], rlw[j], i3, rp[j], rR[j], rOm[j], rP[j])
        hole_rows(o, x, j, e, m, df, rl[j], cp, cR, rp[j], rR[j], pt, tan, Fr, Mr, Fc, Mc, yes)
        suffix_forces(na, rp[j], Fr, Mr, rOm[j], rP[j], i3, Q)
        rod_rows(o, x, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, Q)
    suffix_forces(S, cp, Fc, Mc, cOm, cP, nq, Qc)
    core_rows(o, x, ci, stiff, Qc)


@njit(error_model="numpy")
def newton_steps(
    mode, st, ist, y, a, ah, a_prev, X, q_base, v_base, am, af, gm, bt, kq, kv, tol, max_newton, refresh_it, T, g,
    DT, Cb, Z, Sinv, blk, pad, stiff_q, phi, ccidx, cLc, cmass, cIloc, cg, cstiff, cM, climit,
    Lc, mass, stiff, ci, cidx, ridx, df, rl, ei, end, m, curv, lenx, pt, tan, M, limit, out,
):  # fmt: skip
    """The compiled iteration, one function for both uses (numba would optimise a callee's code
    again inside each caller: ~4 s of cold compile for a separate step loop, measured):

    * ``mode`` 0, one attempt (:func:`newton_loop`): modified Newton on (a (nk,), X[nk:]) in
      place from the bases q_base, v_base with k_q = c beta h^2 = ``kq``, k_v = c gamma h =
      ``kv``, ``tol`` on the estimated remaining error of a (q-ddot units); (converged 1/0,
      iterations, contraction rate, max|r_a|); ``mode`` 2 the same with the two-step verdict
      (the retry of :mod:`vp_model.coupled.newmark_spatial_refresh`: the rate over two
      corrections, sqrt(|d_k| / |d_{k-2}|), and the remaining error from the larger of the last two);
    * ``mode`` 1, grid steps (:func:`run_steps`) of :class:`~vp_model.dynamics.integrators.GeneralizedAlpha`
      (level 0: no halving) as :func:`vp_model.kernels.coupled_newmark.run_steps`: from st = [t,
      t_start, t_bound, H, h of the factors, a_scale] and ist = [k, planned steps, a_prev
      given], y (2 nk), a, ah, a_prev, X updated in place per accepted step, ``out`` rows [t, y,
      a, ah, X]; ``tol`` is newton_tol (times a_scale here).  Status 1: a step needed more than
      ``refresh_it`` iterations; 2: an attempt failed (the state is that step's start); 4: the
      step differs from the factors' h; 0: the span's end; 3: ``out`` full.  (accepted steps,
      status, Newton iterations including a failed attempt's, 0).

    Per iteration: R(X) with gravity ``g`` (zero) on a real lane (:func:`residual_real`), the core
    terms (:func:`~vp_model.kernels.coupled_core_spatial.spatial_core_terms`, ``ccidx ...
    climit``), r_a = a - M_wgt^-1 (V_wgt + R_core + ``stiff_q`` q), the block-arrow solve (``DT
    ... pad``, :func:`~vp_model.kernels.arrow.arrow_lean`) and :func:`vp_model.dynamics.newmark_scheme.newton_verdict`;
    ``T`` the rods' tensions (N), ``phi`` a placeholder (frictionless), ``Lc ... limit`` the
    residual's layout.  The arguments are flat (no tuples: they cost cold compile)."""
    n = X.size
    nk = a.size
    S = Lc.size
    R = rl.shape[0]
    A1 = max(curv.shape[1], 1)  # the work of residual_real (see residual_work)
    v3 = np.zeros((5, S, 3))
    m3 = np.zeros((6, S, 3, 3))
    rv = np.zeros((2, R, A1, 3))
    rm = np.zeros((6, R, A1, 3, 3))
    av = np.zeros((3, A1, 3))
    eye = np.zeros((2, 3, 3))
    for i in range(3):
        eye[0, i, i] = 1.0
        eye[1, i, i] = 1.0
    p0 = np.zeros((2, 3))
    Lr = np.zeros(A1)
    q = np.empty(nk)
    v = np.empty(nk)
    Mm = np.empty((nk, nk))
    V = np.empty(nk)
    W = np.empty((nk, nk + 1))
    r = np.zeros(n)
    d = np.zeros(n)
    w = np.empty(blk.shape)
    t = np.empty(nk)
    nv = last_unknowns(pad)  # each block's sums stop at its last unknown
    withM = nk == nk
    no = nk != nk
    c = (1 - af) / (1 - am)
    ah_base = np.empty(nk)
    qb = np.empty(nk)
    vb = np.empty(nk)
    an = np.empty(nk)
    Xn = X.copy()
    total = 0
    kq_, kv_, tol_ = kq, kv, tol
    t_new = 0.0
    k = 0
    for s in range(out.shape[0] if mode == 1 else 1):
        if mode == 1:  # the grid step's bases (GeneralizedAlpha._attempt) and its start a_{n-1}
            k, nsteps = ist[0], ist[1]
            if k >= nsteps:
                return s, 0, float(total), 0.0
            t0, t_start, t_bound, H, lu_h = st[0], st[1], st[2], st[3], st[4]
            t_target = t_bound if k >= nsteps - 1 else t_start + (k + 1) * H
            t_new = t0 + H
            if t_new >= t_target - 1e-9 * H:
                t_new = t_target
            h = t_new - t0
            if abs(h - lu_h) > 1e-3 * h or t_new != t_target:
                return s, 4, float(total), 0.0
            kq_, kv_, tol_ = c * bt * h * h, c * gm * h, tol * st[5]
            for i in range(nk):
                ah_base[i] = (af * a[i] - am * ah[i]) / (1 - am)
                qb[i] = y[i] + h * y[nk + i] + h * h * ((0.5 - bt) * ah[i] + bt * ah_base[i])
                vb[i] = y[nk + i] + h * ((1 - gm) * ah[i] + gm * ah_base[i])
                an[i] = a_prev[i] if ist[2] else a[i]
        else:
            for i in range(nk):
                qb[i] = q_base[i]
                vb[i] = v_base[i]
                an[i] = a[i]
        for i in range(n):
            Xn[i] = X[i]
        # --- the modified Newton iteration on (an, Xn[nk:])
        ok, it, rate, dn_old, dn_old2, res = False, max_newton, 0.0, -1.0, -1.0, np.inf
        for it1 in range(1, max_newton + 1):
            it = it1
            for i in range(nk):
                q[i] = qb[i] + kq_ * an[i]
                v[i] = vb[i] + kv_ * an[i]
                Xn[i] = q[i]
            residual_real(
                Xn, r, T, g, phi, no, Lc, mass, stiff, ci, cidx, ridx, df, rl, ei, end, m, curv, lenx, pt, tan, M,
                limit, v3, m3, rv, rm, av, eye, p0, Lr,
            )  # fmt: skip
            spatial_core_terms(q, v, ccidx, cLc, cmass, cIloc, cg, cstiff, cM, climit, withM, Mm, V)
            for i in range(nk):
                for k2 in range(nk):
                    W[i, k2] = Mm[i, k2]
                W[i, nk] = V[i] + r[i] + stiff_q[i] * q[i]
            if not gauss_solve(W, nk, nk - nk + 1):
                rate, res = np.inf, np.inf
                break
            res = 0.0
            fin = True
            for i in range(nk):
                r[i] = an[i] - W[i, nk]
                if not abs(r[i]) <= res:
                    res = abs(r[i])
            for i in range(n):
                if not np.isfinite(r[i]):
                    fin = False
            if not fin:
                rate = np.inf
                break
            arrow_lean(DT, Cb, Z, Sinv, blk, pad, r, d, w, t, nv)
            dn = 0.0
            for i in range(nk):
                an[i] -= d[i]
                dn = max(dn, abs(d[i]))
            for i in range(nk, n):
                Xn[i] -= d[i]
            if mode == 2:  # the retry's two-step verdict (two_step_verdict's)
                if dn_old2 >= 0.0:
                    rho = dn / dn_old2 if dn_old2 > 0 else 0.0
                    if rho >= 1:
                        rate = rho
                        break
                    rate = np.sqrt(rho)
                    if rate / (1 - rate) * max(dn, dn_old) <= tol_:
                        ok = True
                        break
                elif dn_old < 0.0 and dn <= 1e-3 * tol_:
                    ok = True
                    break
                dn_old2 = dn_old
            elif dn_old >= 0.0:
                rate = dn / dn_old if dn_old > 0 else 0.0
                if rate >= 1:
                    break
                if rate / (1 - rate) * dn <= tol_:
                    ok = True
                    break
            elif dn <= 1e-3 * tol_:
                ok = True
                break
            dn_old = dn
            if dn == 0:
                ok = True
                break
        if mode != 1:  # the iterate back in place (as the Python iteration leaves it)
            for i in range(nk):
                a[i] = an[i]
            for i in range(n):
                X[i] = Xn[i]
            return 1 if ok else 0, it, rate, res
        # --- an accepted grid step (GeneralizedAlpha._step_impl's bookkeeping)
        total += it
        if not ok:
            return s, 2, float(total), 0.0
        amax = st[5]
        for i in range(nk):
            a_prev[i] = a[i]
            y[i] = qb[i] + kq_ * an[i]
            y[nk + i] = vb[i] + kv_ * an[i]
            ah[i] = ah_base[i] + c * an[i]
            a[i] = an[i]
            amax = max(amax, abs(an[i]))
            Xn[i] = y[i]
        for i in range(n):
            X[i] = Xn[i]
        st[0], st[5] = t_new, amax
        ist[0], ist[2] = k + 1, 1
        out[s, 0] = t_new
        for i in range(2 * nk):
            out[s, 1 + i] = y[i]
        for i in range(nk):
            out[s, 1 + 2 * nk + i] = a[i]
            out[s, 1 + 3 * nk + i] = ah[i]
        for i in range(n):
            out[s, 1 + 4 * nk + i] = X[i]
        if it > refresh_it:
            return s + 1, 1, float(total), 0.0
    return out.shape[0], 3, float(total), 0.0


_NO_ST = np.zeros(6)
_NO_IST = np.zeros(3, dtype=np.int64)
_NO_OUT = np.zeros((1, 1))


def newton_loop(a, X, q_base, v_base, kq, kv, tol, max_newton, T, g, *layout, two_step=False):
    """One attempt (``mode`` 0 of :func:`newton_steps`; ``two_step``: ``mode`` 2, the verdict of
    :func:`vp_model.coupled.newmark_spatial_refresh.two_step_verdict`): modified Newton on (a,
    X[nk:]) in place; ``layout`` the joint matrix's factors (DT, Cb, Z, Sinv, blk, pad) and the
    iteration's arguments (:meth:`~vp_model.coupled.newmark_spatial.SpatialMonolithicNewmark._kernel_args`).
    (converged, iterations, contraction rate, max|r_a|)."""
    z = np.zeros(a.size)
    ok, it, rate, res = newton_steps(
        2 if two_step else 0, _NO_ST, _NO_IST, z, a, z, z, X, q_base, v_base, 0.5, 0.5, 0.5, 0.25, float(kq),
        float(kv), float(tol), int(max_newton), 0, T, g, *layout, _NO_OUT,
    )  # fmt: skip
    return bool(ok), int(it), float(rate), float(res)


def run_steps(st, ist, y, a, ah, a_prev, X, am, af, gm, bt, newton_tol, max_newton, refresh_it, T, g, *layout):
    """Grid steps (``mode`` 1 of :func:`newton_steps`); ``layout`` as :func:`newton_loop`'s, then
    ``out``.  (accepted steps, status, Newton iterations)."""
    *layout, out = layout
    m, status, its, _ = newton_steps(
        1, st, ist, y, a, ah, a_prev, X, a, a, float(am), float(af), float(gm), float(bt), 0.0, 0.0,
        float(newton_tol), int(max_newton), int(refresh_it), T, g, *layout, out,
    )  # fmt: skip
    return int(m), int(status), int(its)

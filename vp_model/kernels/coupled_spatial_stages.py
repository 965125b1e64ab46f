"""The stages of the coupled contact's compiled spatial residual (numba), one lane at a time.

:mod:`vp_model.kernels.coupled_spatial` runs these module-level compiled functions; each has
a numpy twin in :meth:`vp_model.coupled.system.CoupledSystem.residual` that the tests hold it
to (round-off, ``tests/test_coupled_spatial_kernel.py``):

=============================  ===========================================================
stage                          numpy twin
=============================  ===========================================================
:func:`arc_locals`             the core's :func:`vp_model.kinematics.local_kinematics` (with the
                               twist: :func:`vp_model.twist_kinematics.local_kinematics_twist`),
                               a rod's local part of :func:`vp_model.coupled.chain.arc_chain`
:func:`chain_run`              the frame recursion, Eqs. (13)-(15), and the partials of Eq. (2)
                               (:func:`~vp_model.kinematics.chain_kinematics`,
                               :func:`~vp_model.coupled.chain.arc_chain`)
:func:`suffix_forces`          :func:`vp_model.kinematics.generalised_forces`, Eq. (4)
                               (:func:`~vp_model.coupled.chain.chain_forces`)
:func:`hole_rows`              the compatibility rows c_pt, c_t0, c_t1 and the multipliers as
                               wrenches on the rod and on the core
:func:`rod_rows`               the rod curvature rows (E_r J_r kappa h, Eq. (23)) and span
                               length rows (tension T, friction phi of Eqs. (41), (46))
:func:`core_rows`              the core rows: -L E_c J_c q (twist: -L G_c J_c tau) + Q
=============================  ===========================================================

Work arrays per chain of n arcs: locals ``lp`` (n, 3), ``lR`` (n, 3, 3), ``ldp``, ``lw``
(n, 3, 3) (row: coordinate beta, gamma, tau or h) and chain ``p`` (n, 3), ``R`` (n, 3, 3),
``Om``, ``P`` (n, 3, 3) in the base frame.  Real lanes and complex-step lanes share the code
(numba compiles per dtype).  Units: SI (m, rad, N, N m).
"""

from __future__ import annotations

from .jit import njit
from .twist_arc import arc_local

__all__ = ["arc_locals", "chain_run", "suffix_forces", "hole_rows", "rod_rows", "core_rows"]


@njit(error_model="numpy")
def arc_locals(x, idx, Lfix, m, rod, M, limit, a0, a1, lp, lR, ldp, lw):
    """Locals of a chain's arcs a0 <= a < a1 (:func:`~vp_model.kernels.twist_arc.arc_local`):
    ``idx[a]`` = the indices in x of (beta, gamma, tau, span length) (-1: tau = 0, length
    ``Lfix[a]``); a span length is shared by the span's ``m`` arcs (arc length x / m).  The
    core: (beta, gamma[, tau]) and the fixed lengths L_k; a rod (``rod``): (beta, gamma) and
    its span lengths, the third partial row that of the arc length."""
    for a in range(a0, a1):
        b = x[idx[a, 0]]
        g = x[idx[a, 1]]
        t = b * 0.0
        if idx[a, 2] >= 0:
            t = x[idx[a, 2]]
        L = t * 0.0 + Lfix[a]
        if idx[a, 3] >= 0:
            L = x[idx[a, 3]] / m
        arc_local(b, g, t, L, rod, M, limit, a, lp, lR, ldp, lw)


@njit(error_model="numpy")
def chain_run(Rb, pb, ib, a0, n, lp, lR, ldp, lw, nco, p, R, Om, P):
    """The chain's arcs a0 <= a < n (Eqs. (13)-(15), Eq. (2)): arc a0 from the parent frame
    (Rb[ib], pb[ib]), the others from their predecessor; ``nco`` partial rows per arc.  One
    flat loop (no helper call: the cold compile grows with the depth of compiled calls)."""
    for a in range(a0, n):
        Rs, ps, s = (Rb, pb, ib) if a == a0 else (R, p, a - 1)
        for i in range(3):
            r0 = Rs[s, i, 0]
            r1 = Rs[s, i, 1]
            r2 = Rs[s, i, 2]
            p[a, i] = ps[s, i] + (r0 * lp[a, 0] + r1 * lp[a, 1] + r2 * lp[a, 2])
            for c in range(3):
                R[a, i, c] = r0 * lR[a, 0, c] + r1 * lR[a, 1, c] + r2 * lR[a, 2, c]
            for c in range(nco):
                Om[a, c, i] = r0 * lw[a, c, 0] + r1 * lw[a, c, 1] + r2 * lw[a, c, 2]
                P[a, c, i] = r0 * ldp[a, c, 0] + r1 * ldp[a, c, 1] + r2 * ldp[a, c, 2]


@njit(error_model="numpy")
def suffix_forces(n, p, F, Mw, Om, P, nco, Q):
    """Q[a, c] = Om[a, c] . M_a + P[a, c] . F_a (Eq. (4) by suffix sums) for a < n, c < nco: F_a
    = sum_{i >= a} F_i (N), M_a = sum_{i >= a} M_i + (p_i - p_a) x F_i (N m) of the wrenches
    ``F``, ``Mw`` (n, 3) at the arc ends ``p`` (m)."""
    z = p[0, 0] * 0.0 + F[0, 0] * 0.0 + Mw[0, 0] * 0.0
    fx = fy = fz = mx = my = mz = z
    for a in range(n - 1, -1, -1):
        px, py, pz = p[a, 0], p[a, 1], p[a, 2]
        Fx, Fy, Fz = F[a, 0], F[a, 1], F[a, 2]
        fx += Fx
        fy += Fy
        fz += Fz
        mx += Mw[a, 0] + (py * Fz - pz * Fy)
        my += Mw[a, 1] + (pz * Fx - px * Fz)
        mz += Mw[a, 2] + (px * Fy - py * Fx)
        Mx = mx - (py * fz - pz * fy)
        My = my - (pz * fx - px * fz)
        Mz = mz - (px * fy - py * fx)
        for c in range(nco):
            Q[a, c] = (Om[a, c, 0] * Mx + Om[a, c, 1] * My + Om[a, c, 2] * Mz) + (
                P[a, c, 0] * fx + P[a, c, 1] * fy + P[a, c, 2] * fz
            )


@njit(error_model="numpy")
def hole_rows(o, x, j, e, m, df, rl, cp, cR, rp, rR, pt, tan, Fr, Mr, Fc, Mc, react):
    """Rod ``j`` at its ``e`` stations (end of span k at disk k): the rows p_rod - (p_disk +
    R_disk r_hole) (m) and, where a tangent row exists (``tan >= 0``), t_rod . x_disk,
    t_rod . y_disk (-); the rod's station wrenches ``Fr``, ``Mr`` (e m, 3) <- mu (N) and
    nu_0 t x x_disk + nu_1 t x y_disk (N m); with ``react`` the reactions (-mu at the hole
    point, minus the couple) added to the core's frame wrenches ``Fc``, ``Mc`` (S, 3)."""
    z = x[0] * 0.0
    for a in range(e * m):
        for i in range(3):
            Fr[a, i] = z
            Mr[a, i] = z
    for k in range(e):
        a = (k + 1) * m - 1
        d = df[k]
        w0 = cR[d, 0, 0] * rl[0] + cR[d, 0, 1] * rl[1] + cR[d, 0, 2] * rl[2]
        w1 = cR[d, 1, 0] * rl[0] + cR[d, 1, 1] * rl[1] + cR[d, 1, 2] * rl[2]
        w2 = cR[d, 2, 0] * rl[0] + cR[d, 2, 1] * rl[1] + cR[d, 2, 2] * rl[2]
        o[pt[j, k, 0]] = rp[a, 0] - (cp[d, 0] + w0)
        o[pt[j, k, 1]] = rp[a, 1] - (cp[d, 1] + w1)
        o[pt[j, k, 2]] = rp[a, 2] - (cp[d, 2] + w2)
        t0, t1, t2 = rR[a, 0, 2], rR[a, 1, 2], rR[a, 2, 2]
        m0 = m1 = m2 = z + t0 * 0.0 + cR[d, 0, 0] * 0.0
        if tan[j, k, 0] >= 0:
            x0, x1, x2 = cR[d, 0, 0], cR[d, 1, 0], cR[d, 2, 0]
            y0, y1, y2 = cR[d, 0, 1], cR[d, 1, 1], cR[d, 2, 1]
            o[tan[j, k, 0]] = t0 * x0 + t1 * x1 + t2 * x2
            o[tan[j, k, 1]] = t0 * y0 + t1 * y1 + t2 * y2
            n0 = x[tan[j, k, 0]]
            n1 = x[tan[j, k, 1]]
            m0 = n0 * (t1 * x2 - t2 * x1) + n1 * (t1 * y2 - t2 * y1)
            m1 = n0 * (t2 * x0 - t0 * x2) + n1 * (t2 * y0 - t0 * y2)
            m2 = n0 * (t0 * x1 - t1 * x0) + n1 * (t0 * y1 - t1 * y0)
        f0 = x[pt[j, k, 0]]
        f1 = x[pt[j, k, 1]]
        f2 = x[pt[j, k, 2]]
        Fr[a, 0] = f0
        Fr[a, 1] = f1
        Fr[a, 2] = f2
        Mr[a, 0] = m0
        Mr[a, 1] = m1
        Mr[a, 2] = m2
        if react:
            Fc[d, 0] -= f0
            Fc[d, 1] -= f1
            Fc[d, 2] -= f2
            Mc[d, 0] -= (w1 * f2 - w2 * f1) + m0
            Mc[d, 1] -= (w2 * f0 - w0 * f2) + m1
            Mc[d, 2] -= (w0 * f1 - w1 * f0) + m2


@njit(error_model="numpy")
def rod_rows(o, x, j, e, m, T, phi, has_phi, ei, curv, lenx, Q):
    """Rod ``j``'s own rows from its generalised forces ``Q`` (e m, 3) on (beta, gamma, h):
    curvature rows Q - E_r J_r kappa h (N m) and span length rows sum over the span's arcs of
    (Q_h - E_r J_r (beta^2 + gamma^2) / 2) / m - T (+ phi_c of every hole c before the span,
    Eqs. (41), (46)) (N); ``ei`` = E_r J_r (N m^2), ``T`` the rod's tension (N)."""
    for span in range(e):
        h = x[lenx[j, span]] / m
        acc = h * 0.0 + Q[0, 0] * 0.0
        for a in range(span * m, (span + 1) * m):
            b = x[curv[j, a, 0]]
            g = x[curv[j, a, 1]]
            o[curv[j, a, 0]] = Q[a, 0] - ei * b * h
            o[curv[j, a, 1]] = Q[a, 1] - ei * g * h
            acc = acc + (Q[a, 2] - ei * (b * b + g * g) / 2)
        ql = acc / m - T
        if has_phi:
            for c in range(span):
                ql = ql + phi[j, c]
        o[lenx[j, span]] = ql


@njit(error_model="numpy")
def core_rows(o, x, ci, stiff, Q):
    """The core rows -stiff q + Q (N m^2 per unit coordinate); ``stiff`` (S, nq) = L E_c J_c
    (and L G_c J_c for the twist)."""
    for k in range(ci.shape[0]):
        for c in range(ci.shape[1]):
            o[ci[k, c]] = -stiff[k, c] * x[ci[k, c]] + Q[k, c]

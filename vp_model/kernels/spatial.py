"""Compiled (numba) spatial right-hand side of the VP dynamics, Eq. (58), and its Jacobian.

The general (two bending planes) right-hand side of :class:`vp_model.dynamics.system.VPDynamics`
(``_terms_general`` + ``rhs_batch``) costs ~0.7-1 ms per call in numpy on the prototype's
8 frames (16 unknowns): call overhead again.  :func:`_rhs` is the same computation as one
compiled function with scalar loops, generic over float64 / complex128:

* the chain of :func:`vp_model.kinematics.chain_kinematics` (``local_kinematics`` with the
  series functions of :func:`vp_model.kinematics.series_functions`: Taylor for |w| < 0.1,
  closed forms above), the partial velocities of
  :func:`vp_model.kinematics.partial_velocity_matrices` and the mass matrix
  M_wgt = sum_i m_i V_i^T V_i + (R_i^T W_i)^T diag(I_i) (R_i^T W_i) (upper triangle, mirrored);
* the bias accelerations of :func:`vp_model.dynamics.kinematics.chain_bias_accelerations`
  (``series_derivatives``: Taylor for |w| < 1), the gyroscopic moments of Eq. (55) and gravity;
* the elastic forces of Eqs. (23)-(29) (NaN where a rod's 1 - k delta <= 0);
* every tensioned rod's paper contact (:func:`vp_model.contact.actuation_loads` with q-dot:
  contact directions from the next subsegment's bending plane, the 6-row augmented least
  squares of :func:`vp_model.contact.ls_operator`, the affine map and the fixed-iteration
  friction rule with sat(d-dot / d_sat));
* :func:`vp_model.kinematics.generalised_forces` (suffix sums) and the solve M a = V by
  Gaussian elimination (pivots on real parts).

:func:`_jac` is the complex-step Jacobian (2 n lanes X + i h e_k in a compiled loop).

Not compiled (numpy path): tolerance-mode friction (``Friction.tol``), the planar general
chain (``planar=True, fast_planar=False``; the planar kernel of :mod:`vp_model.kernels.planar` serves
planar runs) and subclasses with their own terms (:mod:`vp_model.coupled`).

Wiring: :func:`for_dynamics` returns (kernel or None, note) for a ``VPDynamics``; its
``rhs``/``jac`` already dispatch to ``self.kernel`` when ``kernel.supports(T)``.  Tested
against the numpy path in ``tests/test_kernels_spatial.py``.

About 770 lines in one module: the right-hand side is one compiled function (its kinematics,
mass matrix, bias accelerations and contact terms share every intermediate), and numba's
on-disk cache is checked against the caller's source file only, so the Jacobian kernel and
the right-hand side it calls must sit in one module.
"""

from __future__ import annotations

import math
import time

import numpy as np

from . import planar as _kernels
from ..newton import COMPLEX_STEP
from ..series import TERMS, TERMS_SMALL, taylor_matrix

__all__ = ["SpatialKernel", "for_dynamics", "compile_seconds"]

_FUNCS: dict = {}
_COMPILE_S: dict = {}
#: C, S, A, B, dS, dA (kinematics, |w| < 0.1)
_MAT_K = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1)], TERMS_SMALL)
#: C, S, A, B, S', A', B', S'', A'' (bias accelerations, |w| < 1)
_MAT_B = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (3, 1), (1, 2), (2, 2)], TERMS)
_KMIN = 1e-9


def compile_seconds() -> dict:
    """Wall seconds of the first call of each spatial kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


def _gauss(K, B):
    """Solve K X = B in place (X in B), partial pivoting on |Re|."""
    n = K.shape[0]
    m = B.shape[1]
    for k in range(n):
        p = k
        best = abs(K[k, k].real)
        for i in range(k + 1, n):
            v = abs(K[i, k].real)
            if v > best:
                best = v
                p = i
        if p != k:
            for j in range(n):
                tmp = K[k, j]
                K[k, j] = K[p, j]
                K[p, j] = tmp
            for j in range(m):
                tmp = B[k, j]
                B[k, j] = B[p, j]
                B[p, j] = tmp
        piv = K[k, k]
        for i in range(k + 1, n):
            f = K[i, k] / piv
            if f != 0:
                for j in range(k + 1, n):
                    K[i, j] -= f * K[k, j]
                for j in range(m):
                    B[i, j] -= f * B[k, j]
    for k in range(n - 1, -1, -1):
        for j in range(m):
            s = B[k, j]
            for i in range(k + 1, n):
                s -= K[k, i] * B[i, j]
            B[k, j] = s / K[k, k]


def _terms(X, T, P, I):
    """(M_wgt (2 S, 2 S), V_wgt (2 S, 1)) at the state X = [q.ravel(), q-dot.ravel()] (real or complex)."""
    S = I[0]
    R = I[1]
    nm = I[2]
    n_iter = I[3]
    ntk = I[4]
    ntb = I[5]
    L = P[0:S]
    o = S
    holes = P[o:o + 2 * R].reshape((R, 2))
    o += 2 * R
    core_ej = P[o:o + S]
    o += S
    rod_ej = P[o:o + S * R].reshape((S, R))
    o += S * R
    mass = P[o:o + S]
    o += S
    Iloc = P[o:o + 3 * S].reshape((S, 3))
    o += 3 * S
    Fg = P[o:o + 3 * S].reshape((S, 3))
    o += 3 * S
    matk = P[o:o + 6 * ntk].reshape((ntk, 6))
    o += 6 * ntk
    matb = P[o:o + 9 * ntb].reshape((ntb, 9))
    o += 9 * ntb
    mu = P[o]
    d_sat = P[o + 1]
    reg = P[o + 2]
    rod_end = I[6:6 + R]
    rod_nc = I[6 + R:6 + 2 * R]
    rod_contact = I[6 + 2 * R:6 + 2 * R + R * nm].reshape((R, nm))

    dt = X.dtype
    zero = X[0] * 0.0
    n = 2 * S
    # ---- local kinematics (Eqs. (9)-(12), kinematics.local_kinematics) -------------------
    p_loc = np.empty((S, 3), dtype=dt)
    R_loc = np.empty((S, 3, 3), dtype=dt)
    dp = np.empty((S, 2, 3), dtype=dt)
    wl = np.empty((S, 2, 3), dtype=dt)
    for m in range(S):
        b = X[2 * m]
        g = X[2 * m + 1]
        Lm = L[m]
        w = (b * b + g * g) * Lm * Lm
        if abs(w) < 0.1:
            C = zero
            Sf = zero
            A = zero
            B = zero
            dS = zero
            dA = zero
            pw = zero + 1.0
            for k in range(ntk):
                C = C + pw * matk[k, 0]
                Sf = Sf + pw * matk[k, 1]
                A = A + pw * matk[k, 2]
                B = B + pw * matk[k, 3]
                dS = dS + pw * matk[k, 4]
                dA = dA + pw * matk[k, 5]
                pw = pw * w
        else:
            th = np.sqrt(w)
            C = np.cos(th)
            sn = np.sin(th)
            Sf = sn / th
            A = (1 - C) / w
            B = (th - sn) / (th * w)
            dS = (C - Sf) / (2 * w)
            dA = (Sf / 2 - A) / w
        f1 = Lm * Lm * A
        s = Lm * Sf
        f1z = Lm ** 4 * dA
        sz = Lm ** 3 * dS
        p_loc[m, 0] = b * f1
        p_loc[m, 1] = g * f1
        p_loc[m, 2] = s
        R_loc[m, 0, 0] = 1 - b * b * f1
        R_loc[m, 0, 1] = -b * g * f1
        R_loc[m, 0, 2] = b * s
        R_loc[m, 1, 0] = -b * g * f1
        R_loc[m, 1, 1] = 1 - g * g * f1
        R_loc[m, 1, 2] = g * s
        R_loc[m, 2, 0] = -b * s
        R_loc[m, 2, 1] = -g * s
        R_loc[m, 2, 2] = C
        dp[m, 0, 0] = f1 + 2 * b * b * f1z
        dp[m, 0, 1] = 2 * b * g * f1z
        dp[m, 0, 2] = 2 * b * sz
        dp[m, 1, 0] = 2 * b * g * f1z
        dp[m, 1, 1] = f1 + 2 * g * g * f1z
        dp[m, 1, 2] = 2 * g * sz
        BL2 = B * Lm * Lm
        AL = A * Lm
        wl[m, 0, 0] = -BL2 * b * g * Lm
        wl[m, 0, 1] = (1 - BL2 * g * g) * Lm
        wl[m, 0, 2] = -AL * g * Lm
        wl[m, 1, 0] = (-1 + BL2 * b * b) * Lm
        wl[m, 1, 1] = BL2 * b * g * Lm
        wl[m, 1, 2] = AL * b * Lm
    # ---- chain (Eqs. (13)-(15)) and partial velocities ----------------------------------
    Rf = np.empty((S, 3, 3), dtype=dt)
    Rp = np.empty((S, 3, 3), dtype=dt)
    p = np.empty((S, 3), dtype=dt)
    Om = np.empty((S, 2, 3), dtype=dt)
    Pp = np.empty((S, 2, 3), dtype=dt)
    Rc = np.empty((3, 3), dtype=dt)
    for i in range(3):
        for j in range(3):
            Rc[i, j] = zero + (1.0 if i == j else 0.0)
    pc0 = zero
    pc1 = zero
    pc2 = zero
    for m in range(S):
        for i in range(3):
            for j in range(3):
                Rp[m, i, j] = Rc[i, j]
        pc0 = pc0 + Rc[0, 0] * p_loc[m, 0] + Rc[0, 1] * p_loc[m, 1] + Rc[0, 2] * p_loc[m, 2]
        pc1 = pc1 + Rc[1, 0] * p_loc[m, 0] + Rc[1, 1] * p_loc[m, 1] + Rc[1, 2] * p_loc[m, 2]
        pc2 = pc2 + Rc[2, 0] * p_loc[m, 0] + Rc[2, 1] * p_loc[m, 1] + Rc[2, 2] * p_loc[m, 2]
        p[m, 0] = pc0
        p[m, 1] = pc1
        p[m, 2] = pc2
        for a in range(2):
            for i in range(3):
                Om[m, a, i] = Rc[i, 0] * wl[m, a, 0] + Rc[i, 1] * wl[m, a, 1] + Rc[i, 2] * wl[m, a, 2]
                Pp[m, a, i] = Rc[i, 0] * dp[m, a, 0] + Rc[i, 1] * dp[m, a, 1] + Rc[i, 2] * dp[m, a, 2]
        for i in range(3):
            r0 = Rc[i, 0]
            r1 = Rc[i, 1]
            r2 = Rc[i, 2]
            for j in range(3):
                Rf[m, i, j] = r0 * R_loc[m, 0, j] + r1 * R_loc[m, 1, j] + r2 * R_loc[m, 2, j]
        for i in range(3):
            for j in range(3):
                Rc[i, j] = Rf[m, i, j]
    # ---- mass matrix M = sum_i m_i V_i^T V_i + Wl_i^T diag(I_i) Wl_i -----------------------
    # V_i[:, k] = P_k + Omega_k x (p_i - p_m(k)),  Wl_i[:, k] = R_i^T Omega_k  (m(k) <= i)
    Vi = np.empty((3, n), dtype=dt)
    Wi = np.empty((3, n), dtype=dt)
    M = np.zeros((n, n), dtype=dt)
    for i in range(S):
        nk = 2 * (i + 1)
        for k in range(nk):
            m = k // 2
            a = k % 2
            d0 = p[i, 0] - p[m, 0]
            d1 = p[i, 1] - p[m, 1]
            d2 = p[i, 2] - p[m, 2]
            o0 = Om[m, a, 0]
            o1 = Om[m, a, 1]
            o2 = Om[m, a, 2]
            Vi[0, k] = Pp[m, a, 0] + o1 * d2 - o2 * d1
            Vi[1, k] = Pp[m, a, 1] + o2 * d0 - o0 * d2
            Vi[2, k] = Pp[m, a, 2] + o0 * d1 - o1 * d0
            for ax in range(3):
                Wi[ax, k] = Rf[i, 0, ax] * o0 + Rf[i, 1, ax] * o1 + Rf[i, 2, ax] * o2
        mi = mass[i]
        I0 = Iloc[i, 0]
        I1 = Iloc[i, 1]
        I2 = Iloc[i, 2]
        for k in range(nk):
            for l in range(k, nk):
                M[k, l] += (mi * (Vi[0, k] * Vi[0, l] + Vi[1, k] * Vi[1, l] + Vi[2, k] * Vi[2, l])
                            + I0 * Wi[0, k] * Wi[0, l] + I1 * Wi[1, k] * Wi[1, l] + I2 * Wi[2, k] * Wi[2, l])
    for k in range(n):
        for l in range(k + 1, n):
            M[l, k] = M[k, l]
    # ---- velocities and bias accelerations (dynamics_kinematics) -------------------------
    wm = np.empty((S, 3), dtype=dt)
    um = np.empty((S, 3), dtype=dt)
    om = np.empty((S, 3), dtype=dt)
    v = np.empty((S, 3), dtype=dt)
    for m in range(S):
        bd = X[n + 2 * m]
        gd = X[n + 2 * m + 1]
        for i in range(3):
            wm[m, i] = Om[m, 0, i] * bd + Om[m, 1, i] * gd
            um[m, i] = Pp[m, 0, i] * bd + Pp[m, 1, i] * gd
    c_om0 = zero
    c_om1 = zero
    c_om2 = zero
    c_u0 = zero
    c_u1 = zero
    c_u2 = zero
    c_x0 = zero
    c_x1 = zero
    c_x2 = zero
    for m in range(S):
        c_om0 = c_om0 + wm[m, 0]
        c_om1 = c_om1 + wm[m, 1]
        c_om2 = c_om2 + wm[m, 2]
        om[m, 0] = c_om0
        om[m, 1] = c_om1
        om[m, 2] = c_om2
        c_u0 = c_u0 + um[m, 0]
        c_u1 = c_u1 + um[m, 1]
        c_u2 = c_u2 + um[m, 2]
        # cumsum(wm x p)
        c_x0 = c_x0 + (wm[m, 1] * p[m, 2] - wm[m, 2] * p[m, 1])
        c_x1 = c_x1 + (wm[m, 2] * p[m, 0] - wm[m, 0] * p[m, 2])
        c_x2 = c_x2 + (wm[m, 0] * p[m, 1] - wm[m, 1] * p[m, 0])
        v[m, 0] = c_u0 + (c_om1 * p[m, 2] - c_om2 * p[m, 1]) - c_x0
        v[m, 1] = c_u1 + (c_om2 * p[m, 0] - c_om0 * p[m, 2]) - c_x1
        v[m, 2] = c_u2 + (c_om0 * p[m, 1] - c_om1 * p[m, 0]) - c_x2
    wdot = np.empty((S, 3), dtype=dt)
    udot = np.empty((S, 3), dtype=dt)
    uh = np.empty(3, dtype=dt)
    wh = np.empty(3, dtype=dt)
    for m in range(S):
        b = X[2 * m]
        g = X[2 * m + 1]
        bd = X[n + 2 * m]
        gd = X[n + 2 * m + 1]
        Lm = L[m]
        L2 = Lm * Lm
        w = (b * b + g * g) * L2
        if abs(w) < 1.0:
            C = zero
            Sf = zero
            A = zero
            B = zero
            S1 = zero
            A1 = zero
            B1 = zero
            S2 = zero
            A2 = zero
            pw = zero + 1.0
            for k in range(ntb):
                C = C + pw * matb[k, 0]
                Sf = Sf + pw * matb[k, 1]
                A = A + pw * matb[k, 2]
                B = B + pw * matb[k, 3]
                S1 = S1 + pw * matb[k, 4]
                A1 = A1 + pw * matb[k, 5]
                B1 = B1 + pw * matb[k, 6]
                S2 = S2 + pw * matb[k, 7]
                A2 = A2 + pw * matb[k, 8]
                pw = pw * w
        else:
            th = np.sqrt(w)
            C = np.cos(th)
            Sf = np.sin(th) / th
            A = (1 - C) / w
            B = (1 - Sf) / w
            S1 = (C - Sf) / (2 * w)
            A1 = (Sf - 2 * A) / (2 * w)
            B1 = (A - 3 * B) / (2 * w)
            S2 = (-Sf / 2 - 3 * S1) / (2 * w)
            A2 = (S1 - 4 * A1) / (2 * w)
        f1 = L2 * L2 * A1
        f2 = L2 * L2 * L2 * A2
        s1 = L2 * Lm * S1
        s2 = L2 * L2 * Lm * S2
        zd = 2 * (b * bd + g * gd)
        zdd = 2 * (bd * bd + gd * gd)
        common = f2 * zd * zd + f1 * zdd
        uh[0] = 2 * bd * f1 * zd + b * common
        uh[1] = 2 * gd * f1 * zd + g * common
        uh[2] = s2 * zd * zd + s1 * zdd
        cc = b * gd - g * bd
        L3c = L2 * Lm * cc
        Bz = B1 * L2 * zd
        wh[0] = L3c * (Bz * b + B * bd)
        wh[1] = L3c * (Bz * g + B * gd)
        wh[2] = L3c * A1 * Lm * zd
        if m > 0:
            q0 = om[m - 1, 0]
            q1 = om[m - 1, 1]
            q2 = om[m - 1, 2]
        else:
            q0 = zero
            q1 = zero
            q2 = zero
        wdot[m, 0] = q1 * wm[m, 2] - q2 * wm[m, 1]
        wdot[m, 1] = q2 * wm[m, 0] - q0 * wm[m, 2]
        wdot[m, 2] = q0 * wm[m, 1] - q1 * wm[m, 0]
        udot[m, 0] = q1 * um[m, 2] - q2 * um[m, 1]
        udot[m, 1] = q2 * um[m, 0] - q0 * um[m, 2]
        udot[m, 2] = q0 * um[m, 1] - q1 * um[m, 0]
        for i in range(3):
            wdot[m, i] += Rp[m, i, 0] * wh[0] + Rp[m, i, 1] * wh[1] + Rp[m, i, 2] * wh[2]
            udot[m, i] += Rp[m, i, 0] * uh[0] + Rp[m, i, 1] * uh[1] + Rp[m, i, 2] * uh[2]
    al = np.empty((S, 3), dtype=dt)
    acc = np.empty((S, 3), dtype=dt)
    sa0 = zero
    sa1 = zero
    sa2 = zero
    su0 = zero
    su1 = zero
    su2 = zero
    sx0 = zero
    sx1 = zero
    sx2 = zero
    sy0 = zero
    sy1 = zero
    sy2 = zero
    for m in range(S):
        sa0 = sa0 + wdot[m, 0]
        sa1 = sa1 + wdot[m, 1]
        sa2 = sa2 + wdot[m, 2]
        al[m, 0] = sa0
        al[m, 1] = sa1
        al[m, 2] = sa2
        su0 = su0 + udot[m, 0]
        su1 = su1 + udot[m, 1]
        su2 = su2 + udot[m, 2]
        # cumsum(wdot x p), cumsum(wm x v)
        sx0 = sx0 + (wdot[m, 1] * p[m, 2] - wdot[m, 2] * p[m, 1])
        sx1 = sx1 + (wdot[m, 2] * p[m, 0] - wdot[m, 0] * p[m, 2])
        sx2 = sx2 + (wdot[m, 0] * p[m, 1] - wdot[m, 1] * p[m, 0])
        sy0 = sy0 + (wm[m, 1] * v[m, 2] - wm[m, 2] * v[m, 1])
        sy1 = sy1 + (wm[m, 2] * v[m, 0] - wm[m, 0] * v[m, 2])
        sy2 = sy2 + (wm[m, 0] * v[m, 1] - wm[m, 1] * v[m, 0])
        acc[m, 0] = (su0 + (sa1 * p[m, 2] - sa2 * p[m, 1]) - sx0
                     + (om[m, 1] * v[m, 2] - om[m, 2] * v[m, 1]) - sy0)
        acc[m, 1] = (su1 + (sa2 * p[m, 0] - sa0 * p[m, 2]) - sx1
                     + (om[m, 2] * v[m, 0] - om[m, 0] * v[m, 2]) - sy1)
        acc[m, 2] = (su2 + (sa0 * p[m, 1] - sa1 * p[m, 0]) - sx2
                     + (om[m, 0] * v[m, 1] - om[m, 1] * v[m, 0]) - sy2)
    # ---- frame wrenches: gravity - m a, Eq. (55) moments ----------------------------------
    F = np.empty((S, 3), dtype=dt)
    Mt = np.empty((S, 3), dtype=dt)
    bl = np.empty(3, dtype=dt)
    ob = np.empty(3, dtype=dt)
    for s_ in range(S):
        for ax in range(3):
            F[s_, ax] = Fg[s_, ax] - mass[s_] * acc[s_, ax]
            ob[ax] = Rf[s_, 0, ax] * om[s_, 0] + Rf[s_, 1, ax] * om[s_, 1] + Rf[s_, 2, ax] * om[s_, 2]
            bl[ax] = Rf[s_, 0, ax] * al[s_, 0] + Rf[s_, 1, ax] * al[s_, 1] + Rf[s_, 2, ax] * al[s_, 2]
        i0 = Iloc[s_, 0] * ob[0]
        i1 = Iloc[s_, 1] * ob[1]
        i2 = Iloc[s_, 2] * ob[2]
        m0 = -(Iloc[s_, 0] * bl[0] + (ob[1] * i2 - ob[2] * i1))
        m1 = -(Iloc[s_, 1] * bl[1] + (ob[2] * i0 - ob[0] * i2))
        m2 = -(Iloc[s_, 2] * bl[2] + (ob[0] * i1 - ob[1] * i0))
        for ax in range(3):
            Mt[s_, ax] = Rf[s_, ax, 0] * m0 + Rf[s_, ax, 1] * m1 + Rf[s_, ax, 2] * m2
    # ---- actuation (contact.actuation_loads with q-dot) -----------------------------------
    for j in range(R):
        Tj = T[j]
        if Tj == 0.0:
            continue
        hx = holes[j, 0]
        hy = holes[j, 1]
        en = rod_end[j]
        nc = rod_nc[j]
        zn0 = Rf[en, 0, 2]
        zn1 = Rf[en, 1, 2]
        zn2 = Rf[en, 2, 2]
        rn0 = Rf[en, 0, 0] * hx + Rf[en, 0, 1] * hy
        rn1 = Rf[en, 1, 0] * hx + Rf[en, 1, 1] * hy
        rn2 = Rf[en, 2, 0] * hx + Rf[en, 2, 1] * hy
        Tend = zero + Tj
        if nc > 0:
            pn0 = p[en, 0] + rn0 - hx
            pn1 = p[en, 1] + rn1 - hy
            pn2 = p[en, 2] + rn2
            cn = np.empty(6, dtype=dt)
            cn[0] = zn0
            cn[1] = zn1
            cn[2] = zn2
            cn[3] = pn1 * zn2 - pn2 * zn1
            cn[4] = pn2 * zn0 - pn0 * zn2
            cn[5] = pn0 * zn1 - pn1 * zn0
            Am = np.empty((6, nc), dtype=dt)
            cc_ = np.empty((nc, 6), dtype=dt)
            rcv = np.empty((nc, 3), dtype=dt)
            fro2 = 0.0
            for a in range(nc):
                c = rod_contact[j, a]
                bq = X[2 * (c + 1)]
                gq = X[2 * (c + 1) + 1]
                k2 = bq * bq + gq * gq
                if k2.real > _KMIN * _KMIN:
                    kk = np.sqrt(k2)
                    cph = bq / kk
                    sph = gq / kk
                else:
                    cph = zero + 1.0
                    sph = zero
                f0 = Rf[c, 0, 0] * cph + Rf[c, 0, 1] * sph
                f1_ = Rf[c, 1, 0] * cph + Rf[c, 1, 1] * sph
                f2_ = Rf[c, 2, 0] * cph + Rf[c, 2, 1] * sph
                r0 = Rf[c, 0, 0] * hx + Rf[c, 0, 1] * hy
                r1 = Rf[c, 1, 0] * hx + Rf[c, 1, 1] * hy
                r2 = Rf[c, 2, 0] * hx + Rf[c, 2, 1] * hy
                rcv[a, 0] = r0
                rcv[a, 1] = r1
                rcv[a, 2] = r2
                pr0 = p[c, 0] + r0 - hx
                pr1 = p[c, 1] + r1 - hy
                pr2 = p[c, 2] + r2
                Am[0, a] = f0
                Am[1, a] = f1_
                Am[2, a] = f2_
                Am[3, a] = pr1 * f2_ - pr2 * f1_
                Am[4, a] = pr2 * f0 - pr0 * f2_
                Am[5, a] = pr0 * f1_ - pr1 * f0
                z0 = Rf[c, 0, 2]
                z1 = Rf[c, 1, 2]
                z2 = Rf[c, 2, 2]
                cc_[a, 0] = z0
                cc_[a, 1] = z1
                cc_[a, 2] = z2
                cc_[a, 3] = pr1 * z2 - pr2 * z1
                cc_[a, 4] = pr2 * z0 - pr0 * z2
                cc_[a, 5] = pr0 * z1 - pr1 * z0
                for e in range(6):
                    fro2 += Am[e, a].real ** 2
            fro = math.sqrt(fro2)
            aa = fro / math.sqrt(6.0 * nc)
            dd = -(reg * fro) ** 2 / aa
            nK = 6 + nc
            K = np.zeros((nK, nK), dtype=dt)
            Bm = np.zeros((nK, 6), dtype=dt)
            for r in range(6):
                K[r, r] = zero + aa
                Bm[r, r] = zero + 1.0
                for a in range(nc):
                    K[r, 6 + a] = Am[r, a]
                    K[6 + a, r] = Am[r, a]
            for a in range(nc):
                K[6 + a, 6 + a] = zero + dd
            _gauss(K, Bm)
            # X = Bm[6:, :]; f_T = X (T c_n - b_T0), b_T0 = [0, 0, T, 0, 0, 0]
            fT = np.empty(nc, dtype=dt)
            gn = np.empty(nc, dtype=dt)
            for a in range(nc):
                s = zero
                t = zero
                for e in range(6):
                    s = s + Bm[6 + a, e] * (Tj * cn[e])
                    t = t + Bm[6 + a, e] * cn[e]
                s = s - Bm[6 + a, 2] * Tj
                fT[a] = s
                gn[a] = t
            f = fT.copy()
            ffr = np.zeros(nc, dtype=dt)
            has_fr = False
            if mu > 0:
                H = np.empty((nc, nc), dtype=dt)
                for a in range(nc):
                    for b_ in range(nc):
                        s = zero
                        for e in range(6):
                            s = s + Bm[6 + a, e] * cc_[b_, e]
                        H[a, b_] = s - gn[a]
                musig = np.empty(nc, dtype=dt)
                for a in range(nc):
                    cf = rod_contact[j, a]
                    ddot = zero
                    for m in range(cf + 1, en + 1):
                        ddot = ddot + L[m] * (X[n + 2 * m] * hx + X[n + 2 * m + 1] * hy)
                    if abs(ddot.real) <= d_sat:
                        sv = ddot / d_sat
                    elif ddot.real > 0:
                        sv = zero + 1.0
                    else:
                        sv = zero - 1.0
                    musig[a] = mu * sv
                for it in range(1, n_iter + 1):
                    if has_fr:
                        for a in range(nc):
                            s = fT[a]
                            for b_ in range(nc):
                                s = s + H[a, b_] * ffr[b_]
                            f[a] = s
                    if it == n_iter:
                        break
                    for a in range(nc):
                        fa = f[a]
                        if fa.real < 0:
                            fa = -fa
                        elif fa.real == 0:
                            fa = fa * 0.0
                        ffr[a] = musig[a] * fa
                    has_fr = True
            if not has_fr:
                for a in range(nc):
                    ffr[a] = zero
            for a in range(nc):
                c = rod_contact[j, a]
                z0 = Rf[c, 0, 2]
                z1 = Rf[c, 1, 2]
                z2 = Rf[c, 2, 2]
                v0 = -ffr[a] * z0
                v1 = -ffr[a] * z1
                v2 = -ffr[a] * z2
                F[c, 0] += f[a] * Am[0, a] + v0
                F[c, 1] += f[a] * Am[1, a] + v1
                F[c, 2] += f[a] * Am[2, a] + v2
                Mt[c, 0] += rcv[a, 1] * v2 - rcv[a, 2] * v1
                Mt[c, 1] += rcv[a, 2] * v0 - rcv[a, 0] * v2
                Mt[c, 2] += rcv[a, 0] * v1 - rcv[a, 1] * v0
                Tend = Tend - ffr[a]
        e0 = -Tend * zn0
        e1 = -Tend * zn1
        e2 = -Tend * zn2
        F[en, 0] += e0
        F[en, 1] += e1
        F[en, 2] += e2
        Mt[en, 0] += rn1 * e2 - rn2 * e1
        Mt[en, 1] += rn2 * e0 - rn0 * e2
        Mt[en, 2] += rn0 * e1 - rn1 * e0
    # ---- generalised forces (kinematics.generalised_forces) + elastic ----------------------
    Q = np.empty((n, 1), dtype=dt)
    fs0 = zero
    fs1 = zero
    fs2 = zero
    ms0 = zero
    ms1 = zero
    ms2 = zero
    for m in range(S - 1, -1, -1):
        F0 = F[m, 0]
        F1 = F[m, 1]
        F2 = F[m, 2]
        fs0 = fs0 + F0
        fs1 = fs1 + F1
        fs2 = fs2 + F2
        ms0 = ms0 + Mt[m, 0] + (p[m, 1] * F2 - p[m, 2] * F1)
        ms1 = ms1 + Mt[m, 1] + (p[m, 2] * F0 - p[m, 0] * F2)
        ms2 = ms2 + Mt[m, 2] + (p[m, 0] * F1 - p[m, 1] * F0)
        mm0 = ms0 - (p[m, 1] * fs2 - p[m, 2] * fs1)
        mm1 = ms1 - (p[m, 2] * fs0 - p[m, 0] * fs2)
        mm2 = ms2 - (p[m, 0] * fs1 - p[m, 1] * fs0)
        b = X[2 * m]
        g = X[2 * m + 1]
        ej = zero + core_ej[m]
        bad = False
        for j in range(R):
            den = 1.0 - b * holes[j, 0] - g * holes[j, 1]
            if den.real <= 0:
                bad = True
            ej = ej + rod_ej[m, j] / den
        if bad:
            ej = zero + np.nan
        le = L[m] * ej
        for a in range(2):
            Q[2 * m + a, 0] = (Om[m, a, 0] * mm0 + Om[m, a, 1] * mm1 + Om[m, a, 2] * mm2
                               + Pp[m, a, 0] * fs0 + Pp[m, a, 1] * fs1 + Pp[m, a, 2] * fs2)
        Q[2 * m, 0] += -le * b
        Q[2 * m + 1, 0] += -le * g
    return M, Q


def _rhs(X, T, P, I):
    """X-dot (4 S,) at the state X = [q.ravel(), q-dot.ravel()] (real or complex): M a = V solved."""
    M, Q = _terms(X, T, P, I)
    _gauss(M, Q)
    n = M.shape[0]
    out = np.empty(2 * n, dtype=X.dtype)
    for i in range(n):
        out[i] = X[n + i]
        out[n + i] = Q[i, 0]
    return out


def _forcing_jac(X, T, P, I, h, lanes):
    """(M_wgt (n, n) at the real state X, dV_wgt/dX (n, 2 n)) by the complex step over the
    first ``lanes`` of the 2 n lanes X + i h e_k (columns beyond are zero): the linearisation's
    K = -dV/dq and C = -dV/dq-dot (vp_model.dynamics.modes), with no solve by M (which a lumping with
    massless frames leaves singular)."""
    nn = X.shape[0]
    n = nn // 2
    M0, _ = _terms(X, T, P, I)
    D = np.zeros((n, nn))
    Xc = np.empty(nn, dtype=np.complex128)
    for k in range(min(lanes, nn)):
        for i in range(nn):
            Xc[i] = X[i]
        Xc[k] = X[k] + 1j * h
        _, Q = _terms(Xc, T, P, I)
        for i in range(n):
            D[i, k] = Q[i, 0].imag / h
    return M0, D


def _jac(X, T, P, I, h):
    nn = X.shape[0]
    J = np.empty((nn, nn))
    Xc = np.empty(nn, dtype=np.complex128)
    for k in range(nn):
        for i in range(nn):
            Xc[i] = X[i]
        Xc[k] = X[k] + 1j * h
        f = _rhs(Xc, T, P, I)
        for i in range(nn):
            J[i, k] = f[i].imag / h
    return J


def _compiled():
    """The njit-compiled kernels (compiled or loaded from the disk cache on first use)."""
    if _FUNCS:
        return _FUNCS
    from .jit import njit as jit

    g = globals()
    g["_gauss"] = jit(_gauss)
    g["_terms"] = jit(_terms)
    g["_rhs"] = jit(_rhs)
    _FUNCS["rhs"] = g["_rhs"]
    _FUNCS["jac"] = jit(_jac)
    _FUNCS["forcing_jac"] = jit(_forcing_jac)
    return _FUNCS


class SpatialKernel:
    """The compiled spatial right-hand side of one :class:`vp_model.dynamics.system.VPDynamics`.

    ``frames``, ``gravity`` (3,) and ``friction`` as ``VPDynamics``; the state is X = [q.ravel(),
    q-dot.ravel()] (4 S,) as ``VPDynamics(planar=False)``.  Parameters packed once:
    P = [L, holes, E_c J_c, E_r J_r, m, I_loc, m g, series coefficients, mu, d_sat, reg],
    I = [S, R, max contacts, friction iterations, series terms (2), end frames, contact
    counts, contact frames].
    """

    def __init__(self, frames, gravity, friction):
        L = np.ascontiguousarray(frames.lengths_m, dtype=float)
        S = L.size
        holes = np.asarray(frames.holes_m, dtype=float)
        R = holes.shape[0]
        ends = np.asarray(frames.rod_end_frames, dtype=np.int64)
        contacts = [np.asarray(frames.contact_frames(j), dtype=np.int64) for j in range(R)]
        nc = np.array([c.size for c in contacts], dtype=np.int64)
        ncmax = max(1, int(nc.max(initial=0)))
        cmat = np.zeros((R, ncmax), dtype=np.int64)
        for j, c in enumerate(contacts):
            cmat[j, :c.size] = c
        m = np.asarray(frames.mass_kg, dtype=float)
        g = np.asarray(gravity, dtype=float)
        self.closed = friction.tol is None
        self.S, self.R = S, R
        self.P = np.concatenate([L, holes.ravel(), np.asarray(frames.core_ej, dtype=float),
                                 np.asarray(frames.rod_ej, dtype=float).ravel(), m,
                                 np.asarray(frames.inertia_kg_m2, dtype=float).ravel(),
                                 (m[:, None] * g[None, :]).ravel(), _MAT_K.ravel(), _MAT_B.ravel(),
                                 [float(friction.mu), float(friction.d_sat_m_s),
                                  float(max(friction.contact_regularization, 1e-12))]])
        self.I = np.concatenate([np.array([S, R, ncmax, int(friction.iterations), _MAT_K.shape[0],
                                           _MAT_B.shape[0]], dtype=np.int64), ends, nc, cmat.ravel()]
                                ).astype(np.int64)
        f = _compiled()
        self._rhs = f["rhs"]
        self._jac = f["jac"]
        self._warm()

    def _warm(self) -> None:
        if "spatial_rhs" in _COMPILE_S:
            return
        X = np.zeros(4 * self.S)
        T = np.zeros(self.R)
        t0 = time.perf_counter()
        self._rhs(X, T, self.P, self.I)
        t1 = time.perf_counter()
        self._jac(X, T, self.P, self.I, COMPLEX_STEP)
        t2 = time.perf_counter()
        _COMPILE_S["spatial_rhs"] = t1 - t0
        _COMPILE_S["spatial_jac"] = t2 - t1

    def supports(self, tensions) -> bool:
        """Inside the closed form: no tension, or fixed-iteration friction."""
        return bool(self.closed or not np.any(np.asarray(tensions) != 0))

    def rhs(self, X, tensions) -> np.ndarray:
        """X-dot (4 S,) for one state (real, or complex for a complex-step lane)."""
        X = np.asarray(X)
        dt = np.complex128 if np.iscomplexobj(X) else np.float64
        return self._rhs(np.ascontiguousarray(X, dtype=dt), np.asarray(tensions, dtype=float), self.P, self.I)

    def jac(self, X, tensions) -> np.ndarray:
        """d X-dot / d X (4 S, 4 S) by the complex step inside the kernel."""
        return self._jac(np.ascontiguousarray(X, dtype=float), np.asarray(tensions, dtype=float), self.P, self.I,
                         COMPLEX_STEP)

    def forcing_jacobian(self, X, tensions, rates: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(M_wgt (2 S, 2 S), dV_wgt / dX (2 S, 4 S)) at the real state X, by the complex step
        inside the kernel (:func:`vp_model.dynamics.modes.linearise`: K = -dV/dq, C = -dV/dq-dot);
        ``rates=False`` leaves the q-dot columns zero (not computed)."""
        X = np.ascontiguousarray(X, dtype=float)
        lanes = X.size if rates else X.size // 2
        return _compiled()["forcing_jac"](X, np.asarray(tensions, dtype=float), self.P, self.I, COMPLEX_STEP, lanes)


def for_dynamics(frames, gravity, friction, *, planar: bool, fast: bool, custom: bool, backend: str = "numba"):
    """(kernel or None, note or None) for a ``VPDynamics`` on the general (spatial) chain.

    The one-line hook in ``VPDynamics.__init__`` (the branch ``elif not self.fast and not
    custom``)::

        self.kernel, self.kernel_note = kernels_spatial.for_dynamics(fr, self.gravity, self.friction,
            planar=self.planar, fast=self.fast, custom=custom, backend=backend)
    """
    if custom:
        return None, None
    if fast:
        return None, None
    if planar:
        return None, "planar general chain (fast_planar=False): numpy path"
    if backend == "numpy":
        return None, None
    return SpatialKernel(frames, gravity, friction), None

"""Compiled (numba) static kernels of the VP model: the residual, its Jacobian and Newton.

:func:`vp_model.statics.solve.solve_static` on the paper's contact spends ~1 ms (zero actuation)
to ~7 ms (rod 2-2 at 30 N with friction) in numpy calls of ~1 us each on 8-element arrays,
per Newton iteration a batched complex-step evaluation of the whole model.  Here the same
computation is one compiled function per Newton attempt:

* :func:`_residual` -- the planar static residual Q(beta) = Q_el + Q_gr + Q_act of
  :meth:`vp_model.model.VPModel.generalised_forces` (``planar=True``) for one state: the
  planar chain in chord form (as :mod:`vp_model.kernels.planar`), the elastic law of Eqs. (23)-(29)
  (NaN where a rod's 1 - k delta <= 0, as :func:`vp_model.loads.elastic_forces`), gravity,
  and every tensioned rod's end force and, with ``contacts``, the paper contact: the
  augmented least squares of :func:`vp_model.contact.ls_operator` (regularisation floored at
  1e-12), the affine map of :func:`vp_model.contact.affine_contact_map` and the
  fixed-iteration friction rule of :func:`vp_model.contact.friction_fixed_point` with the
  static sign rule sat(d / scale) (sgn(d) for scale 0) on the sliding displacements of
  Eq. (46);
* :func:`_residual_spatial` -- the same with both bending planes (``planar=False``): the
  chain of :func:`vp_model.kinematics.chain_kinematics`, contact directions from the next
  subsegment's bending plane, the 6-row least squares, the suffix sums of
  :func:`vp_model.kinematics.generalised_forces`;
* :func:`_lanes` -- the complex-step Jacobian (lanes x + i h e_k, exact to round-off), the
  same derivative the numpy path takes;
* :func:`_newton` -- :func:`vp_model.newton.newton_solve` transcribed (same convergence test,
  step cap, backtracking and round-off floor; Gaussian elimination with partial pivoting in
  place of LAPACK), so a Newton attempt costs one Python call; the one entry point for
  Newton and the Jacobian of both kinds.

Both residuals are compiled once, for complex128 (real states carry zero imaginary parts).
The numpy path stays the reference (``tests/test_kernels_static.py``).  Outside the kernels'
closed form the statics use the numpy path: tolerance-mode friction (``Friction.tol``) and
the iterative contact method.

Whether it is used is :mod:`vp_model.backend`'s decision (``VPOptions.backend``).

About 1150 lines in one module: numba's on-disk cache is checked against the caller's source
file only, so the residuals and the Newton loop that calls them must sit in one module (a
residual in another file could change without the Newton kernel's cache noticing), and each
residual is one compiled function whose terms share every intermediate.
"""

from __future__ import annotations

import math
import time

import numpy as np

from . import planar as _kernels
from ..newton import COMPLEX_STEP, NewtonReport
from ..series import TERMS, TERMS_SMALL, taylor_matrix

__all__ = ["StaticKernel", "static_kernel", "SOLVES", "compile_seconds"]

_FUNCS: dict = {}
_COMPILE_S: dict = {}
_CACHE: dict = {}
_BY_ID: dict = {}
#: Newton attempts that ran on the kernel in this process (read by the tests).
SOLVES = 0
_MAT = taylor_matrix([(1, 0), (1, 1), (1, 2)], TERMS)
#: C, S, A, B, dS, dA of the spatial chain (vp_model.kinematics: Taylor for |w| < 0.1)
_MAT_K = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1)], TERMS_SMALL)
_KMIN = 1e-9  # 1/m, as vp_model.contact


def compile_seconds() -> dict:
    """Wall seconds of the first call of each static kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


# ---------------------------------------------------------------------------------------------
# the kernels (plain Python, compiled by numba.njit on first use)
# ---------------------------------------------------------------------------------------------
def _gauss(K, B):
    """Solve K X = B in place (X in B), partial pivoting on |Re|; False if a pivot is zero."""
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
        if piv == 0:
            return False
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
    return True


def _residual(beta, T, g2, P, I, contacts, record, rec):
    """Q (S,) of the planar statics at beta (real or complex); see :class:`StaticKernel` for the
    packed parameters P (float) and I (int).  With ``record`` (real beta) the contact solution and
    the frame positions go to ``rec``."""
    S = I[1]
    R = I[2]
    nm = I[3]
    n_iter = I[4]
    nt = I[5]
    L = P[0:S]
    hx_all = P[S:S + R]
    core_ej = P[S + R:2 * S + R]
    o = 2 * S + R
    rod_ej = P[o:o + S * R].reshape((S, R))
    o += S * R
    mat = P[o:o + 3 * nt].reshape((nt, 3))
    o += 3 * nt
    mu = P[o]
    sscale = P[o + 1]
    reg = P[o + 2]
    rod_end = I[6:6 + R]
    rod_nc = I[6 + R:6 + 2 * R]
    rod_contact = I[6 + 2 * R:6 + 2 * R + R * nm].reshape((R, nm))
    # record layout: f (R nm) | ffr (R nm) | hist (R (n_iter + 1) nm) | T_end (R) | eq (R) | pos (S 2)
    o_hist = 2 * R * nm
    o_tend = o_hist + R * (n_iter + 1) * nm
    o_eq = o_tend + R
    o_pos = o_eq + R

    zero = beta[0] * 0.0
    W = np.empty((12, S), dtype=beta.dtype)
    theta = W[0]
    Theta = W[1]
    sig = W[2]
    s1 = W[3]
    sn = W[4]
    cn = W[5]
    posx = W[6]
    posz = W[7]
    Q = W[8]
    My = W[9]
    acc = zero
    for i in range(S):
        th_i = beta[i] * L[i]
        theta[i] = th_i
        acc = acc + th_i
        Theta[i] = acc
        h = 0.5 * th_i
        mu_i = acc - h
        sn[i] = np.sin(mu_i)
        cn[i] = np.cos(mu_i)
        w = h * h
        if abs(w) < 1.0:
            a0 = zero
            a1 = zero
            pw = zero + 1.0
            for k in range(nt):
                a0 = a0 + pw * mat[k, 0]
                a1 = a1 + pw * mat[k, 1]
                pw = pw * w
            sig[i] = a0
            s1[i] = a1
        else:
            th = np.sqrt(w)
            C = np.cos(th)
            Sv = np.sin(th) / th
            sig[i] = Sv
            s1[i] = (C - Sv) / (2 * w)
    # stacked linear partials G (2S, S) of the frame positions (chord form), lower triangle
    G = np.empty((2 * S, S), dtype=beta.dtype)
    px = zero
    pz = zero
    for m in range(S):
        Ls = L[m] * sig[m]
        ux = cn[m] * Ls
        uz = -sn[m] * Ls
        px = px + sn[m] * Ls
        pz = pz + cn[m] * Ls
        posx[m] = px
        posz[m] = pz
        dgm = 0.5 * L[m] * L[m] * 2.0 * (0.5 * theta[m]) * s1[m]
        for k in range(m):          # k < m: G[m, k] = G[m - 1, k] + u_m L_k
            G[m, k] = G[m - 1, k] + ux * L[k]
            G[S + m, k] = G[S + m - 1, k] + uz * L[k]
        D = 0.5 * L[m]
        G[m, m] = ux * D + sn[m] * dgm
        G[S + m, m] = uz * D + cn[m] * dgm
    if record:
        for m in range(S):
            rec[o_pos + 2 * m] = posx[m].real
            rec[o_pos + 2 * m + 1] = posz[m].real
    F = np.empty(2 * S, dtype=beta.dtype)
    for r in range(2 * S):
        F[r] = zero + g2[r]
    # elastic (planar: gamma = 0), NaN per subsegment as vp_model.loads.elastic_forces
    for i in range(S):
        ej = zero + core_ej[i]
        bad = False
        for j in range(R):
            den = 1.0 - beta[i] * hx_all[j]
            if den.real <= 0:
                bad = True
            ej = ej + rod_ej[i, j] / den
        if bad:
            ej = zero + np.nan
        Q[i] = -(L[i] * ej) * beta[i]
        My[i] = zero
    for j in range(R):
        Tj = T[j]
        if Tj == 0.0:
            continue
        hx = hx_all[j]
        nc = rod_nc[j] if contacts else 0
        end = rod_end[j]
        ni = nc + 1
        V = np.empty((10, ni), dtype=beta.dtype)
        s_ = V[0]
        c_ = V[1]
        lever = V[2]
        la = V[3]
        fT = V[4]
        f = V[5]
        ffr = V[6]
        musig = V[7]
        for a in range(ni):
            fidx = rod_contact[j, a] if a < nc else end
            th = Theta[fidx]
            sa = np.sin(th)
            ca = np.cos(th)
            s_[a] = sa
            c_[a] = ca
            prx = posx[fidx] + hx * ca - hx
            prz = posz[fidx] - hx * sa
            lever[a] = prz * sa - prx * ca
            la[a] = prz * ca + prx * sa
        Tend = zero + Tj
        if nc > 0:
            fro2 = 0.0
            for a in range(nc):
                fro2 += c_[a].real ** 2 + s_[a].real ** 2 + la[a].real ** 2
            fro = math.sqrt(fro2)
            aa = fro / math.sqrt(3.0 * nc)
            dd = -(reg * fro) ** 2 / aa
            n = 3 + nc
            K = np.zeros((n, n), dtype=beta.dtype)
            B = np.zeros((n, 3), dtype=beta.dtype)
            for r in range(3):
                K[r, r] = aa
                B[r, r] = 1.0
            for a in range(nc):
                K[0, 3 + a] = c_[a]
                K[3 + a, 0] = c_[a]
                K[1, 3 + a] = -s_[a]
                K[3 + a, 1] = -s_[a]
                K[2, 3 + a] = la[a]
                K[3 + a, 2] = la[a]
                K[3 + a, 3 + a] = dd
            if not _gauss(K, B):
                for i in range(S):
                    Q[i] = zero + np.nan
                return Q.copy()
            v0 = Tj * s_[nc]
            v1 = Tj * c_[nc] - Tj
            v2 = Tj * lever[nc]
            for a in range(nc):
                fT[a] = B[3 + a, 0] * v0 + B[3 + a, 1] * v1 + B[3 + a, 2] * v2
                f[a] = fT[a]
                ffr[a] = zero
            has_fr = False
            n_done = 1
            if record:
                for a in range(nc):
                    rec[o_hist + j * (n_iter + 1) * nm + a] = f[a].real
            if mu > 0:
                H = np.empty((nc, nc), dtype=beta.dtype)
                for a in range(nc):
                    gn = B[3 + a, 0] * s_[nc] + B[3 + a, 1] * c_[nc] + B[3 + a, 2] * lever[nc]
                    for b in range(nc):
                        H[a, b] = B[3 + a, 0] * s_[b] + B[3 + a, 1] * c_[b] + B[3 + a, 2] * lever[b] - gn
                # sliding displacements d_c = sum_{m=c+1}^{end} L_m hx beta_m (Eq. (46)), sign rule
                for a in range(nc):
                    cf = rod_contact[j, a]
                    dsl = zero
                    for m in range(cf + 1, end + 1):
                        dsl = dsl + L[m] * hx * beta[m]
                    if sscale == 0.0:
                        if dsl.real > 0:
                            sv = zero + 1.0
                        elif dsl.real < 0:
                            sv = zero - 1.0
                        else:
                            sv = zero
                    elif abs(dsl.real) <= sscale:
                        sv = dsl / sscale
                    elif dsl.real > 0:
                        sv = zero + 1.0
                    else:
                        sv = zero - 1.0
                    musig[a] = mu * sv
                for it in range(1, n_iter + 1):
                    if has_fr:
                        for a in range(nc):
                            s = fT[a]
                            for b in range(nc):
                                s = s + H[a, b] * ffr[b]
                            f[a] = s
                        if record:
                            for a in range(nc):
                                rec[o_hist + (j * (n_iter + 1) + it - 1) * nm + a] = f[a].real
                        n_done = it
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
            for a in range(nc):
                cf = rod_contact[j, a]
                F[cf] += f[a] * c_[a] - ffr[a] * s_[a]
                F[S + cf] -= f[a] * s_[a] + ffr[a] * c_[a]
                My[cf] += hx * ffr[a]
                Tend = Tend - ffr[a]
            if record:
                # rod equilibrium residual |A f + b|, b = b_T0 - T_end c_n - sum_c ffr_c c_c
                e0 = zero - Tend * s_[nc]
                e1 = zero + Tj - Tend * c_[nc]
                e2 = zero - Tend * lever[nc]
                for a in range(nc):
                    e0 = e0 + c_[a] * f[a] - ffr[a] * s_[a]
                    e1 = e1 - s_[a] * f[a] - ffr[a] * c_[a]
                    e2 = e2 + la[a] * f[a] - ffr[a] * lever[a]
                rec[o_eq + j] = math.sqrt(e0.real ** 2 + e1.real ** 2 + e2.real ** 2)
                rec[o_hist + (j * (n_iter + 1) + n_iter) * nm] = n_done
                for a in range(nc):
                    rec[j * nm + a] = f[a].real
                    rec[R * nm + j * nm + a] = ffr[a].real
        F[end] -= Tend * s_[nc]
        F[S + end] -= Tend * c_[nc]
        My[end] += hx * Tend
        if record:
            rec[o_tend + j] = Tend.real
    # Q += My @ T (T[i, k] = L_k, k <= i) + G^T F
    out = np.empty(S, dtype=beta.dtype)
    acc = zero
    for k in range(S - 1, -1, -1):
        acc = acc + My[k]
        s = Q[k] + acc * L[k]
        for r in range(k, S):
            s = s + F[r] * G[r, k] + F[S + r] * G[S + r, k]
        out[k] = s
    return out


def _residual_spatial(x, T, g3, P, I, contacts, record, rec):
    """Q (2 S,) of the spatial statics at q = x.reshape(S, 2) (complex128), as
    :meth:`vp_model.model.VPModel.generalised_forces` with ``planar=False``; packed parameters
    and record layout in :class:`StaticKernel`."""
    S = I[1]
    R = I[2]
    nm = I[3]
    n_iter = I[4]
    ntk = I[5]
    L = P[0:S]
    o = S
    holes = P[o:o + 2 * R].reshape((R, 2))
    o += 2 * R
    core_ej = P[o:o + S]
    o += S
    rod_ej = P[o:o + S * R].reshape((S, R))
    o += S * R
    matk = P[o:o + 6 * ntk].reshape((ntk, 6))
    o += 6 * ntk
    mu = P[o]
    sscale = P[o + 1]
    reg = P[o + 2]
    rod_end = I[6:6 + R]
    rod_nc = I[6 + R:6 + 2 * R]
    rod_contact = I[6 + 2 * R:6 + 2 * R + R * nm].reshape((R, nm))
    o_hist = 2 * R * nm
    o_tend = o_hist + R * (n_iter + 1) * nm
    o_eq = o_tend + R
    o_pos = o_eq + R
    o_rod = o_pos + 3 * S

    dt = x.dtype
    zero = x[0] * 0.0
    n = 2 * S
    # ---- chain (kinematics.local_kinematics / chain_kinematics) ----------------------------
    Rf = np.empty((S, 3, 3), dtype=dt)
    p = np.empty((S, 3), dtype=dt)
    Om = np.empty((S, 2, 3), dtype=dt)
    Pp = np.empty((S, 2, 3), dtype=dt)
    Rc = np.empty((3, 3), dtype=dt)
    Rl = np.empty((3, 3), dtype=dt)
    dpl = np.empty((2, 3), dtype=dt)
    wll = np.empty((2, 3), dtype=dt)
    for i in range(3):
        for j in range(3):
            Rc[i, j] = zero + (1.0 if i == j else 0.0)
    pc0 = zero
    pc1 = zero
    pc2 = zero
    for m in range(S):
        b = x[2 * m]
        g = x[2 * m + 1]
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
        pl0 = b * f1
        pl1 = g * f1
        pl2 = s
        Rl[0, 0] = 1 - b * b * f1
        Rl[0, 1] = -b * g * f1
        Rl[0, 2] = b * s
        Rl[1, 0] = -b * g * f1
        Rl[1, 1] = 1 - g * g * f1
        Rl[1, 2] = g * s
        Rl[2, 0] = -b * s
        Rl[2, 1] = -g * s
        Rl[2, 2] = C
        dpl[0, 0] = f1 + 2 * b * b * f1z
        dpl[0, 1] = 2 * b * g * f1z
        dpl[0, 2] = 2 * b * sz
        dpl[1, 0] = 2 * b * g * f1z
        dpl[1, 1] = f1 + 2 * g * g * f1z
        dpl[1, 2] = 2 * g * sz
        BL2 = B * Lm * Lm
        AL = A * Lm
        wll[0, 0] = -BL2 * b * g * Lm
        wll[0, 1] = (1 - BL2 * g * g) * Lm
        wll[0, 2] = -AL * g * Lm
        wll[1, 0] = (-1 + BL2 * b * b) * Lm
        wll[1, 1] = BL2 * b * g * Lm
        wll[1, 2] = AL * b * Lm
        pc0 = pc0 + Rc[0, 0] * pl0 + Rc[0, 1] * pl1 + Rc[0, 2] * pl2
        pc1 = pc1 + Rc[1, 0] * pl0 + Rc[1, 1] * pl1 + Rc[1, 2] * pl2
        pc2 = pc2 + Rc[2, 0] * pl0 + Rc[2, 1] * pl1 + Rc[2, 2] * pl2
        p[m, 0] = pc0
        p[m, 1] = pc1
        p[m, 2] = pc2
        for a in range(2):
            for i in range(3):
                Om[m, a, i] = Rc[i, 0] * wll[a, 0] + Rc[i, 1] * wll[a, 1] + Rc[i, 2] * wll[a, 2]
                Pp[m, a, i] = Rc[i, 0] * dpl[a, 0] + Rc[i, 1] * dpl[a, 1] + Rc[i, 2] * dpl[a, 2]
        for i in range(3):
            r0 = Rc[i, 0]
            r1 = Rc[i, 1]
            r2 = Rc[i, 2]
            for j in range(3):
                Rf[m, i, j] = r0 * Rl[0, j] + r1 * Rl[1, j] + r2 * Rl[2, j]
        for i in range(3):
            for j in range(3):
                Rc[i, j] = Rf[m, i, j]
    if record:
        for m in range(S):
            for ax in range(3):
                rec[o_pos + 3 * m + ax] = p[m, ax].real
    F = np.empty((S, 3), dtype=dt)
    Mt = np.empty((S, 3), dtype=dt)
    for m in range(S):
        for ax in range(3):
            F[m, ax] = zero + g3[3 * m + ax]
            Mt[m, ax] = zero
    # ---- actuation (contact.actuation_loads, static sign rule) ------------------------------
    for j in range(R):
        Tj = T[j]
        if Tj == 0.0:
            continue
        hx = holes[j, 0]
        hy = holes[j, 1]
        en = rod_end[j]
        nc = rod_nc[j] if contacts else 0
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
                bq = x[2 * (c + 1)]
                gq = x[2 * (c + 1) + 1]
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
            if not _gauss(K, Bm):
                out = np.empty(n, dtype=dt)
                for i in range(n):
                    out[i] = zero + np.nan
                return out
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
            n_done = 1
            if record:
                for a in range(nc):
                    rec[o_hist + j * (n_iter + 1) * nm + a] = f[a].real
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
                    dsl = zero
                    for m in range(cf + 1, en + 1):
                        dsl = dsl + L[m] * (x[2 * m] * hx + x[2 * m + 1] * hy)
                    if sscale == 0.0:
                        if dsl.real > 0:
                            sv = zero + 1.0
                        elif dsl.real < 0:
                            sv = zero - 1.0
                        else:
                            sv = zero
                    elif abs(dsl.real) <= sscale:
                        sv = dsl / sscale
                    elif dsl.real > 0:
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
                        if record:
                            for a in range(nc):
                                rec[o_hist + (j * (n_iter + 1) + it - 1) * nm + a] = f[a].real
                        n_done = it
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
                if record:
                    base = o_rod + (j * (nm + 1) + a) * 3
                    rec[base] = -(f[a] * Am[0, a] + v0).real
                    rec[base + 1] = -(f[a] * Am[1, a] + v1).real
                    rec[base + 2] = -(f[a] * Am[2, a] + v2).real
            if record:
                # |A f + b|, b = b_T0 - T_end c_n - sum_c ffr_c c_c (6 rows)
                e2 = 0.0
                for e in range(6):
                    v = (Tj if e == 2 else 0.0) - Tend * cn[e]
                    for a in range(nc):
                        v = v + Am[e, a] * f[a] - ffr[a] * cc_[a, e]
                    e2 += v.real ** 2
                rec[o_eq + j] = math.sqrt(e2)
                rec[o_hist + (j * (n_iter + 1) + n_iter) * nm] = n_done
                for a in range(nc):
                    rec[j * nm + a] = f[a].real
                    rec[R * nm + j * nm + a] = ffr[a].real
        e0 = -Tend * zn0
        e1 = -Tend * zn1
        e2_ = -Tend * zn2
        F[en, 0] += e0
        F[en, 1] += e1
        F[en, 2] += e2_
        Mt[en, 0] += rn1 * e2_ - rn2 * e1
        Mt[en, 1] += rn2 * e0 - rn0 * e2_
        Mt[en, 2] += rn0 * e1 - rn1 * e0
        if record:
            rec[o_tend + j] = Tend.real
            base = o_rod + (j * (nm + 1) + nc) * 3
            rec[base] = -e0.real
            rec[base + 1] = -e1.real
            rec[base + 2] = -e2_.real
    # ---- generalised forces (kinematics.generalised_forces) + elastic ----------------------
    Q = np.empty(n, dtype=dt)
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
        b = x[2 * m]
        g = x[2 * m + 1]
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
            Q[2 * m + a] = (Om[m, a, 0] * mm0 + Om[m, a, 1] * mm1 + Om[m, a, 2] * mm2
                            + Pp[m, a, 0] * fs0 + Pp[m, a, 1] * fs1 + Pp[m, a, 2] * fs2)
        Q[2 * m] += -le * b
        Q[2 * m + 1] += -le * g
    return Q


def _eval(x, T, g2, P, I, contacts, record, rec):
    """The residual of the kernel's kind: I[0] = 0 planar (:func:`_residual`), 1 spatial."""
    if I[0] == 1:
        return _residual_spatial(x, T, g2, P, I, contacts, record, rec)
    return _residual(x, T, g2, P, I, contacts, record, rec)


def _lanes(x, h, T, g2, P, I, contacts, rec, J, r):
    """Complex-step lanes at x: J[:, k] = Im Q(x + i h e_k) / h, r = Re Q(x + i h e_0)."""
    n = x.shape[0]
    off = I.shape[0] < 0      # False, typed boolean: a literal False would compile one more specialisation
    Xc = np.empty(n, dtype=np.complex128)
    for k in range(n):
        for i in range(n):
            Xc[i] = x[i]
        Xc[k] = x[k] + 1j * h
        f = _eval(Xc, T, g2, P, I, contacts, off, rec)
        for i in range(n):
            J[i, k] = f[i].imag / h
        if k == 0:
            for i in range(n):
                r[i] = f[i].real


def _norm(r, scale):
    """max |r| / scale, inf when not finite (as newton_solve's norm)."""
    v = 0.0
    for i in range(r.shape[0]):
        a = abs(r[i])
        if a != a:
            return math.inf
        if a > v:
            v = a
    v = v / scale
    return v if math.isfinite(v) else math.inf


def _newton(x0, T, g2, P, I, contacts, ctrl, max_iterations, rec, Jout):
    """:func:`vp_model.newton.newton_solve` transcribed; returns (x, status, iterations, residual).

    ctrl = [scale, tol, max_step, floor, h].  status: 0 converged, 1 converged to the round-off
    floor, 2 singular Jacobian, 3 line search failed, 4 no convergence in ``max_iterations``.
    The final x is recorded into ``rec`` (:func:`_residual` with ``record``); ``Jout`` (n + 1, n)
    receives the last Jacobian and residual (with ``max_iterations`` 0: those at x0).  One entry
    point for the Newton loop and the Jacobian: numba optimises the linked residual once per
    entry point, so every extra entry adds its compile time.
    """
    off = I.shape[0] < 0      # False and not off True, typed boolean (no literal specialisations)
    scale = ctrl[0]
    tol = ctrl[1]
    max_step = ctrl[2]
    floor = ctrl[3]
    h = ctrl[4]
    n = x0.shape[0]
    x = x0.copy()
    J = np.empty((n, n))
    r = np.empty(n)
    Jt = np.empty((n, n))
    rt = np.empty(n)
    Kc = np.empty((n, n))
    dx = np.empty((n, 1))
    x_try = np.empty(n)
    Xc = np.empty(n, dtype=np.complex128)
    _lanes(x, h, T, g2, P, I, contacts, rec, J, r)
    res = math.inf
    status = 4
    iters = max_iterations
    for it in range(max_iterations + 1):
        res = _norm(r, scale)
        if res <= tol:
            status = 0
            iters = it
            break
        if it == max_iterations:
            break
        for i in range(n):
            dx[i, 0] = -r[i]
            for k in range(n):
                Kc[i, k] = J[i, k]
        if not _gauss(Kc, dx):
            status = 2
            iters = it
            break
        big = 0.0
        for i in range(n):
            a = abs(dx[i, 0])
            if a != a:
                big = a
                break
            if a > big:
                big = a
        if big > max_step:
            fac = max_step / big
            for i in range(n):
                dx[i, 0] *= fac
        for i in range(n):
            x_try[i] = x[i] + dx[i, 0]
        _lanes(x_try, h, T, g2, P, I, contacts, rec, Jt, rt)
        have = True
        t = 1.0
        nt = _norm(rt, scale)
        while not nt <= (1 - 1e-4 * t) * res and t >= 1e-6:
            t *= 0.5
            for i in range(n):
                x_try[i] = x[i] + t * dx[i, 0]
                Xc[i] = x_try[i]
            rr = _eval(Xc, T, g2, P, I, contacts, off, rec)
            for i in range(n):
                rt[i] = rr[i].real
            nt = _norm(rt, scale)
            have = False
        if t < 1e-6 and not nt < res:
            if res <= floor * tol:
                status = 1
                iters = it
            else:
                status = 3
                iters = it + 1
            break
        for i in range(n):
            x[i] = x_try[i]
        if have:
            for i in range(n):
                r[i] = rt[i]
                for k in range(n):
                    J[i, k] = Jt[i, k]
        else:
            _lanes(x, h, T, g2, P, I, contacts, rec, J, r)
    for i in range(n):
        Xc[i] = x[i]
        Jout[n, i] = r[i]
        for k in range(n):
            Jout[i, k] = J[i, k]
    _eval(Xc, T, g2, P, I, contacts, not off, rec)
    return x, status, iters, res


def _compiled():
    """The njit-compiled kernels (compiled or loaded from the disk cache on first use)."""
    if _FUNCS:
        return _FUNCS
    from .jit import njit as jit

    g = globals()
    for name in ("_gauss", "_residual", "_residual_spatial", "_eval", "_lanes", "_norm"):
        g[name] = jit(g[name])
    _FUNCS["residual"] = g["_residual"]
    _FUNCS["residual_spatial"] = g["_residual_spatial"]
    _FUNCS["newton"] = jit(_newton)
    return _FUNCS


def _message(status: int, it: int, res: float, tol: float, floor: float, max_iterations: int) -> str:
    if status == 0:
        return "converged"
    if status == 1:
        return f"converged to the round-off floor (residual {res:.3e} 1/m <= {floor:g} tol)"
    if status == 2:
        return "singular Jacobian"
    if status == 3:
        return f"line search failed (residual {res:.3e} 1/m)"
    return f"no convergence in {max_iterations} iterations (residual {res:.3e} 1/m)"


class StaticKernel:
    """The compiled static residual (planar, or with ``spatial`` both bending planes) of one
    model's frames and one friction law.

    Parameters are packed once (few kernel arguments: a call costs ~1 us).  I = [kind (0 planar,
    1 spatial), S, R, max contacts nm, friction iterations, series terms, end frames (R),
    contact counts (R), contact frames (R, nm)]; P planar = [L (S), hole x (R), E_c J_c (S),
    E_r J_r (S R), series coefficients (TERMS 3), mu, static sign scale, regularisation],
    spatial = [L, holes (R 2), E_c J_c, E_r J_r, series coefficients (TERMS_SMALL 6), mu,
    sign scale, regularisation].  Record: f (R nm), f_fr (R nm), history (R (iterations + 1)
    nm, the count last), T_end (R), equilibrium residual (R), positions (S 2 [x, z] planar,
    S 3 spatial), spatial also the forces on the rods (R (nm + 1) 3).
    :meth:`supports` says whether a tension vector is inside the closed form (fixed-iteration
    friction; planar: every tensioned rod's hole in the x-z plane).
    """

    def __init__(self, frames, friction, spatial: bool = False):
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
        scale = max(np.abs(holes).max(initial=0), 1e-30)
        self.frames = frames
        self.friction = friction
        self.spatial = bool(spatial)
        self.in_plane = np.ones(R, bool) if spatial else np.abs(holes[:, 1]) <= 1e-12 * scale
        self.closed = friction.tol is None
        self.S, self.R, self.ncmax = S, R, ncmax
        self.n = 2 * S if spatial else S
        self.contacts = contacts
        self.disks = [np.searchsorted(frames.disk_frames, c) + 1 for c in contacts]
        self.end_disks = [int(np.searchsorted(frames.disk_frames, e) + 1) for e in ends]
        self.names = [r.name for r in frames.design.rods]
        self._n_iter = ni = int(friction.iterations)
        tail = [float(friction.mu), float(friction.static_sign_scale_m),
                float(max(friction.contact_regularization, 1e-12))]
        core, rod = np.asarray(frames.core_ej, dtype=float), np.asarray(frames.rod_ej, dtype=float).ravel()
        if spatial:
            self.P = np.concatenate([L, holes.ravel(), core, rod, _MAT_K.ravel(), tail])
            nt = _MAT_K.shape[0]
        else:
            self.P = np.concatenate([L, holes[:, 0], core, rod, _MAT.ravel(), tail])
            nt = _MAT.shape[0]
        self.I = np.concatenate([np.array([int(spatial), S, R, ncmax, ni, nt], dtype=np.int64), ends, nc,
                                 cmat.ravel()]).astype(np.int64)
        self._o_pos = 2 * R * ncmax + R * (ni + 1) * ncmax + 2 * R
        self._npos = 3 if spatial else 2
        self._nrec = self._o_pos + self._npos * S + (R * (ncmax + 1) * 3 if spatial else 0)
        self._mass = np.asarray(frames.mass_kg, dtype=float)
        self._last = None
        f = _compiled()
        self._residual = f["residual_spatial"] if spatial else f["residual"]
        self._newton = f["newton"]
        self._warm()

    def g2(self, gravity) -> np.ndarray:
        """Frame gravity forces: planar [m g_x; m g_z] (2 S,), spatial (m g).ravel() (3 S,)."""
        g = np.asarray(gravity, dtype=float)
        if self.spatial:
            return (self._mass[:, None] * g[None, :]).ravel()
        return np.concatenate([self._mass * g[0], self._mass * g[2]])

    def _warm(self) -> None:
        """First calls (compile, or load from the on-disk cache), timed once per process and kind."""
        tag = "spatial_" if self.spatial else ""
        if f"static_{tag}newton" in _COMPILE_S:
            return
        x = np.zeros(self.n)
        T = np.zeros(self.R)
        g2 = self.g2(np.zeros(3))
        t0 = time.perf_counter()
        self.residual(x, T, g2)
        t1 = time.perf_counter()
        self.newton(x, T, g2, True, scale=1.0, tol=1e-9, max_iterations=2)
        t2 = time.perf_counter()
        _COMPILE_S[f"static_{tag}residual"] = t1 - t0
        _COMPILE_S[f"static_{tag}newton"] = t2 - t1

    def supports(self, tensions) -> bool:
        T = np.asarray(tensions, dtype=float)
        if not T.any():
            return True
        return bool(self.closed and np.all(self.in_plane[T != 0]))

    def residual(self, x, tensions, g2, contacts: bool = True) -> np.ndarray:
        """Q (n,) at one state (planar beta (S,), spatial q.ravel() (2 S,); real or complex, one
        complex128 compilation serves both)."""
        out = self._residual(np.ascontiguousarray(x, dtype=np.complex128), np.asarray(tensions, dtype=float), g2,
                             self.P, self.I, bool(contacts), False, np.empty(self._nrec))
        return out if np.iscomplexobj(x) else out.real.copy()

    def jacobian(self, x, tensions, g2, contacts: bool = True):
        """(J, r): the complex-step Jacobian dQ/dx (n, n) and the residual, inside the kernel."""
        Jout = np.empty((self.n + 1, self.n))
        ctrl = np.array([1.0, -1.0, 5.0, 100.0, COMPLEX_STEP])
        self._newton(np.array(x, dtype=float), np.asarray(tensions, dtype=float), g2, self.P, self.I,
                     bool(contacts), ctrl, 0, np.empty(self._nrec), Jout)
        return Jout[:-1], Jout[-1]

    def newton(self, x0, tensions, g2, contacts: bool, *, scale: float, tol: float, max_iterations: int,
               max_step: float = 5.0, floor: float = 100.0) -> NewtonReport:
        """One Newton attempt in the kernel (as :func:`vp_model.newton.newton_solve`)."""
        global SOLVES
        SOLVES += 1
        T = np.asarray(tensions, dtype=float)
        rec = np.zeros(self._nrec)
        ctrl = np.array([scale, tol, max_step, floor, COMPLEX_STEP])
        x, status, it, res = self._newton(np.array(x0, dtype=float), T, g2, self.P, self.I, bool(contacts), ctrl,
                                          int(max_iterations), rec, np.empty((self.n + 1, self.n)))
        rep = NewtonReport(x, status <= 1, int(it), float(res), _message(status, it, res, tol, floor, max_iterations))
        self._last = (rep, T, bool(contacts), rec)
        return rep

    def record(self, x, tensions, g2, report: NewtonReport | None = None):
        """(frame positions (S, 3), ContactSolution) at a real state, with contacts.

        ``report`` the last :meth:`newton` result at that state: its recorded solution is reused.
        """
        from ..contact import ContactSolution, RodContact

        T = np.asarray(tensions, dtype=float)
        R, nm, ni, S = self.R, self.ncmax, self._n_iter, self.S
        last = self._last
        if (report is not None and last is not None and last[0] is report and last[2]
                and (last[1] is T or np.array_equal(last[1], T))):
            rec = last[3]
        else:
            rec = np.zeros(self._nrec)
            self._residual(np.ascontiguousarray(x, dtype=np.complex128), T, g2, self.P, self.I, True, True, rec)
        o_hist = 2 * R * nm
        o_tend = o_hist + R * (ni + 1) * nm
        o_pos = self._o_pos
        pos = np.zeros((S, 3))
        if self.spatial:
            pos[:] = rec[o_pos:o_pos + 3 * S].reshape(S, 3)
            on_rods = rec[o_pos + 3 * S:].reshape(R, nm + 1, 3)
        else:
            pz = rec[o_pos:o_pos + 2 * S].reshape(S, 2)
            pos[:, 0], pos[:, 2] = pz[:, 0], pz[:, 1]
        hist = rec[o_hist:o_tend].reshape(R, ni + 1, nm)
        rods = []
        nz = np.flatnonzero(T)
        if nz.size and not self.spatial:
            Theta = np.cumsum(np.asarray(x, dtype=float) * self.P[:S])
        for j in nz:
            c = self.contacts[j]
            nc = c.size
            Tend = float(rec[o_tend + j])
            if self.spatial:
                end_force = on_rods[j, nc].copy()
            else:
                e = int(self.frames.rod_end_frames[j])
                end_force = Tend * np.array([np.sin(Theta[e]), 0.0, np.cos(Theta[e])])
            if nc == 0:
                rods.append(RodContact(self.names[j], np.array([], int), np.array([]), np.array([]),
                                       float(T[j]), float(T[j]), 0.0, np.zeros((0, 0)), 0, True,
                                       forces_on_rod_n=end_force[None, :], end_disk=self.end_disks[j]))
                continue
            f = rec[j * nm:j * nm + nc].copy()
            ffr = rec[R * nm + j * nm:R * nm + j * nm + nc].copy()
            it = int(hist[j, ni, 0])
            if self.spatial:
                on_rod = np.concatenate([on_rods[j, :nc], end_force[None, :]], axis=0)
            else:
                th = Theta[c]
                fhat = np.stack([np.cos(th), np.zeros(nc), -np.sin(th)], -1)
                zc = np.stack([np.sin(th), np.zeros(nc), np.cos(th)], -1)
                Fc = f[:, None] * fhat - ffr[:, None] * zc
                on_rod = np.concatenate([-Fc, end_force[None, :]], axis=0)
            rods.append(RodContact(name=self.names[j], disks=self.disks[j], magnitudes_n=f, friction_n=ffr,
                                   T_base_n=float(T[j]), T_end_n=Tend,
                                   equilibrium_residual=float(rec[o_tend + R + j]),
                                   history_n=hist[j, :it, :nc].copy(), iterations=it, converged=True,
                                   forces_on_rod_n=on_rod, end_disk=self.end_disks[j]))
        return pos, ContactSolution(tuple(rods))

    def contact_forces_on_rods(self, info) -> dict:
        """rod name -> (end disk, 3) forces of the disks on the rod (as vp_model.statics.solve)."""
        out = {name: np.zeros((e, 3)) for name, e in zip(self.names, self.end_disks)}
        for rc in info.rods:
            arr = out[rc.name]
            if rc.disks.size:
                arr[rc.disks - 1] = rc.forces_on_rod_n[:-1]
            arr[rc.end_disk - 1] = rc.forces_on_rod_n[-1]
        return out


def static_kernel(frames, friction, spatial: bool = False) -> StaticKernel:
    """The (cached) :class:`StaticKernel` of frames, a friction law and a kind."""
    spatial = bool(spatial)
    hit = _BY_ID.get((id(frames), id(friction), spatial))
    if hit is not None and hit[0] is frames and hit[1] is friction:
        return hit[2]
    key = (id(frames), friction, spatial)
    k = _CACHE.get(key)
    if k is None or k.frames is not frames:
        if len(_CACHE) > 64:
            _CACHE.clear()
        k = _CACHE[key] = StaticKernel(frames, friction, spatial)
    if len(_BY_ID) > 256:
        _BY_ID.clear()
    _BY_ID[(id(frames), id(friction), spatial)] = (frames, friction, k)
    return k

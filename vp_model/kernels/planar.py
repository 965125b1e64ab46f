"""Compiled (numba) kernels of the VP dynamics: the planar right-hand side and its Jacobian.

The planar right-hand side of Eq. (58) for the paper's dynamic cases (8 unknowns) costs
~45 numpy calls of ~1 us each on 8-element arrays in :mod:`vp_model.dynamics.planar`: call
overhead, not arithmetic.  :func:`planar_rhs` is the same computation as one compiled
function with scalar loops (one implementation, generic over float64 / complex128):

* the planar chain (chord form) of :class:`vp_model.dynamics.planar.PlanarDynamics`:
  the series functions sigma, sigma', sigma'' (Taylor for |w| < 1, closed forms beyond),
  the stacked linear partials G, M_wgt = G^T diag(m) G + T^T diag(I_yy) T, the bias
  accelerations, gravity and the elastic forces of Eqs. (23)-(29);
* every tensioned rod's contact least squares (:func:`vp_model.contact.ls_operator`, the
  same augmented system, factorised once) and the fixed-iteration friction rule of Sec. 6.2
  (:func:`vp_model.contact.friction_fixed_point` with sat(d-dot / d_sat));
* the solve M_wgt a = V_wgt by Gaussian elimination (pivots chosen on real parts, so the
  complex step follows the real run's branch).

:func:`planar_jac` is the complex-step Jacobian inside the kernel: the 2 n lanes
X + i h e_k evaluated in a compiled loop, exact to round-off.

The numpy path (:mod:`vp_model.dynamics.planar`) is kept as the reference these kernels are
tested against (``tests/test_kernels.py``).  Compiled code is cached on disk (:mod:`vp_model.kernels.jit`,
``NUMBA_CACHE_DIR`` to move it): the first process compiles (measured by
:func:`compile_seconds`), later ones load.  Whether it is used at all is
:mod:`vp_model.backend`'s decision.

About 750 lines in one module: the kernel is one compiled function of the whole planar
right-hand side (numba inlines nothing across modules it does not see as one unit, and the
terms share every intermediate), and splitting it would split what the tests compare.  The
fixed-step Newmark loop that calls it (:mod:`vp_model.kernels.newmark`) sits here too:
numba's on-disk cache is checked against the caller's own source file only.

Not compiled here (numpy path): the general spatial chain, tolerance-mode friction
(``Friction.tol``) and rods with holes off the x-z plane.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..newton import COMPLEX_STEP
from ..series import TERMS, taylor_matrix

__all__ = ["PlanarKernel", "compile_seconds"]

_FUNCS: dict = {}
_COMPILE_S: dict = {}

#: (TERMS, 3) power-series coefficients in w of S = c_1, S', S'' (as dynamics_planar)
_MAT = taylor_matrix([(1, 0), (1, 1), (1, 2)], TERMS)


def compile_seconds() -> dict:
    """Wall seconds of the first call of each kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


# ---------------------------------------------------------------------------------------------
# the kernels (plain Python, compiled by numba.njit on first use)
# ---------------------------------------------------------------------------------------------
def _solve_inplace(K, B):
    """Solve K X = B in place (X in B) by Gaussian elimination, pivots on |Re|."""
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


def _planar_terms(beta, bd, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                  mu, n_iter, d_sat, reg, mat, want_q):
    """(M_wgt (S, S), V_wgt (S,)) of the planar chain; see the module text."""
    S = beta.shape[0]
    R = T.shape[0]
    zero = beta[0] * 0.0
    theta = np.empty_like(beta)
    Theta = np.empty_like(beta)
    mu_ = np.empty_like(beta)
    sig = np.empty_like(beta)
    s1 = np.empty_like(beta)
    s2 = np.empty_like(beta)
    acc = zero
    for i in range(S):
        theta[i] = beta[i] * L[i]
        acc = acc + theta[i]
        Theta[i] = acc
        h = 0.5 * theta[i]
        mu_[i] = acc - h
        w = h * h
        if abs(w) < 1.0:
            # Taylor series, one power table (as vp_model.series.taylor)
            a0 = zero
            a1 = zero
            a2 = zero
            pw = zero + 1.0
            for k in range(mat.shape[0]):
                a0 = a0 + pw * mat[k, 0]
                a1 = a1 + pw * mat[k, 1]
                a2 = a2 + pw * mat[k, 2]
                pw = pw * w
            sig[i] = a0
            s1[i] = a1
            s2[i] = a2
        else:
            th = np.sqrt(w)
            C = np.cos(th)
            Sv = np.sin(th) / th
            S1 = (C - Sv) / (2 * w)
            sig[i] = Sv
            s1[i] = S1
            s2[i] = (-Sv / 2 - 3 * S1) / (2 * w)
    sn = np.sin(mu_)
    cn = np.cos(mu_)
    # stacked linear partials G (2S, S): G[r, k] = sum_{m <= i(r)} E[m, k]
    G = np.zeros((2 * S, S), dtype=beta.dtype)
    ux = np.empty_like(beta)
    uz = np.empty_like(beta)
    for m in range(S):
        Ls = L[m] * sig[m]
        ux[m] = cn[m] * Ls
        uz[m] = -sn[m] * Ls
    for m in range(S):
        dgm = 0.5 * L[m] * L[m] * 2.0 * (0.5 * theta[m]) * s1[m]
        for k in range(S):
            if k < m:
                D = L[k]
            elif k == m:
                D = 0.5 * L[m]
            else:
                D = 0.0
            ex = ux[m] * D
            ez = uz[m] * D
            if k == m:
                ex = ex + sn[m] * dgm
                ez = ez + cn[m] * dgm
            if m > 0:
                G[m, k] = G[m - 1, k] + ex
                G[S + m, k] = G[S + m - 1, k] + ez
            else:
                G[m, k] = ex
                G[S + m, k] = ez
    M = np.zeros((S, S), dtype=beta.dtype)
    for a in range(S):
        for b in range(a, S):
            s = zero
            for r in range(S):
                s = s + mass[r] * (G[r, a] * G[r, b] + G[S + r, a] * G[S + r, b])
            # M_rot = T^T diag(Iyy) T, T[i, k] = L_k (k <= i)
            rot = 0.0
            for i in range(b, S):
                rot += Iyy[i]
            s = s + rot * L[a] * L[b]
            M[a, b] = s
            M[b, a] = s
    Q = np.empty_like(beta)
    if not want_q:
        return M, Q
    # bias accelerations [ax; az] (prefix sums) and frame forces F = g2 - m2 acc
    F = np.empty(2 * S, dtype=beta.dtype)
    cx = zero
    cz = zero
    mud_acc = zero
    for m in range(S):
        w = 0.25 * theta[m] * theta[m]
        sig_h = theta[m] * s1[m]
        sig_hh = 2.0 * s1[m] + 4.0 * w * s2[m]
        hd = 0.5 * L[m] * bd[m]
        mud = mud_acc + 0.5 * L[m] * bd[m]
        mud_acc = mud_acc + L[m] * bd[m]
        ce = L[m] * (sig_hh * hd * hd - sig[m] * mud * mud)
        cp = 2.0 * L[m] * sig_h * hd * mud
        cx = cx + sn[m] * ce + cn[m] * cp
        cz = cz + cn[m] * ce - sn[m] * cp
        F[m] = g2[m] - mass[m] * cx
        F[S + m] = g2[S + m] - mass[m] * cz
    # elastic (planar: gamma = 0)
    bad = False
    for i in range(S):
        for j in range(R):
            if (beta[i] * hx_all[j]).real >= 1.0:
                bad = True
    for i in range(S):
        ej = zero + core_ej[i]
        for j in range(R):
            ej = ej + rod_ej[i, j] / (1.0 - beta[i] * hx_all[j])
        if bad:
            ej = zero + np.nan
        Q[i] = -(L[i] * ej) * beta[i]
    My = np.zeros(S, dtype=beta.dtype)
    any_t = False
    for j in range(R):
        if T[j] != 0.0:
            any_t = True
    if any_t:
        posx = np.empty_like(beta)
        posz = np.empty_like(beta)
        px = zero
        pz = zero
        for m in range(S):
            Ls = L[m] * sig[m]
            px = px + sn[m] * Ls
            pz = pz + cn[m] * Ls
            posx[m] = px
            posz[m] = pz
        for j in range(R):
            Tj = T[j]
            if Tj == 0.0:
                continue
            hx = hx_all[j]
            nc = rod_nc[j]
            end = rod_end[j]
            ni = nc + 1
            s_ = np.empty(ni, dtype=beta.dtype)
            c_ = np.empty(ni, dtype=beta.dtype)
            lever = np.empty(ni, dtype=beta.dtype)
            prx = np.empty(ni, dtype=beta.dtype)
            prz = np.empty(ni, dtype=beta.dtype)
            for a in range(ni):
                fidx = rod_contact[j, a] if a < nc else end
                th = Theta[fidx]
                s_[a] = np.sin(th)
                c_[a] = np.cos(th)
                prx[a] = posx[fidx] + hx * c_[a] - hx
                prz[a] = posz[fidx] - hx * s_[a]
                lever[a] = prz[a] * s_[a] - prx[a] * c_[a]
            Tend = zero + Tj
            if nc > 0:
                # A = [cos; -sin; la] (3, nc); augmented system of ls_operator
                la = np.empty(nc, dtype=beta.dtype)
                fro2 = 0.0
                for a in range(nc):
                    la[a] = prz[a] * c_[a] + prx[a] * s_[a]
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
                _solve_inplace(K, B)
                # X = B[3:, :] (nc, 3); f_T = X (T c_n - b_T0), c_n = [s, c, lever] at the end
                v0 = Tj * s_[nc]
                v1 = Tj * c_[nc] - Tj
                v2 = Tj * lever[nc]
                fT = np.empty(nc, dtype=beta.dtype)
                for a in range(nc):
                    fT[a] = B[3 + a, 0] * v0 + B[3 + a, 1] * v1 + B[3 + a, 2] * v2
                f = fT.copy()
                ffr = np.zeros(nc, dtype=beta.dtype)
                has_fr = False
                if mu > 0:
                    # H = X c_c^T - (X c_n) 1^T, c_c = [sin, cos, lever] at the contacts
                    H = np.empty((nc, nc), dtype=beta.dtype)
                    for a in range(nc):
                        gn = B[3 + a, 0] * s_[nc] + B[3 + a, 1] * c_[nc] + B[3 + a, 2] * lever[nc]
                        for b in range(nc):
                            H[a, b] = B[3 + a, 0] * s_[b] + B[3 + a, 1] * c_[b] + B[3 + a, 2] * lever[b] - gn
                    musig = np.empty(nc, dtype=beta.dtype)
                    for a in range(nc):
                        cf = rod_contact[j, a]
                        ddot = zero
                        for m in range(cf + 1, end + 1):
                            ddot = ddot + L[m] * hx * bd[m]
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
                                for b in range(nc):
                                    s = s + H[a, b] * ffr[b]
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
                for a in range(nc):
                    cf = rod_contact[j, a]
                    if has_fr:
                        F[cf] += f[a] * c_[a] - ffr[a] * s_[a]
                        F[S + cf] -= f[a] * s_[a] + ffr[a] * c_[a]
                        My[cf] += hx * ffr[a]
                        Tend = Tend - ffr[a]
                    else:
                        F[cf] += f[a] * c_[a]
                        F[S + cf] -= f[a] * s_[a]
            F[end] -= Tend * s_[nc]
            F[S + end] -= Tend * c_[nc]
            My[end] += hx * Tend
        # Q += My @ T, T[i, k] = L_k (k <= i)
        acc = zero
        for k in range(S - 1, -1, -1):
            acc = acc + My[k]
            Q[k] = Q[k] + acc * L[k]
    for k in range(S):
        s = zero
        for r in range(2 * S):
            s = s + F[r] * G[r, k]
        Q[k] = Q[k] + s
    return M, Q


def _planar_rhs(X, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                mu, n_iter, d_sat, reg, mat):
    S = L.shape[0]
    beta = X[:S].copy()
    bd = X[S:].copy()
    M, Q = _planar_terms(beta, bd, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                         mu, n_iter, d_sat, reg, mat, True)
    B = np.empty((S, 1), dtype=X.dtype)
    for i in range(S):
        B[i, 0] = Q[i]
    _solve_inplace(M, B)
    out = np.empty(2 * S, dtype=X.dtype)
    for i in range(S):
        out[i] = bd[i]
        out[S + i] = B[i, 0]
    return out


def _planar_jac(X, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                mu, n_iter, d_sat, reg, mat, h):
    n = X.shape[0]
    J = np.empty((n, n))
    Xc = np.empty(n, dtype=np.complex128)
    for k in range(n):
        for i in range(n):
            Xc[i] = X[i]
        Xc[k] = X[k] + 1j * h
        f = _rhs_c(Xc, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                   mu, n_iter, d_sat, reg, mat)
        for i in range(n):
            J[i, k] = f[i].imag / h
    return J


# ---------------------------------------------------------------------------------------------
# the fixed-step Newmark loop around the planar RHS (vp_model.kernels.newmark drives it; it sits
# here because numba's cache does not see changes of callees in other files)
# ---------------------------------------------------------------------------------------------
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


def _newmark_loop(y0, a0, ah0, a_prev0, h_prev0, J0, t0, t_bound, H, nsteps, am, af, gamma, beta, newton_tol, max_newton,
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
                    f = _rhs_c(Y, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc,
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
                J = _jac_c(y, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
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
            J = _jac_c(y, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                                mu, n_iter, d_sat, reg, mat, hc)
            counters[4] += 1
            counters[1] += 1
            J_fresh = True
            lu_ok = False
    counters[6] = a_scale
    return count


# ---------------------------------------------------------------------------------------------
# the error-controlled solve_ivp methods RK45 and Radau, compiled around the planar RHS
# (vp_model.kernels.ivp drives them; scipy's solver object gives the start: f0, h0, J0, tolerances)
# ---------------------------------------------------------------------------------------------
def _rms(x, scale):
    s = 0.0
    for i in range(x.shape[0]):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s / x.shape[0])


def _rk45_loop(y0, f0, t0, t_bound, h_abs0, max_step, rtol, atol, A, B, C, E, P, t_eval, Yout, T, L, mass, Iyy,
               g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact, mu, n_iter, d_sat, reg, mat, counters, state,
               t_steps):
    """scipy.integrate.RK45's ``_step_impl`` (Dormand-Prince 5(4), the same error norm, safety 0.9,
    factors 0.2..10, ``min_step`` rule) with its dense output (``P``) at ``t_eval``.  Returns 0 on
    reaching ``t_bound``, -1 if the step fell below ``min_step`` (``state`` = t, y then).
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
    ne = t_eval.shape[0]
    exponent = -1.0 / 5.0
    status = 0
    while t < t_bound:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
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
            t_new = t + h_abs
            if t_new > t_bound:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            for i in range(n):
                K[0, i] = f[i]
            for s in range(1, ns):
                for i in range(n):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * A[s, j]
                    ytmp[i] = y[i] + acc * h
                K[s] = _rhs_c(ytmp, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                              mu, n_iter, d_sat, reg, mat)
            for i in range(n):
                acc = 0.0
                for j in range(ns):
                    acc += K[j, i] * B[j]
                y_new[i] = y[i] + h * acc
            K[ns] = _rhs_c(y_new, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                           mu, n_iter, d_sat, reg, mat)
            counters[0] += ns
            for i in range(n):
                acc = 0.0
                for j in range(ns + 1):
                    acc += K[j, i] * E[j]
                err[i] = acc * h
                scale[i] = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
            en = _rms(err, scale)
            if en < 1.0:
                if en == 0.0:
                    factor = 10.0
                else:
                    factor = min(10.0, 0.9 * en ** exponent)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                if np.isfinite(en):
                    h_abs *= max(0.2, 0.9 * en ** exponent)
                else:
                    h_abs *= 0.2
                rejected = True
                counters[2] += 1
        if status != 0:
            break
        # dense output of the accepted step (RkDenseOutput: y_old + h Q [x, x^2, x^3, x^4], Q = K^T P)
        while ie < ne and t_eval[ie] <= t_new:
            x = (t_eval[ie] - t) / h
            for i in range(n):
                acc = 0.0
                for m in range(P.shape[1]):
                    qm = 0.0
                    for j in range(ns + 1):
                        qm += K[j, i] * P[j, m]
                    acc += qm * x ** (m + 1)
                Yout[ie, i] = y[i] + h * acc
            ie += 1
        for i in range(n):
            y[i] = y_new[i]
            f[i] = K[ns, i]
        t = t_new
        if counters[1] < t_steps.shape[0]:
            t_steps[int(counters[1])] = t
        counters[1] += 1
    counters[3] = ie
    state[0] = t
    state[1] = h_abs
    for i in range(n):
        state[2 + i] = y[i]
    return status


def _radau_factor(h_abs, h_abs_old, error_norm, error_norm_old):
    """scipy's ``predict_factor`` (Hairer-Wanner IV.8); ``h_abs_old`` < 0 means None."""
    if error_norm_old < 0.0 or h_abs_old < 0.0 or error_norm == 0.0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** 0.25
    if error_norm == 0.0:
        return np.inf
    return min(1.0, multiplier) * error_norm ** -0.25


def _radau_loop(y0, f0, J0, t0, t_bound, h_abs0, max_step, rtol, atol, newton_tol, Cc, E, TT, TI, PP, mu_re, mu_c,
                t_eval, Yout, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact, mu, n_iter,
                d_sat, reg, mat, hc, counters, state, t_steps):
    """scipy.integrate.Radau's ``_step_impl`` (Radau IIA order 5: the simplified Newton on the
    transformed collocation system with one real and one complex LU, its error estimate and
    step rule, Jacobian reuse) with its dense output at ``t_eval``; the Jacobian is the kernel's
    complex step.  Returns 0 on reaching ``t_bound``, -1 if the step fell below ``min_step``.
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
    W = np.empty((3, n))
    F = np.empty((3, n))
    dW = np.empty((3, n))
    fr = np.empty(n)
    fc = np.empty(n, dtype=np.complex128)
    dwr = np.empty(n)
    dwc = np.empty(n, dtype=np.complex128)
    ytmp = np.empty(n)
    y_new = np.empty(n)
    scale = np.empty(n)
    ze = np.empty(n)
    rhs_e = np.empty(n)
    error = np.empty(n)
    ie = int(counters[5])
    ne = t_eval.shape[0]
    status = 0
    maxit = 6
    while t < t_bound:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        h_abs_stored = h_abs                # scipy's self.h_abs (before clipping): next h_abs_old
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
            t_new = t + h_abs
            if t_new > t_bound:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            if not have_sol:
                for k in range(3):
                    for i in range(n):
                        Z0[k, i] = 0.0
            else:
                for k in range(3):
                    x = (t + h * Cc[k] - ts_old) / hs
                    for i in range(n):
                        Z0[k, i] = ys_old[i] + Qs[i, 0] * x + Qs[i, 1] * x * x + Qs[i, 2] * x * x * x - y[i]
            for i in range(n):
                scale[i] = atol[i] + abs(y[i]) * rtol
            converged = False
            while not converged:
                if not have_lu:
                    for i in range(n):
                        for j in range(n):
                            LUr[i, j] = -J[i, j]
                            LUc[i, j] = -J[i, j]
                        LUr[i, i] += mu_re / h
                        LUc[i, i] += mu_c / h
                    _lu_factor(LUr, pr)
                    _lu_factor(LUc, pc)
                    counters[2] += 2
                    have_lu = True
                # ---- solve_collocation_system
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
                for it in range(maxit):
                    n_it = it + 1
                    finite = True
                    for k in range(3):
                        for i in range(n):
                            ytmp[i] = y[i] + Z[k, i]
                        fk = _rhs_c(ytmp, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                                    mu, n_iter, d_sat, reg, mat)
                        for i in range(n):
                            F[k, i] = fk[i]
                            if not np.isfinite(fk[i]):
                                finite = False
                    counters[0] += 3
                    if not finite:
                        break
                    for i in range(n):
                        fr[i] = F[0, i] * TI[0, 0] + F[1, i] * TI[0, 1] + F[2, i] * TI[0, 2] - m_re * W[0, i]
                        fc[i] = (F[0, i] * (TI[1, 0] + 1j * TI[2, 0]) + F[1, i] * (TI[1, 1] + 1j * TI[2, 1])
                                 + F[2, i] * (TI[1, 2] + 1j * TI[2, 2])) - m_c * (W[1, i] + 1j * W[2, i])
                    _lu_solve(LUr, pr, fr, dwr)
                    _lu_solve(LUc, pc, fc, dwc)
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
                    if rate >= 0.0 and (rate >= 1.0 or rate ** (maxit - it) / (1.0 - rate) * dn > newton_tol):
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
                if not converged:
                    if current_jac:
                        break
                    J = _jac_c(y, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                               mu, n_iter, d_sat, reg, mat, hc)
                    counters[1] += 1
                    current_jac = True
                    have_lu = False
            if not converged:
                h_abs *= 0.5
                have_lu = False
                counters[4] += 1
                continue
            for i in range(n):
                y_new[i] = y[i] + Z[2, i]
                ze[i] = (Z[0, i] * E[0] + Z[1, i] * E[1] + Z[2, i] * E[2]) / h
                rhs_e[i] = f[i] + ze[i]
            _lu_solve(LUr, pr, rhs_e, error)
            for i in range(n):
                scale[i] = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
            error_norm = _rms(error, scale)
            safety = 0.9 * (2 * maxit + 1) / (2 * maxit + n_it)
            if rejected and error_norm > 1.0:
                for i in range(n):
                    ytmp[i] = y[i] + error[i]
                fe = _rhs_c(ytmp, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                            mu, n_iter, d_sat, reg, mat)
                counters[0] += 1
                for i in range(n):
                    rhs_e[i] = fe[i] + ze[i]
                _lu_solve(LUr, pr, rhs_e, error)
                error_norm = _rms(error, scale)
            if error_norm > 1.0 or not np.isfinite(error_norm):
                factor = _radau_factor(h_abs, h_abs_old, error_norm, err_old)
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
        factor = _radau_factor(h_abs, h_abs_old, error_norm, err_old)
        factor = min(10.0, safety * factor)
        if not recompute_jac and factor < 1.2:
            factor = 1.0
        else:
            have_lu = False
        f_new = _rhs_c(y_new, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                       mu, n_iter, d_sat, reg, mat)
        counters[0] += 1
        if recompute_jac:
            J = _jac_c(y_new, T, L, mass, Iyy, g2, hx_all, core_ej, rod_ej, rod_end, rod_nc, rod_contact,
                       mu, n_iter, d_sat, reg, mat, hc)
            counters[1] += 1
            current_jac = True
        else:
            current_jac = False
        h_abs_old_s = h_abs_stored
        err_old_s = error_norm
        # dense output (RadauDenseOutput: y_old + Q [x, x^2, x^3], Q = Z^T P)
        for i in range(n):
            for m in range(3):
                Qs[i, m] = Z[0, i] * PP[0, m] + Z[1, i] * PP[1, m] + Z[2, i] * PP[2, m]
            ys_old[i] = y[i]
        ts_old = t
        hs = t_new - t
        have_sol = True
        while ie < ne and t_eval[ie] <= t_new:
            x = (t_eval[ie] - t) / hs
            for i in range(n):
                Yout[ie, i] = ys_old[i] + Qs[i, 0] * x + Qs[i, 1] * x * x + Qs[i, 2] * x * x * x
            ie += 1
        h_abs = h_abs * factor
        for i in range(n):
            y[i] = y_new[i]
            f[i] = f_new[i]
        t = t_new
        if counters[3] < t_steps.shape[0]:
            t_steps[int(counters[3])] = t
        counters[3] += 1
    counters[5] = ie
    state[0] = t
    state[1] = h_abs
    for i in range(n):
        state[2 + i] = y[i]
    return status


_rhs_c = None
_jac_c = None


def _compiled():
    """The njit-compiled kernels (compiled or loaded from the disk cache on first use)."""
    global _rhs_c, _jac_c
    if _FUNCS:
        return _FUNCS
    from .jit import njit as jit

    g = globals()
    g["_solve_inplace"] = solve = jit(_solve_inplace)
    g["_planar_terms"] = terms = jit(_planar_terms)
    _FUNCS["solve"] = solve
    _FUNCS["terms"] = terms
    _FUNCS["rhs"] = g["_rhs_c"] = _rhs_c = jit(_planar_rhs)
    _FUNCS["jac"] = g["_jac_c"] = _jac_c = jit(_planar_jac)
    g["_lu_factor"] = jit(_lu_factor)
    g["_lu_solve"] = jit(_lu_solve)
    _FUNCS["newmark"] = jit(_newmark_loop)
    g["_rms"] = jit(_rms)
    g["_radau_factor"] = jit(_radau_factor)
    _FUNCS["rk45"] = jit(_rk45_loop)
    _FUNCS["radau"] = jit(_radau_loop)
    return _FUNCS


class PlanarKernel:
    """The compiled planar right-hand side of one :class:`vp_model.dynamics.system.VPDynamics`.

    ``frames``, ``gravity`` (3,) and ``friction`` as :class:`~vp_model.dynamics.planar.PlanarDynamics`;
    :meth:`supports` says whether a tension vector is inside the kernel's closed form.
    """

    def __init__(self, frames, gravity, friction):
        L = np.ascontiguousarray(frames.lengths_m, dtype=float)
        S = L.size
        m = np.ascontiguousarray(frames.mass_kg, dtype=float)
        g = np.asarray(gravity, dtype=float)
        holes = np.asarray(frames.holes_m, dtype=float)
        R = holes.shape[0]
        ends = np.asarray(frames.rod_end_frames, dtype=np.int64)
        contacts = [np.asarray(frames.contact_frames(j), dtype=np.int64) for j in range(R)]
        nc = np.array([c.size for c in contacts], dtype=np.int64)
        cmat = np.zeros((R, max(1, int(nc.max(initial=0)))), dtype=np.int64)
        for j, c in enumerate(contacts):
            cmat[j, :c.size] = c
        scale = max(np.abs(holes).max(initial=0), 1e-30)
        self.in_plane = np.abs(holes[:, 1]) <= 1e-12 * scale
        self.closed = friction.tol is None
        self._supported: dict = {}
        self.args = (L, m, np.ascontiguousarray(np.asarray(frames.inertia_kg_m2, dtype=float)[:, 1]),
                     np.concatenate([m * g[0], m * g[2]]), np.ascontiguousarray(holes[:, 0]),
                     np.ascontiguousarray(frames.core_ej, dtype=float),
                     np.ascontiguousarray(frames.rod_ej, dtype=float), ends, nc, cmat,
                     float(friction.mu), int(friction.iterations), float(friction.d_sat_m_s),
                     float(max(friction.contact_regularization, 1e-12)), _MAT)
        self.S = S
        f = _compiled()
        self._rhs = f["rhs"]
        self._jac = f["jac"]
        self._terms = f["terms"]
        self._warm()

    def _warm(self) -> None:
        """First calls (compile, or load from the on-disk cache), timed once per process."""
        if "planar_rhs" in _COMPILE_S:
            return
        X = np.zeros(2 * self.S)
        T = np.zeros(self.args[4].size)
        t0 = time.perf_counter()
        self._rhs(X, T, *self.args)
        t1 = time.perf_counter()
        self._jac(X, T, *self.args, COMPLEX_STEP)
        t2 = time.perf_counter()
        _COMPILE_S["planar_rhs"] = t1 - t0
        _COMPILE_S["planar_jac"] = t2 - t1

    def supports(self, tensions) -> bool:
        """Every tensioned rod inside the closed form (fixed-iteration friction, hole in the x-z plane)?"""
        T = np.asarray(tensions, dtype=float)
        key = T.tobytes()
        ok = self._supported.get(key)
        if ok is None:
            nz = T != 0
            ok = bool(not nz.any() or (self.closed and np.all(self.in_plane[nz])))
            if len(self._supported) < 4096:
                self._supported[key] = ok
        return ok

    def rhs(self, X, tensions) -> np.ndarray:
        """X-dot (2 S,) for one real state."""
        return self._rhs(X, tensions, *self.args)

    def jac(self, X, tensions) -> np.ndarray:
        """d X-dot / d X (2 S, 2 S) by the complex step inside the kernel."""
        return self._jac(np.ascontiguousarray(X, dtype=float), tensions, *self.args, COMPLEX_STEP)

    def terms(self, beta, beta_dot, tensions):
        """(M_wgt, V_wgt) for one state (real or complex), for the tests."""
        dt = np.result_type(beta, beta_dot, float)
        return self._terms(np.ascontiguousarray(beta, dtype=dt), np.ascontiguousarray(beta_dot, dtype=dt),
                           np.asarray(tensions, dtype=float), *self.args, True)

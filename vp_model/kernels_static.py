"""Compiled (numba) static kernel of the VP model: the planar residual, its Jacobian and Newton.

:func:`vp_model.statics.solve_static` on the paper's contact spends ~1 ms (zero actuation)
to ~7 ms (rod 2-2 at 30 N with friction) in numpy calls of ~1 us each on 8-element arrays,
per Newton iteration a batched complex-step evaluation of the whole model.  Here the same
computation is one compiled function per Newton attempt:

* :func:`_residual` -- the planar static residual Q(beta) = Q_el + Q_gr + Q_act of
  :meth:`vp_model.model.VPModel.generalised_forces` (``planar=True``) for one state, compiled
  once for complex128 (real states have zero imaginary parts: one compilation, not two): the planar chain in chord form (as :mod:`vp_model.kernels`),
  the elastic law of Eqs. (23)-(29) (NaN where a rod's 1 - k delta <= 0, as
  :func:`vp_model.loads.elastic_forces`), gravity, and every tensioned rod's end force and,
  with ``contacts``, the paper contact: the augmented least squares of
  :func:`vp_model.contact.ls_operator` (regularisation floored at 1e-12), the affine map of
  :func:`vp_model.contact.affine_contact_map` and the fixed-iteration friction rule of
  :func:`vp_model.contact.friction_fixed_point` with the static sign rule sat(d / scale)
  (sgn(d) for scale 0) on the sliding displacements of Eq. (46);
* :func:`_lanes` -- the complex-step Jacobian (lanes beta + i h e_k, exact to round-off),
  the same derivative the numpy path takes;
* :func:`_newton` -- :func:`vp_model.newton.newton_solve` transcribed (same convergence test,
  step cap, backtracking and round-off floor; Gaussian elimination with partial pivoting in
  place of LAPACK), so a Newton attempt costs one Python call.

The numpy path stays the reference (``tests/test_kernels_static.py``).  Outside the kernel's
closed form the statics use the numpy path: the spatial chain, tolerance-mode friction
(``Friction.tol``), the iterative contact method, and tensioned rods with holes off the x-z
plane (none reach a planar solve).

When it is used (:func:`use_kernels`): ``VPFEA_KERNELS=0`` (or ``vp_model.kernels.ENABLED =
False``) never; ``VPFEA_KERNELS=1`` always; unset (``auto``) once numba is already imported in
the process (a dynamics run, the benchmarks) or from the :data:`AUTO_AFTER`-th paper-contact
static solve of the process on -- importing numba and loading the cached kernel costs
~0.7 s, so a one-off ``vpfea static`` keeps the numpy path and does not get slower.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from . import kernels as _kernels
from .newton import COMPLEX_STEP, NewtonReport
from .series import TERMS, taylor_matrix

__all__ = ["use_kernels", "StaticKernel", "static_kernel", "MODE", "AUTO_AFTER", "SOLVES", "compile_seconds"]

#: "auto" (default, from VPFEA_KERNELS unset/"auto"), "on" or "off"; see the module text.
MODE = None
#: In auto mode, the paper-contact static solve of the process from which on the kernel is used.
AUTO_AFTER = 20

_FUNCS: dict = {}
_COMPILE_S: dict = {}
_CACHE: dict = {}
_BY_ID: dict = {}
_count = 0
#: Newton attempts that ran on the kernel in this process (read by the tests).
SOLVES = 0
_MAT = taylor_matrix([(1, 0), (1, 1), (1, 2)], TERMS)


def _mode() -> str:
    if MODE is not None:
        return MODE
    v = os.environ.get("VPFEA_KERNELS", "auto").strip().lower()
    if v in ("0", "no", "off", "false", "numpy"):
        return "off"
    if v in ("", "auto"):
        return "auto"
    return "on"


def use_kernels(count: bool = True) -> bool:
    """Should this static solve use the compiled kernel (see the module text)?"""
    global _count
    if not _kernels.ENABLED:
        return False
    mode = _mode()
    if mode == "off":
        return False
    if mode == "auto":
        if "numba" not in sys.modules and _count < AUTO_AFTER:
            if count:
                _count += 1
            return False
    return _kernels.available()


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
    S = I[0]
    R = I[1]
    nm = I[2]
    n_iter = I[3]
    nt = I[4]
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
    rod_end = I[5:5 + R]
    rod_nc = I[5 + R:5 + 2 * R]
    rod_contact = I[5 + 2 * R:5 + 2 * R + R * nm].reshape((R, nm))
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


def _lanes(x, h, T, g2, P, I, contacts, rec, J, r):
    """Complex-step lanes at x: J[:, k] = Im Q(x + i h e_k) / h, r = Re Q(x + i h e_0)."""
    n = x.shape[0]
    Xc = np.empty(n, dtype=np.complex128)
    for k in range(n):
        for i in range(n):
            Xc[i] = x[i]
        Xc[k] = x[k] + 1j * h
        f = _residual(Xc, T, g2, P, I, contacts, False, rec)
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
            rr = _residual(Xc, T, g2, P, I, contacts, False, rec)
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
    _residual(Xc, T, g2, P, I, contacts, True, rec)
    return x, status, iters, res


def _compiled():
    """The njit-compiled kernels (compiled or loaded from the disk cache on first use)."""
    if _FUNCS:
        return _FUNCS
    nb = _kernels._numba()
    if nb is None:
        raise RuntimeError(_kernels.unavailable_reason())
    jit = nb.njit(cache=True, fastmath=False, nogil=True)
    g = globals()
    for name in ("_gauss", "_residual", "_lanes", "_norm"):
        g[name] = jit(g[name])
    _FUNCS["residual"] = g["_residual"]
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
    """The compiled planar static residual of one model's frames and one friction law.

    Parameters are packed once (few kernel arguments: a call costs ~1 us):
    P = [L (S), hole x (R), E_c J_c (S), E_r J_r (S R), series coefficients (TERMS 3), mu,
    static sign scale, regularisation]; I = [S, R, max contacts, friction iterations, TERMS,
    end frames (R), contact counts (R), contact frames (R, max contacts)].
    :meth:`supports` says whether a tension vector is inside the closed form (fixed-iteration
    friction, every tensioned rod's hole in the x-z plane).
    """

    def __init__(self, frames, friction):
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
        self.in_plane = np.abs(holes[:, 1]) <= 1e-12 * scale
        self.closed = friction.tol is None
        self.S, self.R, self.ncmax = S, R, ncmax
        self.contacts = contacts
        self.disks = [np.searchsorted(frames.disk_frames, c) + 1 for c in contacts]
        self.end_disks = [int(np.searchsorted(frames.disk_frames, e) + 1) for e in ends]
        self.names = [r.name for r in frames.design.rods]
        self._n_iter = ni = int(friction.iterations)
        self.P = np.concatenate([L, holes[:, 0], np.asarray(frames.core_ej, dtype=float),
                                 np.asarray(frames.rod_ej, dtype=float).ravel(), _MAT.ravel(),
                                 [float(friction.mu), float(friction.static_sign_scale_m),
                                  float(max(friction.contact_regularization, 1e-12))]])
        self.I = np.concatenate([np.array([S, R, ncmax, ni, _MAT.shape[0]], dtype=np.int64), ends, nc,
                                 cmat.ravel()]).astype(np.int64)
        self._nrec = 2 * R * ncmax + R * (ni + 1) * ncmax + 2 * R + 2 * S
        self._mass = np.asarray(frames.mass_kg, dtype=float)
        self._last = None
        f = _compiled()
        self._residual = f["residual"]
        self._newton = f["newton"]
        self._warm()

    def g2(self, gravity) -> np.ndarray:
        """Frame gravity forces [m g_x; m g_z] (2 S,)."""
        g = np.asarray(gravity, dtype=float)
        return np.concatenate([self._mass * g[0], self._mass * g[2]])

    def _warm(self) -> None:
        """First calls (compile, or load from the on-disk cache), timed once per process."""
        if "static_newton" in _COMPILE_S:
            return
        x = np.zeros(self.S)
        T = np.zeros(self.R)
        g2 = np.zeros(2 * self.S)
        t0 = time.perf_counter()
        self.residual(x, T, g2)
        t1 = time.perf_counter()
        self.newton(x, T, g2, True, scale=1.0, tol=1e-9, max_iterations=2)
        t2 = time.perf_counter()
        _COMPILE_S["static_residual"] = t1 - t0
        _COMPILE_S["static_newton"] = t2 - t1

    def supports(self, tensions) -> bool:
        T = np.asarray(tensions, dtype=float)
        if not T.any():
            return True
        return bool(self.closed and np.all(self.in_plane[T != 0]))

    def residual(self, beta, tensions, g2, contacts: bool = True) -> np.ndarray:
        """Q (S,) at one state beta (real or complex; one complex128 compilation serves both)."""
        out = self._residual(np.ascontiguousarray(beta, dtype=np.complex128), np.asarray(tensions, dtype=float), g2,
                             self.P, self.I, bool(contacts), False, np.empty(self._nrec))
        return out if np.iscomplexobj(beta) else out.real.copy()

    def jacobian(self, beta, tensions, g2, contacts: bool = True):
        """(J, r): the complex-step Jacobian dQ/dbeta (S, S) and the residual, inside the kernel."""
        Jout = np.empty((self.S + 1, self.S))
        ctrl = np.array([1.0, -1.0, 5.0, 100.0, COMPLEX_STEP])
        self._newton(np.array(beta, dtype=float), np.asarray(tensions, dtype=float), g2, self.P, self.I,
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
                                          int(max_iterations), rec, np.empty((self.S + 1, self.S)))
        rep = NewtonReport(x, status <= 1, int(it), float(res), _message(status, it, res, tol, floor, max_iterations))
        self._last = (rep, T, bool(contacts), rec)
        return rep

    def record(self, beta, tensions, g2, report: NewtonReport | None = None):
        """(positions (S, 2) [x, z], ContactSolution) at a real state, with contacts.

        ``report`` the last :meth:`newton` result at that state: its recorded solution is reused.
        """
        from .contact import ContactSolution, RodContact

        T = np.asarray(tensions, dtype=float)
        R, nm, ni, S = self.R, self.ncmax, self._n_iter, self.S
        last = self._last
        if (report is not None and last is not None and last[0] is report and last[2]
                and (last[1] is T or np.array_equal(last[1], T))):
            rec = last[3]
        else:
            rec = np.zeros(self._nrec)
            self._residual(np.ascontiguousarray(beta, dtype=np.complex128), T, g2, self.P, self.I, True, True, rec)
        o_hist = 2 * R * nm
        o_tend = o_hist + R * (ni + 1) * nm
        o_pos = o_tend + 2 * R
        pos = rec[o_pos:o_pos + 2 * S].reshape(S, 2)
        hist = rec[o_hist:o_tend].reshape(R, ni + 1, nm)
        rods = []
        nz = np.flatnonzero(T)
        if nz.size:
            Theta = np.cumsum(np.asarray(beta, dtype=float) * self.P[:S])
        for j in nz:
            c = self.contacts[j]
            nc = c.size
            e = int(self.frames.rod_end_frames[j])
            Tend = float(rec[o_tend + j])
            zn = np.array([np.sin(Theta[e]), 0.0, np.cos(Theta[e])])
            if nc == 0:
                rods.append(RodContact(self.names[j], np.array([], int), np.array([]), np.array([]),
                                       float(T[j]), float(T[j]), 0.0, np.zeros((0, 0)), 0, True,
                                       forces_on_rod_n=(T[j] * zn)[None, :], end_disk=self.end_disks[j]))
                continue
            f = rec[j * nm:j * nm + nc].copy()
            ffr = rec[R * nm + j * nm:R * nm + j * nm + nc].copy()
            it = int(hist[j, ni, 0])
            th = Theta[c]
            fhat = np.stack([np.cos(th), np.zeros(nc), -np.sin(th)], -1)
            zc = np.stack([np.sin(th), np.zeros(nc), np.cos(th)], -1)
            Fc = f[:, None] * fhat - ffr[:, None] * zc
            on_rod = np.concatenate([-Fc, (Tend * zn)[None, :]], axis=0)
            rods.append(RodContact(name=self.names[j], disks=self.disks[j], magnitudes_n=f, friction_n=ffr,
                                   T_base_n=float(T[j]), T_end_n=Tend,
                                   equilibrium_residual=float(rec[o_tend + R + j]),
                                   history_n=hist[j, :it, :nc].copy(), iterations=it, converged=True,
                                   forces_on_rod_n=on_rod, end_disk=self.end_disks[j]))
        return pos, ContactSolution(tuple(rods))

    def contact_forces_on_rods(self, info) -> dict:
        """rod name -> (end disk, 3) forces of the disks on the rod (as vp_model.statics)."""
        out = {name: np.zeros((e, 3)) for name, e in zip(self.names, self.end_disks)}
        for rc in info.rods:
            arr = out[rc.name]
            if rc.disks.size:
                arr[rc.disks - 1] = rc.forces_on_rod_n[:-1]
            arr[rc.end_disk - 1] = rc.forces_on_rod_n[-1]
        return out


def static_kernel(frames, friction) -> StaticKernel:
    """The (cached) :class:`StaticKernel` of frames and a friction law."""
    hit = _BY_ID.get((id(frames), id(friction)))
    if hit is not None and hit[0] is frames and hit[1] is friction:
        return hit[2]
    key = (id(frames), friction)
    k = _CACHE.get(key)
    if k is None or k.frames is not frames:
        if len(_CACHE) > 64:
            _CACHE.clear()
        k = _CACHE[key] = StaticKernel(frames, friction)
    if len(_BY_ID) > 256:
        _BY_ID.clear()
    _BY_ID[(id(frames), id(friction))] = (frames, friction, k)
    return k

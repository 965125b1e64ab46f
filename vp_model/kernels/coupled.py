"""The coupled contact's planar KKT residual as one compiled kernel (numba).

:meth:`vp_model.coupled.system.CoupledSystem.residual` in the x-z plane, lane by lane with
no numpy temporaries: the core's planar chain (cumulative angles and rotated chords, as
:func:`vp_model.kinematics.chain_kinematics_planar`), every rod's arc chain (as
:func:`vp_model.coupled.chain.planar_chain`), the hole and tangent compatibility, the rods'
generalised forces (:func:`~vp_model.coupled.chain.planar_chain_forces`) and the core's
(:func:`vp_model.kinematics.generalised_forces`, Eq. (4)), in one pass.  Real lanes and
complex-step lanes (the Jacobian's) share the code (numba specialises per dtype).  The numpy
residual is the reference; the tests hold the kernel to it at 1e-12 on random states, with
friction, subsegments and both hole models.  A ``numpy`` backend
(:mod:`vp_model.backend`) keeps the numpy path.

The series functions use the numpy path's rule: the Taylor series of
:data:`vp_model.kinematics._SERIES` for |theta^2| < 0.1, the closed forms above.
"""

from __future__ import annotations

import time

import numpy as np

from . import planar as _kernels
from ..kinematics import _SERIES, _SERIES_LIMIT

__all__ = ["PlanarCoupledKernel", "kernel_for"]


def _series(w, M, limit):
    """C, S, A, dS, dA of w = theta^2 (B is not needed in the plane)."""
    if abs(w) < limit:
        C = S = A = dS = dA = w * 0.0
        p = w * 0.0 + 1.0
        for j in range(M.shape[0]):
            C += p * M[j, 0]
            S += p * M[j, 1]
            A += p * M[j, 2]
            dS += p * M[j, 4]
            dA += p * M[j, 5]
            p = p * w
        return C, S, A, dS, dA
    th = np.sqrt(w)
    c = np.cos(th)
    s = np.sin(th)
    S = s / th
    A = (1 - c) / w
    return c, S, A, (c - S) / (2 * w), (S / 2 - A) / w


def _residual(X, out, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0,
              M, limit):
    nl, n = X.shape
    S = Lc.size
    R = rx.size
    zero = X[0, 0] * 0.0
    # per-lane work arrays
    px = np.empty(S, X.dtype)
    pz = np.empty(S, X.dtype)
    Th = np.empty(S, X.dtype)
    Pbx = np.empty(S, X.dtype)
    Pbz = np.empty(S, X.dtype)
    Fx = np.empty(S, X.dtype)
    Fz = np.empty(S, X.dtype)
    My = np.empty(S, X.dtype)
    A_max = curv.shape[1]
    rxa = np.empty(A_max, X.dtype)
    rza = np.empty(A_max, X.dtype)
    rth = np.empty(A_max, X.dtype)
    rpbx = np.empty(A_max, X.dtype)
    rpbz = np.empty(A_max, X.dtype)
    rphx = np.empty(A_max, X.dtype)
    rphz = np.empty(A_max, X.dtype)
    rb = np.empty(A_max, X.dtype)
    rh = np.empty(A_max, X.dtype)
    aFx = np.empty(A_max, X.dtype)
    aFz = np.empty(A_max, X.dtype)
    aMy = np.empty(A_max, X.dtype)
    for ln in range(nl):
        x = X[ln]
        o = out[ln]
        # ---- core chain
        tp = zero
        cx = zero
        cz = zero
        for k in range(S):
            b = x[k]
            L = Lc[k]
            th = b * L
            C, Sf, A, dS, dA = _series(th * th, M, limit)
            f1 = L * L * A
            sL = L * Sf
            f1z = L ** 4 * dA
            sz = L ** 3 * dS
            cP = np.cos(tp)
            sP = np.sin(tp)
            lx = b * f1
            cx = cx + (cP * lx + sP * sL)
            cz = cz + (-sP * lx + cP * sL)
            px[k] = cx
            pz[k] = cz
            dbx = f1 + 2 * b * b * f1z
            dbz = 2 * b * sz
            Pbx[k] = cP * dbx + sP * dbz
            Pbz[k] = -sP * dbx + cP * dbz
            tp = tp + th
            Th[k] = tp
            Fx[k] = mass[k] * g[0]
            Fz[k] = mass[k] * g[2]
            My[k] = zero
        # ---- rods
        for j in range(R):
            e = end[j]
            na = e * m
            ejr = ei[j]
            # chain
            tp = zero
            xx = rx[j] + zero
            zz = zero
            for a in range(na):
                b = x[curv[j, a]]
                h = x[lenx[j, a // m]] / m
                th = b * h
                C, Sf, A, dS, dA = _series(th * th, M, limit)
                f1 = h * h * A
                s = h * Sf
                f1z = h ** 4 * dA
                sz = h ** 3 * dS
                cP = np.cos(tp)
                sP = np.sin(tp)
                lx = b * f1
                xx = xx + (cP * lx + sP * s)
                zz = zz + (-sP * lx + cP * s)
                tp = tp + th
                rxa[a] = xx
                rza[a] = zz
                rth[a] = tp
                dbx = f1 + 2 * b * b * f1z
                dbz = 2 * b * sz
                dhx = b * s
                rpbx[a] = cP * dbx + sP * dbz
                rpbz[a] = -sP * dbx + cP * dbz
                rphx[a] = cP * dhx + sP * C
                rphz[a] = -sP * dhx + cP * C
                rb[a] = b
                rh[a] = h
                aFx[a] = zero
                aFz[a] = zero
                aMy[a] = zero
            # stations: compatibility, and the disk's wrench on rod and core
            for k in range(e):
                a = (k + 1) * m - 1
                d = df[k]
                cT = np.cos(Th[d])
                sT = np.sin(Th[d])
                rwx = rx[j] * cT
                rwz = -rx[j] * sT
                o[ptx[j, k]] = rxa[a] - (px[d] + rwx)
                o[ptz[j, k]] = rza[a] - (pz[d] + rwz)
                st = np.sin(rth[a])
                ct = np.cos(rth[a])
                mux = x[ptx[j, k]]
                muz = x[ptz[j, k]]
                mt = zero
                if tan0[j, k] >= 0:
                    o[tan0[j, k]] = st * cT - ct * sT
                    mt = x[tan0[j, k]] * (ct * cT + st * sT)
                aFx[a] = mux
                aFz[a] = muz
                aMy[a] = mt
                Fx[d] -= mux
                Fz[d] -= muz
                My[d] -= (rwz * mux - rwx * muz) + mt
            # rod generalised forces (suffix sums from the tip)
            fxs = zero
            fzs = zero
            ms = zero
            acc = zero
            span = e - 1
            for a in range(na - 1, -1, -1):
                fxs = fxs + aFx[a]
                fzs = fzs + aFz[a]
                ms = ms + (aMy[a] + rza[a] * aFx[a] - rxa[a] * aFz[a])
                Msa = ms - (rza[a] * fxs - rxa[a] * fzs)
                b = rb[a]
                h = rh[a]
                o[curv[j, a]] = h * Msa + rpbx[a] * fxs + rpbz[a] * fzs - ejr * b * h
                acc = acc + (b * Msa + rphx[a] * fxs + rphz[a] * fzs - ejr * (b * b) / 2)
                if a % m == 0:          # first arc of span a // m: close the length row
                    ql = acc / m - T[j]
                    if has_phi:
                        for c in range(span):
                            ql = ql + phi[j, c]
                    o[lenx[j, span]] = ql
                    acc = zero
                    span -= 1
        # ---- core generalised forces, Eq. (4)
        fxs = zero
        fzs = zero
        ms = zero
        for k in range(S - 1, -1, -1):
            fxs = fxs + Fx[k]
            fzs = fzs + Fz[k]
            ms = ms + (My[k] + pz[k] * Fx[k] - px[k] * Fz[k])
            Mm = ms - (pz[k] * fxs - px[k] * fzs)
            o[k] = -kstiff[k] * x[k] + (Lc[k] * Mm + (Pbx[k] * fxs + Pbz[k] * fzs))
    return out


def _chord(X1, r1, Kinv, blk, pad, rod_row, scale, tol, rate, max_it, T, g, phi, has_phi, Lc, mass, kstiff, df,
           rx, ei, end, m, curv, lenx, ptx, ptz, tan0, M, limit):
    """Chord iterations on the rod blocks with fixed K_yy^-1 (the condensed rods' inner loop):
    x <- x - K_yy^-1 r_y until the scaled rod residual is below ``tol`` (1) or drops by less
    than ``rate`` (0); the iteration count.  ``X1`` (1, n) is updated in place, ``r1`` (1, n)
    holds the residual of its last state."""
    x = X1[0]
    R, nb = blk.shape
    res_old = np.inf
    ry = np.empty(nb)
    for it in range(max_it):
        _residual(X1, r1, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0,
                  M, limit)
        r = r1[0]
        res = 0.0
        for i in range(r.size):
            if rod_row[i]:
                v = abs(r[i]) / scale[i]
                if not v <= res:        # (NaN propagates)
                    res = v
        if res <= tol:
            return 1, it
        if not res < rate * res_old:
            return 0, it
        res_old = res
        for j in range(R):
            for i in range(nb):
                ry[i] = 0.0 if pad[j, i] else r[blk[j, i]]
            for i in range(nb):
                if not pad[j, i]:
                    acc = 0.0
                    for k in range(nb):
                        acc += Kinv[j, i, k] * ry[k]
                    x[blk[j, i]] -= acc
    return 0, max_it


_FUNC = None
_CHORD = None


def _compiled():
    global _FUNC, _CHORD
    if _FUNC is None:
        from .jit import njit as jit

        g = globals()
        g["_series"] = jit(_series)
        g["_residual"] = _FUNC = jit(_residual)
        _CHORD = jit(_chord)
    return _FUNC


class PlanarCoupledKernel:
    """The compiled planar residual of one :class:`~vp_model.coupled.system.CoupledSystem`."""

    def __init__(self, sysm):
        if not sysm.planar:
            raise ValueError("PlanarCoupledKernel: the system must be the planar reduction")
        fr = sysm.frames
        R, e_max = sysm.R, sysm.e_max
        self.n = sysm.n
        self.e_max = e_max
        self.args = (np.ascontiguousarray(fr.lengths_m, dtype=float), np.ascontiguousarray(sysm.mass, dtype=float),
                     np.ascontiguousarray(sysm.core_stiff, dtype=float),
                     np.ascontiguousarray(fr.disk_frames[:e_max], dtype=np.int64),
                     np.ascontiguousarray(sysm.r_loc[:, 0], dtype=float),
                     np.ascontiguousarray(sysm.rod_ei, dtype=float),
                     np.ascontiguousarray(sysm.end_disk, dtype=np.int64), int(sysm.m),
                     np.ascontiguousarray(sysm.curv_idx[..., 0], dtype=np.int64),
                     np.ascontiguousarray(sysm.len_idx, dtype=np.int64),
                     np.ascontiguousarray(sysm.pt_idx[..., 0], dtype=np.int64),
                     np.ascontiguousarray(sysm.pt_idx[..., 2], dtype=np.int64),
                     np.ascontiguousarray(sysm.tan_idx[..., 0], dtype=np.int64),
                     np.ascontiguousarray(_SERIES, dtype=float), float(_SERIES_LIMIT))
        self._f = _compiled()
        self._nophi = np.zeros((R, max(e_max, 1)))
        if "coupled_planar_residual" not in _kernels._COMPILE_S:
            X = np.zeros((1, self.n))
            t0 = time.perf_counter()
            self.residual(X, np.zeros(R), np.zeros(3), None)
            t1 = time.perf_counter()
            self.residual(X.astype(complex), np.zeros(R), np.zeros(3), None)
            _kernels._COMPILE_S["coupled_planar_residual"] = t1 - t0
            _kernels._COMPILE_S["coupled_planar_residual_complex"] = time.perf_counter() - t1

    def chord(self, x, tensions, Kinv, blk, pad, rod_row, scale, tol, rate, max_it, phi=None):
        """Compiled chord iterations from x (n,) (see :func:`_chord`): (x, r, converged, iterations);
        ``phi`` (R, e) friction forces (N) or None."""
        X1 = np.array(x, dtype=float).reshape(1, -1)
        r1 = np.zeros_like(X1)
        ph, has = (self._nophi, False) if phi is None else (np.ascontiguousarray(phi, dtype=float), True)
        ok, it = _CHORD(X1, r1, Kinv, blk, pad, rod_row, scale, float(tol), float(rate), int(max_it),
                        np.ascontiguousarray(tensions, dtype=float), np.zeros(3), ph, has, *self.args)
        return X1[0], r1[0], bool(ok), int(it)

    def residual(self, X, tensions, gravity, phi=None) -> np.ndarray:
        """R(X) (B, n) for X (B, n) real or complex, as :meth:`CoupledSystem.residual`."""
        X = np.ascontiguousarray(X)
        if X.dtype != np.complex128:
            X = X.astype(np.float64, copy=False)
        out = np.zeros(X.shape, dtype=X.dtype)
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        if phi is None:
            ph, has = self._nophi, False
        else:
            ph, has = np.ascontiguousarray(phi, dtype=float), True
        return self._f(X, out, T, g, ph, has, *self.args)


def kernel_for(sysm):
    """The compiled planar kernel for ``sysm``, or None (spatial systems have none).

    The caller has decided the backend (:mod:`vp_model.backend`)."""
    if not sysm.planar:
        return None
    return PlanarCoupledKernel(sysm)

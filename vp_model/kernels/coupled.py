"""The coupled contact's planar KKT residual, compiled (numba), as a chain of stages.

:meth:`vp_model.coupled.system.CoupledSystem.residual` in the x-z plane, lane by lane with
no numpy temporaries.  One lane of :func:`planar_residual` runs these stages, each a
module-level compiled function with a numpy twin that the tests hold it to (round-off,
``tests/test_kernel_stages_coupled.py``):

=============================  ===========================================================
stage                          numpy twin
=============================  ===========================================================
:func:`arc_series`             :func:`vp_model.kinematics.series_functions` (C, S, A, dS, dA)
:func:`arc_kinematics`         one arc of the two chains below (chord, partials, angle)
:func:`arc_chain`              the two chains below (one loop of arcs)
:func:`core_chain`             :func:`vp_model.kinematics.chain_kinematics_planar`, Eqs. (13)-(15)
:func:`rod_chain`              :func:`vp_model.coupled.chain.planar_chain` (arcs of variable length)
:func:`hole_compatibility`     the ``c_pt``, ``c_t0`` rows of the residual (rod at the hole point,
                               along the disk normal)
:func:`multiplier_wrenches`    the multipliers mu, nu as wrenches on the rod and on the core
:func:`suffix_wrench`          the suffix sums of Eq. (4) (:func:`~vp_model.coupled.chain.planar_chain_forces`)
:func:`rod_forces`             the rod curvature rows (elastic law E_r J_r kappa, Eq. (23)) and
                               span length rows (tension T, friction phi of Eqs. (41), (46))
:func:`core_forces`            the core rows: -L E_c J_c beta + Q, Eq. (4)
=============================  ===========================================================

Real lanes and complex-step lanes (the Jacobian's) share the code (numba compiles each
function per dtype).  :func:`chord_iterations` is the condensed rods' inner loop of the
coupled dynamics (:class:`vp_model.coupled.dynamics.CondensedRods`).  A ``numpy`` backend
(:mod:`vp_model.backend`) keeps the numpy path.  Units: SI (m, rad, N, N m).

The series functions use the numpy path's rule: the Taylor series of
:data:`vp_model.kinematics._SERIES` for |theta^2| < 0.1, the closed forms above.  The
dynamics' planar chain stage (:mod:`vp_model.kernels.chain_planar`) is not reused here: it
is the chord form of the half angle (sigma = sin(theta/2) / (theta/2) and its derivatives),
another parametrisation with other round-off, whereas this residual is the twin of
:class:`~vp_model.coupled.system.CoupledSystem`'s arcs (b L^2 A, L S) and must stay equal to
it to round-off; the rod arcs also need the partials in the arc length h.
"""

from __future__ import annotations

import time

import numpy as np

from ..kinematics import _SERIES, _SERIES_LIMIT
from .jit import njit

__all__ = ["PlanarCoupledKernel", "arc_chain", "arc_kinematics", "arc_series", "chord_iterations", "compile_seconds",
           "core_chain", "core_forces", "hole_compatibility", "kernel_for", "multiplier_wrenches", "planar_residual",
           "rod_chain", "rod_forces", "suffix_wrench"]

#: wall seconds of the first calls in this process (compile or on-disk cache load)
_COMPILE_S: dict = {}

#: rows of the core chain's work array (7, S): frame x, z (m), cumulative angle theta (rad),
#: x, z of the partial P_beta (m^2) (and of P_h, unused for the core's fixed lengths)
CORE_ROWS = 7
#: rows of a rod chain's work array (9, A): arc-end x, z, theta, P_beta (x, z), P_h (x, z), beta, h
ROD_ROWS = 9


def compile_seconds() -> dict:
    """Wall seconds of the first call of each kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


@njit
def arc_series(w, M, limit):
    """C, S, A, dS/dw, dA/dw of w = theta^2 (B is not needed in the plane).

    C = cos theta, S = sin theta / theta, A = (1 - cos theta) / theta^2: the rows 0, 1, 2, 4,
    5 of ``M`` (the Taylor coefficients of :data:`vp_model.kinematics._SERIES`) for
    |w| < ``limit``, the closed forms above (analytic, complex-step safe, exact at 0)."""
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


@njit
def arc_kinematics(b, h, tp, M, limit):
    """One circular arc of a planar chain: curvature ``b`` (1/m), length ``h`` (m), the
    parent's cumulative angle ``tp`` (rad).

    Returns (gx, gz, pbx, pbz, phx, phz, th): the chord R_{i-1} p_loc (x, z) (m), the partials
    R_{i-1} dp_loc/d beta (m^2) and R_{i-1} dp_loc/d h (the end tangent, -), and the arc's
    angle th = b h (Eqs. (9), (13), (15) in the plane: R_loc a rotation about y)."""
    th = b * h
    C, Sf, A, dS, dA = arc_series(th * th, M, limit)
    f1 = h * h * A                  # (1 - cos) / b^2
    s = h * Sf                      # sin / b
    f1z = h ** 4 * dA
    sz = h ** 3 * dS
    cP = np.cos(tp)
    sP = np.sin(tp)
    lx = b * f1
    gx = cP * lx + sP * s
    gz = -sP * lx + cP * s
    dbx = f1 + 2 * b * b * f1z
    dbz = 2 * b * sz
    dhx = b * s
    return (gx, gz, cP * dbx + sP * dbz, -sP * dbx + cP * dbz, cP * dhx + sP * C, -sP * dhx + cP * C, th)


@njit
def arc_chain(b, h, n, x0, M, limit, out):
    """A planar chain of ``n`` circular arcs of curvatures ``b[a]`` (1/m) and lengths ``h[a]``
    (m) from (x0, 0) along z0 (Eqs. (13), (15) in the plane: cumulative angles and rotated
    chords): ``out`` (>= 7, n) <- arc-end x, z (m), cumulative angle (rad), P_beta x, z (m^2),
    P_h x, z (-)."""
    zero = b[0] * 0.0
    tp = zero
    xx = x0 + zero
    zz = zero
    for a in range(n):
        gx, gz, pbx, pbz, phx, phz, th = arc_kinematics(b[a], h[a], tp, M, limit)
        xx = xx + gx
        zz = zz + gz
        tp = tp + th
        out[0, a] = xx
        out[1, a] = zz
        out[2, a] = tp
        out[3, a] = pbx
        out[4, a] = pbz
        out[5, a] = phx
        out[6, a] = phz


@njit
def core_chain(x, Lc, M, limit, core):
    """The core's planar chain (as :func:`vp_model.kinematics.chain_kinematics_planar`):
    ``core`` (7, S) <- frame x, z (m), cumulative angle (rad), P_beta x, z (m^2) (and the
    unused P_h) of the core curvatures x[0:S] (1/m) on arcs of lengths ``Lc`` (m)."""
    arc_chain(x, Lc, Lc.size, 0.0, M, limit, core)


@njit
def rod_chain(x, j, x0, curv, lenx, m, na, M, limit, rod):
    """Rod ``j``'s arc chain (as :func:`vp_model.coupled.chain.planar_chain`) from (x0, 0)
    along z0: ``rod`` (9, A) <- arc-end x, z (m), angle (rad), P_beta x, z (m^2), P_h x, z
    (-), curvature beta (1/m) and arc length h = l_span / m (m) of its ``na`` arcs."""
    for a in range(na):
        rod[7, a] = x[curv[j, a]]
        rod[8, a] = x[lenx[j, a // m]] / m
    arc_chain(rod[7], rod[8], na, x0, M, limit, rod)


@njit
def hole_compatibility(o, j, e, m, df, xr, core, rod, ptx, ptz, tan0):
    """The compatibility rows of rod ``j`` at its ``e`` stations: the end of span k at the
    hole point of disk k, p_rod - (p_disk + R_disk r_hole) (x, z; m), and where a tangent
    row exists (``tan0 >= 0``: the end disk, every disk with tied holes) t_rod . x_disk (-)."""
    for k in range(e):
        a = (k + 1) * m - 1
        d = df[k]
        cT = np.cos(core[2, d])
        sT = np.sin(core[2, d])
        o[ptx[j, k]] = rod[0, a] - (core[0, d] + xr * cT)
        o[ptz[j, k]] = rod[1, a] - (core[1, d] + (-xr * sT))
        if tan0[j, k] >= 0:
            o[tan0[j, k]] = np.sin(rod[2, a]) * cT - np.cos(rod[2, a]) * sT


@njit
def multiplier_wrenches(x, j, e, m, df, xr, core, rod, ptx, ptz, tan0, rw, cw):
    """The multipliers of rod ``j`` as wrenches: the hole force mu (N; x, z) and the couple
    nu (t_rod x x_disk)_y (N m) of disk k on the rod at the end of span k, ``rw`` (3, e m)
    <- (Fx, Fz, My) at the arc ends (zero between stations); the reactions on the core added
    to ``cw`` (3, S) at the disk frames (force -mu at the hole point r_w = R_disk r_hole)."""
    zero = x[0] * 0.0
    for a in range(e * m):
        rw[0, a] = zero
        rw[1, a] = zero
        rw[2, a] = zero
    for k in range(e):
        a = (k + 1) * m - 1
        d = df[k]
        cT = np.cos(core[2, d])
        sT = np.sin(core[2, d])
        rwx = xr * cT
        rwz = -xr * sT
        mux = x[ptx[j, k]]
        muz = x[ptz[j, k]]
        mt = zero
        if tan0[j, k] >= 0:
            mt = x[tan0[j, k]] * (np.cos(rod[2, a]) * cT + np.sin(rod[2, a]) * sT)
        rw[0, a] = mux
        rw[1, a] = muz
        rw[2, a] = mt
        cw[0, d] -= mux
        cw[1, d] -= muz
        cw[2, d] -= (rwz * mux - rwx * muz) + mt


@njit
def suffix_wrench(px, pz, w, n, sw):
    """The suffix sums of Eq. (4) on a planar chain: for i < ``n``, ``sw`` (3, n) <- the
    force sum_{k >= i} F_k (x, z; N) and the moment about arc end i, sum_{k >= i} My_k +
    ((p_k - p_i) x F_k)_y (N m), of the wrenches ``w`` (3, n) (Fx, Fz, My) at the arc ends
    ``px``, ``pz`` (m)."""
    zero = px[0] * 0.0
    fxs = zero
    fzs = zero
    ms = zero
    for a in range(n - 1, -1, -1):
        fxs = fxs + w[0, a]
        fzs = fzs + w[1, a]
        ms = ms + (w[2, a] + pz[a] * w[0, a] - px[a] * w[1, a])
        sw[0, a] = fxs
        sw[1, a] = fzs
        sw[2, a] = ms - (pz[a] * fxs - px[a] * fzs)


@njit
def rod_forces(o, j, e, m, T, phi, has_phi, ei, curv, lenx, rod, rw, sw):
    """The rows of rod ``j``'s own unknowns: curvature rows h M + P_beta . F - E_r J_r beta h
    (N m) and span length rows sum over the span's arcs of (beta M + P_h . F - E_r J_r
    beta^2 / 2) / m - T (+ phi_c of every hole c before the span, Eqs. (41), (46)) (N).

    ``T`` the rod's tension (N), ``phi`` (R, e) friction forces (N) if ``has_phi``, ``ei`` its
    bending stiffness E_r J_r (N m^2), ``rw`` its station wrenches, ``sw`` (3, e m) work."""
    na = e * m
    suffix_wrench(rod[0], rod[1], rw, na, sw)
    zero = rod[0, 0] * 0.0
    acc = zero
    span = e - 1
    for a in range(na - 1, -1, -1):
        fxs = sw[0, a]
        fzs = sw[1, a]
        Msa = sw[2, a]
        b = rod[7, a]
        h = rod[8, a]
        o[curv[j, a]] = h * Msa + rod[3, a] * fxs + rod[4, a] * fzs - ei * b * h
        acc = acc + (b * Msa + rod[5, a] * fxs + rod[6, a] * fzs - ei * (b * b) / 2)
        if a % m == 0:          # first arc of span a // m: close the length row
            ql = acc / m - T
            if has_phi:
                for c in range(span):
                    ql = ql + phi[j, c]
            o[lenx[j, span]] = ql
            acc = zero
            span -= 1


@njit
def core_forces(x, o, Lc, kstiff, core, cw, sw):
    """The core rows -L E_c J_c beta + Q_beta (N m), Eq. (4) of the frame wrenches ``cw``
    (3, S) (gravity and the disks' reactions); ``kstiff`` = L E_c J_c (N m^2), ``sw`` (3, S) work."""
    S = Lc.size
    suffix_wrench(core[0], core[1], cw, S, sw)
    for k in range(S - 1, -1, -1):
        o[k] = -kstiff[k] * x[k] + (Lc[k] * sw[2, k] + (core[3, k] * sw[0, k] + core[4, k] * sw[1, k]))


@njit
def planar_residual(X, out, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0,
                    M, limit):
    """R(X) (B, n) into ``out``: the stages of the module text, lane by lane.

    ``T`` (R,) backbone tensions (N), ``g`` (3,) gravity (m/s^2), ``phi`` (R, e) friction (N)
    if ``has_phi``; the rest is :class:`PlanarCoupledKernel`'s ``args`` (the system's layout)."""
    nl = X.shape[0]
    S = Lc.size
    A_max = curv.shape[1]
    core = np.empty((CORE_ROWS, S), X.dtype)
    cw = np.empty((3, S), X.dtype)
    rod = np.empty((ROD_ROWS, A_max), X.dtype)
    rw = np.empty((3, A_max), X.dtype)
    sw = np.empty((3, max(S, A_max)), X.dtype)
    for ln in range(nl):
        x = X[ln]
        o = out[ln]
        core_chain(x, Lc, M, limit, core)
        zero = x[0] * 0.0
        for k in range(S):      # gravity of the lumped frames
            cw[0, k] = mass[k] * g[0]
            cw[1, k] = mass[k] * g[2]
            cw[2, k] = zero
        for j in range(rx.size):
            e = end[j]
            rod_chain(x, j, rx[j], curv, lenx, m, e * m, M, limit, rod)
            hole_compatibility(o, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0)
            multiplier_wrenches(x, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0, rw, cw)
            rod_forces(o, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, rod, rw, sw)
        core_forces(x, o, Lc, kstiff, core, cw, sw)
    return out


@njit
def chord_iterations(X1, r1, Kinv, blk, pad, rod_row, scale, tol, rate, max_it, T, g, phi, has_phi, Lc, mass, kstiff,
                     df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, M, limit):
    """Chord iterations on the rod blocks with fixed K_yy^-1 (the condensed rods' inner loop):
    x <- x - K_yy^-1 r_y until the scaled rod residual is below ``tol`` (1) or drops by less
    than ``rate`` (0); the iteration count.  ``X1`` (1, n) is updated in place, ``r1`` (1, n)
    holds the residual of its last state."""
    x = X1[0]
    R, nb = blk.shape
    res_old = np.inf
    ry = np.empty(nb)
    for it in range(max_it):
        planar_residual(X1, r1, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz,
                        tan0, M, limit)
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


class PlanarCoupledKernel:
    """The compiled planar residual of one :class:`~vp_model.coupled.system.CoupledSystem`."""

    def __init__(self, sysm):
        if not sysm.planar:
            raise ValueError("PlanarCoupledKernel: the system must be the planar reduction")
        fr = sysm.frames
        R, e_max = sysm.R, sysm.e_max
        self.n = sysm.n
        self.e_max = e_max
        c = np.ascontiguousarray
        #: the layout arguments of :func:`planar_residual` after (X, out, T, g, phi, has_phi):
        #: Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, M, limit
        self.args = (c(fr.lengths_m, dtype=float), c(sysm.mass, dtype=float), c(sysm.core_stiff, dtype=float),
                     c(fr.disk_frames[:e_max], dtype=np.int64), c(sysm.r_loc[:, 0], dtype=float),
                     c(sysm.rod_ei, dtype=float), c(sysm.end_disk, dtype=np.int64), int(sysm.m),
                     c(sysm.curv_idx[..., 0], dtype=np.int64), c(sysm.len_idx, dtype=np.int64),
                     c(sysm.pt_idx[..., 0], dtype=np.int64), c(sysm.pt_idx[..., 2], dtype=np.int64),
                     c(sysm.tan_idx[..., 0], dtype=np.int64), c(_SERIES, dtype=float), float(_SERIES_LIMIT))
        self._nophi = np.zeros((R, max(e_max, 1)))
        if "coupled_planar_residual" not in _COMPILE_S:
            X = np.zeros((1, self.n))
            t0 = time.perf_counter()
            self.residual(X, np.zeros(R), np.zeros(3), None)
            t1 = time.perf_counter()
            self.residual(X.astype(complex), np.zeros(R), np.zeros(3), None)
            _COMPILE_S["coupled_planar_residual"] = t1 - t0
            _COMPILE_S["coupled_planar_residual_complex"] = time.perf_counter() - t1

    def _phi(self, phi):
        if phi is None:
            return self._nophi, False
        return np.ascontiguousarray(phi, dtype=float), True

    def chord(self, x, tensions, Kinv, blk, pad, rod_row, scale, tol, rate, max_it, phi=None):
        """Compiled chord iterations from x (n,) (see :func:`chord_iterations`): (x, r, converged,
        iterations); ``phi`` (R, e) friction forces (N) or None."""
        X1 = np.array(x, dtype=float).reshape(1, -1)
        r1 = np.zeros_like(X1)
        ph, has = self._phi(phi)
        ok, it = chord_iterations(X1, r1, Kinv, blk, pad, rod_row, scale, float(tol), float(rate), int(max_it),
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
        ph, has = self._phi(phi)
        return planar_residual(X, out, T, g, ph, has, *self.args)


def kernel_for(sysm):
    """The compiled planar kernel for ``sysm``, or None (spatial systems have none).

    The caller has decided the backend (:mod:`vp_model.backend`)."""
    if not sysm.planar:
        return None
    return PlanarCoupledKernel(sysm)

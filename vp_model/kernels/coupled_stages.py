"""The stages of the coupled contact's compiled planar residual (numba), one lane at a time.

:func:`vp_model.kernels.coupled.planar_residual` runs these module-level compiled functions
lane by lane, with no numpy temporaries; each has a numpy twin that the tests hold it to
(round-off, ``tests/test_kernel_stages_coupled.py``):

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
function per dtype).  Units: SI (m, rad, N, N m).

The series functions use the numpy path's rule: the Taylor series of
:data:`vp_model.kinematics._SERIES` for |theta^2| < 0.1, the closed forms above.  The
dynamics' planar chain stage (:mod:`vp_model.kernels.chain_planar`) is not reused here: it
is the chord form of the half angle (sigma = sin(theta/2) / (theta/2) and its derivatives),
another parametrisation with other round-off, whereas this residual is the twin of
:class:`~vp_model.coupled.system.CoupledSystem`'s arcs (b L^2 A, L S) and must stay equal to
it to round-off; the rod arcs also need the partials in the arc length h.
"""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = [
    "CORE_ROWS",
    "ROD_ROWS",
    "arc_chain",
    "arc_kinematics",
    "arc_series",
    "core_chain",
    "core_forces",
    "hole_compatibility",
    "multiplier_wrenches",
    "rod_chain",
    "rod_forces",
    "suffix_wrench",
]

#: rows of the core chain's work array (7, S): frame x, z (m), cumulative angle theta (rad),
#: x, z of the partial P_beta (m^2) (and of P_h, unused for the core's fixed lengths)
CORE_ROWS = 7
#: rows of a rod chain's work array (9, A): arc-end x, z, theta, P_beta (x, z), P_h (x, z), beta, h
ROD_ROWS = 9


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
    f1 = h * h * A  # (1 - cos) / b^2
    s = h * Sf  # sin / b
    f1z = h**4 * dA
    sz = h**3 * dS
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
        if a % m == 0:  # first arc of span a // m: close the length row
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

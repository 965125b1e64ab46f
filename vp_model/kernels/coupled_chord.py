"""The condensed rods' chord iterations on the compiled planar residual (numba).

:class:`vp_model.coupled.condensed_rods.CondensedRods` solves the quasi-static rods for the
core's q at every right-hand side of the coupled dynamics: chord iterations
y <- y - K_yy^-1 r_y with the rod blocks' inverses of the last Jacobian fixed.
:func:`chord_planar` is that loop around
:func:`vp_model.kernels.coupled_jacobian.residual_lane0` (the residual's complex
specialisation with zero imaginary part, the one the Jacobian compiles anyway: no real
specialisation of the residual to compile).  :func:`chord_broyden` is the same loop with
each rod block's inverse improved by Broyden's ("good") rank-one update after every step
(:func:`broyden_update`), so the blocks follow the rods' stiffness between the exact
refreshes and the chord contracts faster.  Its numpy twin is the loop of
:meth:`CondensedRods._chord` on :meth:`vp_model.coupled.system.CoupledSystem.residual`, and
:func:`vp_model.kernels.coupled.chord_iterations` the previous compiled one.  Units: SI.
"""

from __future__ import annotations

import numpy as np

from .coupled_jacobian import LOCAL_ROWS, residual_lane0
from .coupled_stages import CORE_ROWS, ROD_ROWS
from .jit import njit

__all__ = ["broyden_update", "chord_broyden", "chord_planar"]


@njit
def chord_planar(
    x, r, Kinv, blk, pad, rod_row, scale, tol, rate, max_it, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m,
    curv, lenx, ptx, ptz, tan0,
):  # fmt: skip
    """Chord iterations from x (n,) (updated in place): x_y <- x_y - K_yy^-1 r_y per rod block
    (``Kinv`` (R, nb, nb), blocks ``blk``/``pad``) until the scaled residual of the rows
    ``rod_row`` is below ``tol`` (status 1) or drops by less than the factor ``rate`` (0);
    (status, iterations).  ``r`` (n,) <- the residual of the last x."""
    n = x.size
    S = Lc.size
    R, nb = blk.shape
    A_max = max(curv.shape[1], 1)
    ct = np.complex128
    xl = np.empty(n, ct)
    o = np.empty(n, ct)
    locc = np.empty((LOCAL_ROWS, S), ct)
    core0 = np.empty((CORE_ROWS, S), ct)
    locr = np.empty((R, LOCAL_ROWS, A_max), ct)
    rod0 = np.empty((R, ROD_ROWS, A_max), ct)
    cw = np.empty((3, S), ct)
    rw = np.empty((3, A_max), ct)
    sw = np.empty((3, max(S, A_max)), ct)
    ry = np.empty(nb)
    res_old = np.inf
    for it in range(max_it):
        for i in range(n):
            xl[i] = x[i]
        residual_lane0(
            xl, o, locc, core0, locr, rod0, cw, rw, sw, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m,
            curv, lenx, ptx, ptz, tan0,
        )  # fmt: skip
        res = 0.0
        for i in range(n):
            r[i] = o[i].real
            if rod_row[i]:
                v = abs(r[i]) / scale[i]
                if not v <= res:  # (NaN propagates)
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


@njit
def broyden_update(H, s, u, rn):
    """Broyden's good update of an inverse block H (nb, nb) in place after the step s = -H r_old
    (nb,) that gave the residual ``rn`` = r_new, with u = H r_new: H y = u + s for y = r_new -
    r_old, and H <- H + (s - H y) (s^T H) / (s^T H y) = H - u (s^T H) / (s.u + s.s).  Returns the
    factor f with H_new r_new = f u (1: no update, the denominator vanishes against |s|^2)."""
    nb = s.size
    ss = 0.0
    su = 0.0
    for i in range(nb):
        ss += s[i] * s[i]
        su += s[i] * u[i]
    den = su + ss
    if not abs(den) > 1e-12 * ss or ss == 0.0:
        return 1.0
    sH = np.zeros(nb)
    for i in range(nb):
        si = s[i]
        if si != 0.0:
            for k in range(nb):
                sH[k] += si * H[i, k]
    shr = 0.0
    for k in range(nb):
        shr += sH[k] * rn[k]
    for i in range(nb):
        ui = u[i] / den
        if ui != 0.0:
            for k in range(nb):
                H[i, k] -= ui * sH[k]
    return 1.0 - shr / den


@njit
def chord_broyden(
    x, r, Kinv, blk, pad, rod_row, scale, tol, rate, max_it, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m,
    curv, lenx, ptx, ptz, tan0,
):  # fmt: skip
    """:func:`chord_planar` with each block of ``Kinv`` (updated in place) improved by
    :func:`broyden_update` after every step; (status, iterations)."""
    n = x.size
    S = Lc.size
    R, nb = blk.shape
    A_max = max(curv.shape[1], 1)
    ct = np.complex128
    xl = np.empty(n, ct)
    o = np.empty(n, ct)
    locc = np.empty((LOCAL_ROWS, S), ct)
    core0 = np.empty((CORE_ROWS, S), ct)
    locr = np.empty((R, LOCAL_ROWS, A_max), ct)
    rod0 = np.empty((R, ROD_ROWS, A_max), ct)
    cw = np.empty((3, S), ct)
    rw = np.empty((3, A_max), ct)
    sw = np.empty((3, max(S, A_max)), ct)
    ry = np.empty(nb)
    u = np.empty(nb)
    steps = np.zeros((R, nb))
    res_old = np.inf
    for it in range(max_it):
        for i in range(n):
            xl[i] = x[i]
        residual_lane0(
            xl, o, locc, core0, locr, rod0, cw, rw, sw, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m,
            curv, lenx, ptx, ptz, tan0,
        )  # fmt: skip
        res = 0.0
        for i in range(n):
            r[i] = o[i].real
            if rod_row[i]:
                v = abs(r[i]) / scale[i]
                if not v <= res:  # (NaN propagates)
                    res = v
        if res <= tol:
            return 1, it
        if not res < rate * res_old:
            return 0, it
        res_old = res
        for j in range(R):
            for i in range(nb):
                ry[i] = 0.0 if pad[j, i] else r[blk[j, i]]
            H = Kinv[j]
            for i in range(nb):
                acc = 0.0
                for k in range(nb):
                    acc += H[i, k] * ry[k]
                u[i] = acc
            if it > 0:  # H_new r = u (1 - (s^T H r) / den) (broyden_update), without a second product
                f = broyden_update(H, steps[j], u, ry)
                for i in range(nb):
                    u[i] *= f
            for i in range(nb):
                if pad[j, i]:
                    steps[j, i] = 0.0
                else:
                    steps[j, i] = -u[i]
                    x[blk[j, i]] -= u[i]
    return 0, max_it

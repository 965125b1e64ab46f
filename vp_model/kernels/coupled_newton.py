"""The coupled contact's planar Newton loop, compiled (numba): block-arrow solve and line search.

:func:`vp_model.coupled.statics.newton_kkt` (damped Newton on the KKT residual, backtracking
on the scaled residual) for planar systems without tendons, with no Python per iteration:
the residual and Jacobian of :func:`vp_model.kernels.coupled_jacobian.residual_jacobian`, the
step by :meth:`vp_model.coupled.system.CoupledSystem.newton_step`'s block-arrow elimination
(each rod's block by Gaussian elimination with partial pivoting, :func:`lu_solve`, then the
core's Schur complement).  The numpy twins: ``CoupledSystem.newton_step`` and ``numpy.linalg.solve``.

Status codes of :func:`newton_planar` (the messages are :func:`vp_model.coupled.statics.newton_kkt`'s):
``CONVERGED``, ``FLOOR`` (converged to the round-off floor), ``LINE_SEARCH``, ``SINGULAR``,
``MAX_ITERATIONS``.
"""

from __future__ import annotations

import numpy as np

from .coupled_jacobian import residual_jacobian
from .jit import njit

__all__ = [
    "CONVERGED",
    "FLOOR",
    "LINE_SEARCH",
    "MAX_ITERATIONS",
    "SINGULAR",
    "block_step",
    "lu_solve",
    "newton_planar",
    "rod_multipliers",
]

CONVERGED, FLOOR, LINE_SEARCH, SINGULAR, MAX_ITERATIONS = 0, 1, 2, 3, 4


@njit
def lu_solve(A, B, n, nr):
    """A[:n, :n] X = B[:n, :nr] in place (A overwritten by its elimination, B by X), Gaussian
    elimination with partial pivoting; False if a pivot is zero or not finite (singular)."""
    for c in range(n):
        p = c
        big = abs(A[c, c])
        for i in range(c + 1, n):
            v = abs(A[i, c])
            if v > big:
                big, p = v, i
        if not (big > 0.0 and big < np.inf):
            return False
        if p != c:
            for k in range(c, n):
                A[c, k], A[p, k] = A[p, k], A[c, k]
            for k in range(nr):
                B[c, k], B[p, k] = B[p, k], B[c, k]
        d = A[c, c]
        for i in range(c + 1, n):
            f = A[i, c] / d
            if f != 0.0:
                for k in range(c + 1, n):
                    A[i, k] -= f * A[c, k]
                for k in range(nr):
                    B[i, k] -= f * B[c, k]
    for c in range(n - 1, -1, -1):
        d = A[c, c]
        for k in range(nr):
            acc = B[c, k]
            for i in range(c + 1, n):
                acc -= A[c, i] * B[i, k]
            B[c, k] = acc / d
    return True


@njit
def _square_block(J, blk, j, p, nk, r, Z, G, W):
    """Z (2p, nk + 1) <- K_yy^-1 [K_yc | r_y] of rod ``j`` whose KKT block [[H, G^T], [G, 0]] has
    as many compatibility rows as primal unknowns ``p`` (tied holes, 2 arcs per spacing): G z_y
    = b_lam, then G^T z_lam = b_y - H z_y, two eliminations of size p (:func:`lu_solve`) instead
    of one of size 2p (about a third of the arithmetic); False if G is singular."""
    nz = nk + 1
    for a in range(p):  # G and b_lam (the compatibility rows of [K_yc | r_y])
        ra = blk[j, p + a]
        for b in range(p):
            G[a, b] = J[ra, blk[j, b]]
        for c in range(nk):
            W[a, c] = J[ra, c]
        W[a, nk] = r[ra]
    if not lu_solve(G, W, p, nz):  # z_y = G^-1 b_lam
        return False
    for a in range(p):  # b_y - H z_y (H = J[primal rows, primal columns])
        ya = blk[j, a]
        for c in range(nz):
            acc = J[ya, c] if c < nk else r[ya]
            for b in range(p):
                acc -= J[ya, blk[j, b]] * W[b, c]
            Z[p + a, c] = acc
            Z[a, c] = W[a, c]
    for a in range(p):  # G^T (J's primal rows x compatibility columns)
        ya = blk[j, a]
        for b in range(p):
            G[a, b] = J[ya, blk[j, p + b]]
        for c in range(nz):
            W[a, c] = Z[p + a, c]
    if not lu_solve(G, W, p, nz):  # z_lam = G^-T (b_y - H z_y)
        return False
    for a in range(p):
        for c in range(nz):
            Z[p + a, c] = W[a, c]
    for a in range(2 * p, Z.shape[0]):  # the padding
        for c in range(nz):
            Z[a, c] = 0.0
    return True


@njit
def block_step(J, r, nk, blk, pad, dx, Kinv, npr, square):
    """dx (n,) with J dx = -r by the block-arrow structure (core ``nk`` unknowns first, rod blocks
    ``blk``/``pad`` (R, nb) independent of each other); ``Kinv`` (R, nb, nb) <- each rod block's
    inverse K_yy^-1 (identity on the padding; the condensed rods' chord iterations reuse it) if
    it has R rows (an empty array: not formed).  With ``square`` (and no ``Kinv``) a rod whose
    block has as many compatibility rows as primal unknowns ``npr[j]`` (R,) takes
    :func:`_square_block` (the statics' Newton; the same dx to round-off); else each block by
    Gaussian elimination of the whole block (without ``Kinv``: up to the block's last unknown,
    the trailing padding of a shorter rod left out, the same bits).  False if a block or the
    Schur complement is singular."""
    R, nb = blk.shape
    n = r.size
    want = Kinv.shape[0] == R and R > 0
    nz = nk + 1 + (nb if want else 0)
    A = np.empty((nb, nb))
    Z = np.empty((nb, nz))
    Sc = np.empty((nk, nk))
    rc = np.empty((nk, 1))
    for a in range(nk):
        rc[a, 0] = -r[a]
        for c in range(nk):
            Sc[a, c] = J[a, c]
    Zs = np.empty((R, nb, nk + 1))
    G = np.empty((nb, nb) if square else (1, 1))
    W = np.empty((nb, nk + 1) if square else (1, 1))
    for j in range(R):
        p = npr[j]
        nc = 0
        for a in range(p, nb):
            if not pad[j, a]:
                nc += 1
        done = square and not want and nc == p and _square_block(J, blk, j, p, nk, r, Z, G, W)
        # the block's extent: up to its last unknown (the padding trails; padded rows and
        # columns are an identity that the elimination leaves as it is, so eliminating the
        # leading ``nj`` alone gives the same bits); the whole block where K_yy^-1 is wanted
        nj = nb
        if not want:
            nj = nb - nb  # a runtime 0: a literal one makes numba compile lu_solve for Literal[int](0) too
            for a in range(nb):
                if not pad[j, a]:
                    nj = a + 1
        for a in range(0 if done else nj):
            for b in range(nj):
                A[a, b] = 0.0 if (pad[j, a] or pad[j, b]) else J[blk[j, a], blk[j, b]]
            if pad[j, a]:
                A[a, a] = 1.0
            for c in range(nk):
                Z[a, c] = 0.0 if pad[j, a] else J[blk[j, a], c]
            Z[a, nk] = 0.0 if pad[j, a] else r[blk[j, a]]
            if want:
                for b in range(nb):
                    Z[a, nk + 1 + b] = 1.0 if a == b else 0.0
        if not done and not lu_solve(A, Z, nj, nz):
            return False
        for a in range(nb if done else nj):
            for c in range(nk + 1):
                Zs[j, a, c] = Z[a, c]
            if want:
                for b in range(nb):
                    Kinv[j, a, b] = Z[a, nk + 1 + b]
        # Schur complement: Sc -= K_cy Z, rc += K_cy Z_r  (K_cy = J[core, blk])
        for a in range(nk):
            for b in range(nb):
                if pad[j, b]:
                    continue
                kcy = J[a, blk[j, b]]
                if kcy != 0.0:
                    for c in range(nk):
                        Sc[a, c] -= kcy * Z[b, c]
                    rc[a, 0] += kcy * Z[b, nk]
    if not lu_solve(Sc, rc, nk, nk - nk + 1):  # (a runtime 1, not a literal: one compiled signature)
        return False
    for i in range(n):
        dx[i] = 0.0
    for a in range(nk):
        dx[a] = rc[a, 0]
    for j in range(R):
        for a in range(nb):
            if pad[j, a]:
                continue
            v = -Zs[j, a, nk]
            for c in range(nk):
                v -= Zs[j, a, c] * rc[c, 0]
            dx[blk[j, a]] = v
    return True


@njit
def scaled_norm(r, scale):
    """max |r_i| / scale_i, inf if not finite (:meth:`CoupledSystem.scaled_norm`)."""
    v = 0.0
    for i in range(r.size):
        a = abs(r[i]) / scale[i]
        if not a <= v:
            v = a
    return v if v < np.inf else np.inf


@njit
def newton_planar(
    x, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, blk, pad, npr,
    scale, tol, max_iterations, max_halvings, h, r, J, Kinv, with_j0,
):  # fmt: skip
    """Damped Newton from x (n,) (updated in place) as :func:`vp_model.coupled.statics.newton_kkt`:
    (status, iterations, scaled residual).  ``r``, ``J`` (n,), (n, n): on entry the residual and
    Jacobian at x if ``with_j0``, on exit at the last x (J at the last accepted step);
    ``Kinv`` (R, nb, nb) the rod blocks' inverses of the last step (or an empty array: none)."""
    n = x.size
    nk = Lc.size
    dx = np.empty(n)
    xt = np.empty(n)
    rt = np.empty(n)
    np_rows = np.zeros(blk.shape[0], np.int64)
    # runtime flags, not literals: a literal argument compiles the callee once more per value
    j_none, j_full, no = n - n, n - n + 1, n < 0
    if not with_j0:
        residual_jacobian(
            x, r, J, j_full, h, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0,
            blk, pad, npr,
        )  # fmt: skip
    res = scaled_norm(r, scale)
    for it in range(max_iterations + 1):
        if res <= tol:
            return CONVERGED, it, res
        if it == max_iterations:
            break
        if not block_step(J, r, nk, blk, pad, dx, Kinv, np_rows, no):
            return SINGULAR, it, res
        for i in range(n):
            if not np.isfinite(dx[i]):
                return SINGULAR, it, res
        t = 1.0
        ok = False
        rest = res
        for _ in range(max_halvings):
            for i in range(n):
                xt[i] = x[i] + t * dx[i]
            residual_jacobian(
                xt, rt, J, j_none, h, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz,
                tan0, blk, pad, npr,
            )  # fmt: skip
            rest = scaled_norm(rt, scale)
            if rest < (1 - 1e-4 * t) * res or (rest < res and t < 1e-3):
                ok = True
                break
            t *= 0.5
        if not ok:
            if res <= 100 * tol:
                return FLOOR, it, res
            return LINE_SEARCH, it, res
        for i in range(n):
            x[i] = xt[i]
            r[i] = rt[i]
        res = rest
        if res > tol and it + 1 < max_iterations:  # the Jacobian only where another step follows
            residual_jacobian(
                x, r, J, j_full, h, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz,
                tan0, blk, pad, npr,
            )  # fmt: skip
    return MAX_ITERATIONS, max_iterations, res


@njit
def rod_multipliers(J, r, blk, pad, n_primal_rows, x):
    """Each rod's multipliers by least squares of its stationarity rows (the start of the statics,
    :func:`vp_model.coupled.statics.initial_guess`): G lam = -r_rows with G = J[rows, mult], by
    the normal equations (G^T G) lam = -G^T r_rows; x updated in place.  ``n_primal_rows`` (R,):
    each rod's primal unknowns (the first entries of its block).  False if G^T G is singular."""
    R, nb = blk.shape
    for j in range(R):
        pj = n_primal_rows[j]
        nc = 0
        for a in range(pj, nb):
            if not pad[j, a]:
                nc += 1
        N = np.zeros((nc, nc))
        b = np.zeros((nc, 1))
        for c1 in range(nc):
            col1 = blk[j, pj + c1]
            for a in range(pj):
                g1 = J[blk[j, a], col1]
                if g1 == 0.0:
                    continue
                b[c1, 0] -= g1 * r[blk[j, a]]
                for c2 in range(nc):
                    N[c1, c2] += g1 * J[blk[j, a], blk[j, pj + c2]]
        if not lu_solve(N, b, nc, nc - nc + 1):  # (a runtime 1: see block_step)
            return False
        for c in range(nc):
            x[blk[j, pj + c]] = b[c, 0]
    return True

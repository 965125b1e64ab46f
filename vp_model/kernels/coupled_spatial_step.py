"""The coupled KKT system's Newton step, compiled (numba): the block-arrow elimination.

:meth:`vp_model.coupled.blocks.BlockArrow.newton_step_numpy` (its numpy twin, held to it by
``tests/test_coupled_spatial_kernel.py``) without numpy temporaries: each rod's block K_yy
(its primal unknowns and multipliers) solved against its core columns and residual, the
core's Schur complement S = K_cc - K_cy K_yy^-1 K_yc, then the rods back-substituted.  The
core unknowns are the first ``nk`` of x.  The dense solves are :func:`gauss_solve` (Gaussian
elimination with partial pivoting, written out: ``numpy.linalg.solve`` inside numba costs
about 20 s of cold compile for no run-time gain at these sizes).
"""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = ["block_step", "gauss_solve"]


@njit(error_model="numpy")
def gauss_solve(W, n, m):
    """W[:n, :n] X = W[:n, n:n + m] in place, X into W[:n, n:n + m] (the augmented matrix, rows
    contiguous): Gaussian elimination with partial pivoting (the row of the largest |pivot|, as
    LAPACK's ``getrf``); False if a pivot is zero or not finite (singular)."""
    e = n + m
    for c in range(n):
        p = c
        big = abs(W[c, c])
        for i in range(c + 1, n):
            v = abs(W[i, c])
            if v > big:
                big = v
                p = i
        if not (big > 0.0 and big < np.inf):
            return False
        if p != c:
            for k in range(c, e):
                t = W[c, k]
                W[c, k] = W[p, k]
                W[p, k] = t
        d = W[c, c]
        for i in range(c + 1, n):
            f = W[i, c] / d
            if f != 0.0:
                for k in range(c + 1, e):
                    W[i, k] -= f * W[c, k]
    for c in range(n - 1, -1, -1):
        for i in range(c + 1, n):
            f = W[c, i]
            if f != 0.0:
                for k in range(n, e):
                    W[c, k] -= f * W[i, k]
        d = W[c, c]
        for k in range(n, e):
            W[c, k] /= d
    return True


@njit(error_model="numpy")
def _square_block(J, r, nk, blk, j, p, Z, W):
    """Z[:, nb:] <- K_yy^-1 [K_yc | r_y] of rod ``j`` whose KKT block [[H, G^T], [G, 0]] has as
    many compatibility rows as primal unknowns ``p`` (tied holes, 2 arcs per spacing): G z_y =
    b_lam, then G^T z_lam = b_y - H z_y, two eliminations of size p (:func:`gauss_solve`)
    instead of one of size 2p; ``W`` (p, p + nk + 1) work; False if G is singular."""
    nb = Z.shape[0]
    nz = nk + 1
    for a in range(p):  # [G | b_lam]
        ra = blk[j, p + a]
        for b in range(p):
            W[a, b] = J[ra, blk[j, b]]
        for c in range(nk):
            W[a, p + c] = J[ra, c]
        W[a, p + nk] = r[ra]
    if not gauss_solve(W, p, nz):
        return False
    for a in range(p):  # z_y, and b_y - H z_y into Z's multiplier rows
        ya = blk[j, a]
        for c in range(nz):
            acc = J[ya, c] if c < nk else r[ya]
            for b in range(p):
                acc -= J[ya, blk[j, b]] * W[b, p + c]
            Z[p + a, nb + c] = acc
            Z[a, nb + c] = W[a, p + c]
    for a in range(p):  # [G^T | b_y - H z_y]
        ya = blk[j, a]
        for b in range(p):
            W[a, b] = J[ya, blk[j, p + b]]
        for c in range(nz):
            W[a, p + c] = Z[p + a, nb + c]
    if not gauss_solve(W, p, nz):
        return False
    for a in range(p):
        for c in range(nz):
            Z[p + a, nb + c] = W[a, p + c]
    for a in range(2 * p, nb):  # the padding
        for c in range(nz):
            Z[a, nb + c] = 0.0
    return True


@njit(error_model="numpy")
def block_step(J, r, nk, blk, pad, dx, npr, square):
    """dx (n,) <- the solution of J dx = -r (``blk``, ``pad`` (R, nb): each rod's unknowns,
    padding); False (dx untouched) if a block or the Schur complement is singular.  With
    ``square`` a rod whose block has as many compatibility rows as primal unknowns ``npr[j]``
    (R,) takes :func:`_square_block` (the statics' Newton; the same dx to round-off); the others
    are eliminated up to their last unknown (a shorter rod's trailing padding left out, the
    same bits)."""
    R, nb = blk.shape
    Sc = np.empty((nk, nk + 1))  # the Schur complement, augmented by its right-hand side
    for a in range(nk):
        Sc[a, nk] = r[a]  # solved: -du
        for c in range(nk):
            Sc[a, c] = J[a, c]
    Zs = np.empty((R, nb, nb + nk + 1))  # per rod: [K_yy | K_yc | r_y] -> [. | Z_u | Z_r]
    W = np.empty((nb, nb + nk + 1) if square else (1, 1))
    for j in range(R):
        Z = Zs[j]
        p = npr[j]
        nc = 0
        for a in range(p, nb):
            if not pad[j, a]:
                nc += 1
        if square and nc == p and _square_block(J, r, nk, blk, j, p, Z, W):
            pass
        else:
            # the leading nj rows and columns only (the block up to its last unknown: the
            # padding trails), [K_yy | K_yc | r_y] packed with K_yc from column nj, the solution
            # moved to column nb after: the padding (an identity the elimination leaves as it
            # is) changes no bit of the solution
            nj = nb - nb  # a runtime 0: a literal one makes numba compile gauss_solve for Literal[int](0) too
            for a in range(nb):
                if not pad[j, a]:
                    nj = a + 1
            for a in range(nj):
                for b in range(nj):
                    Z[a, b] = 0.0 if (pad[j, a] or pad[j, b]) else J[blk[j, a], blk[j, b]]
                if pad[j, a]:
                    Z[a, a] = 1.0
                for c in range(nk):
                    Z[a, nj + c] = 0.0 if pad[j, a] else J[blk[j, a], c]
                Z[a, nj + nk] = 0.0 if pad[j, a] else r[blk[j, a]]
            if not gauss_solve(Z, nj, nk + 1):
                return False
            for a in range(nj):
                for c in range(nk, -1, -1):  # right to left: the columns may overlap
                    Z[a, nb + c] = Z[a, nj + c]
        for a in range(nk):  # Schur complement: [S | r_c] -= K_cy [Z_u | Z_r]
            for b in range(nb):
                if pad[j, b]:
                    continue
                kcy = J[a, blk[j, b]]
                if kcy != 0.0:
                    for c in range(nk + 1):
                        Sc[a, c] -= kcy * Z[b, nb + c]
    if not gauss_solve(Sc, nk, nk - nk + 1):  # (not a literal 1: one compiled signature)
        return False
    for i in range(dx.size):
        dx[i] = 0.0
    for a in range(nk):
        dx[a] = -Sc[a, nk]
    for j in range(R):
        for a in range(nb):
            if not pad[j, a]:
                v = -Zs[j, a, nb + nk]
                for c in range(nk):
                    v += Zs[j, a, nb + c] * Sc[c, nk]
                dx[blk[j, a]] = v
    return True

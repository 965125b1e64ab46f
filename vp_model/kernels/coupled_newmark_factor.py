"""The monolithic Newmark step's refresh for the planar coupled contact, compiled (numba).

:meth:`vp_model.coupled.newmark.MonolithicNewmark._factor` forms the kept factors of the joint
iteration matrix by its block-arrow structure in numpy (the rods' K_yy blocks gathered,
padded with the identity and inverted as a stack, their coupling columns and the core's
Schur complement): ~0.9 ms per refresh on the prototype (n 152, four rod blocks of 48, two
of them half padding), most of it the gathers and broadcasts around the inversions.
:func:`arrow_blocks` forms the same factors in one pass over the unpadded entries (each
rod's block by :func:`~vp_model.kernels.coupled_newton.lu_solve` on [I | K_yc | K_yv], the
inverse and Z = K_yy^-1 G_ya in one elimination), :func:`arrow_schur` the h-dependent Schur
complement S = I - k_q A_q - k_v A_v - sum_j C_j Z_j and its inverse.  :func:`dphi_dy` is
:meth:`MonolithicNewmark._dphi_dy` (the complex step of Eq. (45)'s mu |f_n| sat(d-dot /
d_sat) on the rods' unknowns, one lane per column) in closed form: f_n = mu_x cos theta -
mu_z sin theta at a hole, theta the sum of the rod's arc angles beta h / m up to the hole
(as :func:`vp_model.kernels.coupled_newmark._friction`).  Numpy twins: ``_factor`` and
``_dphi_dy`` (:data:`vp_model.coupled.newmark_refresh.COMPILED` ``[0] = False``); the tests
hold them together.  Units: SI.
"""

from __future__ import annotations

import numpy as np

from .coupled_newton import lu_solve
from .jit import njit

__all__ = ["arrow_blocks", "arrow_schur", "dphi_dy"]


@njit
def _square_inverse(A, B, P, h, nv, W):
    """K^-1 of a rod's KKT block K = A[:P, :P] = [[H, C], [G, 0]] with h = P / 2 primal unknowns
    and as many compatibility rows (tied holes: G and C square, C = G^T without friction):
    K^-1 = [[0, G^-1], [C^-1, -C^-1 H G^-1]], two eliminations of size h instead of one of size
    2 h.  ``B[:P, :P]`` <- K^-1 and ``B[:P, P:P + nv]`` <- K^-1 B[:P, P:P + nv] (z_y = G^-1 b_l,
    z_l = C^-1 (b_y - H z_y)); ``W`` (5, nb, nb + 2 nk) work.  False if G or C is singular."""
    Gi, Ci, Gw, T, U = W[0], W[1], W[2], W[3], W[4]
    for a in range(h):
        for b in range(h):
            Gw[a, b] = A[h + a, b]
            Gi[a, b] = 1.0 if a == b else 0.0
    if not lu_solve(Gw, Gi, h, h):
        return False
    for a in range(h):
        for b in range(h):
            Gw[a, b] = A[a, h + b]
            Ci[a, b] = 1.0 if a == b else 0.0
    if not lu_solve(Gw, Ci, h, h):
        return False
    for a in range(h):  # T = H G^-1, and the right-hand sides' z_y = G^-1 b_l
        for b in range(h):
            T[a, b] = 0.0
        for k in range(h):
            f = A[a, k]
            if f != 0.0:
                for b in range(h):
                    T[a, b] += f * Gi[k, b]
        for c in range(nv):
            acc = 0.0
            for k in range(h):
                acc += Gi[a, k] * B[h + k, P + c]
            Gw[a, c] = acc
    for a in range(h):  # u = b_y - H z_y
        for c in range(nv):
            acc = B[a, P + c]
            for k in range(h):
                acc -= A[a, k] * Gw[k, c]
            U[a, c] = acc
    for a in range(h):
        for c in range(nv):
            acc = 0.0
            for k in range(h):
                acc += Ci[a, k] * U[k, c]
            B[h + a, P + c] = acc
            B[a, P + c] = Gw[a, c]
        for b in range(h):
            acc = 0.0
            for k in range(h):
                acc -= Ci[a, k] * T[k, b]
            B[a, b] = 0.0
            B[a, h + b] = Gi[a, b]
            B[h + a, b] = Ci[a, b]
            B[h + a, h + b] = acc
    return True


@njit
def arrow_blocks(Kyy, Acy, Kyc, Kyv, has_v, blk, pad, nk, npr, DT, Cb, Z0, Zv, A, B, W):
    """The h-independent factors: ``DT`` (R, nb, nb) <- the rods' K_yy blocks' inverses transposed
    (the identity on padding), ``Cb`` (R, nb, nk) <- -(M^-1 K_cy)'s block columns, ``Z0``, ``Zv``
    (R, nb, nk) <- K_yy^-1 K_yc, K_yy^-1 K_yv (zero on padding; ``Zv`` only with ``has_v``).
    ``Kyy`` (n - nk, n - nk), ``Acy`` (nk, n - nk), ``Kyc``, ``Kyv`` (n - nk, nk); ``blk``, ``pad``
    (R, nb) the blocks' unknowns (absolute indices; each rod's ``npr`` primal ones first, then its
    compatibility rows); ``A`` (nb, nb), ``B`` (nb, nb + 2 nk), ``W`` (5, nb, nb + 2 nk) work.  A
    block with as many compatibility rows as primal unknowns and a zero lower right (tied holes)
    is inverted by :func:`_square_inverse`.  False if a block is singular."""
    R, nb = blk.shape
    nv = 2 * nk if has_v else nk
    idx = np.empty(nb, np.int64)
    for j in range(R):
        p = nb - nb  # a runtime 0: a literal one makes numba compile the solves for Literal[int](0) too
        for b in range(nb):
            if not pad[j, b]:
                idx[p] = blk[j, b] - nk
                p += 1
        for b in range(p):
            ib = idx[b]
            for c in range(p):
                A[b, c] = Kyy[ib, idx[c]]
                B[b, c] = 0.0
            B[b, b] = 1.0
            for k in range(nk):
                B[b, p + k] = Kyc[ib, k]
                if has_v:
                    B[b, p + nk + k] = Kyv[ib, k]
        P = p
        h = npr[j]
        square = 2 * h == P
        for b in range(h if square else 0, P):
            for c in range(h, P):
                if A[b, c] != 0.0:
                    square = False
        if square:
            if not _square_inverse(A, B, P, h, nv, W):
                return False
        elif not lu_solve(A, B, P, P + nv):
            return False
        for b in range(nb):
            for c in range(nb):
                DT[j, b, c] = 1.0 if b == c else 0.0
            for k in range(nk):
                Cb[j, b, k] = 0.0
                Z0[j, b, k] = 0.0
                Zv[j, b, k] = 0.0
        p = 0
        for b in range(nb):  # row p of the unpadded block is block position b
            if pad[j, b]:
                continue
            c2 = 0
            for c in range(nb):
                if not pad[j, c]:
                    DT[j, c, b] = B[p, c2]  # (K^-1)[b, c] transposed
                    c2 += 1
            for k in range(nk):
                Cb[j, b, k] = -Acy[k, idx[p]]
                Z0[j, b, k] = B[p, P + k]
                if has_v:
                    Zv[j, b, k] = B[p, P + nk + k]
            p += 1
    return True


@njit
def arrow_schur(Aq, Av, Cb, Z0, Zv, has_v, kq, kv, Z, Sinv, S, W):
    """``Z`` (R, nb, nk) <- k_q Z0 + k_v Zv, ``Sinv`` (nk, nk) <- (I - k_q A_q - k_v A_v - sum_j
    C_j Z_j)^-1 (``S``, ``W`` (nk, nk) work); False if S is singular or a factor not finite."""
    R, nb, nk = Z.shape
    for j in range(R):
        for b in range(nb):
            for k in range(nk):
                Z[j, b, k] = kq * Z0[j, b, k] + (kv * Zv[j, b, k] if has_v else 0.0)
    for i in range(nk):
        for c in range(nk):
            S[i, c] = (1.0 if i == c else 0.0) - kq * Aq[i, c] - kv * Av[i, c]
            W[i, c] = 1.0 if i == c else 0.0
    for j in range(R):
        for b in range(nb):
            for i in range(nk):
                f = Cb[j, b, i]
                if f != 0.0:
                    for c in range(nk):
                        S[i, c] -= f * Z[j, b, c]
    if not lu_solve(S, W, nk, nk):
        return False
    ok = True
    for i in range(nk):
        for c in range(nk):
            Sinv[i, c] = W[i, c]
            ok = ok and np.isfinite(W[i, c])
    for j in range(R):
        for b in range(nb):
            for k in range(nk):
                ok = ok and np.isfinite(Z[j, b, k])
    return ok


@njit
def dphi_dy(X, sat, mu, nk, arc_span, a_end, m, curv, lenx, ptx, ptz, out):
    """``out`` (R e, n - nk) <- d phi / d y of phi = mu |f_n| sat at the rods X (n,) and the
    saturations ``sat`` (R, e) = clip(d-dot / d_sat, -1, 1): f_n = mu_x cos theta - mu_z sin theta,
    theta = sum_{a <= a_end[k]} beta_a h_a / m (as :func:`~vp_model.kernels.coupled_newmark._friction`),
    the sign of f_n held (the complex step's); the core's columns are not rows of y."""
    R, e = ptx.shape
    A = curv.shape[1]
    for i in range(out.shape[0]):
        for c in range(out.shape[1]):
            out[i, c] = 0.0
    for j in range(R):
        th, k = 0.0, 0
        for a in range(A):
            ci, li = curv[j, a], lenx[j, arc_span[a]]
            if ci >= 0 and li >= 0:
                th += X[ci] * X[li] / m
            if k < e and a == a_end[k]:
                px, pz = ptx[j, k], ptz[j, k]
                if px >= 0:
                    cs, sn = np.cos(th), np.sin(th)
                    fs = X[px] * cs - X[pz] * sn
                    w = mu * (1.0 if fs > 0 else (-1.0 if fs < 0 else 0.0)) * sat[j, k]
                    row = j * e + k
                    dth = -(X[px] * sn + X[pz] * cs) * w  # d f_s / d theta, weighted
                    if px >= nk:
                        out[row, px - nk] += cs * w
                    if pz >= nk:
                        out[row, pz - nk] -= sn * w
                    for b in range(a + 1):  # theta's arcs: d (beta h) / d beta = h, / d h = beta
                        cb, lb = curv[j, b], lenx[j, arc_span[b]]
                        if cb >= 0 and lb >= 0:
                            if cb >= nk:
                                out[row, cb - nk] += dth * X[lb] / m
                            if lb >= nk:
                                out[row, lb - nk] += dth * X[cb] / m
                k += 1

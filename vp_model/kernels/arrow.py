"""The block-arrow solve of the monolithic Newmark step's iteration matrix, with its kept factors
(:meth:`vp_model.coupled.newmark.MonolithicNewmark._factor`; planar and spatial chunks alike:
:mod:`vp_model.kernels.coupled_newmark`, :mod:`~vp_model.kernels.coupled_newmark_spatial`).
Its own module, so that the spatial kernels' cache stamps do not depend on the planar
iteration's source.  Units: those of the residual it solves for.
"""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = ["arrow_apply", "arrow_lean", "arrow_solve", "last_unknowns"]


@njit
def last_unknowns(pad):
    """(R,) int: per block (row of ``pad`` (R, nb)), the position past its last unpadded one (a
    shorter rod's padding trails: the sums of :func:`arrow_lean` stop there)."""
    R, nb = pad.shape
    nv = np.zeros(R, np.int64)
    for j in range(R):
        for b in range(nb):
            if not pad[j, b]:
                nv[j] = b + 1
    return nv


@njit
def arrow_solve(DT, Cb, Z, Sinv, blk, pad, r, d, w, t):
    """:func:`arrow_lean` over each block's unpadded positions (:func:`last_unknowns`)."""
    arrow_lean(DT, Cb, Z, Sinv, blk, pad, r, d, w, t, last_unknowns(pad))


@njit
def arrow_apply(DT, Cb, Z, Sinv, blk, pad, r, d, w, t):
    """:func:`arrow_lean` over every block position (see there)."""
    R, nb = blk.shape
    arrow_lean(DT, Cb, Z, Sinv, blk, pad, r, d, w, t, np.full(R, nb, np.int64))


@njit
def arrow_lean(DT, Cb, Z, Sinv, blk, pad, r, d, w, t, nv):
    """d (n,) with G d = r by the block-arrow factors of
    :meth:`vp_model.coupled.newmark.MonolithicNewmark._factor`: w_j = K_yy,j^-1 r_y,j (``DT`` the
    blocks' inverses transposed, so the sums run as column sweeps), d_a = S^-1 (r_a - sum_j
    C_j w_j) (``Cb`` (R, nb, nk) the core rows' block columns), d_y,j = w_j - Z_j d_a; ``w``
    (R, nb) and ``t`` (nk,) work; ``nv`` (R,): the positions past the last unpadded one of each
    block are skipped (padding: a zero of DT's off-diagonal, Cb and Z; the same sums)."""
    R, nb = blk.shape
    nk = Sinv.shape[0]
    for k in range(nk):
        t[k] = r[k]
    for j in range(R):
        nj = nv[j]
        for c in range(nb):
            w[j, c] = 0.0
        for b in range(nj):
            if pad[j, b]:
                continue
            g = r[blk[j, b]]
            if g != 0.0:
                for c in range(nj):
                    w[j, c] += DT[j, b, c] * g
        for b in range(nj):
            wb = w[j, b]
            for k in range(nk):
                t[k] -= Cb[j, b, k] * wb
    for k in range(nk):
        acc = 0.0
        for c in range(nk):
            acc += Sinv[k, c] * t[c]
        d[k] = acc
    for j in range(R):
        for b in range(nv[j]):
            if pad[j, b]:
                continue
            acc = w[j, b]
            for c in range(nk):
                acc -= Z[j, b, c] * d[c]
            d[blk[j, b]] = acc

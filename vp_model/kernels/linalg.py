"""Dense linear algebra of the kernels: Gaussian elimination and an LU pair, defined once.

Small systems (the contact least squares' augmented systems of
:func:`vp_model.contact.ls_operator`, the mass matrix M_wgt of Eq. (57), Newton matrices of
a few dozen unknowns) solved in place by scalar loops: for these sizes a LAPACK call's
overhead exceeds the arithmetic.  Generic over float64 / complex128: pivots are chosen on
the real parts so that a complex-step lane follows the real run's pivot sequence (the
derivative is then exact to round-off).
"""

from __future__ import annotations

from .jit import njit

__all__ = ["gauss_solve", "lu_factor", "lu_solve"]


@njit
def gauss_solve(K, B):
    """Solve K X = B in place (X in B; K overwritten), partial pivoting on |Re|.

    Returns False (and leaves B partly reduced) if a pivot is exactly zero, True otherwise;
    callers that cannot report failure fill their output with NaN on False.
    """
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


@njit
def lu_factor(G, piv):
    """LU factorisation in place with partial pivoting on |G| (real matrices); False if singular."""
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


@njit
def lu_solve(LU, piv, b, out):
    """out = G^-1 b from :func:`lu_factor`'s LU and pivots."""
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

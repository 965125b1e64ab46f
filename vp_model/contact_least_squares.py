"""The rod-equilibrium contact least squares, Eqs. (32)-(34), (47)-(48), (59): closed form and iterative.

For each tensioned rod the residuals of its static equilibrium with fixed friction signs are
*linear* in the contact magnitudes f_c::

    [f_eq; m_eq] = A f + b,   A[:, c] = [f_hat_c ; p_rod,c x f_hat_c]   (Eq. (59))

so the paper's nonlinear least squares is a linear least-squares problem.
:func:`ls_operator` (``method="direct"`` of :func:`vp_model.contact.actuation_loads`) solves it
in closed form -- minimum norm where the rod has more contacts than equations, ordinary least
squares where it has fewer, Tikhonov-regularised (:func:`_min_norm_solve`), batched over
complex-step lanes -- and :func:`affine_contact_map` writes the solution as affine in the
friction magnitudes (the rhs b of Eqs. (47)-(48) is affine in T_end of Eq. (41) and f_fr):
f = f_T + H f_fr.  :func:`_iterative_solve` (``method="iterative"``) keeps the paper's route:
:func:`scipy.optimize.least_squares` from zero with the analytic Jacobian of Eq. (59).

All of these names are importable from :mod:`vp_model.contact` as before.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ls_operator", "affine_contact_map"]


def _min_norm_solve(A, b, reg: float = 1e-3):
    """x minimising |A x + b|^2 + (reg |A|_F)^2 |x|^2, analytic for complex step.

    A: (..., neq, nc), b: (..., neq).  For ``reg`` -> 0 this is the minimum-norm least-squares
    solution (both over- and underdetermined).  Solved through the augmented system
    [[a I, A], [A^T, -(lambda/a) I]] [r/a; x] = [-b; 0] (condition ~ cond(A), not its square as
    the normal equations), lambda = (reg |A|_F)^2.

    Why a regularisation: in planar bending the contact normals of disks c and c+1 meet at
    the centre of arc c+1, so the normals of three consecutive disks are concurrent and A is
    exactly singular (the moment row a combination of the force rows) whenever two
    consecutive arcs have equal curvature, e.g. a tendon-bent segment without gravity.  Near
    there the exact contact magnitudes grow like 1/|k_c - k_c+1|.  The Tikhonov term caps
    them smoothly at about |b| / (2 reg |A|_F); its effect is mapped by the stability study.
    """
    return -np.einsum("...ce,...e->...c", ls_operator(A, reg), b)


def ls_operator(A, reg: float = 1e-3):
    """X with x = -X b the solution of :func:`_min_norm_solve` for any b: (..., nc, neq).

    Factorised once per configuration and reused by every friction iteration.
    """
    neq, nc = A.shape[-2], A.shape[-1]
    eye = np.broadcast_to(np.eye(neq), A.shape[:-2] + (neq, neq))
    n = neq + nc
    K = np.zeros(A.shape[:-2] + (n, n), dtype=A.dtype)
    Ar = np.real(A)
    fro = np.sqrt(np.sum(Ar * Ar, axis=(-2, -1)))[..., None, None]
    a = fro / np.sqrt(neq * nc)
    lam = (reg * fro) ** 2
    rhs = np.zeros(A.shape[:-2] + (n, neq), dtype=A.dtype)
    if reg == 0 and nc > neq:
        K[..., :nc, :nc] = a * np.eye(nc)
        K[..., :nc, nc:] = np.swapaxes(A, -1, -2)
        K[..., nc:, :nc] = A
        rhs[..., nc:, :] = eye
        return np.linalg.solve(K, rhs)[..., :nc, :]
    K[..., :neq, :neq] = a * np.eye(neq)
    K[..., :neq, neq:] = A
    K[..., neq:, :neq] = np.swapaxes(A, -1, -2)
    K[..., neq:, neq:] = -(lam / a) * np.eye(nc)
    rhs[..., :neq, :] = eye
    return np.linalg.solve(K, rhs)[..., neq:, :]


def affine_contact_map(X, c_n, c_c, b_T0, T, *, friction: bool = True):
    """(f_T, H) with the contact magnitudes f = f_T + H f_fr for friction magnitudes f_fr.

    The rod equilibrium rhs of Eqs. (47)-(48) is b = b_T0 - T_end c_n - c_c^T f_fr with
    T_end = T - sum f_fr (Eq. (41)) and f = -X b (:func:`ls_operator`), so
    f_T = X (T c_n - b_T0) and H = X c_c^T - (X c_n) 1^T.  Shapes: X (..., nc, neq), c_n
    (..., neq), c_c (..., nc, neq), b_T0 (neq,); T the base tension (N).  ``friction=False``
    skips H (returned as ``None``: no friction to iterate on).
    """
    if X.ndim == 2:  # one lane: plain products
        fT = X @ (T * c_n - b_T0)
        if not friction:
            return fT, None
        return fT, X @ c_c.T - (X @ c_n)[:, None]
    fT = (X @ (T * c_n - b_T0)[..., None])[..., 0]
    if not friction:
        return fT, None
    gn = (X @ c_n[..., None])[..., 0]
    H = X @ np.swapaxes(c_c, -1, -2) - gn[..., None]
    return fT, H


def _iterative_solve(A, b, reg: float = 1e-3):
    """The paper's route: lsqnonlin-style least squares from zero with Jacobian Eq. (59).

    Minimises the same objective as :func:`_min_norm_solve`: |A x + b|^2 + (reg |A|_F)^2 |x|^2,
    the first block of the Jacobian being Eq. (59)'s columns [f_hat; p x f_hat].  A solve that
    stops before its tolerances is replaced by that closed form (never returned as it is).
    """
    from scipy.optimize import least_squares

    A = np.real(A)
    b = np.real(b)
    out = np.empty(A.shape[:-2] + (A.shape[-1],))
    for idx in np.ndindex(A.shape[:-2]):
        Ai, bi = A[idx], b[idx]
        nc = Ai.shape[1]
        w = reg * np.sqrt(np.sum(Ai * Ai))
        Jac = np.vstack([Ai, w * np.eye(nc)])
        sol = least_squares(
            lambda x: np.concatenate([Ai @ x + bi, w * x]),
            np.zeros(nc),
            jac=lambda x: Jac,
            method="trf",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
        )
        # a linear least squares: trf meets its tolerances (status > 0) on every case measured; if it
        # ever stops short (status 0: evaluation limit), the closed form of the same objective stands in
        out[idx] = sol.x if sol.success else _min_norm_solve(Ai, bi, reg)
    return out

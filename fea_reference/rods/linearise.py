"""Linearisation of the director model about an equilibrium: mass matrix and natural modes.

About a constrained equilibrium (q*, lambda*) the free vibrations q = q* + dq e^{i w t} obey

    [ H   G^T ] [dq ]         [ M  0 ] [dq ]
    [ G   0   ] [dlam] = w^2  [ 0  0 ] [dlam]

with H = the Hessian of the Lagrangian Pi + lambda* . g (the elastic and gravity stiffness,
the actuators' dead load T sum l, and the constraints' geometric (prestress) stiffness
lambda* . d^2 g), G the constraint Jacobian and M the mass matrix d^2 T / dq-dot^2 at q*:
the left matrix is exactly the KKT Jacobian the statics' Newton uses (:class:`.kkt.KKTSystem`),
so the eigenproblem is the Hessian of the Lagrangian restricted to the constraint tangent
space, without forming a null-space basis.  Solved by shift-invert Arnoldi (SuperLU of
K - sigma B on the bordered matrix; the multiplier rows give infinite eigenvalues, which the
shift-invert maps to zero).  A conservative model gives real eigenvalues; a negative one is
a static instability (divergence) and a complex pair a flutter, both reported, never shown
as a frequency.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["mass_matrix", "mass_matrix_from_terms", "modes_about", "frame_rotation"]

_H = 1e-30


def mass_matrix(model, v: np.ndarray, design) -> sp.csr_matrix:
    """The mass matrix d^2 T / dq-dot^2 at the state ``v`` (primal x primal, SI: kg, kg m, kg m^2)."""
    return mass_matrix_from_terms(model.kinetic_terms(design), v, model.n_primal)


def mass_matrix_from_terms(terms, v: np.ndarray, n: int) -> sp.csr_matrix:
    """d^2 T / dq-dot^2 at ``v`` from local kinetic terms (idx, fun(q, v) -> (dT/dq, dT/dv))."""
    rows, cols, data = [], [], []
    for idx, fun in terms:
        q = v[idx]
        nl = idx.shape[1]
        lanes = np.zeros((nl,) + idx.shape, dtype=complex)
        lanes[np.arange(nl), :, np.arange(nl)] = 1j * _H
        _, dv = fun(np.broadcast_to(q, lanes.shape).astype(complex), lanes)
        D = np.imag(dv) / _H  # (col lane, nt, row)
        data.append(D.ravel())
        rows.append(np.broadcast_to(idx[None, :, :], D.shape).ravel())
        cols.append(np.broadcast_to(idx.T[:, :, None], D.shape).ravel())
    M = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return M.tocsr()


def frame_rotation(D0: np.ndarray, dD: np.ndarray) -> np.ndarray:
    """Small rotation vector w (..., 3) with dd_i = w x d_i, from directors D0 (..., 3, 3) and their
    increments dD (rows: directors): w = 1/2 sum_i d_i x dd_i (exact for a rigid increment)."""
    return 0.5 * np.sum(np.cross(D0, dD), axis=-2)


def modes_about(model, v: np.ndarray, M: sp.spmatrix, n_modes: int, sigma: float | None = None):
    """(eigenvalues (complex, rad^2/s^2, ascending by real part), vectors (n, k)) of the pencil about ``v``.

    ``sigma`` (rad^2/s^2): the shift, default -(2 pi 0.2 Hz)^2 scaled, below zero so that a
    negative (unstable) eigenvalue near zero is found as readily as the lowest frequencies.
    """
    K = model.jacobian(v).tocsc()
    n, npr = model.n, model.n_primal
    B = sp.block_diag([M, sp.csr_matrix((n - npr, n - npr))]).tocsc()
    if sigma is None:
        sigma = -((2 * np.pi * 0.2) ** 2)
    lu = spla.splu((K - sigma * B).tocsc())
    op = spla.LinearOperator((n, n), matvec=lambda x: lu.solve(np.asarray(B @ x)), dtype=float)
    k = min(int(n_modes), npr - 2)
    ncv = min(n - 1, max(2 * k + 20, 40))
    v0 = np.random.default_rng(0).standard_normal(n)  # a fixed start: reproducible bases of repeated modes
    nu, vec = spla.eigs(op, k=k, which="LM", ncv=ncv, tol=1e-12, maxiter=20 * n, v0=v0)
    lam = sigma + 1.0 / nu
    order = np.argsort(lam.real)
    return lam[order], vec[:, order]

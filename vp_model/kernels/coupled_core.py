"""The core's own planar dynamic terms for the coupled contact's dynamics (numba).

:class:`vp_model.coupled.dynamics.CoupledDynamics` replaces the paper's actuation (Eqs.
(31)-(50)) and the rods' lumped stiffness (Eqs. (26)-(28)) by the condensed force of the
quasi-static rods, so of Eqs. (56)-(57) it needs only the core's own terms: M_wgt = G^T diag(m)
G + T^T diag(I_yy) T and V_wgt = -L E_c J_c beta + the bias accelerations and gravity through
the partials.  :func:`core_terms` forms them for a batch of lanes (the real state, or the
complex-step lanes of the Jacobian) from the chord-form chain stages of
:mod:`vp_model.kernels.chain_planar`, without the paper contact's stages that
:func:`vp_model.kernels.planar._planar_terms` carries (about 40 s of cold compilation for its
real and complex specialisations, measured).  One specialisation (complex128): a real state is
a lane with zero imaginary part.  Numpy twin: :meth:`vp_model.dynamics.planar.PlanarDynamics.terms`
with zero tensions, less the lumped rod stiffness (``CoupledDynamics.lumped_rods_removed``).
Units: SI.
"""

from __future__ import annotations

import numpy as np

from ..series import TERMS, taylor_matrix
from .chain_planar import (
    CHAIN_ROWS,
    assemble_planar,
    bias_forces_planar,
    chain_planar,
    mass_matrix_planar,
    partials_planar,
)
from .jit import njit

__all__ = ["CoreTerms", "core_terms"]

#: (TERMS, 3) power-series coefficients in w of sigma, sigma', sigma'' (as vp_model.kernels.planar)
_MAT = taylor_matrix([(1, 0), (1, 1), (1, 2)], TERMS)


@njit
def core_terms(B, Bd, L, mass, Iyy, g2, kstiff, mat, M, V):
    """M (nl, S, S) <- M_wgt and V (nl, S) <- V_wgt (Eqs. (56)-(57), the core alone: elastic
    -L E_c J_c beta, ``kstiff`` = L E_c J_c (N m^2)) at the lanes B, Bd (nl, S) of beta (1/m)
    and beta-dot (1/(m s)); ``g2`` (2 S,) = [m g_x; m g_z] (N)."""
    nl, S = B.shape
    W = np.empty((CHAIN_ROWS, S), np.complex128)
    G = np.empty((2 * S, S), np.complex128)
    F = np.empty(2 * S, np.complex128)
    Qe = np.empty(S, np.complex128)
    My = np.zeros(S, np.complex128)
    for lane in range(nl):
        beta = B[lane]
        chain_planar(beta, L, mat, S >= 0, W)  # (a runtime True: the signature planar.py compiles)
        partials_planar(W, L, G)
        mass_matrix_planar(G, L, mass, Iyy, M[lane])
        bias_forces_planar(W, Bd[lane], L, mass, g2, F)
        for i in range(S):
            Qe[i] = -kstiff[i] * beta[i]
        assemble_planar(Qe, My, F, G, L, V[lane])


class CoreTerms:
    """:func:`core_terms` for one frame set and gravity: :meth:`terms` of real or complex states."""

    def __init__(self, frames, gravity):
        c = np.ascontiguousarray
        m = c(frames.mass_kg, dtype=float)
        g = np.asarray(gravity, dtype=float)
        self.S = int(frames.n_frames)
        self.args = (
            c(frames.lengths_m, dtype=float),
            m,
            c(np.asarray(frames.inertia_kg_m2, dtype=float)[:, 1]),
            np.concatenate([m * g[0], m * g[2]]),
            c(frames.lengths_m * frames.core_ej, dtype=float),
            _MAT,
        )

    def terms(self, beta, beta_dot):
        """(M_wgt (..., S, S), V_wgt (..., S)) at beta, beta-dot (..., S), real or complex."""
        if np.ndim(beta) == 1 and np.ndim(beta_dot) == 1:  # one state (the integrators' right-hand side)
            cplx = np.iscomplexobj(beta) or np.iscomplexobj(beta_dot)
            B = np.empty((1, self.S), np.complex128)
            Bd = np.empty((1, self.S), np.complex128)
            B[0], Bd[0] = beta, beta_dot
            M = np.empty((1, self.S, self.S), np.complex128)
            V = np.empty((1, self.S), np.complex128)
            core_terms(B, Bd, *self.args, M, V)
            return (M[0], V[0]) if cplx else (M[0].real.copy(), V[0].real.copy())
        bb, bd = np.broadcast_arrays(np.asarray(beta), np.asarray(beta_dot))
        cplx = np.iscomplexobj(bb) or np.iscomplexobj(bd)
        shape = bb.shape
        B = np.ascontiguousarray(bb.reshape(-1, self.S), dtype=np.complex128)
        Bd = np.ascontiguousarray(bd.reshape(-1, self.S), dtype=np.complex128)
        M = np.empty((B.shape[0], self.S, self.S), np.complex128)
        V = np.empty(B.shape, np.complex128)
        core_terms(B, Bd, *self.args, M, V)
        if not cplx:
            M, V = np.ascontiguousarray(M.real), np.ascontiguousarray(V.real)
        return M.reshape(shape + (self.S,)), V.reshape(shape)

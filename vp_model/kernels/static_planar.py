"""The planar static residual of the VP model, compiled, as a chain of the shared stages.

Q(beta) = Q_el + Q_gr + Q_act of :meth:`vp_model.model.VPModel.generalised_forces`
(``planar=True``) for one state (real or complex-step), in these stages:

* the planar chain in chord form and its partials G (:func:`~vp_model.kernels.chain_planar.chain_planar`,
  :func:`~vp_model.kernels.chain_planar.partials_planar`);
* the elastic law of Eqs. (23)-(29), NaN per subsegment where a rod's 1 - k delta <= 0
  (:func:`~vp_model.kernels.elastic_planar.elastic_planar`, as :func:`vp_model.loads.elastic_forces`);
* gravity, and every tensioned rod's end force and, with ``contacts``, the paper contact of
  Eqs. (31)-(50) with the static sign rule sat(d / scale) (sgn(d) for scale 0) on the
  sliding displacements of Eq. (46) (:func:`~vp_model.kernels.contact_planar.rod_loads`);
* Q = Q_el + (moments) L + G^T F (:func:`~vp_model.kernels.chain_planar.assemble_planar`).

The same stages make the planar dynamics (:mod:`vp_model.kernels.planar`).  Packed parameters
P (float), I (int) and the record layout: :class:`vp_model.kernels.static.StaticKernel`.
"""

from __future__ import annotations

import numpy as np

from .chain_planar import CHAIN_ROWS, assemble_planar, chain_planar, partials_planar
from .contact_planar import ROD_ROWS, equilibrium_residual, rod_loads
from .elastic_planar import elastic_planar
from .jit import njit
from .layout import rod_tables

__all__ = ["_residual"]


@njit
def _residual(beta, T, g2, P, I, contacts, record, rec):
    """Q (S,) of the planar statics at beta (real or complex); see :class:`StaticKernel` for the
    packed parameters P (float) and I (int).  With ``record`` (real beta) the contact solution and
    the frame positions go to ``rec``."""
    S = I[1]
    R = I[2]
    nm = I[3]
    n_iter = I[4]
    nt = I[5]
    L = P[0:S]
    hx_all = P[S : S + R]
    core_ej = P[S + R : 2 * S + R]
    o = 2 * S + R
    rod_ej = P[o : o + S * R].reshape((S, R))
    o += S * R
    mat = P[o : o + 3 * nt].reshape((nt, 3))
    o += 3 * nt
    mu = P[o]
    sscale = P[o + 1]
    reg = P[o + 2]
    rod_end, rod_nc, rod_contact = rod_tables(I, R, nm)
    # record layout: f (R nm) | ffr (R nm) | hist (R (n_iter + 1) nm) | T_end (R) | eq (R) | pos (S 2)
    o_hist = 2 * R * nm
    o_tend = o_hist + R * (n_iter + 1) * nm
    o_eq = o_tend + R
    o_pos = o_eq + R

    zero = beta[0] * 0.0
    W = np.empty((CHAIN_ROWS, S), dtype=beta.dtype)
    no_second = I.shape[0] < 0  # False, typed boolean (a literal compiles one more specialisation)
    chain_planar(beta, L, mat, no_second, W)
    G = np.empty((2 * S, S), dtype=beta.dtype)
    partials_planar(W, L, G)
    if record:
        for m in range(S):
            rec[o_pos + 2 * m] = W[7, m].real
            rec[o_pos + 2 * m + 1] = W[8, m].real
    F = np.empty(2 * S, dtype=beta.dtype)
    for r in range(2 * S):
        F[r] = zero + g2[r]
    Q = np.empty(S, dtype=beta.dtype)
    My = np.empty(S, dtype=beta.dtype)
    holes = np.zeros((R, 2))
    for j in range(R):
        holes[j, 0] = hx_all[j]
    elastic_planar(beta, L, holes, core_ej, rod_ej, Q)
    for i in range(S):
        My[i] = zero
    V = np.empty((ROD_ROWS, nm + 1), dtype=beta.dtype)
    no_hist = np.empty((0, nm))
    for j in range(R):
        Tj = T[j]
        if Tj == 0.0:
            continue
        nc = rod_nc[j] if contacts else 0
        o_j = o_hist + j * (n_iter + 1) * nm
        hist = rec[o_j : o_j + (n_iter + 1) * nm].reshape((n_iter + 1, nm)) if record else no_hist
        Tend, n_done, ok = rod_loads(
            Tj,
            hx_all[j],
            nc,
            rod_end[j],
            rod_contact[j],
            W[1],
            W[7],
            W[8],
            beta,
            L,
            mu,
            sscale,
            n_iter,
            reg,
            V,
            hist,
            F,
            My,
        )
        if not ok:
            for i in range(S):
                Q[i] = zero + np.nan
            return Q
        if record:
            if nc > 0:
                rec[o_eq + j] = equilibrium_residual(V, nc, Tj, Tend)
                rec[o_j + n_iter * nm] = n_done
                for a in range(nc):
                    rec[j * nm + a] = V[5, a].real
                    rec[R * nm + j * nm + a] = V[6, a].real
            rec[o_tend + j] = Tend.real
    out = np.empty(S, dtype=beta.dtype)
    assemble_planar(Q, My, F, G, L, out)
    return out

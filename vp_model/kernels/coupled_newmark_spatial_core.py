"""The spatial monolithic step's core-term differences for its iteration matrix, one-sided (numba).

The iteration matrix of :class:`vp_model.coupled.newmark_spatial.SpatialMonolithicNewmark`
needs, of the core's own terms M_wgt, V_wgt (Eqs. (53)-(57)), d V/d q - (d M/d q) a and
d V/d q-dot; :func:`vp_model.kernels.coupled_core_spatial.spatial_core_jacobian` forms them by
central differences (4 n + 1 evaluations of :func:`~vp_model.kernels.coupled_core_spatial.spatial_core_terms`,
2 n of them with the mass matrix: ~0.6-0.9 ms of a ~2.3 ms refresh on the prototype, n = 24).
A modified Newton's matrix need not be exact (its error only slows the contraction), so
:func:`core_matrix_pieces` takes one-sided differences, n + 1 evaluations with the mass matrix
and n without:

* W(q) = V(q, q-dot) - M(q) a, the combination the matrix uses, forward in q_k with step
  s_k = 1e-7 (1 + |q_k|) (error ~1e-7 relative: truncation s W'' and round-off eps / s);
* d V/d q-dot_k = (V(q-dot + s e_k) - V(q-dot)) / s - s B(e_k, e_k) with V = c(q) + B(q-dot,
  q-dot) quadratic in q-dot (Eq. (54)'s bias accelerations and omega x I omega): the
  one-sided difference leaves s B(e_k, e_k); the step s = 1e-7 (1 + max |q-dot|) keeps it at
  ~1e-7 relative (not corrected: the matrix's other entries are no better).

Numpy twin: :func:`core_matrix_pieces_numpy` (the same differences through
:class:`~vp_model.kernels.coupled_core_spatial.SpatialCoreTerms`); the tests hold both to the
central differences.  Units: SI.
"""

from __future__ import annotations

import numpy as np

from .coupled_core_spatial import spatial_core_terms
from .jit import njit

__all__ = ["STEP", "core_matrix_pieces", "core_matrix_pieces_numpy"]

#: the relative step of the one-sided differences
STEP = 1e-7


@njit(error_model="numpy")
def core_matrix_pieces(q, qd, acc, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, M, V, dW, dVv, Mp, Vp):
    """M (n, n), V (n,) at (q, q-dot) as :func:`spatial_core_terms`; dW (n, n) <- d/dq (V - M
    ``acc``) and dVv (n, n) <- d V/d q-dot by one-sided differences (see the module text); ``Mp``
    (n, n), ``Vp`` (n,) work."""
    n = q.size
    yes = n == n
    no = n != n
    spatial_core_terms(q, qd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, yes, M, V)
    z = q.copy()
    for k in range(n):
        s = 1e-7 * (1.0 + abs(q[k]))
        z[k] = q[k] + s
        spatial_core_terms(z, qd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, yes, Mp, Vp)
        z[k] = q[k]
        for i in range(n):
            t = Vp[i] - V[i]
            for j in range(n):
                t -= (Mp[i, j] - M[i, j]) * acc[j]
            dW[i, k] = t / s
    vmax = 0.0
    for i in range(n):
        vmax = max(vmax, abs(qd[i]))
    s = 1e-7 * (1.0 + vmax)
    zd = qd.copy()
    for k in range(n):
        zd[k] = qd[k] + s
        spatial_core_terms(q, zd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, no, Mp, Vp)
        zd[k] = qd[k]
        for i in range(n):
            dVv[i, k] = (Vp[i] - V[i]) / s


def core_matrix_pieces_numpy(core, q, qd, acc):
    """The numpy twin of :func:`core_matrix_pieces` on a
    :class:`~vp_model.kernels.coupled_core_spatial.SpatialCoreTerms` ``core``: (M, V, dW, dVv)."""
    n = q.size
    M, V = core.terms(q, qd)
    dW, dVv = np.empty((n, n)), np.empty((n, n))
    for k in range(n):
        s = STEP * (1.0 + abs(q[k]))
        z = q.copy()
        z[k] += s
        Mp, Vp = core.terms(z, qd)
        dW[:, k] = ((Vp - V) - (Mp - M) @ acc) / s
    s = STEP * (1.0 + np.max(np.abs(qd)))
    for k in range(n):
        zd = qd.copy()
        zd[k] += s
        dVv[:, k] = (core.terms(q, zd, mass=False)[1] - V) / s
    return M, V, dW, dVv

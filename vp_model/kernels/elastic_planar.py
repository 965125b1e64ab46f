"""The elastic stage of the planar kernels: the generalised elastic forces of Eqs. (23)-(29), gamma = 0.

Q_el,i = -L_i EJ_i beta_i (N m) with the bending stiffness EJ_i of subsegment i
(:func:`vp_model.kernels.elastic_spatial.bending_stiffness`, the one implementation of the
law: E_c J_c + sum_j E_r J_r / (1 - beta_i x_j), NaN where a rod's 1 - k delta <= 0).
Numpy twin: :func:`vp_model.loads.elastic_forces` with q = [beta, 0].  Generic over
float64 / complex128.
"""

from __future__ import annotations

from .elastic_spatial import bending_stiffness
from .jit import njit

__all__ = ["elastic_planar"]


@njit
def elastic_planar(beta, L, holes, core_ej, rod_ej, Q):
    """Q_i = -L_i EJ_i beta_i (N m) into ``Q`` (S,) at curvatures beta (1/m), gamma = 0; ``holes``
    (R, 2) (m), ``core_ej`` (S,), ``rod_ej`` (S, R) (N m^2).  NaN per subsegment where a rod's
    1 - beta_i x_j <= 0; returns True if any Q_i is NaN."""
    any_bad = False
    zero = beta[0] * 0.0
    for i in range(beta.shape[0]):
        ej = bending_stiffness(beta[i], zero, holes, core_ej[i], rod_ej[i])
        if ej.real != ej.real:
            any_bad = True
        Q[i] = -(L[i] * ej) * beta[i]
    return any_bad

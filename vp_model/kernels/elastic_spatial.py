"""The elastic stage of the spatial kernels: the generalised elastic forces of Eqs. (23)-(29).

Compiled twin of :func:`vp_model.loads.elastic_forces` for one state (generic over float64 /
complex128): with k delta_{m,j} = beta_m x_j + gamma_m y_j (:func:`vp_model.loads.rod_strain_offsets`),
subsegment m's bending stiffness is

    EJ_m = E_c J_c + sum_j E_r J_r / (1 - k delta_{m,j})                 (Eqs. (23)-(29))

and its elastic force Q_el,m = -L_m EJ_m [beta_m, gamma_m] (N m^2).  Where a rod's
1 - k delta <= 0 (the rod's side of the arc has zero or negative length) EJ_m is NaN, as the
numpy path returns.  With gamma = 0 this is also the planar law.
"""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = ["bending_stiffness", "add_elastic_forces"]


@njit(inline="always")
def bending_stiffness(b, g, holes, core_ej_m, rod_ej_m):
    """EJ_m (N m^2) of a subsegment with curvatures (b, g) (1/m): NaN where 1 - b x_j - g y_j <= 0.

    ``holes`` (R, 2) rod hole positions (m), ``core_ej_m`` E_c J_c, ``rod_ej_m`` (R,) E_r J_r.
    """
    zero = b * 0.0
    ej = zero + core_ej_m
    bad = False
    for j in range(holes.shape[0]):
        den = 1.0 - b * holes[j, 0] - g * holes[j, 1]
        if den.real <= 0:
            bad = True
        ej = ej + rod_ej_m[j] / den
    if bad:
        ej = zero + np.nan
    return ej


@njit
def add_elastic_forces(x, L, holes, core_ej, rod_ej, Q):
    """Q (2 S,) += Q_el = -L_m EJ_m q_m at q = x.reshape(S, 2) (:func:`vp_model.loads.elastic_forces`).

    ``L`` (S,) m, ``core_ej`` (S,), ``rod_ej`` (S, R) N m^2."""
    for m in range(L.shape[0]):
        b = x[2 * m]
        g = x[2 * m + 1]
        le = L[m] * bending_stiffness(b, g, holes, core_ej[m], rod_ej[m])
        Q[2 * m] += -le * b
        Q[2 * m + 1] += -le * g

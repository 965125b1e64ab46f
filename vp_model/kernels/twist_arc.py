"""One arc of the twist kinematics, compiled (numba): series and local kinematics.

The compiled twin of :mod:`vp_model.twist_kinematics` (the tests hold them together at
round-off, ``tests/test_coupled_spatial_kernel.py``):

=============================  ===========================================================
stage                          numpy twin
=============================  ===========================================================
:func:`twist_series`           :func:`vp_model.twist_kinematics.twist_series` (C, S, A, B,
                               dS/dw, dA/dw, dB/dw of w = theta^2)
:func:`arc_local`              :func:`vp_model.twist_kinematics.local_kinematics_twist` (one
                               arc: p_loc, R_loc, d p_loc / d q_c, omega_loc,c), and for a
                               rod's arc the length partials of :func:`vp_model.coupled.chain.arc_chain`
=============================  ===========================================================

An arc has coordinates (beta, gamma, tau) (1/m, 1/m, rad/m) and length L (m); its rotation
vector is rho = L (-gamma, beta, tau) (Eqs. (9)-(10) with twist)::

    R_loc = I + S [rho]x + A [rho]x^2,   p_loc = L (S e3 + A rho x e3 + B rho_3 rho)
    omega_loc,c = J_l(rho) d rho / d q_c = d + A rho x d + B rho x (rho x d)

The series functions switch at |w| < 0.1 between the Taylor series of
:data:`vp_model.twist_kinematics._SERIES` and the closed forms, as the numpy path does, so
both are analytic in the coordinates and complex-step safe (exact at rho = 0).  The kernels
call these with complex arguments (the complex-step lanes) and, in the spatial monolithic
step's compiled Newton iteration (:mod:`vp_model.kernels.coupled_newmark_spatial`), with real
ones: two compiled signatures.  The complex closed forms are written in real arithmetic on the
parts (principal square root, cos and sin through cosh and sinh, 1 / w through the modulus), as
numba's own complex sqrt, cos, sin and division cost seconds of cold compile each; the real
closed forms are the same operations with zero imaginary parts (the same bits as the complex
lane's real parts), chosen by the argument's type at compile time (``_closed_forms``).
The three functions are inlined into their caller (``inline="always"``): one compiled function
:func:`vp_model.kernels.coupled_spatial_stages.arc_locals` instead of four nested ones (numba
re-optimises a callee's code inside every caller).  Units: SI.
"""

from __future__ import annotations

import numpy as np
from numba.core import types
from numba.extending import overload

from ..twist_kinematics import _SERIES, _SERIES_LIMIT
from .jit import njit

__all__ = ["SERIES", "SERIES_LIMIT", "twist_series", "arc_local"]

#: Taylor coefficients (8, 7) of C, S, A, B, dS/dw, dA/dw, dB/dw (:mod:`vp_model.twist_kinematics`).
SERIES = np.ascontiguousarray(_SERIES, dtype=float)
#: |w| below which the series are used.
SERIES_LIMIT = float(_SERIES_LIMIT)


def _closed_forms(w):  # pragma: no cover - the compiled dispatch below is the implementation
    """C, S, A, B, dS/dw, dA/dw, dB/dw of w = theta^2 by the closed forms (|w| >= the series limit)."""
    raise NotImplementedError


@overload(_closed_forms, inline="always", jit_options={"error_model": "numpy"})
def _closed_forms_typed(w):
    """The closed forms by the type of w: a complex w (the complex-step lanes) in real arithmetic
    on its parts (numba's complex sqrt, cos, sin and division compile slowly); a real w (the
    real lanes of :mod:`vp_model.kernels.coupled_newmark_spatial`) by the same operations with
    zero imaginary parts, so a real lane's results are the complex lane's real parts."""
    if isinstance(w, types.Complex):

        def closed_complex(w):
            # th = sqrt(w) (principal branch), cos th, sin th / th, and 1 / w
            a = w.real
            b = w.imag
            r = np.hypot(a, b)
            if a >= 0.0:
                u = np.sqrt(0.5 * (r + a))
                v = 0.5 * b / u
            else:
                v = np.copysign(np.sqrt(0.5 * (r - a)), b)
                u = 0.5 * b / v
            ch = np.cosh(v)
            sh = np.sinh(v)
            C = complex(np.cos(u) * ch, -np.sin(u) * sh)
            sn = complex(np.sin(u) * ch, np.cos(u) * sh)
            d = u * u + v * v
            S = sn * complex(u / d, -v / d)
            iw = complex(a / (r * r), -b / (r * r))
            A = (1 - C) * iw
            B = (1 - S) * iw
            h = 0.5 * iw
            return C, S, A, B, (C - S) * h, (S - 2 * A) * h, (A - 3 * B) * h

        return closed_complex

    def closed_real(w):  # w >= the series limit > 0
        u = np.sqrt(w)
        C = np.cos(u)
        S = np.sin(u) * (u / (u * u))
        iw = w / (w * w)
        A = (1 - C) * iw
        B = (1 - S) * iw
        h = 0.5 * iw
        return C, S, A, B, (C - S) * h, (S - 2 * A) * h, (A - 3 * B) * h

    return closed_real


@njit(error_model="numpy", inline="always")
def twist_series(w, M, limit):
    """C, S, A, B, dS/dw, dA/dw, dB/dw of w = theta^2: the rows of ``M`` for |w| < ``limit``,
    the closed forms of :func:`vp_model.series.closed_forms` above."""
    if abs(w) < limit:
        C = S = A = B = dS = dA = dB = w * 0.0
        p = w * 0.0 + 1.0
        for j in range(M.shape[0]):
            C += p * M[j, 0]
            S += p * M[j, 1]
            A += p * M[j, 2]
            B += p * M[j, 3]
            dS += p * M[j, 4]
            dA += p * M[j, 5]
            dB += p * M[j, 6]
            p = p * w
        return C, S, A, B, dS, dA, dB
    return _closed_forms(w)


@njit(error_model="numpy", inline="always")
def _jl(A, B, r0, r1, r2, d0, d1, d2, out, k, c):
    """out[k, c] <- J_l(rho) d = d + A rho x d + B rho x (rho x d)."""
    x0 = r1 * d2 - r2 * d1
    x1 = r2 * d0 - r0 * d2
    x2 = r0 * d1 - r1 * d0
    out[k, c, 0] = d0 + A * x0 + B * (r1 * x2 - r2 * x1)
    out[k, c, 1] = d1 + A * x1 + B * (r2 * x0 - r0 * x2)
    out[k, c, 2] = d2 + A * x2 + B * (r0 * x1 - r1 * x0)


@njit(error_model="numpy", inline="always")
def arc_local(b, g, t, L, rod, M, limit, k, lp, lR, ldp, lw):
    """Arc ``k``'s local kinematics: ``lp[k]`` (3,) p_loc (m), ``lR[k]`` (3, 3) R_loc,
    ``ldp[k, c]`` d p_loc / d q_c (m^2 per unit coordinate) and ``lw[k, c]`` omega_loc,c (m)
    for c = beta, gamma and, for the core (``rod`` false), tau; for a rod's arc (``rod`` true,
    ``t`` = 0) the third row is the arc length h = ``L``: d p_loc / d h = R_loc e3 and
    omega_loc,h = (-gamma, beta, 0)."""
    r0 = -g * L
    r1 = b * L
    r2 = t * L
    w = r0 * r0 + r1 * r1 + r2 * r2
    C, S, A, B, dS, dA, dB = twist_series(w, M, limit)
    lR[k, 0, 0] = 1.0 - A * (r1 * r1 + r2 * r2)
    lR[k, 0, 1] = -S * r2 + A * (r0 * r1)
    lR[k, 0, 2] = S * r1 + A * (r0 * r2)
    lR[k, 1, 0] = S * r2 + A * (r1 * r0)
    lR[k, 1, 1] = 1.0 - A * (r0 * r0 + r2 * r2)
    lR[k, 1, 2] = -S * r0 + A * (r1 * r2)
    lR[k, 2, 0] = -S * r1 + A * (r2 * r0)
    lR[k, 2, 1] = S * r0 + A * (r2 * r1)
    lR[k, 2, 2] = 1.0 - A * (r0 * r0 + r1 * r1)
    lp[k, 0] = L * (A * r1 + B * r2 * r0)
    lp[k, 1] = L * (-A * r0 + B * r2 * r1)
    lp[k, 2] = L * (S + B * r2 * r2)
    # d p_loc / d rho_i (without the factor L of p_loc), i = 0 (gamma), 1 (beta), 2 (tau)
    u0 = 2 * r0
    u1 = 2 * r1
    u2 = 2 * r2
    # i = 1 (d rho / d beta = (0, L, 0))
    f = L * L
    ldp[k, 0, 0] = f * (u1 * dA * r1 + A + u1 * dB * r2 * r0)
    ldp[k, 0, 1] = f * (-u1 * dA * r0 + u1 * dB * r2 * r1 + B * r2)
    ldp[k, 0, 2] = f * (u1 * dS + u1 * dB * r2 * r2)
    # i = 0 (d rho / d gamma = (-L, 0, 0))
    ldp[k, 1, 0] = -f * (u0 * dA * r1 + u0 * dB * r2 * r0 + B * r2)
    ldp[k, 1, 1] = -f * (-u0 * dA * r0 - A + u0 * dB * r2 * r1)
    ldp[k, 1, 2] = -f * (u0 * dS + u0 * dB * r2 * r2)
    zero = r0 * 0.0
    _jl(A, B, r0, r1, r2, zero, zero + L, zero, lw, k, 0)
    _jl(A, B, r0, r1, r2, zero - L, zero, zero, lw, k, 1)
    if rod:
        ldp[k, 2, 0] = lR[k, 0, 2]
        ldp[k, 2, 1] = lR[k, 1, 2]
        ldp[k, 2, 2] = lR[k, 2, 2]
        lw[k, 2, 0] = -g
        lw[k, 2, 1] = b
        lw[k, 2, 2] = zero
    else:  # i = 2 (d rho / d tau = (0, 0, L))
        ldp[k, 2, 0] = f * (u2 * dA * r1 + u2 * dB * r2 * r0 + B * r0)
        ldp[k, 2, 1] = f * (-u2 * dA * r0 + u2 * dB * r2 * r1 + B * r1)
        ldp[k, 2, 2] = f * (u2 * dS + u2 * dB * r2 * r2 + B * (r2 + r2))
        _jl(A, B, r0, r1, r2, zero, zero, zero + L, lw, k, 2)

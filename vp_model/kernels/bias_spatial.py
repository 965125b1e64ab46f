"""The second-order stage of the spatial dynamics kernel: velocities, bias accelerations, Eq. (55).

Compiled twins of :mod:`vp_model.dynamics.kinematics` for one state (scalar loops, generic
over float64 / complex128), called by :mod:`vp_model.kernels.spatial`:

* :func:`series_bias` -- C, S, A, B and the derivatives S', A', B', S'', A'' in w of
  :func:`vp_model.dynamics.kinematics.series_derivatives` (Taylor series below |w| < 1,
  closed forms through d c_k/dw = (c_{k-1} - k c_k) / (2 w) above);
* :func:`local_bias` -- u_hat = d^2 p_loc/dt^2 and w_hat = d omega_loc/dt at q-ddot = 0
  (:func:`vp_model.dynamics.kinematics.local_bias`);
* :func:`frame_velocities` -- v_i, omega_i of Eqs. (16)-(17) and the per-subsegment terms
  w_m = Omega_m q-dot_m, u_m = P_m q-dot_m (:func:`vp_model.kinematics.frame_velocities`);
* :func:`bias_accelerations` -- a_bias, alpha_bias of Eq. (54) (q-ddot = 0) by prefix sums
  (:func:`vp_model.dynamics.kinematics.chain_bias_accelerations`);
* :func:`inertial_wrenches` -- the frame wrenches m g - m a_bias and the moments of Eq. (55),
  -R (I alpha_l + omega_l x I omega_l) (body-frame quantities, as
  :meth:`vp_model.dynamics.system.VPDynamics.terms`).

Velocities in m/s and rad/s, accelerations in m/s^2 and rad/s^2, forces in N, moments N m.
"""

from __future__ import annotations

import numpy as np

from .chain_spatial import taylor_sum
from .jit import njit

__all__ = [
    "series_bias",
    "local_bias",
    "transport_prefix",
    "frame_velocities",
    "bias_accelerations",
    "inertial_wrenches",
]

#: |w| below which the second-order series functions use their Taylor series (as vp_model.dynamics.kinematics)
SERIES_LIMIT = 1.0


@njit(inline="always")
def series_bias(w, matb):
    """(C, S, A, B, S', A', B', S'', A'') at w (:func:`vp_model.dynamics.kinematics.series_derivatives`).

    ``matb`` (terms, 9): Taylor coefficients in w of the nine functions (|w| < 1).
    """
    if abs(w) < SERIES_LIMIT:
        C = taylor_sum(w, matb, 0)
        Sf = taylor_sum(w, matb, 1)
        A = taylor_sum(w, matb, 2)
        B = taylor_sum(w, matb, 3)
        S1 = taylor_sum(w, matb, 4)
        A1 = taylor_sum(w, matb, 5)
        B1 = taylor_sum(w, matb, 6)
        S2 = taylor_sum(w, matb, 7)
        A2 = taylor_sum(w, matb, 8)
    else:
        th = np.sqrt(w)
        C = np.cos(th)
        Sf = np.sin(th) / th
        A = (1 - C) / w
        B = (1 - Sf) / w
        S1 = (C - Sf) / (2 * w)
        A1 = (Sf - 2 * A) / (2 * w)
        B1 = (A - 3 * B) / (2 * w)
        S2 = (-Sf / 2 - 3 * S1) / (2 * w)
        A2 = (S1 - 4 * A1) / (2 * w)
    return C, Sf, A, B, S1, A1, B1, S2, A2


@njit(inline="always")
def local_bias(b, g, bd, gd, Lm, matb, uh, wh):
    """u_hat ``uh`` (3,) and w_hat ``wh`` (3,) of one subsegment in its parent frame, q-ddot = 0
    (:func:`vp_model.dynamics.kinematics.local_bias`; curvatures b, g in 1/m, rates in 1/(m s))."""
    L2 = Lm * Lm
    C, Sf, A, B, S1, A1, B1, S2, A2 = series_bias((b * b + g * g) * L2, matb)
    f1 = L2 * L2 * A1
    f2 = L2 * L2 * L2 * A2
    s1 = L2 * Lm * S1
    s2 = L2 * L2 * Lm * S2
    zd = 2 * (b * bd + g * gd)
    zdd = 2 * (bd * bd + gd * gd)
    common = f2 * zd * zd + f1 * zdd
    uh[0] = 2 * bd * f1 * zd + b * common
    uh[1] = 2 * gd * f1 * zd + g * common
    uh[2] = s2 * zd * zd + s1 * zdd
    cc = b * gd - g * bd
    L3c = L2 * Lm * cc
    Bz = B1 * L2 * zd
    wh[0] = L3c * (Bz * b + B * bd)
    wh[1] = L3c * (Bz * g + B * gd)
    wh[2] = L3c * A1 * Lm * zd


@njit(inline="always")
def transport_prefix(zero, wm, um, p, om, v):
    """Prefix sums of per-subsegment rates ``wm``, ``um`` (S, 3) along the chain (frame origins ``p``):
    om_i = sum_{m<=i} w_m and v_i = sum_{m<=i} [u_m + w_m x (p_i - p_m)], as cumulative sums
    (Eqs. (16)-(17) for the velocities, the first terms of Eq. (54) for the bias accelerations)."""
    c_om0 = zero
    c_om1 = zero
    c_om2 = zero
    c_u0 = zero
    c_u1 = zero
    c_u2 = zero
    c_x0 = zero
    c_x1 = zero
    c_x2 = zero
    for m in range(p.shape[0]):
        c_om0 = c_om0 + wm[m, 0]
        c_om1 = c_om1 + wm[m, 1]
        c_om2 = c_om2 + wm[m, 2]
        om[m, 0] = c_om0
        om[m, 1] = c_om1
        om[m, 2] = c_om2
        c_u0 = c_u0 + um[m, 0]
        c_u1 = c_u1 + um[m, 1]
        c_u2 = c_u2 + um[m, 2]
        # cumsum(wm x p)
        c_x0 = c_x0 + (wm[m, 1] * p[m, 2] - wm[m, 2] * p[m, 1])
        c_x1 = c_x1 + (wm[m, 2] * p[m, 0] - wm[m, 0] * p[m, 2])
        c_x2 = c_x2 + (wm[m, 0] * p[m, 1] - wm[m, 1] * p[m, 0])
        v[m, 0] = c_u0 + (c_om1 * p[m, 2] - c_om2 * p[m, 1]) - c_x0
        v[m, 1] = c_u1 + (c_om2 * p[m, 0] - c_om0 * p[m, 2]) - c_x1
        v[m, 2] = c_u2 + (c_om0 * p[m, 1] - c_om1 * p[m, 0]) - c_x2


@njit
def frame_velocities(qd, p, Om, Pp, wm, um, om, v):
    """Frame velocities of Eqs. (16)-(17) at q-dot = qd.reshape(S, 2) (:func:`vp_model.kinematics.frame_velocities`).

    Fills w_m = Omega_m q-dot_m ``wm``, u_m = P_m q-dot_m ``um``, omega_i = sum_{m<=i} w_m
    ``om`` and v_i = sum_{m<=i} [u_m + w_m x (p_i - p_m)] ``v`` (S, 3).
    """
    S = p.shape[0]
    zero = p[0, 0] * 0.0
    for m in range(S):
        bd = qd[2 * m]
        gd = qd[2 * m + 1]
        for i in range(3):
            wm[m, i] = Om[m, 0, i] * bd + Om[m, 1, i] * gd
            um[m, i] = Pp[m, 0, i] * bd + Pp[m, 1, i] * gd
    transport_prefix(zero, wm, um, p, om, v)


@njit
def _subsegment_rates(q, qd, L, matb, Rp, wm, um, om, wdot, udot):
    """w-dot_m = omega_{m-1} x w_m + R_{m-1} w_hat_m, u-dot_m = omega_{m-1} x u_m + R_{m-1} u_hat_m (S, 3)."""
    S = L.shape[0]
    dt = wdot.dtype
    zero = q[0] * 0.0
    uh = np.empty(3, dtype=dt)
    wh = np.empty(3, dtype=dt)
    for m in range(S):
        local_bias(q[2 * m], q[2 * m + 1], qd[2 * m], qd[2 * m + 1], L[m], matb, uh, wh)
        if m > 0:
            q0 = om[m - 1, 0]
            q1 = om[m - 1, 1]
            q2 = om[m - 1, 2]
        else:
            q0 = zero
            q1 = zero
            q2 = zero
        wdot[m, 0] = q1 * wm[m, 2] - q2 * wm[m, 1]
        wdot[m, 1] = q2 * wm[m, 0] - q0 * wm[m, 2]
        wdot[m, 2] = q0 * wm[m, 1] - q1 * wm[m, 0]
        udot[m, 0] = q1 * um[m, 2] - q2 * um[m, 1]
        udot[m, 1] = q2 * um[m, 0] - q0 * um[m, 2]
        udot[m, 2] = q0 * um[m, 1] - q1 * um[m, 0]
        for i in range(3):
            wdot[m, i] += Rp[m, i, 0] * wh[0] + Rp[m, i, 1] * wh[1] + Rp[m, i, 2] * wh[2]
            udot[m, i] += Rp[m, i, 0] * uh[0] + Rp[m, i, 1] * uh[1] + Rp[m, i, 2] * uh[2]


@njit
def bias_accelerations(q, qd, L, matb, p, Rp, wm, um, om, v, al, acc):
    """alpha_bias ``al`` and a_bias ``acc`` (S, 3) of Eq. (54) with q-ddot = 0
    (:func:`vp_model.dynamics.kinematics.chain_bias_accelerations`).

    alpha_i = sum_{m<=i} w-dot_m and a_i = sum_{m<=i} [u-dot_m + w-dot_m x (p_i - p_m)
    + w_m x (v_i - v_m)], from the chain (``p``, ``Rp``) and :func:`frame_velocities`' terms.
    """
    S = L.shape[0]
    dt = al.dtype
    zero = q[0] * 0.0
    wdot = np.empty((S, 3), dtype=dt)
    udot = np.empty((S, 3), dtype=dt)
    _subsegment_rates(q, qd, L, matb, Rp, wm, um, om, wdot, udot)
    # alpha_i and the first terms sum_{m<=i} [u-dot_m + w-dot_m x (p_i - p_m)] of a_i ...
    transport_prefix(zero, wdot, udot, p, al, acc)
    # ... then + omega_i x v_i - cumsum(wm x v) (the same left-to-right sum as one expression)
    sy0 = zero
    sy1 = zero
    sy2 = zero
    for m in range(S):
        sy0 = sy0 + (wm[m, 1] * v[m, 2] - wm[m, 2] * v[m, 1])
        sy1 = sy1 + (wm[m, 2] * v[m, 0] - wm[m, 0] * v[m, 2])
        sy2 = sy2 + (wm[m, 0] * v[m, 1] - wm[m, 1] * v[m, 0])
        acc[m, 0] = acc[m, 0] + (om[m, 1] * v[m, 2] - om[m, 2] * v[m, 1]) - sy0
        acc[m, 1] = acc[m, 1] + (om[m, 2] * v[m, 0] - om[m, 0] * v[m, 2]) - sy1
        acc[m, 2] = acc[m, 2] + (om[m, 0] * v[m, 1] - om[m, 1] * v[m, 0]) - sy2


@njit
def inertial_wrenches(Rf, om, al, acc, mass, Iloc, Fg, F, Mt):
    """Frame wrenches of gravity and the bias inertia: F = m g - m a_bias, Mt = Eq. (55)'s moment.

    Mt_i = -R_i (I_i alpha_l + omega_l x I_i omega_l) with omega_l = R_i^T omega_i,
    alpha_l = R_i^T alpha_i (body frame, principal inertias ``Iloc`` (S, 3) kg m^2); ``Fg``
    (S, 3) = m g (N).  ``F``, ``Mt`` (S, 3) are overwritten.
    """
    S = mass.shape[0]
    dt = F.dtype
    bl = np.empty(3, dtype=dt)
    ob = np.empty(3, dtype=dt)
    for s_ in range(S):
        for ax in range(3):
            F[s_, ax] = Fg[s_, ax] - mass[s_] * acc[s_, ax]
            ob[ax] = Rf[s_, 0, ax] * om[s_, 0] + Rf[s_, 1, ax] * om[s_, 1] + Rf[s_, 2, ax] * om[s_, 2]
            bl[ax] = Rf[s_, 0, ax] * al[s_, 0] + Rf[s_, 1, ax] * al[s_, 1] + Rf[s_, 2, ax] * al[s_, 2]
        i0 = Iloc[s_, 0] * ob[0]
        i1 = Iloc[s_, 1] * ob[1]
        i2 = Iloc[s_, 2] * ob[2]
        m0 = -(Iloc[s_, 0] * bl[0] + (ob[1] * i2 - ob[2] * i1))
        m1 = -(Iloc[s_, 1] * bl[1] + (ob[2] * i0 - ob[0] * i2))
        m2 = -(Iloc[s_, 2] * bl[2] + (ob[0] * i1 - ob[1] * i0))
        for ax in range(3):
            Mt[s_, ax] = Rf[s_, ax, 0] * m0 + Rf[s_, ax, 1] * m1 + Rf[s_, ax, 2] * m2

"""Second-order kinematics for the dynamic model: the velocity terms of Eqs. (54)-(56).

Eq. (55) needs the bias accelerations sum_k v-dot_{i,k} q-dot_k and sum_k omega-dot_{i,k}
q-dot_k, i.e. the accelerations of every frame with q-ddot = 0.  They are computed here in
closed form, analytic in q (complex-safe), so that the whole right-hand side of Eq. (58) can
be differentiated by the complex step for the implicit integrators' Jacobian.

Local terms
-----------
Along the path q(t) = q + t q-dot (q-ddot = 0) of one subsegment, with z = k^2 = b^2 + g^2,
z-dot = 2 (b b-dot + g g-dot), z-ddot = 2 (b-dot^2 + g-dot^2) and the series functions
c_k(w) = sum_j (-1)^j w^j / (2 j + k)! of w = z L^2 (C = c_0, S = c_1, A = c_2, B = c_3 of
:func:`vp_model.kinematics.series_functions`)::

    p_loc = [b f, g f, s],  f = L^2 A,  s = L S                                   Eq. (9)
    u_hat = d^2 p_loc/dt^2 = [2 b-dot f' z-dot + b (f'' z-dot^2 + f' z-ddot), (same in g),
                              s'' z-dot^2 + s' z-ddot]
    omega_loc = L [-g-dot + L^2 B b c, b-dot + L^2 B g c, L A c],  c = b g-dot - g b-dot
    w_hat = d omega_loc / dt = L^3 c [(B' L^2 z-dot b + B b-dot), (B' L^2 z-dot g + B g-dot),
                                      A' L z-dot]

(c is constant along the path), primes being d/dz; d c_k/dw = (c_{k-1} - k c_k) / (2 w)
gives the closed forms, Taylor series are used for |w| < 1.

Chain terms
-----------
With w_m = Omega_m q-dot_m, u_m = P_m q-dot_m (the contribution of subsegment m to the
velocities, :func:`vp_model.kinematics.frame_velocities`) and omega_{m-1} the parent's
angular velocity::

    w-dot_m = omega_{m-1} x w_m + R_{m-1} w_hat_m,  u-dot_m = omega_{m-1} x u_m + R_{m-1} u_hat_m
    alpha_i = sum_{m<=i} w-dot_m
    a_i     = sum_{m<=i} [u-dot_m + w-dot_m x (p_i - p_m) + w_m x (v_i - v_m)]

(Eqs. (18)-(19) rewritten with suffix sums), all prefix sums: O(S) per state.

Planar chain
------------
For gamma = 0 (Sec. 6.1's planar cases) every frame rotates about y0 by Theta_i = sum_{m<=i}
beta_m L_m, and the chord of arc m is L_m sinc(h_m) [sin mu_m, 0, cos mu_m] with the half
angle h_m = beta_m L_m / 2 and the chord angle mu_m = Theta_{m-1} + h_m.  The planar chain
of the dynamics is evaluated from these S-vectors only by :mod:`vp_model.dynamics.planar`
(tested against :func:`vp_model.kinematics.chain_kinematics`); :class:`FramePose` carries its
frame poses to the contact routine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import ChainKinematics
from ..series import TERMS, closed_forms, taylor, taylor_matrix

__all__ = ["series_derivatives", "local_bias", "chain_bias_accelerations", "FramePose"]

_SERIES_LIMIT = 1.0
#: (TERMS, 9): columns C, S, A, B, S', A', B', S'', A'' as power-series coefficients in w
_MAT = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (3, 1), (1, 2), (2, 2)], TERMS)


def _series(w):
    """All nine functions by their Taylor series: one power table and one matrix product."""
    return tuple(np.moveaxis(taylor(w, _MAT), -1, 0))


def series_derivatives(w):
    """c_k(w) and derivatives: returns C, S, A, B, S', A', B', S'', A'' (d/dw), complex-safe.

    Series for |w| < 1, closed forms (through d c_k/dw = (c_{k-1} - k c_k)/(2 w)) beyond.
    """
    w = np.asarray(w)
    small = np.abs(w) < _SERIES_LIMIT
    if np.all(small):
        return _series(w)
    ws = np.where(small, w, 0.0)
    closed = closed_forms(np.where(small, 1.0, w))[:9]  # C ... A'' (B'' is the twist's: twist_bias)
    return tuple(np.where(small, s, c) for s, c in zip(_series(ws), closed))


def local_bias(q: np.ndarray, qd: np.ndarray, lengths: np.ndarray):
    """u_hat = d^2 p_loc/dt^2 and w_hat = d omega_loc/dt with q-ddot = 0, (..., S, 3) each.

    In the parent frame of each subsegment (Eqs. (9), (12) corrected, see the module text).
    With torsion (``q`` (..., S, 3) = (beta, gamma, tau)):
    :func:`vp_model.dynamics.twist_bias.local_bias_twist`.
    """
    if q.shape[-1] == 3:
        from .twist_bias import local_bias_twist

        return local_bias_twist(q, qd, lengths)
    b, g = q[..., 0], q[..., 1]
    bd, gd = qd[..., 0], qd[..., 1]
    L = lengths
    L2 = L * L
    C, S, A, B, S1, A1, B1, S2, A2 = series_derivatives((b * b + g * g) * L2)
    f1 = L2 * L2 * A1  # d f / dz,  f = L^2 A
    f2 = L2 * L2 * L2 * A2
    s1 = L2 * L * S1  # d s / dz,  s = L S
    s2 = L2 * L2 * L * S2
    zd = 2 * (b * bd + g * gd)
    zdd = 2 * (bd * bd + gd * gd)
    common = f2 * zd * zd + f1 * zdd
    u_hat = np.stack([2 * bd * f1 * zd + b * common, 2 * gd * f1 * zd + g * common, s2 * zd * zd + s1 * zdd], -1)
    c = b * gd - g * bd
    L3c = L2 * L * c
    Bz = B1 * L2 * zd
    w_hat = np.stack([L3c * (Bz * b + B * bd), L3c * (Bz * g + B * gd), L3c * A1 * L * zd], -1)
    return u_hat, w_hat


def chain_bias_accelerations(kin: ChainKinematics, qd: np.ndarray, lengths: np.ndarray):
    """Frame velocities and q-ddot = 0 accelerations: (v, omega, a_bias, alpha_bias), (..., S, 3).

    v, omega as :func:`vp_model.kinematics.frame_velocities`; a_bias = sum_k v-dot_{i,k} q-dot_k
    and alpha_bias = sum_k omega-dot_{i,k} q-dot_k of Eq. (54).
    """
    qd = np.asarray(qd).reshape(kin.q.shape)
    p = kin.p
    wm = np.einsum("...mai,...ma->...mi", kin.Omega, qd)
    um = np.einsum("...mai,...ma->...mi", kin.P, qd)
    om = np.cumsum(wm, -2)
    v = np.cumsum(um, -2) + np.cross(om, p) - np.cumsum(np.cross(wm, p), -2)
    om_par = np.concatenate([np.zeros_like(om[..., :1, :]), om[..., :-1, :]], -2)
    u_hat, w_hat = local_bias(kin.q, qd, lengths)
    wdot = np.cross(om_par, wm) + np.einsum("...mij,...mj->...mi", kin.R_parent, w_hat)
    udot = np.cross(om_par, um) + np.einsum("...mij,...mj->...mi", kin.R_parent, u_hat)
    alpha = np.cumsum(wdot, -2)
    a = (
        np.cumsum(udot, -2)
        + np.cross(alpha, p)
        - np.cumsum(np.cross(wdot, p), -2)
        + np.cross(om, v)
        - np.cumsum(np.cross(wm, v), -2)
    )
    return v, om, a, alpha


@dataclass(frozen=True, eq=False)
class FramePose:
    """Positions ``p`` (..., S, 3) and orientations ``R`` (..., S, 3, 3) of the frames.

    What :func:`vp_model.contact.actuation_loads` reads from a :class:`ChainKinematics`
    (``kin.p`` and ``kin.R``); the planar chain of :mod:`vp_model.dynamics.planar` supplies it
    without the general recursion.
    """

    p: np.ndarray
    R: np.ndarray

"""Arc kinematics with torsion: three coordinates per subsegment (the paper's Sec. 7 future work).

Coordinates q_m = (beta_m, gamma_m, tau_m): the x-z and y-z plane curvatures of Eqs. (6)-(7)
(1/m) and the twist rate tau_m (rad/m) of the core about its own axis, all constant along the
subsegment.  The subsegment is the constant-strain (curvature and twist) piece of an
inextensible, unshearable rod, written with the rotation vector of the whole arc in the
parent frame::

    rho = L (-gamma, beta, tau),   theta^2 = w = rho . rho
    R_loc = exp([rho]x) = I + S [rho]x + A [rho]x^2                      (Eq. (10) with twist)
    p_loc = L J_l(rho) e3 = L (S e3 + A rho x e3 + B rho_3 rho)           (Eq. (9) with twist)
    omega_loc,c = J_l(rho) d rho / d q_c,  J_l = I + A [rho]x + B [rho]x^2

with S = sin(theta)/theta, A = (1 - cos theta)/theta^2, B = (theta - sin theta)/theta^3
(:func:`vp_model.kinematics.series_functions`).  At tau = 0 these are exactly the torsion-free
Eqs. (9)-(11) of :mod:`vp_model.kinematics` (rho_3 = 0), so the two-coordinate model is the
special case, and every function is analytic in q (complex-step derivatives stay exact).  A
helical arc (tau != 0 and k != 0) is the exact piece of a rod with constant curvature and twist
in its own (material) frame: p' = R e3, R' = R [u]x with u = (-gamma, beta, tau) constant.

The elastic generalised force of the twist is -G J L tau per subsegment (G J: the core's
torsional stiffness, :attr:`vp_model.lumping.Frames.core_gj`); the rods carry no torsion (a
round rod in a round hole, pulled by an actuator that does not spin it, transmits no torque: the
rods reference's assumption, :mod:`fea_reference.rods`), so only the core twists.
"""

from __future__ import annotations

import numpy as np

from .series import TERMS_SMALL, closed_forms, taylor, taylor_matrix

__all__ = ["twist_series", "local_kinematics_twist", "N_COORD_TWIST"]

#: Coordinates per subsegment with torsion: (beta, gamma, tau).
N_COORD_TWIST = 3
_SERIES_LIMIT = 0.1  # as vp_model.kinematics: Taylor series below, closed forms above
#: Columns: C, S, A, B, dS/dw, dA/dw, dB/dw.
_SERIES = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (3, 1)], TERMS_SMALL)


def twist_series(w):
    """C, S, A, B, dS/dw, dA/dw, dB/dw of w = theta^2 (analytic, complex-safe, exact at 0)."""
    w = np.asarray(w)
    small = np.abs(w) < _SERIES_LIMIT
    series = taylor(np.where(small, w, 0.0), _SERIES)
    if np.all(small):
        out = series
    else:
        closed = np.stack(closed_forms(np.where(small, 1.0, w))[:7], -1)  # C, S, A, B, S', A', B'
        out = np.where(small[..., None], series, closed)
    return tuple(np.moveaxis(out, -1, 0))


def _cross(a, b):
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def _skew(v):
    z = np.zeros_like(v[..., 0])
    return np.stack(
        [
            np.stack([z, -v[..., 2], v[..., 1]], -1),
            np.stack([v[..., 2], z, -v[..., 0]], -1),
            np.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )


def local_kinematics_twist(q: np.ndarray, lengths: np.ndarray):
    """p_loc (..., S, 3), R_loc (..., S, 3, 3), dp_loc (..., S, 3, 3), w_loc (..., S, 3, 3).

    ``q`` has shape (..., S, 3) = (beta, gamma, tau) per subsegment (1/m, 1/m, rad/m);
    ``lengths`` (S,) in metres.  ``dp_loc[..., m, c, :]`` is d p_loc / d q_(m,c) (m^2 per unit
    coordinate) and ``w_loc[..., m, c, :]`` the partial angular velocity omega_loc,c (m), both in
    the parent frame (the layout of :func:`vp_model.kinematics.local_kinematics`).
    """
    L = np.asarray(lengths, dtype=float)
    b, g, t = q[..., 0], q[..., 1], q[..., 2]
    rho = np.stack([-g * L, b * L, t * L], -1)  # (..., S, 3)
    w = rho[..., 0] ** 2 + rho[..., 1] ** 2 + rho[..., 2] ** 2
    _, S, A, B, dS, dA, dB = twist_series(w)
    K = _skew(rho)
    eye = np.eye(3)
    R_loc = eye + S[..., None, None] * K + A[..., None, None] * (K @ K)
    e3 = np.zeros(rho.shape, dtype=rho.dtype)
    e3[..., 2] = 1.0
    rxe3 = _cross(rho, e3)
    r3 = rho[..., 2]
    Lx = L[..., None]
    p_loc = Lx * (S[..., None] * e3 + A[..., None] * rxe3 + (B * r3)[..., None] * rho)
    # d rho / d q_c, c = beta, gamma, tau: (0, L, 0), (-L, 0, 0), (0, 0, L)
    dr = np.zeros(rho.shape[:-1] + (3, 3), dtype=float)
    dr[..., 0, 1] = L
    dr[..., 1, 0] = -L
    dr[..., 2, 2] = L
    # d p_loc / d rho_k (k = 0, 1, 2): rows of (..., S, 3(k), 3)
    dp_rho = []
    for k in range(3):
        ek = np.zeros(3)
        ek[k] = 1.0
        ek_x_e3 = np.cross(ek, [0.0, 0.0, 1.0])
        rk = rho[..., k][..., None]
        term = (
            2 * rk * dS[..., None] * e3
            + 2 * rk * dA[..., None] * rxe3
            + A[..., None] * ek_x_e3
            + 2 * rk * (dB * r3)[..., None] * rho
            + B[..., None] * ((1.0 if k == 2 else 0.0) * rho + r3[..., None] * ek)
        )
        dp_rho.append(Lx * term)
    dp_rho = np.stack(dp_rho, -2)  # (..., S, k, 3)
    dp_loc = np.einsum("...ck,...ki->...ci", dr, dp_rho)
    # omega_loc,c = J_l(rho) d rho_c = d + A rho x d + B rho x (rho x d)
    d = np.broadcast_to(dr, rho.shape[:-1] + (3, 3))
    rr = np.broadcast_to(rho[..., None, :], d.shape)
    rxd = _cross(rr, d)
    w_loc = d + A[..., None, None] * rxd + B[..., None, None] * _cross(rr, rxd)
    return p_loc, R_loc, dp_loc, w_loc

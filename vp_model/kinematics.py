"""Spatial kinematics of the subsegment chain, Eqs. (6)-(19), vectorised and k -> 0 exact.

Coordinates (Eqs. (6)-(7)): q = [beta_1, gamma_1, ..., beta_S, gamma_S] (1/m), the x-z and
y-z plane curvatures of the circular arcs between consecutive frames.

Regular at a straight robot
---------------------------
Eqs. (8)-(11) use k, phi = atan2(gamma, beta) and theta = k L, singular at k = 0 (the
paper starts from beta = -0.001 1/m to avoid it, Sec. 6.1).  Written in beta, gamma and
z = k^2 they are analytic everywhere::

    p_loc = [beta L^2 A(w), gamma L^2 A(w), L S(w)]                      Eq. (9)
    R_loc = exp([rho]x),  rho = L (-gamma, beta, 0)   (= Rz(phi) Ry(theta) Rz(-phi), Eq. (10))

with w = theta^2 = z L^2, S = sin(theta)/theta, A = (1 - cos theta)/theta^2 and
B = (theta - sin theta)/theta^3, evaluated by their Taylor series for |w| < 1 and in closed
form otherwise.  All functions accept complex arguments analytically, so complex-step
derivatives (:mod:`vp_model.statics`, :mod:`vp_model.dynamics`) are exact.

Angular velocity (a deliberate correction of Eq. (12))
------------------------------------------------------
Eq. (12) takes omega_loc = t x dt/dt, which drops the component -dphi/dt (1 - cos theta) t
that the frame R_loc = Rz(phi) Ry(theta) Rz(-phi) actually has about its tangent.  With
it, dR/dt = omega x R (used by the paper itself in Sec. 3.2) would not hold and Eqs.
(17)-(19) would not be the derivatives of Eq. (15).  We use the exact angular velocity of
R_loc, omega_loc = J_l(rho) drho/dt with the SO(3) left Jacobian
J_l = I + A [rho]x + B [rho]x^2, so velocities are exact derivatives of positions and the
virtual-power equations are exactly Lagrange's (energy is conserved without friction).
For planar motion (gamma = 0) the two coincide.

Partial velocities (Eq. (2))
----------------------------
For coordinate a of subsegment m (frames 0-based, m <= i)::

    omega_{i,(m,a)} = Omega_{m,a} = R_{m-1} omega_loc_{m,a}
    v_{i,(m,a)}     = R_{m-1} dp_loc_{m,a} + Omega_{m,a} x (p_i - p_m)

so generalised forces of frame wrenches (F_i, M_i) need only suffix sums
(:func:`generalised_forces`): Q_{m,a} = Omega.(sum_{i>=m} M_i + (p_i - p_m) x F_i)
+ (R_{m-1} dp_loc).(sum_{i>=m} F_i): O(S) work instead of the O(S^2) double loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np

__all__ = [
    "series_functions",
    "ChainKinematics",
    "chain_kinematics",
    "generalised_forces",
    "frame_velocities",
    "partial_velocity_matrices",
    "skew",
]

_NTERMS = 12
_SERIES_LIMIT = 1.0  # |w| below which Taylor series are used (theta < 1 rad)
_K = np.arange(_NTERMS)
_SIGN = (-1.0) ** _K
_CS = _SIGN / np.array([factorial(2 * k) for k in _K], dtype=float)       # cos theta
_SS = _SIGN / np.array([factorial(2 * k + 1) for k in _K], dtype=float)   # sin(theta)/theta
_AS = _SIGN / np.array([factorial(2 * k + 2) for k in _K], dtype=float)   # (1-cos)/theta^2
_BS = _SIGN / np.array([factorial(2 * k + 3) for k in _K], dtype=float)   # (theta-sin)/theta^3


def _poly(coef: np.ndarray, w):
    out = coef[-1] * np.ones_like(w)
    for c in coef[-2::-1]:
        out = out * w + c
    return out


def _dpoly(coef: np.ndarray, w):
    d = coef[1:] * np.arange(1, coef.size)
    return _poly(d, w)


def series_functions(w):
    """C, S, A, B and dS/dw, dA/dw of w = theta^2 (analytic, complex-safe, exact at 0).

    C = cos theta, S = sin theta / theta, A = (1 - cos theta) / theta^2,
    B = (theta - sin theta) / theta^3.
    """
    w = np.asarray(w)
    small = np.abs(w) < _SERIES_LIMIT
    ws = np.where(small, w, 0.0)
    wl = np.where(small, 1.0, w)
    th = np.sqrt(wl)
    c, s = np.cos(th), np.sin(th)
    C = np.where(small, _poly(_CS, ws), c)
    S = np.where(small, _poly(_SS, ws), s / th)
    A = np.where(small, _poly(_AS, ws), (1 - c) / wl)
    B = np.where(small, _poly(_BS, ws), (th - s) / (th * wl))
    dS = np.where(small, _dpoly(_SS, ws), (c - s / th) / (2 * wl))
    dA = np.where(small, _dpoly(_AS, ws), (s / (2 * th) - (1 - c) / wl) / wl)
    return C, S, A, B, dS, dA


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x for v of shape (..., 3)."""
    z = np.zeros_like(v[..., 0])
    return np.stack([
        np.stack([z, -v[..., 2], v[..., 1]], -1),
        np.stack([v[..., 2], z, -v[..., 0]], -1),
        np.stack([-v[..., 1], v[..., 0], z], -1),
    ], -2)


@dataclass(frozen=True, eq=False)
class ChainKinematics:
    """Positions, orientations and partial velocities of all frames (leading batch dims ...).

    Shapes: ``p`` (..., S, 3), ``R`` (..., S, 3, 3), ``R_parent`` (..., S, 3, 3) (R_{m-1},
    identity for m = 0), ``p_parent`` (..., S, 3), ``Omega`` (..., S, 2, 3) (partial angular
    velocities in the base frame), ``P`` (..., S, 2, 3) (R_{m-1} dp_loc/dq_m, m), and the local
    quantities ``p_loc``, ``R_loc``, ``dp_loc`` (..., S, 2, 3), ``w_loc`` (..., S, 2, 3).
    """

    q: np.ndarray
    p_loc: np.ndarray
    R_loc: np.ndarray
    dp_loc: np.ndarray
    w_loc: np.ndarray
    p: np.ndarray
    R: np.ndarray
    p_parent: np.ndarray
    R_parent: np.ndarray
    Omega: np.ndarray
    P: np.ndarray

    @property
    def tangent(self) -> np.ndarray:
        """z_i, the third column of R_i (..., S, 3) (Eq. (14))."""
        return self.R[..., :, 2]


def local_kinematics(q: np.ndarray, lengths: np.ndarray):
    """Eqs. (9)-(12) per subsegment: p_loc, R_loc, dp_loc/dq, omega_loc partials.

    ``q`` has shape (..., S, 2); ``lengths`` (S,) in metres.
    """
    b, g = q[..., 0], q[..., 1]
    L = lengths
    w = (b * b + g * g) * L * L
    C, S, A, B, dS, dA = series_functions(w)
    f1 = L * L * A           # (1 - cos)/k^2
    s = L * S                # sin / k
    f1z = L**4 * dA          # d f1 / d(k^2)
    sz = L**3 * dS           # d s / d(k^2)
    one = np.ones_like(b)
    p_loc = np.stack([b * f1, g * f1, s], -1)
    R_loc = np.stack([
        np.stack([1 - b * b * f1, -b * g * f1, b * s], -1),
        np.stack([-b * g * f1, 1 - g * g * f1, g * s], -1),
        np.stack([-b * s, -g * s, C], -1),
    ], -2)
    dp_b = np.stack([f1 + 2 * b * b * f1z, 2 * b * g * f1z, 2 * b * sz], -1)
    dp_g = np.stack([2 * b * g * f1z, f1 + 2 * g * g * f1z, 2 * g * sz], -1)
    dp_loc = np.stack([dp_b, dp_g], -2)
    BL2 = B * L * L
    AL = A * L
    w_b = np.stack([-BL2 * b * g, one - BL2 * g * g, -AL * g], -1) * L[..., None]
    w_g = np.stack([-one + BL2 * b * b, BL2 * b * g, AL * b], -1) * L[..., None]
    w_loc = np.stack([w_b, w_g], -2)
    return p_loc, R_loc, dp_loc, w_loc


def chain_kinematics(q: np.ndarray, lengths: np.ndarray) -> ChainKinematics:
    """Global frame positions and orientations, Eqs. (13)-(15), and partial velocities (Eq. (2)).

    ``q``: (..., S, 2) (or (..., 2S), reshaped) curvatures in 1/m; ``lengths``: (S,) m.
    """
    lengths = np.asarray(lengths, dtype=float)
    S = lengths.size
    q = np.asarray(q)
    if q.shape[-1] != 2 or (q.ndim >= 2 and q.shape[-2] != S):
        q = q.reshape(q.shape[:-1] + (S, 2))
    p_loc, R_loc, dp_loc, w_loc = local_kinematics(q, lengths)
    batch = q.shape[:-2]
    dtype = np.result_type(q.dtype, float)
    R = np.empty(batch + (S, 3, 3), dtype=dtype)
    p = np.empty(batch + (S, 3), dtype=dtype)
    Rp = np.empty_like(R)
    pp = np.empty_like(p)
    Rcur = np.broadcast_to(np.eye(3, dtype=dtype), batch + (3, 3))
    pcur = np.zeros(batch + (3,), dtype=dtype)
    for m in range(S):
        Rp[..., m, :, :] = Rcur
        pp[..., m, :] = pcur
        pcur = pcur + np.einsum("...ij,...j->...i", Rcur, p_loc[..., m, :])   # Eq. (15)
        Rcur = Rcur @ R_loc[..., m, :, :]                                      # Eq. (13)
        R[..., m, :, :] = Rcur
        p[..., m, :] = pcur
    Omega = np.einsum("...mij,...maj->...mai", Rp, w_loc)
    P = np.einsum("...mij,...maj->...mai", Rp, dp_loc)
    return ChainKinematics(q=q, p_loc=p_loc, R_loc=R_loc, dp_loc=dp_loc, w_loc=w_loc,
                           p=p, R=R, p_parent=pp, R_parent=Rp, Omega=Omega, P=P)


def generalised_forces(kin: ChainKinematics, F: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Q_k = sum_i (M_i . omega_{i,k} + F_i . v_{i,k}), Eq. (4), for frame wrenches.

    ``F``, ``M``: (..., S, 3) forces (N) and moments (N m) at the frame origins in the base
    frame.  Returns (..., S, 2) generalised forces (N m^2, per unit curvature rate).
    """
    Fsuf = np.flip(np.cumsum(np.flip(F, -2), -2), -2)
    Msuf = np.flip(np.cumsum(np.flip(M + np.cross(kin.p, F), -2), -2), -2)
    Mm = Msuf - np.cross(kin.p, Fsuf)
    return np.einsum("...mai,...mi->...ma", kin.Omega, Mm) + np.einsum("...mai,...mi->...ma", kin.P, Fsuf)


def partial_velocity_matrices(kin: ChainKinematics) -> tuple[np.ndarray, np.ndarray]:
    """Dense partial velocities: V (..., S, 3, 2S) linear and W (..., S, 3, 2S) angular.

    Column k = 2 m + a holds v_{i,(m,a)} and omega_{i,(m,a)} (zero for m > i), Eq. (2).
    """
    S = kin.p.shape[-2]
    batch = kin.p.shape[:-2]
    mask = (np.arange(S)[:, None] >= np.arange(S)[None, :])  # i >= m
    rel = kin.p[..., :, None, :] - kin.p[..., None, :, :]   # (..., i, m, 3) p_i - p_m
    Om = kin.Omega                                           # (..., m, a, 3)
    v = kin.P[..., None, :, :, :] + np.cross(Om[..., None, :, :, :], rel[..., :, :, None, :])
    v = v * mask[:, :, None, None]
    w = np.broadcast_to(Om[..., None, :, :, :], batch + (S, S, 2, 3)) * mask[:, :, None, None]
    V = np.moveaxis(v, -1, -3).reshape(batch + (S, 3, 2 * S))
    W = np.moveaxis(w, -1, -3).reshape(batch + (S, 3, 2 * S))
    return V, W


def frame_velocities(kin: ChainKinematics, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear and angular velocities of all frames (Eqs. (16)-(17)) for rates ``qdot`` (..., S, 2)."""
    qdot = np.asarray(qdot).reshape(kin.q.shape)
    # angular: omega_i = sum_{m<=i} Omega_m . qdot_m
    wm = np.einsum("...mai,...ma->...mi", kin.Omega, qdot)
    omega = np.cumsum(wm, -2)
    # linear: v_i = sum_{m<=i} [P_m qdot_m + (Omega_m qdot_m) x (p_i - p_m)]
    #       = sum_{m<=i} P_m qdot_m + sum_{m<=i} wm x p_i - sum_{m<=i} wm x p_m
    pm = np.einsum("...mai,...ma->...mi", kin.P, qdot)
    v = np.cumsum(pm, -2) + np.cross(omega, kin.p) - np.cumsum(np.cross(wm, kin.p), -2)
    return v, omega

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
angle h_m = beta_m L_m / 2 and the chord angle mu_m = Theta_{m-1} + h_m.  :class:`PlanarChain`
evaluates positions, the dense partial velocities and the bias accelerations from these
S-vectors only (the angular partials are the constant matrix L_k [k <= i]), which makes the
planar right-hand side several times cheaper than the general chain.  Tests check it
against :func:`vp_model.kinematics.chain_kinematics`.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np

from .kinematics import ChainKinematics

__all__ = ["series_derivatives", "local_bias", "chain_bias_accelerations", "PlanarChain", "FramePose"]

_NTERMS = 14
_SERIES_LIMIT = 1.0
_J = np.arange(_NTERMS)


def _coef(k: int) -> np.ndarray:
    return (-1.0) ** _J / np.array([factorial(2 * j + k) for j in _J], dtype=float)


_COEF = {k: _coef(k) for k in range(4)}
_D1 = {k: _COEF[k][1:] * np.arange(1, _NTERMS) for k in range(4)}
_D2 = {k: _COEF[k][2:] * np.arange(2, _NTERMS) * np.arange(1, _NTERMS - 1) for k in range(4)}


#: (NTERMS, 9): columns C, S, A, B, S', A', B', S'', A'' as power-series coefficients in w
_MAT = np.zeros((_NTERMS, 9))
for _col, (_k, _d) in enumerate([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (3, 1), (1, 2), (2, 2)]):
    _c = _COEF[_k] if _d == 0 else np.concatenate([_D1[_k] if _d == 1 else _D2[_k], np.zeros(_d)])
    _MAT[:, _col] = _c


def _series(w):
    """All nine functions by their Taylor series: one power table and one matrix product."""
    P = np.asarray(w)[..., None] ** _J
    out = P @ _MAT
    return tuple(np.moveaxis(out, -1, 0))


def series_derivatives(w):
    """c_k(w) and derivatives: returns C, S, A, B, S', A', B', S'', A'' (d/dw), complex-safe.

    Series for |w| < 1, closed forms (through d c_k/dw = (c_{k-1} - k c_k)/(2 w)) beyond.
    """
    w = np.asarray(w)
    small = np.abs(w) < _SERIES_LIMIT
    if np.all(small):
        return _series(w)
    ws = np.where(small, w, 0.0)
    wl = np.where(small, 1.0, w)
    th = np.sqrt(wl)
    C = np.cos(th)
    S = np.sin(th) / th
    A = (1 - C) / wl
    B = (1 - S) / wl
    S1 = (C - S) / (2 * wl)
    A1 = (S - 2 * A) / (2 * wl)
    B1 = (A - 3 * B) / (2 * wl)
    S2 = (-S / 2 - 3 * S1) / (2 * wl)
    A2 = (S1 - 4 * A1) / (2 * wl)
    closed = (C, S, A, B, S1, A1, B1, S2, A2)
    return tuple(np.where(small, s, c) for s, c in zip(_series(ws), closed))


def local_bias(q: np.ndarray, qd: np.ndarray, lengths: np.ndarray):
    """u_hat = d^2 p_loc/dt^2 and w_hat = d omega_loc/dt with q-ddot = 0, (..., S, 3) each.

    In the parent frame of each subsegment (Eqs. (9), (12) corrected, see the module text).
    """
    b, g = q[..., 0], q[..., 1]
    bd, gd = qd[..., 0], qd[..., 1]
    L = lengths
    L2 = L * L
    C, S, A, B, S1, A1, B1, S2, A2 = series_derivatives((b * b + g * g) * L2)
    f1 = L2 * L2 * A1            # d f / dz,  f = L^2 A
    f2 = L2 * L2 * L2 * A2
    s1 = L2 * L * S1             # d s / dz,  s = L S
    s2 = L2 * L2 * L * S2
    zd = 2 * (b * bd + g * gd)
    zdd = 2 * (bd * bd + gd * gd)
    common = f2 * zd * zd + f1 * zdd
    u_hat = np.stack([2 * bd * f1 * zd + b * common, 2 * gd * f1 * zd + g * common,
                      s2 * zd * zd + s1 * zdd], -1)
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
    a = (np.cumsum(udot, -2) + np.cross(alpha, p) - np.cumsum(np.cross(wdot, p), -2)
         + np.cross(om, v) - np.cumsum(np.cross(wm, v), -2))
    return v, om, a, alpha


@dataclass(frozen=True, eq=False)
class FramePose:
    """Positions ``p`` (..., S, 3) and orientations ``R`` (..., S, 3, 3) of the frames.

    What :func:`vp_model.contact.actuation_loads` reads from a :class:`ChainKinematics`
    (``kin.p`` and ``kin.R``); the planar chain supplies it without the general recursion.
    """

    p: np.ndarray
    R: np.ndarray


class PlanarChain:
    """Planar (gamma = 0) kinematics of a chain with arc lengths ``lengths`` (S,).

    :meth:`evaluate` takes beta and beta-dot (B, S) and returns the linear partial
    velocities ``Vx``, ``Vz`` (B, S, S) (frame i, coordinate k), the positions ``x``, ``z``
    and bias accelerations ``ax``, ``az`` (B, S), the frame angles ``theta_global`` (B, S)
    and (``pose=True``) a :class:`FramePose`; the angular partials ``T`` (S, S) = L_k [k <= i] are constant and the angular
    bias is zero.
    """

    def __init__(self, lengths: np.ndarray):
        self.L = np.asarray(lengths, dtype=float)
        S = self.L.size
        self.S = S
        tri = np.tril(np.ones((S, S)))
        self.T = tri * self.L[None, :]                       # dTheta_i / dbeta_k
        # d mu_m / d beta_k = L_k [k < m] + L_m / 2 [k = m]
        self.D = np.tril(np.ones((S, S)), -1) * self.L[None, :] + np.diag(self.L / 2)
        self.eye = np.eye(S)

    def evaluate(self, beta: np.ndarray, beta_dot: np.ndarray | None = None, *, pose: bool = True):
        L = self.L
        theta = beta * L
        Theta = np.cumsum(theta, -1)
        h = theta / 2
        mu = Theta - h
        _, sig, _, _, s1, _, _, s2, _ = series_derivatives(h * h)
        # sigma(h) = S(h^2); d sigma/dh = 2 h S'; d^2 sigma/dh^2 = 2 S' + 4 h^2 S''
        sig_h = 2 * h * s1
        sm, cm = np.sin(mu), np.cos(mu)
        Ls = L * sig
        # d chord_m / d beta_k = L_m [sigma_h L_m/2 delta_mk e_m + sigma_m D_mk eperp_m],
        # e = (sin mu, cos mu), eperp = de/dmu = (cos mu, -sin mu); V_i = sum_{m <= i}
        diag = L * L / 2 * sig_h
        Vx = np.cumsum((Ls * cm)[..., :, None] * self.D + (diag * sm)[..., :, None] * self.eye, -2)
        Vz = np.cumsum((-Ls * sm)[..., :, None] * self.D + (diag * cm)[..., :, None] * self.eye, -2)
        out = {"theta_global": Theta, "Vx": Vx, "Vz": Vz,
               "x": np.cumsum(Ls * sm, -1), "z": np.cumsum(Ls * cm, -1)}
        if beta_dot is not None:
            sig_hh = 2 * s1 + 4 * h * h * s2
            hd = beta_dot * L / 2
            mud = beta_dot @ self.D.T
            ce = L * (sig_hh * hd * hd - sig * mud * mud)
            cp = L * (2 * sig_h * hd * mud)
            out["ax"] = np.cumsum(ce * sm + cp * cm, -1)
            out["az"] = np.cumsum(ce * cm - cp * sm, -1)
        if pose:
            c, s = np.cos(Theta), np.sin(Theta)
            z = np.zeros_like(c)
            o = np.ones_like(c)
            R = np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)
            p = np.stack([out["x"], z, out["z"]], -1)
            out["pose"] = FramePose(p=p, R=R)
        return out

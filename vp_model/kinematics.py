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
B = (theta - sin theta)/theta^3, evaluated by their Taylor series for |w| < 0.1 and in closed
form otherwise.  All functions accept complex arguments analytically, so complex-step
derivatives (:mod:`vp_model.statics.solve`, :mod:`vp_model.dynamics.simulation`) are exact.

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

import numpy as np

from .newton import COMPLEX_STEP
from .series import TERMS_SMALL, taylor, taylor_matrix

__all__ = [
    "series_functions",
    "ChainKinematics",
    "chain_kinematics",
    "chain_kinematics_planar",
    "as_coordinates",
    "frame_positions_planar",
    "generalised_forces",
    "frame_velocities",
    "partial_velocity_matrices",
    "frame_accelerations",
    "local_rates",
    "skew",
]

_SERIES_LIMIT = 0.1  # |w| below which Taylor series are used (theta < 0.32 rad); the
# truncation error there is below 0.1^8/16! ~ 5e-22 (vp_model.series.TERMS_SMALL terms), the
# closed forms above it lose at most ~6 eps / w ~ 1e-14 relative to cancellation
#: Columns: Taylor coefficients in w of C, S, A, B, dS/dw, dA/dw.
_SERIES = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1)], TERMS_SMALL)


def series_functions(w):
    """C, S, A, B and dS/dw, dA/dw of w = theta^2 (analytic, complex-safe, exact at 0).

    C = cos theta, S = sin theta / theta, A = (1 - cos theta) / theta^2,
    B = (theta - sin theta) / theta^3.  Taylor series for |w| < 0.1, closed forms above.
    """
    w = np.asarray(w)
    small = np.abs(w) < _SERIES_LIMIT
    ws = np.where(small, w, 0.0)
    series = taylor(ws, _SERIES)
    if np.all(small):
        out = series
    else:
        wl = np.where(small, 1.0, w)
        th = np.sqrt(wl)
        c, s = np.cos(th), np.sin(th)
        S = s / th
        A = (1 - c) / wl
        closed = np.stack([c, S, A, (th - s) / (th * wl), (c - S) / (2 * wl), (S / 2 - A) / wl], -1)
        out = np.where(small[..., None], series, closed)
    return tuple(np.moveaxis(out, -1, 0))


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x for v of shape (..., 3)."""
    z = np.zeros_like(v[..., 0])
    return np.stack(
        [
            np.stack([z, -v[..., 2], v[..., 1]], -1),
            np.stack([v[..., 2], z, -v[..., 0]], -1),
            np.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )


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

    ``q`` has shape (..., S, 2); ``lengths`` (S,) in metres.  With torsion, (..., S, 3) =
    (beta, gamma, tau): :func:`vp_model.twist_kinematics.local_kinematics_twist`.
    """
    if q.shape[-1] == 3:
        from .twist_kinematics import local_kinematics_twist

        return local_kinematics_twist(q, lengths)
    b, g = q[..., 0], q[..., 1]
    L = lengths
    w = (b * b + g * g) * L * L
    C, S, A, B, dS, dA = series_functions(w)
    f1 = L * L * A  # (1 - cos)/k^2
    s = L * S  # sin / k
    f1z = L**4 * dA  # d f1 / d(k^2)
    sz = L**3 * dS  # d s / d(k^2)
    one = np.ones_like(b)
    p_loc = np.stack([b * f1, g * f1, s], -1)
    R_loc = np.stack(
        [
            np.stack([1 - b * b * f1, -b * g * f1, b * s], -1),
            np.stack([-b * g * f1, 1 - g * g * f1, g * s], -1),
            np.stack([-b * s, -g * s, C], -1),
        ],
        -2,
    )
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

    ``q``: (..., S, 2) (or (..., 2S), reshaped) curvatures in 1/m; ``lengths``: (S,) m.  With
    torsion ``q`` is (..., S, 3) (or (..., 3S)): (beta, gamma, tau) per subsegment, the twist rate
    tau in rad/m (:mod:`vp_model.twist_kinematics`); every output then has 3 coordinate rows.
    """
    lengths = np.asarray(lengths, dtype=float)
    S = lengths.size
    q = as_coordinates(q, S)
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
        pcur = pcur + np.einsum("...ij,...j->...i", Rcur, p_loc[..., m, :])  # Eq. (15)
        Rcur = Rcur @ R_loc[..., m, :, :]  # Eq. (13)
        R[..., m, :, :] = Rcur
        p[..., m, :] = pcur
    Omega = np.einsum("...mij,...maj->...mai", Rp, w_loc)
    P = np.einsum("...mij,...maj->...mai", Rp, dp_loc)
    return ChainKinematics(
        q=q, p_loc=p_loc, R_loc=R_loc, dp_loc=dp_loc, w_loc=w_loc, p=p, R=R, p_parent=pp, R_parent=Rp, Omega=Omega, P=P
    )


def as_coordinates(q, S: int) -> np.ndarray:
    """``q`` as (..., S, nc) with nc = 2 (beta, gamma) or 3 (with the twist tau), from (..., S, nc)
    or the flat (..., nc S) layout of the solvers (coordinate k = nc m + a)."""
    q = np.asarray(q)
    if q.ndim >= 2 and q.shape[-2] == S and q.shape[-1] in (2, 3):
        return q
    nc = q.shape[-1] // S if S else 2
    if nc not in (2, 3) or nc * S != q.shape[-1]:
        raise ValueError(f"coordinates of shape {q.shape} do not fit {S} subsegments x 2 or 3 coordinates")
    return q.reshape(q.shape[:-1] + (S, nc))


def chain_kinematics_planar(q: np.ndarray, lengths: np.ndarray) -> ChainKinematics:
    """:func:`chain_kinematics` for gamma = 0 (x-z plane), without the frame recursion loop.

    In the plane every R_loc is a rotation about y by theta_m = beta_m L_m, so orientations
    are cumulative sums of angles and positions cumulative sums of rotated chords: the
    planar case does not pay for spatial kinematics.  ``q[..., 1]`` must be zero (its
    partial velocities are still returned exactly, evaluated at gamma = 0).
    """
    lengths = np.asarray(lengths, dtype=float)
    S = lengths.size
    q = np.asarray(q)
    if q.shape[-1] != 2 or (q.ndim >= 2 and q.shape[-2] != S):
        q = q.reshape(q.shape[:-1] + (S, 2))
    b = q[..., 0]
    L = lengths
    th = b * L
    C, Sf, A, B, dS, dA = series_functions(th * th)
    f1 = L * L * A
    sL = L * Sf
    f1z = L**4 * dA
    sz = L**3 * dS
    sn = b * sL  # sin(theta)
    Th = np.cumsum(th, axis=-1)
    Thp = Th - th
    cT, sT = np.cos(Th), np.sin(Th)
    cP, sP = np.cos(Thp), np.sin(Thp)
    shape, dt = b.shape, np.result_type(b.dtype, float)

    def roty(c, s_):
        out = np.zeros(shape + (3, 3), dtype=dt)
        out[..., 0, 0] = c
        out[..., 0, 2] = s_
        out[..., 1, 1] = 1.0
        out[..., 2, 0] = -s_
        out[..., 2, 2] = c
        return out

    def xz(x, y, zc, extra=()):
        out = np.empty(shape + extra + (3,), dtype=dt)
        out[..., 0], out[..., 1], out[..., 2] = x, y, zc
        return out

    zero = np.zeros(shape, dtype=dt)
    # local quantities (frame m-1 coordinates)
    p_loc = xz(b * f1, zero, sL)
    dp_loc = np.empty(shape + (2, 3), dtype=dt)
    dp_loc[..., 0, :] = xz(f1 + 2 * b * b * f1z, zero, 2 * b * sz)
    dp_loc[..., 1, :] = xz(zero, f1, zero)
    w_loc = np.zeros(shape + (2, 3), dtype=dt)
    w_loc[..., 0, 1] = L
    w_loc[..., 1, 0] = (-1.0 + B * L * L * b * b) * L
    w_loc[..., 1, 2] = A * L * b * L

    def rot(v):  # Ry(Theta_{m-1}) v, v (..., S, [2,] 3)
        c, s_ = (cP, sP) if v.ndim == cP.ndim + 1 else (cP[..., None], sP[..., None])
        out = np.empty_like(v)
        out[..., 0] = c * v[..., 0] + s_ * v[..., 2]
        out[..., 1] = v[..., 1]
        out[..., 2] = -s_ * v[..., 0] + c * v[..., 2]
        return out

    chord = rot(p_loc)
    p = np.cumsum(chord, axis=-2)
    return ChainKinematics(
        q=q,
        p_loc=p_loc,
        R_loc=roty(C, sn),
        dp_loc=dp_loc,
        w_loc=w_loc,
        p=p,
        R=roty(cT, sT),
        p_parent=p - chord,
        R_parent=roty(cP, sP),
        Omega=rot(w_loc),
        P=rot(dp_loc),
    )


def frame_positions_planar(q: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Frame origins p (..., S, 3) (m) of :func:`chain_kinematics_planar` only (gamma = 0):
    cumulative sums of the arcs' chords (b L^2 A, 0, L S) rotated by the angles before them,
    without the orientations and partial velocities (the output samples of a simulation)."""
    lengths = np.asarray(lengths, dtype=float)
    b = np.asarray(q)[..., 0]
    th = b * lengths
    _, Sf, A, _, _, _ = series_functions(th * th)
    lx, lz = b * lengths * lengths * A, lengths * Sf
    Thp = np.cumsum(th, axis=-1) - th
    cP, sP = np.cos(Thp), np.sin(Thp)
    p = np.zeros(b.shape + (3,), dtype=np.result_type(b, float))
    p[..., 0] = np.cumsum(cP * lx + sP * lz, -1)
    p[..., 2] = np.cumsum(-sP * lx + cP * lz, -1)
    return p


def _cross(a, b):
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def generalised_forces(kin: ChainKinematics, F: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Q_k = sum_i (M_i . omega_{i,k} + F_i . v_{i,k}), Eq. (4), for frame wrenches.

    ``F``, ``M``: (..., S, 3) forces (N) and moments (N m) at the frame origins in the base
    frame.  Returns (..., S, 2) generalised forces (N m^2, per unit curvature rate).
    """
    Fsuf = np.flip(np.cumsum(np.flip(F, -2), -2), -2)
    Msuf = np.flip(np.cumsum(np.flip(M + _cross(kin.p, F), -2), -2), -2)
    Mm = Msuf - _cross(kin.p, Fsuf)
    return np.einsum("...mai,...mi->...ma", kin.Omega, Mm) + np.einsum("...mai,...mi->...ma", kin.P, Fsuf)


def partial_velocity_matrices(kin: ChainKinematics) -> tuple[np.ndarray, np.ndarray]:
    """Dense partial velocities: V (..., S, 3, 2S) linear and W (..., S, 3, 2S) angular.

    Column k = nc m + a holds v_{i,(m,a)} and omega_{i,(m,a)} (zero for m > i), Eq. (2); nc = 2,
    or 3 with torsion (then the matrices are (..., S, 3, 3S)).
    """
    S = kin.p.shape[-2]
    nc = kin.Omega.shape[-2]
    batch = kin.p.shape[:-2]
    mask = np.arange(S)[:, None] >= np.arange(S)[None, :]  # i >= m
    rel = kin.p[..., :, None, :] - kin.p[..., None, :, :]  # (..., i, m, 3) p_i - p_m
    Om = kin.Omega  # (..., m, a, 3)
    v = kin.P[..., None, :, :, :] + np.cross(Om[..., None, :, :, :], rel[..., :, :, None, :])
    v = v * mask[:, :, None, None]
    w = np.broadcast_to(Om[..., None, :, :, :], batch + (S, S, nc, 3)) * mask[:, :, None, None]
    V = np.moveaxis(v, -1, -3).reshape(batch + (S, 3, nc * S))
    W = np.moveaxis(w, -1, -3).reshape(batch + (S, 3, nc * S))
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


def local_rates(q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, lengths: np.ndarray):
    """Local velocities and accelerations of every subsegment, inputs of Eqs. (17)-(19).

    Returns ``pdot_loc``, ``pddot_loc``, ``w_loc``, ``wdot_loc`` (S, 3) (real q only): the rates
    of p_loc and the local angular velocity and its derivative.  First derivatives from
    the analytic partials; the q-dot-squared terms from one complex-step directional
    derivative (exact).
    """
    h = COMPLEX_STEP
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float).reshape(q.shape)
    qddot = np.asarray(qddot, dtype=float).reshape(q.shape)
    _, _, dp, wl = local_kinematics(q + 1j * h * qdot, lengths)
    pdot_c = np.einsum("...mai,...ma->...mi", dp, qdot)
    w_c = np.einsum("...mai,...ma->...mi", wl, qdot)
    pdot, w = np.real(pdot_c), np.real(w_c)
    pddot = np.imag(pdot_c) / h + np.einsum("...mai,...ma->...mi", np.real(dp), qddot)
    wdot = np.imag(w_c) / h + np.einsum("...mai,...ma->...mi", np.real(wl), qddot)
    return pdot, pddot, w, wdot


def frame_accelerations(q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, lengths: np.ndarray):
    """Velocities and accelerations of all frames by the recursions of Eqs. (16)-(19).

    Returns ``v, omega, a, alpha`` (S, 3) in the base frame (m/s, rad/s, m/s^2, rad/s^2)
    for one state (q, q-dot, q-ddot) of shape (S, 2).  Written as the paper's recursion
    (Eq. (19), printed split over lines in the paper, read as a_i = a_{i-1} + alpha_{i-1} x
    R_{i-1} p_loc + 2 omega_{i-1} x R_{i-1} pdot_loc + omega_{i-1} x (omega_{i-1} x R_{i-1}
    p_loc) + R_{i-1} pddot_loc), independent of the partial-velocity route, so the tests can
    check one against the other and both against finite differences.
    """
    lengths = np.asarray(lengths, dtype=float)
    S = lengths.size
    q = as_coordinates(np.asarray(q, dtype=float), S)
    kin = chain_kinematics(q, lengths)
    pdot, pddot, wl, wdl = local_rates(q, qdot, qddot, lengths)
    v = np.zeros((S, 3))
    om = np.zeros((S, 3))
    a = np.zeros((S, 3))
    al = np.zeros((S, 3))
    for i in range(S):
        if i == 0:
            v[i], om[i], a[i], al[i] = pdot[0], wl[0], pddot[0], wdl[0]
            continue
        Rp = kin.R[i - 1]
        rp = Rp @ kin.p_loc[i]
        rv = Rp @ pdot[i]
        om[i] = om[i - 1] + Rp @ wl[i]  # Eq. (16)
        v[i] = v[i - 1] + np.cross(om[i - 1], rp) + rv  # Eq. (17)
        al[i] = al[i - 1] + np.cross(om[i - 1], Rp @ wl[i]) + Rp @ wdl[i]  # Eq. (18)
        a[i] = (
            a[i - 1]
            + np.cross(al[i - 1], rp)
            + 2 * np.cross(om[i - 1], rv)  # Eq. (19)
            + np.cross(om[i - 1], np.cross(om[i - 1], rp))
            + Rp @ pddot[i]
        )
    return v, om, a, al

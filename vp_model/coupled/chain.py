"""Arc chains with variable arc lengths: the rods of the coupled contact model.

A rod of the coupled model (:mod:`vp_model.coupled`) is a chain of circular arcs, arc i
with curvatures (beta_i, gamma_i) (1/m) and length h_i (m); unlike the core's arcs
(:mod:`vp_model.kinematics`, fixed lengths) the rod's arc lengths are unknowns too (the rod
slides through the holes).  The local kinematics are the core's (:func:`local_kinematics`,
analytic in beta, gamma and k^2, exact at k = 0, complex-step safe) with the two extra
partials of the length::

    d p_loc / d h = R_loc e_3        (the arc's end tangent)
    omega_loc,h   = (-gamma, beta, 0) (R_loc = exp(h [(-gamma, beta, 0)]x): fixed axis)

so for the three parameters (beta, gamma, h) of every arc the partial velocities are, as
for the core, Omega_{i,a} = R_{i-1} omega_loc,a and P_{i,a} = R_{i-1} dp_loc/da, and the
generalised forces of point wrenches follow by suffix sums (:func:`chain_forces`).

Batch dimensions (..., R, A): lanes, rods, arcs.  A chain starts at ``p0`` with the base
orientation (identity): a rod held along z0 by the base guide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..contact import cross
from ..kinematics import local_kinematics, series_functions

__all__ = ["ArcChain", "PlanarChain", "arc_chain", "chain_forces", "cross", "planar_chain", "planar_chain_forces"]


def mm3(A, B):
    """A @ B for stacks of 3 x 3 matrices, component by component (several times faster than
    ``matmul`` on small complex stacks)."""
    out = np.empty(np.broadcast_shapes(A.shape, B.shape), dtype=np.result_type(A, B))
    for i in range(3):
        a0, a1, a2 = A[..., i, 0, None], A[..., i, 1, None], A[..., i, 2, None]
        out[..., i, :] = a0 * B[..., 0, :] + a1 * B[..., 1, :] + a2 * B[..., 2, :]
    return out


@dataclass(frozen=True, eq=False)
class ArcChain:
    """Arc-end positions ``p`` (..., A, 3), orientations ``R`` (..., A, 3, 3) and partials
    ``Omega``, ``P`` (..., A, 3, 3) (parameter axis: beta, gamma, h)."""

    p: np.ndarray
    R: np.ndarray
    Omega: np.ndarray
    P: np.ndarray

    def take(self, idx):
        """The chain of lanes ``idx`` (first axis)."""
        return ArcChain(p=self.p[idx], R=self.R[idx], Omega=self.Omega[idx], P=self.P[idx])

    @property
    def tangent(self) -> np.ndarray:
        return self.R[..., :, 2]


def arc_chain(b, g, h, p0) -> ArcChain:
    """Spatial chain of arcs (beta, gamma, h) (..., A) from ``p0`` (..., 3) along z0."""
    p_loc, R_loc, dp_loc, w_loc = local_kinematics(np.stack([b, g], -1), h)
    dp_h = R_loc[..., :, 2]
    zero = np.zeros_like(b)
    w_h = np.stack([-g, b, zero], -1)
    dp = np.concatenate([dp_loc, dp_h[..., None, :]], -2)  # (..., A, 3, 3)
    wl = np.concatenate([w_loc, w_h[..., None, :]], -2)
    A = b.shape[-1]
    dtype = np.result_type(b, g, h, p0, float)
    # orientations: prefix products R_i = R_loc,0 ... R_loc,i by a log-depth (Hillis-Steele) scan
    R = np.array(R_loc, dtype=dtype)
    d = 1
    while d < A:
        R[..., d:, :, :] = mm3(R[..., :-d, :, :], R[..., d:, :, :])
        d *= 2
    Rp = np.empty_like(R)
    Rp[..., 0, :, :] = np.eye(3)
    Rp[..., 1:, :, :] = R[..., :-1, :, :]
    chord = Rp[..., 0] * p_loc[..., 0, None] + Rp[..., 1] * p_loc[..., 1, None] + Rp[..., 2] * p_loc[..., 2, None]
    p = np.cumsum(chord, axis=-2) + np.asarray(p0, dtype=dtype)[..., None, :]
    RpT = np.swapaxes(Rp, -1, -2)
    Omega = mm3(wl, RpT)
    P = mm3(dp, RpT)
    return ArcChain(p=p, R=R, Omega=Omega, P=P)


def chain_forces(ch: ArcChain, F, M) -> np.ndarray:
    """Generalised forces (..., A, 3) on (beta, gamma, h) of every arc of wrenches (F, M)
    (..., A, 3) applied at the arc ends (base frame): Q = Omega . M_m + P . F_suffix."""
    Fsuf = np.flip(np.cumsum(np.flip(F, -2), -2), -2)
    Msuf = np.flip(np.cumsum(np.flip(M + cross(ch.p, F), -2), -2), -2)
    Mm = Msuf - cross(ch.p, Fsuf)
    return np.einsum("...mai,...mi->...ma", ch.Omega, Mm) + np.einsum("...mai,...mi->...ma", ch.P, Fsuf)


@dataclass(frozen=True, eq=False)
class PlanarChain:
    """x-z plane chain: arc-end coordinates ``x``, ``z``, angle ``th`` (..., A), and the in-plane
    partials: ``Pb``/``Ph`` (..., A, 2) (x, z of R_{i-1} dp_loc / d beta, d h), rotation
    partials about y: d theta_i / d beta_i = h_i, d theta_i / d h_i = beta_i."""

    x: np.ndarray
    z: np.ndarray
    th: np.ndarray
    Pb: np.ndarray
    Ph: np.ndarray
    h: np.ndarray
    b: np.ndarray

    def take(self, idx):
        """The chain of lanes ``idx`` (first axis)."""
        return PlanarChain(*(getattr(self, f)[idx] for f in ("x", "z", "th", "Pb", "Ph", "h", "b")))


def planar_chain(b, h, x0, z0=0.0) -> PlanarChain:
    """The rod chain in the x-z plane (loop-free: cumulative angles and chords)."""
    th = b * h
    C, Sf, A_, _, dS, dA = series_functions(th * th)
    f1 = h * h * A_
    s = h * Sf
    f1z = h**4 * dA
    sz = h**3 * dS
    Th = np.cumsum(th, axis=-1)
    Thp = Th - th
    cP, sP = np.cos(Thp), np.sin(Thp)
    lx, lz = b * f1, s
    gx = cP * lx + sP * lz
    gz = -sP * lx + cP * lz
    x = np.cumsum(gx, -1) + np.asarray(x0)[..., None]
    z = np.cumsum(gz, -1) + z0
    dbx, dbz = f1 + 2 * b * b * f1z, 2 * b * sz
    dhx, dhz = b * s, C
    Pb = np.stack([cP * dbx + sP * dbz, -sP * dbx + cP * dbz], -1)
    Ph = np.stack([cP * dhx + sP * dhz, -sP * dhx + cP * dhz], -1)
    return PlanarChain(x=x, z=z, th=Th, Pb=Pb, Ph=Ph, h=h, b=b)


def planar_chain_forces(ch: PlanarChain, Fx, Fz, My):
    """(Q_beta, Q_h) (..., A) of forces (Fx, Fz) and moments My about y (..., A) at the arc ends."""

    def suffix(v):
        return np.flip(np.cumsum(np.flip(v, -1), -1), -1)

    Fxs, Fzs = suffix(Fx), suffix(Fz)
    # sum_{i >= m} My_i + ((p_i - p_m) x F_i)_y,  (a x b)_y = a_z b_x - a_x b_z
    Ms = suffix(My + ch.z * Fx - ch.x * Fz) - (ch.z * Fxs - ch.x * Fzs)
    Qb = ch.h * Ms + ch.Pb[..., 0] * Fxs + ch.Pb[..., 1] * Fzs
    Qh = ch.b * Ms + ch.Ph[..., 0] * Fxs + ch.Ph[..., 1] * Fzs
    return Qb, Qh

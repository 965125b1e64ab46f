"""Elastic and gravitational loading, and rod sliding kinematics (Secs. 4.2, 4.3, 4.5).

Elastic loading, Eqs. (23)-(29)
-------------------------------
Subsegment m bends with curvature k_m in the plane phi_m.  Each rod j in it is a
concentric arc with radius 1/k - delta_{m,j}, delta = [c_phi, s_phi, 0] . r_j (Eq. (24)),
so k_{m,j} = k_m / (1 - k_m delta_{m,j}) (Eq. (26)); k delta = beta x_j + gamma y_j is linear
in the coordinates.  The subsegment moment M_bnd = (E_c J_c k + sum_j E_r J_r k_{m,j}) about
R_{m-1}[-s_phi, c_phi, 0] (Eq. (28)) loads its two disks (Eq. (29)).  Inserted in Eq. (4)
with the partial angular velocities, the disk moments telescope to
``Q_(m,a) = -L_m M_bnd,m dk_m/dq_(m,a)``, i.e.::

    Q_m = -L_m (E_c J_c + sum_j E_r J_r / (1 - beta_m x_j - gamma_m y_j)) [beta_m, gamma_m]

which is analytic at k = 0 (no -0.001 offset needed).  :mod:`vp_model.statics.literal` evaluates
Eqs. (28)-(29) disk by disk and the tests check the two agree.

Eq. (27) makes the rod moment E_r J_r k_{m,j}; it is a potential force only for a fixed
bending plane (the phi-dependence enters at O((k r_h)^3)).  :func:`elastic_energy` is the
potential for fixed phi, exact for planar motion, used for energy bookkeeping.

Rod sliding, Eqs. (42)-(46)
---------------------------
L_{m,j} = k L_0 / k_{m,j} = L_m (1 - beta_m x_j - gamma_m y_j) (Eq. (42)); the rod's
displacement at disk c (from straight, positive when the rod is drawn towards the base)
is d_{c,j} = sum_{m=c+1}^{n_j} (L_m - L_{m,j}) (Eq. (46)), and the sliding velocity is its
time derivative.  (Eq. (44) as printed sums +L-dot, the opposite sign of the derivative of
Eq. (46); we use the derivative, so that the static rule sgn(d-dot) = sgn(d) holds.)
"""

from __future__ import annotations

import numpy as np

from .lumping import Frames

__all__ = [
    "rod_strain_offsets",
    "elastic_forces",
    "elastic_energy",
    "gravity_forces",
    "gravity_energy",
    "sliding_displacements",
]


def rod_strain_offsets(frames: Frames, q: np.ndarray) -> np.ndarray:
    """k_m delta_{m,j} = beta_m x_j + gamma_m y_j, shape (..., S, R) (dimensionless).

    ``q`` (..., S, 2), or (..., S, 3) with the twist (which does not strain the rods' arcs)."""
    return np.einsum("...ma,ja->...mj", q[..., :2], frames.holes_m)


def elastic_forces(frames: Frames, q: np.ndarray) -> np.ndarray:
    """Generalised elastic forces (N m^2), shape (..., S, 2), from Eqs. (23)-(29).

    With torsion (``q`` (..., S, 3)) the third column is the core's twist, -G_c J_c L_m tau_m
    (:mod:`vp_model.twist_kinematics`; the rods carry no torsion)."""
    eps = rod_strain_offsets(frames, q)
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 - eps
        bad = np.real(denom) <= 0
        ej = frames.core_ej + np.sum(frames.rod_ej / np.where(bad, np.nan, denom), axis=-1)
    Q = -(frames.lengths_m * ej)[..., None] * q[..., :2]
    if q.shape[-1] == 3:
        Q = np.concatenate([Q, -(frames.lengths_m * frames.core_gj * q[..., 2])[..., None]], -1)
    return Q


def elastic_energy(frames: Frames, q: np.ndarray) -> np.ndarray:
    """Elastic energy (J) for fixed bending planes, shape (...,): exact potential when planar.

    U_m = L_m [E_c J_c k^2/2 + sum_j E_r J_r phi(k, delta_j)], phi = int_0^k k'/(1 - k' delta) dk'
    = -(ln(1 - e) + e)/delta^2 with e = k delta (series for small e).
    """
    q = np.asarray(q)
    twist = frames.lengths_m * frames.core_gj * q[..., 2] ** 2 / 2 if q.shape[-1] == 3 else 0.0
    q = q[..., :2]
    k2 = np.sum(q * q, axis=-1)  # (..., S)
    eps = rod_strain_offsets(frames, q)  # k delta
    # phi = k^2 * g(e), g(e) = -(ln(1-e) + e)/e^2 = sum_{n>=0} e^n/(n+2)
    small = np.abs(eps) < 1e-2
    es = np.where(small, eps, 0.0)
    el = np.where(small, 0.5, eps)
    g_series = sum(es**n / (n + 2) for n in range(10))
    with np.errstate(invalid="ignore", divide="ignore"):
        g_closed = -(np.log(1 - el) + el) / el**2
    g = np.where(small, g_series, g_closed)
    per = frames.core_ej * k2 / 2 + np.sum(frames.rod_ej * g, axis=-1) * k2
    return np.sum(frames.lengths_m * per + twist, axis=-1)


def gravity_forces(frames: Frames, gravity_m_s2: np.ndarray) -> np.ndarray:
    """F_gr,i = m_i g (N) at every frame, Eq. (30), shape (S, 3)."""
    return frames.mass_kg[:, None] * np.asarray(gravity_m_s2)[None, :]


def gravity_energy(frames: Frames, p: np.ndarray, gravity_m_s2: np.ndarray) -> np.ndarray:
    """Gravitational potential -sum m_i g . p_i (J), shape (...,)."""
    return -np.einsum("i,...ij,j->...", frames.mass_kg, p, np.asarray(gravity_m_s2))


def sliding_displacements(frames: Frames, q: np.ndarray, rod: int, contact: np.ndarray) -> np.ndarray:
    """Rod ``rod``'s displacement d (m) at each contact frame in ``contact``, Eq. (46).

    Linear in q, so with ``q`` replaced by q-dot it returns the sliding velocity (m/s).
    """
    L = frames.lengths_m
    per = L * np.einsum("...ma,a->...m", q, frames.holes_m[rod])  # L_m - L_{m,j}
    end = frames.rod_end_frames[rod]
    # suffix sums over subsegments m in (c, end]
    csum = np.cumsum(per[..., : end + 1], axis=-1)
    return csum[..., end][..., None] - csum[..., contact]

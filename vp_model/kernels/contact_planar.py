"""The planar rod-disk contact of the kernels, compiled: geometry, least squares, affine map, loads.

For each tensioned rod j (hole at x_j in the disk plane) the contact magnitudes f_c at the
disks it passes follow from the rod's equilibrium in the x-z plane (rows f_x, f_z, m_y of
Eqs. (32)-(34), (47)-(48)): A f + b = 0 with A = [cos Theta_c; -sin Theta_c; la_c] (3, nc),
solved by the regularised least squares of :func:`vp_model.contact.ls_operator` (the
augmented system, regularisation floored at 1e-12 by the callers), and for fixed sliding
directions f = f_T + H f_fr (:func:`vp_model.contact.affine_contact_map`); the friction
magnitudes come from the fixed-iteration rule of Sec. 6.2
(:func:`vp_model.kernels.friction.friction_iterate`) with sigma = sat(d / scale) of the
sliding displacements (statics, Eq. (46)) or velocities (dynamics, Eq. (45)).  The loads on
the frames are Eqs. (31), (49), (50) in planar closed form: contact forces f_c f_hat_c -
f_fr,c z_c, friction moments x_j f_fr,c and the end force -T_end z_n with its moment
x_j T_end about y.

=============================  =================================================================
stage                          numpy twin
=============================  =================================================================
:func:`rod_geometry`           the planar columns of :func:`vp_model.contact.actuation_loads`
                               (f_hat, p_rod x f_hat, z, p_rod x z at the contacts and the end)
:func:`ls_operator_planar`     :func:`vp_model.contact.ls_operator` of A (3, nc)
:func:`affine_map_planar`      :func:`vp_model.contact.affine_contact_map` (f_T, H)
:func:`sliding_sign`           mu :func:`vp_model.contact.sat` of
                               :func:`vp_model.loads.sliding_displacements`
:func:`rod_loads`              one rod's F, M_y of :func:`vp_model.contact.actuation_loads`
                               (``planar=True``)
:func:`equilibrium_residual`   :attr:`vp_model.contact.RodContact.equilibrium_residual`
=============================  =================================================================

Work array ``V`` (:data:`ROD_ROWS`, nc + 1): sin Theta, cos Theta, lever (p_rod x z)_y,
la (p_rod x f_hat)_y, f_T, f, f_fr, mu sigma (the last column: the end frame).  Generic over
float64 / complex128; units SI (N, m, N m).
"""

from __future__ import annotations

import math

import numpy as np

from .friction import friction_iterate, sat_sign
from .jit import njit
from .linalg import gauss_solve

__all__ = [
    "ROD_ROWS",
    "rod_geometry",
    "ls_operator_planar",
    "affine_map_planar",
    "sliding_sign",
    "rod_loads",
    "equilibrium_residual",
]

#: rows of a rod's work array: sin, cos, lever, la, f_T, f, f_fr, mu sigma
ROD_ROWS = 8


@njit(inline="always")
def rod_geometry(Theta, posx, posz, hx, contact, nc, end, V):
    """Rows 0-3 of ``V``: sin Theta, cos Theta, lever = (p_rod x z_hat)_y and
    la = (p_rod x f_hat)_y at the rod's ``nc`` contact frames ``contact`` and its ``end``
    frame (column nc); p_rod = p + r - r_loc, r = x_j (cos, 0, -sin) (Eq. (37))."""
    for a in range(nc + 1):
        fidx = contact[a] if a < nc else end
        th = Theta[fidx]
        sa = np.sin(th)
        ca = np.cos(th)
        V[0, a] = sa
        V[1, a] = ca
        prx = posx[fidx] + hx * ca - hx
        prz = posz[fidx] - hx * sa
        V[2, a] = prz * sa - prx * ca
        V[3, a] = prz * ca + prx * sa


@njit(inline="always")
def ls_operator_planar(V, nc, reg, K, B):
    """The augmented system of :func:`vp_model.contact.ls_operator` for A = [cos; -sin; la]
    (3, nc) into ``K`` (3 + nc, 3 + nc), solved in place against [I; 0] in ``B`` (3 + nc, 3):
    X = B[3:, :] (nc, 3), x = -X b.  False if a pivot is zero."""
    n = 3 + nc
    fro2 = 0.0
    for a in range(nc):
        fro2 += V[1, a].real ** 2 + V[0, a].real ** 2 + V[3, a].real ** 2
    fro = math.sqrt(fro2)
    aa = fro / math.sqrt(3.0 * nc)
    dd = -((reg * fro) ** 2) / aa
    for r in range(n):
        for c in range(n):
            K[r, c] = 0.0
        for c in range(3):
            B[r, c] = 0.0
    for r in range(3):
        K[r, r] = aa
        B[r, r] = 1.0
    for a in range(nc):
        K[0, 3 + a] = V[1, a]
        K[3 + a, 0] = V[1, a]
        K[1, 3 + a] = -V[0, a]
        K[3 + a, 1] = -V[0, a]
        K[2, 3 + a] = V[3, a]
        K[3 + a, 2] = V[3, a]
        K[3 + a, 3 + a] = dd
    return gauss_solve(K, B)


@njit(inline="always")
def affine_map_planar(B, V, nc, Tj, with_H, H):
    """f_T = X (T c_n - b_T0) into ``V[4]`` (and f = f_T into ``V[5]``), and with ``with_H``
    H = X c_c^T - (X c_n) 1^T into ``H`` (nc, nc); X = B[3:, :] of :func:`ls_operator_planar`,
    c = [sin, cos, lever] (c_n at the end, c_c at the contacts), b_T0 = T [0, 1, 0]."""
    v0 = Tj * V[0, nc]
    v1 = Tj * V[1, nc] - Tj
    v2 = Tj * V[2, nc]
    for a in range(nc):
        fT = B[3 + a, 0] * v0 + B[3 + a, 1] * v1 + B[3 + a, 2] * v2
        V[4, a] = fT
        V[5, a] = fT
    if with_H:
        for a in range(nc):
            gn = B[3 + a, 0] * V[0, nc] + B[3 + a, 1] * V[1, nc] + B[3 + a, 2] * V[2, nc]
            for b in range(nc):
                H[a, b] = B[3 + a, 0] * V[0, b] + B[3 + a, 1] * V[1, b] + B[3 + a, 2] * V[2, b] - gn


@njit(inline="always")
def sliding_sign(x, L, hx, contact, nc, end, mu, scale, musig):
    """musig_c = mu sat(d_c / scale) (:func:`~vp_model.kernels.friction.sat_sign`) with
    d_c = sum_{m = c+1}^{end} L_m x_j x_m the rod's sliding at contact c (Eq. (46)): ``x`` beta
    gives displacements (m, statics), beta-dot velocities (m/s, dynamics, Eq. (45))."""
    zero = x[0] * 0.0
    for a in range(nc):
        d = zero
        for m in range(contact[a] + 1, end + 1):
            d = d + L[m] * hx * x[m]
        musig[a] = mu * sat_sign(d, scale)


@njit
def rod_loads(Tj, hx, nc, end, contact, Theta, posx, posz, x_sign, L, mu, scale, n_iter, reg, V, hist, F, My):
    """One tensioned rod's loads added to the frame forces ``F`` [x; z] (2 S,) and moments ``My``
    (S,): returns (T_end, evaluations of the friction rule, solvable).

    Tension ``Tj`` (N), hole x ``hx`` (m), ``nc`` contacts at frames ``contact``, ``end`` frame;
    chain ``Theta``, ``posx``, ``posz``; ``x_sign`` and ``scale`` the sliding coordinate and
    sat scale of :func:`sliding_sign`; friction ``mu``, ``n_iter`` evaluations, contact
    regularisation ``reg``.  ``V`` (:data:`ROD_ROWS`, >= nc + 1) work (f, f_fr in rows 5, 6 on
    return); ``hist`` (n_iter, >= nc) receives f after every evaluation when it has rows.  Not
    solvable (a zero pivot): F, My untouched."""
    S = L.shape[0]
    zero = Theta[0] * 0.0
    rod_geometry(Theta, posx, posz, hx, contact, nc, end, V)
    Tend = zero + Tj
    n_done = 1
    if nc > 0:
        K = np.empty((3 + nc, 3 + nc), dtype=Theta.dtype)
        B = np.empty((3 + nc, 3), dtype=Theta.dtype)
        if not ls_operator_planar(V, nc, reg, K, B):
            return Tend, 0, False
        H = np.empty((nc, nc), dtype=Theta.dtype)
        affine_map_planar(B, V, nc, Tj, mu > 0, H)
        f = V[5, :nc]
        ffr = V[6, :nc]
        for a in range(nc):
            ffr[a] = zero
        if hist.shape[0] > 0:
            for a in range(nc):
                hist[0, a] = f[a].real
        if mu > 0:
            sliding_sign(x_sign, L, hx, contact, nc, end, mu, scale, V[7, :nc])
            n_done = max(1, friction_iterate(V[4, :nc], H, V[7, :nc], n_iter, f, ffr, hist))
        for a in range(nc):
            cf = contact[a]
            F[cf] += f[a] * V[1, a] - ffr[a] * V[0, a]
            F[S + cf] -= f[a] * V[0, a] + ffr[a] * V[1, a]
            My[cf] += hx * ffr[a]
            Tend = Tend - ffr[a]
    F[end] -= Tend * V[0, nc]
    F[S + end] -= Tend * V[1, nc]
    My[end] += hx * Tend
    return Tend, n_done, True


@njit
def equilibrium_residual(V, nc, Tj, Tend):
    """|A f + b| (N, N m mixed) of the rod's equilibrium after the last solve, b = b_T0 - T_end c_n
    - sum_c f_fr,c c_c (f, f_fr in rows 5, 6 of ``V``)."""
    e0 = V[0, 0] * 0.0 - Tend * V[0, nc]
    e1 = V[0, 0] * 0.0 + Tj - Tend * V[1, nc]
    e2 = V[0, 0] * 0.0 - Tend * V[2, nc]
    for a in range(nc):
        f = V[5, a]
        ffr = V[6, a]
        e0 = e0 + V[1, a] * f - ffr * V[0, a]
        e1 = e1 - V[0, a] * f - ffr * V[1, a]
        e2 = e2 + V[3, a] * f - ffr * V[2, a]
    return math.sqrt(e0.real**2 + e1.real**2 + e2.real**2)

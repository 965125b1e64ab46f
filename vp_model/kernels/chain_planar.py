"""The planar chain in chord form, compiled: series functions, frames, partials G, mass matrix M_wgt.

The stages of the planar (gamma = 0) kinematics shared by the dynamics
(:mod:`vp_model.kernels.planar`, Eqs. (53)-(58)) and the statics
(:mod:`vp_model.kernels.static_planar`).  Subsegment i bends by theta_i = beta_i L_i about y;
its chord of length L_i sigma(h_i) (h = theta / 2, sigma(h) = sin h / h) points along the
mean angle mu_i = Theta_i - h_i, Theta_i = theta_1 + ... + theta_i, so frame i sits at
p_i = sum_{m <= i} L_m sigma_m [sin mu_m, cos mu_m] (x, z).  Numpy twin:
:class:`vp_model.dynamics.planar.PlanarDynamics` (its ``terms``), positions also
:func:`vp_model.kinematics.frame_positions_planar`.

=================================  =============================================================
stage                              numpy twin
=================================  =============================================================
:func:`series_planar`              :func:`vp_model.series.taylor` of S = c_1(w), S', S'' (|w| < 1),
                                   the closed forms of :func:`~vp_model.dynamics.kinematics.series_derivatives`
:func:`chain_planar`               theta, Theta, sigma, sigma', sigma'', sin mu, cos mu, p (x, z)
:func:`partials_planar`            G (2 S, S) = d [p_x; p_z] / d beta (the chord form's linear partials)
:func:`mass_matrix_planar`         M_wgt = G^T diag(m) G + T^T diag(I_yy) T, Eq. (57)
:func:`bias_forces_planar`         the frame forces g m - m a_bias (the q-ddot = 0 accelerations)
:func:`assemble_planar`            Q = V + (My suffix sums) L + G^T F (Eqs. (4), (56))
=================================  =============================================================

Work array ``W`` (:data:`CHAIN_ROWS`, S) rows: theta, Theta, sigma, sigma', sigma'', sin mu,
cos mu, p_x, p_z.  Generic over float64 / complex128 (complex-step lanes); units SI (m, rad,
kg, N).
"""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = [
    "CHAIN_ROWS",
    "series_planar",
    "chain_planar",
    "partials_planar",
    "mass_matrix_planar",
    "bias_forces_planar",
    "assemble_planar",
]

#: rows of the chain work array: theta, Theta, sigma, sigma', sigma'', sin mu, cos mu, p_x, p_z
CHAIN_ROWS = 9


@njit(inline="always")
def series_planar(w, mat, second):
    """(sigma, sigma', sigma'') of w = h^2 (h = theta / 2): S = c_1(w) = sin h / h and its
    w-derivatives (:mod:`vp_model.series`).  Taylor series of ``mat`` (TERMS, 3) for |w| < 1,
    closed forms beyond; ``second`` False skips sigma'' (returned 0)."""
    zero = w * 0.0
    if abs(w) < 1.0:
        a0 = zero
        a1 = zero
        a2 = zero
        pw = zero + 1.0
        if second:
            for k in range(mat.shape[0]):
                a0 = a0 + pw * mat[k, 0]
                a1 = a1 + pw * mat[k, 1]
                a2 = a2 + pw * mat[k, 2]
                pw = pw * w
        else:
            for k in range(mat.shape[0]):
                a0 = a0 + pw * mat[k, 0]
                a1 = a1 + pw * mat[k, 1]
                pw = pw * w
        return a0, a1, a2
    th = np.sqrt(w)
    C = np.cos(th)
    Sv = np.sin(th) / th
    S1 = (C - Sv) / (2 * w)
    if second:
        return Sv, S1, (-Sv / 2 - 3 * S1) / (2 * w)
    return Sv, S1, zero


@njit
def chain_planar(beta, L, mat, second, W):
    """The planar chain at beta (S,) into ``W`` (:data:`CHAIN_ROWS`, S): theta_i = beta_i L_i,
    Theta_i (cumulative), sigma, sigma', sigma'' (:func:`series_planar`, sigma'' only with
    ``second``), sin mu_i, cos mu_i (mu_i = Theta_i - theta_i / 2) and the frame positions
    p_x, p_z (m)."""
    S = beta.shape[0]
    zero = beta[0] * 0.0
    acc = zero
    px = zero
    pz = zero
    for i in range(S):
        th_i = beta[i] * L[i]
        W[0, i] = th_i
        acc = acc + th_i
        W[1, i] = acc
        h = 0.5 * th_i
        mu_i = acc - h
        sg, s1, s2 = series_planar(h * h, mat, second)
        W[2, i] = sg
        W[3, i] = s1
        W[4, i] = s2
        sn = np.sin(mu_i)
        cn = np.cos(mu_i)
        W[5, i] = sn
        W[6, i] = cn
        Ls = L[i] * sg
        px = px + sn * Ls
        pz = pz + cn * Ls
        W[7, i] = px
        W[8, i] = pz


@njit
def partials_planar(W, L, G):
    """G (2 S, S): rows 0..S-1 d p_x / d beta, rows S..2S-1 d p_z / d beta (m^2), from the chain
    ``W``; G[r, k] = 0 for k > r (frame r does not move with later subsegments)."""
    S = L.shape[0]
    zero = W[0, 0] * 0.0
    for m in range(S):
        sn = W[5, m]
        cn = W[6, m]
        Ls = L[m] * W[2, m]
        ux = cn * Ls
        uz = -sn * Ls
        # d(L sigma)/d beta_m = L^2 h sigma'(w) (w = h^2, dw/dh = 2 h)
        dgm = 0.5 * L[m] * L[m] * 2.0 * (0.5 * W[0, m]) * W[3, m]
        for k in range(m):  # k < m: the chord turns with mu_m
            G[m, k] = G[m - 1, k] + ux * L[k]
            G[S + m, k] = G[S + m - 1, k] + uz * L[k]
        D = 0.5 * L[m]
        G[m, m] = ux * D + sn * dgm
        G[S + m, m] = uz * D + cn * dgm
        for k in range(m + 1, S):
            G[m, k] = zero
            G[S + m, k] = zero


@njit
def mass_matrix_planar(G, L, mass, Iyy, M):
    """M_wgt (S, S) = G^T diag(m) G + T^T diag(I_yy) T (kg m^2), T[i, k] = L_k (k <= i) the
    partials of the frame angles, Eq. (57)."""
    S = L.shape[0]
    zero = G[0, 0] * 0.0
    for a in range(S):
        for b in range(a, S):
            s = zero
            for r in range(b, S):  # G[r, k] = 0 for r < k
                s = s + mass[r] * (G[r, a] * G[r, b] + G[S + r, a] * G[S + r, b])
            rot = 0.0
            for i in range(b, S):
                rot += Iyy[i]
            s = s + rot * L[a] * L[b]
            M[a, b] = s
            M[b, a] = s


@njit
def bias_forces_planar(W, bd, L, mass, g2, F):
    """F (2 S,) = [m g_x; m g_z] - m a_bias (N): gravity less the frames' accelerations at
    beta-ddot = 0 (the velocity terms of Eq. (56)), prefix sums over the chords."""
    S = L.shape[0]
    zero = W[0, 0] * 0.0
    cx = zero
    cz = zero
    mud_acc = zero
    for m in range(S):
        theta = W[0, m]
        sig = W[2, m]
        s1 = W[3, m]
        s2 = W[4, m]
        sn = W[5, m]
        cn = W[6, m]
        w = 0.25 * theta * theta
        sig_h = theta * s1
        sig_hh = 2.0 * s1 + 4.0 * w * s2
        hd = 0.5 * L[m] * bd[m]
        mud = mud_acc + 0.5 * L[m] * bd[m]
        mud_acc = mud_acc + L[m] * bd[m]
        ce = L[m] * (sig_hh * hd * hd - sig * mud * mud)
        cp = 2.0 * L[m] * sig_h * hd * mud
        cx = cx + sn * ce + cn * cp
        cz = cz + cn * ce - sn * cp
        F[m] = g2[m] - mass[m] * cx
        F[S + m] = g2[S + m] - mass[m] * cz


@njit
def assemble_planar(Q, My, F, G, L, out):
    """out = Q + My @ T + F @ G (N m): the elastic forces ``Q`` plus the frame moments about y
    ``My`` (suffix sums times L_k) and the frame forces ``F`` [x; z] through the partials."""
    S = L.shape[0]
    zero = Q[0] * 0.0
    acc = zero
    for k in range(S - 1, -1, -1):
        acc = acc + My[k]
        s = zero
        for r in range(k, S):
            s = s + F[r] * G[r, k]
        for r in range(k, S):
            s = s + F[S + r] * G[S + r, k]
        out[k] = (Q[k] + acc * L[k]) + s

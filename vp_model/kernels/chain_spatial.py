"""The spatial chain stage of the kernels: arc kinematics, frame recursion, partial velocities.

Compiled twins of :mod:`vp_model.kinematics` for one state (scalar loops, generic over
float64 / complex128 for the complex step), shared by the static residual
(:mod:`vp_model.kernels.static_spatial`) and the dynamics terms (:mod:`vp_model.kernels.spatial`):

* :func:`series_kinematics` -- C, S, A, B, dS/dw, dA/dw of w = (k L)^2
  (:func:`vp_model.kinematics.series_functions`: Taylor series below |w| < 0.1, closed forms
  above);
* :func:`local_frame` -- p_loc, R_loc, dp_loc/dq and the partial angular velocities of one
  subsegment, Eqs. (9)-(12) (:func:`vp_model.kinematics.local_kinematics`);
* :func:`chain` -- frame positions and orientations, Eqs. (13)-(15), and the partials
  Omega_m = R_{m-1} omega_loc, P_m = R_{m-1} dp_loc (:func:`vp_model.kinematics.chain_kinematics`);
* :func:`generalised_forces` -- Q_k = sum_i (M_i . omega_{i,k} + F_i . v_{i,k}), Eq. (4), by
  suffix sums (:func:`vp_model.kinematics.generalised_forces`);
* :func:`mass_matrix` -- M_wgt = sum_i m_i V_i^T V_i + (R_i^T W_i)^T diag(I_i) (R_i^T W_i) of
  Eq. (57) from the dense partial velocities of
  :func:`vp_model.kinematics.partial_velocity_matrices`.

Coordinates q = x.reshape(S, 2) (beta_m, gamma_m in 1/m), lengths L (m); positions in m,
forces in N, moments in N m, generalised forces in N m^2.

The per-subsegment scalar helpers (here :func:`series_kinematics` and :func:`local_frame`;
likewise in the other spatial stages) are compiled with ``inline="always"`` (numba inlines
them into their callers' frame loops): as separate calls they cost 5-15 % of a
right-hand side or static residual on the prototype (~0.5 us of 6 us).
"""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = ["taylor_sum", "series_kinematics", "local_frame", "chain", "generalised_forces", "mass_matrix"]

#: |w| below which the kinematic series functions use their Taylor series (as vp_model.kinematics)
SERIES_LIMIT = 0.1


@njit(inline="always")
def taylor_sum(w, mat, j):
    """sum_k mat[k, j] w^k: column ``j`` of a Taylor-coefficient matrix (terms, n) at w, summed
    in k order (the series branch of :func:`series_kinematics` and
    :func:`vp_model.kernels.bias_spatial.series_bias`)."""
    X = w * 0.0
    pw = X + 1.0
    for k in range(mat.shape[0]):
        X = X + pw * mat[k, j]
        pw = pw * w
    return X


@njit(inline="always")
def series_kinematics(w, matk):
    """(C, S, A, B, dS/dw, dA/dw) at w = theta^2 (:func:`vp_model.kinematics.series_functions`).

    ``matk`` (terms, 6): the Taylor coefficients of the six functions in w (used for
    |w| < 0.1); closed forms above.  C = cos theta, S = sin theta / theta,
    A = (1 - cos theta) / theta^2, B = (theta - sin theta) / theta^3.
    """
    if abs(w) < SERIES_LIMIT:
        C = taylor_sum(w, matk, 0)
        Sf = taylor_sum(w, matk, 1)
        A = taylor_sum(w, matk, 2)
        B = taylor_sum(w, matk, 3)
        dS = taylor_sum(w, matk, 4)
        dA = taylor_sum(w, matk, 5)
    else:
        th = np.sqrt(w)
        C = np.cos(th)
        sn = np.sin(th)
        Sf = sn / th
        A = (1 - C) / w
        B = (th - sn) / (th * w)
        dS = (C - Sf) / (2 * w)
        dA = (Sf / 2 - A) / w
    return C, Sf, A, B, dS, dA


@njit(inline="always")
def local_frame(b, g, Lm, matk, Rl, dpl, wll):
    """One subsegment's local kinematics, Eqs. (9)-(12) (:func:`vp_model.kinematics.local_kinematics`).

    Curvatures b, g (1/m), length Lm (m).  Fills R_loc ``Rl`` (3, 3), dp_loc/dq ``dpl``
    (2, 3) and the partial angular velocities omega_loc ``wll`` (2, 3) (rows: d/d beta,
    d/d gamma); returns p_loc (3 scalars, m).
    """
    C, Sf, A, B, dS, dA = series_kinematics((b * b + g * g) * Lm * Lm, matk)
    f1 = Lm * Lm * A
    s = Lm * Sf
    f1z = Lm**4 * dA
    sz = Lm**3 * dS
    Rl[0, 0] = 1 - b * b * f1
    Rl[0, 1] = -b * g * f1
    Rl[0, 2] = b * s
    Rl[1, 0] = -b * g * f1
    Rl[1, 1] = 1 - g * g * f1
    Rl[1, 2] = g * s
    Rl[2, 0] = -b * s
    Rl[2, 1] = -g * s
    Rl[2, 2] = C
    dpl[0, 0] = f1 + 2 * b * b * f1z
    dpl[0, 1] = 2 * b * g * f1z
    dpl[0, 2] = 2 * b * sz
    dpl[1, 0] = 2 * b * g * f1z
    dpl[1, 1] = f1 + 2 * g * g * f1z
    dpl[1, 2] = 2 * g * sz
    BL2 = B * Lm * Lm
    AL = A * Lm
    wll[0, 0] = -BL2 * b * g * Lm
    wll[0, 1] = (1 - BL2 * g * g) * Lm
    wll[0, 2] = -AL * g * Lm
    wll[1, 0] = (-1 + BL2 * b * b) * Lm
    wll[1, 1] = BL2 * b * g * Lm
    wll[1, 2] = AL * b * Lm
    return b * f1, g * f1, s


@njit
def chain(x, L, matk, p, Rf, Rp, Om, Pp):
    """The frame recursion of Eqs. (13)-(15) at q = x.reshape(S, 2) (:func:`vp_model.kinematics.chain_kinematics`).

    Fills the frame positions ``p`` (S, 3), orientations ``Rf`` (S, 3, 3), the parents'
    orientations ``Rp`` (S, 3, 3) (R_{m-1}, identity for m = 0) and the partials
    ``Om`` = R_{m-1} omega_loc, ``Pp`` = R_{m-1} dp_loc (S, 2, 3).
    """
    S = L.shape[0]
    dt = p.dtype
    zero = x[0] * 0.0
    Rc = np.empty((3, 3), dtype=dt)
    Rl = np.empty((3, 3), dtype=dt)
    dpl = np.empty((2, 3), dtype=dt)
    wll = np.empty((2, 3), dtype=dt)
    for i in range(3):
        for j in range(3):
            Rc[i, j] = zero + (1.0 if i == j else 0.0)
    pc0 = zero
    pc1 = zero
    pc2 = zero
    for m in range(S):
        for i in range(3):
            for j in range(3):
                Rp[m, i, j] = Rc[i, j]
        pl0, pl1, pl2 = local_frame(x[2 * m], x[2 * m + 1], L[m], matk, Rl, dpl, wll)
        pc0 = pc0 + Rc[0, 0] * pl0 + Rc[0, 1] * pl1 + Rc[0, 2] * pl2
        pc1 = pc1 + Rc[1, 0] * pl0 + Rc[1, 1] * pl1 + Rc[1, 2] * pl2
        pc2 = pc2 + Rc[2, 0] * pl0 + Rc[2, 1] * pl1 + Rc[2, 2] * pl2
        p[m, 0] = pc0
        p[m, 1] = pc1
        p[m, 2] = pc2
        for a in range(2):
            for i in range(3):
                Om[m, a, i] = Rc[i, 0] * wll[a, 0] + Rc[i, 1] * wll[a, 1] + Rc[i, 2] * wll[a, 2]
                Pp[m, a, i] = Rc[i, 0] * dpl[a, 0] + Rc[i, 1] * dpl[a, 1] + Rc[i, 2] * dpl[a, 2]
        for i in range(3):
            r0 = Rc[i, 0]
            r1 = Rc[i, 1]
            r2 = Rc[i, 2]
            for j in range(3):
                Rf[m, i, j] = r0 * Rl[0, j] + r1 * Rl[1, j] + r2 * Rl[2, j]
        for i in range(3):
            for j in range(3):
                Rc[i, j] = Rf[m, i, j]


@njit
def generalised_forces(p, Om, Pp, F, Mt, Q):
    """Q (2 S,) = the generalised forces of frame wrenches, Eq. (4) (:func:`vp_model.kinematics.generalised_forces`).

    ``F``, ``Mt`` (S, 3): forces (N) and moments (N m) at the frame origins (base frame).
    Suffix sums: F_suf,m = sum_{i>=m} F_i, M_m = sum_{i>=m} (M_i + p_i x F_i) - p_m x F_suf,m;
    Q_(m,a) = Omega_(m,a) . M_m + P_(m,a) . F_suf,m (N m^2).
    """
    S = p.shape[0]
    zero = p[0, 0] * 0.0
    fs0 = zero
    fs1 = zero
    fs2 = zero
    ms0 = zero
    ms1 = zero
    ms2 = zero
    for m in range(S - 1, -1, -1):
        F0 = F[m, 0]
        F1 = F[m, 1]
        F2 = F[m, 2]
        fs0 = fs0 + F0
        fs1 = fs1 + F1
        fs2 = fs2 + F2
        ms0 = ms0 + Mt[m, 0] + (p[m, 1] * F2 - p[m, 2] * F1)
        ms1 = ms1 + Mt[m, 1] + (p[m, 2] * F0 - p[m, 0] * F2)
        ms2 = ms2 + Mt[m, 2] + (p[m, 0] * F1 - p[m, 1] * F0)
        mm0 = ms0 - (p[m, 1] * fs2 - p[m, 2] * fs1)
        mm1 = ms1 - (p[m, 2] * fs0 - p[m, 0] * fs2)
        mm2 = ms2 - (p[m, 0] * fs1 - p[m, 1] * fs0)
        for a in range(2):
            Q[2 * m + a] = (
                Om[m, a, 0] * mm0
                + Om[m, a, 1] * mm1
                + Om[m, a, 2] * mm2
                + Pp[m, a, 0] * fs0
                + Pp[m, a, 1] * fs1
                + Pp[m, a, 2] * fs2
            )


@njit
def mass_matrix(p, Rf, Om, Pp, mass, Iloc, M):
    """M (2 S, 2 S) = M_wgt of Eq. (57): sum_i m_i V_i^T V_i + Wl_i^T diag(I_i) Wl_i (kg m^2).

    V_i[:, k] = P_k + Omega_k x (p_i - p_m(k)) and Wl_i[:, k] = R_i^T Omega_k for m(k) <= i
    (:func:`vp_model.kinematics.partial_velocity_matrices`; body-frame angular partials);
    ``mass`` (S,) kg, ``Iloc`` (S, 3) principal inertias (kg m^2).  ``M`` is overwritten
    (upper triangle accumulated, then mirrored).
    """
    S = p.shape[0]
    n = 2 * S
    dt = M.dtype
    Vi = np.empty((3, n), dtype=dt)
    Wi = np.empty((3, n), dtype=dt)
    for k in range(n):
        for l in range(n):
            M[k, l] = 0.0
    for i in range(S):
        nk = 2 * (i + 1)
        for k in range(nk):
            m = k // 2
            a = k % 2
            d0 = p[i, 0] - p[m, 0]
            d1 = p[i, 1] - p[m, 1]
            d2 = p[i, 2] - p[m, 2]
            o0 = Om[m, a, 0]
            o1 = Om[m, a, 1]
            o2 = Om[m, a, 2]
            Vi[0, k] = Pp[m, a, 0] + o1 * d2 - o2 * d1
            Vi[1, k] = Pp[m, a, 1] + o2 * d0 - o0 * d2
            Vi[2, k] = Pp[m, a, 2] + o0 * d1 - o1 * d0
            for ax in range(3):
                Wi[ax, k] = Rf[i, 0, ax] * o0 + Rf[i, 1, ax] * o1 + Rf[i, 2, ax] * o2
        mi = mass[i]
        I0 = Iloc[i, 0]
        I1 = Iloc[i, 1]
        I2 = Iloc[i, 2]
        for k in range(nk):
            for l in range(k, nk):
                M[k, l] += (
                    mi * (Vi[0, k] * Vi[0, l] + Vi[1, k] * Vi[1, l] + Vi[2, k] * Vi[2, l])
                    + I0 * Wi[0, k] * Wi[0, l]
                    + I1 * Wi[1, k] * Wi[1, l]
                    + I2 * Wi[2, k] * Wi[2, l]
                )
    for k in range(n):
        for l in range(k + 1, n):
            M[l, k] = M[k, l]

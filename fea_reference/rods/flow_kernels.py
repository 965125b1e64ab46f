"""Compiled span flows of the shooting paths, with their tangents (forward-mode derivatives).

The numba twins of :meth:`.PlanarShooting._integrate` (fixed-step RK4 of the planar
Kirchhoff equations in the tangent angle) and of :meth:`.SpatialShooting._integrate`
(RKMK4, the Lie-group RK4 with ``expm_so3`` a Taylor series in |psi|^2), with the same
operations in the same order on real numbers, every span of every backbone in one call
(the numpy twins spend their time in about 400 small array operations per residual).

Beside the end state each kernel carries D tangent directions through the same steps (the
linearised RK4 / RKMK4: exactly the derivative of the discrete flow, as a complex step
through it would give): :mod:`.flow_jacobian` asks for the span inputs theta, n_x, n_z, m,
h (planar, D = 5) and psi, n, m, h (spatial, D = 10).  D = 0: the end states only.  Tested
against the numpy twins (and their complex steps) in ``tests/test_rods_fast.py``.

Importing this module imports numba (:func:`vp_model.kernels.jit.njit`, cached on disk).
"""

from __future__ import annotations

import numpy as np

from vp_model.kernels.jit import njit

__all__ = ["expm_batch", "planar_tangent_flow"]


@njit
def _prhs(y, e, wx, wz, f):
    """Planar right-hand side of the 10 states y into f."""
    s, c = np.sin(y[2]), np.cos(y[2])
    f[0], f[1], f[2], f[3], f[4] = s, c, y[5] / e, -wx, -wz
    f[5] = y[4] * s - y[3] * c
    f[6], f[7], f[8], f[9] = y[5] * y[5] / (2 * e), -(wx * y[0] + wz * y[1]), y[0], y[1]
    return s, c


@njit
def _prhs_t(y, dy, s, c, e, df):
    """Tangents (D, 6) of the planar right-hand side (quadratures not carried)."""
    for d in range(dy.shape[0]):
        df[d, 0] = c * dy[d, 2]
        df[d, 1] = -s * dy[d, 2]
        df[d, 2] = dy[d, 5] / e
        df[d, 3] = 0.0
        df[d, 4] = 0.0
        df[d, 5] = dy[d, 4] * s + y[4] * c * dy[d, 2] - (dy[d, 3] * c - y[3] * s * dy[d, 2])


@njit
def planar_tangent_flow(y0, h, dy0, dh, ei, wx, wz, steps, trace):
    """RK4 over ``steps`` steps of length ``h`` (B, nd, nb) from ``y0`` (10, B, nd, nb):
    x, z, theta, n_x, n_z, m and the quadratures (bending energy, gravity potential, int x,
    int z ds).  ``dy0`` (B, nd, nb, D, 6) and ``dh`` (B, nd, nb, D): input tangents.
    Returns (end states (10, B, nd, nb), end tangents (B, nd, nb, D, 6)); ``trace``
    (B, nd, steps + 1, nb, 2) receives the positions at every step unless it is empty."""
    _, nbat, nd, nb = y0.shape
    D = dy0.shape[3]
    out = np.empty_like(y0)
    dout = np.empty_like(dy0)
    rec = trace.shape[0] > 0
    y, yi = np.empty(10), np.empty(10)
    K = np.empty((4, 10))
    dy, dyi = np.empty((D, 6)), np.empty((D, 6))
    dK = np.empty((4, D, 6))
    st_c = (0.0, 0.5, 0.5, 1.0)
    for b in range(nbat):
        for k in range(nd):
            for j in range(nb):
                for i in range(10):
                    y[i] = y0[i, b, k, j]
                for d in range(D):
                    for i in range(6):
                        dy[d, i] = dy0[b, k, j, d, i]
                hh = h[b, k, j]
                e, gx, gz = ei[j], wx[j], wz[j]
                if rec:
                    trace[b, k, 0, j, 0], trace[b, k, 0, j, 1] = y[0], y[1]
                for st in range(steps):
                    for s in range(4):
                        if s == 0:
                            for i in range(10):
                                yi[i] = y[i]
                            for d in range(D):
                                for i in range(6):
                                    dyi[d, i] = dy[d, i]
                        else:
                            a = st_c[s] * hh
                            for i in range(10):
                                yi[i] = y[i] + a * K[s - 1, i]
                            for d in range(D):
                                da = st_c[s] * dh[b, k, j, d]
                                for i in range(6):
                                    dyi[d, i] = dy[d, i] + da * K[s - 1, i] + a * dK[s - 1, d, i]
                        sn, cs = _prhs(yi, e, gx, gz, K[s])
                        _prhs_t(yi, dyi, sn, cs, e, dK[s])
                    c6 = hh / 6.0
                    for d in range(D):
                        dc6 = dh[b, k, j, d] / 6.0
                        for i in range(6):
                            sk = K[0, i] + 2 * K[1, i] + 2 * K[2, i] + K[3, i]
                            dsk = dK[0, d, i] + 2 * dK[1, d, i] + 2 * dK[2, d, i] + dK[3, d, i]
                            dy[d, i] = dy[d, i] + dc6 * sk + c6 * dsk
                    for i in range(10):
                        y[i] = y[i] + c6 * (K[0, i] + 2 * K[1, i] + 2 * K[2, i] + K[3, i])
                    if rec:
                        trace[b, k, st + 1, j, 0], trace[b, k, st + 1, j, 1] = y[0], y[1]
                for i in range(10):
                    out[i, b, k, j] = y[i]
                for d in range(D):
                    for i in range(6):
                        dout[b, k, j, d, i] = dy[d, i]
    return out, dout


@njit
def _series_d(c, t2):
    """The series sum c_i t2^i and its derivative in t2 (Horner)."""
    out, dout = c[c.size - 1] + 0 * t2, 0 * t2
    for i in range(c.size - 2, -1, -1):
        dout = dout * t2 + out
        out = out * t2 + c[i]
    return out, dout


@njit
def _expm(p, ca, cb, E):
    """E (3, 3) = exp([psi]x), as :func:`.shooting_spatial.expm_so3`; returns the series
    values and derivatives (A, A', B, B') for :func:`_expm_t`."""
    t2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
    A, dA = _series_d(ca, t2)
    Bc, dB = _series_d(cb, t2)
    d = 1 - Bc * t2
    for i in range(3):
        for j in range(3):
            E[i, j] = (d if i == j else 0.0 * d) + Bc * p[i] * p[j]
    E[0, 1] -= A * p[2]
    E[0, 2] += A * p[1]
    E[1, 0] += A * p[2]
    E[1, 2] -= A * p[0]
    E[2, 0] -= A * p[1]
    E[2, 1] += A * p[0]
    return t2, A, dA, Bc, dB


@njit
def _expm_t(p, dp, t2, A, dA, Bc, dB, dE):
    """Tangents dE (D, 3, 3) of exp([psi]x) along dp (D, 3)."""
    for d in range(dp.shape[0]):
        dt2 = 2 * (p[0] * dp[d, 0] + p[1] * dp[d, 1] + p[2] * dp[d, 2])
        a, bb = dA * dt2, dB * dt2
        dd = -(bb * t2 + Bc * dt2)
        for i in range(3):
            for j in range(3):
                dE[d, i, j] = (dd if i == j else 0.0) + bb * p[i] * p[j] + Bc * (dp[d, i] * p[j] + p[i] * dp[d, j])
        dE[d, 0, 1] -= a * p[2] + A * dp[d, 2]
        dE[d, 0, 2] += a * p[1] + A * dp[d, 1]
        dE[d, 1, 0] += a * p[2] + A * dp[d, 2]
        dE[d, 1, 2] -= a * p[0] + A * dp[d, 0]
        dE[d, 2, 0] -= a * p[1] + A * dp[d, 1]
        dE[d, 2, 1] += a * p[0] + A * dp[d, 0]


@njit
def expm_batch(psi, ca, cb):
    """exp([psi]x) (m, 3, 3) of rotation vectors psi (m, 3) (complex: the lanes of a
    complex step), as :func:`.shooting_spatial.expm_so3`."""
    out = np.empty((psi.shape[0], 3, 3), dtype=psi.dtype)
    E = np.empty((3, 3), dtype=psi.dtype)
    for i in range(psi.shape[0]):
        t2 = psi[i, 0] * psi[i, 0] + psi[i, 1] * psi[i, 1] + psi[i, 2] * psi[i, 2]
        A, _ = _series_d(ca, t2)
        Bc, _ = _series_d(cb, t2)
        d = 1 - Bc * t2
        for r in range(3):
            for c in range(3):
                E[r, c] = (d if r == c else 0.0 * d) + Bc * psi[i, r] * psi[i, c]
        E[0, 1] -= A * psi[i, 2]
        E[0, 2] += A * psi[i, 1]
        E[1, 0] += A * psi[i, 2]
        E[1, 2] -= A * psi[i, 0]
        E[2, 0] -= A * psi[i, 1]
        E[2, 1] += A * psi[i, 0]
        for r in range(3):
            for c in range(3):
                out[i, r, c] = E[r, c]
    return out

"""Compiled RKMK4 span flow of the spatial shooting path, with D tangent directions.

The numba twin of :meth:`.SpatialShooting._integrate` / ``_step`` (stages on the Lie algebra,
R_i = R exp([psi_i]x), k_i = h dexp^-1_{psi_i}(u_i), dexp^-1(psi, u) = u - psi x u / 2 +
psi x (psi x u) / 12), the same operations in the same order on real numbers, and the
linearisation of every operation along D input tangents (forward mode: the derivative of
the discrete flow itself).  See :mod:`.flow_kernels` for the planar twin and the series
exponential.
"""

from __future__ import annotations

import numpy as np

from vp_model.kernels.jit import njit

from .flow_kernels import _expm, _expm_t

__all__ = ["spatial_tangent_flow"]


@njit
def _mat(R, E, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = R[i, 0] * E[0, j] + R[i, 1] * E[1, j] + R[i, 2] * E[2, j]


@njit
def _mat_t(R, dR, E, dE, dout):
    """d(R E) = dR E + R dE for D tangents."""
    for d in range(dR.shape[0]):
        for i in range(3):
            for j in range(3):
                dout[d, i, j] = (dR[d, i, 0] * E[0, j] + dR[d, i, 1] * E[1, j] + dR[d, i, 2] * E[2, j]) + (
                    R[i, 0] * dE[d, 0, j] + R[i, 1] * dE[d, 1, j] + R[i, 2] * dE[d, 2, j]
                )


@njit
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit
def _cross_t(a, da, b, db, out):
    """d(a x b) = da x b + a x db (D, 3)."""
    for d in range(da.shape[0]):
        out[d, 0] = (da[d, 1] * b[2] - da[d, 2] * b[1]) + (a[1] * db[d, 2] - a[2] * db[d, 1])
        out[d, 1] = (da[d, 2] * b[0] - da[d, 0] * b[2]) + (a[2] * db[d, 0] - a[0] * db[d, 2])
        out[d, 2] = (da[d, 0] * b[1] - da[d, 1] * b[0]) + (a[0] * db[d, 1] - a[1] * db[d, 0])


@njit
def spatial_tangent_flow(p0, R0, n0, m0, h, dR0, dn0, dm0, dh, kinv, w, steps, ca, cb, active, trace):
    """RKMK4 over ``steps`` steps of length ``h`` (B, nd, nb) from p, R, n, m ((B, nd, nb, 3),
    (B, nd, nb, 3, 3)); input tangents dR0 (B, nd, nb, D, 3, 3), dn0, dm0 (B, nd, nb, D, 3),
    dh (B, nd, nb, D) (p enters as a translation: its tangent starts at 0).  Returns
    (p, R, n, m, bending energy, gravity potential, int p ds, dp, dR, dn, dm) at the span ends;
    ``trace`` (B, nd, steps + 1, nb, 3) receives the positions unless it is empty.  Spans not
    ``active`` (nd, nb: a rod's spans beyond its end disk, read by no residual) keep their
    start state."""
    nbat, nd, nb, _ = p0.shape
    D = dh.shape[3]
    P, Rout, N, M = np.empty_like(p0), np.empty_like(R0), np.empty_like(n0), np.empty_like(m0)
    EB, VG, IP = np.empty((nbat, nd, nb)), np.empty((nbat, nd, nb)), np.empty_like(p0)
    dP, dRo, dN, dM = np.empty_like(dn0), np.empty_like(dR0), np.empty_like(dn0), np.empty_like(dm0)
    rec = trace.shape[0] > 0
    R, Ri, E = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    dR, dRi, dE = np.empty((D, 3, 3)), np.empty((D, 3, 3)), np.empty((D, 3, 3))
    p, n, m, ip = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    dp, dn, dm = np.empty((D, 3)), np.empty((D, 3)), np.empty((D, 3))
    v3 = np.empty((10, 3))  # stage vectors
    pi, ni, mi, psi, mb = v3[0], v3[1], v3[2], v3[3], v3[4]
    u, d3, cr, x, yv = v3[5], v3[6], v3[7], v3[8], v3[9]
    t3 = np.empty((10, D, 3))  # their tangents
    dpi, dni, dmi, dpsi, dmb = t3[0], t3[1], t3[2], t3[3], t3[4]
    du, dd3, dcr, dx, dyv = t3[5], t3[6], t3[7], t3[8], t3[9]
    ks, dks = np.empty((4, 14)), np.empty((4, D, 12))  # h times: dp, u, dn, dm (, de, dv)
    kip = np.empty((4, 3))
    inc, dinc = np.empty(14), np.empty((D, 12))
    wts = (1 / 6, 1 / 3, 1 / 3, 1 / 6)
    for b in range(nbat):
        for k in range(nd):
            for j in range(nb):
                for i in range(3):
                    p[i], n[i], m[i], ip[i] = p0[b, k, j, i], n0[b, k, j, i], m0[b, k, j, i], 0.0
                    for c in range(3):
                        R[i, c] = R0[b, k, j, i, c]
                    for d in range(D):
                        dp[d, i], dn[d, i], dm[d, i] = 0.0, dn0[b, k, j, d, i], dm0[b, k, j, d, i]
                        for c in range(3):
                            dR[d, i, c] = dR0[b, k, j, d, i, c]
                eb, vg = 0.0, 0.0
                hh = h[b, k, j]
                if rec:
                    for i in range(3):
                        trace[b, k, 0, j, i] = p[i]
                for st in range(steps if active[k, j] else 0):
                    for s in range(4):
                        if s == 0:
                            for i in range(3):
                                pi[i], ni[i], mi[i] = p[i], n[i], m[i]
                                for c in range(3):
                                    Ri[i, c] = R[i, c]
                                for d in range(D):
                                    dpi[d, i], dni[d, i], dmi[d, i] = dp[d, i], dn[d, i], dm[d, i]
                                    for c in range(3):
                                        dRi[d, i, c] = dR[d, i, c]
                        else:
                            cc = 0.5 if s < 3 else 1.0
                            for i in range(3):
                                psi[i] = cc * ks[s - 1, 3 + i]
                                pi[i] = p[i] + cc * ks[s - 1, i]
                                ni[i] = n[i] + cc * ks[s - 1, 6 + i]
                                mi[i] = m[i] + cc * ks[s - 1, 9 + i]
                                for d in range(D):
                                    dpsi[d, i] = cc * dks[s - 1, d, 3 + i]
                                    dpi[d, i] = dp[d, i] + cc * dks[s - 1, d, i]
                                    dni[d, i] = dn[d, i] + cc * dks[s - 1, d, 6 + i]
                                    dmi[d, i] = dm[d, i] + cc * dks[s - 1, d, 9 + i]
                            t2, A, dA, Bc, dB = _expm(psi, ca, cb, E)
                            _expm_t(psi, dpsi, t2, A, dA, Bc, dB, dE)
                            _mat(R, E, Ri)
                            _mat_t(R, dR, E, dE, dRi)
                        for i in range(3):
                            d3[i] = Ri[i, 2]
                            mb[i] = Ri[0, i] * mi[0] + Ri[1, i] * mi[1] + Ri[2, i] * mi[2]
                            u[i] = kinv[j, i] * mb[i]
                            for d in range(D):
                                dd3[d, i] = dRi[d, i, 2]
                                dmb[d, i] = (dRi[d, 0, i] * mi[0] + dRi[d, 1, i] * mi[1] + dRi[d, 2, i] * mi[2]) + (
                                    Ri[0, i] * dmi[d, 0] + Ri[1, i] * dmi[d, 1] + Ri[2, i] * dmi[d, 2]
                                )
                                du[d, i] = kinv[j, i] * dmb[d, i]
                        de = 0.5 * (u[0] * mb[0] + u[1] * mb[1] + u[2] * mb[2])
                        dv = -(w[j, 0] * pi[0] + w[j, 1] * pi[1] + w[j, 2] * pi[2])
                        _cross(d3, ni, cr)
                        _cross_t(d3, dd3, ni, dni, dcr)
                        if s > 0:
                            _cross(psi, u, x)
                            _cross_t(psi, dpsi, u, du, dx)
                            _cross(psi, x, yv)
                            _cross_t(psi, dpsi, x, dx, dyv)
                            for i in range(3):
                                u[i] = u[i] - 0.5 * x[i] + yv[i] / 12.0
                                for d in range(D):
                                    du[d, i] = du[d, i] - 0.5 * dx[d, i] + dyv[d, i] / 12.0
                        for i in range(3):
                            ks[s, i], ks[s, 3 + i] = hh * d3[i], hh * u[i]
                            ks[s, 6 + i], ks[s, 9 + i] = hh * (-w[j, i]), hh * (-cr[i])
                            kip[s, i] = hh * pi[i]
                            for d in range(D):
                                g = dh[b, k, j, d]
                                dks[s, d, i] = g * d3[i] + hh * dd3[d, i]
                                dks[s, d, 3 + i] = g * u[i] + hh * du[d, i]
                                dks[s, d, 6 + i] = g * (-w[j, i])
                                dks[s, d, 9 + i] = g * (-cr[i]) + hh * (-dcr[d, i])
                        ks[s, 12], ks[s, 13] = hh * de, hh * dv
                    for i in range(14):
                        acc = 0.0
                        for s in range(4):
                            acc = acc + wts[s] * ks[s, i]
                        inc[i] = acc
                    for d in range(D):
                        for i in range(12):
                            acc = 0.0
                            for s in range(4):
                                acc = acc + wts[s] * dks[s, d, i]
                            dinc[d, i] = acc
                    for i in range(3):
                        acc = 0.0
                        for s in range(4):
                            acc = acc + wts[s] * kip[s, i]
                        ip[i] = ip[i] + acc
                        p[i], n[i], m[i] = p[i] + inc[i], n[i] + inc[6 + i], m[i] + inc[9 + i]
                        psi[i] = inc[3 + i]
                        for d in range(D):
                            dp[d, i] = dp[d, i] + dinc[d, i]
                            dn[d, i] = dn[d, i] + dinc[d, 6 + i]
                            dm[d, i] = dm[d, i] + dinc[d, 9 + i]
                            dpsi[d, i] = dinc[d, 3 + i]
                    t2, A, dA, Bc, dB = _expm(psi, ca, cb, E)
                    _expm_t(psi, dpsi, t2, A, dA, Bc, dB, dE)
                    _mat(R, E, Ri)
                    _mat_t(R, dR, E, dE, dRi)
                    for i in range(3):
                        for c in range(3):
                            R[i, c] = Ri[i, c]
                            for d in range(D):
                                dR[d, i, c] = dRi[d, i, c]
                    eb, vg = eb + inc[12], vg + inc[13]
                    if rec:
                        for i in range(3):
                            trace[b, k, st + 1, j, i] = p[i]
                if rec and not active[k, j]:
                    for st in range(steps):
                        for i in range(3):
                            trace[b, k, st + 1, j, i] = p[i]
                for i in range(3):
                    P[b, k, j, i], N[b, k, j, i], M[b, k, j, i], IP[b, k, j, i] = p[i], n[i], m[i], ip[i]
                    for c in range(3):
                        Rout[b, k, j, i, c] = R[i, c]
                    for d in range(D):
                        dP[b, k, j, d, i], dN[b, k, j, d, i], dM[b, k, j, d, i] = dp[d, i], dn[d, i], dm[d, i]
                        for c in range(3):
                            dRo[b, k, j, d, i, c] = dR[d, i, c]
                EB[b, k, j], VG[b, k, j] = eb, vg
    return P, Rout, N, M, EB, VG, IP, dP, dRo, dN, dM

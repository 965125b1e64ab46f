"""Compiled algebra of the spatial shooting residual, on complex lanes.

The numba twin of the jump / hole / balance algebra of :meth:`.SpatialShooting.__call__`
after the span flow (:func:`lane_algebra`; the start states, the linearised flow and the
friction forces stay numpy, :mod:`.spatial_lanes`):

* per disk k and rod reaching it the rod end minus the hole point q = p_c + R_c x_h (3 rows),
  where the slope is held the rod tangent in the disk frame, (d3^T R_c)_{1,2} L_0 (2 rows);
* the force and couple of the disk on the rod, F = f1 d1 + f2 d2 (+ the tied hole's
  configurational force (|m+_b|^2 - |m-_b|^2) / (2 EI) d3, + Coulomb friction
  phi d3 with phi = mu |f_n| tanh(d_c / eps) from :mod:`.friction`), C = c1 d1 + c2 d2 (tied), the end disk's
  clamp n-, m-;
* the continuity of every rod's start state after the jump n+ = n- - F, m+ = m- - C, the
  rotation mismatch vee((Ra^T Rb - Rb^T Ra) / 2) (12 rows);
* the core's continuity across the disk, n+ = n- - G, m+ = m- - M with the disk's resultant
  G = -sum F + m_d g, M = sum ((q - p_c) x (-F) - C), and the free end (6 rows).

Each lane is a complex unknown vector (a coloured complex step of :mod:`.flow_jacobian`), so
the imaginary parts are the Jacobian's columns; the same operations as the numpy code on the
same numbers, in loops instead of ~300 small array operations per call.  A lane steps only a
few unknowns (one colour: ~7 of ~600), so with ``skip`` every item (rod at a disk), rod jump
and disk balance whose inputs carry no imaginary part in that lane takes the real point's
values, computed once (its rows' imaginary parts are exactly zero either way).  Held to the
numpy twin, with and without ``skip``, in ``tests/test_rods_spatial_algebra.py``.  One
kernel, for its compile time (a cold first spatial solve compiles it).  Importing this module
imports numba.
"""

from __future__ import annotations

import numpy as np

from vp_model.kernels.jit import njit

__all__ = ["lane_algebra"]


@njit
def _vee(Ra, Rb, out):
    """out = vee((Ra^T Rb - Rb^T Ra) / 2) (:func:`.shooting_spatial._vee_mismatch`), Ra, Rb (3, 3)."""
    for a in range(3):
        i, k = (2, 1) if a == 0 else ((0, 2) if a == 1 else (1, 0))
        d_ik = Ra[0, i] * Rb[0, k] + Ra[1, i] * Rb[1, k] + Ra[2, i] * Rb[2, k]
        d_ki = Ra[0, k] * Rb[0, i] + Ra[1, k] * Rb[1, i] + Ra[2, k] * Rb[2, i]
        out[a] = 0.5 * (d_ik - d_ki)


@njit
def _flags(X, S, h, b, force, couple, ell, holes, term, tied, mu, span, item):
    """Which spans (nd, nb) and disk items (nd, nr) of lane b carry an imaginary part: a span
    through its start state or length, an item through its two spans, its contact force and
    couple, and with friction the lengths of the rod's later spans (d_c)."""
    nd, nb = span.shape
    for k in range(nd):
        for j in range(nb):
            f = h[b, k, j].imag != 0.0
            for c in range(12):
                f = f or S[b, k, j, c].imag != 0.0
            span[k, j] = f
    for r in range(nb - 1):
        later = False  # a span length beyond disk k carries one (friction's d_c)
        for k in range(nd - 1, -1, -1):
            f = span[k, 0] or span[k, 1 + r]
            if holes[k, r]:
                for c in range(2):
                    f = f or X[b, force[r, k, c]].imag != 0.0 or (tied and X[b, couple[r, k, c]].imag != 0.0)
                f = f or (mu != 0.0 and later)
            item[k, r] = f
            if k < term[r]:
                later = later or X[b, ell[r, k]].imag != 0.0


@njit
def lane_algebra(X, S, h, Rs, P, R, N, M, phi, idx, masks, rows, geo, scal, out, base, skip):
    """Residual rows ``out`` (B, n) of the lanes from their starts S, h, start rotations Rs, span
    end states P, R, N, M and (``mu`` > 0) axial friction forces phi (B, nd, nr) at the holes.

        idx: (force (nr, nd, 2), couple (nr, nd, 2), ell (nr, nd)) unknown indices; masks (nd, nr)
        holes, ends, slope held, rod start unknown; rows: first residual row of each block (pos,
        slope, rod jump (nd, nr), core jump (nd,), -1 where absent; free end); geo: hole
        (nr, 3), rod EI (nr,), disk masses (nd,), gravity (3,), end disk (nr,);
        scal: (L0, force scale, moment scale, tied, mu).  ``base`` (F, C, q (nd, nr, 3), core
        n+ and m+ (nd, 3), rows (n,)): with ``skip`` the real point's values (the lanes' real
        parts), taken for every item, jump and disk whose inputs carry no imaginary part in a lane
        (only its rows then differ from the real point's); without, filled from the last lane."""
    force, couple, ell = idx
    holes, ends, held, su = masks
    row_pos, row_slope, row_jr, row_jc, row_fin = rows
    hole, rod_ei, wd, g, term = geo
    L0, fs, ms, tied, mu = scal
    Fb, Cb, qb, vb, mb, ob = base
    B, nd, nb = P.shape[0], P.shape[1], P.shape[2]
    nr = nb - 1
    F = np.zeros((nd, nr, 3), dtype=np.complex128)
    C = np.zeros((nd, nr, 3), dtype=np.complex128)
    q = np.zeros((nd, nr, 3), dtype=np.complex128)
    span, item = np.ones((nd, nb), dtype=np.bool_), np.ones((nd, nr), dtype=np.bool_)
    v, mp, w3 = np.empty(3, np.complex128), np.empty(3, np.complex128), np.empty(3, np.complex128)
    wts = np.array([1.0, 1.0, 1.0, L0, L0, L0, fs, fs, fs, ms, ms, ms])
    for b in range(B):
        if skip:
            _flags(X, S, h, b, force, couple, ell, holes, term, tied, mu, span, item)
        for k in range(nd):
            Rc = R[b, k, 0]
            for r in range(nr):
                j = 1 + r
                if not item[k, r]:  # the real point's item and rows
                    for i in range(3):
                        F[k, r, i], C[k, r, i], q[k, r, i] = Fb[k, r, i], Cb[k, r, i], qb[k, r, i]
                    if row_pos[k, r] >= 0:
                        for i in range(3):
                            out[b, row_pos[k, r] + i] = ob[row_pos[k, r] + i]
                    if held[k, r]:
                        for a in range(2):
                            out[b, row_slope[k, r] + a] = ob[row_slope[k, r] + a]
                    continue
                d3, mr = R[b, k, j, :, 2], M[b, k, j]
                for i in range(3):
                    q[k, r, i] = P[b, k, 0, i] + (Rc[i, 0] * hole[r, 0] + Rc[i, 1] * hole[r, 1] + Rc[i, 2] * hole[r, 2])
                    F[k, r, i], C[k, r, i] = 0.0, 0.0
                if row_pos[k, r] >= 0:
                    for i in range(3):
                        out[b, row_pos[k, r] + i] = P[b, k, j, i] - q[k, r, i]
                if held[k, r]:
                    for a in range(2):
                        out[b, row_slope[k, r] + a] = (d3[0] * Rc[0, a] + d3[1] * Rc[1, a] + d3[2] * Rc[2, a]) * L0
                if ends[k, r]:
                    for i in range(3):
                        F[k, r, i], C[k, r, i] = N[b, k, j, i], mr[i]
                elif holes[k, r]:
                    f1, f2 = X[b, force[r, k, 0]], X[b, force[r, k, 1]]
                    for i in range(3):
                        F[k, r, i] = f1 * R[b, k, j, i, 0] + f2 * R[b, k, j, i, 1]
                    if tied:
                        c1, c2 = X[b, couple[r, k, 0]], X[b, couple[r, k, 1]]
                        for i in range(3):
                            C[k, r, i] = c1 * R[b, k, j, i, 0] + c2 * R[b, k, j, i, 1]
                            mp[i] = mr[i] - C[k, r, i]
                        a3 = mp[0] * d3[0] + mp[1] * d3[1] + mp[2] * d3[2]
                        b3 = mr[0] * d3[0] + mr[1] * d3[1] + mr[2] * d3[2]
                        aa = mp[0] * mp[0] + mp[1] * mp[1] + mp[2] * mp[2]
                        bb = mr[0] * mr[0] + mr[1] * mr[1] + mr[2] * mr[2]
                        ft = ((aa - a3 * a3) - (bb - b3 * b3)) / (2 * rod_ei[r])
                        for i in range(3):
                            F[k, r, i] = F[k, r, i] + ft * d3[i]
                    if mu != 0.0:
                        for i in range(3):
                            F[k, r, i] = F[k, r, i] + phi[b, k, r] * d3[i]
        for k in range(nd - 1):  # rod continuity into span k + 1
            for r in range(nr):
                row = row_jr[k + 1, r]
                if not su[k + 1, r]:
                    continue
                j = 1 + r
                if not (item[k, r] or span[k + 1, j]):
                    for i in range(12):
                        out[b, row + i] = ob[row + i]
                    continue
                _vee(R[b, k, j], Rs[b, k + 1, j], w3)
                for i in range(3):
                    out[b, row + i] = (S[b, k + 1, j, i] - P[b, k, j, i]) * wts[i]
                    out[b, row + 3 + i] = w3[i] * wts[3 + i]
                    out[b, row + 6 + i] = (S[b, k + 1, j, 6 + i] - (N[b, k, j, i] - F[k, r, i])) * wts[6 + i]
                    out[b, row + 9 + i] = (S[b, k + 1, j, 9 + i] - (M[b, k, j, i] - C[k, r, i])) * wts[9 + i]
        for k in range(nd):  # the core across disk k: its resultant G, M
            disk = span[k, 0]
            for r in range(nr):
                disk = disk or item[k, r]
            if not disk:
                for i in range(3):
                    v[i], mp[i] = vb[k, i], mb[k, i]
            else:
                for i in range(3):
                    acc = 0.0 + 0.0j
                    for r in range(nr):
                        acc = acc + F[k, r, i]
                    v[i] = N[b, k, 0, i] - (-acc + wd[k] * g[i])
                    mp[i] = 0.0
                for r in range(nr):
                    a0, a1, a2 = (q[k, r, 0] - P[b, k, 0, 0], q[k, r, 1] - P[b, k, 0, 1], q[k, r, 2] - P[b, k, 0, 2])
                    f0, f1_, f2_ = -F[k, r, 0], -F[k, r, 1], -F[k, r, 2]
                    mp[0] = mp[0] + ((a1 * f2_ - a2 * f1_) - C[k, r, 0])
                    mp[1] = mp[1] + ((a2 * f0 - a0 * f2_) - C[k, r, 1])
                    mp[2] = mp[2] + ((a0 * f1_ - a1 * f0) - C[k, r, 2])
                for i in range(3):
                    mp[i] = M[b, k, 0, i] - mp[i]
            if not skip:
                for i in range(3):
                    vb[k, i], mb[k, i] = v[i], mp[i]
            if k == nd - 1:
                for i in range(3):
                    out[b, row_fin + i] = v[i] * fs
                    out[b, row_fin + 3 + i] = mp[i] * ms
                continue
            row = row_jc[k + 1]
            if not (disk or span[k + 1, 0]):
                for i in range(12):
                    out[b, row + i] = ob[row + i]
                continue
            _vee(R[b, k, 0], Rs[b, k + 1, 0], w3)
            for i in range(3):
                out[b, row + i] = (S[b, k + 1, 0, i] - P[b, k, 0, i]) * wts[i]
                out[b, row + 3 + i] = w3[i] * wts[3 + i]
                out[b, row + 6 + i] = (S[b, k + 1, 0, 6 + i] - v[i]) * wts[6 + i]
                out[b, row + 9 + i] = (S[b, k + 1, 0, 9 + i] - mp[i]) * wts[9 + i]
        if not skip:
            for k in range(nd):
                for r in range(nr):
                    for i in range(3):
                        Fb[k, r, i], Cb[k, r, i], qb[k, r, i] = F[k, r, i], C[k, r, i], q[k, r, i]
            for i in range(out.shape[1]):
                ob[i] = out[b, i]

"""The core's own spatial dynamic terms for the coupled contact's monolithic step (numba).

:class:`vp_model.coupled.newmark_spatial.SpatialMonolithicNewmark` needs, of Eqs. (53)-(57),
only the core's own terms (the rods act through the coupled residual): out of the plane, with
the core's twist rate tau when ``torsion`` (:mod:`vp_model.twist_kinematics`),

    M_wgt = sum_i m_i V_i^T V_i + W_i^T I_i W_i,                         (Eq. (57))
    V_wgt = -L E_c J_c q (twist: -L G_c J_c tau) + sum_i V_i^T (m_i g - m_i a_i)
            + W_i^T (-I_i alpha_i - omega_i x I_i omega_i)                 (Eqs. (55)-(57))

(I_i = R_i diag(I_loc,i) R_i^T, Eq. (22)).  :func:`spatial_core_terms` forms them on one real
state from the coupled kernel's arc stages (:mod:`vp_model.kernels.coupled_spatial_stages`:
the arcs' locals of :func:`~vp_model.kernels.twist_arc.arc_local` and the frame recursion,
Eqs. (13)-(15)); the bias accelerations a_i, alpha_i of Eq. (54) by the recursion

    omega_a = omega_{a-1} + R_{a-1} w_a,    alpha_a = alpha_{a-1} + omega_{a-1} x R_{a-1} w_a + R_{a-1} w-dot_a
    v_a = v_{a-1} + omega_{a-1} x r_a + R_{a-1} u_a
    a_a = a_{a-1} + alpha_{a-1} x r_a + omega_{a-1} x (omega_{a-1} x r_a)
          + 2 omega_{a-1} x R_{a-1} u_a + R_{a-1} u-dot_a

(r_a = R_{a-1} p_loc,a; w_a, u_a the arc's local angular and linear rates from its own partials,
w-dot_a, u-dot_a their rates at q-ddot = 0: the local partials' directional derivative along the
arc's own q-dot, by one complex-step evaluation of every arc's locals), and the generalised
forces by the suffix sums of Eq. (4).  Numpy twin: :meth:`vp_model.dynamics.system.VPDynamics._terms_general`
with zero tensions plus :meth:`vp_model.coupled.dynamics.CoupledDynamics.lumped_rods_removed`
(the tests hold them together at round-off).

:func:`spatial_core_jacobian`: the iteration matrix's pieces, d V/d q and (d M/d q_k) a by
central differences of the terms (step 1e-6 (1 + |q_k|)), d V/d q-dot by the polarisation of
V's quadratic dependence on q-dot (central differences exact for a quadratic, any step).  Units: SI.
"""

from __future__ import annotations

import numpy as np

from ..newton import COMPLEX_STEP
from .coupled_spatial_stages import arc_locals, chain_run, suffix_forces
from .jit import njit
from .twist_arc import SERIES, SERIES_LIMIT

__all__ = ["SpatialCoreTerms", "spatial_core_terms", "spatial_core_jacobian"]


@njit(error_model="numpy")
def spatial_core_terms(q, qd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, with_mass, M, V):
    """M (n, n) <- M_wgt (if ``with_mass``) and V (n,) <- V_wgt (the core alone, see the module
    text) at real q, q-dot (n,) = (S, nq) raveled (1/m, rad/m; per s); ``cidx`` (S, 4) the arcs'
    coordinate indices (:func:`~vp_model.kernels.coupled_spatial_stages.arc_locals`), ``Lc`` (S,)
    m, ``mass`` (S,) kg, ``Iloc`` (S, 3) kg m^2, ``g`` (3,) m/s^2, ``stiff`` (S, nq) N m^2."""
    S = Lc.size
    nq = stiff.shape[1]
    n = S * nq
    c16 = np.complex128
    h = COMPLEX_STEP
    i0 = S - S  # runtime integers and flags (no literals: one compiled signature per stage)
    i1 = i0 + 1
    no = i0 != 0
    # the state's own chain on a real lane (float64: the stages' real specialisation, the same
    # bits as a complex lane's real parts), the locals' rates on a complex one
    X = np.empty(n)
    Xd = np.empty(n, c16)
    for i in range(n):
        X[i] = q[i]
        Xd[i] = q[i] + 1j * h * qd[i]
    lv = np.zeros((4, S, 3))
    lp, p, F, Mt = lv[0], lv[1], lv[2], lv[3]
    dlp = np.zeros((S, 3), c16)
    lm = np.zeros((6, S, 3, 3))
    lR, ldp, lw, R, Om, P = lm[0], lm[1], lm[2], lm[3], lm[4], lm[5]
    dm = np.zeros((3, S, 3, 3), c16)
    dlR, dldp, dlw = dm[0], dm[1], dm[2]
    Q = np.zeros((S, 3))
    eye = np.zeros((2, 3, 3))
    p0 = np.zeros((2, 3))
    for i in range(3):
        eye[0, i, i] = 1.0
        eye[1, i, i] = 1.0
    arc_locals(X, cidx, Lc, i1, no, Mser, limit, i0, S, lp, lR, ldp, lw)
    arc_locals(Xd, cidx, Lc, i1, no, Mser, limit, i0, S, dlp, dlR, dldp, dlw)  # rates of the locals
    chain_run(eye, p0, i0, i0, S, lp, lR, ldp, lw, nq, p, R, Om, P)
    # per arc a: row 0 omega, 1 alpha, 2 a (the frame's bias acceleration), then scratch rows
    # 3 w_a, 4 w-dot_a, 5 u_a, 6 u-dot_a (local), 7 R_{a-1} w_a, 8 r_a, 9 R_{a-1} u_a,
    # 10 R_{a-1} u-dot_a, 11 R_{a-1} w-dot_a, 12 body omega, 13 body alpha, 14 body moment
    k = np.zeros((15, 3))
    Rp = np.zeros((3, 3))
    Ra = np.zeros((3, 3))
    for i in range(3):
        Rp[i, i] = 1.0
    for a in range(S):
        for i in range(3):
            k[3, i] = k[4, i] = k[5, i] = k[6, i] = 0.0
            for c in range(nq):
                s = qd[a * nq + c]
                k[3, i] += lw[a, c, i].real * s
                k[4, i] += dlw[a, c, i].imag / h * s
                k[5, i] += ldp[a, c, i].real * s
                k[6, i] += dldp[a, c, i].imag / h * s
        for i in range(3):
            k[7, i] = Rp[i, 0] * k[3, 0] + Rp[i, 1] * k[3, 1] + Rp[i, 2] * k[3, 2]
            k[11, i] = Rp[i, 0] * k[4, 0] + Rp[i, 1] * k[4, 1] + Rp[i, 2] * k[4, 2]
            k[8, i] = Rp[i, 0] * lp[a, 0].real + Rp[i, 1] * lp[a, 1].real + Rp[i, 2] * lp[a, 2].real
            k[9, i] = Rp[i, 0] * k[5, 0] + Rp[i, 1] * k[5, 1] + Rp[i, 2] * k[5, 2]
            k[10, i] = Rp[i, 0] * k[6, 0] + Rp[i, 1] * k[6, 1] + Rp[i, 2] * k[6, 2]
        w0, w1, w2 = k[0, 0], k[0, 1], k[0, 2]
        r0, r1, r2 = k[8, 0], k[8, 1], k[8, 2]
        x0 = w1 * r2 - w2 * r1  # omega x r
        x1 = w2 * r0 - w0 * r2
        x2 = w0 * r1 - w1 * r0
        b0, b1, b2 = k[1, 0], k[1, 1], k[1, 2]
        u0, u1, u2 = k[9, 0], k[9, 1], k[9, 2]
        o0, o1, o2 = k[7, 0], k[7, 1], k[7, 2]
        k[2, 0] += (b1 * r2 - b2 * r1) + (w1 * x2 - w2 * x1) + 2.0 * (w1 * u2 - w2 * u1) + k[10, 0]
        k[2, 1] += (b2 * r0 - b0 * r2) + (w2 * x0 - w0 * x2) + 2.0 * (w2 * u0 - w0 * u2) + k[10, 1]
        k[2, 2] += (b0 * r1 - b1 * r0) + (w0 * x1 - w1 * x0) + 2.0 * (w0 * u1 - w1 * u0) + k[10, 2]
        k[1, 0] += (w1 * o2 - w2 * o1) + k[11, 0]
        k[1, 1] += (w2 * o0 - w0 * o2) + k[11, 1]
        k[1, 2] += (w0 * o1 - w1 * o0) + k[11, 2]
        k[0, 0] += o0
        k[0, 1] += o1
        k[0, 2] += o2
        for i in range(3):
            for c in range(3):
                Ra[i, c] = R[a, i, c].real
        for i in range(3):  # body frame: omega, alpha
            k[12, i] = Ra[0, i] * k[0, 0] + Ra[1, i] * k[0, 1] + Ra[2, i] * k[0, 2]
            k[13, i] = Ra[0, i] * k[1, 0] + Ra[1, i] * k[1, 1] + Ra[2, i] * k[1, 2]
        I0, I1, I2 = Iloc[a, 0], Iloc[a, 1], Iloc[a, 2]
        wb0, wb1, wb2 = k[12, 0], k[12, 1], k[12, 2]
        k[14, 0] = -(I0 * k[13, 0] + (wb1 * I2 * wb2 - wb2 * I1 * wb1))  # -(I alpha + omega x I omega)
        k[14, 1] = -(I1 * k[13, 1] + (wb2 * I0 * wb0 - wb0 * I2 * wb2))
        k[14, 2] = -(I2 * k[13, 2] + (wb0 * I1 * wb1 - wb1 * I0 * wb0))
        for i in range(3):
            F[a, i] = mass[a] * (g[i] - k[2, i])
            Mt[a, i] = Ra[i, 0] * k[14, 0] + Ra[i, 1] * k[14, 1] + Ra[i, 2] * k[14, 2]
        for i in range(3):
            for c in range(3):
                Rp[i, c] = Ra[i, c]
    suffix_forces(S, p, F, Mt, Om, P, nq, Q)
    for a in range(S):
        for c in range(nq):
            V[a * nq + c] = Q[a, c].real - stiff[a, c] * q[a * nq + c]
    if not with_mass:
        return
    # G^T (n, 6 S): G = [sqrt(m) V_i; sqrt(I_loc) R_i^T W_i] per frame i (Eq. (57)), stored by
    # columns so that M's sums run contiguously; column a nq + c of G is zero above frame a's rows
    # (frame i moves with the arcs a <= i), so M[r, c] sums from row 6 max(a_r, a_c) on (the
    # terms left out are exact zeros: the same sums, the same bits)
    Gt = np.zeros((n, 6 * S))
    for i in range(S):
        sm = np.sqrt(mass[i])
        sI0, sI1, sI2 = np.sqrt(Iloc[i, 0]), np.sqrt(Iloc[i, 1]), np.sqrt(Iloc[i, 2])
        for a in range(i + 1):
            dx = p[i, 0].real - p[a, 0].real
            dy = p[i, 1].real - p[a, 1].real
            dz = p[i, 2].real - p[a, 2].real
            for c in range(nq):
                o0, o1, o2 = Om[a, c, 0].real, Om[a, c, 1].real, Om[a, c, 2].real
                col = a * nq + c
                Gt[col, 6 * i] = sm * (P[a, c, 0].real + (o1 * dz - o2 * dy))
                Gt[col, 6 * i + 1] = sm * (P[a, c, 1].real + (o2 * dx - o0 * dz))
                Gt[col, 6 * i + 2] = sm * (P[a, c, 2].real + (o0 * dy - o1 * dx))
                Gt[col, 6 * i + 3] = sI0 * (R[i, 0, 0].real * o0 + R[i, 1, 0].real * o1 + R[i, 2, 0].real * o2)
                Gt[col, 6 * i + 4] = sI1 * (R[i, 0, 1].real * o0 + R[i, 1, 1].real * o1 + R[i, 2, 1].real * o2)
                Gt[col, 6 * i + 5] = sI2 * (R[i, 0, 2].real * o0 + R[i, 1, 2].real * o1 + R[i, 2, 2].real * o2)
    for r0 in range(n):
        for c0 in range(r0, n):
            acc = 0.0
            for k in range(6 * (c0 // nq), 6 * S):
                acc += Gt[r0, k] * Gt[c0, k]
            M[r0, c0] = acc
            M[c0, r0] = acc


@njit(error_model="numpy")
def spatial_core_jacobian(q, qd, acc, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, M, V, dV, dMa):
    """At (q, q-dot): M (n, n), V (n,) as :func:`spatial_core_terms`, dV (n, 2 n) <- [d V/d q,
    d V/d q-dot] and dMa (n, n) <- column k = (d M/d q_k) ``acc`` (see the module text)."""
    n = q.size
    yes = n == n
    no = n != n
    spatial_core_terms(q, qd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, yes, M, V)
    Mp = np.empty((n, n))
    Mm = np.empty((n, n))
    Vp = np.empty(n)
    Vm = np.empty(n)
    z = q.copy()
    for k in range(n):
        s = 1e-6 * (1.0 + abs(q[k]))
        z[k] = q[k] + s
        spatial_core_terms(z, qd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, yes, Mp, Vp)
        z[k] = q[k] - s
        spatial_core_terms(z, qd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, yes, Mm, Vm)
        z[k] = q[k]
        for i in range(n):
            dV[i, k] = (Vp[i] - Vm[i]) / (2.0 * s)
            t = 0.0
            for j in range(n):
                t += (Mp[i, j] - Mm[i, j]) * acc[j]
            dMa[i, k] = t / (2.0 * s)
    vmax = 0.0
    for i in range(n):
        vmax = max(vmax, abs(qd[i]))
    s = 1.0 + vmax  # V is quadratic in q-dot: the central difference is exact for any step
    zd = qd.copy()
    for k in range(n):
        zd[k] = qd[k] + s
        spatial_core_terms(q, zd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, no, Mp, Vp)
        zd[k] = qd[k] - s
        spatial_core_terms(q, zd, cidx, Lc, mass, Iloc, g, stiff, Mser, limit, no, Mm, Vm)
        zd[k] = qd[k]
        for i in range(n):
            dV[i, n + k] = (Vp[i] - Vm[i]) / (2.0 * s)


class SpatialCoreTerms:
    """:func:`spatial_core_terms` for one frame set, gravity and twist choice (``nq`` 2 or 3)."""

    def __init__(self, frames, gravity, stiff_q):
        c = np.ascontiguousarray
        S = int(frames.n_frames)
        stiff = c(np.asarray(stiff_q, dtype=float).reshape(S, -1))
        nq = stiff.shape[1]
        cidx = np.full((S, 4), -1, dtype=np.int64)
        cidx[:, :nq] = np.arange(S * nq).reshape(S, nq)
        self.S, self.nq, self.n = S, nq, S * nq
        self.args = (
            cidx,
            c(frames.lengths_m, dtype=float),
            c(frames.mass_kg, dtype=float),
            c(np.asarray(frames.inertia_kg_m2, dtype=float).reshape(S, 3)),
            c(np.asarray(gravity, dtype=float).reshape(3)),
            stiff,
            SERIES,
            float(SERIES_LIMIT),
        )
        self._M = np.empty((self.n, self.n))
        self._V = np.empty(self.n)

    def terms(self, q, qd, mass: bool = True):
        """(M_wgt (n, n) or None, V_wgt (n,)) at real q, q-dot (n,)."""
        q = np.ascontiguousarray(q, dtype=float)
        qd = np.ascontiguousarray(qd, dtype=float)
        spatial_core_terms(q, qd, *self.args, bool(mass), self._M, self._V)
        return (self._M.copy() if mass else None), self._V.copy()

    def jacobian(self, q, qd, acc):
        """(M (n, n), V (n,), [dV/dq, dV/dq-dot] (n, 2 n), column k = (dM/dq_k) acc (n, n))."""
        n = self.n
        M, V, dV, dMa = np.empty((n, n)), np.empty(n), np.empty((n, 2 * n)), np.empty((n, n))
        c = np.ascontiguousarray
        spatial_core_jacobian(c(q, dtype=float), c(qd, dtype=float), c(acc, dtype=float), *self.args, M, V, dV, dMa)
        return M, V, dV, dMa

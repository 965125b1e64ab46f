"""The coupled contact's spatial KKT residual and Jacobian, compiled (numba), with the core's twist.

:meth:`vp_model.coupled.system.CoupledSystem.residual` out of the plane (curvatures beta,
gamma per arc, and the core's twist rate tau with ``torsion``), lane by lane with no numpy
temporaries: :func:`spatial_kernel` (mode 0) runs the stages of
:mod:`vp_model.kernels.coupled_spatial_stages` (the arcs of :mod:`vp_model.kernels.twist_arc`)
on every lane, each stage a compiled function with a numpy twin.  Every stage runs on
complex lanes only (a real lane has zero imaginary parts) and is called with runtime integers
and flags, never literals (numba compiles a stage once per distinct literal argument): one
compiled signature per stage keeps the cold compile short (measured in the report of issue 25:
about 4x less CPU than with literals, ``numpy.linalg`` and slice assignments in the kernels).

Mode 1 is the residual and its exact Jacobian in one call, the numpy path's
:meth:`~vp_model.coupled.system.CoupledSystem.residual_and_jacobian` (complex step, every term
analytic) without its redundant work: the real lane keeps every chain; a core column's lane
re-runs the core chain from the perturbed arc on (the rods' chains are the real ones) and
every rod's rows; a rod column's lane re-runs only that rod from its first perturbed arc (its
locals recomputed on the perturbed arcs alone) and its own rows.  The core rows x rod columns
come from the transpose of the rod rows x core columns (a Hessian: the given friction forces
do not depend on x) and the multiplier columns are (dc/dx)^T, as in the numpy path.  Units:
SI (m, rad, N, N m).
"""

from __future__ import annotations

import time

import numpy as np

from ..newton import COMPLEX_STEP
from .coupled_spatial_stages import arc_locals, chain_run, core_rows, hole_rows, rod_rows, suffix_forces
from .coupled_spatial_step import block_step
from .jit import njit
from .twist_arc import SERIES, SERIES_LIMIT

__all__ = ["SpatialCoupledKernel", "spatial_kernel", "compile_seconds", "kernel_for"]

_COMPILE_S: dict = {}


def compile_seconds() -> dict:
    """Wall seconds of the first calls of each kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


@njit(error_model="numpy")
def spatial_kernel(
    mode, X, out, J, lane_col, lane_a0, lane_a1, rows, n_primal, T, g, phi, has_phi, Lc, mass, stiff, ci, cidx, ridx,
    df, rl, ei, end, m, curv, lenx, pt, tan, M, limit, kp, kR, sp, st,
):  # fmt: skip
    """``mode`` 0: R(X) (B, n) into ``out`` (B, n), every lane in full (X, out complex; a real
    lane has zero imaginary parts); ``mode`` 2: also lane 0's core frames ``kp`` (S, 3), ``kR``
    (S, 3, 3) and the rods' station points ``sp`` and tangents ``st`` (R, e, 3).  ``mode`` 1: at
    the real x = X[0], out[0] <- R(x) and ``J`` (n, n) (zeroed by the caller) <- dR/dx, exact to
    round-off (see the module text).  ``mode`` 3: out[0] <- R(x) and only the rods'
    compatibility rows x their primal columns of ``J`` (the start's least squares,
    :meth:`SpatialCoupledKernel.start_multipliers`; no core columns, no force rows).

    ``lane_col`` (R, nl) a rod's primal columns (-1: none), ``lane_a0``, ``lane_a1`` the arcs
    whose locals each moves, ``rows`` (R, nr) the rod's rows (primal and compatibility, -1:
    padding), ``cidx`` (S, 4) and ``ridx`` (R, A, 4) the arcs' coordinate indices
    (:func:`~vp_model.kernels.coupled_spatial_stages.arc_locals`); the rest is
    :class:`SpatialCoupledKernel`'s layout."""
    h = COMPLEX_STEP
    S = Lc.size
    R = rl.shape[0]
    A = curv.shape[1]
    nq = ci.shape[1]
    n = X.shape[1]
    c16 = np.complex128
    # integer and flag arguments as runtime values, never literals: numba types a literal
    # argument as Literal[...] and compiles a stage once per distinct literal (cold compile)
    i0 = S - S
    i1 = i0 + 1
    i3 = i0 + 3
    yes = i0 == 0
    no = i0 != 0
    v3 = np.zeros((5, S, 3), c16)
    clp, cp, Fc, Mc, Qc = v3[0], v3[1], v3[2], v3[3], v3[4]
    m3 = np.zeros((6, S, 3, 3), c16)
    clR, cldp, clw, cR, cOm, cP = m3[0], m3[1], m3[2], m3[3], m3[4], m3[5]
    rv = np.zeros((2, R, A, 3), c16)
    rlp, rp = rv[0], rv[1]
    rm = np.zeros((6, R, A, 3, 3), c16)
    rlR, rldp, rlw, rR, rOm, rP = rm[0], rm[1], rm[2], rm[3], rm[4], rm[5]
    av = np.zeros((3, A, 3), c16)
    Fr, Mr, Q = av[0], av[1], av[2]
    eye = np.zeros((2, 3, 3), c16)
    p0 = np.zeros((2, 3), c16)
    for i in range(3):
        eye[0, i, i] = 1.0
        eye[1, i, i] = 1.0
    Lr = np.zeros(A)
    for ln in range(X.shape[0] if mode == 0 else 1):  # full lanes (mode 1: the real one, kept)
        x = X[ln]
        o = out[ln]
        arc_locals(x, cidx, Lc, m, no, M, limit, i0, S, clp, clR, cldp, clw)
        chain_run(eye, p0, i0, i0, S, clp, clR, cldp, clw, nq, cp, cR, cOm, cP)
        for k in range(S):
            for i in range(3):
                Fc[k, i] = mass[k] * g[i]
                Mc[k, i] = 0.0
        for j in range(R):
            e = end[j]
            na = e * m
            arc_locals(x, ridx[j], Lr, m, yes, M, limit, i0, na, rlp[j], rlR[j], rldp[j], rlw[j])
            for i in range(3):
                p0[1, i] = rl[j, i]
            chain_run(eye, p0, i1, i0, na, rlp[j], rlR[j], rldp[j], rlw[j], i3, rp[j], rR[j], rOm[j], rP[j])
            hole_rows(o, x, j, e, m, df, rl[j], cp, cR, rp[j], rR[j], pt, tan, Fr, Mr, Fc, Mc, yes)
            suffix_forces(na, rp[j], Fr, Mr, rOm[j], rP[j], i3, Q)
            rod_rows(o, x, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, Q)
        suffix_forces(S, cp, Fc, Mc, cOm, cP, nq, Qc)
        core_rows(o, x, ci, stiff, Qc)
        if mode == 2 and ln == 0:  # the record of lane 0
            for k in range(S):  # loops, not slice assignments (their shape check compiles slowly)
                for i in range(3):
                    kp[k, i] = cp[k, i]
                    for c in range(3):
                        kR[k, i, c] = cR[k, i, c]
            for j in range(R):
                for k in range(end[j]):
                    for i in range(3):
                        sp[j, k, i] = rp[j, (k + 1) * m - 1, i]
                        st[j, k, i] = rR[j, (k + 1) * m - 1, i, 2]
    if mode != 1 and mode != 3:
        return
    x = X[0]
    z = x.copy()
    o = np.zeros(n, c16)
    zl = (clp.copy(), clR.copy(), cldp.copy(), clw.copy())
    zc = (cp.copy(), cR.copy(), cOm.copy(), cP.copy())
    # core columns: the core chain from the perturbed arc on, every rod's rows (real rod chains)
    for k in range(S if mode == 1 else 0):
        for c in range(nq):
            col = ci[k, c]
            z[col] = x[col] + 1j * h
            arc_locals(z, cidx, Lc, m, no, M, limit, k, k + 1, zl[0], zl[1], zl[2], zl[3])
            if k == 0:
                chain_run(eye, p0, i0, i0, S, zl[0], zl[1], zl[2], zl[3], nq, zc[0], zc[1], zc[2], zc[3])
            else:
                chain_run(cR, cp, k - 1, k, S, zl[0], zl[1], zl[2], zl[3], nq, zc[0], zc[1], zc[2], zc[3])
            for kk in range(S):
                for i in range(3):
                    Fc[kk, i] = mass[kk] * g[i]
                    Mc[kk, i] = 0.0
            for j in range(R):
                e = end[j]
                hole_rows(o, z, j, e, m, df, rl[j], zc[0], zc[1], rp[j], rR[j], pt, tan, Fr, Mr, Fc, Mc, yes)
                suffix_forces(e * m, rp[j], Fr, Mr, rOm[j], rP[j], i3, Q)
                rod_rows(o, z, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, Q)
            suffix_forces(S, zc[0], Fc, Mc, zc[2], zc[3], nq, Qc)
            core_rows(o, z, ci, stiff, Qc)
            for i in range(n):
                J[i, col] = o[i].imag / h
            z[col] = x[col]
            for a in range(k, S):  # back to the real locals and chain
                for i in range(3):
                    zl[0][a, i] = clp[a, i]
                    zc[0][a, i] = cp[a, i]
                    for c2 in range(3):
                        zl[1][a, i, c2] = clR[a, i, c2]
                        zl[2][a, i, c2] = cldp[a, i, c2]
                        zl[3][a, i, c2] = clw[a, i, c2]
                        zc[1][a, i, c2] = cR[a, i, c2]
                        zc[2][a, i, c2] = cOm[a, i, c2]
                        zc[3][a, i, c2] = cP[a, i, c2]
    # rod columns: the rod alone, from its first perturbed arc on (locals: the perturbed arcs)
    for j in range(R):
        e = end[j]
        na = e * m
        lp, lR, ldp, lw = rlp[j].copy(), rlR[j].copy(), rldp[j].copy(), rlw[j].copy()
        qp, qR, qOm, qP = rp[j].copy(), rR[j].copy(), rOm[j].copy(), rP[j].copy()
        for i in range(3):
            p0[1, i] = rl[j, i]
        dirty = na  # the chain (qp, qR, qOm, qP) is the real one before arc ``dirty``
        for li in range(lane_col.shape[1]):
            col = lane_col[j, li]
            if col < 0:
                break
            a0 = lane_a0[j, li]
            a1 = lane_a1[j, li]
            # back to the real chain on the arcs the last lane moved and this one does not
            # (this lane's chain_run rewrites arcs a0 on): each arc restored once per advance
            # of a0, not once per lane
            for a in range(dirty, a0):
                for i in range(3):
                    qp[a, i] = rp[j, a, i]
                    for c2 in range(3):
                        qR[a, i, c2] = rR[j, a, i, c2]
                        qOm[a, i, c2] = rOm[j, a, i, c2]
                        qP[a, i, c2] = rP[j, a, i, c2]
            dirty = a0
            z[col] = x[col] + 1j * h
            arc_locals(z, ridx[j], Lr, m, yes, M, limit, a0, a1, lp, lR, ldp, lw)
            if a0 == 0:
                chain_run(eye, p0, i1, i0, na, lp, lR, ldp, lw, i3, qp, qR, qOm, qP)
            else:
                chain_run(rR[j], rp[j], a0 - 1, a0, na, lp, lR, ldp, lw, i3, qp, qR, qOm, qP)
            hole_rows(o, z, j, e, m, df, rl[j], cp, cR, qp, qR, pt, tan, Fr, Mr, Fc, Mc, no)
            if mode == 1:  # mode 3: the compatibility rows alone
                suffix_forces(na, qp, Fr, Mr, qOm, qP, i3, Q)
                rod_rows(o, z, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, Q)
            for ri in range(rows.shape[1]):
                rr = rows[j, ri]
                if rr < 0:
                    break
                if mode == 1 or rr >= n_primal:
                    J[rr, col] = o[rr].imag / h
            z[col] = x[col]
            for a in range(a0, a1):  # the real locals back on the perturbed arcs
                for i in range(3):
                    lp[a, i] = rlp[j, a, i]
                    for c2 in range(3):
                        lR[a, i, c2] = rlR[j, a, i, c2]
                        ldp[a, i, c2] = rldp[j, a, i, c2]
                        lw[a, i, c2] = rlw[j, a, i, c2]
            # core rows x this rod column: the transpose of the rod row x core columns
            for kk in range(S if mode == 1 else 0):
                for c in range(nq):
                    J[ci[kk, c], col] = J[col, ci[kk, c]]
    # multiplier columns: (dc/dx)^T
    for i in range(n_primal if mode == 1 else 0):
        for mc in range(n_primal, n):
            J[i, mc] = J[mc, i]


class _Frames:
    """The core frames of a record: positions ``p`` (1, S, 3) (m), orientations ``R`` (1, S, 3, 3)."""

    def __init__(self, p, R):
        self.p, self.R = p, R


class SpatialCoupledKernel:
    """The compiled spatial residual and Jacobian of one :class:`~vp_model.coupled.system.CoupledSystem`."""

    def __init__(self, sysm):
        if sysm.planar:
            raise ValueError("SpatialCoupledKernel: the system must be spatial (planar: vp_model.kernels.coupled)")
        fr = sysm.frames
        R, e_max, m = sysm.R, sysm.e_max, sysm.m
        self.n, self.n_primal = sysm.n, sysm.n_primal
        c = np.ascontiguousarray
        i64 = np.int64
        S, A = sysm.S, sysm.A_max
        cidx = np.full((S, 4), -1, dtype=i64)  # the arcs' coordinates in x (arc_locals)
        cidx[:, : sysm.nq] = sysm.core_idx
        ridx = np.full((R, max(A, 1), 4), -1, dtype=i64)
        ridx[:, :A, :2] = sysm.curv_idx
        ridx[:, :A, 3] = sysm.len_idx[:, sysm.arc_span] if R and A else -1
        #: the layout arguments of :func:`spatial_kernel` after (..., T, g, phi, has_phi)
        self.args = (
            c(fr.lengths_m, dtype=float),
            c(sysm.mass, dtype=float),
            c(sysm.core_stiff_q[:, : sysm.nq], dtype=float),
            c(sysm.core_idx, dtype=i64),
            c(cidx, dtype=i64),
            c(ridx, dtype=i64),
            c(fr.disk_frames[:e_max], dtype=i64),
            c(sysm.r_loc, dtype=float),
            c(sysm.rod_ei, dtype=float),
            c(sysm.end_disk, dtype=i64),
            int(m),
            c(sysm.curv_idx, dtype=i64),
            c(sysm.len_idx, dtype=i64),
            c(sysm.pt_idx, dtype=i64),
            c(sysm.tan_idx, dtype=i64),
            SERIES,
            SERIES_LIMIT,
        )
        nl = max((cc.size for cc in sysm.rod_cols), default=0)
        nr = max((cc.size + rc.size for cc, rc in zip(sysm.rod_cols, sysm.rod_rows_c)), default=0)
        col = np.full((R, max(nl, 1)), -1, dtype=i64)
        a0 = np.zeros_like(col)
        a1 = np.zeros_like(col)
        rows = np.full((R, max(nr, 1)), -1, dtype=i64)
        for j in range(R):
            A = int(sysm.end_disk[j]) * m
            cols = sysm.rod_cols[j]
            col[j, : cols.size] = cols
            arc = np.arange(A)
            a0[j, : 2 * A] = np.repeat(arc, 2)  # curvature columns (arc-major: beta, gamma)
            a1[j, : 2 * A] = np.repeat(arc + 1, 2)
            spans = np.arange(int(sysm.end_disk[j]))
            a0[j, 2 * A : cols.size] = spans * m  # span length columns: the span's m arcs
            a1[j, 2 * A : cols.size] = (spans + 1) * m
            rr = np.concatenate([cols, sysm.rod_rows_c[j]])
            rows[j, : rr.size] = rr
        assert np.array_equal(col[col >= 0], np.concatenate(sysm.rod_cols)) if R else True
        self.lanes = (col, a0, a1, rows)
        self._nophi = np.zeros((R, max(e_max, 1)))
        self._J0 = np.zeros((1, 1))
        cz = np.complex128
        self._rec = (
            np.zeros((S, 3), cz),
            np.zeros((S, 3, 3), cz),
            np.zeros((R, e_max, 3), cz),
            np.zeros((R, e_max, 3), cz),
        )
        self.n_core = sysm.n_core
        self._blocks = (c(sysm.blk, dtype=i64), c(sysm.blk_pad, dtype=np.bool_))
        self._np_rows = np.array([cc.size for cc in sysm.rod_cols], dtype=i64).reshape(R)
        if "coupled_spatial_residual" not in _COMPILE_S:
            x = np.zeros(self.n)
            t0 = time.perf_counter()
            self.residual(x[None, :], np.zeros(R), np.zeros(3), None)
            t1 = time.perf_counter()
            r, J = self.residual_and_jacobian(x, np.zeros(R), np.zeros(3), None)
            t2 = time.perf_counter()
            try:
                self.newton_step(np.eye(self.n), r)
            except np.linalg.LinAlgError:  # pragma: no cover - the identity is regular
                pass
            _COMPILE_S["coupled_spatial_residual"] = t1 - t0
            _COMPILE_S["coupled_spatial_jacobian"] = t2 - t1
            _COMPILE_S["coupled_spatial_step"] = time.perf_counter() - t2

    def _phi(self, phi):
        if phi is None:
            return self._nophi, False
        return np.ascontiguousarray(phi, dtype=float), True

    def residual(self, X, tensions, gravity, phi=None) -> np.ndarray:
        """R(X) (B, n) for X (B, n) real or complex, as :meth:`CoupledSystem.residual`."""
        X = np.atleast_2d(X)
        real = not np.iscomplexobj(X)
        Z = np.ascontiguousarray(X, dtype=np.complex128)
        out = np.zeros(Z.shape, dtype=np.complex128)
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        ph, has = self._phi(phi)
        spatial_kernel(0, Z, out, self._J0, *self.lanes, self.n_primal, T, g, ph, has, *self.args, *self._rec)
        return out.real.copy() if real else out

    def record(self, sysm, X, tensions, gravity, phi=None):
        """(R(X) (B, n), the ``record`` dict of :meth:`CoupledSystem.residual`) of lane 0 from the
        kernel's chains: kin (core frames p, R), p_hole, p_rod, t_rod, dx, dy, dz, F_on_rod,
        couple, q, beta, gamma, ell, mu, nu (each with a leading lane axis of 1; no ``chain``)."""
        X = np.atleast_2d(X)
        Z = np.ascontiguousarray(X[:1], dtype=np.complex128)
        out = np.zeros(Z.shape, dtype=np.complex128)
        ph, has = self._phi(phi)
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        kp, kR, sp, st = (a.copy() for a in self._rec)
        spatial_kernel(2, Z, out, self._J0, *self.lanes, self.n_primal, T, g, ph, has, *self.args, kp, kR, sp, st)
        res = out if np.iscomplexobj(X) else out.real.copy()
        q, beta, gamma, ell, mu, nu = sysm.unpack(X[:1])
        if not np.iscomplexobj(X):
            kp, kR, sp, st = kp.real, kR.real, sp.real, st.real
        df = sysm.frames.disk_frames[: sysm.e_max]
        R_d = kR[None, df]
        r_w = np.einsum("bkij,rj->brki", R_d, sysm.r_loc)
        dx, dy, dz = R_d[..., :, 0], R_d[..., :, 1], R_d[..., :, 2]
        t_r = st[None]
        Mt = nu[..., 0:1] * np.cross(t_r, dx[:, None]) + nu[..., 1:2] * np.cross(t_r, dy[:, None])
        kin = _Frames(kp[None], kR[None])
        extra = dict(kin=kin, chain=None, p_hole=kp[None, df][:, None] + r_w, p_rod=sp[None], t_rod=t_r, dz=dz, dx=dx,
                     dy=dy, F_on_rod=mu, couple=Mt, q=q, beta=beta, gamma=gamma, ell=ell, mu=mu, nu=nu)  # fmt: skip
        return res, extra

    def record_buffers(self):
        """The work arrays of :meth:`residual_and_tangents`, for a caller that calls it every
        iteration: (Z (1, n), out (1, n), the kernel's records (core frames p, R; rod points,
        tangents))."""
        z = np.zeros((1, self.n), np.complex128)
        return z, z.copy(), tuple(np.zeros_like(b) for b in self._rec)

    def residual_and_tangents(self, x, tensions, gravity, bufs):
        """(R(x) (n,) without friction, the rods' unit tangents (R, e_max, 3) at their stations, a
        view into ``bufs``) of a real x: ``mode`` 2 of :func:`spatial_kernel` (the dynamics'
        friction, :mod:`vp_model.coupled.newmark_spatial`); ``bufs`` from :meth:`record_buffers`."""
        Z, out, rec = bufs
        Z[0] = x
        out[:] = 0.0
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        spatial_kernel(2, Z, out, self._J0, *self.lanes, self.n_primal, T, g, self._nophi, False, *self.args, *rec)
        return out[0].real.copy(), rec[3].real

    def newton_step(self, J, r, square: bool = False):
        """dx with J dx = -r (:func:`vp_model.kernels.coupled_spatial_step.block_step`; with
        ``square`` the tied rods' KKT blocks by their compatibility rows, the statics' Newton)."""
        dx = np.empty(self.n)
        J = np.ascontiguousarray(J, dtype=float)
        if not block_step(J, np.ascontiguousarray(r, dtype=float), self.n_core, *self._blocks, dx, self._np_rows,
                          bool(square)):  # fmt: skip
            raise np.linalg.LinAlgError("Singular matrix (a rod block or the core's Schur complement)")
        return dx

    def core_frames(self, x, tensions, gravity):
        """The core frames at real x (n,): positions (S, 3) (m) and orientations (S, 3, 3), as
        :meth:`record`'s ``kin`` (the same recorded lane, without the rest of the record)."""
        Z = np.ascontiguousarray(np.real(x), dtype=np.complex128).reshape(1, self.n)
        out = np.zeros_like(Z)
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        kp, kR, sp, st = (a.copy() for a in self._rec)
        spatial_kernel(
            2, Z, out, self._J0, *self.lanes, self.n_primal, T, g, self._nophi, False, *self.args, kp, kR, sp, st
        )
        return kp.real.copy(), kR.real.copy()

    def start_multipliers(self, sysm, x, tensions, gravity):
        """x (n,) with each rod's multipliers by least squares of its primal rows at x (the
        statics' start, :func:`vp_model.coupled.statics.initial_guess`), or None if singular:
        the residual and the rods' compatibility rows x primal columns in one call (``mode`` 3
        of :func:`spatial_kernel`), each rod's normal equations in numpy
        (:func:`vp_model.kernels.coupled_fast.rod_least_squares`)."""
        from .coupled_fast import rod_least_squares

        x = np.array(np.real(x), dtype=float)
        Z = np.ascontiguousarray(x, dtype=np.complex128).reshape(1, self.n)
        out = np.zeros_like(Z)
        J = np.empty((self.n, self.n))  # only the entries read are written
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        spatial_kernel(3, Z, out, J, *self.lanes, self.n_primal, T, g, self._nophi, False, *self.args, *self._rec)
        return rod_least_squares(sysm, J, out[0].real.copy(), x)

    def residual_and_jacobian(self, x, tensions, gravity, phi=None):
        """(r (n,), J (n, n)) at real x (n,), as :meth:`CoupledSystem.residual_and_jacobian`."""
        Z = np.ascontiguousarray(np.real(x), dtype=np.complex128).reshape(1, self.n)
        out = np.zeros_like(Z)
        J = np.zeros((self.n, self.n))
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        ph, has = self._phi(phi)
        spatial_kernel(1, Z, out, J, *self.lanes, self.n_primal, T, g, ph, has, *self.args, *self._rec)
        return out[0].real.copy(), J


def kernel_for(sysm):
    """The compiled spatial kernel for ``sysm`` (spatial, with rods), or None.

    The caller has decided the backend (:mod:`vp_model.backend`)."""
    if sysm.planar or sysm.R == 0:
        return None
    return SpatialCoupledKernel(sysm)

"""The planar monolithic step's refresh compiled: the joint matrix's factors and friction's d phi/dy.

A refresh of :class:`vp_model.coupled.newmark.MonolithicNewmark` (the joint Jacobian's pieces,
:meth:`~MonolithicNewmark._joint_jacobian`, then the block-arrow factors, :meth:`~MonolithicNewmark._factor`)
cost ~1.1-2 ms on the prototype in numpy (loaded 2-core machine; ~0.9 ms of it the factors'
gathers, broadcasts and stacked inversions), 50-100 Newton iterations, and the 2.56 s rod 1-1
10 N run takes 120-200 of them; with friction the complex step of the normal forces
(``_dphi_dy``) added ~0.9 ms.  :func:`factor` forms the factors by
:func:`vp_model.kernels.coupled_newmark_factor.arrow_blocks` and ``arrow_schur`` (the same
``_lu`` tuple to round-off; the tied holes' square KKT blocks by their two halves), ~0.2-0.4 ms;
:func:`dphi_dy` the friction rows in closed form (~0.02 ms) and :func:`friction_rows` their
product on dR/d phi's nonzero rows.  :data:`COMPILED` ``[0] = False`` keeps the numpy twins;
:func:`set_fast` ``(False)`` turns off every speed-up of the planar monolithic step (these,
:data:`~vp_model.coupled.newmark_steps.LEAN`, ``ATTEMPTS_IN_CHUNKS``, ``NESTED_SKIP``): the
previous path, which the bench times beside the default.  Planar steps only (the spatial
subclass has its own ``_dphi_dy`` and no ``_fast``).  Units: SI.
"""

from __future__ import annotations

import numpy as np

from ..dynamics.integrators import NewtonConvergenceError

__all__ = ["COMPILED", "dphi_dy", "factor", "friction_rows", "kernel_args", "set_fast", "uses_compiled"]

#: [on]: the planar refresh's factors and friction rows compiled (off: the numpy twins)
COMPILED = [True]


def uses_compiled(solver) -> bool:
    """Does ``solver`` (a planar :class:`MonolithicNewmark`) take the compiled refresh?"""
    return COMPILED[0] and getattr(solver, "_fast", None) is not None


def _work(solver):
    w = getattr(solver, "_fwork", None)
    if w is None:
        s, nk = solver.system.rods.sysm, solver._nk
        R, nb = s.blk.shape
        c = np.ascontiguousarray
        w = solver._fwork = {
            "blk": c(s.blk, dtype=np.int64),
            "pad": c(s.blk_pad, dtype=np.bool_),
            "A": np.empty((nb, nb)),
            "B": np.empty((nb, nb + 2 * nk)),
            "S": np.empty((nk, nk)),
            "W": np.empty((nk, nk)),
            "W5": np.empty((5, nb, nb + 2 * nk)),
            "npr": np.array([len(cc) for cc in s.rod_cols], dtype=np.int64),
            "flat": (np.where(s.blk_pad, 0, s.blk).ravel(), ~s.blk_pad.ravel()),
        }
    return w


def factor(solver, h) -> None:
    """:meth:`MonolithicNewmark._factor` compiled: ``solver._lu`` <- (K_yy blocks^-1 transposed,
    K_cy's block columns, Z, the Schur complement's inverse, blk, pad); the h-independent blocks
    kept per Jacobian (``solver._blocks``).  (A numpy version with one LAPACK ``gesv`` per rod
    block took ~0.7 ms here: ~70 us per 48-block solve and ~40 us of gathers each.)"""
    from ..kernels.coupled_newmark_factor import arrow_blocks, arrow_schur

    nk, c = solver._nk, (1 - solver.af) / (1 - solver.am)
    kq, kv = c * solver.beta * h * h, c * solver.gamma * h
    c_ = np.ascontiguousarray  # (one specialisation of the kernels: the pieces are views or not)
    Aq, Av, Acy, Kyc, Kyy = (c_(x, dtype=float) for x in solver._joint[:5])
    Kyv = None if solver._joint[5] is None else c_(solver._joint[5], dtype=float)
    w = _work(solver)
    blk, pad = w["blk"], w["pad"]
    R, nb = blk.shape
    has_v = Kyv is not None
    ok = True
    if solver._blocks is None:
        DT, Cb = np.empty((R, nb, nb)), np.empty((R, nb, nk))
        Z0, Zv = np.empty((R, nb, nk)), np.empty((R, nb, nk))
        ok = arrow_blocks(
            Kyy, Acy, Kyc, Kyv if has_v else Kyc, has_v, blk, pad, nk, w["npr"], DT, Cb, Z0, Zv, w["A"], w["B"], w["W5"]
        )  # fmt: skip
        solver._blocks = (DT, Cb, Z0, Zv if has_v else None)
    DT, Cb, Z0, Zv = solver._blocks
    Z, Sinv = np.empty((R, nb, nk)), np.empty((nk, nk))
    if ok:
        ok = arrow_schur(Aq, Av, Cb, Z0, Zv if has_v else Z0, has_v, kq, kv, Z, Sinv, w["S"], w["W"])
    if not ok:
        solver._blocks = None
        raise NewtonConvergenceError(
            f"MonolithicNewmark: singular iteration matrix at t = {solver.t:.6g} s", solver.t, 0, np.inf
        )
    solver._lu = (DT, Cb, Z, Sinv, blk, pad)
    solver._flat = w["flat"]
    solver._lu_h = h
    solver.nlu += 1


def dphi_dy(solver, X, v) -> np.ndarray:
    """:meth:`MonolithicNewmark._dphi_dy` compiled: d phi / d y (R e, n - nk)."""
    from ..kernels.coupled_newmark_factor import dphi_dy as kernel

    rods, s, f = solver.system.rods, solver.system.rods.sysm, solver._fric
    sat = np.clip((rods._Dmat @ v) / f.d_sat_m_s, -1.0, 1.0).reshape(s.R, s.e_max)
    lay = solver._fast.args
    m, curv, lenx, ptx, ptz = lay[7], lay[8], lay[9], lay[10], lay[11]
    out = np.empty((s.R * s.e_max, solver._n - solver._nk))
    arc_span, a_end = _kernel_idx(solver)
    x = np.ascontiguousarray(X, dtype=float)
    kernel(x, sat, float(f.mu), solver._nk, arc_span, a_end, m, curv, lenx, ptx, ptz, out)
    return out


def friction_rows(solver, Kyy, D) -> np.ndarray:
    """K_yy + dR_y/d phi D (``D`` = d phi / d y (R e, n - nk)): on dR/d phi's nonzero rows only
    (a hole's friction enters the length rows of its rod's later spans: ~R e of n - nk rows), the
    dense product with :data:`COMPILED` off."""
    Bg = solver._Bg[solver._nk :]
    if not uses_compiled(solver):
        return Kyy + Bg @ D
    rows = getattr(solver, "_bg_rows", None)
    if rows is None:
        rows = solver._bg_rows = np.flatnonzero(np.any(Bg != 0, axis=1))
    out = Kyy.copy()
    out[rows] += Bg[rows] @ D
    return out


def _kernel_idx(solver):
    s = solver.system.rods.sysm
    return np.ascontiguousarray(s.arc_span, dtype=np.int64), np.ascontiguousarray(s.a_end, dtype=np.int64)


def kernel_args(solver) -> tuple:
    """The friction, core-term and residual-layout arguments of
    :func:`vp_model.kernels.coupled_newmark.newton_loop` (flat)."""
    rods, s, c = solver.system.rods, solver.system.rods.sysm, np.ascontiguousarray
    f = solver._fric
    phi = np.zeros((s.R, max(s.e_max, 1)))
    idx = (c(s.arc_span, dtype=np.int64), c(s.a_end, dtype=np.int64), phi)
    if f is not None:
        fr = (True, float(f.mu), float(f.d_sat_m_s), c(rods._Dmat.reshape(s.R, s.e_max, solver._nk))) + idx
    else:
        fr = (False, 0.0, 1.0, np.zeros((1, 1, solver._nk))) + idx
    core = (c(solver._stiff, dtype=float),) + tuple(solver.system.core_kernel.args)
    return fr + core + tuple(solver._fast.args[:13])


def set_fast(on: bool) -> None:
    """All of this issue's speed-ups on (the default) or off (the previous path, for the bench)."""
    from . import newmark_steps as ns

    COMPILED[0] = ns.ATTEMPTS_IN_CHUNKS[0] = ns.LEAN[0] = bool(on)
    ns.NESTED_SKIP[0] = bool(on)

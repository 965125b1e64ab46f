"""The monolithic Newmark iteration's residual and core terms in real arithmetic (numba).

:func:`vp_model.kernels.coupled_newmark_reference.newton_loop_reference` (the previous path)
evaluates per iteration the coupled residual on a complex lane with zero imaginary part
(:func:`~vp_model.kernels.coupled_jacobian.residual_lane0`, the Jacobian's own lane) and the
core's M_wgt, V_wgt likewise (:func:`~vp_model.kernels.coupled_core.core_terms`, complex work):
one specialisation each, shared with the Jacobian.  :func:`vp_model.kernels.coupled_newmark.newton_loop`
calls these float64 twins instead: :func:`residual_recurrent`, the residual of
:func:`vp_model.kernels.coupled.planar_residual`'s stages (:mod:`vp_model.kernels.coupled_stages`,
Eqs. (9), (13), (15), (41), (46) in the plane) with each chain's cos, sin of the cumulative angle
by the angle-addition recurrence on the arcs' own series C = cos theta, S = sin theta / theta
(no transcendental call; the stations read them), and :func:`core_real`, :func:`core_terms`
(Eqs. (56)-(57), the core alone) on one real lane.  :func:`residual_real` is the stages' lane
as they are (the tests hold both to the complex lane).  Measured on the prototype (one process,
loaded 2-core machine): the residual 3.6 us (recurrence) / 7.8 us (stages) against ~10 us for
the complex lane, the core terms ~2 us against ~4 us.  Units: SI.
"""

from __future__ import annotations

from .chain_planar import assemble_planar, bias_forces_planar, chain_planar, mass_matrix_planar, partials_planar
from .coupled_jacobian import _LIMIT, _M_SERIES
from .coupled_stages import (
    arc_series,
    core_chain,
    core_forces,
    hole_compatibility,
    multiplier_wrenches,
    rod_chain,
    rod_forces,
)
from .jit import njit

__all__ = ["TRIG_ROWS", "core_real", "residual_real", "residual_recurrent"]

#: rows of :func:`residual_recurrent`'s chain work arrays: the chain's 7 (9 for a rod: beta, h),
#: then cos, sin of each arc end's cumulative angle
TRIG_ROWS = 11


@njit
def residual_real(
    x, o, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, core, cw, rod, rw, sw
):  # fmt: skip
    """The coupled residual ``o`` (n,) at real x (n,), gravity ``g``, friction ``phi`` (R, e) if
    ``has_phi`` (the lane of :func:`vp_model.kernels.coupled.planar_residual`); work: ``core``
    (CORE_ROWS, S), ``cw`` (3, S), ``rod`` (ROD_ROWS, A), ``rw`` (3, A), ``sw`` (3, max(S, A)))."""
    S = Lc.size
    core_chain(x, Lc, _M_SERIES, _LIMIT, core)
    for k in range(S):  # gravity of the lumped frames
        cw[0, k] = mass[k] * g[0]
        cw[1, k] = mass[k] * g[2]
        cw[2, k] = 0.0
    for j in range(rx.size):
        e = end[j]
        rod_chain(x, j, rx[j], curv, lenx, m, e * m, _M_SERIES, _LIMIT, rod)
        hole_compatibility(o, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0)
        multiplier_wrenches(x, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0, rw, cw)
        rod_forces(o, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, rod, rw, sw)
    core_forces(x, o, Lc, kstiff, core, cw, sw)


@njit
def core_real(beta, beta_dot, L, mass, Iyy, g2, kstiff, mat, M, V, W, G, F, Qe, My):
    """M (S, S) <- M_wgt and V (S,) <- V_wgt at real beta (1/m), beta-dot (1/(m s)) (one lane of
    :func:`~vp_model.kernels.coupled_core.core_terms`); ``W`` (CHAIN_ROWS, S), ``G`` (2 S, S),
    ``F`` (2 S,), ``Qe``, ``My`` (S,) work (``My`` zero)."""
    S = beta.size
    chain_planar(beta, L, mat, S >= 0, W)  # (a runtime True: the signature planar.py compiles)
    partials_planar(W, L, G)
    mass_matrix_planar(G, L, mass, Iyy, M)
    bias_forces_planar(W, beta_dot, L, mass, g2, F)
    for i in range(S):
        Qe[i] = -kstiff[i] * beta[i]
    assemble_planar(Qe, My, F, G, L, V)


@njit
def _chain_recurrent(b, h, n, x0, out, cs):
    """:func:`~vp_model.kernels.coupled_stages.arc_chain` (``out`` (>= 7, n) <- arc-end x, z,
    angle, P_beta x, z, P_h x, z) with the parents' cos, sin by the angle-addition recurrence
    cos(tp + th) = cos tp C - sin tp th S (C = cos th, S = sin th / th, the arc's own series)
    instead of two transcendental calls per arc; ``out[cs]``, ``out[cs + 1]`` <- cos, sin of the
    arc-end angles."""
    cP = 1.0
    sP = 0.0
    tp = 0.0
    xx = x0
    zz = 0.0
    for a in range(n):
        bb = b[a]
        hh = h[a]
        th = bb * hh
        C, Sf, A, dS, dA = arc_series(th * th, _M_SERIES, _LIMIT)
        f1 = hh * hh * A
        s = hh * Sf
        f1z = hh**4 * dA
        sz = hh**3 * dS
        lx = bb * f1
        dbx = f1 + 2 * bb * bb * f1z
        dbz = 2 * bb * sz
        dhx = bb * s
        xx = xx + (cP * lx + sP * s)
        zz = zz + (-sP * lx + cP * s)
        tp = tp + th
        out[0, a] = xx
        out[1, a] = zz
        out[2, a] = tp
        out[3, a] = cP * dbx + sP * dbz
        out[4, a] = -sP * dbx + cP * dbz
        out[5, a] = cP * dhx + sP * C
        out[6, a] = -sP * dhx + cP * C
        sn = th * Sf  # sin th
        cP, sP = cP * C - sP * sn, sP * C + cP * sn
        out[cs, a] = cP
        out[cs + 1, a] = sP


@njit
def residual_recurrent(
    x, o, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, core, cw, rod, rw, sw
):  # fmt: skip
    """:func:`residual_real` with the chains' cos, sin by recurrence (:func:`_chain_recurrent`) and
    the stations reading them (the rows of
    :func:`~vp_model.kernels.coupled_stages.hole_compatibility` and ``multiplier_wrenches``):
    no transcendental call; ``core`` (TRIG_ROWS, S) and ``rod`` (TRIG_ROWS, A) work."""
    S = Lc.size
    _chain_recurrent(x, Lc, S, 0.0, core, 9)
    for k in range(S):
        cw[0, k] = mass[k] * g[0]
        cw[1, k] = mass[k] * g[2]
        cw[2, k] = 0.0
    for j in range(rx.size):
        e = end[j]
        na = e * m
        xr = rx[j]
        for a in range(na):
            rod[7, a] = x[curv[j, a]]
            rod[8, a] = x[lenx[j, a // m]] / m
        _chain_recurrent(rod[7], rod[8], na, xr, rod, 9)
        for a in range(na):
            rw[0, a] = 0.0
            rw[1, a] = 0.0
            rw[2, a] = 0.0
        for k in range(e):
            a = (k + 1) * m - 1
            d = df[k]
            cT = core[9, d]
            sT = core[10, d]
            rwx = xr * cT
            rwz = -xr * sT
            o[ptx[j, k]] = rod[0, a] - (core[0, d] + rwx)
            o[ptz[j, k]] = rod[1, a] - (core[1, d] + rwz)
            mux = x[ptx[j, k]]
            muz = x[ptz[j, k]]
            mt = 0.0
            if tan0[j, k] >= 0:
                cr = rod[9, a]
                sr = rod[10, a]
                o[tan0[j, k]] = sr * cT - cr * sT
                mt = x[tan0[j, k]] * (cr * cT + sr * sT)
            rw[0, a] = mux
            rw[1, a] = muz
            rw[2, a] = mt
            cw[0, d] -= mux
            cw[1, d] -= muz
            cw[2, d] -= (rwz * mux - rwx * muz) + mt
        rod_forces(o, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, rod, rw, sw)
    core_forces(x, o, Lc, kstiff, core, cw, sw)

"""The coupled contact's planar residual and exact Jacobian in one compiled call (numba).

:meth:`vp_model.coupled.system.CoupledSystem.residual_and_jacobian` in the x-z plane, with
the same complex-step colouring (one lane per core coordinate, one lane per rod unknown
shared by all rods, the multiplier columns and the core rows x rod columns from the
structure: d R_x / d mu = (d c / d x)^T, d R_core / d x_rod = (d R_rod / d q)^T), but each
lane computes only what its perturbation changes:

* the arc-local quantities (the series of :func:`~vp_model.kernels.coupled_stages.arc_series`:
  the chord and its partials in the arc's own frame, :func:`arc_local`) are formed once per
  arc at the real point and recomputed only for the perturbed arcs (one core arc; one rod arc,
  or the ``m`` arcs of a perturbed span length);
* a core lane leaves the rods' chains at their real values, a rod lane the core's chain, and
  a rod lane forms only its rods' rows (the core rows of rod columns come from the symmetry).

So a Jacobian costs about the arithmetic of one residual per lane, without a series per arc.
A rod lane also continues the rod's chain from its first perturbed arc only (the arcs before
it are the real ones, :func:`place_chain_from`), and every lane takes the cosines and sines of
the disk frames' and the rods' station angles once, where they change
(:mod:`vp_model.kernels.coupled_lanes`: the same values to the bit, a third of the
transcendental calls of the stages' complex ``cos``/``sin`` in each stage).
Complex lanes only: the real residual is lane 0 (a complex lane with zero imaginary part has
the real lane's values; one specialisation to compile).  The stages are the twins of
:mod:`vp_model.kernels.coupled_stages` (:func:`place_chain` is
:func:`~vp_model.kernels.coupled_stages.arc_chain` split into :func:`arc_local` and the
rotation by the parent angle, Eqs. (9), (13), (15) in the plane).  Units: SI.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import _SERIES, _SERIES_LIMIT
from .coupled_lanes import chain_from, cos_sin, station_rows
from .coupled_stages import (
    CORE_ROWS,
    ROD_ROWS,
    arc_series,
    core_forces,
    rod_forces,
)
from .jit import njit

__all__ = ["LOCAL_ROWS", "arc_local", "place_chain", "place_chain_from", "residual_jacobian", "residual_lane0"]

#: rows of the arc-local work arrays: l_x, s (chord, m), d/d beta (x, z; m^2), d/d h of x (-),
#: cos theta (-), theta (rad)
LOCAL_ROWS = 7


@njit
def arc_local(b, h, loc, a):
    """The arc-local chord and partials of an arc of curvature ``b`` (1/m) and length ``h``
    (m) into column ``a`` of ``loc`` (7, A) (real or complex): l_x = (1 - cos) / b, s = sin / b, d/d beta
    (x, z), d/d h of x, cos theta, theta = b h (as
    :func:`~vp_model.kernels.coupled_stages.arc_kinematics` before the rotation)."""
    th = b * h
    C, Sf, A, dS, dA = arc_series_c(th * th)
    h2 = h * h
    f1 = h2 * A
    s = h * Sf
    f1z = h2 * h2 * dA
    sz = h2 * h * dS
    loc[0, a] = b * f1
    loc[1, a] = s
    loc[2, a] = f1 + 2 * b * b * f1z
    loc[3, a] = 2 * b * sz
    loc[4, a] = b * s
    loc[5, a] = C
    loc[6, a] = th


#: the Taylor coefficients of :data:`vp_model.kinematics._SERIES` and their limit on theta^2
#: (compile-time constants of :func:`arc_series_c`)
_M_SERIES = np.ascontiguousarray(_SERIES, dtype=float)
_LIMIT = float(_SERIES_LIMIT)


@njit
def arc_series_c(w):
    """:func:`~vp_model.kernels.coupled_stages.arc_series` (C, S, A, dS/dw, dA/dw, with the module's
    series constants) of a complex-step lane's w = a + i b, b of the order of the step (1e-30) times
    a derivative: f(a) + i b f'(a) of each, the real series once and their derivatives in w (dC/dw =
    -S/2; d2S/dw2, d2A/dw2 by the Taylor rows' derivatives below the limit, by the closed forms'
    above it, which lose ~eps / w^2 < 1e-13 relative there).  The complex evaluation to first order
    in b; b^2 is ~1e-60 and below round-off, so the lanes' imaginary parts agree to round-off, for a
    real series instead of a complex one (complex sqrt, cos, sin and division; the complex
    specialisation also took ~2.5 s of cold compilation)."""
    a = w.real
    b = w.imag
    C, S, A, dS, dA = arc_series(a, _M_SERIES, _LIMIT)
    if abs(a) < _LIMIT:
        d2S = d2A = 0.0
        p = 1.0
        for j in range(1, _M_SERIES.shape[0]):
            d2S += j * p * _M_SERIES[j, 4]
            d2A += j * p * _M_SERIES[j, 5]
            p = p * a
    else:
        d2S = (-0.5 * S - dS) / (2.0 * a) - dS / a
        d2A = (0.5 * dS - dA) / a - dA / a
    return (
        complex(C, -0.5 * S * b),
        complex(S, dS * b),
        complex(A, dA * b),
        complex(dS, d2S * b),
        complex(dA, d2A * b),
    )


@njit
def place_chain(loc, n, x0, out):
    """A planar chain of ``n`` arcs of the arc-local quantities ``loc`` (7, n) (:func:`arc_local`)
    from (x0, 0) along z0: ``out`` (>= 7, n) <- arc-end x, z (m), cumulative angle (rad),
    P_beta x, z (m^2), P_h x, z (-), as :func:`~vp_model.kernels.coupled_stages.arc_chain`."""
    zero = loc[0, 0] * 0.0
    tp = zero
    xx = x0 + zero
    zz = zero
    for a in range(n):
        cP = np.cos(tp)
        sP = np.sin(tp)
        lx = loc[0, a]
        s = loc[1, a]
        xx = xx + (cP * lx + sP * s)
        zz = zz + (-sP * lx + cP * s)
        tp = tp + loc[6, a]
        out[0, a] = xx
        out[1, a] = zz
        out[2, a] = tp
        out[3, a] = cP * loc[2, a] + sP * loc[3, a]
        out[4, a] = -sP * loc[2, a] + cP * loc[3, a]
        out[5, a] = cP * loc[4, a] + sP * loc[5, a]
        out[6, a] = -sP * loc[4, a] + cP * loc[5, a]


@njit
def place_chain_from(loc, a_start, n, x0, base, out):
    """:func:`place_chain` from arc ``a_start`` on: the arcs before it (unchanged) copied from
    ``base`` (>= 7, n), the chain of the same arcs at the real point, and the chain continued
    from its end of arc ``a_start - 1`` (the same recurrence, so the same values to the bit).
    A rod column's lane moves the rod's chain from its first perturbed arc on only."""
    if a_start <= 0:
        place_chain(loc, n, x0, out)
        return
    for a in range(a_start):
        for rr in range(7):
            out[rr, a] = base[rr, a]
    xx = base[0, a_start - 1]
    zz = base[1, a_start - 1]
    tp = base[2, a_start - 1]
    for a in range(a_start, n):
        cP = np.cos(tp)
        sP = np.sin(tp)
        lx = loc[0, a]
        s = loc[1, a]
        xx = xx + (cP * lx + sP * s)
        zz = zz + (-sP * lx + cP * s)
        tp = tp + loc[6, a]
        out[0, a] = xx
        out[1, a] = zz
        out[2, a] = tp
        out[3, a] = cP * loc[2, a] + sP * loc[3, a]
        out[4, a] = -sP * loc[2, a] + cP * loc[3, a]
        out[5, a] = cP * loc[4, a] + sP * loc[5, a]
        out[6, a] = -sP * loc[4, a] + cP * loc[5, a]


@njit
def _rod_locals(xl, j, curv, lenx, m, na, rod, loc, a0, a1):
    """Rod ``j``'s beta, h rows of ``rod`` from the lane ``xl`` and its arc locals for the arcs
    a0 <= a < a1 (the others are left as they are)."""
    for a in range(na):
        rod[7, a] = xl[curv[j, a]]
        rod[8, a] = xl[lenx[j, a // m]] / m
    for a in range(a0, a1):
        arc_local(rod[7, a], rod[8, a], loc, a)


@njit
def residual_lane0(
    xl, o, locc, core0, locr, rod0, cw, rw, sw, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx,
    ptx, ptz, tan0,
):  # fmt: skip
    """The residual ``o`` (n,) at the (complex, zero imaginary part) point ``xl`` (n,): the arc
    locals ``locc`` (7, S), ``locr`` (R, 7, A) and the chains ``core0`` (7, S), ``rod0`` (R, 9, A)
    of every arc on the way (the Jacobian's lanes start from them); ``cw``, ``rw``, ``sw`` work."""
    S = Lc.size
    for i in range(o.size):
        o[i] = 0.0
    for k in range(S):
        arc_local(xl[k], Lc[k] + 0j, locc, k)
    place_chain(locc, S, 0.0, core0)
    for j in range(rx.size):
        na = end[j] * m
        _rod_locals(xl, j, curv, lenx, m, na, rod0[j], locr[j], na - na, na)  # (a runtime 0: not a literal)
        place_chain(locr[j], na, rx[j], rod0[j])
    _lane(
        xl, o, core0, rod0, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, cw,
        rw, sw, True,
    )  # fmt: skip


@njit
def residual_jacobian(
    x,
    r,
    J,
    want_j,
    h,
    T,
    g,
    phi,
    has_phi,
    Lc,
    mass,
    kstiff,
    df,
    rx,
    ei,
    end,
    m,
    curv,
    lenx,
    ptx,
    ptz,
    tan0,
    blk,
    pad,
    npr,
):
    """r (n,) and, if ``want_j`` is 1, the exact Jacobian J (n, n) of the planar KKT residual at
    real x (n,); ``want_j`` 0: the residual alone; 2: the residual and only each rod's
    compatibility rows x its primal columns of J (the statics' start, the least squares of
    :meth:`vp_model.kernels.coupled_fast.PlanarCoupledFast.multipliers`; the rest of J is not
    written); ``h`` the complex step.  ``blk``, ``pad`` (R, nb): the rods' blocks (their
    primal columns first, then their constraint rows; :attr:`CoupledSystem.blk`), ``npr`` the
    number of primal unknowns (the multipliers follow); the rest as
    :func:`vp_model.kernels.coupled.planar_residual`."""
    n = x.size
    S = Lc.size
    R = rx.size
    A_max = curv.shape[1]
    ct = np.complex128
    xl = np.empty(n, ct)
    for i in range(n):
        xl[i] = x[i]
    o = np.zeros(n, ct)
    core0 = np.empty((CORE_ROWS, S), ct)
    core = np.empty((CORE_ROWS, S), ct)
    locc = np.empty((LOCAL_ROWS, S), ct)
    rod0 = np.empty((R, ROD_ROWS, max(A_max, 1)), ct)
    rod = np.empty((ROD_ROWS, max(A_max, 1)), ct)
    locr = np.empty((R, LOCAL_ROWS, max(A_max, 1)), ct)
    lw = np.empty((LOCAL_ROWS, max(A_max, 1)), ct)
    cw = np.empty((3, S), ct)
    rw = np.empty((3, max(A_max, 1)), ct)
    sw = np.empty((3, max(S, A_max)), ct)
    # lane 0: the real point (locals of every arc, chains, residual)
    residual_lane0(
        xl, o, locc, core0, locr, rod0, cw, rw, sw, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv,
        lenx, ptx, ptz, tan0,
    )  # fmt: skip
    for i in range(n):
        r[i] = o[i].real
    if want_j == 0:
        return
    full = want_j == 1
    for i in range(n if full else 0):
        for c in range(n):
            J[i, c] = 0.0
    # the cosines and sines of the disk frames' and the rods' station angles at the real point
    e_max = tan0.shape[1]
    ctr0 = np.empty((2, S), ct)
    ctr = np.empty((2, S), ct)
    rtr0 = np.empty((R, 2, max(e_max, 1)), ct)
    rtr = np.empty((2, max(e_max, 1)), ct)
    for k in range(S):
        ctr0[0, k], ctr0[1, k] = cos_sin(core0[2, k])
    yes = S >= 0  # runtime flags and zero (a literal argument compiles a function once per value)
    no = not yes
    i0 = S - S
    for j in range(R):  # the rods' station cos, sin (their compatibility rows again: the same)
        station_rows(o, xl, j, end[j], m, df, rx[j], core0, ctr0, rod0[j], rtr0[j], ptx, ptz, tan0, i0, yes, rw, cw, no,
                     no)  # fmt: skip
    # core lanes: column k of every row (the core's chain from arc k on; the rods real)
    zero = xl[0] * 0.0
    for k in range(S if full else 0):
        xl[k] = x[k] + 1j * h
        arc_local(xl[k], Lc[k] + 0j, locc, k)
        chain_from(locc, k, S, 0.0, core0, core)
        for kk in range(S):
            if kk < k:
                ctr[0, kk] = ctr0[0, kk]
                ctr[1, kk] = ctr0[1, kk]
            else:
                ctr[0, kk], ctr[1, kk] = cos_sin(core[2, kk])
        for i in range(n):
            o[i] = 0.0
        for kk in range(S):  # gravity of the lumped frames
            cw[0, kk] = mass[kk] * g[0] + zero
            cw[1, kk] = mass[kk] * g[2] + zero
            cw[2, kk] = zero
        for j in range(R):
            e = end[j]
            station_rows(o, xl, j, e, m, df, rx[j], core, ctr, rod0[j], rtr0[j], ptx, ptz, tan0, i0, no, rw, cw, yes,
                         yes)  # fmt: skip
            rod_forces(o, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, rod0[j], rw, sw)
        core_forces(xl, o, Lc, kstiff, core, cw, sw)
        for i in range(n):
            J[i, k] = o[i].imag / h
        xl[k] = x[k]
        arc_local(xl[k], Lc[k] + 0j, locc, k)
    # rod lanes: column blk[j, i] of rod j's rows, every rod at once (the rod's chain from its
    # first perturbed arc a0 on, its stations from k0 = a0 // m on; the core real)
    nb = blk.shape[1]
    for i in range(nb):
        any_col = False
        for j in range(R):
            if not pad[j, i] and i < end[j] * m + end[j]:
                xl[blk[j, i]] = x[blk[j, i]] + 1j * h
                any_col = True
        if not any_col:
            continue
        for ii in range(n):
            o[ii] = 0.0
        for j in range(R):
            e = end[j]
            na = e * m
            if pad[j, i] or i >= na + e:
                continue
            a0, a1 = (i, i + 1) if i < na else ((i - na) * m, (i - na + 1) * m)
            k0 = a0 // m
            for rr in range(LOCAL_ROWS):
                for a in range(a0, a1):
                    lw[rr, a - a0] = locr[j, rr, a]
            _rod_locals(xl, j, curv, lenx, m, na, rod, locr[j], a0, a1)
            chain_from(locr[j], a0, na, rx[j], rod0[j], rod)  # the arcs before a0 are real
            for kk in range(k0):
                rtr[0, kk] = rtr0[j, 0, kk]
                rtr[1, kk] = rtr0[j, 1, kk]
            # rows before k0: 0 (unchanged); with the Jacobian the station wrenches and rod rows
            station_rows(o, xl, j, e, m, df, rx[j], core0, ctr0, rod, rtr, ptx, ptz, tan0, k0, yes, rw, cw, full, no)
            if full:
                rod_forces(o, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, rod, rw, sw)
            for rr in range(LOCAL_ROWS):  # the real locals back
                for a in range(a0, a1):
                    locr[j, rr, a] = lw[rr, a - a0]
            col = blk[j, i]
            for q in range(0 if full else na + e, nb):
                if not pad[j, q]:
                    J[blk[j, q], col] = o[blk[j, q]].imag / h
            xl[col] = x[col]
    if not full:
        return
    # core rows x rod primal columns: the transpose of rod primal rows x core columns
    for j in range(R):
        np_j = end[j] * m + end[j]
        for q in range(np_j):
            c = blk[j, q]
            for k in range(S):
                J[k, c] = J[c, k]
    # multiplier columns: (dc/dx)^T
    for i in range(npr, n):
        for c in range(npr):
            J[c, i] = J[i, c]


@njit
def _lane(
    xl,
    o,
    core,
    rods,
    T,
    g,
    phi,
    has_phi,
    Lc,
    mass,
    kstiff,
    df,
    rx,
    ei,
    end,
    m,
    curv,
    lenx,
    ptx,
    ptz,
    tan0,
    cw,
    rw,
    sw,
    with_core,
):
    """One lane's rows from given chains: the rods' rows and constraints, then the core rows
    (the stations by :func:`~vp_model.kernels.coupled_lanes.station_rows`: the values of
    :func:`~vp_model.kernels.coupled_stages.hole_compatibility` and
    :func:`~vp_model.kernels.coupled_stages.multiplier_wrenches`, each cosine and sine once)."""
    S = Lc.size
    zero = xl[0] * 0.0
    ctr = np.empty((2, S), np.complex128)
    rtr = np.empty((2, max(tan0.shape[1], 1)), np.complex128)
    for k in range(S):
        ctr[0, k], ctr[1, k] = cos_sin(core[2, k])
    yes = S >= 0  # a runtime flag and zero (a literal argument compiles a function once per value)
    i0 = S - S
    for k in range(S):  # gravity of the lumped frames
        cw[0, k] = mass[k] * g[0] + zero
        cw[1, k] = mass[k] * g[2] + zero
        cw[2, k] = zero
    for j in range(rx.size):
        e = end[j]
        rod = rods[j]
        station_rows(o, xl, j, e, m, df, rx[j], core, ctr, rod, rtr, ptx, ptz, tan0, i0, yes, rw, cw, yes, yes)
        rod_forces(o, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, rod, rw, sw)
    if with_core:
        core_forces(xl, o, Lc, kstiff, core, cw, sw)

"""The planar Jacobian's lanes with their angles' cosines and sines computed once (numba).

:func:`vp_model.kernels.coupled_jacobian.residual_jacobian` runs one complex-step lane per
core coordinate and per rod unknown.  The stages of :mod:`vp_model.kernels.coupled_stages`
take the cosine and sine of the disk angles and of the rods' angles at every station anew in
each stage and each lane (complex ``numpy.cos``: four transcendental calls each), though a rod
lane leaves the core (its disks' angles) real and a core lane leaves the rods real.  The
functions here are those stages with the cosines and sines passed in, formed once per lane
where they change (:func:`cos_sin`, two real calls for a complex-step argument):

=============================  ===========================================================
function                       the stage it equals (to the bit, signed zeros aside)
=============================  ===========================================================
:func:`cos_sin`                ``numpy.cos(z)``, ``numpy.sin(z)`` of numba's complex
                               (cmath) implementation for finite z (two real calls for
                               |Im z| < 1e-9: cosh = 1, sinh = identity there)
:func:`chain_from`             :func:`~vp_model.kernels.coupled_jacobian.place_chain_from`
:func:`station_rows`           :func:`~vp_model.kernels.coupled_stages.hole_compatibility`
                               and :func:`~vp_model.kernels.coupled_stages.multiplier_wrenches`
                               (with the stations' cos, sin of the rod's angle)
=============================  ===========================================================

The tests hold each to its stage on random complex lanes.  Units: SI.
"""

from __future__ import annotations

import math

from .jit import njit

__all__ = ["chain_from", "cos_sin", "station_rows"]


@njit
def cos_sin(z):
    """(cos z, sin z) of a complex z as numba's ``numpy.cos``/``numpy.sin`` give them: cos z =
    cosh(-b + i a) = (cos a cosh b, sin a sinh(-b)), sin z = (sin a cosh b, -(cos a sinh(-b)))
    for z = a + i b (numba's formulas for finite z, without its special cases for infinities),
    with cosh b = 1 and sinh(-b) = -b exactly in floating point when |b| < 1e-9 (the complex
    step: two real calls instead of four)."""
    a = z.real
    b = z.imag
    c = math.cos(a)
    s = math.sin(a)
    if abs(b) < 1e-9:
        return complex(c, s * (-b)), complex(s, -(c * (-b)))
    ch = math.cosh(-b)
    sh = math.sinh(-b)
    return complex(c * ch, s * sh), complex(s * ch, -(c * sh))


@njit
def chain_from(loc, a_start, n, x0, base, out):
    """:func:`~vp_model.kernels.coupled_jacobian.place_chain_from` with :func:`cos_sin`: the
    chain of ``n`` arcs of the locals ``loc`` (7, n) from arc ``a_start`` on, the arcs before it
    copied from ``base``; from (x0, 0) along z0 when ``a_start`` is 0."""
    zero = loc[0, 0] * 0.0
    if a_start <= 0:
        xx = x0 + zero
        zz = zero
        tp = zero
    else:
        for a in range(a_start):
            for rr in range(7):
                out[rr, a] = base[rr, a]
        xx = base[0, a_start - 1]
        zz = base[1, a_start - 1]
        tp = base[2, a_start - 1]
    for a in range(max(a_start, 0), n):
        cP, sP = cos_sin(tp)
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
def station_rows(o, x, j, e, m, df, xr, core, ctr, rod, rtr, ptx, ptz, tan0, k0, trig, rw, cw, wrench, with_core):
    """Rod ``j``'s station terms with the disk frames' cos, sin ``ctr`` (2, S) given: with
    ``trig``, ``rtr`` (2, e) <- cos, sin of the rod's angle rod[2] at its stations k >= ``k0``
    (the end of span k, arc (k + 1) m - 1; the others as given); its compatibility rows at the
    stations k >= k0 (:func:`~vp_model.kernels.coupled_stages.hole_compatibility`, the earlier
    rows left as they are); with ``wrench`` the multipliers as station wrenches ``rw`` (3, e m)
    and, with ``with_core``, their reactions on the core added to ``cw`` (3, S)
    (:func:`~vp_model.kernels.coupled_stages.multiplier_wrenches`)."""
    for k in range(k0 if trig else e, e):
        c, s = cos_sin(rod[2, (k + 1) * m - 1])
        rtr[0, k] = c
        rtr[1, k] = s
    for k in range(k0, e):
        a = (k + 1) * m - 1
        d = df[k]
        cT = ctr[0, d]
        sT = ctr[1, d]
        o[ptx[j, k]] = rod[0, a] - (core[0, d] + xr * cT)
        o[ptz[j, k]] = rod[1, a] - (core[1, d] + (-xr * sT))
        if tan0[j, k] >= 0:
            o[tan0[j, k]] = rtr[1, k] * cT - rtr[0, k] * sT
    if not wrench:
        return
    zero = x[0] * 0.0
    for a in range(e * m):
        rw[0, a] = zero
        rw[1, a] = zero
        rw[2, a] = zero
    for k in range(e):
        a = (k + 1) * m - 1
        d = df[k]
        cT = ctr[0, d]
        sT = ctr[1, d]
        mux = x[ptx[j, k]]
        muz = x[ptz[j, k]]
        mt = zero
        if tan0[j, k] >= 0:
            mt = x[tan0[j, k]] * (rtr[0, k] * cT + rtr[1, k] * sT)
        rw[0, a] = mux
        rw[1, a] = muz
        rw[2, a] = mt
        if with_core:
            rwx = xr * cT
            rwz = -xr * sT
            cw[0, d] -= mux
            cw[1, d] -= muz
            cw[2, d] -= (rwz * mux - rwx * muz) + mt

"""The coupled contact's planar KKT residual, compiled (numba): assembly, chord loop, kernel.

:meth:`vp_model.coupled.system.CoupledSystem.residual` in the x-z plane, lane by lane with
no numpy temporaries.  One lane of :func:`planar_residual` runs the stages of
:mod:`vp_model.kernels.coupled_stages` (re-exported here), each a module-level compiled
function with a numpy twin that the tests hold it to (round-off,
``tests/test_kernel_stages_coupled.py``): the core chain (:func:`core_chain`), then per rod
its arc chain (:func:`rod_chain`), the hole compatibility rows (:func:`hole_compatibility`),
the multipliers as wrenches (:func:`multiplier_wrenches`) and the rod rows
(:func:`rod_forces`), and last the core rows (:func:`core_forces`).

Real lanes and complex-step lanes (the Jacobian's) share the code (numba compiles each
function per dtype).  :func:`chord_iterations` is the condensed rods' inner loop of the
coupled dynamics (:class:`vp_model.coupled.dynamics.CondensedRods`).  A ``numpy`` backend
(:mod:`vp_model.backend`) keeps the numpy path.  Units: SI (m, rad, N, N m).
"""

from __future__ import annotations

import time

import numpy as np

from ..kinematics import _SERIES, _SERIES_LIMIT
from .coupled_stages import (
    CORE_ROWS,
    ROD_ROWS,
    arc_chain,
    arc_kinematics,
    arc_series,
    core_chain,
    core_forces,
    hole_compatibility,
    multiplier_wrenches,
    rod_chain,
    rod_forces,
    suffix_wrench,
)
from .jit import njit

__all__ = [
    "CORE_ROWS",
    "ROD_ROWS",
    "PlanarCoupledKernel",
    "arc_chain",
    "arc_kinematics",
    "arc_series",
    "chord_iterations",
    "compile_seconds",
    "core_chain",
    "core_forces",
    "hole_compatibility",
    "kernel_for",
    "multiplier_wrenches",
    "planar_residual",
    "rod_chain",
    "rod_forces",
    "suffix_wrench",
]

#: wall seconds of the first calls in this process (compile or on-disk cache load)
_COMPILE_S: dict = {}


def compile_seconds() -> dict:
    """Wall seconds of the first call of each kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


@njit
def planar_residual(
    X, out, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, M, limit
):
    """R(X) (B, n) into ``out``: the stages of :mod:`vp_model.kernels.coupled_stages`, lane by lane.

    ``T`` (R,) backbone tensions (N), ``g`` (3,) gravity (m/s^2), ``phi`` (R, e) friction (N)
    if ``has_phi``; the rest is :class:`PlanarCoupledKernel`'s ``args`` (the system's layout)."""
    nl = X.shape[0]
    S = Lc.size
    A_max = curv.shape[1]
    core = np.empty((CORE_ROWS, S), X.dtype)
    cw = np.empty((3, S), X.dtype)
    rod = np.empty((ROD_ROWS, A_max), X.dtype)
    rw = np.empty((3, A_max), X.dtype)
    sw = np.empty((3, max(S, A_max)), X.dtype)
    for ln in range(nl):
        x = X[ln]
        o = out[ln]
        core_chain(x, Lc, M, limit, core)
        zero = x[0] * 0.0
        for k in range(S):  # gravity of the lumped frames
            cw[0, k] = mass[k] * g[0]
            cw[1, k] = mass[k] * g[2]
            cw[2, k] = zero
        for j in range(rx.size):
            e = end[j]
            rod_chain(x, j, rx[j], curv, lenx, m, e * m, M, limit, rod)
            hole_compatibility(o, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0)
            multiplier_wrenches(x, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0, rw, cw)
            rod_forces(o, j, e, m, T[j], phi, has_phi, ei[j], curv, lenx, rod, rw, sw)
        core_forces(x, o, Lc, kstiff, core, cw, sw)
    return out


@njit
def chord_iterations(
    X1,
    r1,
    Kinv,
    blk,
    pad,
    rod_row,
    scale,
    tol,
    rate,
    max_it,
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
    M,
    limit,
):
    """Chord iterations on the rod blocks with fixed K_yy^-1 (the condensed rods' inner loop):
    x <- x - K_yy^-1 r_y until the scaled rod residual is below ``tol`` (1) or drops by less
    than ``rate`` (0); the iteration count.  ``X1`` (1, n) is updated in place, ``r1`` (1, n)
    holds the residual of its last state."""
    x = X1[0]
    R, nb = blk.shape
    res_old = np.inf
    ry = np.empty(nb)
    for it in range(max_it):
        planar_residual(
            X1, r1, T, g, phi, has_phi, Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, M, limit
        )
        r = r1[0]
        res = 0.0
        for i in range(r.size):
            if rod_row[i]:
                v = abs(r[i]) / scale[i]
                if not v <= res:  # (NaN propagates)
                    res = v
        if res <= tol:
            return 1, it
        if not res < rate * res_old:
            return 0, it
        res_old = res
        for j in range(R):
            for i in range(nb):
                ry[i] = 0.0 if pad[j, i] else r[blk[j, i]]
            for i in range(nb):
                if not pad[j, i]:
                    acc = 0.0
                    for k in range(nb):
                        acc += Kinv[j, i, k] * ry[k]
                    x[blk[j, i]] -= acc
    return 0, max_it


def planar_layout(sysm) -> tuple:
    """The planar system's layout as the compiled kernels take it (contiguous, typed): Lc (m), mass,
    kstiff, df, rx (m), ei (N m^2), end, m, curv, lenx, ptx, ptz, tan0 (the index maps of
    :class:`~vp_model.coupled.system.CoupledSystem`); shared by :class:`PlanarCoupledKernel` and
    :class:`vp_model.kernels.coupled_fast.PlanarCoupledFast`."""
    fr = sysm.frames
    c = np.ascontiguousarray
    return (
        c(fr.lengths_m, dtype=float),
        c(sysm.mass, dtype=float),
        c(sysm.core_stiff, dtype=float),
        c(fr.disk_frames[: sysm.e_max], dtype=np.int64),
        c(sysm.r_loc[:, 0], dtype=float),
        c(sysm.rod_ei, dtype=float),
        c(sysm.end_disk, dtype=np.int64),
        int(sysm.m),
        c(sysm.curv_idx[..., 0], dtype=np.int64),
        c(sysm.len_idx, dtype=np.int64),
        c(sysm.pt_idx[..., 0], dtype=np.int64),
        c(sysm.pt_idx[..., 2], dtype=np.int64),
        c(sysm.tan_idx[..., 0], dtype=np.int64),
    )


class PlanarCoupledKernel:
    """The compiled planar residual of one :class:`~vp_model.coupled.system.CoupledSystem`."""

    def __init__(self, sysm):
        if not sysm.planar:
            raise ValueError("PlanarCoupledKernel: the system must be the planar reduction")
        R, e_max = sysm.R, sysm.e_max
        self.n = sysm.n
        self.e_max = e_max
        #: the layout arguments of :func:`planar_residual` after (X, out, T, g, phi, has_phi):
        #: Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, M, limit
        self.args = planar_layout(sysm) + (np.ascontiguousarray(_SERIES, dtype=float), float(_SERIES_LIMIT))
        self._nophi = np.zeros((R, max(e_max, 1)))
        if "coupled_planar_residual" not in _COMPILE_S:
            X = np.zeros((1, self.n))
            t0 = time.perf_counter()
            self.residual(X, np.zeros(R), np.zeros(3), None)
            t1 = time.perf_counter()
            self.residual(X.astype(complex), np.zeros(R), np.zeros(3), None)
            _COMPILE_S["coupled_planar_residual"] = t1 - t0
            _COMPILE_S["coupled_planar_residual_complex"] = time.perf_counter() - t1

    def _phi(self, phi):
        if phi is None:
            return self._nophi, False
        return np.ascontiguousarray(phi, dtype=float), True

    def chord(self, x, tensions, Kinv, blk, pad, rod_row, scale, tol, rate, max_it, phi=None):
        """Compiled chord iterations from x (n,) (see :func:`chord_iterations`): (x, r, converged,
        iterations); ``phi`` (R, e) friction forces (N) or None."""
        X1 = np.array(x, dtype=float).reshape(1, -1)
        r1 = np.zeros_like(X1)
        ph, has = self._phi(phi)
        ok, it = chord_iterations(
            X1,
            r1,
            Kinv,
            blk,
            pad,
            rod_row,
            scale,
            float(tol),
            float(rate),
            int(max_it),
            np.ascontiguousarray(tensions, dtype=float),
            np.zeros(3),
            ph,
            has,
            *self.args,
        )
        return X1[0], r1[0], bool(ok), int(it)

    def residual(self, X, tensions, gravity, phi=None) -> np.ndarray:
        """R(X) (B, n) for X (B, n) real or complex, as :meth:`CoupledSystem.residual`."""
        X = np.ascontiguousarray(X)
        if X.dtype != np.complex128:
            X = X.astype(np.float64, copy=False)
        out = np.zeros(X.shape, dtype=X.dtype)
        T = np.ascontiguousarray(tensions, dtype=float)
        g = np.ascontiguousarray(gravity, dtype=float)
        ph, has = self._phi(phi)
        return planar_residual(X, out, T, g, ph, has, *self.args)


def kernel_for(sysm):
    """The compiled planar kernel for ``sysm``, or None (spatial systems have none).

    The caller has decided the backend (:mod:`vp_model.backend`)."""
    if not sysm.planar:
        return None
    return PlanarCoupledKernel(sysm)

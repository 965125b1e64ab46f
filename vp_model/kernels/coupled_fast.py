"""The compiled planar Newton of the coupled contact, as the statics and the dynamics call it.

:class:`PlanarCoupledFast` holds one planar :class:`~vp_model.coupled.system.CoupledSystem`'s
layout for :func:`vp_model.kernels.coupled_jacobian.residual_jacobian` (residual and exact
Jacobian in one call), the block-arrow step (:func:`vp_model.kernels.coupled_newton.block_step`),
the damped Newton loop (:meth:`PlanarCoupledFast.newton`, in Python on those calls:
:func:`vp_model.kernels.coupled_newton.newton_planar`, the same loop compiled, is not used:
~30 s more cold compilation, measured) and the condensed rods' chord iterations
(:func:`vp_model.kernels.coupled_chord.chord_planar`).  Cold compilation: these three
kernels, all on the residual's complex specialisation (no real one); the start's least squares
and the result's core frames are numpy (a compiled least squares cost ~2 s cold for ~0.1 ms per
start).  Built by :func:`fast_for` on the ``numba`` backend for planar systems with rods; the
statics use it without tendons or tip loads (the compiled residual has no tendon terms).
Units: SI.
"""

from __future__ import annotations

import time

import numpy as np

from ..kinematics import series_functions
from ..newton import COMPLEX_STEP
from .coupled import planar_layout
from .coupled_jacobian import residual_jacobian
from .coupled_newton import (
    CONVERGED,
    FLOOR,
    LINE_SEARCH,
    MAX_ITERATIONS,
    SINGULAR,
    block_step,
)

__all__ = ["PlanarCoupledFast", "compile_seconds", "core_frames", "fast_for"]

_COMPILE_S: dict = {}
_NO_KINV = np.zeros((0, 1, 1))
_NO_G = np.zeros(3)


def compile_seconds() -> dict:
    """Wall seconds of the first call of each kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


class PlanarCoupledFast:
    """Residual, Jacobian and Newton of one planar coupled system, compiled."""

    def __init__(self, sysm):
        if not sysm.planar or sysm.R == 0:
            raise ValueError("PlanarCoupledFast: a planar coupled system with rods")
        c = np.ascontiguousarray
        self.sysm = sysm
        self.n = sysm.n
        #: Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0, blk, pad, n_primal
        self.args = planar_layout(sysm) + (
            c(sysm.blk, dtype=np.int64),
            c(sysm.blk_pad, dtype=np.bool_),
            int(sysm.n_primal),
        )
        self.scale = c(sysm.row_scale, dtype=float)
        self._np_rows = np.array([len(cc) for cc in sysm.rod_cols], dtype=np.int64)
        self._nophi = np.zeros((sysm.R, max(sysm.e_max, 1)))
        self._r = np.zeros(self.n)
        self._J = np.zeros((self.n, self.n))
        if "coupled_residual_jacobian" not in _COMPILE_S:
            t0 = time.perf_counter()
            self.residual_and_jacobian(np.zeros(self.n), np.zeros(sysm.R), np.zeros(3))
            _COMPILE_S["coupled_residual_jacobian"] = time.perf_counter() - t0

    def _phi(self, phi):
        if phi is None:
            return self._nophi, False
        return np.ascontiguousarray(phi, dtype=float), True

    def residual_and_jacobian(self, x, tensions, gravity, phi=None, jacobian: bool = True):
        """(r (n,), J (n, n) or None) at real x, as :meth:`CoupledSystem.residual_and_jacobian`."""
        r = np.empty(self.n)
        J = np.empty((self.n, self.n)) if jacobian else self._J
        ph, has = self._phi(phi)
        residual_jacobian(
            np.ascontiguousarray(x, dtype=float),
            r,
            J,
            bool(jacobian),
            COMPLEX_STEP,
            np.ascontiguousarray(tensions, dtype=float),
            np.ascontiguousarray(gravity, dtype=float),
            ph,
            has,
            *self.args,
        )
        return (r, J) if jacobian else (r, None)

    def residual(self, x, tensions, gravity, phi=None) -> np.ndarray:
        """r (n,) at real x (one lane)."""
        return self.residual_and_jacobian(x, tensions, gravity, phi, jacobian=False)[0]

    def step(self, J, r, kinv: bool = False):
        """(dx, K_yy^-1 (R, nb, nb) or None) with J dx = -r (:meth:`CoupledSystem.newton_step`);
        raises numpy.linalg.LinAlgError if singular."""
        dx = np.empty(self.n)
        s = self.sysm
        K = np.empty((s.R,) + (s.blk.shape[1],) * 2) if kinv else _NO_KINV
        if not block_step(
            np.ascontiguousarray(J), np.ascontiguousarray(r), s.n_core, self.args[13], self.args[14], dx, K
        ):
            raise np.linalg.LinAlgError("singular KKT matrix")
        return dx, (K if kinv else None)

    def chord(self, x, tensions, Kinv, rod_row, tol, rate, max_it, phi=None):
        """Chord iterations from x (n,) with the rod blocks' inverses ``Kinv`` (R, nb, nb), gravity
        off (:func:`vp_model.kernels.coupled_chord.chord_planar`): (x, r, converged, iterations)."""
        from .coupled_chord import chord_planar

        x = np.array(x, dtype=float)
        r = np.empty(self.n)
        ph, has = self._phi(phi)
        a = self.args
        ok, it = chord_planar(
            x, r, np.ascontiguousarray(Kinv), a[13], a[14], rod_row, self.scale, float(tol), float(rate),
            int(max_it), np.ascontiguousarray(tensions, dtype=float), _NO_G, ph, has, *a[:13],
        )  # fmt: skip
        return x, r, bool(ok), int(it)

    def multipliers(self, x, tensions, gravity):
        """x with each rod's multipliers by least squares of its stationarity rows (the statics'
        start, as :func:`vp_model.coupled.statics.initial_guess`), or None if that is singular.
        The residual and Jacobian compiled, the small least squares in numpy (a compiled one
        costs ~2 s of cold compilation for ~0.1 ms per start)."""
        x = np.array(x, dtype=float)
        r, J = self.residual_and_jacobian(x, tensions, gravity)
        s = self.sysm
        for j in range(s.R):
            rows, mult = s.rod_cols[j], s.rod_rows_c[j]
            G = J[np.ix_(rows, mult)]
            try:
                x[mult] = np.linalg.solve(G.T @ G, -(G.T @ r[rows]))
            except np.linalg.LinAlgError:
                return None
        return x if np.all(np.isfinite(x)) else None

    def _loop(self, x, r, J, T, g, phi, tol, max_iterations, max_halvings, with_j0):
        """:func:`vp_model.kernels.coupled_newton.newton_planar`'s loop in Python on the compiled
        residual, Jacobian and block step (a few calls per iteration; the loop compiled costs
        about 30 s of compilation cold, measured, for no measurable gain at 3-5 iterations)."""
        if not with_j0:
            r[:], J[:] = self.residual_and_jacobian(x, T, g, phi)
        res = _norm(r, self.scale)
        for it in range(max_iterations + 1):
            if res <= tol:
                return CONVERGED, it, res
            if it == max_iterations:
                break
            try:
                dx, _ = self.step(J, r)
            except np.linalg.LinAlgError:
                return SINGULAR, it, res
            if not np.all(np.isfinite(dx)):
                return SINGULAR, it, res
            t, ok = 1.0, False
            for _ in range(max_halvings):
                xt = x + t * dx
                rt = self.residual(xt, T, g, phi)
                rest = _norm(rt, self.scale)
                if rest < (1 - 1e-4 * t) * res or (rest < res and t < 1e-3):
                    ok = True
                    break
                t *= 0.5
            if not ok:
                return (FLOOR if res <= 100 * tol else LINE_SEARCH), it, res
            x[:], r[:], res = xt, rt, rest
            if res > tol and it + 1 < max_iterations:  # the Jacobian only where another step follows
                J[:] = self.residual_and_jacobian(x, T, g, phi)[1]
        return MAX_ITERATIONS, max_iterations, res

    def newton(self, x0, tensions, gravity, phi=None, *, tol, max_iterations, max_halvings=30, rJ=None):
        """Damped Newton from x0: (x, converged, iterations, residual, message) as
        :func:`vp_model.coupled.statics.newton_kkt`."""
        x = np.array(x0, dtype=float)
        if rJ is not None:
            r = np.array(rJ[0], dtype=float)
            J = np.array(rJ[1], dtype=float)
        else:
            r, J = np.empty(self.n), np.empty((self.n, self.n))
        code, it, res = self._loop(x, r, J, tensions, gravity, phi, tol, max_iterations, max_halvings, rJ is not None)
        self.last = (r, J)
        res = float(res)
        if code == CONVERGED:
            return x, True, it, res, "converged"
        if code == FLOOR:
            return x, True, it, res, f"converged to the round-off floor (residual {res:.3e} 1/m)"
        if code == LINE_SEARCH:
            return x, False, it, res, f"line search failed (residual {res:.3e} 1/m)"
        if code == SINGULAR:
            return x, False, it, res, f"singular KKT matrix at iteration {it}"
        assert code == MAX_ITERATIONS
        return x, False, max_iterations, res, f"no convergence in {max_iterations} iterations (residual {res:.3e} 1/m)"


def core_frames(beta, lengths):
    """(x, z, theta) (S,) of the planar core chain of curvatures ``beta`` (1/m) on arcs of
    ``lengths`` (m): frame positions (m) and cumulative angles (rad), as
    :func:`vp_model.kinematics.chain_kinematics_planar` and the loop of
    :func:`vp_model.kernels.coupled_jacobian.place_chain` (numpy: nothing to compile)."""
    b = np.asarray(beta, dtype=float)
    L = np.asarray(lengths, dtype=float)
    th = b * L
    _, Sf, A, _, _, _ = series_functions(th * th)
    lx = b * (L * L * A)
    sn = L * Sf
    Th = np.cumsum(th)
    tp = np.concatenate([[0.0], Th[:-1]])
    cP, sP = np.cos(tp), np.sin(tp)
    return np.cumsum(cP * lx + sP * sn), np.cumsum(-sP * lx + cP * sn), Th


def _norm(r, scale) -> float:
    v = float(np.max(np.abs(r) / scale)) if r.size else 0.0
    return v if np.isfinite(v) else np.inf


def fast_for(sysm):
    """The compiled planar Newton of ``sysm`` (cached on the system), or None: numpy backend,
    spatial systems, no rods."""
    k = sysm.__dict__.get("_fast_planar", False)
    if k is False:
        k = None
        if sysm.backend == "numba" and sysm.planar and sysm.R > 0:
            k = PlanarCoupledFast(sysm)
        sysm._fast_planar = k
    return k

"""The compiled planar Newton of the coupled contact, as the statics and the dynamics call it.

:class:`PlanarCoupledFast` holds one planar :class:`~vp_model.coupled.system.CoupledSystem`'s
layout for :func:`vp_model.kernels.coupled_jacobian.residual_jacobian` (residual and exact
Jacobian in one call), the block-arrow step (:func:`vp_model.kernels.coupled_newton.block_step`;
the statics take its ``square`` route for the tied rods' KKT blocks, :meth:`PlanarCoupledFast.kkt_step`),
the damped Newton loop (:meth:`PlanarCoupledFast.newton`, in Python on those calls:
:func:`vp_model.kernels.coupled_newton.newton_planar`, the same loop compiled, is not used:
~30 s more cold compilation, measured; the trial point of a full step takes its Jacobian in
the same call unless the step is likely the last) and the condensed rods' chord iterations
(:func:`vp_model.kernels.coupled_chord.chord_planar`).  The statics' start
(:meth:`PlanarCoupledFast.multipliers`) forms only the rods' compatibility rows of J
(``want_j`` 2) and solves each rod's least squares in numpy (:func:`rod_least_squares`: a
compiled least squares cost ~1 s of cold compilation for ~0.05 ms per start); the result's
core frames are numpy.  Cold compilation: these kernels, all on the residual's complex
specialisation (no real one).  Built by :func:`fast_for` on the ``numba`` backend for planar
systems with rods; the statics use it without tendons or tip loads (the compiled residual has
no tendon terms).  Units: SI.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..kinematics import _SERIES, _SERIES_LIMIT, series_functions
from ..newton import CHORDS, COMPLEX_STEP, chord_converges, chord_plausible
from .coupled import planar_layout
from .coupled_jacobian import residual_jacobian
from .coupled_newton import (
    CONVERGED,
    FLOOR,
    LINE_SEARCH,
    MAX_ITERATIONS,
    SINGULAR,
    block_step,
    lu_solve,
)

__all__ = [
    "PlanarCoupledFast",
    "compile_seconds",
    "core_frames",
    "core_frames_reference",
    "fast_for",
    "rod_least_squares",
]

_COMPILE_S: dict = {}
#: the Taylor rows of S and A (:data:`vp_model.kinematics._SERIES` columns 1, 2) and their powers
_SERIES_SA = np.ascontiguousarray(_SERIES[:, 1:3])
_POWERS = np.arange(_SERIES.shape[0])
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
        self._Jw = np.zeros((self.n, self.n))  # the start's work Jacobian (only its rods' rows read)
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
            1 if jacobian else 0,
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
            np.ascontiguousarray(J), np.ascontiguousarray(r), s.n_core, self.args[13], self.args[14], dx, K,
            self._np_rows, False,
        ):  # fmt: skip
            raise np.linalg.LinAlgError("singular KKT matrix")
        return dx, (K if kinv else None)

    def kkt_step(self, J, r):
        """dx with J dx = -r as :meth:`step` (no blocks' inverses), the tied rods' KKT blocks by
        compatibility rows (:func:`vp_model.kernels.coupled_newton.block_step` with ``square``:
        :func:`~vp_model.kernels.coupled_newton._square_block`, the statics' Newton; :meth:`step`,
        the dynamics', keeps the whole blocks' elimination); raises numpy.linalg.LinAlgError if
        singular."""
        dx = np.empty(self.n)
        s = self.sysm
        if not block_step(
            np.ascontiguousarray(J), np.ascontiguousarray(r), s.n_core, self.args[13], self.args[14], dx, _NO_KINV,
            self._np_rows, True,
        ):  # fmt: skip
            raise np.linalg.LinAlgError("singular KKT matrix")
        return dx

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
        start, as :func:`vp_model.coupled.statics.initial_guess`), or None if that is singular:
        the residual and only the rods' compatibility rows x primal columns of J in one call
        (``want_j`` 2 of :func:`~vp_model.kernels.coupled_jacobian.residual_jacobian`), each rod's
        normal equations in numpy (:func:`rod_least_squares`); :meth:`multipliers_numpy` is its
        twin (the full Jacobian)."""
        x = np.array(x, dtype=float)
        r = np.empty(self.n)
        J = self._Jw
        residual_jacobian(
            x, r, J, 2, COMPLEX_STEP, np.ascontiguousarray(tensions, dtype=float),
            np.ascontiguousarray(gravity, dtype=float), self._nophi, False, *self.args,
        )  # fmt: skip
        return rod_least_squares(self.sysm, J, r, x)

    def multipliers_numpy(self, x, tensions, gravity):
        """:meth:`multipliers` by the full residual and Jacobian and numpy's normal equations (the
        previous start; the twin the tests hold the compiled one to)."""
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

    def _loop(self, x, r, J, T, g, phi, tol, max_iterations, max_halvings, with_j0, chords=False):
        """:func:`vp_model.kernels.coupled_newton.newton_planar`'s loop in Python on the compiled
        residual, Jacobian and block step (a few calls per iteration; the loop compiled costs
        about 30 s of compilation cold, measured, for no measurable gain at 3-5 iterations):
        (status, iterations, scaled residual, x, r, J) at the last point (the arrays passed in
        or the ones the loop moved on to: accepted points are taken over, not copied).

        The same iterates as the loop with a residual per trial: the full step's trial point is
        evaluated with its Jacobian at once (one call instead of a residual then a Jacobian at
        the accepted point) unless the step is likely the last (the quadratic-convergence
        estimate res (res / res_prev)^2 <= tol, or res^2 <= tol for the first step: the residual
        alone, as the Jacobian of a converged point is not needed); a halved step takes the
        residual alone.  ``chords``: where the step is likely to land close enough
        (:func:`vp_model.newton.chord_plausible`) its trial point takes the residual alone, and
        if :func:`~vp_model.newton.chord_converges` holds there the next step keeps this
        Jacobian (a chord step: its residual ~C' e_k e_k+1, below the tolerance but not at the
        round-off floor); a chord step that does not converge is followed by a fresh Jacobian.
        Measured on the tied solves from :func:`vp_model.coupled.start.tied_start` (rod 1-1 /
        2-2 30 N, gravity): 2 Jacobians -> 1, final residuals 1.4e-10 / 5.5e-10 (1/m) instead
        of 4.6e-14 / 9.3e-14, tol 1e-9; which solves take them: :meth:`newton`."""
        T = np.ascontiguousarray(T, dtype=float)
        g = np.ascontiguousarray(g, dtype=float)
        if not with_j0:
            r, J = self.residual_and_jacobian(x, T, g, phi)
        res = _norm(r, self.scale)
        prev = np.inf
        stale = False  # J is the previous point's: the step is a chord step
        for it in range(max_iterations + 1):
            if res <= tol:
                return CONVERGED, it, res, x, r, J
            if it == max_iterations:
                break
            try:
                dx = self.kkt_step(J, r)
            except np.linalg.LinAlgError:
                return SINGULAR, it, res, x, r, J
            if not np.isfinite(dx).all():
                return SINGULAR, it, res, x, r, J
            more = it + 1 < max_iterations  # another step may follow: its Jacobian is needed
            final = res * (res / prev) ** 2 <= tol if prev < np.inf else res * res <= tol
            chord = chords and more and not (final or stale) and chord_plausible(res, prev, tol)
            t, ok, Jt = 1.0, False, None
            for _ in range(max_halvings):
                xt = x + t * dx
                if t == 1.0 and more and not (final or chord):
                    rt, Jt = self.residual_and_jacobian(xt, T, g, phi)
                else:
                    rt, Jt = self.residual(xt, T, g, phi), None
                rest = _norm(rt, self.scale)
                if rest < (1 - 1e-4 * t) * res or (rest < res and t < 1e-3):
                    ok = True
                    break
                t *= 0.5
            if not ok:
                return (FLOOR if res <= 100 * tol else LINE_SEARCH), it, res, x, r, J
            x, r, prev, res = xt, rt, res, rest
            if res > tol and more:  # the Jacobian only where another step follows
                stale = chord and t == 1.0 and chord_converges(res, prev, tol)  # else a fresh one
                if not stale:
                    J = Jt if Jt is not None else self.residual_and_jacobian(x, T, g, phi)[1]
        return MAX_ITERATIONS, max_iterations, res, x, r, J

    def newton(self, x0, tensions, gravity, phi=None, *, tol, max_iterations, max_halvings=30, rJ=None, chords=False):
        """Damped Newton from x0: (x, converged, iterations, residual, message) as
        :func:`vp_model.coupled.statics.newton_kkt`; ``chords`` as :meth:`_loop` (unless
        :data:`CHORDS` is off; False: a Jacobian at every point where another step follows).  The
        statics ask for them from the tied start (:func:`vp_model.coupled.start.tied_start`)
        alone: there the chord residual measured 4-5x its estimate and every solve of a sweep
        converged in as many iterations; free holes measured 4-60x (2 of 56 solves, rod 2-2 5 /
        10 N with gravity, then took a fourth iteration), and from the continuum estimate with
        tied holes 1 of 3 bench cases (rods 1-1 25 N + 2-2 15 N) did."""
        x = np.array(x0, dtype=float)
        if rJ is not None:
            r = np.array(rJ[0], dtype=float)
            J = np.array(rJ[1], dtype=float)
        else:
            r = J = None
        code, it, res, x, r, J = self._loop(
            x,
            r,
            J,
            tensions,
            gravity,
            phi,
            tol,
            max_iterations,
            max_halvings,
            rJ is not None,
            bool(chords) and CHORDS["on"],
        )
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
    :func:`vp_model.kernels.coupled_jacobian.place_chain` (numpy: nothing to compile).  Only the
    two series it needs, S = sin theta / theta and A = (1 - cos theta) / theta^2 (those of
    :func:`~vp_model.kinematics.series_functions`: its Taylor rows below its limit, the closed
    forms above)."""
    b = np.asarray(beta, dtype=float)
    L = np.asarray(lengths, dtype=float)
    th = b * L
    w = th * th
    small = np.abs(w) < _SERIES_LIMIT
    SA = (np.where(small, w, 0.0)[:, None] ** _POWERS) @ _SERIES_SA  # (S, 2): S, A by their series
    Sf, A = SA[:, 0], SA[:, 1]
    if not small.all():
        wl = np.where(small, 1.0, w)
        t = np.sqrt(wl)
        c = np.cos(t)
        Sf = np.where(small, Sf, np.sin(t) / t)
        A = np.where(small, A, (1 - c) / wl)
    lx = b * (L * L * A)
    sn = L * Sf
    Th = np.cumsum(th)
    tp = np.concatenate([[0.0], Th[:-1]])
    cP, sP = np.cos(tp), np.sin(tp)
    return np.cumsum(cP * lx + sP * sn), np.cumsum(-sP * lx + cP * sn), Th


def core_frames_reference(beta, lengths):
    """:func:`core_frames` through :func:`~vp_model.kinematics.series_functions` (all six
    series; the previous code, the tests' reference)."""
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


def rod_least_squares(sysm, J, r, x):
    """x (n,) with each rod's multipliers set to the least squares of its primal rows r + G^T lam
    = 0, G = J[its compatibility rows, its primal columns] (only those entries of J are read),
    by the normal equations (G G^T) lam = -G r, every rod in one batched numpy solve (padded
    with the identity); where every G is square (tied holes: as many compatibility rows as rod
    unknowns) by G^T lam = -r itself, a compiled :func:`~vp_model.kernels.coupled_newton.lu_solve`
    per rod (the dynamics' kernel, nothing more to compile; no squared condition number: 1e-12 of
    numpy's lstsq against 4e-8, and 55 -> 36 us planar, 134 -> 112 us spatial, measured); None if
    singular or not finite (the planar and the spatial start; a compiled least squares costs more
    cold compilation than it saves per start)."""
    maps = sysm.__dict__.get("_lsq_maps")
    if maps is None:  # once per system: the padded flat indices of each rod's G and rows
        R = len(sysm.rod_cols)
        pm = max(c.size for c in sysm.rod_cols)
        cm = max(c.size for c in sysm.rod_rows_c)
        gi = np.zeros((R, cm, pm), dtype=np.int64)
        gm = np.zeros((R, cm, pm))
        ri = np.zeros((R, pm), dtype=np.int64)
        rm = np.zeros((R, pm))
        eye = np.zeros((R, cm, cm))
        valid = np.zeros((R, cm), dtype=bool)
        for j, (cols, mult) in enumerate(zip(sysm.rod_cols, sysm.rod_rows_c)):
            gi[j, : mult.size, : cols.size] = mult[:, None] * J.shape[1] + cols[None, :]
            gm[j, : mult.size, : cols.size] = 1.0
            ri[j, : cols.size] = cols
            rm[j, : cols.size] = 1.0
            eye[j, np.arange(mult.size, cm), np.arange(mult.size, cm)] = 1.0
            valid[j, : mult.size] = True
        sysm._lsq_maps = maps = (gi, gm, ri, rm, eye, valid, np.concatenate(sysm.rod_rows_c))
    gi, gm, ri, rm, eye, valid, mult_all = maps
    G = J.ravel()[gi] * gm  # (R, c, p), zero on the padding
    if sysm.__dict__.get("_lsq_square") is None:  # every rod as many compatibility rows as unknowns
        sysm._lsq_square = all(c.size == m.size for c, m in zip(sysm.rod_cols, sysm.rod_rows_c))
    if sysm._lsq_square:  # (tied holes) G^T lam = -r: one solve per rod, the identity on the padding
        A = np.ascontiguousarray(np.swapaxes(G, 1, 2)) + eye
        B = -(r[ri] * rm)[..., None]
        c = A.shape[1]
        for j in range(A.shape[0]):
            if not lu_solve(A[j], B[j], c, 1):
                return None
        lam = B[..., 0]
    else:
        b = -(G @ (r[ri] * rm)[..., None])  # (R, c, 1)
        try:
            lam = np.linalg.solve(G @ np.swapaxes(G, 1, 2) + eye, b)[..., 0]
        except np.linalg.LinAlgError:
            return None
    x[mult_all] = lam[valid]
    return x if np.all(np.isfinite(x)) else None


def _norm(r, scale) -> float:
    """max |r_i| / scale_i (inf if not finite), :meth:`CoupledSystem.scaled_norm`'s value (the
    ufuncs and the array method called directly: a few microseconds less per call)."""
    v = float(np.divide(np.abs(r), scale).max()) if r.size else 0.0
    return v if math.isfinite(v) else np.inf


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

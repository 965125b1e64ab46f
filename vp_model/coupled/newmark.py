"""The coupled contact's Newmark step solved monolithically: core accelerations and rods together.

The nested path (:class:`vp_model.dynamics.integrators.GeneralizedAlpha` on
:class:`~vp_model.coupled.dynamics.CoupledDynamics`) solves the massless rods' equilibrium
for the core's q at every Newton iteration of every step (:class:`~vp_model.coupled.condensed_rods.CondensedRods`:
chord / Broyden iterations to 1e-9).  The coupled dynamics is an index-1 DAE,

    M_wgt(q) q-ddot = V_core(q, q-dot) + Q(q, y),        R_y(q, y) = 0,

with Q = R_core(q, y) + L E_c J_c q the rods' force on the core (gravity off in R: the rods'
weight is lumped onto the core frames, in V_core) and R_y the rods' equilibrium and
compatibility rows (:mod:`vp_model.coupled.system`), so :class:`MonolithicNewmark` solves each
step's a_{n+1} and y_{n+1} in one modified Newton iteration on

    r_a = a - M_wgt^-1 (V_core + Q)    (units of q-ddot, as the nested path's residual),
    r_y = R_y(q(a), y)

with q(a) = q_base + c beta h^2 a, v(a) = v_base + c gamma h a (the scheme's, unchanged), and
a kept factorisation of the joint iteration matrix

    [ I - M^-1 (k_q (dV/dq - dM/dq a + K_cc + L E_c J_c) + k_v dV/dv)    -M^-1 K_cy          ]
    [ k_q K_yc + k_v (dR_y/d phi)(d phi/d v)                             K_yy + d R_y/d y|phi ]

(k_q = c beta h^2, k_v = c gamma h; K the static Jacobian of the coupled system with gravity
off, :class:`~vp_model.kernels.coupled_fast.PlanarCoupledFast`; dV/dq, dV/dv, dM/dq by the
complex step of the core's own terms, :class:`~vp_model.kernels.coupled_core.CoreTerms`), by its
block-arrow structure (the rods' blocks are independent: their inverses, then the core's 8 x 8
Schur complement, which is the nested path's iteration matrix with the condensed stiffness
K_cc - K_cy K_yy^-1 K_yc; a tenth of a dense LU's work).  The tests check the matrix against
differences of the joint residual.  Friction (``Friction.mu > 0``): Eq. (45)'s
phi = mu |f_n| sat(d-dot / d_sat) from the current iterate's multipliers and core rates
(:meth:`CondensedRods.normal_forces`, :meth:`CondensedRods.friction_forces`); the matrix
carries d phi/d v and, unlike the nested path, d|f_n|/dy (without it the tied holes' stick-slip
steps diverged with a fresh Jacobian).  A step whose joint iteration fails with a fresh
Jacobian is tried once by the nested path's own iteration (:meth:`MonolithicNewmark._nested_attempt`,
``info["nested_steps"]``) before it is halved: in friction's saturation band the rods' own inner
solve is the more robust.

The regular grid steps run in compiled chunks (:mod:`vp_model.coupled.newmark_steps`,
:func:`vp_model.kernels.coupled_newmark.run_steps`; 2.3-2.9x faster warm than the Python loop on
the 2.56 s rod 1-1 10 N runs, for ~14 s CPU more cold compilation on a loaded 2-core machine, paid
once per install: ``vpfea warmup``), the other steps (halved, retried) as one-step runs of it, the
refreshes compiled (:mod:`~vp_model.coupled.newmark_refresh`; ``set_fast(False)``: the previous
path); :func:`compiled` ``(False)`` iterates in Python (:meth:`~MonolithicNewmark._newton_python`).
Against the nested path: ~5x fewer residual evaluations (one per iteration instead of ~6
chord / Broyden ones), but more iterations per step (~7 against ~5 at the rule's step, ~6
against ~3.3 at a third of it): the joint matrix goes stale faster than the condensed one
(every block of it: refreshed at every iteration, it takes the nested path's count).

Everything else is :class:`GeneralizedAlpha`'s: the alpha parameters, the step rule from the
lowest mode of the condensed system (the same step grid), the predictor a_{n-1}, the
convergence test on the estimated remaining error of a relative to the largest |a|, the
refresh rules (after a step that needed more than ``refresh_iterations``; refresh and retry
on failure; step halving) and the quintic Hermite dense output; ``info["coupled_step"]``
says "monolithic".  The rods start each step from the previous step's.  Used by
:func:`vp_model.dynamics.simulation.simulate` (method "newmark") where :func:`applies`;
:func:`monolithic` ``(False)`` keeps the nested path.  Units: SI.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dposv as _dposv

from ..dynamics.integrators import GeneralizedAlpha, NewtonConvergenceError
from ..dynamics.newmark_scheme import STEP_BUDGET, newton_verdict
from ..kernels.coupled_core import core_terms
from ..newton import COMPLEX_STEP
from . import newmark_refresh, newmark_steps
from .joint_path import JointPath
from .newmark_steps import STEP_LOOP, constant_tensions, pop_step, run_chunk

__all__ = ["MonolithicNewmark", "applies", "compiled", "monolithic", "solver_for"]

_ON = [True]
#: [on]: the regular steps in compiled chunks (:mod:`vp_model.coupled.newmark_steps`), the
#: default: the chunk kernel links the coupled residual and the core terms into a new compiled
#: function, ~14 s CPU of cold compilation (loaded 2-core machine, once per install: ``vpfea
#: warmup`` pays it) for 2.3-2.9x on the warm run (2.56 s of rod 1-1 10 N, tied, mu 0, loaded
#: machine: 0.62 s CPU against 1.43 s in Python; the nested path 3.84 s; python -m validation.bench
#: coupled --dynamics); ``simulate``'s default run of it (energy control: two runs) 7.0 -> 4.4 s CPU
_COMPILED = [True]
#: [on]: the Python steps' attempts (halved steps, retries) compiled too (a second entry point,
#: as much cold compilation again)
ATTEMPTS_COMPILED = [False]
#: a frictionless monolithic step's Newton budget (:data:`~vp_model.dynamics.newmark_scheme.STEP_BUDGET`): a refresh and
#: its factors cost ~0.5 ms, ~65 compiled iterations; at 8 / 8 every refresh followed a failed attempt.  2.56 s of
#: rod 1-1 10 N, mu 0, tied / free, CPU medians of 5: 0.158 / 0.153 s (137 / 122 refreshes) at 8 / 8 -> 0.112 /
#: 0.097 s (39 / 9), the tip path within 1.4e-4 mm, the same 2561 samples.  With friction 8 / 8 stay
#: (:data:`REFRESH_FRICTION`): 16 / 12 moved the tied tip path 1.7 mm from the nested path's (8 / 8: 0.19 mm)
(MAX_NEWTON, REFRESH_ITERATIONS), REFRESH_FRICTION = STEP_BUDGET, 8


def compiled(on: bool | None = None, attempts: bool | None = None) -> bool:
    """Whether the monolithic step's regular steps run in compiled chunks (set it with ``on``;
    ``attempts``: the other steps' Newton attempts too, off by default); on by default; off: every
    step's iteration is the numpy twin, :meth:`MonolithicNewmark._newton_python`, in the Python loop."""
    if attempts is not None:
        ATTEMPTS_COMPILED[0] = bool(attempts)
    if on is not None:
        _COMPILED[0] = bool(on)
    return _COMPILED[0]


def monolithic(on: bool | None = None) -> bool:
    """Whether "newmark" runs of the planar coupled contact take the monolithic step (set it
    with ``on``; ``monolithic(False)``: the nested path, the rods solved inside each right-hand side)."""
    if on is not None:
        _ON[0] = bool(on)
    return _ON[0]


def applies(system) -> bool:
    """Does the monolithic step apply to ``system``: the planar coupled contact on the numba
    backend (the compiled residual and core terms), rods present, no tendons or tip loads?"""
    rods = getattr(system, "rods", None)
    return bool(
        rods is not None
        and system.planar
        and getattr(system, "core_only", False)
        and getattr(system, "core_kernel", None) is not None
        and getattr(system, "external", None) is None
        and rods.sysm.R > 0
        and rods._fast is not None
    )


def solver_for(system):
    """The solver "newmark" uses for the coupled ``system``: :class:`MonolithicNewmark` where it
    :func:`applies` and :func:`monolithic` is on, else :class:`GeneralizedAlpha` (the nested
    path); its ``info["coupled_step"]`` says which ("monolithic" or "nested")."""
    mono = monolithic() and applies(system)

    def make(fun, t0, y0, t_bound, **options):
        if mono:
            fric = system.rods.friction is not None  # with friction GeneralizedAlpha's max_newton (8)
            ri = max(int(options.get("refresh_iterations", 4)), REFRESH_FRICTION if fric else REFRESH_ITERATIONS)
            options = {**({} if fric else {"max_newton": MAX_NEWTON}), **options, "refresh_iterations": ri}
            return MonolithicNewmark(fun, t0, y0, t_bound, system=system, **options)
        solver = GeneralizedAlpha(fun, t0, y0, t_bound, **options)
        solver.info["coupled_step"] = "nested"
        return solver

    return make


class MonolithicNewmark(GeneralizedAlpha):
    """:class:`GeneralizedAlpha` with the coupled rods' unknowns in its Newton iteration (see the
    module text); ``system`` the :class:`~vp_model.coupled.dynamics.CoupledDynamics`."""

    def __init__(self, fun, t0, y0, t_bound, *, system, **options):
        self.system = system
        rods = system.rods
        self._fast, s = rods._fast, rods.sysm
        self._nk, self._n = s.n_core, s.n
        self._stiff = rods._stiff
        self._zero_g = np.zeros(3)
        self._fric = rods.friction
        super().__init__(fun, t0, y0, t_bound, **options)  # f0 and the condensed Jacobian: the rods at q0
        self._start_joint(rods, s)
        nk = self._nk
        self._cbuf = (
            np.empty((1, nk), complex),
            np.empty((1, nk), complex),
            np.empty((1, nk, nk), complex),
            np.empty((1, nk), complex),
        )
        #: grid steps in compiled chunks (constant tensions on the span, the compiled iteration on)
        self._chunks = _COMPILED[0] and STEP_LOOP[0] and constant_tensions(self)

    # --- the joint system ------------------------------------------------------------------------
    def _start_joint(self, rods, s) -> None:
        """The start's joint unknowns and :class:`JointPath`, friction's dR/d phi in the coupled rows
        and the first joint Jacobian (the planar and the spatial step alike)."""
        self.info["coupled_step"] = "monolithic"
        self.X = np.array(rods.x, dtype=float)  # the coupled unknowns (core and rods) at the step start
        self.X[: self._nk] = self.y[: self.nq]
        rods.path = JointPath(self.t, self.X)  # the unknowns at every step point (the energies' rod starts)
        if self._fric is not None:  # dR/d phi (n, R e) in the coupled rows
            B = rods._Bphi
            R, nb, e = B.shape
            Bg = np.zeros((self._n, R * e))
            for b in range(R):
                for i in range(nb):
                    if not s.blk_pad[b, i]:
                        Bg[s.blk[b, i], b * e : (b + 1) * e] = B[b, i]
            self._Bg = Bg
        self._joint = self._joint_jacobian(self.t, self.y, self.X)
        self._lu = self._blocks = self._kargs = self._buf = None

    def _tb(self, t):
        return self.system.rods.sysm.backbone_tensions(self.system.rod_tension(t))

    def _phi(self, X, v):
        """(phi (R, e) N, d phi / d v (R, e, nk)) of Eq. (45) at the iterate's multipliers and rates."""
        rods = self.system.rods
        return rods.friction_forces(v, rods.normal_forces(X))

    def _joint_jacobian(self, t, y, X, a=None):
        """The pieces of the iteration matrix at (q, v) = y, rods X, acceleration a (default the
        solver's): (M^-1 dV/dq, M^-1 dV/dv, M^-1 K_cy, K_yc, K_yy, dR_y/dv)."""
        nk = self._nk
        q, v = y[:nk], y[nk:]
        phi = dphi = None
        if self._fric is not None:
            phi, dphi = self._phi(X, v)
        Xc = X.copy()
        Xc[:nk] = q
        _, K = self._fast.residual_and_jacobian(Xc, self._tb(t), self._zero_g, phi)
        h = COMPLEX_STEP
        E = np.eye(nk)
        lanes_q = q[None, :] + 1j * h * E
        lanes_v = v[None, :] + 1j * h * E
        core = self.system.core_kernel
        B = np.concatenate([lanes_q, np.broadcast_to(q, (nk, nk))])
        Bd = np.concatenate([np.broadcast_to(v, (nk, nk)), lanes_v])
        Mq, Vq = core.terms(B, Bd)
        M = np.real(Mq[0])
        dV = (np.imag(Vq) / h).T  # (nk, 2 nk): [dV/dq, dV/dv]
        # (nk, nk): row k = (dM/dq_k) a, a the acceleration here
        dMa = (np.imag(Mq[:nk]) / h) @ (self.a if a is None else a)
        Minv = np.linalg.inv(M)
        Aq = Minv @ (dV[:, :nk] - dMa.T + K[:nk, :nk] + np.diag(self._stiff))
        Av = Minv @ dV[:, nk:]
        Ky_v, Kyy = None, K[nk:, nk:]
        if self._fric is not None:
            Ky_v = (self._Bg @ dphi.reshape(-1, nk))[nk:]
            Kyy = newmark_refresh.friction_rows(self, Kyy, self._dphi_dy(Xc, v))
        return Aq, Av, Minv @ K[:nk, nk:], K[nk:, :nk], Kyy, Ky_v

    def _dphi_dy(self, X, v):
        """d phi / d y (R e, n - nk): phi = mu |f_n(y)| sat(d-dot / d_sat) through the multipliers
        and the rods' angles at the holes (:meth:`CondensedRods.normal_forces`), by the complex
        step on the signed normal force (all rod columns in one batch); compiled: newmark_refresh."""
        if newmark_refresh.uses_compiled(self):
            return newmark_refresh.dphi_dy(self, X, v)
        s, nk, n = self.system.rods.sysm, self._nk, self._n
        f = self._fric
        h = COMPLEX_STEP
        lanes = np.zeros((n - nk, n + 1), dtype=complex)
        lanes[:, :n] = X
        lanes[np.arange(n - nk), nk + np.arange(n - nk)] += 1j * h
        beta = lanes[:, s.curv_idx[..., 0]]
        hh = lanes[:, s.len_idx][:, :, s.arc_span] / s.m
        th = np.cumsum(beta * hh, -1)[:, :, s.a_end]
        fs = lanes[:, s.pt_idx[..., 0]] * np.cos(th) - lanes[:, s.pt_idx[..., 2]] * np.sin(th)
        sgn = np.sign(np.real(fs[0])) * (s.pt_idx[..., 0] >= 0)
        sat = np.clip((self.system.rods._Dmat @ v) / f.d_sat_m_s, -1.0, 1.0)
        dfn = np.imag(fs) / h * (f.mu * sgn * sat)[None]  # (lanes, R, e)
        return dfn.reshape(n - nk, -1).T

    def _factor(self, h):
        """The kept factorisation of the joint matrix by its block-arrow structure (the rods'
        blocks K_yy independent of each other, :func:`vp_model.kernels.coupled_newton.block_step`'s):
        (K_yy blocks^-1 (R, nb, nb) transposed, K_cy's block columns (R, nb, nk), Z = K_yy^-1 G_ya
        (R, nb, nk), the core's Schur complement^-1 (nk, nk)); the block inverses are kept per
        Jacobian (they do not depend on h); compiled: newmark_refresh."""
        if newmark_refresh.uses_compiled(self):
            return newmark_refresh.factor(self, h)
        nk, c = self._nk, (1 - self.af) / (1 - self.am)
        kq, kv = c * self.beta * h * h, c * self.gamma * h
        Aq, Av, Acy, Kyc, Kyy, Kyv = self._joint
        s = self.system.rods.sysm
        try:
            if self._blocks is None:
                blk, pad = s.blk - nk, s.blk_pad
                ib = np.where(pad, 0, blk)
                D = Kyy[ib[:, :, None], ib[:, None, :]]
                D = np.where(pad[:, :, None] | pad[:, None, :], 0.0, D) + pad[:, :, None] * np.eye(blk.shape[1])
                Dinv = np.linalg.inv(D)
                Cb = np.where(pad[None], 0.0, -Acy[:, ib])  # (nk, R, nb)
                Cb = np.ascontiguousarray(np.transpose(Cb, (1, 2, 0)))  # (R, nb, nk): G_ay's columns
                Z0 = Dinv @ np.where(pad[..., None], 0.0, Kyc[ib])
                Zv = Dinv @ np.where(pad[..., None], 0.0, Kyv[ib]) if Kyv is not None else None
                self._blocks = (np.ascontiguousarray(np.transpose(Dinv, (0, 2, 1))), Cb, Z0, Zv)
            DT, Cb, Z0, Zv = self._blocks
            Z = kq * Z0 + (kv * Zv if Zv is not None else 0.0)
            Sc = np.eye(nk) - kq * Aq - kv * Av - np.einsum("rbk,rbc->kc", Cb, Z)
            Sinv = np.linalg.inv(Sc)
        except np.linalg.LinAlgError as exc:
            raise NewtonConvergenceError(
                f"MonolithicNewmark: singular iteration matrix at t = {self.t:.6g} s ({exc})", self.t, 0, np.inf
            ) from exc
        if not (np.all(np.isfinite(Sinv)) and np.all(np.isfinite(Z))):
            raise NewtonConvergenceError(
                f"MonolithicNewmark: singular iteration matrix at t = {self.t:.6g} s", self.t, 0, np.inf
            )
        self._lu = (DT, Cb, np.ascontiguousarray(Z), Sinv, np.ascontiguousarray(s.blk), np.ascontiguousarray(s.blk_pad))
        self._flat = (np.where(s.blk_pad, 0, s.blk).ravel(), ~s.blk_pad.ravel())
        self._lu_h = h
        self.nlu += 1

    def _solve(self, r):
        """d with G d = r by the kept block-arrow factors (numpy twin of
        :func:`vp_model.kernels.coupled_newmark.arrow_apply`; the same sums as matrix products)."""
        DT, Cb, Z, Sinv, blk, pad = self._lu
        nk, (R, nb) = self._nk, blk.shape
        idx, keep = self._flat
        g = r[idx]
        g[~keep] = 0.0
        w = np.matmul(g.reshape(R, 1, nb), DT).reshape(R * nb)  # K_yy^-1 r_y per block
        da = Sinv @ (r[:nk] - Cb.reshape(R * nb, nk).T @ w)
        d = np.empty_like(r)
        d[:nk] = da
        d[idx[keep]] = (w - Z.reshape(R * nb, nk) @ da)[keep]
        return d

    def iteration_matrix(self, h) -> np.ndarray:
        """The joint iteration matrix (n, n) for the step h, from the kept Jacobian pieces."""
        nk, c = self._nk, (1 - self.af) / (1 - self.am)
        kq, kv = c * self.beta * h * h, c * self.gamma * h
        Aq, Av, Acy, Kyc, Kyy, Kyv = self._joint
        G = np.empty((self._n, self._n))
        G[:nk, :nk] = np.eye(nk) - kq * Aq - kv * Av
        G[:nk, nk:] = -Acy
        G[nk:, :nk] = kq * Kyc + (kv * Kyv if Kyv is not None else 0.0)
        G[nk:, nk:] = Kyy
        return G

    def _refresh(self, t, y, a=None):
        self.njev += 1
        self._joint = self._joint_jacobian(t, y, self.X, a)
        self._blocks = None
        self._J_fresh = True
        self._lu = None
        self.jac_refreshes += 1

    # --- one step ----------------------------------------------------------------------------------
    def _step_impl(self):
        """A grid step from the compiled chunk (:mod:`vp_model.coupled.newmark_steps`), or
        :class:`GeneralizedAlpha`'s step (halved steps, failed attempts, varying tensions)."""
        if self._chunks and self._buf is None and self._level == 0:
            run_chunk(self)
        out = pop_step(self) if self._buf is not None else super()._step_impl()
        self.system.rods.path.record(self.t, self.X)
        return out

    def _attempt(self, t, y, h, t_new):
        """One step of size h from (t, y): (ok, iterations, rate, residual, (a, ah, y) at t_new);
        the rods at t_new become :attr:`X` when it succeeds."""
        nq = self.nq
        q, v, a, ah = y[:nq], y[nq:], self.a, self.ah
        am, af, g, b = self.am, self.af, self.gamma, self.beta
        c = (1 - af) / (1 - am)
        ah_base = (af * a - am * ah) / (1 - am)
        q_base = q + h * v + h * h * ((0.5 - b) * ah + b * ah_base)
        v_base = v + h * ((1 - g) * ah + g * ah_base)
        a_pred = self._predict(a, h)
        tb = self._tb(t_new)
        self._att = (t, y, h, t_new) if type(self)._predict is MonolithicNewmark._predict else None
        for _attempt in range(2):
            if self._lu is None or abs(h - self._lu_h) > 1e-3 * h:
                self._factor(h)
            a_new = a_pred.copy()
            X = self.X.copy()
            ok, it, rate, res = self._newton_joint(a_new, X, q_base, v_base, c * b * h * h, c * g * h, tb)
            self.newton_iterations += it
            if ok or self._J_fresh:
                break
            self._refresh(t, y)
        if not ok:  # the nested attempt (rods solved inside the right-hand side) before a halving
            return newmark_steps.nested_attempt(self, t, y, h, t_new, (False, it, rate, res, None))
        ahn = ah_base + c * a_new
        y_new = np.concatenate([q_base + (c * b * h * h) * a_new, v_base + (c * g * h) * a_new])
        X[: self._nk] = y_new[:nq]
        self.X = X
        return True, it, rate, res, (a_new, ahn, y_new)

    def _residual(self, a, X, q_base, v_base, kq, kv, tb):
        """(r_a (nk,), r (n,)) at the iterate: r_a = a - M^-1 (V_core + Q), r[nk:] = R_y."""
        nk = self._nk
        q = q_base + kq * a
        v = v_base + kv * a
        X[:nk] = q
        phi = self._phi(X, v)[0] if self._fric is not None else None
        r = self._fast.residual(X, tb, self._zero_g, phi)
        B, Bd, Mc, Vc = self._cbuf
        B[0], Bd[0] = q, v
        core_terms(B, Bd, *self.system.core_kernel.args, Mc, Vc)  # M_wgt, V_wgt (CoreTerms.terms, one lane)
        M = Mc[0].real.copy()
        F = Vc[0].real + r[:nk] + self._stiff * q
        _, acc, info = _dposv(M, F)
        if info != 0:
            acc = np.linalg.solve(M, F)
        r[:nk] = a - acc
        return r

    def _kernel_args(self):
        """The flat friction, core-term and layout arguments of the compiled Newton loop."""
        return newmark_refresh.kernel_args(self)

    def _newton_joint(self, a_new, X, q_base, v_base, kq, kv, tb):
        """Modified Newton on (a, y) in place; (converged, iterations, rate, max|r_a|): compiled
        (:func:`vp_model.kernels.coupled_newmark.newton_joint`) unless :func:`compiled` is off."""
        if newmark_steps.attempts_compiled(self, _COMPILED[0]):  # a one-step run of the chunk kernel
            return newmark_steps.attempt(self, a_new, X, q_base, v_base, kq, kv, tb)
        if not ATTEMPTS_COMPILED[0]:
            return self._newton_python(a_new, X, q_base, v_base, kq, kv, tb)
        newton_loop = newmark_steps.kernel("newton_loop")
        if self._kargs is None:
            self._kargs = self._kernel_args()
        ok, it, rate, res = newton_loop(
            a_new, X, q_base, v_base, float(kq), float(kv), float(self.newton_tol * self.a_scale),
            int(self.max_newton), tb, self._zero_g, *self._lu, *self._kargs,
        )  # fmt: skip
        return bool(ok), int(it), float(rate), float(res)

    def _newton_python(self, a_new, X, q_base, v_base, kq, kv, tb):
        """The numpy twin of the compiled iteration: modified Newton on (a, y) in place."""
        nk = self._nk
        tol = self.newton_tol * self.a_scale
        rate, dn_old, res = 0.0, None, np.inf
        for it in range(1, self.max_newton + 1):
            r = self._residual(a_new, X, q_base, v_base, kq, kv, tb)
            res = float(np.abs(r[:nk]).max())
            if not np.isfinite(r.sum()):  # (NaN or inf anywhere)
                return False, it, np.inf, res
            d = self._solve(r)
            a_new -= d[:nk]
            X[nk:] -= d[nk:]
            dn = float(np.abs(d[:nk]).max())
            done, ok, rate = newton_verdict(dn, dn_old, tol, rate)
            if done:
                return ok, it, rate, res
            dn_old = dn
        return False, self.max_newton, rate, res

    def _nested_attempt(self, t, y, h, t_new):
        """:class:`GeneralizedAlpha`'s attempt with a fresh condensed Jacobian (the rods solved
        inside each right-hand side by :class:`CondensedRods`, from this step's start): the
        fallback of a monolithic attempt that failed with a fresh joint Jacobian (friction's
        saturation band, where the rods' own iteration is the more robust); the kept joint
        factorisation is left as it is."""
        rods, nk = self.system.rods, self._nk
        rods.x, rods._q = self.X.copy(), y[:nk].copy()
        rods._cache.clear()
        keep = self._lu, self._lu_h
        try:
            self._J = self._jacobian(t, y)
            GeneralizedAlpha._factor(self, h)
            self._J_fresh = True
            ok, it, rate, res, out = GeneralizedAlpha._attempt(self, t, y, h, t_new)
        finally:
            self._lu, self._lu_h = keep
        self.info["nested_steps"] = self.info.get("nested_steps", 0) + 1
        if ok:
            self.X = np.array(rods.x, dtype=float)
            self.X[:nk] = out[2][:nk]
        return ok, it, rate, res, out

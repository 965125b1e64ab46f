"""The coupled contact inside the dynamics and the modes: massless, quasi-static rods.

The rods carry no mass (their weight is lumped onto the core frames, as in statics), so at
every instant their coordinates (curvatures, span lengths) and the contact multipliers
satisfy their own equilibrium and the compatibility for the core's current q: they are a
function y(q) of the core, and what they do to the core is the condensed generalised force

    Q_rods(q) = R_core(q, y(q)) + L E_c J_c q         (gravity off; R_core of :mod:`.system`)

-- the tension, the rods' elasticity and the contact forces together.  :class:`CondensedRods`
solves y(q) by Newton on the rod blocks with the core fixed (warm-started from the previous
call) and returns Q_rods and its exact derivative, the Schur complement
dQ/dq = K_cc - K_cy K_yy^-1 K_yc (+ L E_c J_c), so complex-step lanes q + i h e_k (the
integrators' and the linearisation's Jacobians) get Q_rods(q_r) + i h (dQ/dq) e_k, exact to
first order, as the complex step needs.

:class:`CoupledDynamics` is :class:`vp_model.dynamic_system.VPDynamics` with the paper's
actuation (Eqs. (31)-(50)) and the rods' lumped stiffness (Eqs. (26)-(28)) replaced by
Q_rods, solved at every right-hand-side evaluation (real states: first-order predictor from
the last solve and chord iterations, no Jacobian; complex-step lanes: Newton and the Schur
complement).  Friction is not modelled in the coupled dynamics (mu is refused): the rods are
frictionless and quasi-static.
"""

from __future__ import annotations

import numpy as np

from ..dynamic_system import VPDynamics
from ..results import ConvergenceError, InputError
from .statics import concentric_rods, initial_guess
from .system import CoupledSystem

__all__ = ["CondensedRods", "CoupledDynamics", "coupled_dynamics"]


class CondensedRods:
    """q (core) -> generalised force of the quasi-static rods on the core, and its derivative."""

    def __init__(self, sysm: CoupledSystem, tol: float = 1e-9, max_iterations: int = 30):
        self.sysm = sysm
        self.tol, self.max_iterations = tol, max_iterations
        self.x = None
        self._cache: dict = {}
        self.stats = {"solves": 0, "newton_iterations": 0, "chord_solves": 0, "refreshed_chords": 0}
        #: predict the rods' curvatures and span lengths by the change of the concentric map
        #: (:func:`~vp_model.coupled.statics.concentric_rods`), the multipliers by dy/dq
        self.concentric_predictor = True
        #: chord iterations (fixed rod blocks) go on while each one multiplies the residual by
        #: less than this: slow contraction is still cheaper than a fresh Jacobian
        self.chord_rate = 0.99
        self._tkey = None
        self._rod_row = None
        self._conc = (None, None)       # (q bytes, concentric rod primal values) of the last predictor
        s = sysm
        self.rows = np.setdiff1d(np.arange(s.n), s.core_rows)
        self._zero_g = np.zeros(3)
        self._stiff = np.repeat(s.core_stiff, s.nc)
        self._tb = (None, None)     # (tension bytes, backbone tensions)

    def _blocks(self, J):
        s = self.sysm
        blk, pad = s.blk, s.blk_pad
        Kjj = J[blk[:, :, None], blk[:, None, :]]
        Kjj[pad[:, :, None] | pad[:, None, :]] = 0.0
        jj, ii = np.nonzero(pad)
        Kjj[jj, ii, ii] = 1.0
        return Kjj

    def _chord(self, x, qf, tb, max_iterations: int = 50):
        """Chord iterations on the rod blocks with the last factorisation (real residuals only);
        (x, converged)."""
        s = self.sysm
        blk, pad = s.blk, s.blk_pad
        k = s.kernel() if s.planar else None
        if k is not None:       # the same iteration, compiled (vp_model.coupled.kernel._chord)
            if self._rod_row is None:
                self._rod_row = np.zeros(s.n, dtype=bool)
                self._rod_row[self.rows] = True
            x, r, ok, _ = k.chord(x, tb, np.ascontiguousarray(self._Kinv), blk, pad, self._rod_row, s.row_scale,
                                  self.tol, self.chord_rate, max_iterations)
            return x, r, ok
        res_old = np.inf
        for _ in range(max_iterations):
            r = np.real(s.residual(x[None, :], tb, self._zero_g)[0])
            res = self._rows_norm(r)
            if res <= self.tol:
                return x, r, True
            if not res < self.chord_rate * res_old:
                return x, r, False
            res_old = res
            dy = -(self._Kinv @ np.where(pad, 0.0, r[blk])[..., None])[..., 0]
            x = x.copy()
            x[blk[~pad]] += dy[~pad]
        return x, r, False

    def solve(self, qf: np.ndarray, tensions: np.ndarray, derivative: bool = True):
        """(Q (n_core,), dQ/dq (n_core, n_core) or None) at real core unknowns ``qf`` (n_core,).

        Start: the previous rods moved by their sensitivity dy/dq (a first-order predictor), then
        chord iterations with the previous rod-block factorisation; Newton with fresh Jacobians
        (and backtracking) when those stall, and whenever the derivative is asked for."""
        s = self.sysm
        key = (qf.tobytes(), np.asarray(tensions, dtype=float).tobytes())
        hit = self._cache.get(key)
        if hit is not None and (hit[1] is not None or not derivative):
            return hit
        q = np.zeros((s.S, 2))
        q[:, : s.nc] = qf.reshape(s.S, s.nc)
        if self._tb[0] != key[1]:
            self._tb = (key[1], s.backbone_tensions(tensions))
        tb = self._tb[1]
        blk, pad = s.blk, s.blk_pad
        core = s.core_rows
        stiff = self._stiff
        ok = False
        if self.x is not None:
            x = self.x.copy()
            x[core] = qf
            if self._tkey == key[1]:
                x[blk[~pad]] += (self._Y @ (qf - self._q))[~pad]
                if self.concentric_predictor:   # the rods' geometry moved with the core, exactly
                    pr = s.rod_primal_rows
                    new = concentric_rods(s, q)[pr]
                    old = self._conc[1] if self._conc[0] == self._q.tobytes() else concentric_rods(s, self._q_full())[pr]
                    x[pr] = self.x[pr] + (new - old)
                    self._conc = (qf.tobytes(), new)
                x, r, ok = self._chord(x, qf, tb)
                self.stats["chord_solves"] += 1
        if not ok and not derivative and self.x is not None:
            # the chord stalled: fresh rod blocks, and chord again (a Newton step and its chord
            # continuation per Jacobian; no Jacobian at the end, none is asked for); if that
            # fails too, the concentric start and damped Newton below
            for _ in range(3):
                _, J = s.residual_and_jacobian(x, tb, self._zero_g)
                self._set_blocks(J, qf, key[1], x)
                x, r, ok = self._chord(x, qf, tb)
                self.stats["refreshed_chords"] += 1
                if ok:
                    break
        if ok:      # the latest rods and core: the next predictor starts here
            self.x, self._q = x, qf.copy()
        if ok and not derivative:
            Q = r[core] + stiff * qf
            self._remember(key, (Q, None))
            return Q, None
        if self.x is None:
            x = initial_guess(s, q, tb, self._zero_g)         # rods concentric with the core
        elif not ok and not (self._norm(x, tb) < 1.0):      # chord far off: the concentric rods
            x0 = initial_guess(s, q, tb, self._zero_g)
            if self._norm(x0, tb) < self._norm(x, tb):
                x = x0
        it = 0
        while True:
            r, J = s.residual_and_jacobian(x, tb, self._zero_g)
            res = self._rows_norm(r)
            if res <= self.tol:
                break
            if it >= self.max_iterations or not np.isfinite(res):
                raise ConvergenceError(f"coupled rods: quasi-static rod solve failed after {it} Newton iterations "
                                       f"(residual {res:.3e} 1/m)", it, res)
            rj = np.where(pad, 0.0, r[blk])
            dy = -np.linalg.solve(self._blocks(J), rj[..., None])[..., 0]
            step = 1.0
            for _ in range(30):
                xt = x.copy()
                xt[blk[~pad]] += step * dy[~pad]
                if self._norm(xt, tb) < res:
                    break
                step *= 0.5
            x = xt
            it += 1
        self.stats["solves"] += 1
        self.stats["newton_iterations"] += it
        Kcj, Z = self._set_blocks(J, qf, key[1], x)
        dQ = J[np.ix_(core, core)] - np.einsum("rkb,rbc->kc", Kcj, Z) + np.diag(stiff)
        Q = r[core] + stiff * qf
        self._remember(key, (Q, dQ))
        return Q, dQ

    def _set_blocks(self, J, qf, tkey, x):
        """Keep K_yy^-1 and the predictor dy/dq of the Jacobian J at rods x, core qf; (K_cy, Z)."""
        s = self.sysm
        blk, pad, core = s.blk, s.blk_pad, s.core_rows
        Kjc = J[blk][:, :, core]
        Kjc[pad] = 0.0
        Kcj = np.where(pad[:, None, :], 0.0, np.swapaxes(J[core][:, blk], 0, 1))
        self._Kinv = np.linalg.inv(self._blocks(J))
        Z = self._Kinv @ Kjc                                   # (R, nb, nk): -dy/dq
        self._Y, self._q, self.x, self._tkey = -Z, qf.copy(), x, tkey
        return Kcj, Z

    def _q_full(self):
        s = self.sysm
        q = np.zeros((s.S, 2))
        q[:, : s.nc] = self._q.reshape(s.S, s.nc)
        return q

    def _remember(self, key, val):
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = val

    def _rows_norm(self, r) -> float:
        v = float(np.max(np.abs(r[self.rows]) / self.sysm.row_scale[self.rows]))
        return v if np.isfinite(v) else np.inf

    def _norm(self, x, tb) -> float:
        return self._rows_norm(np.real(self.sysm.residual(x[None, :], tb, self._zero_g)[0]))

    def __call__(self, xf, tensions):
        """Q_rods for free core unknowns ``xf`` (..., n_core), real or complex-step lanes (the
        derivative is formed only for complex lanes)."""
        xf = np.asarray(xf)
        flat = xf.reshape(-1, xf.shape[-1])
        re = np.real(flat)
        cplx = np.iscomplexobj(flat) and bool(np.any(np.imag(flat)))
        out = np.empty(flat.shape, dtype=np.result_type(xf, float))
        rows = [slice(None)] if np.all(re == re[:1]) else [slice(k, k + 1) for k in range(flat.shape[0])]
        for sl in rows:
            q0 = np.ascontiguousarray(re[sl][0])
            Q, dQ = self.solve(q0, tensions, derivative=cplx)
            out[sl] = Q[None, :] + ((flat[sl] - q0[None, :]) @ dQ.T if cplx else 0.0)
        return out.reshape(xf.shape)


class CoupledDynamics(VPDynamics):
    """:class:`VPDynamics` with the coupled contact (massless quasi-static rods, :class:`CondensedRods`)."""

    def __init__(self, model, tension, gravity_m_s2, sysm: CoupledSystem, *, planar: bool = False,
                 fast_planar: bool = True, check_mass: bool = True):
        R = model.frames.n_rods
        super().__init__(model, np.zeros(R), gravity_m_s2, None, planar=planar, fast_planar=fast_planar,
                         check_mass=check_mass)
        if callable(tension):
            self.rod_tension = tension
        else:
            Tc = np.asarray(tension, dtype=float)
            self.rod_tension = lambda t: Tc
        if sysm.planar != self.planar:
            raise InputError("CoupledDynamics: the coupled system's planar reduction must match", field="planar")
        sysm.want_kernel()
        self.rods = CondensedRods(sysm)
        self.core_stiff = model.frames.lengths_m * model.frames.core_ej
        #: the core's own planar terms (no tension) by the compiled kernel, or None (numpy)
        self.core_kernel = None
        if self.fast:
            from .. import kernels as _k

            if _k.ENABLED and _k.available():
                self.core_kernel = _k.PlanarKernel(self.frames, self.gravity, self.friction)
                self.kernel_note = (f"{type(self).__name__}: compiled core terms and coupled residual "
                                    "(vp_model.kernels, vp_model.coupled.kernel)")
        self._T0 = np.zeros(R)

    #: Newmark settings (:class:`vp_model.integrators.GeneralizedAlpha`): a Jacobian (the rods'
    #: exact Schur complement) costs about three right-hand sides here, so it is refreshed only
    #: after a step that needed more than 6 Newton iterations (4 for the paper's contact).
    #: Measured on the 2.56 s rod 1-1 10 N run: CPU 2.40 s -> 1.55 s (tied), 3.51 s -> 2.67 s
    #: (free), tips unchanged to 1e-4 mm.
    newmark_options = {"refresh_iterations": 6}

    def _rods(self, x, V, t):
        # replace the paper's lumped rod stiffness by the core's own and add the rods' force
        return V + self.lumped_rods_removed(x) + self.rods(x, self.rod_tension(t))

    def lumped_rods_removed(self, x):
        """own core stiffness - paper's lumped stiffness (Eqs. (23)-(29)) as generalised forces
        (..., n) (N m^2): L_m sum_j E_r J_r / (1 - k delta_j) q_m, what :func:`elastic_forces`
        adds beyond the core's own -L E_c J_c q."""
        fr = self.frames
        if self.planar:
            eps = np.asarray(x)[..., :, None] * fr.holes_m[:, 0]            # k delta (..., S, R)
        else:
            eps = self.full_q(x) @ fr.holes_m.T
        denom = 1.0 - eps
        with np.errstate(divide="ignore", invalid="ignore"):
            per = (fr.lengths_m * np.sum(fr.rod_ej / np.where(np.real(denom) <= 0, np.nan, denom), -1))
        return (per * x) if self.planar else (per[..., :, None] * self.full_q(x)).reshape(np.shape(x))

    def _terms_planar(self, beta, beta_dot, t, forces):
        k = getattr(self, "core_kernel", None)     # (None during the base class's mass check)
        if k is None or not forces:
            M, V = super()._terms_planar(beta, beta_dot, t, forces)
        elif np.ndim(beta) == 1:
            M, V = k.terms(beta, beta_dot, self._T0)
        else:                   # complex-step lanes: one kernel call per lane
            bb, bd = np.broadcast_arrays(beta, beta_dot)
            lanes = [k.terms(b, d, self._T0) for b, d in zip(bb.reshape(-1, bb.shape[-1]), bd.reshape(-1, bd.shape[-1]))]
            M = np.array([m for m, _ in lanes]).reshape(bb.shape + bb.shape[-1:])
            V = np.array([v for _, v in lanes]).reshape(bb.shape)
        return (M, self._rods(beta, V, t)) if forces else (M, V)

    def _terms_general(self, x, xd, t, forces):
        M, V = super()._terms_general(x, xd, t, forces)
        return (M, self._rods(x, V, t)) if forces else (M, V)


def coupled_dynamics(design, opts, model, tension, gravity, planar: bool, fast_planar: bool = True,
                     check_mass: bool = True) -> CoupledDynamics:
    """The coupled dynamic system for :func:`vp_model.dynamics.simulate` and the modes."""
    from .statics import coupled_system

    if opts.friction.mu > 0:
        raise InputError("contact='coupled' dynamics and modes are frictionless (massless quasi-static rods); "
                         f"Friction.mu must be 0, got {opts.friction.mu!r}", field="friction")
    return CoupledDynamics(model, tension, gravity, coupled_system(design, opts, planar), planar=planar,
                           fast_planar=fast_planar, check_mass=check_mass)

"""Massless, quasi-static rods condensed onto the core: the coupled contact's force on the core.

The rods carry no mass (their weight is lumped onto the core frames, as in statics), so at
every instant their coordinates (curvatures, span lengths) and the contact multipliers
satisfy their own equilibrium and the compatibility for the core's current q: they are a
function y(q) of the core, and what they do to the core is the condensed generalised force

    Q_rods(q) = R_core(q, y(q)) + L E_c J_c q         (gravity off; R_core of :mod:`.system`)

-- the tension, the rods' elasticity and the contact forces together, in place of the paper's
actuation Eqs. (31)-(50) and the rods' lumped stiffness Eqs. (26)-(28).  :class:`CondensedRods`
solves y(q) by Newton on the rod blocks with the core fixed (warm-started from the previous
call) and returns Q_rods and its exact derivative, the Schur complement
dQ/dq = K_cc - K_cy K_yy^-1 K_yc (+ L E_c J_c), so complex-step lanes q + i h e_k (the
integrators' and the linearisation's Jacobians) get Q_rods(q_r) + i h (dQ/dq) e_k, exact to
first order, as the complex step needs.  Real states: first-order predictor from the last
solve and chord iterations, no Jacobian; complex-step lanes: Newton and the Schur complement.

Friction (``Friction.mu > 0``): Eq. (45)'s regularised Coulomb law on the coupled
multipliers, phi_c = mu |f_n,c| sat(d-dot_c / d_sat) at every hole, entering the rods' length
rows as in the statics.  d-dot_c is the rate of Eq. (46)'s sliding displacement from the core
rates (the concentric rods: sum over the spans beyond the hole of L_m (q-dot_m . r)); |f_n|,
the multiplier's part normal to the rod, is made consistent with the rods' own solution by a
fixed point (phi from |f_n|, the rods re-solved, until |f_n| changes by < 1e-9 relative).  The
Jacobian carries d Q/d q-dot = (d Q/d phi)(d phi/d q-dot), d Q/d phi = -K_cy K_yy^-1
dR_y/dphi; the dependence of |f_n| on q and q-dot is left out of it (the modified Newton
converges without it; measured on the prototype at rod 2-2 10 N, mu 0.22, against central
differences: 3.1e-5 of the largest rate entry, 5.2e-5 relative in the position columns'
norms, linear in mu; tests/test_vp_coupled_dynamics.py).  The monolithic Newmark step carries
d phi / d y itself (:meth:`vp_model.coupled.newmark.MonolithicNewmark._dphi_dy`).

Used by :class:`vp_model.coupled.dynamics.CoupledDynamics` (and importable from
:mod:`vp_model.coupled.dynamics` as before).
"""

from __future__ import annotations

import numpy as np

from ..results import ConvergenceError
from .statics import concentric_rods, contact_state, initial_guess
from .system import CoupledSystem

__all__ = ["CondensedRods", "broyden_chord"]

_BROYDEN = [True]


def broyden_chord(on: bool | None = None) -> bool:
    """The default of :attr:`CondensedRods.broyden` for new instances (set it with ``on``; the
    previous path, the fixed blocks of the last Jacobian, is ``broyden_chord(False)``)."""
    if on is not None:
        _BROYDEN[0] = bool(on)
    return _BROYDEN[0]


class CondensedRods:
    """q (core) -> generalised force of the quasi-static rods on the core, and its derivative."""

    def __init__(self, sysm: CoupledSystem, tol: float = 1e-9, max_iterations: int = 30, friction=None):
        self.sysm = sysm
        #: vp_model.contact.Friction of the holes (mu, d_sat) or None: frictionless
        self.friction = friction if friction is not None and friction.mu > 0 else None
        if self.friction is not None:
            self._friction_maps()
        self.tol, self.max_iterations = tol, max_iterations
        self.x = None
        self._cache: dict = {}
        self.stats = {"solves": 0, "newton_iterations": 0, "chord_solves": 0, "refreshed_chords": 0}
        #: predict the rods' curvatures and span lengths by the change of the concentric map
        #: (:func:`~vp_model.coupled.statics.concentric_rods`), the multipliers by dy/dq
        self.concentric_predictor = True
        #: update the predictor dy/dq by Broyden's rank-one secant on each converged pair
        self.secant_predictor = False
        #: chord iterations improve the rod blocks' inverses by Broyden's rank-one update (the
        #: exact blocks are kept for the derivative); False: the blocks of the last Jacobian
        #: (measured on the 0.3 s rod 1-1 10 N run, tied, mu 0: 9.4 -> 6.3 chord iterations per call)
        self.broyden = _BROYDEN[0]
        #: chord iterations (fixed rod blocks) go on while each one multiplies the residual by
        #: less than this: slow contraction is still cheaper than a fresh Jacobian
        self.chord_rate = 0.99
        self._tkey = None
        self._rod_row = None
        self._conc = (None, None)  # (q bytes, concentric rod primal values) of the last predictor
        s = sysm
        self.rows = np.setdiff1d(np.arange(s.n), s.core_rows)
        self._yi = s.blk[~s.blk_pad]  # the rods' unknowns, in the blocks' order
        self._zero_g = np.zeros(3)
        self._stiff = s.core_stiff_q[:, : s.nq].ravel()  # L E_c J_c per coordinate (twist: L G_c J_c)
        self._tb = (None, None)  # (tension bytes, backbone tensions)
        #: the compiled planar residual and Jacobian (:mod:`vp_model.kernels.coupled_fast`) or None
        from .statics import _fast

        self._fast = _fast(s)
        #: a chord solve that needed more iterations than this refreshes the rod blocks (compiled
        #: Jacobian only; the numpy path keeps its blocks until a derivative is asked for)
        self.refresh_chord = 10**9

    def _rj(self, x, tb, phi):
        """(r, J) at x with the core's gravity off: compiled where it applies."""
        if self._fast is not None:
            return self._fast.residual_and_jacobian(x, tb, self._zero_g, phi)
        return self.sysm.residual_and_jacobian(x, tb, self._zero_g, phi)

    def _chord(self, x, qf, tb, max_iterations: int = 50, phi=None):
        """Chord iterations on the rod blocks with the last factorisation (real residuals only);
        (x, converged)."""
        s = self.sysm
        blk, pad = s.blk, s.blk_pad
        f = self._fast
        k = s.kernel() if s.planar and f is None else None
        if f is not None or k is not None:  # the same iteration, compiled
            if self._rod_row is None:
                self._rod_row = np.zeros(s.n, dtype=bool)
                self._rod_row[self.rows] = True
            if f is not None and self.broyden:  # blocks improved by Broyden's update in the loop
                x, r, ok, its = self._chord_broyden(x, tb, max_iterations, phi)
            elif f is not None:  # on the Jacobian's residual (vp_model.kernels.coupled_chord)
                x, r, ok, its = f.chord(
                    x, tb, self._Kinv, self._rod_row, self.tol, self.chord_rate, max_iterations, phi
                )
            else:  # the previous path (vp_model.kernels.coupled.chord_iterations)
                x, r, ok, its = k.chord(
                    x, tb, np.ascontiguousarray(self._Kinv), blk, pad, self._rod_row, s.row_scale, self.tol,
                    self.chord_rate, max_iterations, phi,
                )  # fmt: skip
            self.stats["chord_iterations"] = self.stats.get("chord_iterations", 0) + its
            if ok and its > self.refresh_chord and self._fast is not None:
                # slow contraction: fresh rod blocks at the converged rods for the next calls
                _, J = self._rj(x, tb, phi)
                self._set_blocks(J, qf, self._tkey, x)
                self.stats["refreshed_chords"] += 1
            return x, r, ok
        res_old, H, steps = np.inf, (self._Kb if self.broyden else self._Kinv), None
        for _ in range(max_iterations):
            r = np.real(s.residual(x[None, :], tb, self._zero_g, phi)[0])
            res = self._rows_norm(r)
            if res <= self.tol:
                return x, r, True
            if not res < self.chord_rate * res_old:
                return x, r, False
            res_old = res
            ry = np.where(pad, 0.0, r[blk])
            u = (H @ ry[..., None])[..., 0]
            if steps is not None:  # Broyden's good update per block (vp_model.kernels.coupled_chord.broyden_update)
                ss, su = np.sum(steps * steps, -1), np.sum(steps * u, -1)
                den = su + ss
                up = (np.abs(den) > 1e-12 * ss) & (ss > 0)
                sH = np.einsum("ri,rik->rk", steps, H)
                H -= np.where(up, 1.0 / np.where(up, den, 1.0), 0.0)[:, None, None] * u[:, :, None] * sH[:, None, :]
                u = (H @ ry[..., None])[..., 0]
            dy = -u
            if self.broyden:
                steps = np.where(pad, 0.0, dy)
            x = x.copy()
            x[blk[~pad]] += dy[~pad]
        return x, r, False

    def _chord_broyden(self, x, tb, max_iterations, phi):
        """:func:`vp_model.kernels.coupled_chord.chord_broyden` on the compiled residual's layout."""
        from ..kernels.coupled_chord import chord_broyden

        f = self._fast
        x = np.array(x, dtype=float)
        r = np.empty(f.n)
        ph, has = f._phi(phi)
        a = f.args
        ok, it = chord_broyden(
            x, r, self._Kb, a[13], a[14], self._rod_row, f.scale, float(self.tol), float(self.chord_rate),
            int(max_iterations), tb, self._zero_g, ph, has, *a[:13],
        )  # fmt: skip
        return x, r, bool(ok), int(it)

    def solve(self, qf: np.ndarray, tensions: np.ndarray, derivative: bool = True, phi=None):
        """(Q (n_core,), dQ/dq (n_core, n_core) or None) at real core unknowns ``qf`` (n_core,),
        with the friction forces ``phi`` (R, e) N at the holes (None: frictionless).

        Start: the previous rods moved by their sensitivity dy/dq (a first-order predictor), then
        chord iterations with the previous rod-block factorisation; Newton with fresh Jacobians
        (and backtracking) when those stall, and whenever the derivative is asked for."""
        s = self.sysm
        key = (qf.tobytes(), np.asarray(tensions, dtype=float).tobytes(), None if phi is None else phi.tobytes())
        hit = self._cache.get(key)
        if hit is not None and (hit[1] is not None or not derivative):
            if len(hit) == 3:
                self._dQdphi = hit[2]
            return hit[0], hit[1]
        q = np.zeros((s.S, 3 if s.torsion else 2))
        q[:, : s.nq] = qf.reshape(s.S, s.nq)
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
                x[self._yi] += self._Yf @ (qf - self._q)
                if self.concentric_predictor:  # the rods' geometry moved with the core, exactly
                    pr = s.rod_primal_rows
                    new = self._concentric(q)
                    old = self._conc[1] if self._conc[0] == self._q.tobytes() else self._concentric(self._q_full())
                    x[pr] = self.x[pr] + (new - old)
                    self._conc = (qf.tobytes(), new)
                if self.secant_predictor:  # the learnt remainder of the predictor
                    if self._C is None:
                        self._C = np.zeros_like(self._Yf)
                    x[self._yi] += self._C @ (qf - self._q)
                    self._pred_y = x[self._yi].copy()
                x, r, ok = self._chord(x, qf, tb, phi=phi)
                self.stats["chord_solves"] += 1
        if not ok and not derivative and self.x is not None:
            # the chord stalled: fresh rod blocks, and chord again (a Newton step and its chord
            # continuation per Jacobian; no Jacobian at the end, none is asked for); if that
            # fails too, the concentric start and damped Newton below
            for _ in range(3):
                _, J = self._rj(x, tb, phi)
                self._set_blocks(J, qf, key[1], x)
                x, r, ok = self._chord(x, qf, tb, phi=phi)
                self.stats["refreshed_chords"] += 1
                if ok:
                    break
        if ok:  # the latest rods and core: the next predictor starts here
            if self.secant_predictor and self.x is not None and self._tkey == key[1] and self._C is not None:
                self._secant(qf, x)
            self.x, self._q = x, qf.copy()
        if ok and not derivative:
            Q = r[core] + stiff * qf
            self._remember(key, (Q, None))
            return Q, None
        if self.x is None:
            x = initial_guess(s, q, tb, self._zero_g)  # rods concentric with the core
        elif not ok and not (self._norm(x, tb, phi) < 1.0):  # chord far off: the concentric rods
            x0 = initial_guess(s, q, tb, self._zero_g)
            if self._norm(x0, tb, phi) < self._norm(x, tb, phi):
                x = x0
        it = 0
        while True:
            r, J = self._rj(x, tb, phi)
            res = self._rows_norm(r)
            if res <= self.tol:
                break
            if it >= self.max_iterations or not np.isfinite(res):
                raise ConvergenceError(
                    f"coupled rods: quasi-static rod solve failed after {it} Newton iterations "
                    f"(residual {res:.3e} 1/m)",
                    it,
                    res,
                )
            rj = np.where(pad, 0.0, r[blk])
            dy = -np.linalg.solve(s.rod_blocks(J), rj[..., None])[..., 0]
            step = 1.0
            for _ in range(30):
                xt = x.copy()
                xt[blk[~pad]] += step * dy[~pad]
                if self._norm(xt, tb, phi) < res:
                    break
                step *= 0.5
            x = xt
            it += 1
        self.stats["solves"] += 1
        self.stats["newton_iterations"] += it
        Kcj, Z = self._set_blocks(J, qf, key[1], x)
        dQ = J[np.ix_(core, core)] - np.einsum("rkb,rbc->kc", Kcj, Z) + np.diag(stiff)
        Q = r[core] + stiff * qf
        if self.friction is not None:  # dQ/dphi = -K_cy K_yy^-1 dR_y/dphi
            self._dQdphi = -np.einsum("rkb,rbe->kre", Kcj, self._Kinv @ self._Bphi)
            self._remember(key, (Q, dQ, self._dQdphi))
            return Q, dQ
        self._remember(key, (Q, dQ))
        return Q, dQ

    def _secant(self, qf, x) -> None:
        """Broyden's update of dy/dq from the last converged (q, y) to (qf, x): Y dq = dy."""
        dq = qf - self._q
        dd = float(dq @ dq)
        if dd > 0.0:
            self._C += np.outer(x[self._yi] - self._pred_y, dq / dd)

    def _set_blocks(self, J, qf, tkey, x):
        """Keep K_yy^-1 and the predictor dy/dq of the Jacobian J at rods x, core qf; (K_cy, Z)."""
        s = self.sysm
        Kjc, Kcj = s.core_couplings(J)
        self._Kinv = np.linalg.inv(s.rod_blocks(J))
        Z = self._Kinv @ Kjc  # (R, nb, nk): -dy/dq
        self._Y, self._q, self.x, self._tkey = -Z, qf.copy(), x, tkey
        self._Yf = np.ascontiguousarray(self._Y[~s.blk_pad])  # (rod unknowns, nk): dy/dq on blk[~pad]
        self._C = None  # the secant correction of the predictor (secant_predictor)
        self._Kb = self._Kinv.copy()  # the chord's blocks, improved by Broyden's update (broyden)
        return Kcj, Z

    def _concentric(self, q) -> np.ndarray:
        """The rods' primal unknowns (rod_primal_rows) of :func:`~vp_model.coupled.statics.concentric_rods`
        for the core q (S, nq), from its index maps (the same values, without the full vector)."""
        s = self.sysm
        maps = self.__dict__.get("_conc_maps")
        if maps is None:
            x0 = concentric_rods(s, np.zeros((s.S, 2)))  # builds the system's maps once
            cc, ca, cr, cm, lc, lr, la = s._concentric_maps
            where = {int(r): i for i, r in enumerate(s.rod_primal_rows)}
            pc = np.array([where[int(i)] for i in cc], dtype=int)
            pl = np.array([where[int(i)] for i in lc], dtype=int)
            base = x0[s.rod_primal_rows].copy()
            base[pc] = 0.0
            base[pl] = 0.0
            maps = self._conc_maps = (base, pc, ca, cr, cm, pl, lr[:, None], la, s.r_loc[:, :2].T.copy())
        base, pc, ca, cr, cm, pl, lr, la, rT = maps
        qc = q[:, :2]
        one = 1.0 - qc @ rT  # 1 - k delta per core arc and rod (S, R)
        out = base.copy()
        out[pc] = qc[ca, cm] / one[ca, cr]
        out[pl] = (s.frames.lengths_m[:, None] * one)[la, lr].sum(-1)
        return out

    def _q_full(self):
        s = self.sysm
        q = np.zeros((s.S, 3 if s.torsion else 2))
        q[:, : s.nq] = self._q.reshape(s.S, s.nq)
        return q

    def _remember(self, key, val):
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = val

    def _rows_norm(self, r) -> float:
        v = float(np.max(np.abs(r[self.rows]) / self.sysm.row_scale[self.rows]))
        return v if np.isfinite(v) else np.inf

    def _norm(self, x, tb, phi=None) -> float:
        if self._fast is not None:
            return self._rows_norm(self._fast.residual(x, tb, self._zero_g, phi))
        return self._rows_norm(np.real(self.sysm.residual(x[None, :], tb, self._zero_g, phi)[0]))

    def __call__(self, xf, tensions, xdf=None):
        """Q_rods for free core unknowns ``xf`` (..., n_core) and rates ``xdf`` (friction only),
        real or complex-step lanes (the derivatives are formed only for complex lanes)."""
        xf = np.asarray(xf)
        if self.sysm.R == 0:  # no rods (a tendon-driven design): no rod force on the core
            return np.zeros(xf.shape, dtype=np.result_type(xf, float))
        if xf.ndim == 1 and xf.dtype == np.float64 and self.friction is None:  # one real state (the
            return self.solve(np.ascontiguousarray(xf), tensions, derivative=False)[
                0
            ].copy()  # integrators' right-hand side)
        flat = xf.reshape(-1, xf.shape[-1])
        re = np.real(flat)
        fric = self.friction is not None and xdf is not None
        if fric:
            vflat = np.broadcast_to(np.asarray(xdf), xf.shape).reshape(flat.shape)
            vre = np.real(vflat)
        cplx = (np.iscomplexobj(flat) and bool(np.any(np.imag(flat)))) or (
            fric and np.iscomplexobj(vflat) and bool(np.any(np.imag(vflat)))
        )
        out = np.empty(flat.shape, dtype=np.result_type(xf, xdf if fric else xf, float))
        same = np.all(re == re[:1]) and (not fric or np.all(vre == vre[:1]))
        rows = [slice(None)] if same else [slice(k, k + 1) for k in range(flat.shape[0])]
        for sl in rows:
            q0 = np.ascontiguousarray(re[sl][0])
            phi = dphi = None
            if fric:
                v0 = np.ascontiguousarray(vre[sl][0])
                Q, dQ, phi, dphi = self._solve_with_friction(q0, v0, tensions, cplx)
            else:
                Q, dQ = self.solve(q0, tensions, derivative=cplx)
            out[sl] = Q[None, :] + ((flat[sl] - q0[None, :]) @ dQ.T if cplx else 0.0)
            if fric and cplx:  # d Q / d q-dot through the friction forces
                dQv = np.einsum("krc,rcj->kj", self._dQdphi, dphi)
                out[sl] += (vflat[sl] - v0[None, :]) @ dQv.T
        return out.reshape(xf.shape)

    # ------------------------------------------------------------------ friction
    def _friction_maps(self) -> None:
        """Dmat (R, e, n_core): sliding rates toward the base at the holes from the core rates
        (the concentric rods: d-dot_c = sum over the spans beyond hole c of L_m (q-dot_m . r),
        the rate of Eq. (46)); Bphi (R, nb, e): d R_y / d phi on the rod blocks."""
        s = self.sysm
        fr = s.frames
        n, R, e = fr.subsegments, s.R, s.e_max
        D = np.zeros((R, e, s.S, s.nq))  # the twist (torsion) does not slide the rods (first order)
        for b in range(R):
            eb = int(s.end_disk[b])
            for k in range(eb - 1):  # holes: disks before the end disk
                for sp in range(k + 1, eb):
                    for m in range(sp * n, (sp + 1) * n):
                        D[b, k, m, : s.nc] = fr.lengths_m[m] * s.r_loc[b, : s.nc]
        self._Dmat = D.reshape(R, e, s.S * s.nq)
        B = np.zeros((R, s.blk.shape[1], e))
        for b in range(R):
            for k in range(int(s.end_disk[b])):
                i = np.flatnonzero((s.blk[b] == s.len_idx[b, k]) & ~s.blk_pad[b])
                B[b, i, :k] = 1.0  # length row of span k: + sum_{c < k} phi_c
        self._Bphi = B
        self._dQdphi = np.zeros((s.n_core, R, e))
        self._xe = np.zeros(s.n + 1)  # x and the padding zero, for the index maps

    def normal_forces(self, x) -> np.ndarray:
        """|f_n| (R, e) N: the hole multipliers' parts normal to the rod (as the statics)."""
        s = self.sysm
        if not s.planar:
            return contact_state(s, x, np.zeros(s.R), self._zero_g)["normal_n"]
        xe = self._xe
        xe[:-1] = x
        beta = xe[s.curv_idx[..., 0]]
        h = xe[s.len_idx][:, s.arc_span] / s.m
        th = np.cumsum(beta * h, -1)[:, s.a_end]
        mx, mz = xe[s.pt_idx[..., 0]], xe[s.pt_idx[..., 2]]
        return np.where(s.pt_idx[..., 0] >= 0, np.abs(mx * np.cos(th) - mz * np.sin(th)), 0.0)

    def _solve_with_friction(self, q0, v0, tensions, derivative, max_passes: int = 12):
        """The rods at (q0, v0) with friction consistent with their own normal forces: phi from
        |f_n| of the last solution, re-solved until |f_n| changes by less than 1e-9 of its
        largest value (a fixed point: Newmark's Newton needs Q as a function of the state, not of
        the evaluation history).  (Q, dQ, phi, d phi / d q-dot)."""
        fn_prev = self.normal_forces(self.x) if self.x is not None else None  # what phi is built from
        for _ in range(max_passes):
            phi, dphi = self.friction_forces(v0, fn_prev)
            Q, dQ = self.solve(q0, tensions, derivative=False, phi=phi)
            fn = self.normal_forces(self.x)
            if fn_prev is not None and np.max(np.abs(fn - fn_prev)) <= 1e-9 * max(float(np.max(fn)), 1e-12):
                break
            fn_prev = fn
        else:
            raise ConvergenceError(
                f"coupled rods: friction forces not consistent with the normal forces after "
                f"{max_passes} passes (change {np.max(np.abs(fn - fn_prev)):.3e} N)",
                max_passes,
                float(np.max(np.abs(fn - fn_prev))),
            )
        if derivative:
            phi, dphi = self.friction_forces(v0, fn)
            Q, dQ = self.solve(q0, tensions, derivative=True, phi=phi)
        return Q, dQ, phi, dphi

    def friction_forces(self, v0, fn=None):
        """(phi (R, e) N, d phi / d q-dot (R, e, n_core)): mu |f_n| sat(d-dot / d_sat) of Eq. (45)
        at the core rates ``v0``, |f_n| from the last rods solution (lagged by one evaluation;
        at a converged step they agree)."""
        f = self.friction
        if fn is None:
            fn = self.normal_forces(self.x) if self.x is not None else np.zeros(self._Dmat.shape[:2])
        u = (self._Dmat @ v0) / f.d_sat_m_s
        inside = np.abs(u) < 1.0
        phi = f.mu * fn * np.clip(u, -1.0, 1.0)
        dphi = (f.mu * fn * inside / f.d_sat_m_s)[..., None] * self._Dmat
        return phi, dphi

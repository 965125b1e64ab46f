"""The coupled contact's monolithic Newmark step out of the plane: core accelerations and rods together.

:class:`SpatialMonolithicNewmark` is :class:`~vp_model.coupled.newmark.MonolithicNewmark` (read
its module text: the index-1 DAE, the joint residual, the block-arrow factorisation of the joint
iteration matrix, the refresh rules, the nested fallback) on the spatial coupled system (curvatures
beta, gamma per arc and, with ``torsion``, the core's twist rate tau; free and tied holes; with
and without friction), with the spatial pieces in place of the planar ones:

* the coupled residual and its exact Jacobian (the K_cc, K_cy, K_yc, K_yy blocks) from the
  compiled spatial kernel (:class:`vp_model.kernels.coupled_spatial.SpatialCoupledKernel`,
  ``mode`` 2 of :func:`~vp_model.kernels.coupled_spatial.spatial_kernel` for the residual: the
  rods' station tangents come with it, which friction's normal forces need; ``mode`` 1 for the
  Jacobian), gravity off (the rods' weight is lumped onto the core frames);
* the core's own terms M_wgt, V_wgt (Eqs. (53)-(57)) and the iteration matrix's dV/dq, dV/dq-dot,
  (dM/dq) a from :mod:`vp_model.kernels.coupled_core_spatial` (differences of the exact terms:
  the matrix of a modified Newton need not be exact; the tests hold it to differences of the
  joint residual);
* friction (``Friction.mu > 0``): Eq. (45)'s phi = mu |f_n| sat(d-dot / d_sat) at the iterate,
  |f_n| = |mu_c - (mu_c . t) t| the hole multiplier's part normal to the rod's tangent t there
  (:func:`vp_model.coupled.statics.contact_state`'s), added to the rods' length rows as
  d R / d phi phi (the residual is linear in phi); the matrix carries d phi / d q-dot and
  d |f_n| / d y (the multipliers exactly; the tangents' dependence on the rods' curvatures and
  span lengths by coloured forward differences, :meth:`SpatialMonolithicNewmark._dphi_dy`).

Friction runs take it only with ``spatial(friction=True)`` (off by default: see :data:`_FRICTION`).
Frictionless, the attempts iterate in one compiled call
(:func:`vp_model.kernels.coupled_newmark_spatial.newton_loop`: the residual on a real float64
lane, the core terms, the core solve and the block-arrow solve) and the regular grid steps run in
compiled chunks (:func:`run_chunk`, :func:`~vp_model.kernels.coupled_newmark_spatial.run_steps`,
handed out as the planar chunks are, :mod:`vp_model.coupled.newmark_steps`), and the refresh
inverts each rod's block up to its last unknown (:meth:`SpatialMonolithicNewmark._rod_blocks`);
:func:`compiled_loop` ``(False)`` keeps the previous path (every iteration in Python on the
compiled residual, the complex lane), the tests hold the two together (the same iterations,
the tips ~1e-12 m apart).  Friction keeps the Python iteration.
:func:`solver_for` picks it where :func:`applies` and :func:`spatial` (on by default) and
:func:`vp_model.coupled.newmark.monolithic` hold, else the planar choice of
:func:`vp_model.coupled.newmark.solver_for` (the planar monolithic step, or the nested path);
``info["coupled_step"]`` says "monolithic".  Measured (``python -m validation.bench
coupled_spatial_dynamics``, rod 2-1 10 N, torsion on, 2-core machine at load ~4.5, CPU medians
of 3 interleaved runs): 2.56 s simulated in 0.82 s (free holes) and 1.33 s (tied), 3.1x / 1.9x
real time, against the previous path's 1.75 / 2.14 s (2.15x / 1.6x faster; both paths share
the core terms' real lane and mass-matrix sums, bit for bit the previous ones; the same 13435 /
~12860 Newton iterations, 156 / 149 refreshes, the tips 7e-13 / 6e-12 m apart; the tied run's 8
nested fallbacks, fresh-Jacobian attempts that diverge at rates 1.06-3, take ~25 % of its time);
over 0.1 s 0.05 / 0.05 s against the nested path's 1.28 / 1.04 s, the tips 1.9e-7 / 6.3e-7 m
apart on the same step grid (over 0.03 s 1.4e-7 / 6e-8 m, where the nested path's own answer moves by
1.35e-7 / 1.2e-7 m between newton_tol 1e-8 and 2e-9).  With friction (mu 0.22, 0.1 s, the Python
iteration): 6.0 / 4.1 s against 38 / 33 s, but each path halves its own steps.  ~10 iterations
per step: the predictor a_{n-1} is off by ~0.6 max|a| at the first correction (the unresolved
high modes), then the iteration contracts linearly at rates ~0.1-0.2 even with a fresh matrix
(refreshing after any step of more than 4 iterations still takes ~7.6 per step); of the matrix's
core pieces dV/dq matters (without it 2.6x the iterations), (dM/dq) a and dV/dq-dot hardly
(without them +1 % / -0 %).  A refresh every ~9 steps, ~3.6 ms unloaded (the coupled Jacobian
~0.7 ms, the core terms' differences ~1 ms, the rods' block inverses ~1 ms, the rest Python),
takes ~40 % of the run; an iteration ~45 us (the real residual ~18 us, the core terms ~20 us, the
block-arrow solve ~15 us).  Since (:mod:`vp_model.coupled.newmark_spatial_refresh`, frictionless;
``set_fast(False)`` there keeps the previous path): the matrix's core pieces by one-sided
differences (0.75-1.1 -> 0.3-0.5 ms, the tips ~1e-14 m apart over 0.03 s), the tied holes'
square rod blocks inverted by their halves (the factors 1.45 -> 0.8-1.2 ms), and a step whose
fresh-Jacobian attempt fails is retried with a two-step verdict before the nested attempt (the
tied run's 8 nested attempts, ~0.3 s, replaced by 8 retries of ~13 iterations, on the same
grid; the tips 1.3e-7 m from the previous path's over 2.56 s): in the same run 1.05 -> 0.98 s
(free) and 1.44 -> 0.97 s (tied), 2.6x real time (refreshes 3.4 -> 2.8 ms / 4.1 -> 3.3 ms in the
run, where caches are colder than alone).
Units: SI.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dposv as _dposv

from ..dynamics.integrators import GeneralizedAlpha, NewtonConvergenceError
from ..dynamics.newmark_scheme import STEP_BUDGET
from ..kernels.coupled_core_spatial import SpatialCoreTerms
from . import newmark as _planar
from . import newmark_spatial_refresh as _refresh
from . import newmark_steps as _steps
from .newmark import MonolithicNewmark
from .newmark_steps import constant_tensions, pop_step

__all__ = ["SpatialMonolithicNewmark", "applies", "compiled_loop", "run_chunk", "solver_for", "spatial"]

_ON = [True]
#: [on]: frictionless attempts iterate in one compiled call
#: (:func:`vp_model.kernels.coupled_newmark_spatial.newton_loop`); off: the Python iteration
_COMPILED = [True]
#: [on]: with the compiled iteration, regular grid steps in compiled chunks
#: (:func:`vp_model.kernels.coupled_newmark_spatial.run_steps`, :func:`run_chunk`)
_CHUNKS = [True]
#: [off]: friction runs (``Friction.mu > 0``) take the spatial monolithic step too (off by default:
#: in friction's saturation band its steps fail and fall back to the nested iteration or halve
#: more often than the nested path's, so the two paths leave the common step grid)
_FRICTION = [False]
#: Newton iterations per attempt (``max_newton``, where not given) and the refresh threshold
#: (``refresh_iterations``) of the spatial monolithic step: its joint iteration contracts
#: steadily but slowly after a tension step (rates 0.05-0.5), and a refresh (the coupled
#: Jacobian, the core terms' differences, the rods' block inverses) costs ~11 ms, ~35 iterations
MAX_NEWTON, REFRESH_ITERATIONS = STEP_BUDGET


def spatial(on: bool | None = None, friction: bool | None = None) -> bool:
    """Whether "newmark" runs of the spatial coupled contact take the monolithic step (set it with
    ``on``; off: the nested path, the rods solved inside each right-hand side); ``friction``: runs
    with hole friction too (off by default: the nested path, see :data:`_FRICTION`)."""
    if friction is not None:
        _FRICTION[0] = bool(friction)
    if on is not None:
        _ON[0] = bool(on)
    return _ON[0]


def compiled_loop(on: bool | None = None, chunks: bool | None = None) -> bool:
    """Whether frictionless spatial monolithic attempts run the compiled Newton iteration (set it
    with ``on``; off: the previous path, every iteration in Python on the compiled residual);
    ``chunks``: with it, the regular grid steps in compiled chunks too (on by default; off: one
    compiled iteration per attempt, the steps in Python)."""
    if chunks is not None:
        _CHUNKS[0] = bool(chunks)
    if on is not None:
        _COMPILED[0] = bool(on)
    return _COMPILED[0]


def run_chunk(solver) -> None:
    """Grid steps compiled from the solver's state, buffered (``solver._buf``) and handed out by
    :func:`vp_model.coupled.newmark_steps.pop_step`: :func:`vp_model.coupled.newmark_steps.run_chunk`
    on :func:`vp_model.kernels.coupled_newmark_spatial.run_steps` (the same hand-over: a slow step
    refreshes the Jacobian at its end, a failed attempt at its start before the Python step
    retries it)."""
    from ..kernels.coupled_newmark_spatial import run_steps

    _steps.run_chunk(solver, run_steps)


def applies(system) -> bool:
    """Does the spatial monolithic step apply to ``system``: the spatial coupled contact with rods
    on the numba backend (the compiled spatial residual and Jacobian), no tendons or tip loads, and
    no hole friction unless ``spatial(friction=True)``?"""
    rods = getattr(system, "rods", None)
    if rods is None or system.planar or getattr(system, "external", None) is not None:
        return False
    s = rods.sysm
    if s.R == 0 or s.planar or s.backend != "numba" or (rods.friction is not None and not _FRICTION[0]):
        return False
    return hasattr(s.kernel(), "residual_and_jacobian")


def solver_for(system):
    """The solver "newmark" uses for the coupled ``system``: :class:`SpatialMonolithicNewmark`
    where :func:`applies` (and :func:`spatial`, :func:`~vp_model.coupled.newmark.monolithic` are
    on), else :func:`vp_model.coupled.newmark.solver_for`'s choice."""
    if not (_planar.monolithic() and spatial() and applies(system)):
        return _planar.solver_for(system)

    def make(fun, t0, y0, t_bound, **options):
        ri = max(int(options.get("refresh_iterations", 4)), REFRESH_ITERATIONS)
        options = {"max_newton": MAX_NEWTON, **options, "refresh_iterations": ri}
        return SpatialMonolithicNewmark(fun, t0, y0, t_bound, system=system, **options)

    return make


class SpatialMonolithicNewmark(MonolithicNewmark):
    """:class:`MonolithicNewmark` on the spatial coupled system (see the module text); ``system``
    the :class:`~vp_model.coupled.dynamics.CoupledDynamics` (``planar=False``)."""

    def __init__(self, fun, t0, y0, t_bound, *, system, **options):
        self.system = system
        rods = system.rods
        s = rods.sysm
        self._fast = None
        self._nk, self._n = s.n_core, s.n
        self._stiff = rods._stiff
        self._zero_g = np.zeros(3)
        self._fric = rods.friction
        self._nj = None  # the rods' groups by leading block size (_rod_blocks)
        self._kernel = k = s.kernel()
        self._core = SpatialCoreTerms(system.frames, system.gravity, s.core_stiff_q[:, : s.nq])
        self._bufs = k.record_buffers()
        self._xe = np.zeros(s.n + 1)
        self._work = None
        GeneralizedAlpha.__init__(self, fun, t0, y0, t_bound, **options)  # f0, the step rule: nested
        self._start_joint(rods, s)
        #: grid steps in compiled chunks (frictionless, constant tensions, the compiled iteration on)
        self._chunks = _COMPILED[0] and _CHUNKS[0] and self._fric is None and constant_tensions(self)

    def _step_impl(self):
        """A grid step from the compiled chunk (:func:`run_chunk`), or :class:`GeneralizedAlpha`'s
        step (halved steps, failed attempts, varying tensions, friction)."""
        if self._chunks and self._buf is None and self._level == 0:
            run_chunk(self)
        out = pop_step(self) if self._buf is not None else GeneralizedAlpha._step_impl(self)
        self.system.rods.path.record(self.t, self.X)
        return out

    # --- the spatial pieces ------------------------------------------------------------------
    def _rows(self, X, tb):
        """(R(X) (n,) without friction, the rods' station tangents (R, e, 3)): ``mode`` 2 of the
        compiled spatial kernel, gravity off
        (:meth:`~vp_model.kernels.coupled_spatial.SpatialCoupledKernel.residual_and_tangents`)."""
        return self._kernel.residual_and_tangents(X, tb, self._zero_g, self._bufs)

    def _normal(self, X, st):
        """(|f_n| (R, e) N, its unit direction (R, e, 3)): the hole multipliers' parts normal to the
        rods' tangents ``st`` (padding zero)."""
        s = self.system.rods.sysm
        xe = self._xe
        xe[:-1] = X
        mu = xe[s.pt_idx]
        fv = mu - np.sum(mu * st, -1, keepdims=True) * st
        fn = np.linalg.norm(fv, axis=-1)
        fn = np.where(s.pt_idx[..., 0] >= 0, fn, 0.0)
        nhat = fv / np.where(fn > 0, fn, 1.0)[..., None]
        return fn, nhat

    def _phi(self, X, v, st=None):
        """(phi (R, e) N, d phi / d v (R, e, nk)) of Eq. (45) at the iterate's multipliers and rates."""
        if st is None:
            st = self._rows(X, self._tb(self.t))[1]
        return self.system.rods.friction_forces(v, self._normal(X, st)[0])

    def _dphi_dy(self, X, v, st):
        """d phi / d y (R e, n - nk) = mu sat(d-dot / d_sat) d|f_n|/dy: through the multipliers
        (n-hat) and the rods' tangents at the holes (their primal columns, by forward differences
        coloured as the kernel's lanes: column ``li`` of every rod in one residual, the rods being
        independent)."""
        s, nk, f = self.system.rods.sysm, self._nk, self._fric
        fn, nhat = self._normal(X, st)
        sat = np.clip((self.system.rods._Dmat @ v) / f.d_sat_m_s, -1.0, 1.0)
        out = np.zeros((s.R * s.e_max, self._n - nk))
        w = f.mu * sat[..., None] * nhat  # (R, e, 3)
        ok = s.pt_idx >= 0
        row = np.broadcast_to((np.arange(s.R)[:, None] * s.e_max + np.arange(s.e_max)[None, :])[..., None], ok.shape)
        out[row[ok], s.pt_idx[ok] - nk] = w[ok]
        col = self._kernel.lanes[0]  # (R, nl) the rods' primal columns (-1: none)
        tb = self._tb(self.t)
        rows = np.arange(s.R)[:, None] * s.e_max + np.arange(s.e_max)[None, :]  # (R, e)
        for li in range(col.shape[1]):
            cj = col[:, li]
            use = cj >= 0
            if not use.any():
                break
            e = 1e-7 * np.maximum(np.abs(X[cj[use]]), 1e-2)
            Xp = X.copy()
            Xp[cj[use]] += e
            fp = self._normal(Xp, self._rows(Xp, tb)[1])[0]
            for j in np.flatnonzero(use):
                out[rows[j], cj[j] - nk] += f.mu * sat[j] * (fp[j] - fn[j]) / e[np.flatnonzero(use) == j][0]
        return out

    def _joint_jacobian(self, t, y, X, a=None):
        """The pieces of the iteration matrix (see :meth:`MonolithicNewmark._joint_jacobian`)."""
        nk = self._nk
        q, v = y[:nk], y[nk:]
        Xc = X.copy()
        Xc[:nk] = q
        tb = self._tb(t)
        phi = dphi = st = None
        if self._fric is not None:
            st = self._rows(Xc, tb)[1].copy()
            phi, dphi = self._phi(Xc, v, st)
        _, K = self._kernel.residual_and_jacobian(Xc, tb, self._zero_g, phi)
        M, dW, dVv = _refresh.core_pieces(self, q, v, self.a if a is None else a)
        Minv = np.linalg.inv(M)
        Aq = Minv @ (dW + K[:nk, :nk] + np.diag(self._stiff))
        Av = Minv @ dVv
        Ky_v, Kyy = None, K[nk:, nk:]
        if self._fric is not None:
            Ky_v = (self._Bg @ dphi.reshape(-1, nk))[nk:]
            Kyy = Kyy + self._Bg[nk:] @ self._dphi_dy(Xc, v, st)
        return Aq, Av, Minv @ K[:nk, nk:], K[nk:, :nk], Kyy, Ky_v

    def _residual(self, a, X, q_base, v_base, kq, kv, tb):
        """(n,) at the iterate: r[:nk] = a - M^-1 (V_core + Q), r[nk:] = R_y."""
        nk = self._nk
        q = q_base + kq * a
        v = v_base + kv * a
        X[:nk] = q
        r, st = self._rows(X, tb)
        if self._fric is not None:
            phi = self._phi(X, v, st)[0]
            r += self._Bg @ phi.ravel()
        M, V = self._core.terms(q, v)
        F = V + r[:nk] + self._stiff * q
        _, acc, info = _dposv(M, F)
        if info != 0:
            acc = np.linalg.solve(M, F)
        r[:nk] = a - acc
        return r

    def _solve(self, r):
        """d with G d = r by the kept block-arrow factors, compiled
        (:func:`vp_model.kernels.coupled_newmark.arrow_apply`, the planar chunks' own; its numpy
        twin :meth:`MonolithicNewmark._solve`)."""
        from ..kernels.coupled_newmark import arrow_apply

        blk = self._lu[4]
        if self._work is None or self._work[0].shape != blk.shape:
            self._work = (np.empty(blk.shape), np.empty(self._nk))
        d = np.empty_like(r)
        arrow_apply(*self._lu, np.ascontiguousarray(r), d, *self._work)
        return d

    def _factor(self, h):
        """:meth:`MonolithicNewmark._factor`; on the compiled path (frictionless) with the rods'
        blocks of :meth:`_rod_blocks` (each inverted up to its last unknown) and the Schur
        complement's sum over the rods as one matrix product (the parent's ``einsum``, ~0.4 ms,
        in another order of the sums)."""
        if self._fric is not None or not _COMPILED[0]:
            return MonolithicNewmark._factor(self, h)
        if self._blocks is None:
            try:
                blocks = self._rod_blocks()
            except np.linalg.LinAlgError as exc:
                raise NewtonConvergenceError(
                    f"SpatialMonolithicNewmark: singular rod block at t = {self.t:.6g} s ({exc})", self.t, 0, np.inf
                ) from exc
            if blocks is None:  # padding inside a block: the general path
                return MonolithicNewmark._factor(self, h)
            self._blocks = blocks
        nk, c = self._nk, (1 - self.af) / (1 - self.am)
        kq, kv = c * self.beta * h * h, c * self.gamma * h
        Aq, Av = self._joint[:2]
        DT, Cb, Z0, _ = self._blocks
        s = self.system.rods.sysm
        R, nb = s.blk.shape
        Z = kq * Z0
        Sc = np.eye(nk) - kq * Aq - kv * Av - Cb.reshape(R * nb, nk).T @ Z.reshape(R * nb, nk)
        try:
            Sinv = np.linalg.inv(Sc)
        except np.linalg.LinAlgError as exc:
            raise NewtonConvergenceError(
                f"SpatialMonolithicNewmark: singular iteration matrix at t = {self.t:.6g} s ({exc})", self.t, 0, np.inf
            ) from exc
        if not (np.all(np.isfinite(Sinv)) and np.all(np.isfinite(Z))):
            raise NewtonConvergenceError(
                f"SpatialMonolithicNewmark: singular iteration matrix at t = {self.t:.6g} s", self.t, 0, np.inf
            )
        self._lu = (DT, Cb, Z, Sinv, np.ascontiguousarray(s.blk), np.ascontiguousarray(s.blk_pad))
        self._flat = (np.where(s.blk_pad, 0, s.blk).ravel(), ~s.blk_pad.ravel())
        self._lu_h = h
        self.nlu += 1

    def _rod_blocks(self):
        """(K_yy blocks^-1 transposed (R, nb, nb), K_cy's block columns (R, nb, nk), K_yy^-1 K_yc
        (R, nb, nk), None): the blocks of :meth:`MonolithicNewmark._factor`, each rod's inverse of
        its leading nj x nj block alone (a shorter rod's trailing padding is an identity: the
        prototype's three short rods invert 34 x 34 blocks instead of 66 x 66, a batch per
        block size; tied holes' square blocks by their halves,
        :func:`vp_model.coupled.newmark_spatial_refresh.block_inverses`)."""
        nk = self._nk
        _, _, Acy, Kyc, Kyy, _ = self._joint
        s = self.system.rods.sysm
        if self._nj is None:  # the rods grouped by their blocks' leading size nj (None: padding inside)
            groups = {}
            for j in range(s.R):
                keep = np.flatnonzero(~s.blk_pad[j])
                nj = int(keep[-1]) + 1 if keep.size else 0
                if keep.size != nj:
                    self._nj = ()
                    break
                groups.setdefault((nj, len(s.rod_cols[j])), []).append(j)  # (and the primal unknowns)
            else:
                self._nj = tuple((nj, p, np.array(js)) for (nj, p), js in groups.items())
        if not self._nj:
            return None
        blk = s.blk - nk
        R, nb = blk.shape
        DT = np.zeros((R, nb, nb))
        Z0 = np.zeros((R, nb, nk))
        Cb = np.zeros((R, nb, nk))
        for nj, p, js in self._nj:
            ij = blk[js, :nj]  # (g, nj)
            Dinv = _refresh.block_inverses(Kyy[ij[:, :, None], ij[:, None, :]], p)
            DT[js, :nj, :nj] = np.transpose(Dinv, (0, 2, 1))
            DT[js, nj:, nj:] = np.eye(nb - nj)
            Z0[js, :nj] = Dinv @ Kyc[ij]
            Cb[js, :nj] = -np.transpose(Acy[:, ij], (1, 2, 0))
        return DT, Cb, Z0, None

    def _nested_attempt(self, t, y, h, t_new):
        """The fallback of an attempt that failed with a fresh Jacobian: the two-step retry
        (:func:`vp_model.coupled.newmark_spatial_refresh.retry`, frictionless; with the Python
        iteration its numpy twin), then :meth:`MonolithicNewmark._nested_attempt`."""
        out = _refresh.retry(self, t, y, h, t_new, compiled=_COMPILED[0])
        return out if out is not None else MonolithicNewmark._nested_attempt(self, t, y, h, t_new)

    def _kernel_args(self):
        """The flat arguments of :func:`vp_model.kernels.coupled_newmark_spatial.newton_loop` after
        the factors: L E_c J_c, the friction placeholder, the core terms' and the residual's layout."""
        s = self.system.rods.sysm
        phi = np.zeros((s.R, max(s.e_max, 1)))
        return (np.ascontiguousarray(self._stiff, dtype=float), phi) + tuple(self._core.args) + tuple(self._kernel.args)

    def _newton_joint(self, a_new, X, q_base, v_base, kq, kv, tb):
        """Modified Newton on (a, y) in place; (converged, iterations, rate, max|r_a|): compiled
        (:func:`vp_model.kernels.coupled_newmark_spatial.newton_loop`, the chunks' own callee:
        the attempts off their grid, and every attempt with varying tensions or ``chunks=False``)
        when frictionless and :func:`compiled_loop` is on, else
        :meth:`MonolithicNewmark._newton_python`."""
        if self._fric is not None or not _COMPILED[0]:
            return self._newton_python(a_new, X, q_base, v_base, kq, kv, tb)
        from ..kernels.coupled_newmark_spatial import newton_loop

        if self._kargs is None:
            self._kargs = self._kernel_args()
        T = np.ascontiguousarray(tb, dtype=float)
        ok, it, rate, res = newton_loop(
            a_new, X, q_base, v_base, float(kq), float(kv), float(self.newton_tol * self.a_scale),
            int(self.max_newton), T, self._zero_g, *self._lu, *self._kargs,
        )  # fmt: skip
        return bool(ok), int(it), float(rate), float(res)

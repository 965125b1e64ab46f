"""The spatial monolithic Newmark step's cheaper refresh, its retry before the nested fallback, switches.

Three pieces of :class:`vp_model.coupled.newmark_spatial.SpatialMonolithicNewmark`'s
frictionless path (measured on the 2.56 s rod 2-1 10 N runs, ``python -m validation.bench
coupled_spatial_dynamics``, the previous path beside them):

* :func:`core_pieces`: the iteration matrix's core pieces (d V/d q - (d M/d q) a, d V/d q-dot)
  by one-sided differences (:func:`vp_model.kernels.coupled_newmark_spatial_core.core_matrix_pieces`,
  :data:`ONE_SIDED`): 2 n + 1 evaluations of the core terms, n + 1 with the mass matrix, instead
  of 4 n + 1 and 2 n + 1 (0.75-1.1 -> 0.3-0.5 ms per refresh; the matrix ~3e-7 relative off the
  central differences, the runs' tips ~1e-14 m apart over 0.03 s, the same iterations);
* :func:`block_inverses`: a tied rod's square block [[H, C], [G, 0]] inverted by its halves
  (:data:`HALVES`; the factors 1.45 -> 0.8-1.2 ms; 3e-12 relative of the general inverse);
* :func:`retry` (:data:`RETRY`), below.

:class:`vp_model.coupled.newmark_spatial.SpatialMonolithicNewmark` (frictionless, the compiled
iteration) falls back, when an attempt fails with a fresh Jacobian, to the nested path's own
iteration (:meth:`vp_model.coupled.newmark.MonolithicNewmark._nested_attempt`: a condensed
Jacobian and rod solves, ~25-35 ms on the prototype, 2-core machine).  On the 2.56 s rod 2-1 10 N
run with tied holes the 8 such attempts took ~20 % of the run, and every one of them failed only
by the modified Newton's verdict: with the fresh matrix the rods' corrections contract steadily
(rate ~0.2), but the core's corrections alternate (e.g. max|d_a| 7.5e2, 1.9e3, 4.4e1, 6.4e1,
0.64, 1.9, 0.084, ...: one correction larger than the one before it, "rate 1.06-3"), while the
iteration converges at ~0.06 per two corrections (max|d_y| falls by ~5 at every one).
:func:`retry` runs the attempt once more from the same predictor and matrix with
:func:`two_step_verdict` (the rate over two corrections, sqrt(|d_k| / |d_{k-2}|), failing when
|d_k| >= |d_{k-2}|, and the remaining error rate / (1 - rate) max(|d_k|, |d_{k-1}|) within the
tolerance): 11-13 iterations (~0.6 ms) where the nested attempt took 5-7 of its own, the same
step grid (the nested attempt stays the fallback when the retry fails too).  Compiled: ``mode`` 2 of
:func:`vp_model.kernels.coupled_newmark_spatial.newton_steps`; numpy twin
:func:`newton_two_step_python` (the tests hold them together).

:func:`set_fast` ``(False)`` (all three off) keeps the previous path (the central differences,
the general inverses, the nested attempt straight away), which the bench times beside the
default.  Units: SI.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "HALVES",
    "ONE_SIDED",
    "RETRY",
    "block_inverses",
    "core_pieces",
    "newton_two_step_python",
    "retry",
    "set_fast",
    "two_step_verdict",
]

#: [on]: a frictionless compiled attempt that failed with a fresh Jacobian is retried with the
#: two-step verdict before the nested attempt (off: the nested attempt, the previous path)
RETRY = [True]
#: [on]: frictionless, the iteration matrix's core pieces by one-sided differences
#: (:func:`vp_model.kernels.coupled_newmark_spatial_core.core_matrix_pieces`; off: the central
#: differences of :meth:`~vp_model.kernels.coupled_core_spatial.SpatialCoreTerms.jacobian`)
ONE_SIDED = [True]

#: [on]: the tied holes' square rod blocks inverted by their halves (:func:`block_inverses`)
HALVES = [True]


def set_fast(on: bool) -> None:
    """This module's speed-ups on (the default) or off (the previous path, for the bench)."""
    RETRY[0] = ONE_SIDED[0] = HALVES[0] = bool(on)


def block_inverses(D, h):
    """The inverses of a stack of rod blocks D (g, P, P) with ``h`` primal unknowns first: with
    :data:`HALVES` and P = 2 h, the lower right zero (tied holes: as many compatibility rows as
    primal unknowns), K = [[H, C], [G, 0]] has K^-1 = [[0, G^-1], [C^-1, -C^-1 H G^-1]] (two
    inversions of size h and two products, ~2.5x less arithmetic than one of size 2 h, as
    :func:`vp_model.kernels.coupled_newmark_factor.arrow_blocks` does compiled); else
    ``np.linalg.inv``."""
    P = D.shape[-1]
    if not (HALVES[0] and P == 2 * h and h > 0 and not np.any(D[:, h:, h:])):
        return np.linalg.inv(D)
    g = D.shape[0]
    GC = np.linalg.inv(np.concatenate([D[:, h:, :h], D[:, :h, h:]]))  # G^-1, C^-1 in one call
    Gi, Ci = GC[:g], GC[g:]
    out = np.zeros_like(D)
    out[:, :h, h:] = Gi
    out[:, h:, :h] = Ci
    out[:, h:, h:] = -(Ci @ (D[:, :h, :h] @ Gi))
    return out


def core_pieces(solver, q, v, acc):
    """(M_wgt, d V/d q - (d M/d q) ``acc``, d V/d q-dot) (nk, nk) at (q, v) for the iteration
    matrix: one-sided differences (:data:`ONE_SIDED`, frictionless) or the central ones."""
    core = solver._core
    c = np.ascontiguousarray
    if ONE_SIDED[0] and solver._fric is None:
        from ..kernels.coupled_newmark_spatial_core import core_matrix_pieces

        n = core.n
        M, V, dW, dVv, Mp, Vp = (np.empty((n, n)), np.empty(n), np.empty((n, n)), np.empty((n, n)),
                                 np.empty((n, n)), np.empty(n))  # fmt: skip
        core_matrix_pieces(c(q, dtype=float), c(v, dtype=float), c(acc, dtype=float), *core.args, M, V, dW, dVv, Mp, Vp)
        return M, dW, dVv
    M, _, dV, dMa = core.jacobian(q, v, acc)
    n = dV.shape[0]
    return M, dV[:, :n] - dMa, dV[:, n:]


def two_step_verdict(dn: float, dn_old, dn_old2, tol: float, rate: float):
    """The retry's verdict after a correction of max-norm ``dn`` following ``dn_old`` and
    ``dn_old2`` (None where there was none): (done, converged, rate).  From the third correction
    rate = sqrt(dn / dn_old2), failed when dn >= dn_old2, converged when rate / (1 - rate)
    max(dn, dn_old) <= ``tol``; at the first correction converged when dn <= 1e-3 tol (as
    :func:`vp_model.dynamics.newmark_scheme.newton_verdict`)."""
    if dn_old2 is not None:
        rho = dn / dn_old2 if dn_old2 > 0 else 0.0
        if rho >= 1:
            return True, False, rho
        rate = float(np.sqrt(rho))
        if rate / (1 - rate) * max(dn, dn_old) <= tol:
            return True, True, rate
    elif dn_old is None and dn <= 1e-3 * tol:
        return True, True, rate
    return dn == 0, True, rate


def newton_two_step_python(solver, a_new, X, q_base, v_base, kq, kv, tb):
    """The numpy twin of ``mode`` 2 of :func:`~vp_model.kernels.coupled_newmark_spatial.newton_steps`:
    :meth:`MonolithicNewmark._newton_python` with :func:`two_step_verdict`; (converged,
    iterations, rate, max|r_a|), ``a_new``, ``X`` in place."""
    nk = solver._nk
    tol = solver.newton_tol * solver.a_scale
    rate, dn_old, dn_old2, res = 0.0, None, None, np.inf
    for it in range(1, solver.max_newton + 1):
        r = solver._residual(a_new, X, q_base, v_base, kq, kv, tb)
        res = float(np.abs(r[:nk]).max())
        if not np.isfinite(r.sum()):
            return False, it, np.inf, res
        d = solver._solve(r)
        a_new -= d[:nk]
        X[nk:] -= d[nk:]
        dn = float(np.abs(d[:nk]).max())
        done, ok, rate = two_step_verdict(dn, dn_old, dn_old2, tol, rate)
        if done:
            return ok, it, rate, res
        dn_old2, dn_old = dn_old, dn
    return False, solver.max_newton, rate, res


def retry(solver, t, y, h, t_new, compiled=True):
    """The step (t, y) -> t_new = t + h once more from the predictor with the kept (fresh)
    factors and :func:`two_step_verdict`: :meth:`MonolithicNewmark._attempt`'s result (ok,
    iterations, rate, residual, (a, ah, y) at t_new) when it converges (the rods at t_new
    become ``solver.X``; ``info["retried_steps"]`` counts them), None when it fails or does not
    apply (:data:`RETRY` off, friction: the nested attempt follows); ``compiled``: ``mode`` 2 of
    the compiled iteration, else its numpy twin :func:`newton_two_step_python`."""
    from ..kernels.coupled_newmark_spatial import newton_loop

    if not (RETRY[0] and solver._fric is None):
        return None
    nq = solver.nq
    q, v, a, ah = y[:nq], y[nq:], solver.a, solver.ah
    am, af, g, b = solver.am, solver.af, solver.gamma, solver.beta
    c = (1 - af) / (1 - am)
    ah_base = (af * a - am * ah) / (1 - am)
    q_base = q + h * v + h * h * ((0.5 - b) * ah + b * ah_base)
    v_base = v + h * ((1 - g) * ah + g * ah_base)
    if solver._lu is None or abs(h - solver._lu_h) > 1e-3 * h:
        solver._factor(h)
    a_new = np.array(solver._predict(a, h), dtype=float)
    X = solver.X.copy()
    kq, kv = c * b * h * h, c * g * h
    tb = np.ascontiguousarray(solver._tb(t_new), dtype=float)
    if compiled:
        if solver._kargs is None:
            solver._kargs = solver._kernel_args()
        ok, it, rate, res = newton_loop(
            a_new, X, q_base, v_base, float(kq), float(kv), float(solver.newton_tol * solver.a_scale),
            int(solver.max_newton), tb, solver._zero_g, *solver._lu, *solver._kargs, two_step=True,
        )  # fmt: skip
    else:
        ok, it, rate, res = newton_two_step_python(solver, a_new, X, q_base, v_base, kq, kv, tb)
    solver.newton_iterations += int(it)
    if not ok:
        return None
    solver.info["retried_steps"] = solver.info.get("retried_steps", 0) + 1
    ahn = ah_base + c * a_new
    y_new = np.concatenate([q_base + kq * a_new, v_base + kv * a_new])
    X[: solver._nk] = y_new[:nq]
    solver.X = X
    return True, int(it), float(rate), float(res), (a_new, ahn, y_new)

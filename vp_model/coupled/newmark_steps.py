"""The monolithic Newmark step's grid steps in compiled chunks, and their hand-over to Python.

:class:`vp_model.coupled.newmark.MonolithicNewmark` takes its regular steps (grid steps, no
halving pending, constant tensions on the span) in chunks of :func:`run_chunk`: one call of
:func:`vp_model.kernels.coupled_newmark.run_steps` runs up to :data:`CHUNK` steps with the kept
factorisation and returns when a step needed more than ``refresh_iterations`` Newton
iterations (the Jacobian is then refreshed at its end, as :class:`GeneralizedAlpha` does), when
an attempt fails (the Jacobian is refreshed at that step's start and :class:`GeneralizedAlpha`'s
own step takes it: the retry with a fresh Jacobian, the nested fallback, halving), or at the
span's end.  The accepted steps are buffered and handed to the solver one per
:meth:`~scipy.integrate.OdeSolver.step` (:func:`pop_step`), so the drivers, the counters and the
dense output see the same steps as the Python loop (the tests hold them together);
:data:`STEP_LOOP` ``[0] = False`` runs every step in Python.  The Python steps' Newton attempts
(retries, halved steps, ramped tensions) run as one-step calls of the same kernel
(:func:`attempt`, :data:`ATTEMPTS_IN_CHUNKS`; no second compiled entry point, unlike
``ATTEMPTS_COMPILED``), the kernel's iteration in real arithmetic (:data:`LEAN`), and a failed
monolithic attempt skips the nested one where one already failed from the same step start
(:data:`NESTED_SKIP`, planar steps).
Measured on the 2.56 s rod 1-1 10 N runs side by side (``python -m validation.bench coupled
--dynamics``; the previous path: :func:`vp_model.coupled.newmark_refresh.set_fast` ``(False)``).
Units: SI.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ATTEMPTS_IN_CHUNKS",
    "CHUNK",
    "LEAN",
    "NESTED_SKIP",
    "STEP_LOOP",
    "attempt",
    "attempts_compiled",
    "constant_tensions",
    "kernel",
    "nested_attempt",
    "pop_step",
    "run_chunk",
]

#: steps per compiled chunk (a full chunk simply starts the next)
CHUNK = 512
#: [on]: regular steps in compiled chunks (False: every step through the Python loop)
STEP_LOOP = [True]
#: [on]: the Python steps' attempts (halved steps, retries, ramped tensions) as one-step runs of
#: the chunk kernel (:func:`attempt`: no second compiled entry point); off: the numpy twin
ATTEMPTS_IN_CHUNKS = [True]
#: [on]: the compiled iteration's residual and core terms in real arithmetic, its block solve over
#: the unpadded positions (:func:`vp_model.kernels.coupled_newmark.newton_loop`); off: the complex
#: lanes (the previous path, :mod:`vp_model.kernels.coupled_newmark_reference`; :func:`kernel`)
LEAN = [True]
#: [on]: a failed monolithic attempt goes on to the nested one (:func:`nested_attempt`) unless a
#: nested attempt already failed from the same step start (a longer step, before its halving),
#: and always at ``max_halvings`` (the last resort, whose figures the error reports); off: every
#: time (the previous path).  Measured on the 2.56 s rod 1-1 10 N run (tied, mu 0.22): of 26
#: nested attempts 18 failed (each ~15 ms: a condensed Jacobian and rod solves), 5 of them after
#: one had failed from the same start (none of those succeeded)
NESTED_SKIP = [True]


def constant_tensions(solver) -> bool:
    """Are the rods' tensions constant on the solver's span?  Tensions are piecewise linear between
    the breakpoints that cut the spans, so the ends and the midpoint decide (as
    :func:`vp_model.kernels.ivp.constant_kernel_span`)."""
    f = solver.system.rod_tension
    a, b = solver.t_start, solver.t_bound
    T = np.asarray(f(a), dtype=float)
    return all(np.array_equal(np.asarray(f(t), dtype=float), T) for t in (0.5 * (a + b), b))


def kernel(name: str):
    """The compiled ``run_steps`` / ``newton_loop`` of :mod:`vp_model.kernels.coupled_newmark`, or
    their previous (complex-lane) twins of :mod:`~vp_model.kernels.coupled_newmark_reference`
    with :data:`LEAN` off (the same arguments)."""
    if LEAN[0]:
        from ..kernels import coupled_newmark as k

        return getattr(k, name)
    from ..kernels import coupled_newmark_reference as k

    return getattr(k, name + "_reference")


def run_chunk(solver, run_steps=None) -> None:
    """Run grid steps compiled from the solver's state and buffer them (``solver._buf``):
    ``run_steps`` the chunk kernel (default the planar one, :func:`kernel` ``("run_steps")``; the
    spatial step passes :func:`vp_model.kernels.coupled_newmark_spatial.run_steps`)."""
    if run_steps is None:
        run_steps = kernel("run_steps")
    h = solver.h
    if solver._lu is None or abs(h - solver._lu_h) > 1e-3 * h:
        solver._factor(h)
    if solver._kargs is None:
        solver._kargs = solver._kernel_args()
    nk = solver.nq
    st = np.array([solver.t, solver.t_start, solver.t_bound, h, solver._lu_h, solver.a_scale])
    ist = np.array([solver._k, solver.nsteps_planned, solver._a_prev is not None], dtype=np.int64)
    y, a, ah = solver.y.copy(), solver.a.copy(), solver.ah.copy()
    ap = np.array(solver._a_prev if solver._a_prev is not None else solver.a, dtype=float)
    X = solver.X.copy()
    out = np.empty((CHUNK, 1 + 4 * nk + X.size))  # rows [t, y, a, ah, X] of the accepted steps
    m, status, its = run_steps(
        st, ist, y, a, ah, ap, X, solver.am, solver.af, solver.gamma, solver.beta, float(solver.newton_tol),
        int(solver.max_newton), int(solver.refresh_iterations),
        np.ascontiguousarray(solver._tb(solver.t + h), dtype=float), solver._zero_g, *solver._lu, *solver._kargs, out,
    )  # fmt: skip
    solver.newton_iterations += int(its)
    if m:  # the state after the chunk (t, y, a, ah follow as the buffer is handed out)
        solver._a_prev, solver._h_prev = ap, h
        solver._k, solver.a_scale, solver.X = int(ist[0]), float(st[5]), X
        solver._buf, solver._pos = out[:m], 0
        solver._J_fresh = False
    if status == 1:  # a slow step: the Jacobian refreshed at its end
        solver._refresh(float(st[0]), y.copy(), a.copy())
    elif status == 2 and not solver._J_fresh:  # a failed attempt: refreshed at its start, the Python
        solver._refresh(float(st[0]), y.copy(), a.copy())  # step retries (nested fallback, halving)


def nested_attempt(solver, t, y, h, t_new, failed):
    """The nested attempt after a failed monolithic one (:meth:`MonolithicNewmark._nested_attempt`),
    or ``failed`` (the monolithic attempt's verdict) where :data:`NESTED_SKIP` skips it."""
    skip = NESTED_SKIP[0] and getattr(solver, "_fast", None) is not None  # (planar steps only)
    skip = skip and getattr(solver, "_nested_failed_t", None) == t
    if skip and solver._level < solver.max_halvings:
        return failed
    out = solver._nested_attempt(t, y, h, t_new)
    solver._nested_failed_t = None if out[0] else t
    return out


def attempts_compiled(solver, compiled: bool) -> bool:
    """Does the solver's next Python attempt run as a one-step chunk (:func:`attempt`)?  With the
    compiled chunks on (``compiled``: :func:`vp_model.coupled.newmark.compiled`, and
    :data:`STEP_LOOP`) and :data:`ATTEMPTS_IN_CHUNKS`, planar steps only."""
    return ATTEMPTS_IN_CHUNKS[0] and compiled and STEP_LOOP[0] and getattr(solver, "_att", None) is not None


def attempt(solver, a_new, X, q_base, v_base, kq, kv, tb):
    """One Newton attempt of :meth:`MonolithicNewmark._attempt` (its step ``solver._att`` = (t, y,
    h, t_new) with solver.a, solver.ah, the kept factors) as a one-step run of
    :func:`~vp_model.kernels.coupled_newmark.run_steps` (the same predictor a_{n-1}, bases and
    iteration as the numpy twin): ``a_new``, ``X`` <- the step's end when it converges;
    (converged, iterations, rate, residual) with rate and residual NaN (the kernel does not return
    them; a failed attempt goes on to the nested one, whose figures the errors report).  A step
    the kernel does not take (its h off the factors') goes to the twin."""
    run_steps = kernel("run_steps")
    t, y0, h, t_new = solver._att
    nk = solver.nq
    if solver._kargs is None:
        solver._kargs = solver._kernel_args()
    st = np.array([t, t, t_new, h, solver._lu_h, solver.a_scale])
    ist = np.array([0, 1, solver._a_prev is not None], dtype=np.int64)
    y, a, ah = y0.copy(), solver.a.copy(), solver.ah.copy()
    ap = np.array(solver._a_prev if solver._a_prev is not None else solver.a, dtype=float)
    Xw = X.copy()
    out = np.empty((1, 1 + 4 * nk + X.size))
    m, status, its = run_steps(
        st, ist, y, a, ah, ap, Xw, solver.am, solver.af, solver.gamma, solver.beta, float(solver.newton_tol),
        int(solver.max_newton), 1 << 30, tb, solver._zero_g, *solver._lu, *solver._kargs, out,
    )  # fmt: skip
    if status == 4:
        return solver._newton_python(a_new, X, q_base, v_base, kq, kv, tb)
    if m != 1:
        return False, int(its), np.nan, np.nan
    a_new[:] = a
    X[nk:] = Xw[nk:]
    return True, int(its), np.nan, np.nan


def pop_step(solver):
    """Hand the next buffered step to the solver (its t, y, a, ah, the rods X at its end, and dense
    output): the step points' X are each step's own (the energies' rod starts,
    :mod:`vp_model.coupled.joint_path`)."""
    nk = solver.nq
    row = solver._buf[solver._pos]
    solver._pos += 1
    if solver._pos >= solver._buf.shape[0]:
        solver._buf = None
    t_new = float(row[0])
    y_new = row[1 : 1 + 2 * nk].copy()
    a_new = row[1 + 2 * nk : 1 + 3 * nk].copy()
    solver._dense = (solver.t, solver.y.copy(), solver.a.copy(), t_new, y_new, a_new)
    solver.t_old, solver.t, solver.y = solver.t, t_new, y_new
    solver.a, solver.ah = a_new, row[1 + 3 * nk : 1 + 4 * nk].copy()
    solver.X = row[1 + 4 * nk :].copy()
    return True, None

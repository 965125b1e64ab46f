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
:data:`STEP_LOOP` ``[0] = False`` runs every step in Python.  Units: SI.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CHUNK", "STEP_LOOP", "constant_tensions", "pop_step", "run_chunk"]

#: steps per compiled chunk (a full chunk simply starts the next)
CHUNK = 512
#: [on]: regular steps in compiled chunks (False: every step through the Python loop)
STEP_LOOP = [True]


def constant_tensions(solver) -> bool:
    """Are the rods' tensions constant on the solver's span?  Tensions are piecewise linear between
    the breakpoints that cut the spans, so the ends and the midpoint decide (as
    :func:`vp_model.kernels.ivp.constant_kernel_span`)."""
    f = solver.system.rod_tension
    a, b = solver.t_start, solver.t_bound
    T = np.asarray(f(a), dtype=float)
    return all(np.array_equal(np.asarray(f(t), dtype=float), T) for t in (0.5 * (a + b), b))


def run_chunk(solver) -> None:
    """Run grid steps compiled from the solver's state and buffer them (``solver._buf``)."""
    from ..kernels.coupled_newmark import run_steps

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
        int(solver.max_newton), int(solver.refresh_iterations), solver._tb(solver.t + h), solver._zero_g,
        *solver._lu, *solver._kargs, out,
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

"""Damped Newton with a complex-step Jacobian (all lanes in one batched residual call),
and load continuation in the tensions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = [
    "CHORD_CONTRACTION",
    "LAZY_JACOBIAN",
    "NewtonResult",
    "complex_step_jacobian",
    "newton",
    "sparse_lu",
    "sparse_solve",
]

_H = 1e-30
#: [True]: the fast path forms the Jacobian only where Newton takes a step (see :func:`newton`);
#: [False]: at every iterate, as before (the same iterates)
LAZY_JACOBIAN = [True]
#: ``reuse`` of the Newton from the better starts of spatial solves (:mod:`.rotated_start`,
#: :mod:`.arc_start`): a chord step on the last factors is kept where it cuts |r| by at least
#: this factor (measured on the out-of-plane cases: 0.3 faster than 0.1 and than plain Newton)
CHORD_CONTRACTION = 0.3
#: ... and below ``tol`` it goes on to this fraction of ``tol`` while the chord contracts
CHORD_TIGHTEN = 1e-3


@dataclass
class NewtonResult:
    x: np.ndarray
    converged: bool
    iterations: int
    residual: float
    message: str
    #: Jacobians formed (each a factorisation; fewer than ``iterations`` with chord steps)
    jacobians: int = 0


def color_columns(pattern: np.ndarray) -> np.ndarray:
    """Greedy column colouring of a boolean sparsity pattern (rows, cols): columns of one
    colour share no row, so one complex-step lane per colour recovers all of them."""
    n = pattern.shape[1]
    colors = np.full(n, -1, dtype=int)
    used = np.zeros((n, pattern.shape[0]), dtype=bool)  # used[c]: rows taken by colour c
    nc = 0
    order = np.argsort(-pattern.sum(axis=0), kind="stable")
    for j in order:  # first fit in this order
        rows = np.flatnonzero(pattern[:, j])
        free = ~used[:nc][:, rows].any(axis=1)
        c = int(np.argmax(free)) if free.any() else nc
        nc = max(nc, c + 1)
        colors[j] = c
        used[c, rows] = True
    return colors


def colored_jacobian(fun, x: np.ndarray, pattern: np.ndarray, colors: np.ndarray):
    """r(x) and J from one lane per colour (exact to round-off where ``pattern`` holds)."""
    nc = int(colors.max()) + 1
    X = np.repeat(x[None, :].astype(complex), nc, axis=0)
    X[colors, np.arange(x.size)] += 1j * _H
    out = fun(X)
    D = np.imag(out) / _H  # (nc, rows)
    J = np.where(pattern, D[colors].T, 0.0)
    return np.real(out[0]), J


def complex_step_jacobian(fun, x: np.ndarray, chunk: int | None = None):
    """r(x) and J = dr/dx, exact to round-off: J e_k = Im r(x + i h e_k) / h.

    ``fun`` may carry a ``sparsity`` attribute (pattern, colours): then one lane per colour.
    A shooting problem with ``fast`` set: the linearised-flow Jacobian (scipy CSC) of
    :func:`.flow_jacobian.flow_jacobian` instead (the same values to round-off)."""
    if getattr(fun, "fast", False) and getattr(fun, "sparsity", None) is not None:
        from .flow_jacobian import flow_jacobian

        return flow_jacobian(fun, x)
    sparsity = getattr(fun, "sparsity", None)
    if sparsity is not None:
        return colored_jacobian(fun, x, *sparsity)
    n = x.size
    chunk = chunk or n
    r = None
    cols = []
    for a in range(0, n, chunk):
        b = min(n, a + chunk)
        X = np.repeat(x[None, :].astype(complex), b - a, axis=0)
        X[np.arange(b - a), np.arange(a, b)] += 1j * _H
        out = fun(X)
        cols.append(np.imag(out).T / _H)
        if r is None:
            r = np.real(out[0])
    return r, np.concatenate(cols, axis=1)


def sparse_lu(J: np.ndarray):
    """SuperLU factors of a (dense-stored, sparse) Jacobian.  Also much faster here than dense
    LAPACK, whose threaded BLAS can be oversubscribed (measured 0.13 s vs 2 ms at n = 237)."""
    if hasattr(J, "factor"):  # the fast path's disk-ordered Jacobian (:mod:`.disk_order`)
        return J.factor()
    lu = spla.splu(sp.csc_matrix(J))
    if not np.all(np.isfinite(lu.U.data)) or np.min(np.abs(lu.U.diagonal())) == 0.0:
        raise np.linalg.LinAlgError("singular Jacobian")
    return lu


def sparse_solve(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    return sparse_lu(J).solve(b)


def newton(
    fun,
    x0: np.ndarray,
    *,
    tol: float,
    max_iterations: int,
    chunk: int | None = None,
    max_halvings: int = 12,
    reuse: float | None = None,
) -> NewtonResult:
    """Solve r(x) = 0, |r|_inf <= tol (r already scaled to the residual unit).

    Each step solves J dx = -r and backtracks (halving) until |r|_inf decreases.  The fast
    path forms J only where a step is taken (not at a start or an iterate that is already
    converged): the same iterates, one Jacobian fewer per solve.

    ``reuse`` (fast path; None: off, the default): a chord step with the last LU factors first,
    kept (and counted as an iteration) where it brings |r|_inf down by at least that factor
    (0 < reuse < 1), else a fresh Jacobian at the same point -- a modified Newton for good
    starts (:mod:`.rotated_start`, :mod:`.arc_start`).  Its convergence is linear, so below
    ``tol`` it goes on while the chord contracts, to ``CHORD_TIGHTEN * tol``: where Newton's
    last quadratic step would have landed, the same solution to round-off."""
    x = np.array(x0, dtype=float)
    fast = getattr(fun, "fast", False) and getattr(fun, "sparsity", None) is not None
    lazy = fast and LAZY_JACOBIAN[0]
    reuse = reuse if fast and reuse else None
    if fast:
        from .flow_jacobian import residual
    if lazy:
        r, J, nj = residual(fun, x), None, 0
    else:
        (r, J), nj = complex_step_jacobian(fun, x, chunk), 1
    res = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else np.inf
    lu = None  # the last factors (``reuse``)
    for it in range(max_iterations + 1):
        if res <= tol and (lu is None or res <= CHORD_TIGHTEN * tol):
            return NewtonResult(x, True, it, res, "converged", nj)
        if it == max_iterations or not np.isfinite(res):
            break
        if lu is not None:  # a chord step on the last factors
            try:
                xt = x - lu.solve(r)
            except (np.linalg.LinAlgError, RuntimeError):
                xt = None
            rt = residual(fun, xt) if xt is not None else None
            rest = float(np.max(np.abs(rt))) if rt is not None and np.all(np.isfinite(rt)) else np.inf
            if rest <= reuse * res:
                x, r, res, J = xt, rt, rest, None
                continue
            if res <= tol:  # converged; the chord no longer contracts (round-off)
                return NewtonResult(x, True, it, res, "converged", nj)
            lu = None
        if J is None:  # fast path: r(x) remembered, the lanes only
            (r, J), nj = complex_step_jacobian(fun, x, chunk), nj + 1
        try:
            factors = sparse_lu(J)
            dx = factors.solve(-r)
        except (np.linalg.LinAlgError, RuntimeError):
            return NewtonResult(x, False, it, res, f"singular Jacobian at iteration {it}", nj)
        if not reuse:  # plain Newton frees the factors here, as before (not held through the
            factors = None  # line search: the same memory use as the previous fast path)
        t = 1.0
        for _ in range(max_halvings):
            xt = x + t * dx
            if fast:  # the same r, remembered for the Jacobian at the accepted step
                rt = residual(fun, xt)
            else:
                rt = np.real(fun(xt[None, :].astype(complex))[0])
            rest = float(np.max(np.abs(rt))) if np.all(np.isfinite(rt)) else np.inf
            if rest < res:
                break
            t *= 0.5
        else:
            # no decrease: accept only if already at round-off level
            msg = f"no residual decrease after {max_halvings} halvings at iteration {it}"
            msg = msg if res > 100 * tol else "converged (round-off floor)"
            return NewtonResult(x, res <= 100 * tol, it, res, msg, nj)
        x = xt
        lu = factors if reuse and t == 1.0 else None  # a full step: its factors for the next
        if lazy:
            r, J = rt, None
        else:
            (r, J), nj = complex_step_jacobian(fun, x, chunk), nj + 1
        res = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else np.inf
    return NewtonResult(x, False, max_iterations, res, f"not converged in {max_iterations} iterations", nj)

"""Complex-step derivatives and the damped Newton solver of the VP model.

Every function of the model is analytic in its coordinates (the kinematics, elastic forces,
contact solve and friction saturation decide their branches on real parts), so derivatives
come exactly, to round-off, from the complex step: d f / dx_k = Im f(x + i h e_k) / h with
h = :data:`COMPLEX_STEP`, all lanes x + i h e_k evaluated in one batched call.  The statics
(Newton Jacobian), the dynamics (the implicit integrators' Jacobian) and the modes
(stiffness and damping of the linearisation) use the helpers here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CHORDS",
    "CHORD_MARGIN",
    "COMPLEX_STEP",
    "NewtonReport",
    "chord_converges",
    "chord_plausible",
    "complex_step_jacobian",
    "complex_step_lanes",
    "newton_solve",
]

#: The complex step h: small enough that h^2 terms vanish below round-off, and no
#: subtraction, so the derivative is exact to round-off whatever h.
COMPLEX_STEP = 1e-30


#: a chord step (the previous point's Jacobian kept) is taken where its expected residual
#: res^2 / res_prev is below this fraction of the tolerance (quadratic convergence, e_k+1 ~ C e_k^2,
#: a chord step from x_k+1 with J(x_k) leaves ~C' e_k e_k+1); measured on the coupled statics'
#: tied solves the actual residual was 4-5x the estimate (rod 1-1 / 2-2 30 N: 1.4e-10 / 5.5e-10
#: against 3.3e-11 / 1.1e-10), so 0.15 keeps it below the tolerance with that factor to spare
CHORD_MARGIN = 0.15
#: the coupled statics' chord steps (:meth:`vp_model.kernels.coupled_fast.PlanarCoupledFast.newton`
#: and the spatial loop of :mod:`vp_model.coupled.static_newton`); False: a Jacobian at every point
#: where another step follows (the previous loops, the benchmark's and the tests' switch)
CHORDS = {"on": True}
#: the quadratic-convergence constant assumed before a second residual is known (the coupled
#: statics measured 3e-3 - 6e-3 for residuals of 1e-2 - 3 (1/m); r_k+1 ~ C0 r_k^2)
CHORD_C0 = 1e-2


def chord_converges(res: float, prev: float, tol: float) -> bool:
    """Whether a chord step from scaled residual ``res`` (1/m), reached by a Newton step from
    ``prev`` whose Jacobian it would keep, is expected to meet ``tol``: res^2 / prev <=
    :data:`CHORD_MARGIN` tol."""
    return prev < math.inf and res * res <= CHORD_MARGIN * tol * prev


def chord_plausible(res: float, prev: float, tol: float) -> bool:
    """Whether the Newton step from ``res`` (after ``prev``; inf at the first) is likely to land
    where :func:`chord_converges` holds (within 10x of it): its next residual predicted as res
    (res / prev)^2, or :data:`CHORD_C0` res^2 at the first step.  Where it is, the loop evaluates
    that point's residual alone first and forms its Jacobian only if the chord does not apply."""
    p = res * (res / prev) ** 2 if prev < math.inf else CHORD_C0 * res * res
    return p * p <= 10.0 * CHORD_MARGIN * tol * res


def complex_step_lanes(x: np.ndarray) -> np.ndarray:
    """The lanes x + i h e_k, shape (n, n) for x of shape (n,): lane k perturbs x_k."""
    x = np.asarray(x)
    return x[None, :] + (1j * COMPLEX_STEP) * np.eye(x.size)


def complex_step_jacobian(values: np.ndarray) -> np.ndarray:
    """J[:, k] = d f / d x_k from f evaluated on :func:`complex_step_lanes` (lane axis first)."""
    return np.imag(values).T / COMPLEX_STEP


@dataclass(frozen=True)
class NewtonReport:
    x: np.ndarray
    converged: bool
    iterations: int
    residual: float
    message: str


def newton_solve(
    fun_lanes,
    x0: np.ndarray,
    *,
    scale: float,
    tol: float,
    max_iterations: int,
    xtol: float = 1e-12,
    max_step: float = 5.0,
    floor: float = 100.0,
) -> NewtonReport:
    """Damped Newton for r(x) = 0 with complex-step Jacobian.

    ``fun_lanes(X)`` evaluates the residual on a batch X (B, n) (complex allowed) and returns
    (B, n).  Convergence: |r|_inf / scale <= tol, or, when no step can reduce the residual any
    further (round-off of ill-conditioned contact solves), <= ``floor * tol``.  Steps are
    capped at ``max_step`` in the infinity norm (1/m: a curvature change) and backtracked
    until the residual decreases.  A point where ``fun_lanes`` raises ``numpy.linalg.LinAlgError``
    (a singular contact system at a trial point) has no finite residual: the line search backs off
    from it, and a start there is reported as not converged, never raised to the caller.
    (``xtol`` is accepted and unused.)
    """
    x = np.array(x0, dtype=float)
    E = complex_step_lanes(np.zeros(x.size))

    def evaluate(X):
        try:
            return fun_lanes(X)
        except np.linalg.LinAlgError:  # no finite residual there (see above)
            return np.full(X.shape, np.nan, dtype=complex)

    def norm(r):
        v = np.max(np.abs(r)) / scale
        return v if np.isfinite(v) else np.inf

    lanes = evaluate(x[None, :] + E)
    res = np.inf
    for it in range(max_iterations + 1):
        r = np.real(lanes[0])
        res = norm(r)
        if res <= tol:
            return NewtonReport(x, True, it, res, "converged")
        if it == max_iterations:
            break
        if not np.isfinite(res):  # only at the start: an accepted step has a finite residual
            return NewtonReport(x, False, it, res, "no finite residual at the start (residual inf 1/m)")
        J = complex_step_jacobian(lanes)  # J[:, k] = dr/dx_k
        try:
            dx = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return NewtonReport(x, False, it, res, "singular Jacobian")
        big = np.max(np.abs(dx))
        if big > max_step:
            dx *= max_step / big
        # full step: evaluate residual and Jacobian together (lanes); backtrack on residual only
        x_try = x + dx
        lanes_try = evaluate(x_try[None, :] + E)
        r_try = np.real(lanes_try[0])
        t = 1.0
        while not norm(r_try) <= (1 - 1e-4 * t) * res and t >= 1e-6:
            t *= 0.5
            x_try = x + t * dx
            r_try = np.real(evaluate(x_try[None, :])[0])
            lanes_try = None
        if t < 1e-6 and not norm(r_try) < res:
            if res <= floor * tol:
                return NewtonReport(
                    x, True, it, res, f"converged to the round-off floor (residual {res:.3e} 1/m <= {floor:g} tol)"
                )
            return NewtonReport(x, False, it + 1, res, f"line search failed (residual {res:.3e} 1/m)")
        x = x_try
        lanes = lanes_try if lanes_try is not None else evaluate(x[None, :] + E)
    return NewtonReport(
        x, False, max_iterations, res, f"no convergence in {max_iterations} iterations (residual {res:.3e} 1/m)"
    )

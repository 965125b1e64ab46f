"""Static equilibrium of the VP model: Eq. (4) with zero inertia, two-step Newton (Sec. 6.1).

The residual is the virtual-power sum Q(q) = Q_el + Q_gr + Q_act (N m^2).  It is solved
by damped Newton iterations with a Jacobian from the complex step
(J e_k = Im Q(q + i h e_k) / h, exact to round-off: every function in the model is
analytic in q, see :mod:`vp_model.kinematics`), all lanes evaluated in one batched call.

Two steps, as the paper (Sec. 6.1): first without contact forces (elastic, gravity and the
rods' end forces only), then from that solution with contact and friction.

Planar cases (Sec. 6.1) solve only the n in-plane unknowns beta; spatial cases solve 2n.

Residuals are reported as an equivalent curvature, |Q|_inf / min_m(L_m E_c J_c) (1/m).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, replace

import numpy as np

from .contact import Friction
from .design import RobotDesign
from .loadcase import LoadCase
from .lumping import Lumping
from .model import VPModel, is_planar
from .results import ConvergenceError, StaticResult

__all__ = ["solve_static", "cached_model", "NewtonReport", "newton_solve"]

_H = 1e-30  # complex step


@functools.lru_cache(maxsize=64)
def cached_model(design: RobotDesign, subsegments: int = 1, lumping: Lumping | None = None) -> VPModel:
    """The VP model of a design (cached: designs are frozen and hashable)."""
    return VPModel.from_design(design, subsegments, lumping or Lumping())


@dataclass(frozen=True)
class NewtonReport:
    x: np.ndarray
    converged: bool
    iterations: int
    residual: float
    message: str


def newton_solve(fun_lanes, x0: np.ndarray, *, scale: float, tol: float, max_iterations: int,
                 xtol: float = 1e-12, max_step: float = 5.0, floor: float = 100.0) -> NewtonReport:
    """Damped Newton for r(x) = 0 with complex-step Jacobian.

    ``fun_lanes(X)`` evaluates the residual on a batch X (B, n) (complex allowed) and returns
    (B, n).  Convergence: |r|_inf / scale <= tol, or, when no step can reduce the residual any
    further (round-off of ill-conditioned contact solves), <= ``floor * tol``.  Steps are capped at ``max_step`` in the
    infinity norm (1/m: a curvature change) and backtracked until the residual decreases.
    """
    x = np.array(x0, dtype=float)
    n = x.size
    E = np.eye(n) * (1j * _H)

    def norm(r):
        v = np.max(np.abs(r)) / scale
        return v if np.isfinite(v) else np.inf

    lanes = fun_lanes(x[None, :] + E)
    res = np.inf
    for it in range(max_iterations + 1):
        r = np.real(lanes[0])
        res = norm(r)
        if res <= tol:
            return NewtonReport(x, True, it, res, "converged")
        if it == max_iterations:
            break
        J = np.imag(lanes).T / _H  # J[:, k] = dr/dx_k
        try:
            dx = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return NewtonReport(x, False, it, res, "singular Jacobian")
        big = np.max(np.abs(dx))
        if big > max_step:
            dx *= max_step / big
        # full step: evaluate residual and Jacobian together (lanes); backtrack on residual only
        x_try = x + dx
        lanes_try = fun_lanes(x_try[None, :] + E)
        r_try = np.real(lanes_try[0])
        t = 1.0
        while not norm(r_try) <= (1 - 1e-4 * t) * res and t >= 1e-6:
            t *= 0.5
            x_try = x + t * dx
            r_try = np.real(fun_lanes(x_try[None, :])[0])
            lanes_try = None
        if t < 1e-6 and not norm(r_try) < res:
            if res <= floor * tol:
                return NewtonReport(x, True, it, res, "converged to the round-off floor "
                                    f"(residual {res:.3e} 1/m <= {floor:g} tol)")
            return NewtonReport(x, False, it + 1, res, f"line search failed (residual {res:.3e} 1/m)")
        x = x_try
        lanes = lanes_try if lanes_try is not None else fun_lanes(x[None, :] + E)
    return NewtonReport(x, False, max_iterations, res,
                        f"no convergence in {max_iterations} iterations (residual {res:.3e} 1/m)")


def solve_static(design: RobotDesign, load: LoadCase | None = None, *, subsegments: int = 1,
                 lumping: Lumping | None = None, friction: Friction | None = None,
                 contact_method: str = "direct", planar: bool | None = None,
                 q0: np.ndarray | None = None, two_step: bool = True, tol: float = 1e-9,
                 max_iterations: int = 50, raise_on_failure: bool = False, continuation: bool = True,
                 record: bool = True) -> StaticResult:
    """Static equilibrium of the VP model (Secs. 4-6.1).

    Parameters
    ----------
    design, load
        The robot and the load case (tensions in N, gravity in m/s^2).
    subsegments
        Circular arcs per disk spacing (1 = the paper; 2 n coordinates per spacing).
    lumping
        Mass and inertia lumping (:class:`vp_model.lumping.Lumping`); statics uses masses only.
    friction
        Friction coefficient and iteration rule (:class:`vp_model.contact.Friction`).
    contact_method
        ``"direct"`` (closed-form least squares) or ``"iterative"`` (the paper's lsqnonlin
        route with the Jacobian of Eq. (59)).  The Newton Jacobian always uses the direct
        solver (both give the same contact forces).
    planar
        Solve only the beta unknowns; ``None`` decides from the load (:func:`is_planar`).
    q0
        Initial coordinates (S, 2) in 1/m; default straight (a regular point here).
    tol
        Residual tolerance as an equivalent curvature (1/m).
    continuation
        If Newton fails from the two-step start, ramp the tensions from zero in 4, then 16,
        steps (each from the previous equilibrium); every attempt is listed in
        ``details['steps']``.

    Returns a :class:`~vp_model.results.StaticResult`; ``converged`` False (or
    :class:`ConvergenceError` with ``raise_on_failure``) when Newton fails.
    """
    t0 = time.perf_counter()
    load = load or LoadCase()
    friction = friction or Friction()
    if contact_method not in ("direct", "iterative"):
        raise ValueError(f"contact_method must be 'direct' or 'iterative', got {contact_method!r}")
    if not (tol > 0):
        raise ValueError(f"tol must be > 0 (1/m), got {tol!r}")
    model = cached_model(design, subsegments, lumping or Lumping())
    fr = model.frames
    S = fr.n_frames
    tensions = load.tension_vector(design)
    g = load.gravity_vector_m_s2
    if planar is None:
        planar = is_planar(fr, tensions, g)
    q_init = np.zeros((S, 2)) if q0 is None else np.array(q0, dtype=float).reshape(S, 2)
    scale = float(np.min(fr.lengths_m * fr.core_ej))

    def to_q(X):
        if planar:
            Q = np.zeros(X.shape[:-1] + (S, 2), dtype=X.dtype)
            Q[..., 0] = X
            return Q
        return X.reshape(X.shape[:-1] + (S, 2))

    def from_q(Q):
        return Q[..., 0] if planar else Q.reshape(Q.shape[:-2] + (2 * S,))

    def make(load: LoadCase, contacts: bool, method: str):
        def fun(X):
            return from_q(model.generalised_forces(to_q(X), load, friction, planar=planar,
                                                    contacts=contacts, method="direct"))
        if method == "direct":
            return fun

        def fun_iter(X):  # residual from the paper's route, Jacobian (imaginary parts) from direct
            out = fun(X)
            r_it = from_q(model.generalised_forces(to_q(np.real(X[:1])), load, friction, planar=planar,
                                                    contacts=contacts, method="iterative"))[0]
            return out + (r_it - np.real(out[0]))[None, :]
        return fun_iter

    x = from_q(q_init)
    total_it = 0
    steps = []
    actuated = bool(np.any(tensions))

    def attempt(x_start, ld, contacts, method, label):
        nonlocal total_it
        rep_ = newton_solve(make(ld, contacts, method), x_start, scale=scale, tol=tol,
                            max_iterations=max_iterations)
        steps.append({"step": label, "iterations": rep_.iterations, "residual": rep_.residual,
                      "converged": rep_.converged})
        total_it += rep_.iterations
        return rep_

    if two_step and actuated:
        rep1 = attempt(x, load, False, "direct", "without contact forces")
        if rep1.converged:
            x = rep1.x
    rep = attempt(x, load, True, contact_method, "with contact and friction" if actuated else "single step")
    if not rep.converged and actuated and continuation:
        # adaptive load continuation: ramp the tensions from zero, halving the increment
        # after a failed step and growing it after a success
        lam, dlam, xc = 0.0, 0.25, from_q(q_init)
        rc = rep
        while lam < 1.0 and dlam >= 1.0 / 1024:
            trial = min(1.0, lam + dlam)
            ld = replace(load, tensions_n={r: v * trial for r, v in load.tensions_n.items()})
            rc = attempt(xc, ld, True, contact_method, f"continuation to {trial:.4f} of the tensions")
            if rc.converged:
                lam, xc, dlam = trial, rc.x, dlam * 1.5
            else:
                dlam *= 0.5
        if lam == 1.0:
            rep = rc
    q = to_q(rep.x)
    kin = model.kinematics(q, planar)
    _, info = model.generalised_forces(q, load, friction, planar=planar, method=contact_method,
                                       record=True, kin=kin)
    wall = time.perf_counter() - t0
    message = rep.message
    if info is not None and not info.converged:
        message += "; friction iteration did not reach its tolerance"
    if not rep.converged:
        message = (f"VP static solve failed: {rep.message} after {total_it} Newton iterations, "
                   f"residual {rep.residual:.3e} 1/m (tol {tol:g})")
        if raise_on_failure:
            raise ConvergenceError(message, total_it, rep.residual)
    details = {
        "beta": q[:, 0],
        "gamma": q[:, 1],
        "planar": bool(planar),
        "residual_unit": "1/m (|Q|_inf / min L E_c J_c)",
        "contact_forces": info.to_dict() if info is not None else {},
        "friction": {"mu": friction.mu, "iterations": friction.iterations, "tol": friction.tol},
        "contact_method": contact_method,
        "steps": steps,
        "load_case": load.label(),
        "tensions_n": dict(load.tensions_n),
        "gravity_m_s2": load.gravity_m_s2,
    }
    details.update(fr.describe())
    return StaticResult(model="vp", converged=bool(rep.converged and (info is None or info.converged)),
                        disk_positions_m=kin.p[fr.disk_frames], dofs=rep.x.size, wall_time_s=wall,
                        iterations=total_it, residual=rep.residual, message=message,
                        curvatures_per_m=np.array(q, dtype=float), details=details)

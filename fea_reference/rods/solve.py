"""``solve_static``: the rods reference model's entry point (shooting or energy method)."""

from __future__ import annotations

import dataclasses

import numpy as np

from vp_model.design import RobotDesign
from vp_model.loadcase import BoundLoad
from vp_model.results import InputError

from .layout import build_layout, is_planar_case
from .newton import newton
from .options import RodsOptions
from .unknowns import build_unknowns

__all__ = ["build_problem", "chord_ivp", "continuation", "initial_guess", "solve_friction", "sparsity_of"]

RESIDUAL_UNIT = (
    "m, equivalent length: max of rod-to-hole position mismatch (m), slope mismatch (rad) "
    "times the disk spacing, core tip force times L^3/(3 EI_core) and tip moment times "
    "L^2/(2 EI_core)"
)


def _planar_decision(design: RobotDesign, load: BoundLoad, o: RodsOptions) -> bool:
    auto = is_planar_case(design, load.tensions, load.gravity)
    if o.planar is None:
        return auto
    if o.planar and not auto:
        raise InputError(
            "RodsOptions.planar=True but the case is not planar (a tensioned rod or gravity "
            "leaves the x-z plane, or the rod layout is not mirror-symmetric about it)",
            field="planar",
        )
    return bool(o.planar)


def build_problem(design: RobotDesign, load: BoundLoad, o: RodsOptions, planar: bool):
    """(layout, residual function object) for the shooting method."""
    from .shooting_planar import PlanarShooting
    from .shooting_spatial import SpatialShooting

    lay = build_layout(design, load, planar)
    unk = build_unknowns(lay, planar, o.holes == "tied")
    cls = PlanarShooting if planar else SpatialShooting
    kw = {"tied": o.holes == "tied", "actuator": o.tension_at == "actuator"}
    prob = cls(lay, unk, steps=o.steps_per_spacing, **kw)
    prob.fast = bool(o.fast)
    prob.sparsity = sparsity_of(prob)
    return lay, prob


_SPARSITY_CACHE: dict = {}


def sparsity_of(prob):
    """Structural Jacobian pattern (one dense complex-step Jacobian of a one-step copy at a
    generic point) and its column colouring; cached per problem structure (incl. the friction
    and stick sets)."""
    from .newton import color_columns, complex_step_jacobian

    lay, unk = prob.lay, prob.unk
    key = (
        type(prob).__name__,
        lay.n_disks,
        tuple(lay.term),
        tuple(lay.hole_local_m.ravel()),
        tuple(lay.count),
        prob.tied,
        prob.actuator,
        bool(prob.mu),
    )
    if key not in _SPARSITY_CACHE:
        coarse = type(prob)(
            dataclasses.replace(lay, tension=lay.tension + 1.0, gravity=lay.gravity + 1.0),
            unk,
            steps=1,
            tied=prob.tied,
            actuator=prob.actuator,
        )
        coarse.mu, coarse.fric_eps = (0.3 if prob.mu else 0.0), 1e-3
        rng = np.random.default_rng(0)
        coarse_x = initial_guess(coarse) + 1e-3 * rng.standard_normal(unk.n)
        if getattr(prob, "fast", False):  # the same dense Jacobian by the linearised flow
            from .disk_order import probed_pattern
            from .flow_jacobian import dense_jacobian

            coarse.fast = True
            pattern = None if prob.mu else probed_pattern(coarse, coarse_x)
            if pattern is None:
                pattern = dense_jacobian(coarse, coarse_x) != 0.0
        else:
            _, J = complex_step_jacobian(coarse, coarse_x)
            pattern = J != 0.0
        _SPARSITY_CACHE[key] = (pattern, color_columns(pattern))
    return _SPARSITY_CACHE[key]


def initial_guess(prob) -> np.ndarray:
    lay, unk = prob.lay, prob.unk
    x = np.zeros(unk.n + 1)
    s0 = np.concatenate([[0.0], np.cumsum(lay.spans_m)[:-1]])  # arc length at each span start
    T = float(np.sum(lay.tension))
    if prob.planar:
        x[unk.core0] = [0.0, -T, 0.0]
        x[unk.core_state[:, 1]] = s0
        x[unk.core_state[:, 4]] = -T
        for r in range(lay.n_rods):
            x[unk.rod_state[r, :, 0]] = lay.hole_local_m[r, 0]
            x[unk.rod_state[r, :, 1]] = s0
            x[unk.rod_state[r, :, 4]] = lay.tension[r]
    else:
        x[unk.core0] = [0.0, 0.0, -T, 0.0, 0.0, 0.0]
        x[unk.core_state[:, 2]] = s0
        x[unk.core_state[:, 8]] = -T
        for r in range(lay.n_rods):
            x[unk.rod_state[r, :, 0]] = lay.hole_local_m[r, 0]
            x[unk.rod_state[r, :, 1]] = lay.hole_local_m[r, 1]
            x[unk.rod_state[r, :, 2]] = s0
            x[unk.rod_state[r, :, 8]] = lay.tension[r]
    for r in range(lay.n_rods):
        x[unk.ell[r]] = lay.spans_m
    return x[:-1]


def scaled_problem(prob, lam: float):
    """The same residual with every tension scaled by ``lam``."""
    p2 = prob.__class__.__new__(prob.__class__)
    p2.__dict__.update(prob.__dict__)
    p2.lay = dataclasses.replace(prob.lay, tension=prob.lay.tension * lam)
    return p2


def _ramp(solve_at, x_start: np.ndarray, o: RodsOptions, key: str, attempt_key: str):
    """Ramps of ``o.continuation_steps`` steps of a factor 0 -> 1: ``solve_at(factor, x)`` is one
    Newton solve.  Returns (x, converged, total iterations, last report, attempts, steps used);
    each attempt records its step count under ``attempt_key`` and its steps' factor under ``key``."""
    attempts, total, last = [], 0, None
    for nsteps in o.continuation_steps:
        x, ok, steps = x_start.copy(), True, []
        for i in range(1, nsteps + 1):
            rep = solve_at(i / nsteps, x)
            total += rep.iterations
            last = rep
            steps.append(
                {
                    key: i / nsteps,
                    "iterations": rep.iterations,
                    "jacobians": rep.jacobians,
                    "residual": rep.residual,
                    "converged": rep.converged,
                    "message": rep.message,
                }
            )
            if not rep.converged:
                ok = False
                break
            x = rep.x
        attempts.append({attempt_key: nsteps, "converged": ok, "steps": steps})
        if ok:
            return x, True, total, last, attempts, nsteps
    return last.x, False, total, last, attempts, None


def continuation(prob, x_start: np.ndarray, o: RodsOptions, reuse: float | None = None):
    """Newton on the full load, then ramps of ``o.continuation_steps`` steps; returns
    (x, converged, total iterations, residual, message, attempts).  ``reuse``: chord steps on
    the last factors where they contract |r| by that factor (:func:`.newton.newton`)."""

    def solve_at(lam, x):
        p = scaled_problem(prob, lam) if lam != 1.0 else prob
        return newton(p, x, tol=o.tol, max_iterations=o.max_iterations, reuse=reuse)

    x, ok, total, last, attempts, nsteps = _ramp(solve_at, x_start, o, "load_factor", "ramp_steps")
    if ok:
        return x, True, total, last.residual, f"converged ({nsteps} load step(s))", attempts
    return (
        x,
        False,
        total,
        last.residual,
        (
            f"not converged: {total} Newton iterations in {len(attempts)} continuation attempt(s), "
            f"last residual {last.residual:.3e} m ({last.message})"
        ),
        attempts,
    )


def solve_friction(prob, x0: np.ndarray, o: RodsOptions):
    """Coulomb friction ``o.mu`` at the holes (:mod:`.friction`) from the frictionless solution
    ``x0``: Newton with mu ramped in 1, then 4, 16 ... steps (``o.continuation_steps``);
    returns (x, converged, iterations, residual, message, attempts)."""
    prob.mu, prob.fric_eps = float(o.mu), float(o.friction_regularization_m)
    prob.refresh_sparsity()

    def solve_at(factor, x):
        prob.mu = o.mu * factor
        return newton(prob, x, tol=o.tol, max_iterations=o.max_iterations)

    x, ok, total, last, attempts, nsteps = _ramp(solve_at, x0, o, "friction_factor", "friction_ramp_steps")
    prob.mu = float(o.mu)
    if ok:
        return x, True, total, last.residual, f"converged (friction in {nsteps} step(s))", attempts
    return (
        x,
        False,
        total,
        last.residual,
        f"not converged with friction mu={o.mu}: last residual {last.residual:.3e} m ({last.message})",
        attempts,
    )


def chord_ivp(prob, x: np.ndarray, o: RodsOptions, max_iterations: int = 20):
    """The integrator cross-check: the same equations with every span integrated by scipy's
    adaptive DOP853 (rtol 1e-13) instead of fixed-step RK4 / RKMK4 (planar: theta form;
    spatial: rotation-matrix form, see :meth:`.SpatialShooting._integrate_ivp`), solved by
    chord iterations from the fixed-step solution with its Jacobian."""
    from .newton import complex_step_jacobian, sparse_lu

    _, J = complex_step_jacobian(prob, x)
    lu = sparse_lu(J)
    p2 = prob.__class__.__new__(prob.__class__)
    p2.__dict__.update(prob.__dict__)
    p2.ivp = True
    res = np.inf
    for it in range(1, max_iterations + 1):
        r = np.real(p2(x[None, :].astype(float))[0])
        res = float(np.max(np.abs(r)))
        if res <= max(o.tol, 1e-12):
            return x, True, it, res, f"converged (fixed-step start, {it} DOP853 chord iteration(s))"
        x = x - lu.solve(r)
    return (
        x,
        False,
        max_iterations,
        res,
        f"not converged: {max_iterations} DOP853 chord iterations, residual {res:.3e} m",
    )

"""``solve_static`` of the rods reference model."""

from __future__ import annotations

import time

import numpy as np

from vp_model.design import RobotDesign
from vp_model.loadcase import LoadCase
from vp_model.results import ConvergenceError, StaticResult

from .options import RodsOptions
from .result import assemble
from .solve import RESIDUAL_UNIT, _planar_decision, build_problem, chord_ivp, continuation, initial_guess

__all__ = ["solve_static"]


def solve_static(design: RobotDesign, load: LoadCase | None = None,
                 options: RodsOptions | None = None) -> StaticResult:
    """Static equilibrium of the multi-backbone Kirchhoff-rod reference.

    Every backbone (core and each rod) is an inextensible, unshearable Kirchhoff rod;
    disks are rigid and fixed to the core; rods slide frictionless through the holes
    (``options.holes``), are clamped to their end disk and pass a slope-holding guide in
    the base plate where T acts (``options.tension_at``).  ``options.method`` picks the
    multiple-shooting solver (default) or the independent discrete-energy cross-check
    (planar cases).  Never returns a silently non-converged answer: ``converged=False``
    with iterations and residual in ``message``, or ConvergenceError with
    ``options.raise_on_failure``.
    """
    t0 = time.perf_counter()
    if not isinstance(design, RobotDesign):
        raise ValueError(f"design must be a RobotDesign, got {type(design).__name__}")
    load = LoadCase() if load is None else load
    o = RodsOptions() if options is None else options
    if not isinstance(o, RodsOptions):
        raise ValueError(f"options must be a RodsOptions, got {type(o).__name__}")
    planar = _planar_decision(design, load, o)
    lay, prob = build_problem(design, load, o, planar)
    x, ok, iters, res, msg, attempts = continuation(prob, initial_guess(prob), o)
    if o.method == "ivp" and ok:
        x, ok, it2, res, msg = chord_ivp(prob, x, o)
        iters += it2
        attempts.append({"ivp_chord_iterations": it2, "residual": res, "converged": ok})
    disk_p, curv, contact, details = assemble(design, load, prob, x)
    wall = time.perf_counter() - t0
    if not ok and o.raise_on_failure:
        raise ConvergenceError(f"rods reference: {msg}", iterations=iters, residual=res)
    details.update({
        "holes": o.holes, "tension_at": o.tension_at, "mu": o.mu, "method": o.method,
        "path": "planar" if planar else "spatial",
        "discretisation": {"steps_per_spacing": o.steps_per_spacing,
                           "integrator": ("scipy DOP853, rtol 1e-13 (adaptive)" if o.method == "ivp" else
                                          "RK4 (planar)" if planar else "RKMK4 (spatial, Lie-group RK4)"),
                           "formulation": "multiple shooting, one start state per span and backbone"},
        "attempts": attempts, "residual_unit": RESIDUAL_UNIT,
        "jacobian_lanes": int(prob.sparsity[1].max() + 1),
    })
    return StaticResult(model="rods", converged=bool(ok), disk_positions_m=disk_p, dofs=int(prob.unk.n),
                        wall_time_s=wall, iterations=int(iters), residual=float(res),
                        message=msg if ok else f"rods reference {msg}", curvatures_per_m=curv,
                        contact_forces_n=contact, details=details)

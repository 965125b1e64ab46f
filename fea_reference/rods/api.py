"""``solve_static`` of the rods reference model."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from vp_model.design import RobotDesign
from vp_model.loadcase import BoundLoad, LoadCase, bind
from vp_model.results import ConvergenceError, InputError, StaticResult

from .arc_start import PLANAR_CHORD, arc_start, planar_path_start
from .newton import CHORD_CONTRACTION
from .options import RodsOptions
from .planar_start import planar_start
from .result import assemble, assemble_energy
from .rotated_start import rotated_start
from .solve import (
    RESIDUAL_UNIT,
    _planar_decision,
    build_problem,
    chord_ivp,
    continuation,
    initial_guess,
    solve_friction,
)

__all__ = ["solve_static"]


def _energy(design, load: BoundLoad, o: RodsOptions, planar: bool):
    from .energy_planar import PlanarEnergy
    from .friction import displacements
    from .layout import build_layout

    if not planar:
        raise InputError(
            "RodsOptions.method='energy' (the discrete-energy cross-check) is planar only; "
            "use method='shooting' or 'ivp' for spatial cases",
            field="method",
        )
    lay = build_layout(design, load, True)
    kw = {"tied": o.holes == "tied", "actuator": o.tension_at == "actuator", "n_el": o.elements_per_spacing}
    pe = PlanarEnergy(lay, **kw)
    v, ok, iters, res, msg, attempts = pe.solve(o.tol, o.max_iterations, o.continuation_steps)
    if o.mu > 0 and ok:
        # friction from the frictionless solution: d_c unknowns start at their values there
        pf = PlanarEnergy(lay, friction_mu=o.mu, friction_eps=o.friction_regularization_m, **kw)
        v0 = np.zeros(pf.n)
        v0[: v.size] = v
        st = pe.state(v)
        ell = np.stack([np.pad(e, (0, lay.n_disks - e.size)) for e in st["ell"][1:]], axis=1)
        d = displacements(lay, ell).T
        v0[pf.disp[pf.disp >= 0]] = d[pf.disp >= 0]
        pe = pf
        v, ok, it2, res, msg, att2 = pe.solve(o.tol, o.max_iterations, o.continuation_steps, v0=v0, ramp="friction")
        iters += it2
        attempts += [{"friction": True, **a} for a in att2]
    disk_p, curv, contact, details = assemble_energy(design, load, pe, v)
    if o.mu > 0:
        st = pe.state(v)
        details["friction"] = {
            n: {"displacement_m": st["disp"][r, : int(lay.term[r]) - 1].tolist()}
            for r in range(lay.n_rods)
            for n in lay.names[r]
        }
    return lay, pe.n, v, ok, iters, res, msg, attempts, disk_p, curv, contact, details


def _friction_details(prob, x, o):
    """Per design rod and hole: displacement d_c (m), friction force phi (N) and its ratio to
    mu |f_n| (+-1: sliding, |ratio| < 0.99: regularised stick)."""
    from .friction import displacements, friction_force

    lay = prob.lay
    _, rec = prob(x[None, :], record=True)
    fn = np.abs(rec["normal_force"][0])
    d = displacements(lay, rec["ell"][0])
    phi = friction_force(prob, rec["ell"][0], fn)
    out = {}
    for b, names in enumerate(lay.names):
        t = int(lay.term[b]) - 1
        ratio = phi[:t, b] / np.maximum(o.mu * fn[:t, b], 1e-300)
        for name in names:
            out[name] = {
                "displacement_m": d[:t, b].tolist(),
                "friction_force_n": (phi[:t, b] / lay.count[b]).tolist(),
                "ratio_to_coulomb": ratio.tolist(),
                "sliding": (np.abs(ratio) > 0.99).tolist(),
            }
    return out


def _warm_fits(prob, warm) -> bool:
    """A previous load's solution (a tension sweep) fits this problem's unknowns."""
    return warm is not None and warm[0] == (type(prob).__name__, prob.lay.names, prob.unk.n)


def _warm_continuation(prob, o: RodsOptions, warm):
    """Newton from ``warm`` = (structure key, x) of a previous load of the same design (a
    tension sweep), the load at once; the usual continuation from the straight guess if the
    structure differs or that fails.  Returns continuation's tuple."""
    key = (type(prob).__name__, prob.lay.names, prob.unk.n)
    if warm is not None and warm[0] == key:
        x, ok, iters, res, msg, attempts = continuation(prob, warm[1], dataclasses.replace(o, continuation_steps=(1,)))
        attempts = [{"warm_start": True, **a} for a in attempts]
        if ok:
            return x, ok, iters, res, f"{msg}, warm start from the previous load", attempts
        x, ok, it2, res, msg, att2 = continuation(prob, initial_guess(prob), o)
        return x, ok, iters + it2, res, msg, attempts + att2
    return continuation(prob, initial_guess(prob), o)


#: The better starts of spatial solves (``RodsOptions.planar_start``) and of the planar path
#: (``planar_arc``): attempts key, what the message says, chord steps (:func:`.newton.newton`
#: ``reuse``; a list: read at the call) from there or not
_STARTS = {
    "planar": ("planar_start", "the planar solution", None),
    "turned": ("turned_planar_start", "the turned planar solution", CHORD_CONTRACTION),
    "arc": ("arc_start", "the constant-curvature arcs", CHORD_CONTRACTION),
    "planar_arc": ("arc_start", "the constant-curvature arcs", PLANAR_CHORD),
}


def _from_start(prob, o: RodsOptions, warm, kind: str, x0, planar_iterations: int = 0, planar_msg: str = ""):
    """Spatial Newton from a better start (``kind``: the planar solution,
    :func:`.planar_start.planar_start`; that of the case turned into its rods' plane,
    :func:`.rotated_start.rotated_start`; the constant-curvature arcs,
    :func:`.arc_start.arc_start`), the load at once; the usual start (:func:`_warm_continuation`)
    if that fails.  Iterations: the planar solve's too."""
    key, what, reuse = _STARTS[kind]
    x, ok, iters, res, msg, attempts = continuation(prob, x0, dataclasses.replace(o, continuation_steps=(1,)), reuse)
    attempts = [{key: True, "planar_iterations": planar_iterations, **a} for a in attempts]
    iters += planar_iterations
    if ok:
        return x, ok, iters, res, f"{msg}, from {what}" + (f" ({planar_msg})" if planar_msg else ""), attempts
    x, ok, it2, res, msg, att2 = _warm_continuation(prob, o, warm)
    return x, ok, iters + it2, res, msg, attempts + att2


def _from_planar_arcs(prob, o: RodsOptions, x0):
    """The planar path from the planar arcs (:func:`.arc_start.planar_path_start`) with chord
    steps: they replace the straight guess of the load-at-once attempt (the first of
    ``o.continuation_steps``, a 1); the ramps of the others from the straight guess if that fails
    (the iterations of both counted)."""
    key, what, reuse = _STARTS["planar_arc"]
    at_once = dataclasses.replace(o, continuation_steps=(1,))
    x, ok, iters, res, msg, attempts = continuation(prob, x0, at_once, reuse[0])
    attempts = [{key: True, **a} for a in attempts]
    if ok or len(o.continuation_steps) == 1:
        return x, ok, iters, res, f"{msg}, from {what}" if ok else msg, attempts
    rest = dataclasses.replace(o, continuation_steps=o.continuation_steps[1:])
    x, ok, it2, res, msg, att2 = continuation(prob, initial_guess(prob), rest)
    return x, ok, iters + it2, res, msg, attempts + att2


def _friction(prob, x, o: RodsOptions, x_planar_friction):
    """The friction stage (:func:`.solve.solve_friction`): from the planar friction solution where
    the planar start gave one (mu at once), else (or if that fails) ramped from ``x``."""
    if x_planar_friction is not None:
        at_once = dataclasses.replace(o, continuation_steps=(1,))
        xf, ok, it, res, msg, att = solve_friction(prob, x_planar_friction, at_once)
        att = [{"planar_start": True, **a} for a in att]
        if ok:
            return xf, ok, it, res, f"{msg}, from the planar friction solution", att
        x2, ok, it2, res, msg, att2 = solve_friction(prob, x, o)
        return x2, ok, it + it2, res, msg, att + att2
    return solve_friction(prob, x, o)


def solve_static(
    design: RobotDesign, load: LoadCase | BoundLoad | None = None, options: RodsOptions | None = None
) -> StaticResult:
    """Static equilibrium of the multi-backbone Kirchhoff-rod reference.

    Every backbone (core and each rod) is an inextensible, unshearable Kirchhoff rod;
    disks are rigid and fixed to the core; rods slide through the holes (``options.holes``,
    Coulomb friction ``options.mu``), are clamped to their end disk and pass a slope-holding
    guide in the base plate where T acts (``options.tension_at``).  ``options.method`` picks
    the multiple-shooting solver (default), the same equations by an adaptive integrator
    (``"ivp"``) or the independent discrete-energy / KKT method (``"energy"``, planar).
    Never returns a silently non-converged answer: ``converged=False`` with iterations and
    residual in ``message``, or ConvergenceError with ``options.raise_on_failure``.
    """
    return _solve(design, load, options)[0]


def _solve(design, load, options, warm=None):
    """(StaticResult, (structure key, x) of the shooting solution or None); ``warm`` a previous
    solution's pair to start Newton from (:func:`.sweep.solve_tension_sweep`)."""
    t0 = time.perf_counter()
    if not isinstance(design, RobotDesign):
        raise InputError(f"design must be a RobotDesign, got {type(design).__name__}", field="design")
    load = bind(load, design)  # the one check of the load against the design
    o = RodsOptions() if options is None else options
    if not isinstance(o, RodsOptions):
        raise InputError(f"options must be a RodsOptions, got {type(o).__name__}", field="options")
    planar = _planar_decision(design, load, o)
    if o.method == "energy":
        _, dofs, x, ok, iters, res, msg, attempts, disk_p, curv, contact, details = _energy(design, load, o, planar)
        disc = {
            "elements_per_spacing": o.elements_per_spacing,
            "formulation": "discrete energy + KKT (trapezoidal inextensibility, midpoint bending), "
            "Newton with element complex-step tangents (sparse LU)",
        }
        lanes = solution = None
    else:
        _, prob = build_problem(design, load, o, planar)
        start = None if planar else planar_start(design, load, o, prob)
        other = not planar and start is None and not _warm_fits(prob, warm)  # out of plane, no sweep
        turned = rotated_start(design, load, o, prob) if other else None
        arc = arc_start(prob, o) if other and turned is None else None
        flat = planar and o.continuation_steps[0] == 1 and not _warm_fits(prob, warm)
        flat = planar_path_start(prob, o) if flat else None
        if flat is not None:
            x, ok, iters, res, msg, attempts = _from_planar_arcs(prob, o, flat)
        elif start is not None:
            x, ok, iters, res, msg, attempts = _from_start(prob, o, warm, "planar", *start[:3])
            attempts[0]["planar_jacobians"] = start[4]
        elif turned is not None:
            x, ok, iters, res, msg, attempts = _from_start(prob, o, warm, "turned", *turned)
        elif arc is not None:
            x, ok, iters, res, msg, attempts = _from_start(prob, o, warm, "arc", arc)
        else:
            x, ok, iters, res, msg, attempts = _warm_continuation(prob, o, warm)
        solution = ((type(prob).__name__, prob.lay.names, prob.unk.n), x) if ok else None
        if o.mu > 0 and ok:
            x, ok, it2, res, msg, att2 = _friction(prob, x, o, start[3] if start is not None else None)
            iters += it2
            attempts += att2
        if o.method == "ivp" and ok:
            x, ok, it2, res, msg = chord_ivp(prob, x, o)
            iters += it2
            attempts.append({"ivp_chord_iterations": it2, "residual": res, "converged": ok})
        disk_p, curv, contact, details = assemble(design, load, prob, x)
        details["friction"] = _friction_details(prob, x, o) if o.mu > 0 else None
        dofs = x.size
        disc = {
            "steps_per_spacing": o.steps_per_spacing,
            "integrator": (
                "scipy DOP853, rtol 1e-13 (adaptive)"
                if o.method == "ivp"
                else "RK4 (planar)"
                if planar
                else "RKMK4 (spatial, Lie-group RK4)"
            ),
            "formulation": "multiple shooting, one start state per span and backbone",
        }
        lanes = int(prob.sparsity[1].max() + 1)
    wall = time.perf_counter() - t0
    if not ok and o.raise_on_failure:
        raise ConvergenceError(f"rods reference: {msg}", iterations=iters, residual=res)
    details.update(
        {
            "holes": o.holes,
            "tension_at": o.tension_at,
            "mu": o.mu,
            "method": o.method,
            "path": "planar" if planar else "spatial",
            "discretisation": disc,
            "attempts": attempts,
            "residual_unit": RESIDUAL_UNIT,
            "jacobian_lanes": lanes,
        }
    )
    result = StaticResult(
        model="rods",
        converged=bool(ok),
        disk_positions_m=disk_p,
        dofs=int(dofs),
        wall_time_s=wall,
        iterations=int(iters),
        residual=float(res),
        message=msg if ok else f"rods reference {msg}",
        curvatures_per_m=curv,
        contact_forces_n=contact,
        details=details,
    )
    return result, solution

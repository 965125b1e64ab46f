"""``simulate``: the rods reference's time response (tension steps, ramps, releases under gravity)."""

from __future__ import annotations

import math
import time

import numpy as np

from vp_model.design import RobotDesign
from vp_model.loadcase import BoundLoad, LoadCase, bind
from vp_model.results import ConvergenceError, InputError
from vp_model.tension_input import BoundTension, TensionInput, bind_tension

from .director import DirectorRods
from .dynamic_result import RodsDynamicResult
from .dynamics_api import _check, equilibrium
from .layout import build_layout
from .linearise import mass_matrix_from_terms
from .options import RodsOptions
from .transient import Stepping, integrate

__all__ = ["simulate", "START_RULES"]

#: "equilibrium": at rest in the zero-tension static equilibrium under the load's gravity (the
#: paper's actuated runs: the tensions are then applied, by default as a step at t = 0);
#: "straight": at rest in the straight pose (the release under gravity of Sec. 6.5).
START_RULES = ("equilibrium", "straight")
METHOD = "variational midpoint (discrete Lagrangian, constraints at the midpoint), fixed step, Newton per step"


def _positive(name: str, value, unit: str, upper: float | None = None) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok or (upper is not None and value > upper):
        rng = f"in (0, {upper:g}]" if upper is not None else "> 0"
        raise InputError(f"{name} must be a finite number {rng} ({unit}), got {value!r}", field=name)
    return float(value)


def _planar_path(design, load, o, tension_given: bool) -> bool:
    """The planar energy method steps a planar case (``o.planar`` None: a planar load's own step;
    True: asked for, refused on a non-planar case); the spatial director model everything else."""
    from .solve import _planar_decision

    if o.planar is False or o.rod_control != "force":
        if o.planar is True:
            raise InputError("RodsOptions.planar=True: the planar path has force control only", field="planar")
        return False
    planar = _planar_decision(design, load, o)
    if planar and tension_given and o.planar is None:
        return False  # a user's tension series may break the mirror symmetry the planar path merges
    return bool(planar)


def _planar_start(design, load, o, start):
    from .planar_dynamics import PlanarDynamics

    lay = build_layout(design, load, True)
    model = PlanarDynamics(lay, design, tied=o.holes == "tied", n_el=o.dyn_elements_per_spacing)
    model.set_tensions(np.zeros(len(design.rods)))
    if start == "straight":
        x = model.initial_guess()
        x[model.n_primal :] = 0.0
        return model, x, {"rule": "straight pose, at rest"}
    x, ok, iters, res, msg, _ = model.solve(o.tol, o.max_iterations, o.continuation_steps)
    if not ok:
        raise ConvergenceError(f"rods reference (planar) static start: {msg}", iterations=iters, residual=res)
    return model, x, {"rule": "zero-tension equilibrium", "iterations": iters, "residual": res}


def _spatial_start(design, load, o, start):
    if start == "equilibrium":
        return equilibrium(design, load, o, tensions=False)
    lay = build_layout(design, load, False)
    held = [float(np.sum(lay.spans_m[:t])) for t in lay.term] if o.rod_control == "displacement" else None
    model = DirectorRods(
        lay,
        tied=o.holes == "tied",
        n_el=o.dyn_elements_per_spacing,
        rod_control=o.rod_control,
        actuator_mass_kg=o.actuator_mass_kg,
        held_lengths_m=held,
    )
    x = model.initial_guess()
    x[model.n_primal :] = 0.0
    return model, x, {"rule": "straight pose, at rest"}


def simulate(
    design: RobotDesign,
    load: LoadCase | BoundLoad | None = None,
    t_end_s: float = 2.56,
    options: RodsOptions | None = None,
    *,
    tension: TensionInput | BoundTension | None = None,
    start: str = "equilibrium",
    dt_s: float = 1e-3,
    dt_out: float = 1e-3,
    newton_tol: float = 1e-9,
    energy_every_s: float = 0.01,
    stepping: Stepping | None = None,
) -> RodsDynamicResult:
    """Time response of the rods reference (director model, :mod:`.transient`).

    Parameters
    ----------
    design, load
        The robot; the load's gravity and, unless ``tension`` is given, its tensions as a step
        at t = 0.
    t_end_s, dt_s, dt_out
        End time, fixed time step and output spacing (s); the step is rounded so that it
        divides ``dt_out``.  The midpoint scheme's period error is (w dt)^2 / 12: 1.1e-4 for
        a 10 Hz mode at 1 ms.
    options
        :class:`RodsOptions`: ``holes``, ``dyn_elements_per_spacing``, ``rod_control``,
        Rayleigh damping (``rayleigh_alpha_per_s``, ``rayleigh_beta_s``, C = alpha M + beta K
        about the start), ``actuator_mass_kg``.  Frictionless (``mu`` must be 0).
    tension
        A :class:`~vp_model.tension_input.TensionInput` (step, ramp, samples) overriding the load's
        tensions; under ``rod_control="displacement"`` the rods are held and no tension may be
        applied.
    start
        See :data:`START_RULES`.
    newton_tol
        Newton tolerance per step, as an equivalent length (m) like the statics'.
    energy_every_s
        Spacing (s) of the energy samples (each needs a solve for the velocity from the
        momentum); the energies are NaN between them.
    stepping
        How each step's Newton iteration runs (:class:`.transient.Stepping`: the LU refresh rule;
        default ``Stepping()``, :data:`.transient.PREVIOUS_STEPPING` the previous path); the scheme
        and ``newton_tol`` are the same either way.
    """
    t0 = time.perf_counter()
    o = _check(design, options)
    t_end_s = _positive("t_end_s", t_end_s, "s", upper=600.0)
    dt_out = _positive("dt_out", dt_out, "s", upper=t_end_s)
    dt_s = _positive("dt_s", dt_s, "s", upper=dt_out)
    _positive("newton_tol", newton_tol, "m")
    _positive("energy_every_s", energy_every_s, "s")
    if stepping is not None and not isinstance(stepping, Stepping):
        raise InputError(
            f"stepping must be a fea_reference.rods.transient.Stepping, got {stepping!r}", field="stepping"
        )
    if start not in START_RULES:
        raise InputError(f"start must be one of {', '.join(START_RULES)}, got {start!r}", field="start")
    n_steps = int(round(t_end_s / dt_s))
    if n_steps > 2_000_000:
        raise InputError(f"t_end_s / dt_s = {n_steps} steps: at most 2e6 (raise dt_s)", field="dt_s")
    load = bind(load, design)
    tension_given = tension is not None
    tension = bind_tension(tension, load)
    if o.rod_control == "displacement" and np.any(tension.max_abs > 0):
        raise InputError(
            "rod_control='displacement' holds every rod's length; a tension step needs rod_control='force' "
            "(or give the tensions in the load and start='equilibrium' for a release at fixed rod lengths)",
            field="rod_control",
        )
    planar = _planar_path(design, load, o, tension_given)
    model, x, info = (_planar_start if planar else _spatial_start)(design, load, o, start)
    fused = (stepping or Stepping()).fused_kinetic
    kinetic = model.kinetic_terms(design, fused=fused) if planar else model.kinetic_terms(design)
    damping = None
    if o.rayleigh_alpha_per_s > 0 or o.rayleigh_beta_s > 0:
        M = mass_matrix_from_terms(kinetic, x, model.n_primal)
        K = model.jacobian(x).tocsr()[: model.n_primal][:, : model.n_primal]
        damping = (o.rayleigh_alpha_per_s * M + o.rayleigh_beta_s * K).tocsr()
    setup_s = time.perf_counter() - t0
    out = integrate(
        model,
        x,
        kinetic,
        tension.fun,
        t_end_s=t_end_s,
        dt_s=dt_s,
        dt_out_s=dt_out,
        damping=damping,
        newton_tol=newton_tol,
        energy_every_s=energy_every_s,
        stepping=stepping,
    )
    n_con = model.n - model.n_primal
    details = {
        "path": "planar" if planar else "spatial",
        "holes": o.holes,
        "rod_control": o.rod_control,
        "elements_per_spacing": o.dyn_elements_per_spacing,
        "dt_s": out["dt_s"],
        "start": start,
        "start_state": info,
        "tension": tension.describe(),
        "damping": {"rayleigh_alpha_per_s": o.rayleigh_alpha_per_s, "rayleigh_beta_s": o.rayleigh_beta_s}
        if damping is not None
        else "none",
        "friction": "none (the reference's dynamics are frictionless)",
        "newton_tol_m": newton_tol,
        "factorizations": out["factorizations"],
        "stepping": out["stepping"],
        "setup_s": setup_s,
        "energy_every_s": energy_every_s,
        "unknowns": model.n,
        "constraints": n_con,
        "degrees_of_freedom": model.n_primal - n_con,
        "formulation": "planar energy method (fea_reference.rods.planar_dynamics)"
        if planar
        else "director model of the multi-backbone rods (fea_reference.rods.director)",
    }
    return RodsDynamicResult(
        success=bool(out["success"]),
        message=out["message"],
        method=METHOD,
        t=out["t"],
        disk_positions_m=out["disk_positions_m"],
        kinetic_j=out["kinetic_j"],
        elastic_j=out["elastic_j"],
        gravity_j=out["gravity_j"],
        tension_work_j=out["tension_work_j"],
        friction_work_j=np.zeros_like(out["tension_work_j"]),
        steps=int(out["steps"]),
        newton_iterations=int(out["newton_iterations"]),
        dofs=int(model.n_primal - n_con),
        wall_time_s=float(out["wall_time_s"]),
        planar=planar,
        details=details,
    )

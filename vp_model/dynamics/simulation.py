"""Time response of the VP model, Eqs. (53)-(58): :func:`simulate` and its integrators.

The equations of motion M_wgt(q) q-ddot = V_wgt(q, q-dot) are :class:`VPDynamics`
(:mod:`vp_model.dynamics.system`); their first-order form Eq. (58), X = [q; q-dot], is
integrated by one of the solvers of :data:`INTEGRATORS`, a name -> solver registry in the way
:func:`scipy.integrate.solve_ivp` keeps its ``METHODS``
(:mod:`vp_model.dynamics.integrator_registry`): the solve_ivp methods (RK45 is the analogue of
the paper's ode45), and ``"newmark"``, the fixed-step implicit trapezoidal Newmark /
generalised-alpha solver of :mod:`vp_model.dynamics.integrators`.  Adding an integrator is one
:func:`register_integrator` call.  The span drivers are :mod:`vp_model.dynamics.drivers`: where
the compiled planar kernel applies (constant tensions on a span), RK45 and Radau run scipy's own
step algorithm compiled around it (:mod:`vp_model.kernels.ivp`) and "newmark" its loop compiled
(:mod:`vp_model.kernels.newmark`).

Releasing the robot from straight excites all its planar modes (8.8 ... 900 Hz for the
prototype) and the model has no damping, so an error-controlled method must resolve the
highest one (~5 kHz steps); Newmark's step is set by the lowest mode's period error instead
(1e-3: h ~ 2 ms) and the unresolved modes are aliased (period elongation, amplitude kept),
which the result reports (``details["integrator"]``).

Tension inputs (:class:`vp_model.tension_input.TensionInput`) may jump (a step): the integration is
cut at their breakpoints.  The load is bound once, at :func:`simulate` (:func:`vp_model.loadcase.bind`,
:func:`~vp_model.tension_input.bind_tension`); the systems take the bound vectors.  Energy
bookkeeping (kinetic, elastic, gravitational; friction and tension works): :mod:`vp_model.dynamics.energy`.

Energy balance.  E - E0 - W_tension + W_friction, relative to the largest tension work, is
``result.energy_balance_relative`` (and the summary's), with a warning where it exceeds 1 %.  A
tension step excites modes that mode 1's period rule leaves coarse: rod 1-1 10 N with the
coupled contact misses 1.3 % at the rule's ~2 ms step (at the step points; 6 % at output samples
between the steps, which see the dense output's interpolant of the aliased modes).  So "newmark"
repeats such a run with a smaller step, aligned to ``dt_out`` (``energy_tol``, default 1e-3:
0.02 % at 1/3 ms; the cost is the pilot run plus ~6x its steps), and an unactuated run, which
closes to ~1e-6 J at the rule's step, is not repeated.  The paper's contact (Eqs. (31)-(44))
is **not conservative**: its contact forces are not derived from a potential (their linearised
stiffness is asymmetric), so under tension its balance does not close as the step shrinks
(2.6-5 % on rod 1-1 10 N): it is measured, reported and warned about, not refined.

This module is :func:`simulate` itself: the start state (straight, the zero-actuation
equilibrium or given), the output times and the spans between the tension breakpoints, the
result.  ``TensionInput``, ``VPDynamics``, ``DynamicResult``, ``SingularMassError``,
``NewtonConvergenceError``, the registry's names (``Integrator``, ``INTEGRATORS``,
``register_integrator``, ``METHODS``, ``IMPLICIT``) and the drivers' ``RunSettings`` and
``Span`` are importable from here as before; they live in :mod:`vp_model.loadcase`,
:mod:`vp_model.dynamics.system`, :mod:`vp_model.dynamics.result`,
:mod:`vp_model.dynamics.integrators`, :mod:`vp_model.dynamics.integrator_registry` and
:mod:`vp_model.dynamics.drivers`.  The lazy imports keep scipy out of
``import vp_model.dynamics.simulation``.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from .. import backend as _backend
from ..design import RobotDesign
from ..loadcase import BoundLoad, LoadCase, bind
from ..model import cached_model, is_planar
from ..options import VPOptions
from ..tendon_loads import run_setup, with_tendon_tensions
from ..tension_input import BoundTension, TensionInput, bind_tension
from .drivers import START_RULES
from .drivers import RunSettings as RunSettings
from .drivers import Span as Span
from .energy import (
    ELASTIC_ENERGY,
    ENERGY_QUADRATURE,
    balance_relative,
    energies,
    energy_control_skip,
    is_coupled,
    output_grid,
    refined_step_factor,
    step_grid,
)
from .integrator_registry import IMPLICIT, INTEGRATORS, METHODS, Integrator, check_run_arguments, register_integrator
from .result import ENERGY_WARN, DynamicResult, energy_warnings, step_warnings
from .start import initial_state, output_times

if TYPE_CHECKING:
    from .integrators import NewtonConvergenceError
    from .system import SingularMassError, VPDynamics

# VPDynamics, SingularMassError (vp_model.dynamics.system), NewtonConvergenceError and the
# integrators (vp_model.dynamics.integrators, scipy.integrate) are imported on first use: importing this
# module for METHODS / START_RULES (the CLI's --help) does not load scipy.
_LAZY = {
    "VPDynamics": "system",
    "SingularMassError": "system",
    "NewtonConvergenceError": "integrators",
    "integrate_fixed": "integrators",
}


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{mod}", __package__), name)


__all__ = [
    "TensionInput",
    "VPDynamics",
    "DynamicResult",
    "SingularMassError",
    "NewtonConvergenceError",
    "simulate",
    "Integrator",
    "INTEGRATORS",
    "register_integrator",
    "METHODS",
    "IMPLICIT",
    "START_RULES",
    "RUN_DEFAULTS",
]

#: The energy control's smallest step: this times the period rule's (one repeat at most).
MIN_STEP_FACTOR = 1 / 8


# --------------------------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------------------------
def _integrate(integrator: Integrator, system: VPDynamics, X0, t_out, breaks, t_end_s, settings):
    """Run the integrator span by span between the tension breakpoints: (t_out, Y, counts, success,
    message, solvers, the states at the breakpoints reached [(t_b, X_b)], the fixed-step solvers'
    step points per span [(t_steps, Y_steps)] or None)."""
    edges = [0.0] + [b for b in sorted(set(breaks)) if 0 < b < t_end_s] + [float(t_end_s)]
    Y = np.empty((t_out.size, X0.size))
    counts = dict(nfev=0, njev=0, nlu=0, steps=0)
    success, message, solvers, at_breaks, steps = True, "", [], [], []
    X = X0
    for a, b in zip(edges[:-1], edges[1:]):
        last = b == edges[-1]
        sel = (t_out >= a) & ((t_out <= b) if last else (t_out < b))
        # the span sees its own tensions up to b: T(b-), not the jump at b (right-continuous T(b))
        attrs = ["rod_tension" if hasattr(system, "rod_tension") else "tension"]
        attrs += ["tendon_tension"] if getattr(system, "tendon_tension", None) is not None else []  # tendons
        keeps = [getattr(system, attr) for attr in attrs]
        b_in = float(np.nextafter(b, -np.inf))
        for attr, keep in zip(attrs, keeps):
            setattr(system, attr, lambda t, f=keep, b=b, b_in=b_in: f(b_in) if t >= b else f(t))
        try:
            sp = integrator.run(system, (a, b), X, t_out[sel], settings)
        finally:
            for attr, keep in zip(attrs, keeps):
                setattr(system, attr, keep)
        Y[sel] = sp.Y
        for k in counts:
            counts[k] += getattr(sp, k)
        solvers += sp.solvers
        message = sp.message
        if steps is not None and sp.t_steps is not None:
            steps.append((np.asarray(sp.t_steps, dtype=float), np.asarray(sp.Y_steps, dtype=float)))
        else:
            steps = None
        if not sp.success:
            success = False
            keep = t_out <= sp.t_reached
            t_out, Y = t_out[keep], Y[keep]
            break
        X = sp.X_end
        if not last:
            at_breaks.append((float(b), np.array(X, dtype=float)))
    return t_out, Y, counts, success, message, solvers, at_breaks, steps


def simulate(
    design: RobotDesign,
    load: LoadCase | BoundLoad | None = None,
    t_end_s: float = 2.56,
    *,
    options: VPOptions | None = None,
    tension: TensionInput | BoundTension | None = None,
    method: str = "newmark",
    rtol: float = 1e-3,
    atol: float | None = None,
    subsegments: int | None = None,
    lumping=None,
    friction=None,
    planar: bool | None = None,
    start: str | None = "straight",
    q0=None,
    qdot0=None,
    dt_out: float = 1e-3,
    jac: bool = True,
    max_step: float = np.inf,
    first_step: float | None = None,
    fast_planar: bool = True,
    energy: bool = True,
    rho_inf: float = 1.0,
    period_tol: float = 1e-3,
    newton_tol: float = 1e-8,
    energy_tol: float | None = 1e-3,
    **overrides,
) -> DynamicResult:
    """Time response of the VP model (Secs. 6.1, 6.3).

    Parameters
    ----------
    design, load
        The robot; the load gives gravity and, unless ``tension`` is given, the tensions of a
        step at t = 0 (the paper's case studies).
    t_end_s
        End time (s).
    options
        :class:`vp_model.options.VPOptions` (subsegments, lumping, friction, planar, contact;
        the static fields apply to the ``"equilibrium"`` start).  ``subsegments``, ``lumping``,
        ``friction`` and ``planar`` given as keywords override it (``None``: not given), and so
        does any other field given as a keyword (``**overrides``: ``contact="paper"``).
    tension
        A :class:`TensionInput` (step, ramp or sampled series; or one already bound,
        :class:`~vp_model.tension_input.BoundTension`); overrides the load's tensions (rods, and tendons:
        :mod:`vp_model.tendon_loads`; they and the tip load run on the numpy general chain).
    method
        A name of :data:`INTEGRATORS`: "newmark" (default, as ``vpfea dynamic``), the
        fixed-step implicit trapezoidal Newmark (``rho_inf = 1``) or generalised-alpha
        (``rho_inf < 1``) solver of :mod:`vp_model.dynamics.integrators`, step from
        ``period_tol`` (1e-3 of mode 1's period); or a solve_ivp method (RK45 is the paper's
        ode45 analogue; Radau for stiff settings).
    rtol, atol
        Integrator tolerances (defaults 1e-3 and rtol * 1e-3 = 1e-6, as MATLAB's ode45; rtol in
        [1e-12, 0.1], atol in (0, 0.01]); ``atol`` applies to curvatures (1/m) and curvature rates
        (1/(m s)).  Not used by "newmark" (fixed step).
    rho_inf, period_tol, newton_tol
        "newmark" only: spectral radius at infinite step in [0, 1] (1: no numerical
        dissipation), the period error in (0, 0.05] of the lowest linearised mode that sets the
        step (``first_step`` overrides it), and the Newton tolerance in [1e-14, 1e-4]
        (relative to the largest |q-ddot|).
    energy_tol
        "newmark" only, in (0, 0.1] or None (off): the energy balance's target, relative to the
        largest tension work (unactuated: to the largest kinetic energy).  A run whose balance
        exceeds it is repeated with the period rule's step times a factor from the balance at
        its step points (second order: factor ~ sqrt(energy_tol / 2 balance), one repeat, down
        to 1/8 of the rule's step, aligned to dt_out; an actuated run is judged on its step points
        first, and its samples' energies are computed only if it is not repeated): a tension step
        excites modes that mode 1's period rule leaves too coarse (rod 1-1 10 N, coupled contact:
        1.3 % at the rule's ~2 ms step, 0.04 % at 0.5 ms).  Not applied with ``first_step`` (the caller's step), with
        ``energy=False``, and to the paper's contact under tension, whose contact forces are
        not derived from a potential: its balance does not close as the step shrinks (2-5 %
        on rod 1-1 10 N), and is reported and warned about, never called conservation.
        ``details["energy_control"]`` lists the runs.
    planar
        Integrate only beta, beta-dot; None decides from the load (:func:`is_planar`).
    start
        ``"straight"`` (q = 0; exact here, no -0.001 1/m offset needed) or ``"equilibrium"``
        (the zero-actuation static equilibrium); ignored when ``q0`` is given.
    q0, qdot0
        Initial coordinates / rates (S, 2) (1/m, 1/(m s)); with torsion (S, 3) = (beta, gamma, tau)
        (tau in rad/m; an (S, 2) state has zero twist).

    Torsion (``torsion`` of the options, on by default for a spatial run): the core's twist rate
    per subsegment is a coordinate (:mod:`vp_model.twist_kinematics`), on the numpy path (the
    compiled kernels have no twist; ``result.backend`` says so); ``result.q`` stays the (beta,
    gamma) series and ``result.twist_per_m`` is the twist's; the elastic energy includes
    1/2 G J L tau^2 (both contacts).
    dt_out
        Output sample spacing in (0, t_end_s] (s); samples at k dt_out from the dense output.
    jac
        Pass the complex-step Jacobian to the implicit methods (else their own differences).
    fast_planar, energy
        Use the fast planar right-hand side; compute energies and works (else NaN).

    Every setting is checked before any work: out of its range (or a string where a boolean
    belongs) it is an :class:`~vp_model.results.InputError` naming it.  The result's
    ``energy_balance_relative`` is the balance relative to the tension work, with a warning
    (``result.warnings``) where it exceeds 1 %.
    """
    t0 = time.perf_counter()
    settings = check_run_arguments(
        method, t_end_s, dt_out, start, energy_tol, rtol, atol, max_step, first_step, jac, rho_inf, period_tol,
        newton_tol, energy=energy, fast_planar=fast_planar,
    )  # fmt: skip
    atol = settings.atol
    given = dict(subsegments=subsegments, lumping=lumping, friction=friction, planar=planar)
    opts = VPOptions.resolve(options, **{k: v for k, v in given.items() if v is not None}, **overrides)
    integrator = INTEGRATORS[method]
    load = bind(load, design)  # the one check of the load against the design
    friction = opts.friction
    tension_in = tension  # None: the load's tensions (rods and tendons) as a step at t = 0
    tension = bind_tension(tension, load)
    model = cached_model(design, opts.subsegments, opts.lumping)
    fr = model.frames
    S = fr.n_frames
    tfun, breaks, tmax = tension.fun, tension.breaks, tension.max_abs
    g = load.gravity
    external, breaks, known = run_setup(load, tension_in, opts, fr, tmax, g, breaks, is_planar)  # tendons, tip
    planar = opts.planar_for(fr, tmax, g, known=known)  # planar=True on an out-of-plane load: InputError
    torsion = opts.torsion_for(planar)  # the core's twist: spatial runs (both contacts, numpy path)
    q_init, qd_init, start_rule = initial_state(design, load, opts, planar, S, start, q0, qdot0, torsion)
    if opts.contact == "coupled":
        from ..coupled.dynamics import coupled_dynamics

        sys_ = coupled_dynamics(design, opts, model, tfun, g, planar, fast_planar, external=external)
    else:
        from .system import VPDynamics

        kw = {"planar": planar, "fast_planar": fast_planar, "backend": opts.backend, "external": external}
        sys_ = VPDynamics(model, tfun, g, friction, torsion=torsion, **kw)
    tfun = with_tendon_tensions(tfun, external)  # the energy grids: rods, then tendons
    n = sys_.n
    X0 = np.concatenate([sys_.free(q_init), sys_.free(qd_init)])
    t_req = output_times(t_end_s, dt_out)
    t_fric = bool(external is not None and external.history.active and opts.tendon_mu > 0)
    skip = energy_control_skip(method, energy, first_step, energy_tol, opts.contact, tmax, friction.mu, t_fric)
    runs, factor, post = [], 1.0, 0.0
    tol = 1e-3 if energy_tol is None else energy_tol

    def step_balance() -> float:  # the scheme's own error: the balance at its step points
        ts, Xs, Ts = step_grid(steps, tfun)
        return balance_relative(*energies(sys_, model, ts, Xs[:, :n], Xs[:, n:], Ts, g, friction, planar))[0]

    while True:
        refined = replace(settings, step_factor=factor, step_align=dt_out if factor < 1 else None)
        run = _integrate(integrator, sys_, X0, t_req, breaks, t_end_s, refined)
        t_out, Y, counts, success, message, solvers, at_breaks, steps = run
        tp = time.perf_counter()
        h_run = max((sv.info["step_s"] for sv in solvers), default=float("nan"))
        runs.append({"step_factor": factor, "step_s": h_run, "steps": counts["steps"]})
        # an actuated run's pilot (a tension step excites modes the period rule leaves coarse) is
        # judged on its step points first: refined there, its output samples' energies (the dearer
        # grid, and discarded with the run) are not computed ("balance_relative" None)
        if energy and success and steps is not None and skip is None and len(runs) == 1 and np.any(tmax):
            runs[-1]["balance_relative_steps"] = rel_steps = step_balance()
            if rel_steps > energy_tol:
                runs[-1]["balance_relative"] = None
                rule = solvers[0].info["rule_step_s"]
                factor = refined_step_factor(h_run, energy_tol, rel_steps, rule, MIN_STEP_FACTOR)
                post += time.perf_counter() - tp
                continue
        if energy:
            tg, Xg, Tg, rows = output_grid(t_out, Y, at_breaks, tfun)
            works = energies(sys_, model, tg, Xg[:, :n], Xg[:, n:], Tg, g, friction, planar)
            kinetic, elastic, grav, Wf, Wt = (w[rows] for w in works)
            rel = balance_relative(*works)[0]
        else:
            kinetic = elastic = grav = Wf = Wt = np.full(t_out.size, np.nan)
            rel = float("nan")
        runs[-1]["balance_relative"] = rel
        if steps is None or not (success and rel > tol) or (skip is not None and is_coupled(sys_)):
            post += time.perf_counter() - tp
            break
        # the balance at the step points (samples between the steps see the dense output's
        # interpolant of the aliased modes, which a smaller step does not cure): the last run's
        # only where a warning quotes it (above ENERGY_WARN)
        rel_steps = runs[-1].get("balance_relative_steps")
        if rel_steps is None and (len(runs) == 1 or rel > ENERGY_WARN):
            runs[-1]["balance_relative_steps"] = rel_steps = step_balance()
        post += time.perf_counter() - tp
        if skip is not None or len(runs) > 1 or not rel_steps > energy_tol:
            break
        rule = solvers[0].info["rule_step_s"]
        factor = refined_step_factor(h_run, energy_tol, rel_steps, rule, MIN_STEP_FACTOR)
    wall = time.perf_counter() - t0
    # --- output ------------------------------------------------------------------------------
    x, xd = Y[:, :n], Y[:, n:]
    q, qd = sys_.full_q(x), sys_.full_q(xd)
    from ..kinematics import frame_positions_planar

    p_frames = frame_positions_planar(q, fr.lengths_m) if planar else model.kinematics(q).p
    disks = p_frames[:, fr.disk_frames, :]
    details = {
        "start": start_rule,
        "tension_input": tension.describe(),
        "gravity_m_s2": load.gravity_m_s2,
        "friction": {
            "mu": friction.mu,
            "iterations": friction.iterations,
            "tol": friction.tol,
            "d_sat_m_s": friction.d_sat_m_s,
        },
        "jacobian": ("complex step" if jac else integrator.fallback_jacobian) if integrator.implicit else "none",
        "subsegments": opts.subsegments,
        "lumping": opts.lumping.describe(),
        "rhs_lanes": sys_.stats["rhs_lanes"],
        "energy_quadrature": ENERGY_QUADRATURE,
        "elastic_energy": ELASTIC_ENERGY[opts.contact],
        "energy_control": {
            "energy_tol": energy_tol,
            "applied": skip is None,
            "reason": skip or "the Newmark step is refined (step_factor) until the balance closes to energy_tol",
            "runs": runs,
        },
        "contact": opts.contact,
        "torsion": "on: (beta, gamma, tau) per subsegment" if torsion else "off",
        "dt_out_s": dt_out,
        "rhs_path": (
            (f"compiled {'planar' if sys_.planar else 'spatial'} kernel (numba)")
            if getattr(sys_, "kernel", None) is not None
            else getattr(sys_, "kernel_note", None) or "numpy"
        ),
    }
    if external is not None:
        details["tendons"] = external.describe()
        if sys_.backend == "numba":
            details["backend_note"] = sys_.kernel_note
    report = integrator.report(solvers)
    if report is not None:
        details["integrator"] = report
    result = DynamicResult(
        success=success,
        message=message,
        method=method,
        t=t_out,
        q=q[..., :2],
        qdot=qd[..., :2],
        disk_positions_m=disks,
        kinetic_j=kinetic,
        elastic_j=elastic,
        gravity_j=grav,
        friction_work_j=Wf,
        tension_work_j=Wt,
        steps=counts["steps"],
        nfev=counts["nfev"],
        njev=counts["njev"],
        nlu=counts["nlu"],
        states=2 * n,
        wall_time_s=wall,
        post_time_s=post,
        rtol=float(rtol),
        atol=float(np.max(atol)),
        planar=bool(planar),
        details=details,
        backend=_backend.record(
            opts.backend,
            "numba"
            if (getattr(sys_, "kernel", None) is not None or getattr(sys_, "core_kernel", None) is not None)
            else "numpy",
            "" if sys_.backend == "numpy" else (getattr(sys_, "kernel_note", None) or ""),
        ),
    )
    warned = step_warnings(result) + energy_warnings(result, opts.contact, bool(np.any(tmax)), skip)
    twist = {"twist_per_m": q[..., 2], "twist_rate_per_m_s": qd[..., 2]} if torsion else {}
    return replace(result, warnings=warned, **twist)


#: :func:`simulate`'s keyword defaults, read from its signature (their one definition) when this
#: module is imported: what ``vpfea dynamic`` uses for the flags it is not given.
RUN_DEFAULTS = {
    k: p.default for k, p in inspect.signature(simulate).parameters.items() if p.default is not inspect.Parameter.empty
}

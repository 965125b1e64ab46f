"""The integrator registry of :func:`vp_model.dynamics.simulation.simulate`: name -> solver.

The first-order form Eq. (58) of the equations of motion Eqs. (53)-(57), X = [q; q-dot], is
integrated by one of the solvers of :data:`INTEGRATORS`, a name -> solver registry in the way
:func:`scipy.integrate.solve_ivp` keeps its ``METHODS``: the solve_ivp methods (RK45 is the
analogue of the paper's ode45), and ``"newmark"``, the fixed-step implicit trapezoidal Newmark /
generalised-alpha solver of :mod:`vp_model.dynamics.integrators`.  Adding an integrator is one
:func:`register_integrator` call; the drivers themselves are :mod:`vp_model.dynamics.drivers`.
:func:`check_run_arguments` checks a run's method and settings before any work.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..results import InputError
from .drivers import START_RULES, RunSettings, Span, in_range, newmark_report, newmark_run, solve_ivp_run

__all__ = ["Integrator", "INTEGRATORS", "register_integrator", "METHODS", "IMPLICIT", "check_run_arguments"]


@dataclass(frozen=True)
class Integrator:
    """One entry of :data:`INTEGRATORS`.

    ``run(system, (a, b), X, t_eval, settings) -> Span``; ``implicit`` says whether it takes
    the Jacobian (``settings.jac``: the complex-step one of :meth:`VPDynamics.jac`);
    ``fallback_jacobian`` names the Jacobian it uses otherwise; ``report(solvers)`` turns the
    solvers of all spans into ``details["integrator"]`` (``None``: nothing to report).
    """

    name: str
    run: Callable[..., Span]
    implicit: bool = False
    fallback_jacobian: str = "none"
    report: Callable[[list], dict | None] = lambda solvers: None


#: name -> :class:`Integrator`, in the order of the ``--method`` choices.
INTEGRATORS: dict[str, Integrator] = {}


def register_integrator(integrator: Integrator) -> Integrator:
    """Add an integrator to :data:`INTEGRATORS` (a name may be registered once)."""
    if integrator.name in INTEGRATORS:
        raise ValueError(f"integrator {integrator.name!r} is already registered")
    INTEGRATORS[integrator.name] = integrator
    return integrator


for _name in ("RK45", "RK23", "DOP853"):
    register_integrator(Integrator(_name, solve_ivp_run(_name, False)))
for _name in ("Radau", "BDF", "LSODA"):
    register_integrator(Integrator(_name, solve_ivp_run(_name, True), True, "finite differences (solve_ivp)"))
register_integrator(Integrator("newmark", newmark_run, True, "forward differences (integrator)", newmark_report))
del _name

#: Methods accepted (the names of :data:`INTEGRATORS` when this module was imported).
METHODS = tuple(INTEGRATORS)
#: Methods that take the Jacobian.
IMPLICIT = tuple(n for n, i in INTEGRATORS.items() if i.implicit)


def check_run_arguments(
    method, t_end_s, dt_out, start, energy_tol, rtol, atol, max_step, first_step, jac, rho_inf, period_tol,
    newton_tol, **flags,
) -> RunSettings:  # fmt: skip
    """:func:`~vp_model.dynamics.simulation.simulate`'s run arguments checked before any work (a
    command line can call it before its own work): the :class:`RunSettings` (``atol`` None ->
    rtol x 1e-3), or an :class:`~vp_model.results.InputError` naming the argument and its range.
    ``flags``: arguments that must be booleans (``energy``, ``fast_planar``)."""
    if method not in INTEGRATORS:
        raise InputError(f"method must be one of {', '.join(INTEGRATORS)}, got {method!r}", field="method")
    num = (int, float, np.integer, np.floating)
    if isinstance(t_end_s, bool) or not isinstance(t_end_s, num) or not (np.isfinite(t_end_s) and t_end_s > 0):
        raise InputError(f"t_end_s must be a finite time > 0 (s), got {t_end_s!r}", field="t_end_s")
    if isinstance(dt_out, bool) or not isinstance(dt_out, num) or not (np.isfinite(dt_out) and 0 < dt_out <= t_end_s):
        raise InputError(f"dt_out must be in (0, t_end_s = {t_end_s:g}] (s), got {dt_out!r}", field="dt_out")
    if start is not None and start not in START_RULES:
        raise InputError(f"start must be one of {START_RULES}, got {start!r}", field="start")
    if energy_tol is not None:
        in_range("energy_tol", energy_tol, " (or None)", open_low=True)
    for name, v in flags.items():
        if not isinstance(v, (bool, np.bool_)):
            raise InputError(f"{name} must be True or False, got {v!r}", field=name)
    rt = in_range("rtol", rtol)
    return RunSettings(
        rt, rt * 1e-3 if atol is None else atol, max_step, first_step, jac, rho_inf, period_tol, newton_tol
    )

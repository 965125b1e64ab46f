"""The integrator registry of :func:`vp_model.dynamics.simulation.simulate`: name -> solver.

The first-order form Eq. (58) of the equations of motion Eqs. (53)-(57), X = [q; q-dot], is
integrated by one of the solvers of :data:`INTEGRATORS`, a name -> solver registry in the way
:func:`scipy.integrate.solve_ivp` keeps its ``METHODS``: the solve_ivp methods (RK45 is the
analogue of the paper's ode45), and ``"newmark"``, the fixed-step implicit trapezoidal Newmark /
generalised-alpha solver of :mod:`vp_model.dynamics.integrators`.  Adding an integrator is one
:func:`register_integrator` call; the drivers themselves are :mod:`vp_model.dynamics.drivers`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .drivers import Span, newmark_report, newmark_run, solve_ivp_run

__all__ = ["Integrator", "INTEGRATORS", "register_integrator", "METHODS", "IMPLICIT"]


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

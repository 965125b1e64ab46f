"""Tension sweeps of the rods reference: one design, a sequence of loads, warm-started Newton.

    from fea_reference.rods.sweep import solve_tension_sweep
    results = solve_tension_sweep(prototype(), [LoadCase(tensions_n={"1-1": t}) for t in (10, 20, 30)])

Each load after the first starts Newton from the previous load's shooting solution (the same
design and options, so the same unknowns wherever the planar merge of mirror rods is the
same; otherwise, or if Newton fails from there, the usual continuation from the straight
guess of :func:`~fea_reference.rods.solve_static`).  The equilibria are the same as
``solve_static``'s one by one to the Newton tolerance (``tests/test_rods_fast.py``); what
changes is the number of iterations (``details["attempts"]`` marks the warm starts).  A spatial
solve of an in-plane load starts from the planar solution instead
(``RodsOptions.planar_start``, :mod:`~fea_reference.rods.planar_start`): a better start.
"""

from __future__ import annotations

from collections.abc import Iterable

from vp_model.design import RobotDesign
from vp_model.loadcase import BoundLoad, LoadCase
from vp_model.results import StaticResult

from .api import _solve
from .options import RodsOptions

__all__ = ["solve_tension_sweep"]


def solve_tension_sweep(
    design: RobotDesign, loads: Iterable[LoadCase | BoundLoad], options: RodsOptions | None = None
) -> list[StaticResult]:
    """:func:`~fea_reference.rods.solve_static` of every load in turn, each Newton warm-started
    from the previous converged load (order the loads along the sweep: neighbouring
    tensions make the best starts)."""
    out, warm = [], None
    for load in loads:
        r, sol = _solve(design, load, options, warm)
        out.append(r)
        warm = sol if sol is not None else warm
    return out

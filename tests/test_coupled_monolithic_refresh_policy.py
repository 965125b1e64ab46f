"""The planar monolithic Newmark step's Newton budget: 16 iterations per attempt and a refresh after
a step that needed more than 12 without friction (as the spatial step), GeneralizedAlpha's 8 / 8
with friction (:data:`vp_model.coupled.newmark.MAX_NEWTON`, ``REFRESH_ITERATIONS``,
``REFRESH_FRICTION``).

At 8 / 8 every refresh followed a failed attempt (8 iterations without convergence); a refresh and
its factors cost about 65 compiled iterations.  Side by side in one run: the frictionless
budget refreshes less than half as often on the same step grid, and the tip path agrees with the
8 / 8 run to the Newton tolerance's scale (measured 2.2e-5 mm tied, 2.7e-5 mm free over 0.3 s;
1.4e-4 mm over 2.56 s).
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled import newmark as NM
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)


def _run(holes, mu=0.0, t_end=0.3):
    o = VPOptions(contact="coupled", holes=holes, backend="numba", friction=Friction(mu=mu))
    return simulate(DESIGN, LOAD, t_end, options=o, energy=False)


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_frictionless_budget_refreshes_less_on_the_same_path(holes, monkeypatch):
    new = _run(holes)
    info = new.details["integrator"]
    assert info["coupled_step"] == "monolithic"
    assert (info["max_newton"], info["refresh_iterations"]) == (16, 12)
    monkeypatch.setattr(NM, "MAX_NEWTON", 8)
    monkeypatch.setattr(NM, "REFRESH_ITERATIONS", 8)
    old = _run(holes)
    assert (old.details["integrator"]["max_newton"], old.details["integrator"]["refresh_iterations"]) == (8, 8)
    assert np.array_equal(new.t, old.t)
    assert new.njev < 0.5 * old.njev, (new.njev, old.njev)  # measured 6 against 15
    tip_gap = np.max(np.abs(new.disk_positions_m - old.disk_positions_m))
    assert tip_gap < 1e-6, tip_gap  # m; measured 2.2e-8 (tied), 2.7e-8 (free)
    assert new.success and old.success


def test_friction_keeps_the_previous_budget():
    info = _run("tied", mu=0.22, t_end=0.05).details["integrator"]
    assert info["coupled_step"] == "monolithic"
    assert (info["max_newton"], info["refresh_iterations"]) == (8, 8)

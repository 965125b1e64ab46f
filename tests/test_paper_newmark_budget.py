"""The paper contact's Newmark Newton budget (:attr:`vp_model.dynamics.system.VPDynamics.newmark_options`):
16 iterations per attempt and a refresh after more than 12, instead of GeneralizedAlpha's 8 / 4.

With 8 / 4 the 2.56 s rod 1-1 10 N step from straight (gravity on) failed attempts and halved its
steps 330 times; the step changes left the tip path far from a 100x finer step's run (peak-to-peak
70.0 against 55.8 mm, measured).  With 16 / 12 no step halves, the run stays on the planned grid
and its peak-to-peak is within 2 % of the fine run's (measured 56.9 mm).
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.dynamics import system as S

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)
OPTS = VPOptions(contact="paper", contact_method="direct", backend="numba")


def _tip_x(r):
    return r.disk_positions_m[:, -1, 0]


def test_paper_step_no_longer_halves_and_keeps_its_peak_to_peak(monkeypatch):
    new = simulate(DESIGN, LOAD, 2.56, options=OPTS, energy=False)
    info = new.details["integrator"]
    assert (info["max_newton"], info["refresh_iterations"]) == (16, 12)
    assert info["step_halvings"] == 0 and new.steps == info["steps_planned"]
    fine = simulate(DESIGN, LOAD, 2.56, options=OPTS, energy=False, period_tol=1e-5)
    p2p_fine = np.ptp(_tip_x(fine))
    assert abs(np.ptp(_tip_x(new)) / p2p_fine - 1) < 0.03  # measured 56.9 against 55.8 mm
    monkeypatch.setattr(
        S.VPDynamics, "newmark_options", property(lambda self: {"max_newton": 8, "refresh_iterations": 4})
    )
    old = simulate(DESIGN, LOAD, 2.56, options=OPTS, energy=False)
    assert old.details["integrator"]["step_halvings"] > 100  # measured 330
    assert abs(np.ptp(_tip_x(old)) / p2p_fine - 1) > 0.15  # measured 70.0 mm: the halvings' error


def test_an_unactuated_run_never_halved_and_is_unchanged(monkeypatch):
    """Fig. 8's kind of run (no tension, from straight): the budget changes nothing."""
    new = simulate(
        DESIGN, LoadCase(gravity_m_s2=9.81), 0.5, options=VPOptions(contact="paper", backend="numba"), energy=False
    )
    monkeypatch.setattr(
        S.VPDynamics, "newmark_options", property(lambda self: {"max_newton": 8, "refresh_iterations": 4})
    )
    old = simulate(
        DESIGN, LoadCase(gravity_m_s2=9.81), 0.5, options=VPOptions(contact="paper", backend="numba"), energy=False
    )
    assert old.details["integrator"]["step_halvings"] == 0
    np.testing.assert_array_equal(new.disk_positions_m, old.disk_positions_m)


def test_spatial_runs_keep_generalized_alphas_budget():
    """Out of the plane 16 / 12 measured worse (see `VPDynamics.newmark_options`): spatial runs keep 8 / 4."""
    r = simulate(
        DESIGN,
        LoadCase(tensions_n={"2-1": 10.0}, gravity_m_s2=9.81),
        0.01,
        options=VPOptions(contact="paper", backend="numba"),
        energy=False,
    )
    info = r.details["integrator"]
    assert (info["max_newton"], info["refresh_iterations"]) == (8, 4)

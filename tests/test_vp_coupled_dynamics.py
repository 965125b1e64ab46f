"""The coupled VP contact in the modes and the dynamics (massless quasi-static rods)."""

from __future__ import annotations

import numpy as np
import pytest

from vp_model import Friction, InputError, LoadCase, VPOptions, prototype, simulate, solve_modes, solve_static
from vp_model.coupled import coupled_system
from vp_model.coupled.dynamics import CoupledDynamics
from vp_model.model import cached_model

DESIGN = prototype()
OPTS = VPOptions(contact="coupled", holes="tied")


def _system(load, planar=True):
    model = cached_model(DESIGN, 1, OPTS.lumping)
    sysm = coupled_system(DESIGN, OPTS, planar)
    return CoupledDynamics(model, load.tension_vector(DESIGN), load.gravity_vector_m_s2, sysm, planar=planar)


def test_static_equilibrium_is_a_rest_state_of_the_dynamics():
    load = LoadCase(tensions_n={"1-1": 10.0})
    st = solve_static(DESIGN, load, OPTS)
    cd = _system(load)
    x = st.curvatures_per_m[:, 0]
    f = cd.forcing(x, np.zeros_like(x))
    assert np.max(np.abs(f)) < 1e-9 * np.max(np.abs(cd.forcing(x + 0.1, np.zeros_like(x))))


def test_condensed_rod_jacobian_matches_finite_differences():
    load = LoadCase(tensions_n={"2-2": 10.0})
    cd = _system(load)
    X = np.concatenate([np.linspace(-1, -2, 8), 0.1 * np.ones(8)])
    J = cd.jac(0.0, X)
    h = 1e-6
    for k in range(X.size):
        e = np.zeros(X.size)
        e[k] = h
        fd = (cd.rhs(0.0, X + e) - cd.rhs(0.0, X - e)) / (2 * h)
        assert np.allclose(J[:, k], fd, rtol=1e-5, atol=1e-6 * np.abs(J).max())


def test_modes_zero_actuation_and_symmetric_stiffness_under_tension():
    a = solve_modes(DESIGN, None, 4, VPOptions())
    b = solve_modes(DESIGN, None, 4, OPTS)
    # at zero tension the elastic rods stiffen the robot as the paper's lumped rods do
    assert np.allclose(b.frequencies_hz, a.frequencies_hz, rtol=2e-3)
    m = solve_modes(DESIGN, LoadCase(tensions_n={"1-1": 10.0}), 4, OPTS)
    p = solve_modes(DESIGN, LoadCase(tensions_n={"1-1": 10.0}), 4, VPOptions())
    # frictionless coupled contact is conservative: K symmetric (the paper's contact is not)
    assert m.details["stiffness_asymmetry"] < 1e-10 < 1e-3 < p.details["stiffness_asymmetry"]
    assert m.details["contact"] == "coupled"
    assert 8.0 < m.frequencies_hz[0] < 9.5


def test_simulation_started_at_the_static_equilibrium_stays_there():
    """Sec. 6.4's check in its exact form: the coupled static answer is the dynamics' rest state."""
    load = LoadCase(tensions_n={"1-1": 10.0})
    st = solve_static(DESIGN, load, OPTS)
    r = simulate(DESIGN, load, 0.03, options=OPTS, method="newmark", q0=st.curvatures_per_m, energy=False)
    assert r.success and r.details["contact"] == "coupled"
    assert np.max(np.abs(r.disk_positions_m - st.disk_positions_m[None])) < 1e-9


def test_simulation_from_straight_moves_toward_the_pulled_rod():
    r = simulate(DESIGN, LoadCase(tensions_n={"1-1": 10.0}), 0.05, options=OPTS, method="newmark", energy=False)
    assert r.success
    assert r.disk_positions_m[-1, -1, 0] > 5e-3            # the tip swings toward +x (rod 1-1)


def test_coupled_dynamics_refuses_friction():
    with pytest.raises(InputError) as e:
        simulate(DESIGN, LoadCase(tensions_n={"1-1": 10.0}), 0.01,
                 options=VPOptions(contact="coupled", friction=Friction(mu=0.2)), method="newmark")
    assert e.value.field == "friction"


def test_large_swing_with_failing_rod_solves_halves_steps_and_completes():
    """rod 2-2 30 N from straight: some quasi-static rod solves of far Newton iterates fail; the
    integrator halves those steps (counted) instead of stopping, and the motion is toward the
    pulled rod (-x)."""
    r = simulate(DESIGN, LoadCase(tensions_n={"2-2": 30.0}), 0.06, options=OPTS, method="newmark", energy=False)
    info = r.details["integrator"]
    assert r.success and info["step_halvings"] >= 1
    assert r.disk_positions_m[-1, -1, 0] < -0.01

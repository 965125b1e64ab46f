"""The coupled VP contact in the modes and the dynamics (massless quasi-static rods)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vp_model import Friction, LoadCase, VPOptions, prototype, simulate, solve_modes, solve_static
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
    # torsion-free (the twist is not lumped into the paper's rods: its torsion mode, 31.9 Hz, sits
    # below the coupled one, where the rods resist the twist by bending)
    a = solve_modes(DESIGN, None, 4, VPOptions(contact="paper", torsion=False))
    b = solve_modes(DESIGN, None, 4, replace(OPTS, torsion=False))
    # at zero tension the elastic rods stiffen the robot as the paper's lumped rods do (in bending)
    assert np.allclose(b.frequencies_hz, a.frequencies_hz, rtol=2e-5)  # measured <= 4.4e-6 apart
    m = solve_modes(DESIGN, LoadCase(tensions_n={"1-1": 10.0}), 4, OPTS)
    p = solve_modes(DESIGN, LoadCase(tensions_n={"1-1": 10.0}), 4, VPOptions(contact="paper"))
    # frictionless coupled contact is conservative: K symmetric (the paper's contact is not)
    assert m.details["stiffness_asymmetry"] < 1e-10 < 1e-3 < p.details["stiffness_asymmetry"]
    assert m.details["contact"] == "coupled"
    # the 10 N tension moves the coupled f1 by -0.07 % (measured 8.8298 vs 8.8357 Hz)
    assert abs(m.frequencies_hz[0] / b.frequencies_hz[0] - 1) < 2e-3


def test_simulation_started_at_the_static_equilibrium_stays_there():
    """Sec. 6.4's check in its exact form: the coupled static answer is the dynamics' rest state.
    At rest |q-ddot| is round-off: the Newton tolerance's scale is then omega_1^2 max|q0|
    (without that floor 1e-8 of round-off could not be met: 30 ms took 1156 steps, 22 halvings
    for 16 planned); the run takes its planned steps."""
    load = LoadCase(tensions_n={"1-1": 10.0})
    st = solve_static(DESIGN, load, OPTS)
    r = simulate(DESIGN, load, 0.03, options=OPTS, method="newmark", q0=st.curvatures_per_m, energy=False)
    assert r.success and r.details["contact"] == "coupled"
    assert np.max(np.abs(r.disk_positions_m - st.disk_positions_m[None])) < 1e-9
    i = r.details["integrator"]
    assert i["step_halvings"] == 0 and r.steps == i["steps_planned"]
    assert i["newton_scale_floor"] > 0


def test_simulation_from_straight_moves_toward_the_pulled_rod():
    """A 10 N step from straight: the tip swings toward +x (rod 1-1) as mode 1's undamped step
    response, x(t) = x_static (1 - cos 2 pi f1 t): at 50 ms 1.933 x_static (measured 1.925: the
    higher modes and the geometric nonlinearity)."""
    load = LoadCase(tensions_n={"1-1": 10.0})
    r = simulate(DESIGN, load, 0.05, options=OPTS, method="newmark", energy=False)
    assert r.success
    x_static = solve_static(DESIGN, load, OPTS).tip_position_m[0]
    f1 = solve_modes(DESIGN, load, 2, OPTS).frequencies_hz[0]
    assert r.disk_positions_m[0, -1] == pytest.approx([0.0, 0.0, DESIGN.length_m], abs=1e-12)
    t = r.t[-1]
    assert r.disk_positions_m[-1, -1, 0] / x_static == pytest.approx(1 - np.cos(2 * np.pi * f1 * t), rel=0.02)


def _mu_to_zero_is_the_frictionless_run(load):
    a = simulate(
        DESIGN,
        load,
        0.1,
        options=VPOptions(contact="coupled", holes="tied", friction=Friction(mu=1e-9)),
        method="newmark",
        energy=False,
    )
    b = simulate(DESIGN, load, 0.1, options=OPTS, method="newmark", energy=False)
    assert np.max(np.abs(a.disk_positions_m - b.disk_positions_m)) < 1e-7  # measured 2.4e-12


def _friction_swing(t_end):
    """Rod 1-1 10 N, tied holes, mu 0.22 over ``t_end`` s: the friction work grows monotonically
    past 1 mJ; (load, the tip's x (m) per sample)."""
    load = LoadCase(tensions_n={"1-1": 10.0})
    r = simulate(
        DESIGN,
        load,
        t_end,
        options=VPOptions(contact="coupled", holes="tied", friction=Friction(mu=0.22)),
        method="newmark",
    )
    Wf = r.friction_work_j
    assert np.all(np.diff(Wf) >= -1e-12) and Wf[-1] > 1e-3
    return load, r.disk_positions_m[:, -1, 0]


def test_friction_dissipates_and_the_swing_decays_over_0_4_s():
    """The default run's counterpart of the 1 s check below: rod 1-1 10 N, mu 0.22 over 0.4 s:
    the friction work grows monotonically (4.6 mJ at 0.4 s) and the tip's swing over the last
    0.1 s is 0.950 of the first 0.1 s's (frictionless: 1.023, no decay); mu -> 0 is the
    frictionless run."""
    load, x = _friction_swing(0.4)
    assert x.size == 401 and np.ptp(x[-100:]) < 0.97 * np.ptp(x[:100])
    _mu_to_zero_is_the_frictionless_run(load)


@pytest.mark.slow
def test_friction_dissipates_and_the_swing_decays():
    """rod 1-1 10 N, mu 0.22 (Eq. (45) on the coupled multipliers): the friction work grows
    monotonically and the tip's swing decays, at a rate like the paper contact's (swing over the
    last 0.3 s of 1 s: 0.84 of the first 0.3 s; the paper contact's 0.77; friction work 6.8 mJ
    against the paper contact's 6.4 mJ); mu -> 0 is the frictionless run."""
    load, x = _friction_swing(1.0)
    assert np.ptp(x[-300:]) < 0.9 * np.ptp(x[:300])  # measured 0.832
    _mu_to_zero_is_the_frictionless_run(load)


def test_friction_rate_columns_of_the_jacobian_match_finite_differences():
    """d X-dot / d q-dot with friction inside its saturation band: the condensed d Q/d phi
    (-K_cy K_yy^-1 dR_y/dphi) times d phi/d q-dot, against central differences in q-dot.

    The Jacobian holds the holes' normal forces |f_n| at the base point's solution (Eq. (45)'s
    phi = mu |f_n| sat(d-dot / d_sat) differentiated in d-dot only, as
    :meth:`CondensedRods.friction_forces` lags |f_n|), so the exact check is against differences
    with |f_n| frozen; the omitted d|f_n| term is O(mu) and is bounded separately (measured:
    3.1e-5 of the largest rate entry at mu 0.22, against central differences of the full
    right-hand side).  Step h = 1e-5: at 1e-6 the rods' chord solves' round-off over 2h is
    already 0.9 of the tolerance (measured), at 1e-5 0.05."""
    model = cached_model(DESIGN, 1, OPTS.lumping)
    load = LoadCase(tensions_n={"2-2": 10.0})
    cd = CoupledDynamics(
        model,
        load.tension_vector(DESIGN),
        load.gravity_vector_m_s2,
        coupled_system(DESIGN, OPTS, True),
        planar=True,
        friction=Friction(mu=0.22),
    )
    X = np.concatenate([np.linspace(-1, -2, 8), 0.05 * np.ones(8)])
    cd.rhs(0.0, X)
    J = cd.jac(0.0, X)
    h = 1e-5
    scale = np.abs(J[8:, 8:]).max()
    assert scale > 0  # friction damps: the rate columns are not zero

    def differences():
        out = np.empty((X.size, 8))
        for k in range(8, 16):
            e = np.zeros(X.size)
            e[k] = h
            out[:, k - 8] = (cd.rhs(0.0, X + e) - cd.rhs(0.0, X - e)) / (2 * h)
        return out

    full = differences()
    fn0 = cd.rods.normal_forces(cd.rods.x).copy()
    cd.rods.normal_forces = lambda x: fn0  # |f_n| frozen at the base point, as the Jacobian holds it
    frozen = differences()
    assert np.allclose(J[:, 8:], frozen, rtol=1e-4, atol=1e-6 * scale + 1e-9)
    # the normal forces' own rate dependence, left out of the Jacobian, stays small
    assert np.abs(J[:, 8:] - full).max() <= 1e-4 * scale


def test_modes_with_friction_keep_the_frequencies_and_report_damping():
    """Rest state frictionless (Eq. (45): no friction at zero sliding rate), friction's damping
    inside the saturation band in C: the frequencies are the frictionless ones and the modes get
    damping ratios of the order of the paper contact's (0.5-0.7 %)."""
    load = LoadCase(tensions_n={"1-1": 10.0})
    a = solve_modes(DESIGN, load, 4, OPTS)
    b = solve_modes(DESIGN, load, 4, VPOptions(contact="coupled", holes="tied", friction=Friction(mu=0.22)))
    assert np.allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-10)
    z = [m["damping_ratio"] for m in b.details["damped_modes"]]
    assert 1e-3 < max(z) < 0.05 and not a.details["damped_modes"]


def test_large_swing_with_failing_rod_solves_halves_steps_and_completes():
    """rod 2-2 30 N from straight: some quasi-static rod solves of far Newton iterates fail; the
    integrator halves those steps (counted) instead of stopping, and the motion is toward the
    pulled rod (-x).  30 ms: 12 halvings, the tip at x = -145 mm (60 ms: 25, -160 mm)."""
    r = simulate(DESIGN, LoadCase(tensions_n={"2-2": 30.0}), 0.03, options=OPTS, method="newmark", energy=False)
    info = r.details["integrator"]
    assert r.success and info["step_halvings"] >= 1
    assert r.disk_positions_m[-1, -1, 0] < -0.01

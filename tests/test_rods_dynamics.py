"""The rods reference's dynamics: the director model's statics, modes and transients.

Checks that could fail: the director statics against the exact shooting statics (fitted order 2),
zero-tension modes against the beam reference, the modes' fitted convergence order at 30 N, the
symmetry of the 120-degree rod layout, Rayleigh's theorem for the displacement-controlled
actuator, flagged instability, a transient's frequency against the modal one, energy closure
under a tension step and a release, and a damped transient settling on the static solution.
"""

from __future__ import annotations

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, simulate, solve_modes, solve_static
from fea_reference.rods.director import DirectorRods
from fea_reference.rods.layout import build_layout
from vp_model.design import prototype
from vp_model.loadcase import LoadCase
from vp_model.results import ConvergenceError, InputError


@pytest.fixture(scope="module")
def design():
    return prototype()


def _director_tip(design, load, holes, n_el):
    lay = build_layout(design, load.bind(design), False)
    m = DirectorRods(lay, tied=holes == "tied", n_el=n_el)
    v, ok, *_ = m.solve(1e-11, 30, (1, 4, 16))
    assert ok
    return m.state(v)["disk_p"]


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_director_statics_converge_to_the_shooting_at_order_two(design, holes):
    load = LoadCase(tensions_n={"2-2": 30.0})
    ref = solve_static(design, load, RodsOptions(holes=holes)).disk_positions_m
    err = [np.abs(_director_tip(design, load, holes, n) - ref).max() for n in (2, 4, 8)]
    order = np.polyfit(np.log([2, 4, 8]), np.log(err), 1)[0]
    assert -2.3 < order < -1.7, err
    deflection = np.linalg.norm(ref[-1] - [0, 0, design.length_m])
    assert err[1] < 1e-3 * deflection  # the default 4 elements per spacing: within 0.1 % of the deflection


def test_zero_tension_modes_equal_the_beam_reference(design):
    from fea_reference.beam import solve_modes as beam_modes

    f_beam = beam_modes(design, LoadCase(gravity_m_s2=0.0), 2).frequencies_hz[0]
    # tied holes hold the rods along the disk normal as the beam's sliding rods do (measured
    # 2.4e-5 apart); free holes let them tilt, a softer robot (measured -0.24 %)
    for holes, tol in (("free", 3e-3), ("tied", 1e-4)):
        r = solve_modes(design, LoadCase(gravity_m_s2=0.0), 4, RodsOptions(holes=holes))
        assert r.details["stable"]
        assert abs(r.frequencies_hz[0] / f_beam - 1) < tol, (holes, r.frequencies_hz[0], f_beam)
        assert r.frequencies_hz[0] == pytest.approx(r.frequencies_hz[1], rel=1e-12)  # the bending pair
        assert {r.labels[0], r.labels[1]} == {"bending-x", "bending-y"}


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_modes_at_30N_converge_at_order_two(design, holes):
    load = LoadCase(tensions_n={"2-2": 30.0})
    f = np.array(
        [
            solve_modes(design, load, 2, RodsOptions(holes=holes, dyn_elements_per_spacing=n)).frequencies_hz
            for n in (2, 4, 8)
        ]
    )
    d1, d2 = f[0] - f[1], f[1] - f[2]
    order = np.log2(d1 / d2)
    assert np.all((order > 1.7) & (order < 2.3)), (f, order)
    richardson = f[2] + (f[2] - f[1]) / 3
    assert np.all(np.abs(f[2] / richardson - 1) < 1e-3)  # 8 per spacing: both modes to 0.1 %
    assert abs(f[1, 0] / richardson[0] - 1) < 1e-3  # the default 4: f1 to 0.1 %


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_planar_path_equals_the_spatial_in_plane_modes(design, holes):
    """The planar energy method with its own mass (no code shared with the director model's
    elements or kinetic energy) against the spatial model's in-plane modes, rod 1-1 at 30 N."""
    load = LoadCase(tensions_n={"1-1": 30.0})
    p = solve_modes(design, load, 3, RodsOptions(planar=True, holes=holes))
    s = solve_modes(design, load, 8, RodsOptions(holes=holes))
    assert p.details["path"] == "planar" and s.details["path"] == "spatial"
    in_plane = [f for f, sh in zip(s.frequencies_hz, s.mode_shapes) if np.abs(sh[:, 1]).max() < 1e-6]
    np.testing.assert_allclose(p.frequencies_hz, in_plane[:3], rtol=1e-3)
    assert all(lab == "bending-x" for lab in p.labels)


def test_rod_layout_symmetry(design):
    a = solve_modes(design, LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=0.0), 6)
    b = solve_modes(design, LoadCase(tensions_n={"1-2": 10.0}, gravity_m_s2=0.0), 6)
    np.testing.assert_allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-9)
    c, s = np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(R @ a.details["static_tip_m"], b.details["static_tip_m"], atol=1e-12)


def test_holding_the_rods_only_raises_the_frequencies(design):
    """Rayleigh's theorem: the displacement-controlled actuators add constraints."""
    load = LoadCase(tensions_n={"1-1": 10.0})
    free = solve_modes(design, load, 6, RodsOptions(rod_control="force")).frequencies_hz
    held = solve_modes(design, load, 6, RodsOptions(rod_control="displacement")).frequencies_hz
    assert np.all(held >= free * (1 - 1e-9))
    assert held[0] > 2 * free[0]  # six rods held at their length: a much stiffer robot


def test_torsional_buckling_is_flagged_not_shown_as_a_frequency(design):
    push = {name: -20.0 for name in ("1-1", "1-2", "1-3", "2-1", "2-2", "2-3")}
    r = solve_modes(design, LoadCase(tensions_n=push, gravity_m_s2=0.0), 4)
    assert r.details["stable"] is False
    bad = r.details["unstable_modes"][0]
    assert bad["kind"].startswith("divergence") and bad["growth_rate_per_s"] > 0
    assert np.isnan(r.frequencies_hz[0]) and np.all(np.isfinite(r.frequencies_hz[1:]))
    safe = solve_modes(design, LoadCase(tensions_n={k: -5.0 for k in push}, gravity_m_s2=0.0), 4)
    assert safe.details["stable"] is True


def test_bad_input_is_refused_before_work(design):
    with pytest.raises(InputError, match="mu"):
        solve_modes(design, LoadCase(), 2, RodsOptions(mu=0.2))
    with pytest.raises(InputError, match="dyn_elements_per_spacing"):
        RodsOptions(dyn_elements_per_spacing=0)
    with pytest.raises(InputError, match="rod_control"):
        RodsOptions(rod_control="position")
    with pytest.raises(InputError, match="rod_control"):
        simulate(design, LoadCase(tensions_n={"1-1": 5.0}), 0.01, RodsOptions(rod_control="displacement"))
    with pytest.raises(InputError, match="dt_s"):
        simulate(design, LoadCase(), 0.01, dt_s=-1.0)
    with pytest.raises(InputError, match="n_modes"):
        solve_modes(design, LoadCase(), 10_000)
    with pytest.raises(ConvergenceError):
        solve_modes(
            design, LoadCase(tensions_n={"1-1": 30.0}), 2, RodsOptions(max_iterations=1, continuation_steps=(1,))
        )


def test_small_step_frequency_and_energy(design):
    """A 1 N step without gravity: the tip's refined FFT frequency is the modal f1 (0.5 %; measured
    -0.10 % over 0.25 s, 2.3 periods, as over 0.5 s), and the energy closes on the tension work
    (undamped, frictionless: measured 3.2e-6 of it, the midpoint rule's energy error)."""
    o = RodsOptions(dyn_elements_per_spacing=2)
    load = LoadCase(tensions_n={"1-1": 1.0}, gravity_m_s2=0.0)
    f1 = solve_modes(design, load, 2, o).frequencies_hz
    r = simulate(design, load, 0.25, o, start="equilibrium", dt_s=2e-3, dt_out=2e-3, energy_every_s=0.004)
    assert r.success, r.message
    pk = r.fft_peak(-1, 0)
    target = f1[np.argmin(np.abs(f1 - pk.refined_hz))]
    assert abs(pk.refined_hz / target - 1) < 5e-3, (pk.refined_hz, f1)
    ok = np.isfinite(r.kinetic_j)
    bal = (
        (r.kinetic_j + r.elastic_j + r.gravity_j)[ok]
        - (r.kinetic_j + r.elastic_j + r.gravity_j)[0]
        - r.tension_work_j[ok]
    )
    assert np.max(np.abs(bal)) < 2e-5 * np.max(r.tension_work_j)


def test_release_under_gravity_conserves_energy(design):
    r = simulate(
        design, LoadCase(), 0.1, RodsOptions(dyn_elements_per_spacing=2), start="straight", energy_every_s=0.002
    )
    assert r.success, r.message
    E = r.kinetic_j + r.elastic_j + r.gravity_j
    ok = np.isfinite(E)
    assert np.max(r.kinetic_j[ok]) > 1e-5  # it moved
    assert np.max(np.abs(E[ok] - E[0])) < 2e-6 * np.max(r.kinetic_j[ok])  # measured 2.8e-7
    assert np.all(r.tension_work_j == 0)


def test_damped_step_settles_on_the_static_solution(design):
    """Rayleigh damping: the 10 N step's final state is the director model's static equilibrium
    (0.1 % of the deflection; the director statics against the shooting: the convergence test)."""
    o = RodsOptions(dyn_elements_per_spacing=2, rayleigh_alpha_per_s=60.0, rayleigh_beta_s=1e-4)
    load = LoadCase(tensions_n={"1-1": 10.0})
    r = simulate(design, load, 0.4, o, dt_s=2e-3, dt_out=2e-3)
    assert r.success, r.message
    static = _director_tip(design, load, "free", 2)
    start = r.disk_positions_m[0]
    defl = np.linalg.norm(static[-1] - start[-1])
    assert np.linalg.norm(r.disk_positions_m[-1, -1] - static[-1]) < 1e-3 * defl


def test_planar_and_spatial_transients_agree(design):
    """rod 1-1 stepped to 10 N under gravity: the planar energy method and the spatial director
    model (no shared element or inertia code) give the same tip path to 0.2 % of its swing (over
    60 ms, the first swing's peak: measured 0.023 %; over 0.1 s 0.056 %)."""
    load = LoadCase(tensions_n={"1-1": 10.0})
    o = dict(dyn_elements_per_spacing=2)
    p = simulate(design, load, 0.06, RodsOptions(**o), dt_s=2e-3, dt_out=2e-3)
    s = simulate(design, load, 0.06, RodsOptions(planar=False, **o), dt_s=2e-3, dt_out=2e-3)
    assert p.details["path"] == "planar" and s.details["path"] == "spatial"
    swing = np.ptp(s.tip_path_m[:, 0])
    assert swing > 0.02
    assert np.max(np.abs(p.tip_path_m - s.tip_path_m)) < 2e-3 * swing

"""VP dynamics, Eqs. (53)-(58): mass matrix, velocity terms, energy, friction, stiffness, I/O."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg

from vp_model import cached_model, solve_static
from vp_model.contact import Friction
from vp_model.design import prototype
from vp_model.dynamics.modes import linearise
from vp_model.dynamics.simulation import SingularMassError, TensionInput, VPDynamics, simulate
from vp_model.kinematics import frame_velocities
from vp_model.loadcase import LoadCase
from vp_model.lumping import Lumping

DESIGN = prototype()
GRAVITY = LoadCase().gravity_vector_m_s2
ROD11 = LoadCase(tensions_n={"1-1": 10.0})
ROD22 = LoadCase(tensions_n={"2-2": 10.0})


def _system(planar=False, load=LoadCase(), friction=Friction(), fast=True, subsegments=1, lumping=None):
    model = cached_model(DESIGN, subsegments, lumping or Lumping())
    return VPDynamics(
        model, load.tension_vector(DESIGN), load.gravity_vector_m_s2, friction, planar=planar, fast_planar=fast
    )


def _kinetic_direct(sysd, x, xd):
    """T = sum 1/2 m |v|^2 + 1/2 omega . I omega from the frame velocities (no M_wgt)."""
    fr = sysd.frames
    q, qd = sysd.full_q(x), sysd.full_q(xd)
    kin = sysd.model.kinematics(q)
    v, om = frame_velocities(kin, qd)
    oml = np.einsum("...sji,...sj->...si", kin.R, om)
    return 0.5 * np.sum(fr.mass_kg * np.sum(v * v, -1)) + 0.5 * np.sum(fr.inertia_kg_m2 * oml * oml)


def _state(rng, n, scale=0.8, rate=3.0):
    return rng.normal(size=n) * scale, rng.normal(size=n) * rate


@pytest.mark.parametrize("planar", [False, True])
def test_mass_matrix_spd_and_hessian_of_kinetic_energy(planar):
    sysd = _system(planar=planar)
    rng = np.random.default_rng(3)
    x, _ = _state(rng, sysd.n)
    M = sysd.mass_matrix(x)
    assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
    assert np.linalg.eigvalsh(M)[0] > 0
    # T is quadratic in q-dot: central second differences are exact up to round-off
    n, h = sysd.n, 1.0
    H = np.empty((n, n))
    z = np.zeros(n)
    for a in range(n):
        for b in range(n):
            ea, eb = np.eye(n)[a] * h, np.eye(n)[b] * h
            H[a, b] = (
                _kinetic_direct(sysd, x, z + ea + eb)
                - _kinetic_direct(sysd, x, z + ea - eb)
                - _kinetic_direct(sysd, x, z - ea + eb)
                + _kinetic_direct(sysd, x, z - ea - eb)
            ) / (4 * h * h)
    assert np.max(np.abs(H - M)) < 1e-9 * np.abs(M).max()


@pytest.mark.parametrize("planar", [False, True])
def test_velocity_terms_match_lagrangian_finite_differences(planar):
    """V_wgt's velocity terms = -(d/dt(dT/dq-dot) - dT/dq) at q-ddot = 0 = -(M-dot q-dot - dT/dq)."""
    sysd = _system(planar=planar)
    rng = np.random.default_rng(5)
    x, xd = _state(rng, sysd.n)
    Qv = sysd.velocity_terms(x, xd)
    h = 1e-4  # central differences: truncation ~h^2, round-off ~eps T / h, both ~1e-8 relative
    Mdot = (sysd.mass_matrix(x + h * xd) - sysd.mass_matrix(x - h * xd)) / (2 * h)
    E = np.eye(sysd.n) * h
    dTdq = np.array([(sysd.kinetic_energy(x + e, xd) - sysd.kinetic_energy(x - e, xd)) / (2 * h) for e in E])
    lagr = -(Mdot @ xd - dTdq)
    assert np.max(np.abs(Qv - lagr)) < 1e-6 * np.max(np.abs(lagr))
    assert np.max(np.abs(Qv)) > 0


@pytest.mark.parametrize("load,mu", [(LoadCase(), 0.0), (ROD11, 0.3), (ROD22, 0.3)])
def test_planar_chain_equals_general_chain(load, mu):
    fast = _system(planar=True, load=load, friction=Friction(mu=mu))
    gen = _system(planar=True, load=load, friction=Friction(mu=mu), fast=False)
    rng = np.random.default_rng(7)
    x, xd = _state(rng, fast.n, 0.5, 0.1)
    X = np.concatenate([x, xd])
    a, b = fast.rhs(0.0, X), gen.rhs(0.0, X)
    assert np.max(np.abs(a - b)) < 1e-11 * np.max(np.abs(b))
    Ja, Jb = fast.jac(0.0, X), gen.jac(0.0, X)
    assert np.max(np.abs(Ja - Jb)) < 1e-10 * np.max(np.abs(Jb))


@pytest.mark.parametrize("planar,load", [(True, ROD11), (False, LoadCase())])
def test_complex_step_jacobian_matches_finite_differences(planar, load):
    sysd = _system(planar=planar, load=load, friction=Friction(mu=0.3))
    rng = np.random.default_rng(11)
    x, xd = _state(rng, sysd.n, 0.5, 0.1)
    X = np.concatenate([x, xd])
    J = sysd.jac(0.0, X)
    h = 1e-4
    Jfd = np.array([(sysd.rhs(0.0, X + h * e) - sysd.rhs(0.0, X - h * e)) / (2 * h) for e in np.eye(X.size)]).T
    assert np.max(np.abs(J - Jfd)) < 1e-6 * np.max(np.abs(J))


def test_energy_conserved_without_friction_and_tightens_with_rtol():
    """Zero actuation (no contacts, no friction), planar: T + U is an exact invariant.

    Table 1's radial inertia keeps the highest mode at ~190 Hz so that RK45 runs 1 s quickly.
    """
    lump = Lumping(inertia="table1")
    errs = []
    for rtol in (1e-3, 1e-5):
        r = simulate(
            DESIGN,
            LoadCase(),
            1.0,
            contact="paper",
            method="RK45",
            rtol=rtol,
            atol=rtol * 1e-3,
            lumping=lump,
            dt_out=2e-3,
            start="straight",
        )
        assert r.success and r.planar
        E = r.energy_j
        scale = np.max(r.kinetic_j)
        errs.append(np.max(np.abs(E - E[0])) / scale)
        assert errs[-1] < 10 * rtol
        assert np.all(r.friction_work_j == 0) and np.all(r.tension_work_j == 0)
    print(f"\nrelative energy drift over 1 s: rtol 1e-3 -> {errs[0]:.2e}, rtol 1e-5 -> {errs[1]:.2e}")
    assert errs[1] < errs[0] / 10


def test_fft_peak_of_small_free_response_within_one_bin_of_linearised_f1():
    lin = linearise(DESIGN, LoadCase(), planar=True)
    w2, phi = scipy.linalg.eigh(lin.K, lin.M)
    f1 = np.sqrt(w2[0]) / (2 * np.pi)
    q0 = lin.q_eq.copy()
    q0[:, 0] += 0.01 * phi[:, 0] / np.max(np.abs(phi[:, 0]))  # 1 % of the sag curvature
    r = simulate(DESIGN, LoadCase(), 2.56, contact="paper", method="Radau", rtol=1e-5, q0=q0, dt_out=1e-3)
    pk = r.fft_peak()
    print(
        f"\nf1 linearised {f1:.4f} Hz; FFT peak {pk.frequency_hz:.4f} +- {pk.uncertainty_hz:.4f} Hz "
        f"(bin {pk.bin_hz:.6f} Hz, T {pk.record_s} s), refined {pk.refined_hz:.4f} Hz"
    )
    assert pk.bin_hz == pytest.approx(1 / 2.56)
    assert abs(pk.frequency_hz - f1) <= pk.bin_hz
    assert abs(pk.refined_hz - f1) <= pk.bin_hz


def test_friction_settles_at_the_dynamic_rest_state_and_table3_measure():
    """Rod 2-2 at 10 N with friction, started at the static model's equilibrium (sign rule).

    Eq. (45) gives zero friction at zero sliding velocity, so the motion must settle at the
    static equilibrium *without* friction (contacts kept).  d_sat = 5 mm/s makes friction
    damp strongly inside the saturation band so 1 s suffices.
    """
    fr = Friction(mu=0.3, d_sat_m_s=0.005)
    st_mu = solve_static(DESIGN, ROD22, contact="paper", friction=fr)
    st_0 = solve_static(DESIGN, ROD22, contact="paper", friction=Friction(mu=0.0))
    q0 = st_mu.curvatures_per_m
    r = simulate(DESIGN, ROD22, 1.0, contact="paper", method="Radau", rtol=1e-4, q0=q0, friction=fr, dt_out=1e-3)
    assert r.success
    z = DESIGN.disk_spacings_m.cumsum()
    final = r.disk_positions_m[-1]
    err0 = np.linalg.norm(final - st_0.disk_positions_m, axis=1)
    err_mu = np.linalg.norm(final - st_mu.disk_positions_m, axis=1)
    print("\ndisk | settled vs static mu=0: % of z, mm | vs static mu=0.3 (sign rule): % of z, mm")
    for d in range(8):
        print(
            f"{d + 1} | {100 * err0[d] / z[d]:.5f} {1e3 * err0[d]:.5f} | "
            f"{100 * err_mu[d] / z[d]:.4f} {1e3 * err_mu[d]:.4f}"
        )
    assert np.all(100 * err0 / z < 1e-3)  # settled on the rest state
    tip_err = np.linalg.norm(r.disk_positions_m[:, -1] - st_0.disk_positions_m[-1], axis=1)
    assert tip_err[-1] < 1e-3 * tip_err[0]  # and it got there by decaying motion
    assert r.friction_work_j[-1] > 0
    assert np.all(np.diff(r.friction_work_j) >= -1e-15)


def test_zero_actuation_from_straight_oscillates_about_the_sag_with_twice_its_amplitude():
    """Fig. 8: undamped release from straight; peak-to-peak about twice the static sag (measured
    2.064: the higher modes ride on mode 1; Newmark over 2.56 s: 2.066), the swing centred on the
    static sag (measured 0.2 % off).  The paper's lumping (Table 1's masses), as Fig. 8."""
    paper = Lumping.paper()
    st = solve_static(DESIGN, LoadCase(), contact="paper", lumping=paper)
    sag = st.tip_position_m[0]
    r = simulate(
        DESIGN,
        LoadCase(),
        0.25,
        contact="paper",
        lumping=paper,
        method="RK45",
        rtol=1e-3,
        start="straight",
        dt_out=2.5e-4,
    )
    tip = r.tip_x_stats()
    ratio = tip["peak_to_peak_m"] / abs(sag)
    print(
        f"\nstatic tip sag {sag * 1e3:.4f} mm; tip x over 0.25 s: min {tip['min_m'] * 1e3:.4f} max "
        f"{tip['max_m'] * 1e3:.4f} p2p {tip['peak_to_peak_m'] * 1e3:.4f} mm; p2p/|sag| = {ratio:.4f} "
        f"(Fig. 8: 9.48 mm about -4.74 mm)"
    )
    assert ratio == pytest.approx(2.064, abs=0.01)
    # about the sag: the midpoint of the swing is the static sag (higher modes ride on top)
    assert 0.5 * (tip["max_m"] + tip["min_m"]) == pytest.approx(sag, rel=0.01)


def test_stiff_setting_implicit_needs_far_fewer_steps_than_rk45():
    """Fine subsegments (4 per spacing, tributary wire): modes up to ~6 kHz, only mode 1 excited."""
    lump = Lumping(wire="tributary")
    lin = linearise(DESIGN, LoadCase(), planar=True, subsegments=4, lumping=lump)
    w2, phi = scipy.linalg.eigh(lin.K, lin.M)
    q0 = lin.q_eq.copy()
    q0[:, 0] += 0.01 * phi[:, 0] / np.max(np.abs(phi[:, 0]))
    kw = dict(t_end_s=0.05, rtol=1e-3, q0=q0, subsegments=4, lumping=lump, energy=False)
    imp = simulate(DESIGN, LoadCase(), contact="paper", method="Radau", **kw)
    bdf = simulate(DESIGN, LoadCase(), contact="paper", method="BDF", **kw)
    exp = simulate(DESIGN, LoadCase(), contact="paper", method="RK45", **kw)
    print(
        f"\nf_max {np.sqrt(w2[-1]) / (2 * np.pi):.0f} Hz; Radau: steps {imp.steps} nfev {imp.nfev} njev {imp.njev} "
        f"nlu {imp.nlu}; BDF: steps {bdf.steps} nfev {bdf.nfev}; RK45: steps {exp.steps} nfev {exp.nfev}"
    )
    assert imp.success and bdf.success and exp.success
    assert exp.steps > 20 * imp.steps and exp.steps > 20 * bdf.steps
    assert exp.nfev > 20 * imp.nfev
    tip = [r.tip_path_m[-1] for r in (imp, bdf, exp)]
    assert np.max(np.abs(tip[0] - tip[2])) < 1e-5 and np.max(np.abs(tip[1] - tip[2])) < 1e-5


def test_singular_mass_matrix_is_detected_and_tributary_wire_fixes_it():
    with pytest.raises(SingularMassError, match="tributary"):
        simulate(
            DESIGN, LoadCase(), 0.01, method="Radau", contact="paper", subsegments=4, lumping=Lumping(wire="paper")
        )
    r = simulate(
        DESIGN, LoadCase(), 0.01, contact="paper", subsegments=2, lumping=Lumping(wire="tributary"), method="Radau"
    )
    assert r.success and r.q.shape[1] == 16 and r.states == 32


def test_tension_inputs_step_ramp_samples():
    step = TensionInput.step({"1-1": 10.0}, t_start_s=0.1)
    fun, br, tmax = step.compile(DESIGN)
    i = DESIGN.rod_names.index("1-1")
    assert fun(0.05)[i] == 0 and fun(0.1)[i] == 10 and br == [0.1] and tmax[i] == 10
    ramp = TensionInput.ramp({"1-1": 10.0}, duration_s=0.2)
    fun, br, _ = ramp.compile(DESIGN)
    assert fun(0.05)[i] == pytest.approx(2.5) and fun(0.3)[i] == 10 and br == [0.2]
    smp = TensionInput.sampled([0.0, 0.1, 0.2], {"2-2": [0.0, 4.0, 4.0]})
    fun, br, _ = smp.compile(DESIGN)
    assert fun(0.05)[DESIGN.rod_names.index("2-2")] == pytest.approx(2.0) and br == []
    with pytest.raises(ValueError, match="unknown rod"):
        TensionInput.step({"9-9": 1.0}).compile(DESIGN)
    with pytest.raises(ValueError, match="duration_s"):
        TensionInput.ramp({"1-1": 1.0}, duration_s=0.0)


def test_ramp_run_and_files(tmp_path):
    r = simulate(
        DESIGN,
        LoadCase(),
        0.02,
        contact="paper",
        tension=TensionInput.ramp({"1-1": 5.0}, 0.01),
        start="equilibrium",
        friction=Friction(mu=0.3),
        method="Radau",
        dt_out=1e-3,
    )
    assert r.success and r.t.size == 21 and r.t[-1] == pytest.approx(0.02)
    assert r.tension_work_j[-1] > 1e-3 and r.friction_work_j[-1] > 0
    # the energy balance closes on the tension work: kinetic + potential - tension work + friction
    # work stays at its start (measured 1.1e-3 of the tension work: the paper's contact is not a
    # potential's, and Radau's rtol 1e-3)
    E = r.energy_j - r.energy_j[0] - r.tension_work_j + r.friction_work_j
    assert np.max(np.abs(E)) < 5e-3 * r.tension_work_j[-1]
    assert r.details["tension_input"]["kind"] == "ramp"
    npz = tmp_path / "r.npz"
    csvf = tmp_path / "r.csv"
    assert r.save(npz) == "npz" and r.save(csvf) == "csv"
    data = np.load(npz)
    assert np.allclose(data["q"], r.q) and np.allclose(data["tip_path_m"], r.tip_path_m)
    assert json.loads(str(data["summary_json"]))["success"] is True
    rows = np.loadtxt(csvf, delimiter=",", skiprows=1)
    assert rows.shape == (21, 1 + 4 * 8 + 24 + 6)
    assert np.allclose(rows[:, 0], r.t) and np.allclose(rows[:, 1:9], r.q[:, :, 0], rtol=1e-10, atol=1e-14)
    with pytest.raises(ValueError, match="npz or .csv"):
        r.save(tmp_path / "r.txt")


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ValueError, match="method"):
        simulate(DESIGN, LoadCase(), 0.01, contact="paper", method="Euler")
    with pytest.raises(ValueError, match="t_end_s"):
        simulate(DESIGN, LoadCase(), -1.0, method="Radau", contact="paper")
    with pytest.raises(ValueError, match="start"):
        simulate(DESIGN, LoadCase(), 0.01, method="Radau", contact="paper", start="bent")

"""Fixed-step Newmark / generalised-alpha integrator (vp_model.dynamics.integrators) and the fast planar RHS."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from vp_model import cached_model, solve_static
from vp_model.contact import Friction
from vp_model.design import prototype
from vp_model.dynamics.integrators import (
    GeneralizedAlpha,
    NewtonConvergenceError,
    alpha_parameters,
    integrate_fixed,
    period_error,
    step_for_period_error,
    trapezoidal_frequency,
)
from vp_model.dynamics.modes import linearise
from vp_model.dynamics.simulation import VPDynamics, simulate
from vp_model.loadcase import LoadCase
from vp_model.lumping import Lumping

DESIGN = prototype()
ROD11 = LoadCase(tensions_n={"1-1": 10.0})
ROD22 = LoadCase(tensions_n={"2-2": 10.0})


def _oscillator(omega):
    def f(t, y):
        return np.array([y[1], -(omega**2) * y[0]])

    def jac(t, y):
        return np.array([[0.0, 1.0], [-(omega**2), 0.0]])

    return f, jac


# --- the scheme on a linear oscillator -----------------------------------------------------------
def test_trapezoidal_linear_oscillator_frequency_and_energy_are_the_closed_forms():
    """q'' = -w^2 q: Omega = (2/h) arctan(w h/2) exactly, energy conserved to round-off."""
    w = 2 * np.pi * 7.0
    f, jac = _oscillator(w)
    h = 2e-3
    N = 700
    sol = solve_ivp(f, (0, N * h), [1.0, 0.0], method=GeneralizedAlpha, jac=jac, first_step=h)
    assert sol.success and sol.t.size == N + 1
    q, v = sol.y
    Om = trapezoidal_frequency(w, h)
    # the trapezoidal rule's exact discrete solution: amplitude kept, phase Omega t
    assert np.max(np.abs(q - np.cos(Om * sol.t))) < 1e-10
    E = 0.5 * v**2 + 0.5 * w**2 * q**2
    assert np.max(np.abs(E / E[0] - 1)) < 1e-11
    assert period_error(w, h) == pytest.approx(w / Om - 1) and period_error(w, h) == pytest.approx(
        (w * h) ** 2 / 12, rel=0.01
    )
    assert sol.nfev < 2.5 * N and sol.njev == 1 and sol.nlu == 1


def test_step_from_period_error_and_high_frequency_dissipation():
    w1 = 2 * np.pi * 8.8
    h = step_for_period_error(w1, 1e-3)
    assert period_error(w1, h) == pytest.approx(1e-3, rel=1e-6)
    # the solver picks that step from the lowest mode of a two-mode system
    ws = np.array([w1, 2 * np.pi * 900.0])

    def f(t, y):
        return np.concatenate([y[2:], -(ws**2) * y[:2]])

    def jac(t, y):
        J = np.zeros((4, 4))
        J[:2, 2:] = np.eye(2)
        J[2:, :2] = -np.diag(ws**2)
        return J

    sv = GeneralizedAlpha(f, 0.0, np.array([1.0, 1.0, 0, 0]), 1.0, jac=jac)
    assert sv.info["step_s"] == pytest.approx(1.0 / np.ceil(1.0 / h))
    assert sv.info["modes_hz"] == pytest.approx(ws / (2 * np.pi))
    assert sv.info["modes_aliased_hz"][1] < 0.25 * 900  # the 900 Hz mode is aliased, not resolved
    # rho_inf < 1 damps the unresolved mode, keeps the resolved one
    for rho in (1.0, 0.5):
        sol = solve_ivp(f, (0, 0.5), [1.0, 1.0, 0, 0], method=GeneralizedAlpha, jac=jac, rho_inf=rho)
        amp_hi = np.max(np.abs(sol.y[1, -20:]))
        amp_lo = np.max(np.abs(sol.y[0, -150:]))
        if rho == 1.0:
            assert amp_hi > 0.99 and amp_lo > 0.999
        else:
            assert amp_hi < 1e-3 and amp_lo > 0.99
    am, af, g, b = alpha_parameters(1.0)
    assert (am, af, g, b) == (0.5, 0.5, 0.5, 0.25)


def test_solver_rejects_a_first_order_system_and_bad_options():
    with pytest.raises(ValueError, match="second-order"):
        solve_ivp(lambda t, y: -y, (0, 1), [1.0, 2.0], method=GeneralizedAlpha, first_step=0.1)
    f, jac = _oscillator(1.0)
    with pytest.raises(ValueError, match="rho_inf"):
        solve_ivp(f, (0, 1), [1.0, 0.0], method=GeneralizedAlpha, jac=jac, rho_inf=1.5)


# --- (d) Newton failure is an error, never a silent answer -----------------------------------------
def test_newton_failure_raises_with_time_iterations_and_residual():
    """A force that blows up past t = 0.05 s: Newton cannot converge; halving does not help."""

    def f(t, y):
        a = -y[0] if t < 0.05 else np.nan
        return np.array([y[1], a])

    with pytest.raises(NewtonConvergenceError, match=r"t = 0\.05.*iterations.*residual") as exc:
        solve_ivp(f, (0, 0.1), [1.0, 0.0], method=GeneralizedAlpha, first_step=0.01, max_halvings=2)
    assert exc.value.t == pytest.approx(0.05, abs=0.01) and exc.value.iterations >= 1


def test_newton_failure_on_the_vp_model_names_iterations_and_residual():
    model = cached_model(DESIGN, 1, Lumping())
    sysd = VPDynamics(model, np.zeros(len(DESIGN.rod_names)), LoadCase().gravity_vector_m_s2, planar=True)
    with pytest.raises(NewtonConvergenceError, match="after 2 iterations") as exc:
        solve_ivp(
            sysd.rhs,
            (0, 0.01),
            np.zeros(16),
            method=GeneralizedAlpha,
            jac=sysd.jac,
            max_newton=2,
            newton_tol=1e-300,
            max_halvings=0,
            first_step=0.002,
        )
    assert exc.value.residual > 0 and exc.value.iterations == 2


def test_step_halving_recovers_and_is_counted():
    """Newton fails on the full step at the tension step with friction; halving recovers."""
    r = simulate(
        DESIGN,
        ROD11,
        0.05,
        contact="paper",
        method="newmark",
        start="equilibrium",
        friction=Friction(mu=0.22),
        energy=False,
    )
    info = r.details["integrator"]
    assert r.success and info["step_halvings"] >= 1
    assert r.steps > info["segments"][0]["steps"]


def test_inner_solve_failure_halves_the_step_and_the_answer_stays_exact():
    """A right-hand side whose inner solve (the coupled rods) raises ConvergenceError on the
    first two calls past t = 0.05 s: the attempt fails, the step is halved, the answer is the
    trapezoidal rule's on the refined steps (amplitude and energy kept)."""
    from vp_model.results import ConvergenceError

    w = 2 * np.pi * 3.0
    calls = {"n": 0}

    def f(t, y):
        if 0.05 < t < 0.07 and calls["n"] < 2:
            calls["n"] += 1
            raise ConvergenceError("inner solve failed (test)", 30, 1e-3)
        return np.array([y[1], -(w**2) * y[0]])

    def jac(t, y):
        return np.array([[0.0, 1.0], [-(w**2), 0.0]])

    monitor: list = []
    sol = solve_ivp(f, (0, 0.2), [1.0, 0.0], method=GeneralizedAlpha, jac=jac, first_step=0.01, monitor=monitor)
    sv = monitor[0]
    assert sol.success and calls["n"] == 2
    assert sv.inner_failures == 2 and sv.halvings >= 1 and "test" in sv.last_inner_failure
    E = 0.5 * sol.y[1] ** 2 + 0.5 * w**2 * sol.y[0] ** 2
    assert np.max(np.abs(E / E[0] - 1)) < 1e-10


def test_inner_solve_failure_that_persists_is_reported():
    from vp_model.results import ConvergenceError

    def f(t, y):
        if t > 0.05:
            raise ConvergenceError("coupled rods: quasi-static rod solve failed (test)", 30, 1e-3)
        return np.array([y[1], -y[0]])

    with pytest.raises(
        NewtonConvergenceError, match=r"inner solve failed [0-9]+ times, last: coupled rods: quasi-static rod solve"
    ):
        solve_ivp(
            f,
            (0, 0.1),
            [1.0, 0.0],
            method=GeneralizedAlpha,
            jac=lambda t, y: np.array([[0, 1.0], [-1.0, 0]]),
            first_step=0.01,
            max_halvings=2,
        )


# --- the VP model ----------------------------------------------------------------------------------
def test_solve_ivp_route_equals_the_fixed_step_driver():
    model = cached_model(DESIGN, 1, Lumping())
    sysd = VPDynamics(model, np.zeros(len(DESIGN.rod_names)), LoadCase().gravity_vector_m_s2, planar=True)
    t_eval = np.linspace(0, 0.1, 101)
    sol = solve_ivp(sysd.rhs, (0, 0.1), np.zeros(16), method=GeneralizedAlpha, jac=sysd.jac, dense_output=True)
    Y, sv, ts, ys = integrate_fixed(sysd.rhs, (0, 0.1), np.zeros(16), t_eval, jac=sysd.jac)
    assert np.array_equal(sol.t, ts) and np.array_equal(sol.y.T, ys)
    assert np.max(np.abs(sol.sol(t_eval).T - Y)) < 1e-12 * np.max(np.abs(Y))
    assert sol.nfev == sv.nfev and sol.njev == sv.njev


def test_zero_actuation_counts_step_from_f1_and_aliasing_report():
    """2.56 s from straight: the step follows mode 1 (period error 1e-3); count, don't time."""
    r = simulate(DESIGN, LoadCase(), 2.56, contact="paper", method="newmark", start="straight", energy=False)
    info = r.details["integrator"]
    f1 = info["modes_hz"][0]
    h = step_for_period_error(2 * np.pi * f1, 1e-3)
    assert r.success and r.steps == int(np.ceil(2.56 / h))
    assert info["period_error"][0] == pytest.approx(1e-3, rel=2e-3)  # measured 0.99931e-3 (the step rounded down)
    assert 8.0 < f1 < 9.5 and len(info["modes_hz"]) == 8 and info["modes_hz"][-1] > 800
    # the unresolved modes alias below the step's Nyquist frequency 1/(2 h)
    assert (
        np.all(info["modes_aliased_hz"] < 0.5 / info["step_s"])
        and info["modes_aliased_hz"][-1] < 0.3 * info["modes_hz"][-1]
    )
    print(
        f"\nnewmark: h = {info['step_s'] * 1e3:.4f} ms, steps {r.steps}, nfev {r.nfev}, njev {r.njev}, "
        f"nlu {r.nlu}; modes {np.round(info['modes_hz'], 2)} Hz aliased to {np.round(info['modes_aliased_hz'], 2)}"
    )
    assert r.nfev < 2.6 * r.steps and r.njev <= 3 and r.nlu <= 3
    tip = r.tip_x_stats()
    st = solve_static(DESIGN, LoadCase(), contact="paper")
    # twice the static sag and the higher modes on top (measured 2.066; RK45 over 0.25 s: 2.064)
    assert tip["peak_to_peak_m"] / abs(st.tip_position_m[0]) == pytest.approx(2.064, abs=0.01)


# --- (a) energy: O(h^2), no drift -------------------------------------------------------------------
def test_energy_error_without_friction_shrinks_like_h_squared():
    errs, hs = [], [2e-3, 1e-3, 5e-4]
    for h in hs:
        r = simulate(
            DESIGN, LoadCase(), 1.0, contact="paper", method="newmark", start="straight", first_step=h, dt_out=2e-3
        )
        assert r.success and r.steps == round(1.0 / h)
        E = r.energy_j
        errs.append(np.max(np.abs(E - E[0])) / np.max(r.kinetic_j))
        assert np.all(r.friction_work_j == 0) and np.all(r.tension_work_j == 0)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    print(f"\nrelative energy error over 1 s: h {hs} -> {[f'{e:.2e}' for e in errs]}; fitted order {order:.3f}")
    assert order == pytest.approx(2.0, abs=0.15)  # measured 2.056
    assert errs[0] < 1e-5  # measured 2.0e-6 of the peak kinetic energy at h = 2 ms


# --- (b) small-amplitude free response: period = linearised f1 within the stated period error ---------
def test_small_free_response_period_matches_linearised_f1_within_the_stated_error():
    lin = linearise(DESIGN, LoadCase(), planar=True)
    w2, phi = scipy.linalg.eigh(lin.K, lin.M)
    f1 = np.sqrt(w2[0]) / (2 * np.pi)
    q0 = lin.q_eq.copy()
    q0[:, 0] += 0.01 * phi[:, 0] / np.max(np.abs(phi[:, 0]))
    r = simulate(DESIGN, LoadCase(), 2.56, contact="paper", method="newmark", q0=q0, dt_out=1e-3, energy=False)
    info = r.details["integrator"]
    x = r.tip_path_m[:, 0] - r.tip_path_m[:, 0].mean()
    # upward zero crossings, linearly interpolated
    k = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = r.t[k] - x[k] * (r.t[k + 1] - r.t[k]) / (x[k + 1] - x[k])
    T = (tc[-1] - tc[0]) / (tc.size - 1)
    elong = T * f1 - 1
    pk = r.fft_peak()
    print(
        f"\nf1 {f1:.5f} Hz; measured period elongation {elong:.3e} (stated {info['period_error'][0]:.3e}); "
        f"FFT peak {pk.frequency_hz:.4f} +- {pk.uncertainty_hz:.4f} Hz, refined {pk.refined_hz:.4f}"
    )
    assert f1 == pytest.approx(info["modes_hz"][0], rel=1e-4)  # measured 1.2e-5 (about the sag vs its start)
    assert elong == pytest.approx(info["period_error"][0], abs=2e-7)  # measured 2e-8 apart
    assert abs(pk.frequency_hz - f1) <= pk.bin_hz


# --- (c) friction: settles where Radau settles --------------------------------------------------------
def test_friction_settles_at_the_same_state_as_radau():
    fr = Friction(mu=0.3, d_sat_m_s=0.005)
    st_mu = solve_static(DESIGN, ROD22, contact="paper", friction=fr)
    st_0 = solve_static(DESIGN, ROD22, contact="paper", friction=Friction(mu=0.0))
    q0 = st_mu.curvatures_per_m
    kw = dict(q0=q0, friction=fr, dt_out=1e-3)
    nm = simulate(DESIGN, ROD22, 1.0, contact="paper", method="newmark", **kw)
    rd = simulate(DESIGN, ROD22, 1.0, contact="paper", method="Radau", rtol=1e-4, energy=False, **kw)
    assert nm.success and rd.success
    z = DESIGN.disk_spacings_m.cumsum()
    d_rd = np.linalg.norm(nm.disk_positions_m[-1] - rd.disk_positions_m[-1], axis=1)
    d_st = np.linalg.norm(nm.disk_positions_m[-1] - st_0.disk_positions_m, axis=1)
    print(
        f"\nnewmark vs Radau settled, % of z: {np.round(100 * d_rd / z, 6)}; steps {nm.steps} vs {rd.steps}, "
        f"nfev {nm.nfev} vs {rd.nfev}"
    )
    assert np.all(100 * d_rd / z < 1e-3) and np.all(100 * d_st / z < 1e-3)
    assert nm.friction_work_j[-1] > 0
    # strongly damped (d_sat 5 mm/s): Radau's error control lengthens its steps as the motion dies
    # out, the fixed step does not; the work is comparable here
    assert nm.nfev < 2 * rd.nfev


# --- the fast planar right-hand side ---------------------------------------------------------------
@pytest.mark.parametrize(
    "load,fr",
    [
        (LoadCase(tensions_n={"1-1": 8.0, "2-2": 4.0}), Friction(mu=0.22)),
        (ROD22, Friction(mu=0.3, iterations=1)),
        (ROD11, Friction(mu=0.0)),
        (ROD11, Friction(mu=0.2, tol=1e-10)),  # tolerance mode: the general contact routine
    ],
)
def test_fast_planar_rhs_equals_the_general_chain(load, fr):
    model = cached_model(DESIGN, 1, Lumping())
    fast = VPDynamics(model, load.tension_vector(DESIGN), load.gravity_vector_m_s2, fr, planar=True)
    gen = VPDynamics(model, load.tension_vector(DESIGN), load.gravity_vector_m_s2, fr, planar=True, fast_planar=False)
    rng = np.random.default_rng(2)
    for _ in range(3):
        X = np.concatenate([rng.normal(size=8) * 0.5, rng.normal(size=8) * 0.2])
        a, b = fast.rhs(0.0, X), gen.rhs(0.0, X)
        assert np.max(np.abs(a - b)) < 1e-11 * np.max(np.abs(b))
        c = fast.rhs_batch(0.0, np.stack([X, X]))  # the batched path
        assert np.max(np.abs(c - b)) < 1e-11 * np.max(np.abs(b))


@pytest.mark.slow
def test_fig8_numbers_within_half_a_percent_of_a_tight_reference():
    """Mean and peak-to-peak of tip x over 2.56 s from straight vs DOP853 at rtol 1e-8."""
    nm = simulate(DESIGN, LoadCase(), 2.56, contact="paper", method="newmark", start="straight", energy=False)
    ref = simulate(
        DESIGN,
        LoadCase(),
        2.56,
        contact="paper",
        method="DOP853",
        rtol=1e-8,
        atol=1e-11,
        start="straight",
        energy=False,
    )
    a, b = nm.tip_x_stats(), ref.tip_x_stats()
    print(
        f"\nmean {a['mean_m'] * 1e3:.4f} vs {b['mean_m'] * 1e3:.4f} mm; p2p {a['peak_to_peak_m'] * 1e3:.4f} vs "
        f"{b['peak_to_peak_m'] * 1e3:.4f} mm"
    )
    assert a["mean_m"] == pytest.approx(b["mean_m"], rel=5e-3)
    assert a["peak_to_peak_m"] == pytest.approx(b["peak_to_peak_m"], rel=5e-3)

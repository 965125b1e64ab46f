"""Issue 24: the energy balance of the VP's dynamics under a tension step, and its flags.

E - E0 - W_tension + W_friction relative to the largest tension work: the coupled contact closes
it to the integrator's error (0.1 % at the default settings, second order in the step); the
paper's contact is not derived from a potential, so its imbalance is reported and warned
about; an unactuated run closes to 1e-6 J; nonsense integrator settings are refused before
any work.  Frictionless, rod 1-1 10 N (planar, the compiled kernels), 0.2 s records: the
balance's maximum is reached within the first 0.15 s at every step tried (at the default step
1.27 % at the step points over 0.3 s, 1.29 % over 2.56 s).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from vp_model.design import prototype
from vp_model.dynamics.energy import balance_relative
from vp_model.dynamics.simulation import simulate
from vp_model.loadcase import LoadCase
from vp_model.lumping import Lumping
from vp_model.results import InputError

DESIGN = prototype()
ROD11 = LoadCase(tensions_n={"1-1": 10.0})
T_END = 0.2


@pytest.fixture(scope="module")
def coupled_default():
    return simulate(DESIGN, ROD11, T_END)


def test_default_coupled_run_closes_to_a_tenth_of_a_percent(coupled_default):
    r = coupled_default
    assert r.success and r.details["contact"] == "coupled"
    W = float(np.max(np.abs(r.tension_work_j)))
    assert 0.02 < W < 0.05  # J: the rod is drawn in ~3 mm at 10 N
    assert r.energy_balance_reference == "tension work"
    assert r.energy_balance_relative <= 1e-3
    assert np.max(np.abs(r.energy_balance_j)) <= 1e-3 * W
    assert r.warnings == ()
    # the default step rule (1e-3 period error of mode 1, ~2 ms) is too coarse for the step:
    # the energy control refined it, and says so
    ctl = r.details["energy_control"]
    assert ctl["applied"] and len(ctl["runs"]) == 2
    pilot, final = ctl["runs"]
    # the pilot takes the rule's step (mode 1 of the default lumping: 1.90 ms) rounded down onto the
    # record, and misses the default energy_tol 1e-3 (measured 4.6e-3; 1.5e-2 with the paper's lumping)
    rule = r.details["integrator"]["rule_step_s"]
    assert 0.98 * rule < pilot["step_s"] <= rule and pilot["balance_relative_steps"] > 1e-3
    # judged on its step points, the pilot's output samples were not worth their energies
    assert pilot["balance_relative"] is None and final["balance_relative"] == r.energy_balance_relative
    assert final["step_s"] <= 0.5e-3 and r.details["integrator"]["step_factor"] < 1
    assert "energy balance" in r.details["integrator"]["step_rule"]
    # the summary carries the number
    s = json.loads(json.dumps(r.summary()))
    assert s["energy_balance_relative"] == pytest.approx(r.energy_balance_relative)
    assert s["energy_balance_reference"] == "tension work"


def test_coupled_elastic_energy_is_the_rods_own_not_the_lumped_one(coupled_default):
    """The paper's lumped elastic energy and concentric base sliding miss ~10 % of the tension
    work on the coupled run; the coupled rods' own close it."""
    from vp_model.dynamics.system import VPDynamics
    from vp_model.loads import elastic_energy
    from vp_model.model import cached_model

    r = coupled_default
    model = cached_model(DESIGN, 1, None)
    lumped = elastic_energy(model.frames, r.q)
    sysp = VPDynamics(model, np.zeros(model.frames.n_rods), LoadCase().gravity_vector_m_s2, None, planar=True)
    d = sysp.base_sliding_rates(sysp.free(r.q))  # Eq. (46) base sliding: linear in q
    W = (d - d[:1]) @ np.array([10.0 if rod.name == "1-1" else 0.0 for rod in DESIGN.rods])
    old = balance_relative(r.kinetic_j, lumped, r.gravity_j, r.friction_work_j, W)[0]
    assert old > 0.05 and old > 100 * r.energy_balance_relative


def test_balance_shrinks_at_the_integrators_order():
    """Fixed steps 1, 0.5, 0.25 ms (output samples on the steps), 0.15 s: the RMS balance over the
    record falls at the trapezoidal rule's second order (fitted 2.0; its maximum, which picks one
    peak of an oscillating error, at 1.9)."""
    hs = np.array([1e-3, 5e-4, 2.5e-4])
    # the paper's lumping, which the fitted orders were measured with: the RMS of an oscillating error
    # is noisy (local orders 2.09, 1.94 here; 2.44, 1.07 with the default lumping, fitted 1.76)
    runs = [simulate(DESIGN, ROD11, 0.15, first_step=h, lumping=Lumping.paper()) for h in hs]
    rms = np.array([np.sqrt(np.mean(r.energy_balance_j**2)) / np.max(np.abs(r.tension_work_j)) for r in runs])
    peak = np.array([r.energy_balance_relative for r in runs])
    order = np.polyfit(np.log(hs), np.log(rms), 1)[0]
    order_peak = np.polyfit(np.log(hs), np.log(peak), 1)[0]
    print(f"\nrod 1-1 10 N coupled: h {hs} s -> RMS {rms}, max {peak}; orders {order:.2f}, {order_peak:.2f}")
    assert np.all(np.diff(rms) < 0) and np.all(np.diff(peak) < 0)
    assert 1.8 < order < 2.3 and 1.6 < order_peak < 2.4
    assert peak[0] < 2e-3 and all(r.details["integrator"]["step_rule"] == "given (first_step)" for r in runs)


def test_paper_contact_imbalance_is_reported_and_warned():
    r = simulate(DESIGN, ROD11, T_END, contact="paper")
    assert r.success
    rel = r.energy_balance_relative
    assert 0.01 < rel < 0.2  # 2-6 %: part of it is the model's (not derived from a potential)
    ctl = r.details["energy_control"]
    assert not ctl["applied"] and "not derived from a potential" in ctl["reason"]
    assert len(ctl["runs"]) == 1  # refining does not close it: no refinement
    assert ctl["runs"][0]["balance_relative_steps"] > 0.01
    (w,) = r.warnings
    assert "not derived from a potential" in w and f"{100 * rel:.3g} %" in w
    assert r.summary()["warnings"] == [w]


def test_unactuated_run_still_closes_to_a_microjoule():
    r = simulate(DESIGN, LoadCase(), T_END)
    assert np.all(r.tension_work_j == 0) and np.all(r.friction_work_j == 0)
    assert np.max(np.abs(r.energy_balance_j)) <= 1e-6  # J
    assert r.energy_balance_reference == "kinetic energy" and np.max(r.kinetic_j) > 1e-5
    assert len(r.details["energy_control"]["runs"]) == 1 and r.warnings == ()


@pytest.mark.parametrize(
    "kw,field",
    [
        ({"period_tol": 10.0}, "period_tol"),
        ({"period_tol": 0.0}, "period_tol"),
        ({"period_tol": float("nan")}, "period_tol"),
        ({"rtol": 10.0}, "rtol"),
        ({"atol": -1.0}, "atol"),
        ({"atol": float("inf")}, "atol"),
        ({"atol": 1.0}, "atol"),
        ({"period_tol": 0.1}, "period_tol"),
        ({"rho_inf": 2.0}, "rho_inf"),
        ({"newton_tol": 0.5}, "newton_tol"),
        ({"energy_tol": 1.0}, "energy_tol"),
        ({"energy_tol": 0.0}, "energy_tol"),
        ({"first_step": -1e-3}, "first_step"),
        ({"first_step": float("inf")}, "first_step"),
        ({"max_step": 0.0}, "max_step"),
        ({"dt_out": 0.0}, "dt_out"),
        ({"dt_out": 1.0}, "dt_out"),
        ({"jac": "no"}, "jac"),
        ({"energy": "no"}, "energy"),
        ({"fast_planar": "yes"}, "fast_planar"),
        ({"method": "Euler"}, "method"),
        ({"start": "bent"}, "start"),
    ],
)
def test_nonsense_settings_are_refused_before_any_work(kw, field, monkeypatch):
    import vp_model.dynamics.simulation as sim

    def no_work(*a, **k):  # the design is never bound, no model is built
        raise AssertionError("work started before the settings were checked")

    monkeypatch.setattr(sim, "cached_model", no_work)
    t_end = kw.pop("t_end_s", 0.3)
    with pytest.raises(InputError) as exc:
        simulate(DESIGN, ROD11, t_end, **kw)
    assert exc.value.field == field and field in str(exc.value)


def test_period_tol_ten_is_refused_with_its_range():
    with pytest.raises(InputError, match=r"period_tol must be a number in \(0, 0.05\]"):
        simulate(DESIGN, ROD11, 2.56, period_tol=10)
    with pytest.raises(InputError, match="t_end_s"):
        simulate(DESIGN, ROD11, float("nan"))


def test_a_tension_jump_inside_the_record_is_booked_on_both_sides():
    """A step 3 N -> 10 N at 20.5 ms: the span before the jump is integrated with the tension
    before it up to its end, the grid carries the state twice at the jump (the tension before
    and after it), and the balance closes."""
    from vp_model.dynamics.energy import grid_tensions, output_grid
    from vp_model.tension_input import TensionInput

    tin = TensionInput.step({"1-1": 10.0}, t_start_s=0.0205, initial_n={"1-1": 3.0})
    b = tin.bind(DESIGN)
    j = [rod.name for rod in DESIGN.rods].index("1-1")
    t, X, T, rows = output_grid(np.array([0.0, 0.02, 0.021]), np.zeros((3, 2)), [(0.0205, np.ones(2))], b.fun)
    assert np.allclose(t, [0.0, 0.02, 0.0205, 0.0205, 0.021]) and list(rows) == [0, 1, 4]
    assert list(T[:, j]) == [3.0, 3.0, 3.0, 10.0, 10.0] and np.all(X[2:4] == 1.0)
    assert grid_tensions(b.fun, [0.0205], [True])[0, j] == 3.0
    r = simulate(DESIGN, LoadCase(), 0.1, tension=tin, first_step=2.5e-4)
    assert r.success and r.tension_work_j[-1] > 0.01
    # 5e-5; 1.9e-3 while the span before the jump took its last step with the tension after it
    # (T(t) is right-continuous: the span now sees T(b-) at its end b)
    assert r.energy_balance_relative < 3e-4 and r.warnings == ()


def test_friction_runs_report_the_balance_but_are_not_refined():
    from vp_model.contact import Friction

    r = simulate(DESIGN, ROD11, 0.05, friction=Friction(mu=0.22))
    ctl = r.details["energy_control"]
    assert not ctl["applied"] and "friction" in ctl["reason"] and len(ctl["runs"]) == 1
    assert r.friction_work_j[-1] > 0 and np.all(np.diff(r.friction_work_j) >= -1e-12)
    assert np.isfinite(r.energy_balance_relative)


def test_a_step_that_leaves_mode_1_unresolved_is_warned():
    r = simulate(DESIGN, LoadCase(), 0.5, first_step=0.05, contact="paper")
    assert r.success and r.details["integrator"]["steps_planned"] == 10
    assert any("period of the lowest mode" in w for w in r.warnings)


def test_a_refined_pilot_costs_its_step_points_energies_only(monkeypatch):
    """The energy control judges an actuated pilot on its step points; refined there, the pilot's
    output samples are never re-solved for energies: energies run on the pilot's step grid and
    the final run's samples, nothing else."""
    from vp_model.dynamics import simulation as S

    grids = []
    orig = S.energies

    def counted(system, model, t, *a, **k):
        grids.append(t.size)
        return orig(system, model, t, *a, **k)

    monkeypatch.setattr(S, "energies", counted)
    r = simulate(DESIGN, ROD11, 0.2)
    pilot, final = r.details["energy_control"]["runs"]
    assert pilot["balance_relative"] is None and pilot["balance_relative_steps"] > 1e-3
    assert grids == [pilot["steps"] + 1, r.t.size]  # the step points with the start; the samples
    assert final["balance_relative"] == r.energy_balance_relative <= 1e-3

"""The compiled RK45 and Radau loops (vp_model.kernels.ivp) are scipy's algorithms, compiled."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import RK45, Radau

import vp_model.backend
from vp_model import Friction, LoadCase, Lumping, TensionInput, VPOptions, cached_model, prototype, simulate
from vp_model.dynamics.simulation import RunSettings
from vp_model.dynamics.system import VPDynamics

NUMBA, WHY = vp_model.backend.numba_importable()
pytestmark = pytest.mark.skipif(not NUMBA, reason=WHY or "numba unavailable")
if NUMBA:
    import vp_model.kernels.ivp as KI

DESIGN = prototype()
#: the compiled kernels (what these tests are about), whatever VPFEA_BACKEND says, on the paper's
#: contact (the planar kernel's model)
NUMBA_OPTS = VPOptions(backend="numba", contact="paper")


def _system(tensions: dict, mu: float) -> VPDynamics:
    # the lumping the compared step counts of STEP_CASES were measured with (the paper's; under the
    # default tributary lumping the Radau 1-1 10 N run's round-off drifts past 1e-9 by its 100th step)
    model = cached_model(DESIGN, 1, Lumping.paper())
    tfun, _, _ = TensionInput.step(tensions).compile(DESIGN)
    return VPDynamics(model, tfun, LoadCase().gravity_vector_m_s2, Friction(mu=mu), planar=True, backend="numba")


def _scipy_steps(cls, system, X0, t_end, **kw):
    sol = cls(system.rhs, 0.0, X0, t_end, rtol=1e-3, atol=1e-6, **kw)
    ts, ys = [], []
    while sol.status == "running":
        sol.step()
        ts.append(sol.t)
        ys.append(sol.y.copy())
    return np.array(ts), np.array(ys), sol


def _compiled_steps(method, system, X0, t_end):
    ts = np.zeros(20000)
    settings = RunSettings(1e-3, 1e-6, np.inf, None, True, 1.0, 1e-3, 1e-8)
    sp = KI.run(method, system, (0.0, t_end), X0, np.array([t_end]), settings, t_steps=ts)
    assert sp.success, sp.message
    return ts[: sp.steps], sp


#: (method, tensions, mu, t_end, steps compared: None = all, and the counts too).  Round-off
#: (sums in loop order here, BLAS there; LU pivots by modulus here, by |Re| + |Im| in LAPACK)
#: is carried by the step controllers from step to step; with friction, sat(d-dot / d_sat)
#: amplifies it by mu f_n / d_sat, so those runs agree over their first steps only.  A wrong
#: coefficient or rule moves the step ends by percent at the first step.  How far the round-off
#: drifts depends on the processor: the Radau runs without tension reach 4e-10 (in a bare script)
#: to 1.3e-9 (under pytest) by their 40th step on an AMD EPYC with AVX2, below 1e-9 on the machine
#: the cases were first measured on; the step ends are compared to STEP_RTOL.
STEP_RTOL = 1e-8
STEP_CASES = [
    ("RK45", {}, 0.0, 0.1, None),
    ("RK45", {"1-1": 10.0}, 0.0, 0.1, None),
    ("RK45", {"1-1": 10.0}, 0.22, 0.1, 150),
    ("Radau", {}, 0.0, 0.005, None),
    ("Radau", {}, 0.0, 0.1, 40),
    ("Radau", {"1-1": 10.0}, 0.0, 0.1, 100),
    ("Radau", {"1-1": 10.0}, 0.22, 0.1, 20),
]


@pytest.mark.parametrize("method,tensions,mu,t_end,n_cmp", STEP_CASES)
def test_compiled_loop_takes_scipys_steps(method, tensions, mu, t_end, n_cmp):
    """The accepted step ends equal scipy's to STEP_RTOL (1e-8) relative; over a whole run, also
    the counts of function and Jacobian evaluations and LU factorisations, and the end state to 1e-9."""
    s = _system(tensions, mu)
    X0 = np.zeros(2 * s.n)
    cls, kw = (RK45, {}) if method == "RK45" else (Radau, {"jac": s.jac})
    ts_ref, ys_ref, sol = _scipy_steps(cls, s, X0, t_end, **kw)
    ts, sp = _compiled_steps(method, s, X0, t_end)
    if n_cmp is None:
        assert ts.size == ts_ref.size
        assert (sp.nfev, sp.njev, sp.nlu) == (sol.nfev, sol.njev, sol.nlu)
        assert np.max(np.abs(sp.X_end - ys_ref[-1])) <= 1e-9 * np.max(np.abs(ys_ref[-1]))
        n_cmp = ts.size
    assert min(ts.size, ts_ref.size) >= n_cmp
    assert np.max(np.abs(ts[:n_cmp] - ts_ref[:n_cmp]) / ts_ref[:n_cmp]) < STEP_RTOL


@pytest.mark.parametrize("method", ["RK45", "Radau"])
def test_simulate_uses_the_loop_and_matches_solve_ivp(method, monkeypatch):
    """Through simulate: the dense output at the samples equals solve_ivp's to the solver's own
    tolerance (rtol 1e-3 here, 1e-6 atol on curvatures), and the error against a tight run is
    no worse than solve_ivp's."""
    calls = []
    real = KI.run
    monkeypatch.setattr(KI, "run", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    load = LoadCase(tensions_n={"1-1": 10.0})
    kw = dict(method=method, rtol=1e-3, friction=Friction(mu=0.22), energy=False, dt_out=2e-3, options=NUMBA_OPTS)
    got = simulate(DESIGN, load, 0.2, **kw)
    assert calls == [method]
    with monkeypatch.context() as m:
        m.setattr(KI, "supported", lambda *a: False)
        ref = simulate(DESIGN, load, 0.2, **kw)
    tight = simulate(DESIGN, load, 0.2, **{**kw, "method": "DOP853", "rtol": 1e-9, "atol": 1e-12})
    scale = np.max(np.abs(tight.disk_positions_m[:, -1, 0]))
    e_got = np.max(np.abs(got.disk_positions_m[:, -1, 0] - tight.disk_positions_m[:, -1, 0])) / scale
    e_ref = np.max(np.abs(ref.disk_positions_m[:, -1, 0] - tight.disk_positions_m[:, -1, 0])) / scale
    assert got.success and got.t.size == ref.t.size
    assert e_got < 1e-2 and e_got <= 2 * e_ref + 1e-6
    assert abs(got.steps - ref.steps) <= 0.05 * ref.steps


def test_what_stays_with_solve_ivp(monkeypatch):
    """A ramp (tensions vary inside the span), Radau without the exact Jacobian, and other methods
    run in solve_ivp; the constant span after the ramp runs compiled."""
    spans = []
    real = KI.run
    monkeypatch.setattr(
        KI, "run", lambda m, sys_, span, *a, **k: spans.append((m, span)) or real(m, sys_, span, *a, **k)
    )
    load = LoadCase(tensions_n={"1-1": 10.0})
    r = simulate(
        DESIGN,
        load,
        0.06,
        method="RK45",
        tension=TensionInput.ramp({"1-1": 10.0}, 0.03),
        energy=False,
        options=NUMBA_OPTS,
    )
    assert r.success and [(m, round(a, 9)) for m, (a, b) in spans] == [("RK45", 0.03)]
    spans.clear()
    simulate(DESIGN, load, 0.02, method="Radau", jac=False, energy=False, options=NUMBA_OPTS)
    simulate(DESIGN, load, 0.02, method="DOP853", energy=False, options=NUMBA_OPTS)
    assert spans == []
    s = _system({"1-1": 10.0}, 0.0)
    settings = RunSettings(1e-3, 1e-6, np.inf, None, False, 1.0, 1e-3, 1e-8)
    assert KI.supported(s, (0.0, 1.0), settings, "RK45") and not KI.supported(s, (0.0, 1.0), settings, "Radau")

"""The monolithic Newmark step of the planar coupled contact (:mod:`vp_model.coupled.newmark`).

Against the nested path (``monolithic(False)``: the rods solved inside every right-hand side to
their 1e-9 tolerance): the same step grid, the disk positions within 1e-7 m.  The tolerance:
both paths converge each step's accelerations to newton_tol = 1e-8 of max|a| (~1e7 1/(m s^2)
after the tension step), i.e. to ~0.1 1/(m s^2), which moves a step's curvatures by about
beta h^2 x 0.1 ~ 1e-7 1/m and the tip (0.2 m of arc) by ~1e-8 m; the rods' own 1e-9 adds less.
Measured: 1.8e-8 m (tied) and 4e-9 m (free) over 0.05 s, 2e-9 / 1e-10 m with friction over
0.02 s.  The joint iteration matrix is checked against central
differences of the joint residual, the compiled Newton loop and step chunks against their numpy
twins, the energy balance without friction against the nested path's, and a forced
non-convergence raises :class:`NewtonConvergenceError`.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled import newmark as NM
from vp_model.coupled import newmark_steps as NS
from vp_model.dynamics.integrators import NewtonConvergenceError
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)
CASES = [("tied", 0.0), ("free", 0.0), ("tied", 0.22), ("free", 0.22)]


def _opts(holes, mu):
    return VPOptions(contact="coupled", holes=holes, backend="numba", friction=Friction(mu=mu))


def _run(holes, mu, t_end, mono=True, **kw):
    keep = NM.monolithic()
    NM.monolithic(mono)
    try:
        return simulate(DESIGN, LOAD, t_end, options=_opts(holes, mu), method="newmark", energy=False, **kw)
    finally:
        NM.monolithic(keep)


@pytest.mark.parametrize("holes,mu", CASES)
def test_agrees_with_the_nested_path_on_the_same_grid(holes, mu):
    t_end = 0.05 if mu == 0 else 0.02
    m, n = _run(holes, mu, t_end), _run(holes, mu, t_end, mono=False)
    im, i_n = m.details["integrator"], n.details["integrator"]
    assert im["coupled_step"] == "monolithic" and i_n["coupled_step"] == "nested"
    assert im["step_s"] == i_n["step_s"] and im["steps_planned"] == i_n["steps_planned"]
    assert im["step_halvings"] == i_n["step_halvings"] and m.steps == n.steps
    np.testing.assert_array_equal(m.t, n.t)
    err = float(np.max(np.abs(m.disk_positions_m - n.disk_positions_m)))
    assert err < 1e-7, err
    assert float(np.max(np.abs(m.disk_positions_m[-1] - m.disk_positions_m[0]))) > 1e-4  # it moved


def _solver(holes, mu, **options):
    """A monolithic solver on the coupled system at rest, 10 N on rod 1-1."""
    from vp_model.coupled.dynamics import coupled_dynamics
    from vp_model.model import cached_model

    o = _opts(holes, mu)
    model = cached_model(DESIGN, o.subsegments, o.lumping)
    T = np.array([10.0 if r.name == "1-1" else 0.0 for r in DESIGN.rods])
    sysd = coupled_dynamics(DESIGN, o, model, T, LOAD.gravity_vector_m_s2, True)
    assert NM.applies(sysd)
    make = NM.solver_for(sysd)
    opts = {**sysd.newmark_options, **options}
    opts.pop("solver_class")
    return make(sysd.rhs, 0.0, np.zeros(2 * sysd.n), 0.05, jac=sysd.jac, **opts), sysd


@pytest.mark.parametrize("holes,mu", [("tied", 0.0), ("free", 0.22)])
def test_joint_matrix_is_the_residuals_derivative(holes, mu):
    sv, _ = _solver(holes, mu)
    NS.STEP_LOOP[0] = False
    try:
        for _ in range(3):  # a few steps in: the rods loaded, the core moving
            sv.step()
    finally:
        NS.STEP_LOOP[0] = True
    nk, h = sv._nk, sv.h
    c = (1 - sv.af) / (1 - sv.am)
    kq, kv = c * sv.beta * h * h, c * sv.gamma * h
    q_base, v_base = sv.y[:nk] + h * sv.y[nk:], sv.y[nk:].copy()
    tb = sv._tb(sv.t + h)
    a0, X0 = sv.a.copy(), sv.X.copy()

    def F(z):
        X = X0.copy()
        X[nk:] = z[nk:]
        return sv._residual(z[:nk].copy(), X, q_base, v_base, kq, kv, tb).copy()

    z0 = np.concatenate([a0, X0[nk:]])
    acc = a0 - F(z0)[:nk]  # the acceleration at the point (the dM/dq a term)
    X0[:nk] = q_base + kq * a0
    sv.X = X0
    sv._refresh(sv.t, np.concatenate([X0[:nk], v_base + kv * a0]), acc)
    G = sv.iteration_matrix(h)
    Jfd = np.empty_like(G)
    for k in range(z0.size):
        e = 1e-6 * np.max(np.abs(a0)) if k < nk else 1e-7 * max(abs(z0[k]), 1.0)  # (a on its own scale)
        zp, zm = z0.copy(), z0.copy()
        zp[k] += e
        zm[k] -= e
        Jfd[:, k] = (F(zp) - F(zm)) / (2 * e)
    for rows in (slice(0, nk), slice(nk, None)):
        for cols in (slice(0, nk), slice(nk, None)):
            scale = np.max(np.abs(Jfd[rows, cols])) + 1e-30
            assert np.max(np.abs(G[rows, cols] - Jfd[rows, cols])) <= 1e-4 * scale
    # the block-arrow solve is the matrix's inverse, to round-off of each row's products (the core
    # rows' entries reach ~1e8 against the rods' unknowns)
    r = np.random.default_rng(0).standard_normal(G.shape[0])
    sv._factor(h)
    d = sv._solve(r)
    assert np.all(np.abs(G @ d - r) <= 1e-9 * (np.abs(G) @ np.abs(d) + np.abs(r)))


@pytest.mark.parametrize("holes,mu", [("tied", 0.0), ("free", 0.22)])
def test_compiled_chunks_the_default_match_the_python_loop(holes, mu):
    """The default (regular steps in compiled chunks, loaded from the cache ``vpfea warmup``
    fills) takes the Python loop's steps, iterations and states."""
    assert NM.compiled() is True and NM.ATTEMPTS_COMPILED[0] is False  # the defaults
    chunks = _run(holes, mu, 0.03)
    NM.compiled(False)
    try:
        loop = _run(holes, mu, 0.03)
    finally:
        NM.compiled(True)
    assert chunks.steps == loop.steps
    np.testing.assert_allclose(chunks.q, loop.q, rtol=0, atol=1e-9)
    i, j = chunks.details["integrator"], loop.details["integrator"]
    assert i["step_halvings"] == j["step_halvings"] and i["jacobian_refreshes"] == j["jacobian_refreshes"]
    extra = i["newton_iterations"] - j["newton_iterations"]
    if mu == 0:  # no failed attempt: the same iterations
        assert extra == 0
    else:  # a chunk's failed attempt is counted, then retried by the Python step (at most one per refresh)
        max_newton = inspect.signature(NM.GeneralizedAlpha.__init__).parameters["max_newton"].default
        assert 0 <= extra <= i["jacobian_refreshes"] * max_newton


@pytest.mark.slow  # the compiled attempts: ~14 s more cold compilation (CPU, loaded machine)
@pytest.mark.parametrize("holes,mu", [("tied", 0.0), ("free", 0.22)])
def test_compiled_loop_and_chunks_match_their_numpy_twins(holes, mu):
    runs = []
    keep = NM.compiled(), NM.ATTEMPTS_COMPILED[0]
    for chunks, attempts in ((True, True), (True, False), (False, False)):
        NM.compiled(chunks, attempts)
        try:
            runs.append(_run(holes, mu, 0.03))
        finally:
            NM.compiled(*keep)
    base = runs[-1]  # the numpy twin in the Python loop
    for r in runs[:-1]:
        np.testing.assert_allclose(r.q, base.q, rtol=0, atol=1e-9)
        assert r.steps == base.steps
    # the compiled attempts take the twin's iterations (the chunks may count a failed attempt
    # twice: the Python step retries it with the refreshed Jacobian)
    NM.compiled(False, True)  # attempts compiled, no chunks: the same steps one by one
    try:
        one = _run(holes, mu, 0.03)
    finally:
        NM.compiled(*keep)
    assert one.details["integrator"]["newton_iterations"] == base.details["integrator"]["newton_iterations"]
    np.testing.assert_allclose(one.q, base.q, rtol=0, atol=1e-11)


def test_energy_balance_closes_as_the_nested_paths():
    """Frictionless, fixed 0.5 ms steps over 0.1 s: the trapezoidal rule's balance (the coupled
    contact conserves energy) is the nested path's to 1e-6 of the tension work, and below the
    2e-3 that tests/test_rel24_energy.py holds the 1 ms step to."""
    out = []
    for mono in (True, False):
        keep = NM.monolithic()
        NM.monolithic(mono)
        try:
            out.append(simulate(DESIGN, LOAD, 0.1, options=_opts("free", 0.0), first_step=5e-4))
        finally:
            NM.monolithic(keep)
    m, n = out
    assert m.details["integrator"]["coupled_step"] == "monolithic"
    assert m.energy_balance_reference == "tension work"
    assert m.energy_balance_relative < 2e-3
    W = float(np.max(np.abs(n.tension_work_j)))
    assert np.max(np.abs(m.energy_balance_j - n.energy_balance_j)) < 1e-6 * W


def test_switch_and_where_it_applies():
    assert NM.monolithic() is True
    try:
        NM.monolithic(False)
        assert _run("free", 0.0, 0.004, mono=False).details["integrator"]["coupled_step"] == "nested"
    finally:
        NM.monolithic(True)
    from vp_model.coupled.dynamics import coupled_dynamics
    from vp_model.model import cached_model

    o = VPOptions(contact="coupled", holes="free", backend="numpy")
    model = cached_model(DESIGN, o.subsegments, o.lumping)
    sysd = coupled_dynamics(DESIGN, o, model, np.zeros(model.frames.n_rods), LOAD.gravity_vector_m_s2, True)
    assert not NM.applies(sysd)  # no compiled residual: the nested path


def test_forced_non_convergence_raises_with_iterations_and_residual():
    sv, _ = _solver("free", 0.0, newton_tol=1e-30, max_halvings=0, max_newton=3)
    with pytest.raises(NewtonConvergenceError) as info:
        for _ in range(5):
            sv.step()
    msg = str(info.value)
    assert "did not converge" in msg and "iterations" in msg and "residual" in msg
    assert info.value.iterations >= 1 and np.isfinite(info.value.residual)

"""The monolithic Newmark step of the spatial coupled contact (:mod:`vp_model.coupled.newmark_spatial`).

The core's own spatial terms (:mod:`vp_model.kernels.coupled_core_spatial`) against their numpy
twin (the general chain of :class:`~vp_model.dynamics.system.VPDynamics` with zero tensions, less
the lumped rods) at round-off, with and without the twist, and their derivatives against the
twin's complex step; the joint iteration matrix against central differences of the joint
residual; the run against the nested path (``spatial(False)``: the rods solved inside every
right-hand side) on the same step grid; the energy balance (frictionless) against the nested
path's; an in-plane load on the spatial system against the planar monolithic step.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled import newmark_spatial as NS
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"2-1": 10.0}, gravity_m_s2=9.81)


def _opts(holes, mu, **kw):
    return VPOptions(contact="coupled", holes=holes, backend="numba", friction=Friction(mu=mu), **kw)


def _run(holes, mu, t_end, mono=True, load=LOAD, **kw):
    keep = NS.spatial(), NS._FRICTION[0]
    NS.spatial(mono, friction=mono)
    try:
        return simulate(DESIGN, load, t_end, options=_opts(holes, mu), method="newmark", energy=False, **kw)
    finally:
        NS.spatial(*keep)


def _system(holes, mu, torsion=None, tension=10.0):
    from vp_model.coupled.dynamics import coupled_dynamics
    from vp_model.model import cached_model

    o = _opts(holes, mu, torsion=torsion)
    model = cached_model(DESIGN, o.subsegments, o.lumping)
    T = np.array([tension if r.name == "2-1" else 0.0 for r in DESIGN.rods])
    return coupled_dynamics(DESIGN, o, model, T, LOAD.gravity_vector_m_s2, False)


@pytest.mark.parametrize("torsion", [None, False])
def test_core_terms_are_the_general_chains(torsion):
    from vp_model.dynamics.system import VPDynamics
    from vp_model.kernels.coupled_core_spatial import SpatialCoreTerms

    sysd = _system("free", 0.0, torsion)
    n = sysd.n
    assert n == (24 if torsion is None else 16)
    rng = np.random.default_rng(3)
    x, xd, acc = 2.0 * rng.normal(size=n), 3.0 * rng.normal(size=n), 1e3 * rng.normal(size=n)
    g = np.array([2.0, -3.0, -9.81])  # every component of gravity
    ct = SpatialCoreTerms(sysd.frames, g, sysd.rods.sysm.core_stiff_q[:, : sysd.nq])
    sysd.gravity, sysd.Fg = g, sysd.m[:, None] * g[None, :]

    def twin(x, xd):
        M, V = VPDynamics._terms_general(sysd, x, xd, 0.0, True)
        return M, V + sysd.lumped_rods_removed(x)

    M0, V0 = twin(x, xd)
    M, V = ct.terms(x, xd)
    assert np.max(np.abs(M - M0)) <= 1e-13 * np.max(np.abs(M0))
    assert np.max(np.abs(V - V0)) <= 1e-13 * np.max(np.abs(V0))
    # the iteration matrix's pieces against the twin's complex step (exact derivatives)
    h, E = 1e-30, np.eye(n)
    Mq, Vq = twin(x[None, :] + 1j * h * E, np.broadcast_to(xd, (n, n)))
    _, Vv = twin(np.broadcast_to(x, (n, n)).astype(complex), xd[None, :] + 1j * h * E)
    dVq, dVv = (np.imag(Vq) / h).T, (np.imag(Vv) / h).T
    dMa = np.stack([np.imag(Mq[k]) / h @ acc for k in range(n)], -1)
    Mj, Vj, dV, dMa_k = ct.jacobian(x, xd, acc)
    assert np.max(np.abs(Mj - M0)) <= 1e-13 * np.max(np.abs(M0)) and np.array_equal(Vj, V)
    assert np.max(np.abs(dV[:, :n] - dVq)) <= 1e-7 * np.max(np.abs(dVq))
    assert np.max(np.abs(dV[:, n:] - dVv)) <= 1e-9 * np.max(np.abs(dVv))  # exact for the quadratic
    assert np.max(np.abs(dMa_k - dMa)) <= 1e-7 * np.max(np.abs(dMa))


def _solver(holes, mu, steps=3):
    sysd = _system(holes, mu)
    assert NS.applies(sysd) == (mu == 0)  # friction: behind spatial(friction=True)
    keep = NS._FRICTION[0]
    NS.spatial(friction=True)
    try:
        opts = dict(sysd.newmark_options)
    finally:
        NS.spatial(friction=keep)
    make = opts.pop("solver_class")
    sv = make(sysd.rhs, 0.0, np.zeros(2 * sysd.n), 0.05, jac=sysd.jac, **opts)
    assert isinstance(sv, NS.SpatialMonolithicNewmark) and sv.info["coupled_step"] == "monolithic"
    for _ in range(steps):  # a few steps in: the rods loaded, the core moving
        sv.step()
    return sv


@pytest.mark.parametrize("holes,mu", [("free", 0.0), ("tied", 0.22)])
def test_joint_matrix_is_the_residuals_derivative(holes, mu):
    sv = _solver(holes, mu)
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
        e = 1e-6 * np.max(np.abs(a0)) if k < nk else 1e-7 * max(abs(z0[k]), 1.0)
        zp, zm = z0.copy(), z0.copy()
        zp[k] += e
        zm[k] -= e
        Jfd[:, k] = (F(zp) - F(zm)) / (2 * e)
    for rows in (slice(0, nk), slice(nk, None)):
        for cols in (slice(0, nk), slice(nk, None)):
            scale = np.max(np.abs(Jfd[rows, cols])) + 1e-30
            err = np.max(np.abs(G[rows, cols] - Jfd[rows, cols]))
            # (the rods' tangents in d|f_n|/dy by forward differences: 1e-7 relative steps)
            assert err <= 1e-5 * scale, (rows, cols, err / scale)
    r = np.random.default_rng(0).standard_normal(G.shape[0])
    sv._factor(h)
    d = sv._solve(r)  # compiled (arrow_apply), held to its numpy twin and to the matrix
    from vp_model.coupled.newmark import MonolithicNewmark

    d0 = MonolithicNewmark._solve(sv, r)
    assert np.max(np.abs(d - d0)) <= 1e-12 * np.max(np.abs(d0))
    assert np.all(np.abs(G @ d - r) <= 1e-9 * (np.abs(G) @ np.abs(d) + np.abs(r)))


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_agrees_with_the_nested_path_on_the_same_grid(holes):
    t_end = 0.03
    m, n = _run(holes, 0.0, t_end), _run(holes, 0.0, t_end, mono=False)
    im, i_n = m.details["integrator"], n.details["integrator"]
    assert im["coupled_step"] == "monolithic" and i_n["coupled_step"] == "nested"
    assert im["step_s"] == i_n["step_s"] and im["step_halvings"] == i_n["step_halvings"] == 0
    np.testing.assert_array_equal(m.t, n.t)
    err = float(np.max(np.abs(m.tip_path_m - n.tip_path_m)))
    # both paths converge each step to newton_tol = 1e-8 of max|a|: the nested path's own answer
    # moves by 1.35e-7 m (free) / 1.2e-7 m (tied) between newton_tol 1e-8 and 2e-9, the
    # monolithic's by 6e-9 / 7e-9; measured here 1.4e-7 / 6e-8 m (at 2e-9: 1.3e-8 / 5.8e-8)
    assert err < 3e-7, err
    moved = m.tip_path_m - m.tip_path_m[0]
    assert float(np.max(np.abs(moved[:, 1]))) > 1e-3  # out of the plane


def test_energy_balance_closes_as_the_nested_paths():
    """Frictionless, fixed 1 ms steps over 0.04 s: the trapezoidal rule's balance (the coupled
    contact conserves energy) is the nested path's to 1e-6 of the tension work (measured 7.7e-8:
    6.8e-9 J of 0.089 J; both 2.6e-3 relative)."""
    out = []
    for mono in (True, False):
        keep = NS.spatial()
        NS.spatial(mono)
        try:
            out.append(simulate(DESIGN, LOAD, 0.04, options=_opts("free", 0.0), first_step=1e-3))
        finally:
            NS.spatial(keep)
    m, n = out
    assert m.details["integrator"]["coupled_step"] == "monolithic"
    assert n.details["integrator"]["coupled_step"] == "nested"
    assert m.energy_balance_reference == "tension work"
    W = float(np.max(np.abs(n.tension_work_j)))
    assert np.max(np.abs(m.energy_balance_j - n.energy_balance_j)) < 1e-6 * W
    assert m.energy_balance_relative < 5e-3


def test_in_plane_load_gives_the_planar_answer():
    """Rod 1-1 (in the x-z plane) on the spatial system: the planar monolithic step's tip, and
    no motion out of the plane (the same fixed step; measured 7.4e-9 m apart, |y| 2e-17 m)."""
    load = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)
    kw = dict(first_step=1.5e-3, energy=False, method="newmark")
    sp = simulate(DESIGN, load, 0.03, options=_opts("free", 0.0, planar=False), **kw)
    pl = simulate(DESIGN, load, 0.03, options=_opts("free", 0.0), **kw)
    assert not sp.planar and pl.planar
    assert sp.details["integrator"]["coupled_step"] == pl.details["integrator"]["coupled_step"] == "monolithic"
    np.testing.assert_array_equal(sp.t, pl.t)
    assert float(np.max(np.abs(sp.tip_path_m[:, 1]))) < 1e-12
    err = float(np.max(np.abs(sp.tip_path_m - pl.tip_path_m)))
    assert err < 1e-7, err
    assert float(np.max(np.abs(pl.tip_path_m - pl.tip_path_m[0]))) > 1e-3


def test_switch_and_where_it_applies():
    assert NS.spatial() is True and NS._FRICTION[0] is False  # the defaults
    assert not NS.applies(_system("free", 0.22))  # friction: the nested path unless spatial(friction=True)
    assert _run("free", 0.0, 0.004, mono=False).details["integrator"]["coupled_step"] == "nested"
    from vp_model.coupled.dynamics import coupled_dynamics
    from vp_model.model import cached_model

    o = VPOptions(contact="coupled", holes="free", backend="numpy")
    model = cached_model(DESIGN, o.subsegments, o.lumping)
    T = np.zeros(model.frames.n_rods)
    assert not NS.applies(coupled_dynamics(DESIGN, o, model, T, LOAD.gravity_vector_m_s2, False))  # numpy
    o = _opts("free", 0.0)
    planar = coupled_dynamics(DESIGN, o, model, T, LOAD.gravity_vector_m_s2, True)
    assert not NS.applies(planar)  # the planar monolithic step serves it (vp_model.coupled.newmark)


@pytest.mark.slow  # friction: the nested path takes ~5 s CPU here, ~40 s per 0.1 s at the rule's step
@pytest.mark.parametrize("holes", ["free", "tied"])
def test_agrees_with_the_nested_path_with_friction(holes):
    """mu 0.22 (behind ``spatial(friction=True)``): at the rule's step the two paths halve different
    steps in friction's saturation band (they leave the common grid), so a fixed 60 us step over
    6 ms, where they halve 0-1 and 2-4 steps: the tips 3.0e-7 m (tied) and 3.4e-7 m (free) apart
    (measured)."""
    m = _run(holes, 0.22, 0.006, first_step=6e-5)
    n = _run(holes, 0.22, 0.006, mono=False, first_step=6e-5)
    assert m.details["integrator"]["coupled_step"] == "monolithic"
    assert n.details["integrator"]["coupled_step"] == "nested"
    err = float(np.max(np.abs(m.tip_path_m - n.tip_path_m)))
    assert err < 1e-6, err
    assert float(np.max(np.abs(m.tip_path_m - m.tip_path_m[0]))) > 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("holes", ["free", "tied"])
def test_agrees_with_the_nested_path_over_a_longer_run(holes):
    """0.3 s on the same grid (no halvings): measured 2.2e-7 m (free) and 1.2e-6 m (tied)."""
    m, n = _run(holes, 0.0, 0.3), _run(holes, 0.0, 0.3, mono=False)
    im, i_n = m.details["integrator"], n.details["integrator"]
    assert im["step_s"] == i_n["step_s"] and im["step_halvings"] == i_n["step_halvings"] == 0
    err = float(np.max(np.abs(m.tip_path_m - n.tip_path_m)))
    assert err < 3e-6, err

"""The spatial monolithic step's compiled iteration (:mod:`vp_model.kernels.coupled_newmark_spatial`).

The real (float64) lane of the spatial residual against the complex lane of
:func:`vp_model.kernels.coupled_spatial.spatial_kernel` (its real part: the same stages, the same
operations; with curvatures large enough for the twist series' closed forms), the real closed
forms against the complex ones and the numpy twin; the compiled block-arrow solve against its
numpy twin :meth:`MonolithicNewmark._solve`; one compiled attempt against the Python iteration
(:meth:`MonolithicNewmark._newton_python`); the rods' leading-block factors against the general
ones; and whole runs (compiled chunks, the compiled iteration per attempt) against the previous
path (``compiled_loop(False)``) on the same step grid.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled import coupled_system
from vp_model.coupled import newmark_spatial as NS
from vp_model.twist_kinematics import twist_series

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"2-1": 10.0}, gravity_m_s2=9.81)


@pytest.mark.parametrize("w", [0.0, 0.05, 0.0999, 0.1, 0.7, 4.0, 30.0])
def test_real_twist_series_is_the_complex_ones_real_part(w):
    from vp_model.kernels import twist_arc as ta

    got = np.array(ta.twist_series(float(w), ta.SERIES, ta.SERIES_LIMIT))
    ref = np.array(ta.twist_series(complex(w), ta.SERIES, ta.SERIES_LIMIT))
    assert got.dtype == np.float64
    assert np.array_equal(got, ref.real)  # the same operations on zero imaginary parts
    assert np.max(np.abs(got - np.array(twist_series(w)))) <= 1e-14 * np.max(np.abs(got))


@pytest.mark.parametrize("holes,torsion,curv", [("free", None, 0.5), ("tied", None, 40.0), ("free", False, 40.0)])
def test_real_residual_is_the_complex_lanes_real_part(holes, torsion, curv):
    from vp_model.kernels.coupled_newmark_spatial import residual_real, residual_work
    from vp_model.kernels.coupled_spatial import spatial_kernel

    s = coupled_system(DESIGN, VPOptions(backend="numba", contact="coupled", holes=holes, torsion=torsion), False)
    k = s.kernel()
    rng = np.random.default_rng(5)
    x = rng.normal(size=s.n)
    x[s.curv_idx[s.curv_idx >= 0]] *= curv  # (curv 40: arcs past the series' limit)
    ell = s.len_idx[s.len_idx >= 0]
    x[ell] = 0.03 + 0.01 * rng.random(ell.size)
    rho2 = (x[s.curv_idx[..., 0]] ** 2 + x[s.curv_idx[..., 1]] ** 2) * (x[s.len_idx[:, s.arc_span]] / s.m) ** 2
    assert (np.max(rho2[s.curv_idx[..., 0] >= 0]) > 0.1) == (curv > 1)  # the closed forms' branch
    T, g = 30 * rng.random(s.R), np.array([-1.0, 2.0, -9.81])
    Z = x.astype(complex)[None, :]
    out = np.zeros_like(Z)
    spatial_kernel(0, Z, out, k._J0, *k.lanes, k.n_primal, T, g, k._nophi, False, *k.args, *k._rec)
    o = np.full(s.n, np.nan)
    A = s.curv_idx.shape[1]
    residual_real(x, o, T, g, k._nophi, False, *k.args, *residual_work(s.S, s.R, A))
    # every row written, the same bits (the complex lane is held to the numpy residual by
    # tests/test_coupled_spatial_kernel.py)
    assert np.array_equal(o, out[0].real)


def _opts(holes):
    return VPOptions(contact="coupled", holes=holes, backend="numba")


def _solver(holes, steps=4):
    from vp_model.coupled.dynamics import coupled_dynamics
    from vp_model.model import cached_model

    o = _opts(holes)
    model = cached_model(DESIGN, o.subsegments, o.lumping)
    T = np.array([10.0 if r.name == "2-1" else 0.0 for r in DESIGN.rods])
    sysd = coupled_dynamics(DESIGN, o, model, T, LOAD.gravity_vector_m_s2, False)
    opts = dict(sysd.newmark_options)
    make = opts.pop("solver_class")
    sv = make(sysd.rhs, 0.0, np.zeros(2 * sysd.n), 0.05, jac=sysd.jac, **opts)
    assert isinstance(sv, NS.SpatialMonolithicNewmark) and sv._chunks
    for _ in range(steps):
        sv.step()
    return sv


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_compiled_attempt_is_the_python_iteration(holes):
    from vp_model.coupled.newmark import MonolithicNewmark

    sv = _solver(holes)
    nk, h = sv._nk, sv.h
    c = (1 - sv.af) / (1 - sv.am)
    kq, kv = c * sv.beta * h * h, c * sv.gamma * h
    q_base, v_base = sv.y[:nk] + h * sv.y[nk:], sv.y[nk:].copy()
    tb = sv._tb(sv.t + h)
    sv._factor(h)
    # the block-arrow solve against its numpy twin
    r = np.random.default_rng(0).standard_normal(sv._n)
    d0 = MonolithicNewmark._solve(sv, r)
    from vp_model.kernels.coupled_newmark_spatial import arrow_solve

    d = np.empty_like(r)
    arrow_solve(*sv._lu, r, d, np.empty(sv._lu[4].shape), np.empty(nk))
    assert np.max(np.abs(d - d0)) <= 1e-12 * np.max(np.abs(d0))
    # one attempt: the compiled iteration and the Python one (the attempts off the chunks' grid
    # take the Python iteration: the compiled one serves the steps when the chunks are off)
    sv._chunks = False
    out = []
    for on in (True, False):
        a, X = sv.a.copy(), sv.X.copy()
        keep = NS.compiled_loop()
        NS.compiled_loop(on)
        try:
            res = sv._newton_joint(a, X, q_base, v_base, kq, kv, tb)
        finally:
            NS.compiled_loop(keep)
        out.append((res, a, X))
    (r1, a1, X1), (r0, a0, X0) = out
    assert r1[0] and r0[0] and r1[1] == r0[1] > 2  # converged, the same iterations
    assert np.max(np.abs(a1 - a0)) <= 1e-11 * np.max(np.abs(a0))
    assert np.max(np.abs(X1 - X0)) <= 1e-11 * np.max(np.abs(X0))


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_rod_blocks_are_the_general_factors(holes):
    from vp_model.coupled.newmark import MonolithicNewmark

    sv = _solver(holes, steps=2)
    sv._blocks = None
    MonolithicNewmark._factor(sv, sv.h)
    ref = sv._lu
    sv._blocks = None
    sv._factor(sv.h)  # the compiled path's: each rod's leading block
    for got, want in zip(sv._lu[:4], ref[:4]):
        assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))
    assert np.array_equal(sv._lu[4], ref[4]) and np.array_equal(sv._lu[5], ref[5])


def _run(holes, t_end, on, chunks=True):
    keep = NS.compiled_loop(), NS._CHUNKS[0]
    NS.compiled_loop(on, chunks=chunks)
    try:
        return simulate(DESIGN, LOAD, t_end, options=_opts(holes), method="newmark", energy=False)
    finally:
        NS.compiled_loop(keep[0], chunks=keep[1])


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_compiled_runs_are_the_previous_paths(holes):
    """0.03 s on the same grid: compiled chunks, the compiled iteration per attempt and the Python
    iteration, the same iterations and refreshes (measured here 8.4e-16 m (free) and 6.8e-16 m
    (tied) apart; over 2.56 s 7e-13 / 6e-12 m: round-off)."""
    old = _run(holes, 0.03, False)
    loop = _run(holes, 0.03, True, chunks=False)
    new = _run(holes, 0.03, True)
    assert new.details["integrator"]["coupled_step"] == "monolithic"
    for r in (loop, new):
        np.testing.assert_array_equal(r.t, old.t)
        assert r.details["integrator"]["newton_iterations"] == old.details["integrator"]["newton_iterations"]
        assert r.details["integrator"]["jacobian_refreshes"] == old.details["integrator"]["jacobian_refreshes"]
        err = float(np.max(np.abs(r.tip_path_m - old.tip_path_m)))
        assert err < 1e-10, err
    assert float(np.max(np.abs(new.tip_path_m[:, 1] - new.tip_path_m[0, 1]))) > 1e-4  # out of the plane

"""The compiled spatial residual algebra of the rods reference (:mod:`fea_reference.rods.spatial_algebra`)
held to its numpy twin (``SpatialShooting.__call__`` on the same lanes and flow), the fixed-order
LU, the planar start and the new fast path against the previous fast path at round-off."""

import dataclasses

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from fea_reference.rods import flow_jacobian as fj
from fea_reference.rods.planar_start import planar_start, to_spatial
from fea_reference.rods.solve import build_problem, continuation, initial_guess
from vp_model import LoadCase, prototype
from vp_model.backend import numba_importable
from vp_model.loadcase import bind
from vp_model.results import InputError

D = prototype()
needs_numba = pytest.mark.skipif(not numba_importable()[0], reason="numba unavailable")


def _spatial(holes="free", tensions=None, g=9.81, mu=0.0, eps=1e-3):
    load = bind(LoadCase(tensions_n=tensions or {"1-2": 25.0, "2-1": 10.0}, gravity_m_s2=g), D)
    _, prob = build_problem(D, load, RodsOptions(holes=holes), False)
    if mu:
        prob.mu, prob.fric_eps = mu, eps
        prob.refresh_sparsity()
    x = initial_guess(prob) + 1e-3 * np.random.default_rng(3).standard_normal(prob.unk.n)
    return prob, x


def _numpy_residual(prob, x):
    with fj.previous_fast_path():
        return fj.residual(prob, x), prob._memo[3]


@needs_numba
@pytest.mark.parametrize(
    "holes,g,mu,eps",
    [("free", 9.81, 0.0, 0), ("tied", 9.81, 0.0, 0), ("tied", 0.0, 0.3, 1e-3), ("free", 9.81, 0.2, 1e-8)],
)
def test_compiled_lanes_equal_the_numpy_algebra_on_the_same_lanes(holes, g, mu, eps):
    """Every coloured complex-step lane through the linearised flow: real parts (the residual)
    and imaginary parts (the Jacobian's columns) as the numpy algebra, with the same exact zeros;
    eps = 1e-8 drives the friction law's tanh(d_c / eps) into saturation."""
    from fea_reference.rods.spatial_lanes import lanes

    prob, x = _spatial(holes, g=g, mu=mu, eps=eps)
    _, cap = _numpy_residual(prob, x)
    colors = prob.sparsity[1]
    X = np.repeat(x[None, :].astype(complex), colors.max() + 1, axis=0)
    X[colors, np.arange(x.size)] += 1j * 1e-30
    ref = prob(X, flow=fj._linear_spatial(prob, cap["S"], cap["h"]))
    lin = fj._spatial_jacobian(prob, cap["S"], cap["h"])
    Dr = np.imag(ref) / 1e-30
    assert np.count_nonzero(Dr) > 5 * x.size  # the lanes carry the Jacobian
    for skip in (False, True):  # every item of every lane, or the real point's where a lane has no step
        new = lanes(prob, X, lin, skip=skip)
        assert np.max(np.abs(np.real(new) - np.real(ref))) <= 1e-15 * max(1.0, np.max(np.abs(np.real(ref))))
        Dn = np.imag(new) / 1e-30
        assert np.max(np.abs(Dn - Dr) / (np.max(np.abs(Dr), axis=0) + 1e-300)) < 1e-13
        assert np.array_equal(Dn == 0.0, Dr == 0.0)


@needs_numba
@pytest.mark.parametrize("holes,mu", [("free", 0.0), ("tied", 0.0), ("tied", 0.2)])
def test_compiled_residual_equals_the_numpy_residual(holes, mu):
    prob, x = _spatial(holes, mu=mu, eps=1e-8)
    r_np, cap_np = _numpy_residual(prob, x)
    r = fj.residual(prob, x)
    cap = prob._memo[3]
    assert np.max(np.abs(r - r_np)) <= 1e-15 * max(1.0, np.max(np.abs(r_np)))
    assert np.max(np.abs(r_np)) > 1e-4  # a generic, unbalanced point
    for a, b in ((cap["S"], cap_np["S"]), (cap["h"], cap_np["h"])):  # the span inputs
        assert np.max(np.abs(a - np.real(b))) <= 1e-15 * np.max(np.abs(b))


@needs_numba
def test_start_rotation_derivatives_by_the_compiled_exponential_equal_the_numpy_complex_steps():
    """The span-flow linearisation of the new path (start rotations and their complex steps in one
    compiled call, cached seeds) against the previous fast path's (complex steps through numpy)."""
    prob, x = _spatial("tied")
    _, cap = _numpy_residual(prob, x)
    new = fj._spatial_jacobian(prob, cap["S"], cap["h"])
    with fj.previous_fast_path():
        old = fj._spatial_jacobian(prob, cap["S"], cap["h"])
    for a, b in zip(new[0][:4], old[0][:4]):  # end states p, R, n, m
        assert np.max(np.abs(a - b)) <= 1e-15 * max(1.0, np.max(np.abs(b)))
    for a, b in zip(new[1:], old[1:]):  # J, R0, dR/dpsi
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(b))
    assert np.max(np.abs(new[2] @ np.swapaxes(new[2], -1, -2) - np.eye(3))) < 1e-14  # rotations


def test_factor_of_a_non_finite_jacobian_raises():
    from fea_reference.rods.newton import sparse_lu

    prob, x = _spatial("tied")
    _, J = fj.flow_jacobian(prob, x)
    J.Jp.data[7] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        sparse_lu(J)


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_fixed_column_order_lu_solves_as_the_dense_system(holes):
    """The second factorisation of a pattern reuses the first's COLAMD order: its Newton step
    equals the dense solve of the same J to round-off (times its condition)."""
    from fea_reference.rods.disk_order import _extra
    from fea_reference.rods.newton import sparse_lu

    prob, x = _spatial(holes)
    r, J = fj.flow_jacobian(prob, x)
    sparse_lu(J)
    assert "columns" in _extra(J.pattern)  # the order is remembered
    r2, J2 = fj.flow_jacobian(prob, x + 1e-4)
    dx = sparse_lu(J2).solve(-r2)
    ref = np.linalg.solve(J2.toarray(), -r2)
    assert np.max(np.abs(dx - ref)) <= 1e-8 * np.max(np.abs(ref))
    assert np.max(np.abs(J2.toarray() @ dx + r2)) <= 1e-12 * max(1.0, np.max(np.abs(r2)))


@pytest.mark.parametrize("holes", ["free", "tied"])
@pytest.mark.parametrize("tensions", [{"1-1": 30.0}, {"1-1": 25.0, "2-2": 15.0}])
def test_planar_solution_mapped_to_spatial_unknowns_is_a_spatial_equilibrium(holes, tensions):
    """The map of :mod:`fea_reference.rods.planar_start` (merged mirror rods split by their
    count, psi about +y): the spatial residual at the mapped planar solution is at round-off,
    while at the straight guess it is not."""
    load = bind(LoadCase(tensions_n=tensions), D)
    o = RodsOptions(holes=holes, planar=False)
    _, sp = build_problem(D, load, o, False)
    _, pp = build_problem(D, load, dataclasses.replace(o, planar=True), True)
    xpl, ok, *_ = continuation(pp, initial_guess(pp), o)
    assert ok and pp.lay.count.max() == 2  # mirror rods merged in the planar problem
    r = fj.residual(sp, to_spatial(pp, xpl, sp))
    assert np.max(np.abs(r)) < 1e-12
    assert np.max(np.abs(fj.residual(sp, initial_guess(sp)))) > 1e-3
    assert planar_start(D, bind(LoadCase(tensions_n={"1-2": 20.0}), D), o, sp) is None  # out of plane
    assert planar_start(D, load, dataclasses.replace(o, planar_start=False), sp) is None


SOLVES = [
    ({"1-2": 20.0}, "free", 9.81, 0.0, None),
    ({"1-2": 25.0, "2-1": 10.0}, "tied", 0.0, 0.0, None),
    ({"1-1": 30.0}, "tied", 9.81, 0.0, False),
    ({"1-1": 25.0, "2-2": 15.0}, "free", 0.0, 0.0, False),
    ({"2-2": 30.0}, "tied", 9.81, 0.0, None),  # planar path
    ({"2-2": 30.0}, "free", 9.81, 0.2, None),  # planar, friction
    pytest.param({"1-1": 30.0}, "free", 9.81, 0.2, False, marks=pytest.mark.slow),  # spatial, friction
]


@pytest.mark.parametrize("tensions,holes,g,mu,planar", SOLVES)
def test_new_fast_path_equals_the_previous_fast_path(tensions, holes, g, mu, planar):
    """Compiled algebra, fixed-order LU, lazy Jacobian and the planar start against the fast path
    before them: the same equilibrium to round-off, the same iterations without the planar start
    (frictionless: quadratic convergence, so round-off does not move the last iteration)."""
    load = LoadCase(tensions_n=tensions, gravity_m_s2=g)
    o = RodsOptions(holes=holes, planar=planar, mu=mu)
    new = solve_static(D, load, o)
    same_start = solve_static(D, load, dataclasses.replace(o, planar_start=False))
    with fj.previous_fast_path():
        old = solve_static(D, load, dataclasses.replace(o, planar_start=False))
    assert new.converged and same_start.converged and old.converged
    if mu:  # the regularised stick converges linearly, its last residuals hover at the tolerance
        assert abs(same_start.iterations - old.iterations) <= 3
    else:
        assert same_start.iterations == old.iterations
    for r in (new, same_start):
        assert np.max(np.abs(r.disk_positions_m - old.disk_positions_m)) < 1e-12
        for name, pts in old.details["backbones_m"].items():
            assert np.max(np.abs(r.details["backbones_m"][name] - pts)) < 1e-12
    in_plane_spatial = planar is False
    assert bool(new.details["attempts"][0].get("planar_start")) == in_plane_spatial
    if in_plane_spatial:
        assert "from the planar " + ("friction solution" if mu else "solution") in new.message
    assert np.max(np.abs(np.array(new.details["global_force_balance_n"]))) < 1e-9


def test_planar_start_option_is_checked():
    with pytest.raises(InputError, match="planar_start"):
        RodsOptions(planar_start=1)


def test_a_solve_does_not_depend_on_what_was_solved_before():
    """The kept column order (:attr:`DiskOrderedJacobian.fixed_order`) is applied from a pattern's
    first factorisation on, so the first solve of a design takes the same arithmetic as a repeat
    (before, the first one factored with COLAMD inside SuperLU and differed by ~7e-16 m)."""
    from validation.studies import model_form as mf
    from validation.sweep.protocol import load_cases

    design, tau = mf.design_of("d0211")  # a sweep design no other test solves: a fresh pattern
    load = load_cases(design, tau)["distal"]
    first = solve_static(design, load, RodsOptions(holes="free"))
    other = load_cases(design, tau)["proximal"]
    solve_static(design, other, RodsOptions(holes="free"))
    again = solve_static(design, load, RodsOptions(holes="free"))
    assert first.converged and again.converged
    assert np.array_equal(first.disk_positions_m, again.disk_positions_m)

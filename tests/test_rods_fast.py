"""The fast path of the rods reference (compiled span flows + linearised-flow Jacobian, sparse)
held to the previous path (complex steps through the numpy integrator): kernels against their
numpy twins, Jacobians against the previous Jacobian, solves against solves at round-off."""

import dataclasses

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from fea_reference.rods import flow_jacobian as fj
from fea_reference.rods.newton import color_columns, complex_step_jacobian
from fea_reference.rods.solve import _SPARSITY_CACHE, build_problem, initial_guess, sparsity_of
from fea_reference.rods.sweep import solve_tension_sweep
from vp_model import LoadCase, prototype
from vp_model.backend import numba_importable
from vp_model.loadcase import bind
from vp_model.results import ConvergenceError, InputError

D = prototype()
needs_numba = pytest.mark.skipif(not numba_importable()[0], reason="numba unavailable")


@pytest.fixture(params=["numba", "numpy"])
def backend(request, monkeypatch):
    """Run a test with the compiled kernels and with their numpy twins."""
    if request.param == "numba" and not numba_importable()[0]:
        pytest.skip("numba unavailable")
    monkeypatch.setattr(fj, "_NUMBA", [request.param == "numba"])
    return request.param


def _problem(planar, holes="free", tensions=None, g=9.81, mu=0.0):
    load = bind(LoadCase(tensions_n=tensions or {"1-1": 30.0}, gravity_m_s2=g), D)
    _, prob = build_problem(D, load, RodsOptions(holes=holes), planar)
    if mu:
        prob.mu, prob.fric_eps = mu, 1e-3
        prob.refresh_sparsity()
    rng = np.random.default_rng(1)
    x = initial_guess(prob) + 1e-3 * rng.standard_normal(prob.unk.n)  # a generic, bent point
    return prob, x


def _previous_jacobian(prob, x):
    prob.fast = False
    try:
        return complex_step_jacobian(prob, x)
    finally:
        prob.fast = True


@pytest.mark.parametrize("planar", [True, False])
@pytest.mark.parametrize("holes", ["free", "tied"])
def test_linearised_flow_jacobian_equals_the_previous_complex_step_jacobian(planar, holes, backend):
    prob, x = _problem(planar, holes)
    r_old, J_old = _previous_jacobian(prob, x)
    r, J = fj.flow_jacobian(prob, x)
    J = J.toarray()
    scale = np.max(np.abs(J_old), axis=0, keepdims=True) + 1e-300
    assert np.max(np.abs(r - r_old)) < 1e-13
    assert np.max(np.abs(J - J_old) / scale) < 1e-10
    assert np.array_equal(J != 0, J_old != 0)  # same structure (exact zeros off the pattern)


@pytest.mark.parametrize("planar", [True, False])
def test_disk_ordered_lu_solves_as_the_dense_system(planar):
    """The fast path factors J in disk order (natural columns): the Newton step equals the
    dense solve of the same J to round-off (times its condition)."""
    from fea_reference.rods.newton import sparse_lu

    prob, x = _problem(planar, "tied")
    r, J = fj.flow_jacobian(prob, x)
    dx = sparse_lu(J).solve(-r)
    ref = np.linalg.solve(J.toarray(), -r)
    assert np.max(np.abs(dx - ref)) <= 1e-8 * np.max(np.abs(ref))
    assert np.max(np.abs(J.toarray() @ dx + r)) <= 1e-12 * max(1.0, np.max(np.abs(r)))


@pytest.mark.parametrize("planar", [True, False])
def test_jacobian_with_friction_and_without_gravity(planar, backend):
    prob, x = _problem(planar, "tied", g=0.0, mu=0.3)
    _, J_old = _previous_jacobian(prob, x)
    _, J = fj.flow_jacobian(prob, x)
    scale = np.max(np.abs(J_old), axis=0, keepdims=True) + 1e-300
    assert np.max(np.abs(J.toarray() - J_old) / scale) < 1e-10


@needs_numba
@pytest.mark.parametrize("planar", [True, False])
def test_kernels_equal_their_numpy_twins_and_their_tangents_complex_steps(planar, monkeypatch):
    """End states, the recorded trace and the span-flow Jacobian of the tangent kernels
    against the numpy integrator (end states) and complex steps through it (tangents)."""
    prob, x = _problem(planar, "tied")
    cap = {}

    def grab(y, h, trace, S):
        cap.update(y=y, h=h, S=S)
        return prob._integrate(y, h, trace)

    prob.fast = False
    _, rec_old = prob(x[None, :], record=True, flow=grab)
    prob.fast = True
    y, h = cap["y"], cap["h"]
    out = fj._kernel_flow(prob, y, h, None)[0]
    ref = prob._integrate(y, h, None)
    active = np.concatenate([np.ones((D.n_disks, 1), dtype=bool), prob.reach], axis=1)
    for a, b in zip(out, ref):
        a, b = np.asarray(a)[0], np.asarray(b)[0]
        assert np.max(np.abs(a[active] - b[active])) <= 1e-13 * max(1.0, np.max(np.abs(b[active])))
    _, rec = prob(x[None, :], record=True)
    dtr = np.abs(rec["trace"][0] - rec_old["trace"][0]).transpose(0, 2, 1, 3)  # (nd, nb, steps + 1, 2|3)
    assert np.max(dtr[active]) < 1e-14
    monkeypatch.setattr(fj, "_NUMBA", [True])
    if planar:
        _, J = fj._planar_jacobian(prob, y, h)
    else:
        _, J, _, _ = fj._spatial_jacobian(prob, cap["S"], h)
    monkeypatch.setattr(fj, "_NUMBA", [False])
    if planar:
        _, J_np = fj._planar_jacobian(prob, y, h)
        J, J_np = J[:, :, active], J_np[:, :, active]
    else:
        _, J_np, _, _ = fj._spatial_jacobian(prob, cap["S"], h)
        J, J_np = J[active], J_np[active]
    assert np.max(np.abs(J - J_np)) <= 1e-11 * np.max(np.abs(J_np))


def test_sparsity_and_colouring_as_before():
    """The pattern from the linearised flow equals the previous complex-step pattern, and the
    vectorised first-fit colouring equals the previous loop's colouring."""

    def first_fit(pattern):  # the previous implementation, literally
        colors = np.full(pattern.shape[1], -1, dtype=int)
        used_rows = []
        for j in np.argsort(-pattern.sum(axis=0), kind="stable"):
            rows = pattern[:, j]
            for c, u in enumerate(used_rows):
                if not np.any(u & rows):
                    colors[j] = c
                    u |= rows
                    break
            else:
                colors[j] = len(used_rows)
                used_rows.append(rows.copy())
        return colors

    for planar in (True, False):
        prob, _ = _problem(planar, "tied")
        _SPARSITY_CACHE.clear()
        pat_fast, col_fast = sparsity_of(prob)
        _SPARSITY_CACHE.clear()
        prob.fast = False
        pat_old, col_old = sparsity_of(prob)
        assert np.array_equal(pat_fast, pat_old)
        assert np.array_equal(col_fast, first_fit(pat_old)) and np.array_equal(col_old, col_fast)
        assert np.array_equal(color_columns(pat_old), col_old)


CASES = [
    (None, "free", {"1-1": 30.0}, 9.81, 0.0),
    (None, "tied", {"1-1": 25.0, "2-2": 15.0}, 0.0, 0.0),
    (None, "free", {"2-2": 30.0}, 9.81, 0.2),
    (False, "free", {"1-1": 30.0}, 0.0, 0.0),
    pytest.param(False, "tied", {"1-1": 30.0}, 9.81, 0.0, marks=pytest.mark.slow),
]


def _jacobians(r) -> int:
    """Jacobians formed (factorisations) by a shooting solve, a planar start's solve included."""
    att = r.details["attempts"]
    steps = sum(s.get("jacobians", 0) for a in att for s in a.get("steps", ()))
    return steps + sum(a.get("planar_jacobians", 0) for a in att)


@pytest.mark.parametrize("planar,holes,tensions,g,mu", CASES)
def test_fast_solve_equals_previous_solve(planar, holes, tensions, g, mu):
    """The fast path against the previous path: the fast path after issue 26 (the straight guess
    and plain Newton for the planar solves) takes the previous path's iterations; the new one
    (the planar arcs with chord steps, :func:`fea_reference.rods.arc_start.planar_path_start`)
    a different algorithm, so the same answer to round-off (disk positions and backbones 1e-12 m,
    hole forces 1e-12 of the largest tension) with no more Jacobians formed."""
    load = LoadCase(tensions_n=tensions, gravity_m_s2=g)
    o = RodsOptions(holes=holes, planar=planar, mu=mu)
    new = solve_static(D, load, o)
    with fj.issue26_fast_path():
        i26 = solve_static(D, load, o)
    old = solve_static(D, load, dataclasses.replace(o, fast=False))
    assert new.converged and i26.converged and old.converged and i26.iterations == old.iterations
    assert _jacobians(new) <= _jacobians(i26)
    assert new.details["path"] == ("spatial" if planar is False else "planar")
    for r in (new, i26):
        assert np.max(np.abs(r.disk_positions_m - old.disk_positions_m)) < 1e-12
        for name, pts in old.details["backbones_m"].items():
            assert np.max(np.abs(r.details["backbones_m"][name] - pts)) < 1e-12
        for name, f in old.contact_forces_n.items():  # 1e-12 of the largest tension (N)
            assert np.max(np.abs(r.contact_forces_n[name] - f)) < 1e-12 * max(tensions.values())
    assert np.max(np.abs(np.array(new.details["global_force_balance_n"]))) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("holes", ["free", "tied"])
@pytest.mark.parametrize("g", [9.81, 0.0])
def test_fast_spatial_out_of_plane_equals_previous(holes, g):
    load = LoadCase(tensions_n={"1-2": 25.0, "2-1": 10.0}, gravity_m_s2=g)
    new = solve_static(D, load, RodsOptions(holes=holes))
    old = solve_static(D, load, RodsOptions(holes=holes, fast=False))
    assert new.details["path"] == "spatial" and new.converged and old.converged
    assert np.max(np.abs(new.disk_positions_m - old.disk_positions_m)) < 1e-12


def test_tension_sweep_warm_start_equals_one_by_one_with_fewer_iterations():
    loads = [LoadCase(tensions_n={"1-1": t}) for t in (10.0, 20.0, 30.0)]
    sweep = solve_tension_sweep(D, loads, RodsOptions(holes="tied"))
    one = [solve_static(D, ld, RodsOptions(holes="tied")) for ld in loads]
    for a, b in zip(sweep, one):
        assert a.converged and np.max(np.abs(a.disk_positions_m - b.disk_positions_m)) < 1e-10
    assert sum(r.iterations for r in sweep[1:]) < sum(r.iterations for r in one[1:])
    assert sweep[1].details["attempts"][0]["warm_start"] is True


def test_non_convergence_raises_with_iterations_and_residual():
    o = RodsOptions(max_iterations=2, continuation_steps=(1,), raise_on_failure=True)
    with pytest.raises(ConvergenceError) as e:
        solve_static(D, LoadCase(tensions_n={"1-1": 30.0}), o)
    assert e.value.iterations == 2 and e.value.residual > o.tol
    assert "not converged" in str(e.value)
    r = solve_static(D, LoadCase(tensions_n={"1-1": 30.0}), dataclasses.replace(o, raise_on_failure=False))
    assert not r.converged and "residual" in r.message


def test_fast_option_is_checked():
    with pytest.raises(InputError, match="fast"):
        RodsOptions(fast="yes")


@pytest.mark.parametrize("planar", [None, False])
def test_planar_arcs_start_the_planar_solves_and_can_be_switched_off(planar, monkeypatch):
    """The planar path (``planar=None``) and the planar solve of an in-plane spatial load
    (``planar=False``) from the planar arcs with chord steps: said so, one or two Jacobians in
    all, the previous algorithm's equilibrium to round-off; with
    :data:`fea_reference.rods.arc_start.PLANAR_PATH_ARC` off the iterations of the fast path after
    issue 26 (the straight guess, plain Newton)."""
    from fea_reference.rods import arc_start

    load = LoadCase(tensions_n={"1-1": 25.0, "2-2": 15.0}, gravity_m_s2=9.81)
    o = RodsOptions(holes="tied", planar=planar)
    new = solve_static(D, load, o)
    with fj.issue26_fast_path():
        i26 = solve_static(D, load, o)
    monkeypatch.setattr(arc_start, "PLANAR_PATH_ARC", [False])
    off = solve_static(D, load, o)
    assert new.converged and i26.converged and off.converged and off.iterations == i26.iterations
    assert _jacobians(new) <= 2 < _jacobians(i26) == _jacobians(off)
    if planar is None:
        assert new.details["attempts"][0]["arc_start"] and "constant-curvature arcs" in new.message
        assert not off.details["attempts"][0].get("arc_start")
    for r in (new, off):
        assert np.max(np.abs(r.disk_positions_m - i26.disk_positions_m)) < 1e-12


def test_planar_path_falls_back_to_the_ramps_from_the_straight_guess():
    """Where the load at once from the arcs fails (here: 2 iterations allowed), the ramps of the
    remaining ``continuation_steps`` from the straight guess follow, their iterations counted."""
    o = RodsOptions(max_iterations=2, continuation_steps=(1, 4))
    r = solve_static(D, LoadCase(tensions_n={"1-1": 30.0}), o)
    att = r.details["attempts"]
    assert att[0]["arc_start"] and not att[0]["converged"] and att[1]["ramp_steps"] == 4
    assert r.iterations == sum(s["iterations"] for a in att for s in a["steps"])

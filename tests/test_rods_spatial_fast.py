"""The better starts of out-of-plane spatial solves -- the turned planar solution
(:mod:`fea_reference.rods.rotated_start`) and the constant-curvature arcs
(:mod:`fea_reference.rods.arc_start`) -- and the chord (modified Newton) steps from them: the turned
map is exact where the case is a turned planar one (no gravity), the solutions equal the solve from
the straight guess to round-off, the symmetry of the prototype's rod layout (rod 1-2 at 120 deg is
rod 1-1 turned), and the chord Newton's solution."""

import dataclasses
import math

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from fea_reference.rods import flow_jacobian as fj
from fea_reference.rods.newton import newton
from fea_reference.rods.rotated_start import rotate_unknowns, rotated_start, turned
from fea_reference.rods.solve import build_problem, initial_guess
from vp_model import LoadCase, prototype
from vp_model.loadcase import bind

D = prototype()


def _rz(phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_turning_the_unknowns_back_and_forth_is_the_identity():
    load = bind(LoadCase(tensions_n={"1-2": 20.0}), D)
    _, sp = build_problem(D, load, RodsOptions(holes="tied"), False)
    x = np.random.default_rng(0).standard_normal(sp.unk.n)
    y = rotate_unknowns(sp.unk, rotate_unknowns(sp.unk, x, 0.7), -0.7)
    assert np.max(np.abs(y - x)) < 1e-14
    assert np.max(np.abs(rotate_unknowns(sp.unk, x, 0.7) - x)) > 0.1  # it does turn something


@pytest.mark.parametrize("holes", ["free", "tied"])
@pytest.mark.parametrize("tensions", [{"1-2": 20.0}, {"2-1": 10.0}])
def test_without_gravity_the_turned_planar_solution_is_a_spatial_equilibrium(holes, tensions):
    """Without gravity the case is exactly planar in the pulled rod's plane: the spatial residual at
    the turned planar solution is at round-off (the straight guess is not)."""
    load = bind(LoadCase(tensions_n=tensions, gravity_m_s2=0.0), D)
    o = RodsOptions(holes=holes)
    _, sp = build_problem(D, load, o, False)
    xs, planar_iterations, _ = rotated_start(D, load, o, sp)
    assert planar_iterations > 0
    assert np.max(np.abs(fj.residual(sp, xs))) < 1e-11
    assert np.max(np.abs(fj.residual(sp, initial_guess(sp)))) > 1e-3


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_rod_12_is_rod_11_turned_by_120_degrees_without_gravity(holes):
    """The prototype's holes are 60 deg apart, alternating segments: the layout turned by 120 deg is
    itself, so rod 1-2's equilibrium is rod 1-1's (planar path) turned about z by 120 deg."""
    o = RodsOptions(holes=holes)
    a = solve_static(D, LoadCase(tensions_n={"1-1": 20.0}, gravity_m_s2=0.0), o)
    b = solve_static(D, LoadCase(tensions_n={"1-2": 20.0}, gravity_m_s2=0.0), o)
    assert a.details["path"] == "planar" and b.details["path"] == "spatial"
    assert np.max(np.abs(b.disk_positions_m - a.disk_positions_m @ _rz(2 * math.pi / 3).T)) < 1e-12
    assert np.max(np.abs(b.disk_positions_m - a.disk_positions_m)) > 1e-3


@pytest.mark.parametrize(
    "tensions,holes,g,start",
    [
        ({"1-2": 20.0}, "free", 0.0, "turned_planar_start"),
        ({"2-1": 10.0}, "tied", 0.0, "turned_planar_start"),
        ({"1-2": 20.0}, "free", 9.81, "arc_start"),  # gravity out of the rod's plane: the arcs
        ({"1-2": 25.0, "2-1": 10.0}, "free", 9.81, "arc_start"),
        ({"1-2": 25.0, "2-1": 10.0}, "tied", 0.0, "arc_start"),
    ],
)
def test_better_start_solution_equals_the_straight_start_solution(tensions, holes, g, start):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=g)
    o = RodsOptions(holes=holes)
    new = solve_static(D, load, o)
    old = solve_static(D, load, dataclasses.replace(o, planar_start=False))
    with fj.issue26_fast_path():
        before = solve_static(D, load, o)
    assert new.converged and old.converged and before.converged
    assert new.details["attempts"][0].get(start) is True
    what = "the turned planar solution" if start == "turned_planar_start" else "the constant-curvature arcs"
    assert f"from {what}" in new.message
    assert not any(before.details["attempts"][0].get(k) for k in ("turned_planar_start", "arc_start"))
    assert before.iterations == old.iterations  # the same Newton from the same start
    for r in (old, before):
        assert np.max(np.abs(new.disk_positions_m - r.disk_positions_m)) < 1e-12
        for name, pts in r.details["backbones_m"].items():
            assert np.max(np.abs(new.details["backbones_m"][name] - pts)) < 1e-12
    assert np.max(np.abs(np.array(new.details["global_force_balance_n"]))) < 1e-9


def test_only_loads_in_one_plane_are_turned():
    assert turned(D, bind(LoadCase(tensions_n={"1-2": 25.0, "2-1": 10.0}, gravity_m_s2=0.0), D)) is None
    assert turned(D, bind(LoadCase(tensions_n={"1-2": 20.0}), D)) is None  # gravity out of its plane
    d_rot, load_rot, phi = turned(D, bind(LoadCase(tensions_n={"1-2": 20.0}), D), exact=False)
    assert abs(phi - 2 * math.pi / 3) < 1e-15 and load_rot.gravity[1] == 0.0
    assert abs(d_rot.rod("1-2").hole_local_m[1]) < 1e-15  # the pulled rod on the turned x axis


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_arc_start_is_closer_than_the_straight_guess(holes):
    """The constant-curvature arcs (:mod:`fea_reference.rods.arc_start`): a residual a tenth of the
    straight guess's or less under large tensions (the bending the arcs capture), below half at
    5 N (where the weight the arcs leave out matters more); without tension no start."""
    from fea_reference.rods.arc_start import arc_start

    o = RodsOptions(holes=holes)
    for tensions, factor in (({"1-2": 25.0, "2-1": 10.0}, 0.1), ({"1-1": 30.0}, 0.1), ({"2-3": 5.0}, 0.5)):
        _, sp = build_problem(D, bind(LoadCase(tensions_n=tensions), D), o, False)
        r_arc = np.max(np.abs(fj.residual(sp, arc_start(sp, o))))
        assert r_arc < factor * np.max(np.abs(fj.residual(sp, initial_guess(sp))))
    _, sp = build_problem(D, bind(LoadCase(tensions_n={}), D), o, False)
    assert arc_start(sp, o) is None
    assert arc_start(sp, dataclasses.replace(o, planar_start=False)) is None


def test_chord_newton_converges_to_the_newton_solution():
    """Chord steps on the last factors (kept where |r| drops by the factor) from the turned start:
    the same equilibrium to round-off; without ``reuse`` the plain Newton."""
    load = bind(LoadCase(tensions_n={"1-2": 20.0}), D)
    o = RodsOptions(holes="free")
    _, sp = build_problem(D, load, o, False)
    xs = rotated_start(D, load, o, sp, exact=False)[0]
    assert rotated_start(D, load, o, sp) is None  # gravity out of the plane: not exact
    plain = newton(sp, xs, tol=o.tol, max_iterations=30)
    chord = newton(sp, xs, tol=o.tol, max_iterations=30, reuse=0.3)
    assert plain.converged and chord.converged
    assert chord.iterations > plain.iterations  # chord steps counted as iterations
    assert chord.jacobians < plain.jacobians == plain.iterations  # ... but fewer Jacobians
    assert np.max(np.abs(chord.x - plain.x)) < 1e-9  # unknowns in m, rad, N, N m
    assert np.max(np.abs(fj.residual(sp, chord.x))) <= o.tol


@pytest.mark.slow
@pytest.mark.parametrize("tensions,g", [({"1-2": 20.0}, 0.0), ({"1-2": 25.0, "2-1": 10.0}, 9.81)])
def test_better_starts_with_friction_equal_the_straight_start(tensions, g):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=g)
    o = RodsOptions(holes="tied", mu=0.2)
    new = solve_static(D, load, o)
    old = solve_static(D, load, dataclasses.replace(o, planar_start=False))
    assert new.converged and old.converged
    assert np.max(np.abs(new.disk_positions_m - old.disk_positions_m)) < 1e-12


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_planar_arcs_start_the_planar_solve_of_a_start_closer(holes):
    """:func:`fea_reference.rods.arc_start.planar_arc` in the x-z plane (merged mirror rods): a
    residual a tenth of the straight guess's, and the planar solve from it (chord steps) the same
    solution as from the straight guess (plain Newton) to round-off, with fewer Jacobians."""
    from fea_reference.rods.arc_start import planar_arc
    from fea_reference.rods.solve import continuation

    o = RodsOptions(holes=holes, planar=True)
    _, pp = build_problem(D, bind(LoadCase(tensions_n={"1-1": 25.0, "2-2": 15.0}), D), o, True)
    xa = planar_arc(pp)
    assert np.max(np.abs(fj.residual(pp, xa))) < 0.1 * np.max(np.abs(fj.residual(pp, initial_guess(pp))))
    xc, ok, _, _, _, att = continuation(pp, xa, o, reuse=0.3)
    xr, okr, _, _, _, att_r = continuation(pp, initial_guess(pp), o)
    assert ok and okr and np.max(np.abs(xc - xr)) < 1e-9
    assert att[-1]["steps"][-1]["jacobians"] < att_r[-1]["steps"][-1]["jacobians"]

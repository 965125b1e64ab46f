"""Physics checks of the multi-backbone Kirchhoff-rod reference (fea_reference.rods)."""

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from vp_model import LoadCase, prototype

D = prototype()


def _ei_sum_segment1():
    seg = D.segments[0]
    return seg.core.bending_stiffness_n_m2 + sum(r.wire.bending_stiffness_n_m2 for r in D.rods)


@pytest.mark.parametrize("T, rel", [(0.3, 1e-6), (3.0, 2e-5), (30.0, 1.5e-3)])
def test_tied_no_gravity_segment1_arc(T, rel):
    """Tied holes, no gravity, rod 1-1 alone: segment 1 bends uniformly (equal span curvatures
    to 1e-6 relative), segment 2 stays straight, and the curvature is T r_h / (E (I_core +
    sum of the 6 rods' I)) -- but only to first order in kappa r_h.  Finding (measured):
    the exact rods deviate by -6.9e-8 relative at 0.3 N, -6.9e-6 at 3 N and -9.8e-4 at 30 N
    (scaling as T^2: every rod follows its own path at its own offset, curvature and
    configurational force, so the formula is not exact beyond O(kappa r_h))."""
    r = solve_static(D, LoadCase(tensions_n={"1-1": T}, gravity_m_s2=0.0), RodsOptions(holes="tied"))
    assert r.converged
    kappa = T * D.segments[0].hole_radius_m / _ei_sum_segment1()
    beta = r.curvatures_per_m[:, 0]
    assert np.ptp(beta[:4]) < 1e-6 * kappa
    assert np.allclose(beta[:4], kappa, rtol=rel, atol=0)
    assert np.max(np.abs(beta[4:])) < 1e-9 * kappa
    assert np.max(np.abs(r.curvatures_per_m[:, 1])) < 1e-12


def test_free_holes_differ_from_arc():
    """Free holes: the passive segment-2 rods run continuously through disk 4, so they carry
    bending into segment 2 (segment 2 curves) and segment 1 is not a uniform arc."""
    load = LoadCase(tensions_n={"1-1": 30.0}, gravity_m_s2=0.0)
    r = solve_static(D, load, RodsOptions(holes="free"))
    assert r.converged
    beta = r.curvatures_per_m[:, 0]
    kappa = 30.0 * D.segments[0].hole_radius_m / _ei_sum_segment1()
    assert np.ptp(beta[:4]) > 0.01 * kappa  # not uniform
    assert abs(beta[4]) > 0.1 * kappa  # segment 2 bent next to disk 4 (measured -1.48 1/m)
    assert beta[4] < 0  # in the opposite sense, decaying along it
    assert abs(beta[7]) < 0.1 * abs(beta[4])


def test_gravity_linear_limit_vs_beam():
    """Gravity only: the beam FE model (sliding rods, which hold the rods along the disk normal like
    holes="tied") is the closed-form stepped cantilever to round-off (measured 1.4e-12 relative);
    the exact nonlinear rods come within 0.03 % of it with tied holes (measured -2.8e-4) and sag
    0.48 % more with free holes (free holes let the rods tilt, a softer robot)."""
    from fea_reference.beam import BeamOptions
    from fea_reference.beam import solve_static as beam_solve

    from conftest import cantilever_sag_m

    beam = beam_solve(D, LoadCase(), BeamOptions(rods="sliding")).tip_position_m[0]
    free = solve_static(D, LoadCase(), RodsOptions(holes="free")).tip_position_m[0]
    tied = solve_static(D, LoadCase(), RodsOptions(holes="tied")).tip_position_m[0]
    assert -beam == pytest.approx(cantilever_sag_m(D), rel=1e-9)
    assert abs(tied / beam - 1) < 1e-3
    assert free / beam - 1 == pytest.approx(4.81e-3, abs=5e-4)


def test_small_tension_linearity():
    t = [solve_static(D, LoadCase(tensions_n={"2-2": T}, gravity_m_s2=0.0)).tip_position_m[0] for T in (0.01, 0.02)]
    assert t[0] < 0
    assert abs(t[1] / t[0] - 2.0) < 1e-3


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_global_balance(holes):
    """Clamp, guide/actuator forces and all weights balance to 1e-9 N (and N m)."""
    r = solve_static(D, LoadCase(tensions_n={"1-1": 25.0, "2-2": 10.0}), RodsOptions(holes=holes))
    assert r.converged
    assert np.max(np.abs(r.details["global_force_balance_n"])) < 1e-9
    assert np.max(np.abs(r.details["global_moment_balance_n_m"])) < 1e-9


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_actuator_work_equals_stored_energy(holes):
    """Castigliano check of the configurational forces: with T the actuator force (a dead load
    behind the guide) d(U + V)/dT = T d(pull-in)/dT, V including the weight of the rod lengths
    pulled in behind the plate (held straight at the hole position).  Wrong guide or tied-hole
    jump conditions break it (measured mismatch 6e-6 at 8 steps per spacing, 4e-7 at 16)."""
    g = LoadCase().gravity_vector_m_s2

    def state(T):
        r = solve_static(D, LoadCase(tensions_n={"1-1": T}), RodsOptions(holes=holes))
        behind = sum(
            rod.wire.line_density_kg_m * -(g @ np.array(rod.hole_local_m)) * r.details["rod_pull_in_m"][rod.name]
            for rod in D.rods
        )
        return (
            r.details["bending_energy_j"] + r.details["gravity_potential_j"] + behind,
            r.details["rod_pull_in_m"]["1-1"],
        )

    T, dT = 20.0, 0.05
    (e1, d1), (e2, d2) = state(T - dT), state(T + dT)
    assert abs((e2 - e1) / (T * (d2 - d1)) - 1) < 2e-5


def test_plate_and_actuator_readings_differ_by_configurational_force():
    load = LoadCase(tensions_n={"1-1": 30.0})
    r = solve_static(D, load, RodsOptions(tension_at="actuator"))
    b = r.details["base_reactions"]
    ei = D.rods[0].wire.bending_stiffness_n_m2
    m0 = b["rod_guide_moment_n_m"]["1-1"]
    assert b["rod_actuator_force_n"]["1-1"] == pytest.approx(30.0, abs=1e-12)
    assert b["rod_axial_force_at_plate_n"]["1-1"] == pytest.approx(30.0 - m0**2 / (2 * ei), abs=1e-12)
    assert m0**2 / (2 * ei) > 1e-3
    p = solve_static(D, load, RodsOptions(tension_at="plate"))
    assert p.details["base_reactions"]["rod_axial_force_at_plate_n"]["1-1"] == pytest.approx(30.0, abs=1e-12)
    assert p.tip_position_m[0] > r.tip_position_m[0] + 1e-6  # plate reading pulls harder


def _backbone_tangent(line: np.ndarray, i: int) -> np.ndarray:
    """Unit tangent of a backbone polyline at its sample ``i`` (a hole): the mean of the two
    one-sided second-order differences (the curvature jumps at a hole, the tangent does not)."""
    tl = 3 * line[i] - 4 * line[i - 1] + line[i - 2]
    tr = -(3 * line[i] - 4 * line[i + 1] + line[i + 2])
    t = tl / np.linalg.norm(tl) + tr / np.linalg.norm(tr)
    return t / np.linalg.norm(t)


def test_pull_in_and_contact_rows():
    """Frictionless free holes: the contact force on a rod at each hole it passes is normal to the
    rod.  Two independent checks: the rod's axial force (its own tangent) is continuous across every
    hole to round-off (measured 6e-17 N), and the force is perpendicular to the tangent estimated
    from the backbone polyline (|f . t| / |f| measured <= 4.4e-4, the polyline's O(h^2) error; with
    mu = 0.22 it is 0.215, at tied holes up to 0.99)."""
    r = solve_static(D, LoadCase(tensions_n={"1-1": 30.0}))
    assert r.details["rod_pull_in_m"]["1-1"] > 1e-3
    assert r.contact_forces_n["1-1"].shape == (4, 3)
    assert r.contact_forces_n["2-2"].shape == (8, 3)
    assert r.details["holes"] == "free" and r.curvatures_per_m.shape == (8, 2)
    lines = r.details["backbones_m"]
    for rod in D.rods:
        ax = r.details["rod_axial_force_at_holes"][rod.name]
        before, after = np.array(ax["before_n"]), np.array(ax["after_n"])
        assert np.max(np.abs(before[:-1] - after)) < 1e-12, rod.name
        F = r.contact_forces_n[rod.name]
        line = np.asarray(lines[rod.name])
        per_span = (len(line) - 1) // rod.termination_disk
        for j in range(1, rod.termination_disk):  # the holes passed (the last row is the end disk)
            f = F[j - 1]
            assert abs(f @ _backbone_tangent(line, per_span * j)) < 2e-3 * np.linalg.norm(f), (rod.name, j)

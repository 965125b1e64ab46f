"""VP statics (Secs. 4-6.1): closed forms, symmetry, contact routes, friction, refinement."""

import numpy as np
import pytest

from vp_model.contact import Friction
from vp_model.design import prototype
from vp_model.loadcase import LoadCase
from vp_model.lumping import Lumping
from vp_model.results import ConvergenceError
from vp_model.statics.literal import solve_static_literal
from vp_model.statics.solve import solve_static

from validation.cases import PAPER_MU_ESTIMATE, STATIC_CASES

DESIGN = prototype()
EJ = DESIGN.segments[0].core.bending_stiffness_n_m2
R_H = DESIGN.segments[0].hole_radius_m


@pytest.mark.parametrize("tension", [0.02, 0.1])
def test_single_rod_gives_constant_curvature_tendon_result(tension):
    """No gravity, no friction: k = T r_h / (E_c J_c + sum E_r J_r), towards the pulled rod."""
    r = solve_static(DESIGN, LoadCase(tensions_n={"1-1": tension}, gravity_m_s2=0.0), contact="paper")
    assert r.converged
    k_ref = tension * R_H / (7 * EJ)  # core + six rods in segment 1
    beta = r.curvatures_per_m[:, 0]
    # the deviation from the formula grows like T (measured 5.33e-3 x T / N: 1.1e-4 and 5.3e-4 here)
    assert np.all(np.abs(beta[:4] / k_ref - 1) < 1e-3 * tension / 0.1)
    assert np.all(beta[:4] > 0)  # towards rod 1-1 at +x
    assert np.abs(beta[4:]).max() < 1e-9 * k_ref  # segment 2 straight
    assert np.all(r.curvatures_per_m[:, 1] == 0)


def test_tendon_deviation_from_constant_curvature_is_linear_in_tension():
    devs = []
    for t in (0.05, 0.1, 0.2):
        r = solve_static(DESIGN, LoadCase(tensions_n={"1-1": t}, gravity_m_s2=0.0), contact="paper")
        devs.append(np.abs(r.curvatures_per_m[:, 0][:4] / (t * R_H / (7 * EJ)) - 1).max())
    ratios = np.log2(np.array(devs[1:]) / np.array(devs[:-1]))
    assert np.allclose(ratios, 1.0, rtol=0, atol=3e-4)  # measured 1 - 2.3e-5, 1 - 4.4e-5


def test_pulling_rod_12_rotates_rod_11_shape_by_120_degrees():
    load = dict(gravity_m_s2=0.0)
    r1 = solve_static(DESIGN, LoadCase(tensions_n={"1-1": 5.0}, **load), contact="paper", friction=Friction(mu=0.2))
    r2 = solve_static(DESIGN, LoadCase(tensions_n={"1-2": 5.0}, **load), contact="paper", friction=Friction(mu=0.2))
    assert r1.converged and r2.converged and r1.details["planar"] and not r2.details["planar"]
    c, s = np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert np.abs(r2.disk_positions_m - r1.disk_positions_m @ Rz.T).max() < 1e-9


@pytest.mark.parametrize("name", ["rod11-10N", "rod22-15N", "rod11-25N-rod22-10N"])
def test_planar_cases_have_zero_gamma_and_match_spatial_solve(name):
    load = STATIC_CASES[name].load
    fr = Friction(mu=PAPER_MU_ESTIMATE)
    rp = solve_static(DESIGN, load, contact="paper", friction=fr)
    rs = solve_static(DESIGN, load, contact="paper", friction=fr, planar=False)
    assert rp.details["planar"] and rp.dofs == 8 and rs.dofs == 24  # spatial: (beta, gamma, tau) per arc
    assert np.all(rp.curvatures_per_m[:, 1] == 0.0)
    assert np.abs(rs.curvatures_per_m[:, 1]).max() < 1e-10
    assert np.abs(rs.details["twist_per_m"]).max() < 1e-10  # a mirror-symmetric load does not twist
    assert np.abs(rp.disk_positions_m - rs.disk_positions_m).max() < 1e-10


@pytest.mark.parametrize("name", ["rod11-10N", "rod11-30N", "rod22-10N", "rod22-30N", "rod11-25N-rod22-5N"])
def test_direct_and_iterative_contact_agree(name):
    load = STATIC_CASES[name].load
    fr = Friction(mu=PAPER_MU_ESTIMATE)
    a = solve_static(DESIGN, load, contact="paper", friction=fr)
    b = solve_static(DESIGN, load, contact="paper", friction=fr, contact_method="iterative")
    assert a.converged and b.converged
    fa = np.concatenate([v["contact_forces_n"] for v in a.details["contact_forces"].values()])
    fb = np.concatenate([v["contact_forces_n"] for v in b.details["contact_forces"].values()])
    assert np.abs(fa - fb).max() < 1e-8


def test_friction_lowers_tension_towards_tip_and_iteration_error_falls():
    load = STATIC_CASES["rod11-30N"].load
    r = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=PAPER_MU_ESTIMATE, iterations=10))
    c = r.details["contact_forces"]["1-1"]
    assert c["T_end_n"] < c["T_base_n"]
    assert np.all(np.array(c["friction_forces_n"]) > 0)  # rod drawn towards the base everywhere
    assert np.isclose(c["T_base_n"] - sum(c["friction_forces_n"]), c["T_end_n"], rtol=1e-12)  # Eq. (41)
    h = np.array(c["history_n"])
    err = np.abs(h[:-1] - h[-1]).max(axis=1)
    assert np.all(np.diff(err[err > 1e-12]) < 0)
    assert err[0] > 100 * err[3]


def test_zero_friction_reproduces_frictionless_solution_exactly():
    load = STATIC_CASES["rod22-10N"].load
    a = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=0.0, iterations=6))
    b = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=0.0, iterations=1))
    assert np.array_equal(a.disk_positions_m, b.disk_positions_m)
    c = a.details["contact_forces"]["2-2"]
    assert c["T_end_n"] == c["T_base_n"] and np.all(np.array(c["friction_forces_n"]) == 0)


def test_friction_tolerance_mode_converges_to_fixed_point():
    load = STATIC_CASES["rod22-30N"].load
    r6 = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=PAPER_MU_ESTIMATE, iterations=6))
    rt = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=PAPER_MU_ESTIMATE, tol=1e-12))
    assert rt.converged and rt.details["contact_forces"]["2-2"]["iterations"] > 6
    # six iterations are within the paper's 1 % of the converged contact forces (Sec. 6.2), in
    # fact within 6.6e-7 (measured: the fixed point contracts fast here)
    f6 = np.array(r6.details["contact_forces"]["2-2"]["contact_forces_n"])
    ft = np.array(rt.details["contact_forces"]["2-2"]["contact_forces_n"])
    assert np.abs(f6 - ft).max() < 5e-6 * np.abs(ft).max()


def test_subsegment_refinement_converges_at_second_order():
    xs = []
    for n in (1, 2, 4, 8):
        r = solve_static(
            DESIGN, LoadCase(), contact="paper", subsegments=n, lumping=Lumping(wire="tributary", mass="geometry")
        )
        assert r.converged and r.dofs == 8 * n
        xs.append(r.tip_position_m[0])
    d = np.abs(np.diff(xs))
    orders = np.log2(d[:-1] / d[1:])
    assert np.all(np.abs(orders - 2.0) < 1e-4)  # measured 2.0000055, 2.0000014


def test_zero_actuation_sag_near_paper():
    """Fig. 8 caption: tip oscillates about x = -4.74 mm (Table 1 masses, paper lumping)."""
    r = solve_static(DESIGN, LoadCase(), contact="paper", lumping=Lumping.paper())
    assert r.converged and r.iterations <= 3
    tip_mm = r.tip_position_m[0] * 1e3
    assert tip_mm < 0 and abs(tip_mm + 4.74) / 4.74 < 0.03, tip_mm


def test_literal_transcription_agrees_with_optimised_path():
    for name in ("zero-actuation", "rod11-10N"):
        load = STATIC_CASES[name].load
        fr = Friction(mu=PAPER_MU_ESTIMATE)
        a = solve_static(DESIGN, load, contact="paper", friction=fr)
        b = solve_static_literal(DESIGN, load, friction=fr)
        assert b.residual < 1e-5  # measured 1.0e-6, 6.1e-7
        assert np.abs(a.disk_positions_m - b.disk_positions_m).max() < 1e-8  # measured 8.6e-10 m


def test_failure_is_reported_not_hidden():
    load = STATIC_CASES["rod22-30N"].load
    r = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=0.3), max_iterations=1, continuation=False)
    assert not r.converged and "failed" in r.message and "residual" in r.message
    with pytest.raises(ConvergenceError) as exc:
        solve_static(
            DESIGN,
            load,
            contact="paper",
            friction=Friction(mu=0.3),
            max_iterations=1,
            continuation=False,
            raise_on_failure=True,
        )
    assert exc.value.iterations >= 1 and exc.value.residual > 0


def test_bad_solver_inputs():
    with pytest.raises(ValueError, match="subsegments"):
        solve_static(DESIGN, LoadCase(), contact="paper", subsegments=0)
    with pytest.raises(ValueError, match="contact_method"):
        solve_static(DESIGN, LoadCase(), contact="paper", contact_method="lsq")
    with pytest.raises(ValueError, match="unknown rod"):
        solve_static(DESIGN, LoadCase(tensions_n={"3-1": 1.0}), contact="paper")
    with pytest.raises(ValueError, match="mu"):
        Friction(mu=-0.1)
    with pytest.raises(ValueError, match="gravity_m_s2"):
        LoadCase(gravity_m_s2=-1.0)


def test_general_design_three_segments_four_rods():
    """Any N, disks and rods per segment: a distal rod bends every segment it passes."""
    import dataclasses

    from vp_model.design import RobotDesign

    base = DESIGN.segments[0]
    seg = dataclasses.replace(
        base, n_disks=3, n_rods=4, published_disk_mass_kg=None, published_radial_inertia_kg_m2=None
    )
    d3 = RobotDesign(segments=(seg, seg, dataclasses.replace(seg, disk_spacing_m=0.025)))
    assert len(d3.rods) == 12 and d3.rods[4].name == "2-1"
    rod = d3.rod("3-1")
    r = solve_static(
        d3, LoadCase(tensions_n={"3-1": 2.0}, gravity_m_s2=0.0), contact="paper", friction=Friction(mu=0.1)
    )
    assert r.converged and not r.details["planar"]
    assert r.details["contact_forces"]["3-1"]["disks"] == list(range(1, 9))
    k = np.hypot(r.curvatures_per_m[:, 0], r.curvatures_per_m[:, 1])
    assert np.all(k > 0)
    # every segment bends towards the pulled rod's hole angle
    phi = np.arctan2(r.curvatures_per_m[:, 1], r.curvatures_per_m[:, 0])
    assert np.allclose(phi, rod.angle_rad, atol=1e-6)
    # stiffer proximal segments (12 rods pass) bend less than the distal one (4 rods)
    assert k[:3].mean() < k[6:].mean()

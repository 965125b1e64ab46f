"""Issue 24: a VP static solve that cannot represent its load, or stopped short of its own
tolerance, never reports a plain success; pushing rods are checked against Euler buckling."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from vp_model import LoadCase, VPOptions, prototype, solve_static
from vp_model.buckling import K_DISK_SPAN, K_GUIDE_SPAN, buckling_report, euler_load_n, rod_spans, span_forces_n
from vp_model.contact import Friction
from vp_model.lumping import Lumping
from vp_model.model import cached_model
from vp_model.results import InputError
from vp_model.statics import checks
from vp_model.statics.solve import FIXED_POINT_RECHECK

DESIGN = prototype()
OUT_OF_PLANE = LoadCase(tensions_n={"1-2": 10.0})


# --- planar=True on a load that leaves the plane ----------------------------------------------
@pytest.mark.parametrize("contact", ["paper", "coupled"])
def test_planar_true_out_of_plane_is_refused(contact):
    # the example: planar solved it as y = 0, converged, where the true tip has y = 25.8 mm
    free = solve_static(DESIGN, OUT_OF_PLANE, contact=contact)
    assert free.converged and free.tip_position_m[1] * 1e3 > 25.0
    with pytest.raises(InputError) as exc:
        solve_static(DESIGN, OUT_OF_PLANE, contact=contact, planar=True)
    assert exc.value.field == "planar"
    assert "1-2" in str(exc.value) and "x-z plane" in str(exc.value)


def test_planar_true_with_gravity_out_of_plane_is_refused():
    load = LoadCase(tensions_n={"1-1": 10.0}, gravity_direction=(0.0, -1.0, 0.0))
    with pytest.raises(InputError, match="gravity has a y component") as exc:
        solve_static(DESIGN, load, contact="paper", planar=True)
    assert exc.value.field == "planar"


def test_planar_true_in_plane_agrees_with_auto():
    load = LoadCase(tensions_n={"1-1": 10.0})
    a = solve_static(DESIGN, load, contact="paper", planar=True)
    b = solve_static(DESIGN, load, contact="paper")
    assert a.details["planar"] and b.details["planar"]
    np.testing.assert_allclose(a.tip_position_m, b.tip_position_m, atol=1e-12)


def test_planar_check_is_shared_by_modes():
    from vp_model import solve_modes

    with pytest.raises(InputError) as exc:
        solve_modes(DESIGN, OUT_OF_PLANE, 2, VPOptions(planar=True, contact="paper"))
    assert exc.value.field == "planar"
    fr = cached_model(DESIGN).frames
    load = OUT_OF_PLANE.bind(DESIGN)
    with pytest.raises(InputError):
        VPOptions(planar=True).modes_planar(fr, load.tensions, load.gravity)
    assert VPOptions().planar_for(fr, load.tensions, load.gravity) is False
    assert VPOptions(planar=False).planar_for(fr, load.tensions, load.gravity) is False


def test_cli_planar_yes_out_of_plane_exits_2(capsys):
    from validation.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["static", "--tension", "1-2=10", "--planar", "yes", "--contact-model", "paper"])
    code = exc.value.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--planar" in err[0] and "Traceback" not in err[0]


# --- every VPOptions / Friction field typed and ranged ----------------------------------------
@pytest.mark.parametrize(
    "field, value",
    [
        ("planar", "no"),
        ("planar", 0),
        ("planar", 1),
        ("planar", "yes"),
        ("two_step", "no"),
        ("continuation", 1),
        ("raise_on_failure", "false"),
        ("subsegments", True),
        ("subsegments", 2.0),
        ("max_iterations", True),
        ("max_iterations", 10**8),
        ("tol", float("inf")),
        ("tol", 10.0),
        ("tol", "1e-9"),
        ("tol", True),
        ("contact_method", 1),
        ("contact", None),
        ("holes", 3),
        ("rod_subsegments", 1),
        ("lumping", "table1"),
        ("friction", {"mu": 0.2}),
    ],
)
def test_vpoptions_fields_refused_by_name(field, value):
    with pytest.raises(InputError) as exc:
        VPOptions(**{field: value})
    assert exc.value.field == field
    assert repr(value) in str(exc.value)


def test_vpoptions_bool_fields_keep_their_meaning():
    assert VPOptions(planar=np.bool_(False)).planar is False
    assert VPOptions(two_step=False).two_step is False
    with pytest.raises(InputError) as exc:  # a TOML string where a bool belongs
        VPOptions.from_dict({"planar": "no"})
    assert exc.value.field == "planar"


@pytest.mark.parametrize(
    "field, value",
    [
        ("mu", True),
        ("mu", float("nan")),
        ("mu", "0.2"),
        ("iterations", 10**8),
        ("iterations", 6.0),
        ("iterations", True),
        ("tol", 1.0),
        ("tol", float("inf")),
        ("max_iterations", 0),
        ("max_iterations", 10**8),
        ("max_iterations", 2.5),
        ("d_sat_m_s", float("inf")),
        ("static_sign_scale_m", float("inf")),
        ("contact_regularization", -1.0),
    ],
)
def test_friction_fields_refused_by_name(field, value):
    with pytest.raises(InputError) as exc:
        Friction(**{field: value})
    assert exc.value.field == field


# --- converged only if every inner iteration met its own tolerance ----------------------------
def test_fixed_friction_iterations_short_of_the_fixed_point_warn_in_mm():
    load = LoadCase(tensions_n={"2-2": 30.0})
    one = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=0.22, iterations=1))
    ref = solve_static(DESIGN, load, contact="paper", friction=Friction(mu=0.22, tol=1e-12))
    assert ref.converged
    true_gap = float(np.linalg.norm(one.tip_position_m - ref.tip_position_m)) * 1e3
    assert true_gap > 5.0  # friction never acted after one iteration: ~14 mm
    fp = one.details["friction"]["fixed_point"]
    assert fp["checked"] and math.isinf(fp["last_relative_change"])
    assert fp["tip_gap_mm"] == pytest.approx(true_gap, abs=1e-6)
    (w,) = [w for w in one.warnings if "fixed point" in w]
    assert f"{fp['tip_gap_mm']:.3g} mm" in w


def test_paper_six_iterations_stay_silent():
    six = solve_static(
        DESIGN, LoadCase(tensions_n={"2-2": 30.0}), contact="paper", friction=Friction(mu=0.22, iterations=6)
    )
    fp = six.details["friction"]["fixed_point"]
    assert six.converged and not six.warnings
    assert not fp["checked"] and 0 < fp["last_relative_change"] < FIXED_POINT_RECHECK


@pytest.mark.parametrize("contact", ["paper", "coupled"])
def test_friction_tolerance_not_met_is_not_converged(contact):
    load = LoadCase(tensions_n={"2-2": 30.0})
    fr = Friction(mu=0.22, tol=1e-12, max_iterations=2)
    r = solve_static(DESIGN, load, contact=contact, friction=fr)
    assert not r.converged
    assert "did not reach its tolerance" in r.message and "2 iterations" in r.message and "residual" in r.message
    with pytest.raises(Exception, match="did not reach its tolerance"):
        solve_static(DESIGN, load, contact=contact, friction=fr, raise_on_failure=True)


def _with_density(design, rho):
    segs = []
    for s in design.segments:
        core = dataclasses.replace(s.core, material=dataclasses.replace(s.core.material, density_kg_m3=rho))
        rod = dataclasses.replace(s.rod, material=dataclasses.replace(s.rod.material, density_kg_m3=rho))
        segs.append(dataclasses.replace(s, core=core, rod=rod))
    return dataclasses.replace(design, segments=tuple(segs))


@pytest.mark.parametrize("contact", ["paper", "coupled"])
def test_absurd_density_is_refused(contact):
    # Table 1 lumping: published mass - wire mass + wire mass cancelled to 0 kg at 1e30 kg/m^3, so the
    # robot weighed nothing and the straight start "converged after 0 iterations"; a published disk
    # mass below the wire's own mass over one spacing is now refused before any work (the paper's
    # lumping, Lumping.paper(): the default takes the masses from the geometry)
    with pytest.raises(InputError) as exc:
        solve_static(_with_density(DESIGN, 1e30), LoadCase(), contact=contact, lumping=Lumping.paper())
    assert exc.value.field == "published_disk_mass_kg"
    ok = solve_static(DESIGN, LoadCase(), contact=contact, lumping=Lumping.paper())
    assert ok.iterations > 0 and not ok.warnings
    # geometry lumping takes the heavy design and weighs it
    heavy = solve_static(_with_density(DESIGN, 1e5), LoadCase(), contact=contact, lumping=Lumping(mass="geometry"))
    assert heavy.iterations > 0 and heavy.tip_position_m[0] < ok.tip_position_m[0]


def test_large_contact_regularization_warns():
    load = LoadCase(tensions_n={"1-1": 10.0})
    base = solve_static(DESIGN, load, contact="paper")
    big = solve_static(DESIGN, load, contact="paper", friction=Friction(contact_regularization=1.0))
    assert not base.warnings
    assert float(np.linalg.norm(big.tip_position_m - base.tip_position_m)) * 1e3 > 3.0  # it moves the tip
    assert any("contact_regularization = 1 > 0.01" in w for w in big.warnings)
    assert any("rod 1-1" in w and "unbalanced" in w for w in big.warnings)
    unused = solve_static(DESIGN, load, contact="coupled", friction=Friction(contact_regularization=1.0))
    assert any("not used by the coupled contact" in w for w in unused.warnings)


def test_newton_round_off_floor_warns():
    r = solve_static(DESIGN, LoadCase(tensions_n={"2-2": 30.0}), contact="paper", tol=1e-14)
    assert r.converged and r.residual > 1e-14
    assert any("round-off floor" in w and f"{r.residual:.3e}" in w for w in r.warnings)


def test_arc_model_limit_and_disk_overlap():
    fr = cached_model(DESIGN).frames
    q = np.zeros((fr.n_frames, 2))
    q[2, 0] = 1.0 / 0.0125  # k r_h = 1 for rod 1-1 (hole at +x): radius of curvature 0
    err, _ = checks.curvature_checks(fr, q)
    assert err is not None and "1-1" in err and "arc 3" in err
    q[2, 0] = 0.6 / 0.0125
    err, warns = checks.curvature_checks(fr, q)
    assert err is None and any("near its limit" in w for w in warns)
    q[:] = 0.0
    q[4, 0] = 0.95 / 0.015  # k R = 0.95 > 1 - 2/30 for the 15 mm disks 4 and 5
    _, warns = checks.curvature_checks(fr, q)
    assert any("disks 4 and 5 overlap" in w for w in warns)
    q[4, 0] = 0.9 / 0.015
    _, warns = checks.curvature_checks(fr, q)
    assert not any("overlap" in w for w in warns)


# --- pushing rods --------------------------------------------------------------------------
def _ei(design):
    w = design.segments[0].rod
    return w.material.youngs_modulus_pa * math.pi * w.diameter_m**4 / 64.0


def test_euler_loads_of_the_spans():
    ei, L = _ei(DESIGN), DESIGN.segments[0].disk_spacing_m
    spans = rod_spans(DESIGN)
    assert [len(spans[n]) for n in ("1-1", "2-2")] == [4, 8]  # guide span + one per disk passed
    guide, between = spans["1-1"][0], spans["1-1"][1]
    assert guide.end_conditions == "clamped-pinned" and between.end_conditions == "pinned-pinned"
    # clamped-pinned: the first root of tan(x) = x gives P_cr = x^2 E I / L^2, K = pi / x
    x = brentq(lambda x: math.tan(x) - x, math.pi + 0.1, 1.5 * math.pi - 1e-6)
    assert K_GUIDE_SPAN == pytest.approx(math.pi / x, rel=1e-12) and K_DISK_SPAN == 1.0
    assert guide.critical_load_n == pytest.approx(x**2 * ei / L**2, rel=1e-12)
    assert guide.critical_load_n == pytest.approx(math.pi**2 * ei / (K_GUIDE_SPAN * L) ** 2, rel=1e-12)
    assert between.critical_load_n == pytest.approx(math.pi**2 * ei / L**2, rel=1e-12)
    assert between.critical_load_n == pytest.approx(132.245, abs=1e-3)  # 1.04 mm, 210 GPa, 30 mm
    assert euler_load_n(2.0, 0.5, 2.0) == pytest.approx(math.pi**2 * 2.0)


def test_span_forces_take_friction_off_along_the_rod():
    t = np.zeros(len(DESIGN.rods))
    t[0] = -100.0
    f = span_forces_n(DESIGN, t, {"1-1": np.array([-10.0, -5.0, 0.0])})["1-1"]
    np.testing.assert_allclose(f, [-100.0, -90.0, -85.0, -85.0])
    rep = buckling_report(DESIGN, t)
    assert list(rep) == ["1-1"] and rep["1-1"]["buckles"] == []


@pytest.mark.parametrize("contact", ["paper", "coupled"])
def test_pushing_rod_buckling_warning(contact):
    small = solve_static(DESIGN, LoadCase(tensions_n={"1-1": -5.0}), contact=contact)
    assert small.converged and not any("pushes" in w for w in small.warnings)
    assert small.details["rod_buckling"]["1-1"]["compressive_force_n"] == pytest.approx(5.0)
    assert small.details["rod_buckling"]["1-1"]["buckles"] == []
    big = solve_static(DESIGN, LoadCase(tensions_n={"1-1": -200.0}), contact=contact)
    (w,) = [w for w in big.warnings if "pushes" in w]
    assert "rod 1-1" in w and "disk 1 - disk 2" in w and "pinned-pinned" in w and "132.2 N" in w
    assert "compressive rod force" in w
    rep = big.details["rod_buckling"]["1-1"]
    assert rep["buckles"] == ["disk 1 - disk 2", "disk 2 - disk 3", "disk 3 - disk 4"]  # guide span: 270.5 N
    pulled = solve_static(DESIGN, LoadCase(tensions_n={"1-1": 200.0}), contact=contact)
    assert "rod_buckling" not in pulled.details and not any("pushes" in w for w in pulled.warnings)


def test_table1_vs_geometry_mass_warning_only_when_far_apart():
    fr = cached_model(DESIGN, 1, Lumping.paper()).frames  # Table 1's masses: the paper's lumping
    assert checks.mass_warnings(fr, np.array([-9.81, 0, 0]), 1) == []
    segs = tuple(
        dataclasses.replace(
            s, disk=dataclasses.replace(s.disk, material=dataclasses.replace(s.disk.material, density_kg_m3=2.0e4))
        )
        for s in DESIGN.segments
    )
    heavy = cached_model(dataclasses.replace(DESIGN, segments=segs), 1, Lumping.paper()).frames  # disks ~20x ABS
    (w,) = checks.mass_warnings(heavy, np.array([-9.81, 0, 0]), 1)
    assert "Table 1" in w
    assert checks.mass_warnings(heavy, np.zeros(3), 1) == []  # no gravity, no mass to represent


def test_literal_statics_share_the_planar_check():
    from vp_model.statics.literal import solve_static_literal

    with pytest.raises(InputError) as exc:
        solve_static_literal(DESIGN, OUT_OF_PLANE, planar=True)
    assert exc.value.field == "planar"
    with pytest.raises(InputError):
        solve_static_literal(DESIGN, OUT_OF_PLANE, planar="no")

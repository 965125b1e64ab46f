"""The coupled VP contact model: rod elasticity inside the rod equilibrium.

Measured against the exact multi-backbone rods reference (:mod:`fea_reference.rods`) with
the same hole model, computed once per module; every test asserts a number that could fail.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from vp_model import ConvergenceError, Friction, InputError, LoadCase, Lumping, VPOptions, prototype, solve_static
from vp_model.coupled import coupled_system
from vp_model.coupled.statics import initial_guess

DESIGN = prototype()
LUMP = Lumping(mass="geometry", inertia="geometry", wire="tributary")  # the reference's gravity
STRAIGHT_TIP = np.array([0.0, 0.0, 0.24])
PAPER_CASES = {
    "rod11-10N": {"1-1": 10.0},
    "rod11-20N": {"1-1": 20.0},
    "rod11-30N": {"1-1": 30.0},
    "rod22-5N": {"2-2": 5.0},
    "rod22-10N": {"2-2": 10.0},
    "rod22-15N": {"2-2": 15.0},
    "rod22-30N": {"2-2": 30.0},
    "rod11-25N-rod22-5N": {"1-1": 25.0, "2-2": 5.0},
    "rod11-25N-rod22-10N": {"1-1": 25.0, "2-2": 10.0},
    "rod11-25N-rod22-15N": {"1-1": 25.0, "2-2": 15.0},
}


def coupled(holes="tied", **kw):
    return VPOptions(contact="coupled", holes=holes, lumping=LUMP, **kw)


@functools.cache
def reference(tensions: tuple, holes: str, g: float, mu: float = 0.0) -> np.ndarray:
    """Tip of the rods reference (m), cached for the module."""
    from fea_reference.rods import RodsOptions
    from fea_reference.rods import solve_static as rods_static

    r = rods_static(DESIGN, LoadCase(tensions_n=dict(tensions), gravity_m_s2=g), RodsOptions(holes=holes, mu=mu))
    assert r.converged
    return np.asarray(r.tip_position_m)


def tip(tensions: dict, g: float, opts: VPOptions) -> np.ndarray:
    r = solve_static(DESIGN, LoadCase(tensions_n=tensions, gravity_m_s2=g), opts)
    assert r.converged, r.message
    return r.tip_position_m


# --- against the reference ------------------------------------------------------------------


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_rod11_30N_within_one_percent_of_the_same_hole_reference(holes):
    """Table 2's rod 1-1 30 N case with gravity, one subsegment: the paper's contact errs ~8-10 %."""
    ref = reference((("1-1", 30.0),), holes, 9.81)
    defl = np.linalg.norm(ref - STRAIGHT_TIP)
    err = np.linalg.norm(tip({"1-1": 30.0}, 9.81, coupled(holes)) - ref)
    assert err < {"tied": 0.005, "free": 0.01}[holes] * defl  # measured 0.16 % tied, 0.78 % free
    paper = np.linalg.norm(tip({"1-1": 30.0}, 9.81, VPOptions(contact="paper", lumping=LUMP)) - ref)
    assert paper > 5 * err  # the paper's contact solution is the error


def test_tied_refined_meets_the_tied_reference_to_0p1_mm():
    ref = reference((("1-1", 30.0),), "tied", 9.81)
    err = np.linalg.norm(tip({"1-1": 30.0}, 9.81, coupled("tied", subsegments=4)) - ref)
    assert err < 1e-4  # measured 0.031 mm


def test_rod22_30N_free_holes_within_one_percent():
    ref = reference((("2-2", 30.0),), "free", 0.0)
    err = np.linalg.norm(tip({"2-2": 30.0}, 0.0, coupled("free")) - ref)
    assert err < 0.01 * np.linalg.norm(ref - STRAIGHT_TIP)  # measured 0.65 %


def test_gravity_response_of_rod21_points_the_right_way():
    """Out of plane (rod 2-1 at 10 N): tip(g = 9.81) - tip(g = 0) against the reference.

    The reference moves the tip about 4.3 mm along -x (gravity); the paper's contact solution
    moves it +1.6 mm in x and 8.2 mm in y: its regularised least squares picks sign-alternating
    contact forces when gravity makes consecutive arcs differ (same kinematics and gravity loads
    in both VP variants, so the contact solution is the cause)."""
    ten = {"2-1": 10.0}
    key = tuple(ten.items())
    d_ref = reference(key, "tied", 9.81) - reference(key, "tied", 0.0)
    d_cpl = tip(ten, 9.81, coupled("tied")) - tip(ten, 0.0, coupled("tied"))
    cos = d_cpl @ d_ref / np.linalg.norm(d_cpl) / np.linalg.norm(d_ref)
    assert cos > 1 - 1e-4  # measured 1 - 1.1e-5
    assert abs(np.linalg.norm(d_cpl) / np.linalg.norm(d_ref) - 1) < 0.02
    assert np.linalg.norm(d_cpl - d_ref) < 1e-4  # measured 0.06 mm
    paper = VPOptions(contact="paper", lumping=LUMP)
    d_pap = tip(ten, 9.81, paper) - tip(ten, 0.0, paper)
    assert d_pap[0] > 0 > d_ref[0]  # the paper's answer: the wrong way
    assert np.linalg.norm(d_pap - d_ref) > 5e-3


# --- convergence everywhere ---------------------------------------------------------------------


@pytest.mark.parametrize("holes", ["tied", "free"])
@pytest.mark.parametrize("g", [9.81, 0.0])
def test_every_paper_case_converges(holes, g):
    for name, ten in PAPER_CASES.items():
        r = solve_static(DESIGN, LoadCase(tensions_n=ten, gravity_m_s2=g), coupled(holes))
        assert r.converged, (name, r.message)
        assert r.iterations <= 12
        assert r.residual <= 1e-9


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_table2_friction_iteration_converges(holes):
    for ten in ({"1-1": 30.0}, {"2-2": 30.0}):
        r = solve_static(DESIGN, LoadCase(tensions_n=ten), coupled(holes, friction=Friction(mu=0.22)))
        fi = r.details["friction"]
        assert r.converged and fi["converged"] and fi["iterations"] <= 15
        # geometric convergence of the contact magnitudes (the paper's Table 2: errors shrink each pass)
        H = np.array([np.sum(h) for h in fi["history_n"]])
        e = np.abs(H[:-1] - H[-1])
        # a sliding direction re-taken after the first pass (free holes, near-stick holes of
        # the unloaded rods) restarts the contraction once; from there errors shrink each pass
        k0 = 1 if fi["sign_flips"] else 0
        assert np.all(e[k0 + 1 : k0 + 4] < 0.5 * e[k0 : k0 + 3])
        rod = r.details["rods"][next(iter(ten))]
        assert rod["end_tension_n"] < 0.95 * 30.0  # friction takes tension off the rod


def test_friction_at_100N_ramps_the_friction_forces_and_converges():
    """rod 2-2 100 N, mu 0.22, gravity: the first friction update is too large a load change for
    Newton from the frictionless answer (free holes); the solve ramps the friction forces and
    reaches the paper iteration's fixed point.  Free and tied holes then agree to 1.5 mm of a
    ~250 mm tip deflection (the tied rods reference is 2.4 mm from the tied answer; the free
    rods reference does not converge on this case)."""
    load = LoadCase(tensions_n={"2-2": 100.0}, gravity_m_s2=9.81)
    out = {}
    for holes in ("free", "tied"):
        r = solve_static(DESIGN, load, coupled(holes, friction=Friction(mu=0.22)))
        assert r.converged and r.details["friction"]["converged"], r.message
        assert r.details["rods"]["2-2"]["end_tension_n"] < 0.9 * 100.0
        out[holes] = r.disk_positions_m[-1]
    assert np.linalg.norm(out["free"] - out["tied"]) < 1.5e-3
    assert out["free"][0] < -0.13


def test_friction_mu_to_zero_limit():
    ten = {"1-1": 30.0}
    t0 = tip(ten, 9.81, coupled("free"))
    t1 = tip(ten, 9.81, coupled("free", friction=Friction(mu=1e-7)))
    assert 0 < np.linalg.norm(t1 - t0) < 1e-8


def test_raise_on_failure_and_report():
    load = LoadCase(tensions_n={"2-2": 30.0})
    r = solve_static(DESIGN, load, coupled(max_iterations=1, continuation=False))
    assert not r.converged and "residual" in r.message
    with pytest.raises(ConvergenceError):
        solve_static(DESIGN, load, coupled(max_iterations=1, continuation=False, raise_on_failure=True))


# --- consistency ------------------------------------------------------------------------------


@pytest.mark.parametrize("planar", [True, False])
def test_jacobian_matches_finite_differences(planar):
    opts = coupled("free")
    sysm = coupled_system(DESIGN, opts, planar)
    load = LoadCase(tensions_n={"1-1": 20.0})
    ten = sysm.backbone_tensions(load.tension_vector(DESIGN))
    g = load.gravity_vector_m_s2
    q = np.zeros((sysm.S, 2))
    q[:4, 0], q[:, 1] = 3.0, 0.0 if planar else 0.7
    x = initial_guess(sysm, q, ten, g) + 1e-3 * np.random.default_rng(0).standard_normal(sysm.n)
    _, J = sysm.residual_and_jacobian(x, ten, g)
    cols = np.arange(sysm.n) if planar else np.random.default_rng(1).choice(sysm.n, 60, replace=False)
    h = 1e-6
    for k in cols:
        e = np.zeros(sysm.n)
        e[k] = h
        fd = (np.real(sysm.residual((x + e)[None], ten, g)[0]) - np.real(sysm.residual((x - e)[None], ten, g)[0])) / (
            2 * h
        )
        assert np.allclose(J[:, k], fd, rtol=1e-5, atol=1e-7 * np.abs(J).max())


def test_residual_is_the_potential_gradient_plus_contact_forces():
    """Energy consistency: with zero multipliers the primal rows are -dPi/dx, Pi = bending energy of
    core and rods - lumped gravity work + T x rod length in front of the guide."""
    opts = coupled("tied")
    sysm = coupled_system(DESIGN, opts, True)
    load = LoadCase(tensions_n={"1-1": 12.0, "2-2": 4.0})
    ten = sysm.backbone_tensions(load.tension_vector(DESIGN))
    g = load.gravity_vector_m_s2
    x = 0.5 * np.random.default_rng(2).standard_normal(sysm.n)
    x[sysm.len_idx[sysm.len_idx >= 0]] = 0.03 + 1e-3 * x[sysm.len_idx[sysm.len_idx >= 0]]
    x[sysm.n_primal :] = 0.0

    def potential(xx):
        q, b, gm, ell, _, _ = sysm.unpack(xx[None])
        kin, ch, h = sysm.kinematics(q, b, gm, ell)
        U = 0.5 * np.sum(sysm.core_stiff * np.sum(q[0] ** 2, -1))
        U += 0.5 * np.sum(sysm.rod_ei[:, None] * (b[0] ** 2 + gm[0] ** 2) * h[0])
        V = -np.sum(sysm.mass * (kin.p[0] @ g))
        W = np.sum(ten * np.sum(ell[0], -1))
        return float(np.real(U + V + W))

    r = np.real(sysm.residual(x[None], ten, g)[0])
    for k in range(sysm.n_primal):
        e = np.zeros(sysm.n)
        e[k] = 1e-7
        grad = (potential(x + e) - potential(x - e)) / 2e-7
        assert abs(r[k] + grad) <= 1e-6 * max(1.0, abs(grad)), k


def test_planar_path_equals_spatial_path():
    load = LoadCase(tensions_n={"1-1": 25.0, "2-2": 10.0})
    a = solve_static(DESIGN, load, coupled("free", planar=True))
    b = solve_static(DESIGN, load, coupled("free", planar=False))
    assert a.details["planar"] and not b.details["planar"]
    assert np.abs(a.disk_positions_m - b.disk_positions_m).max() < 1e-9


def test_rod12_is_rod11_rotated():
    """No gravity: rod 1-2 (hole at 120 deg) gives rod 1-1's shape rotated by 120 deg about z0."""
    a = solve_static(DESIGN, LoadCase(tensions_n={"1-1": 15.0}, gravity_m_s2=0.0), coupled("free"))
    b = solve_static(DESIGN, LoadCase(tensions_n={"1-2": 15.0}, gravity_m_s2=0.0), coupled("free"))
    c, s = np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert np.abs(a.disk_positions_m @ Rz.T - b.disk_positions_m).max() < 1e-9
    fa, fb = a.contact_forces_n["1-1"], b.contact_forces_n["1-2"]
    assert np.abs(fa @ Rz.T - fb).max() < 1e-6


def test_end_tension_and_friction_drop():
    """The end disk's reaction along its normal is T less configurational terms (m^2 / (2 E I) at
    the slope-holding guide and clamp: ~1 %); friction lowers it by the friction taken at the
    holes (Eq. (41)), to the discretisation's accuracy."""
    load = LoadCase(tensions_n={"1-1": 30.0}, gravity_m_s2=0.0)
    r0 = solve_static(DESIGN, load, coupled("free", subsegments=2))
    r1 = solve_static(DESIGN, load, coupled("free", subsegments=2, friction=Friction(mu=0.22)))
    rod0, rod1 = r0.details["rods"]["1-1"], r1.details["rods"]["1-1"]
    assert rod0["end_tension_n"] / 30.0 - 1 == pytest.approx(-0.0133, abs=3e-3)  # measured -1.33 %
    drop = rod0["end_tension_n"] - rod1["end_tension_n"]
    assert abs(drop / np.sum(rod1["friction_n"]) - 1) < 0.1  # measured 5 %
    F = r0.contact_forces_n["1-1"]
    assert F.shape == (4, 3)
    assert np.all(F[:3, 0] < 0)  # the holes push the rod (at +x) toward the axis
    assert rod0["pull_in_m"] > 0 and rod1["pull_in_m"] < rod0["pull_in_m"]


def test_default_contact_is_coupled_free_and_the_paper_contact_has_its_name():
    load = LoadCase(tensions_n={"1-1": 30.0})
    a = solve_static(DESIGN, load)
    b = solve_static(DESIGN, load, VPOptions(contact="coupled", holes="free"))
    assert np.array_equal(a.disk_positions_m, b.disk_positions_m) and a.details["holes"] == "free"
    p = solve_static(DESIGN, load, VPOptions(contact="paper"))
    assert p.converged and "holes" not in p.details and VPOptions(contact="paper").holes == "tied"
    # a changed contact takes its own hole model unless one is given
    assert VPOptions.resolve(VPOptions(), contact="paper").holes == "tied"
    assert VPOptions.resolve(VPOptions(contact="paper"), contact="coupled").holes == "free"


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kw,field",
    [
        ({"contact": "exact"}, "contact"),
        ({"holes": "loose"}, "holes"),
        ({"contact": "paper", "holes": "free"}, "holes"),
        ({"contact": "coupled", "rod_subsegments": 1}, "rod_subsegments"),
    ],
)
def test_bad_options_raise_input_error(kw, field):
    with pytest.raises(InputError) as e:
        VPOptions(**kw)
    assert e.value.field == field and isinstance(e.value, ValueError)
    assert "must be" in str(e.value) or "needs" in str(e.value)


def test_zero_stiffness_rod_is_refused():
    seg = DESIGN.segments[0]
    mat = dataclasses.replace(seg.rod.material)
    object.__setattr__(mat, "youngs_modulus_pa", 0.0)  # Material itself refuses E = 0
    seg2 = dataclasses.replace(seg, rod=dataclasses.replace(seg.rod, material=mat))
    design = dataclasses.replace(DESIGN, segments=(seg2,) + tuple(DESIGN.segments[1:]))
    with pytest.raises(InputError) as e:
        solve_static(design, LoadCase(tensions_n={"1-1": 1.0}), coupled())
    assert e.value.field == "rod" and "E J > 0" in str(e.value)


# --- heavy: sweeps and orders (pytest -m slow) ----------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("holes", ["tied", "free"])
@pytest.mark.parametrize("g", [9.81, 0.0])
def test_tension_sweeps_to_100N_converge(holes, g):
    for rod in ("1-1", "2-2"):
        for T in (40.0, 60.0, 80.0, 100.0):
            r = solve_static(DESIGN, LoadCase(tensions_n={rod: T}, gravity_m_s2=g), coupled(holes))
            assert r.converged, (rod, T, r.message)


@pytest.mark.slow
def test_tied_converges_to_the_tied_reference_with_subsegments():
    ref = reference((("1-1", 30.0),), "tied", 9.81)
    errs = [np.linalg.norm(tip({"1-1": 30.0}, 9.81, coupled("tied", subsegments=n)) - ref) for n in (1, 2, 4, 8)]
    assert errs[-1] < 3e-5 and errs[2] < 1e-4
    order = -np.polyfit(np.log([1, 2, 4, 8]), np.log(errs), 1)[0]
    assert order > 0.8


OUT_OF_PLANE = {
    "rod12-10N": {"1-2": 10.0},
    "rod12-30N": {"1-2": 30.0},
    "rod21-10N": {"2-1": 10.0},
    "rod21-30N": {"2-1": 30.0},
    "rod12-25N-rod21-10N": {"1-2": 25.0, "2-1": 10.0},
}


@pytest.mark.slow
@pytest.mark.parametrize("holes,n,floor_mm", [("tied", 1, 0.05), ("free", 2, 0.15)])
def test_every_paper_case_within_two_percent_of_the_same_hole_reference(holes, n, floor_mm):
    """2 % of the tip deflection (or ``floor_mm`` where the tip barely moves: rod 1-1 25 N with
    rod 2-2 15 N ends 2-5 mm from straight).  Free holes need 2 subsegments: at one, the core's
    constant-curvature arcs (exact for tied holes) cost 0.7-1 mm (up to 3.7 % at rod 1-1 25 N +
    rod 2-2 10 N)."""
    for g in (9.81, 0.0):
        for name, ten in PAPER_CASES.items():
            ref = reference(tuple(ten.items()), holes, g)
            err = np.linalg.norm(tip(ten, g, coupled(holes, subsegments=n)) - ref)
            assert err < max(0.02 * np.linalg.norm(ref - STRAIGHT_TIP), floor_mm * 1e-3), (name, g, err)


@pytest.mark.slow
@pytest.mark.parametrize("holes", ["tied", "free"])
def test_out_of_plane_cases_within_two_percent(holes):
    """Rod 1-2, rod 2-1 and both, with gravity: the coupled model within 2 % (measured tied
    <= 0.41 mm / 0.29 %, free <= 2.2 mm / 1.5 %: the free reference twists the core by up to
    0.024 rad, which the VP kinematics omit; the paper's contact is 0.3-16 mm off)."""
    for name, ten in OUT_OF_PLANE.items():
        ref = reference(tuple(ten.items()), holes, 9.81)
        err = np.linalg.norm(tip(ten, 9.81, coupled(holes)) - ref)
        assert err < 0.02 * np.linalg.norm(ref - STRAIGHT_TIP), (name, err)


def test_friction_direction_retaken_from_the_loaded_equilibrium_nears_the_reference():
    """rod 1-1 10 N, mu 0.22, free holes: the unloaded distal rods barely slide (|d| ~ 1e-5 m)
    and their segment-2 holes are near stick, which the paper's sign rule cannot represent
    (the exact reference's tanh law resolves it: there all four slide toward the tip).  With
    the direction re-taken once from the first friction-loaded equilibrium the tip comes within
    0.8 mm of the reference (1.24 mm with the frictionless signs; frictionless the two agree to
    0.01 mm), and the tensioned rod slides toward the base at every hole, as in the reference."""
    from fea_reference.rods import RodsOptions
    from fea_reference.rods.api import solve_static as rods_static

    load = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)
    r = solve_static(DESIGN, load, coupled("free", friction=Friction(mu=0.22)))
    ref = rods_static(DESIGN, load, RodsOptions(holes="free", mu=0.22))
    assert r.converged and r.details["friction"]["converged"]
    assert np.all(np.array(r.details["rods"]["1-1"]["sliding_displacement_m"]) > 0)
    assert np.all(np.array(ref.details["friction"]["1-1"]["displacement_m"]) > 0)
    assert np.linalg.norm(r.disk_positions_m[-1] - ref.disk_positions_m[-1]) < 0.8e-3

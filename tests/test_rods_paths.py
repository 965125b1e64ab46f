"""Planar vs spatial path, cross-check method, refinement order, VP convergence, bad input."""

import dataclasses
import functools
import math

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from vp_model import LoadCase, prototype

D = prototype()
#: the out-of-plane case of the spatial path: rod 1-2 (hole at 120 deg) at 20 N, gravity along -x0
OUT_OF_PLANE = LoadCase(tensions_n={"1-2": 20.0})


@functools.cache
def _out_of_plane(steps: int = 8, holes: str = "free"):
    """The rods reference on OUT_OF_PLANE (cached for the module: two tests share the default)."""
    r = solve_static(D, OUT_OF_PLANE, RodsOptions(holes=holes, steps_per_spacing=steps))
    assert r.converged and r.details["path"] == "spatial"
    return r


def test_planar_equals_spatial():
    load = LoadCase(tensions_n={"1-1": 30.0})
    p = solve_static(D, load, RodsOptions(holes="tied"))
    s = solve_static(D, load, RodsOptions(holes="tied", planar=False))
    assert p.details["path"] == "planar" and s.details["path"] == "spatial"
    assert p.converged and s.converged
    assert np.max(np.abs(p.disk_positions_m - s.disk_positions_m)) < 1e-9
    assert p.dofs < s.dofs


def test_rod12_is_rod11_rotated():
    """No gravity: rod 1-2 alone (hole at 120 deg) = rod 1-1 alone rotated by 120 deg about z0."""
    a = solve_static(D, LoadCase(tensions_n={"1-1": 20.0}, gravity_m_s2=0.0))
    b = solve_static(D, LoadCase(tensions_n={"1-2": 20.0}, gravity_m_s2=0.0))
    assert b.details["path"] == "spatial" and b.converged
    ang = D.rod("1-2").angle_rad
    Rz = np.array([[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0], [0, 0, 1]])
    assert np.max(np.abs(a.disk_positions_m @ Rz.T - b.disk_positions_m)) < 1e-9


def test_spatial_out_of_plane_twists_and_adaptive_integrator_agrees():
    """Rod 1-2 at 20 N with gravity along -x0: out of plane, the core twists.  The spatial
    cross-check (method="ivp": every span by adaptive DOP853 on the rotation-matrix form, not
    the Lie-group RKMK4) agrees with the shooting tip to 1e-3 mm (measured 7.8e-5 mm at 8
    steps per spacing, 5.9e-6 mm at 16)."""
    load = OUT_OF_PLANE
    r = _out_of_plane()
    twist = np.asarray(r.details["core_twist_per_span_rad"])
    assert np.max(np.abs(twist)) > 1e-5
    assert np.max(np.abs(r.details["global_force_balance_n"])) < 1e-9
    assert np.max(np.abs(r.details["global_moment_balance_n_m"])) < 1e-9
    c = solve_static(D, load, RodsOptions(method="ivp"))
    assert c.converged and c.details["path"] == "spatial"
    assert np.linalg.norm(c.tip_position_m - r.tip_position_m) < 1e-6
    assert abs(c.tip_position_m[1]) > 1e-3  # out of the x-z plane


@pytest.mark.slow
@pytest.mark.parametrize("holes", ["free", "tied"])
def test_spatial_combined_case_adaptive_integrator_agrees(holes):
    """Rod 1-2 25 N with rod 2-1 10 N (gravity): RKMK4 (8 steps) vs adaptive DOP853 on the
    rotation-matrix form to 1e-3 mm (measured 4.8e-4 / 3.1e-4 mm free / tied)."""
    load = LoadCase(tensions_n={"1-2": 25.0, "2-1": 10.0})
    a = solve_static(D, load, RodsOptions(holes=holes))
    c = solve_static(D, load, RodsOptions(holes=holes, method="ivp"))
    assert a.converged and c.converged
    assert np.linalg.norm(c.tip_position_m - a.tip_position_m) < 1e-6


@pytest.mark.parametrize("rod", ["1-1", "2-2"])
def test_methods_agree(rod):
    """Fixed-step RK4 (8 steps per spacing) and adaptive DOP853 agree to 1e-3 mm (tip)."""
    load = LoadCase(tensions_n={rod: 30.0})
    for holes in ("free", "tied"):
        a = solve_static(D, load, RodsOptions(holes=holes))
        b = solve_static(D, load, RodsOptions(holes=holes, method="ivp"))
        assert a.converged and b.converged
        assert np.linalg.norm(a.tip_position_m - b.tip_position_m) < 1e-6


def test_refinement_order():
    """Tip converges with 4th order in the RK4 step (fitted from 2, 4, 8, 16 steps per spacing)."""
    load = LoadCase(tensions_n={"2-2": 30.0})
    tips = [solve_static(D, load, RodsOptions(steps_per_spacing=n)).tip_position_m for n in (2, 4, 8, 16)]
    d = [np.linalg.norm(tips[i + 1] - tips[i]) for i in range(3)]
    orders = [math.log2(d[i] / d[i + 1]) for i in range(2)]
    assert all(3.5 < p < 4.5 for p in orders)
    assert d[-1] < 1e-6  # 8 -> 16 changes the tip by less than 1e-3 mm: 8 meets 0.01 mm


def test_spatial_refinement_order():
    """Out of plane (rod 1-2 20 N, gravity: the spatial RKMK4 shooting): the tip converges at
    4th order in the step.  Successive tip changes for 2 -> 4 -> 8 steps per spacing 1.6e-5 and
    1.1e-6 m (measured order 3.87; 8 -> 16: 7.2e-8 m, order 3.93: test_spatial_refinement_order_to_16)."""
    tips = [_out_of_plane(n).tip_position_m for n in (2, 4, 8)]
    d = [np.linalg.norm(tips[i + 1] - tips[i]) for i in range(2)]
    assert 3.7 < math.log2(d[0] / d[1]) < 4.2, d
    assert d[1] < 3e-6  # 4 -> 8 moves the tip by 1.1e-3 mm


@pytest.mark.slow
@pytest.mark.parametrize("holes", ["free", "tied"])
def test_spatial_refinement_order_to_16(holes):
    """The spatial order fitted over 2, 4, 8, 16 steps per spacing, free and tied holes (measured
    3.87 / 3.93 free, 3.91 / 3.96 tied for the two finer pairs; fitted 3.90 / 3.94), and 8 steps
    within 1e-4 mm of 16 (measured 7.2e-5 / 7.3e-5 mm)."""
    ns = np.array([2, 4, 8, 16])
    tips = [_out_of_plane(int(n), holes).tip_position_m for n in ns]
    d = np.array([np.linalg.norm(tips[i + 1] - tips[i]) for i in range(3)])
    order = -np.polyfit(np.log(ns[:-1]), np.log(d), 1)[0]
    assert abs(order - 4.0) < 0.2, (order, d)
    assert abs(math.log2(d[1] / d[2]) - 4.0) < 0.15, d
    assert d[2] < 1e-7


def _vp_tips(load, ns):
    """The VP tips (m) of the rod 1-1 cases at n subsegments (exact contact solve, regularisation 0,
    continuum-consistent lumping), each converged."""
    from vp_model import Friction, Lumping
    from vp_model import solve_static as vp_solve

    fr = Friction(mu=0, contact_regularization=0.0)
    lump = Lumping(mass="geometry", inertia="geometry", wire="tributary")
    runs = [vp_solve(D, load, contact="paper", subsegments=n, friction=fr, lumping=lump) for n in ns]
    assert all(r.converged for r in runs)
    return np.array([r.tip_position_m for r in runs])


def test_vp_converges_to_a_limit_near_the_tied_reference_up_to_n16():
    """The default run's counterpart of the next test (its n = 32 solves take 2/3 of its time):
    n = 1, 2, 4, 8, 16.  Gravity only, order 2 to the reference; under tension the VP converges in
    itself at order 2, approaches the reference up to n = 8, and its limit (Richardson of 8 and
    16: measured 3.5378e-6 / 2.1331e-5 / 6.1613e-5 m at 10 / 20 / 30 N, the same as of 16 and 32
    to 1e-10 m) is not the reference: > 100 times the change of the Richardson estimate from
    (4, 8) to (8, 16) (measured 2.1e-9 / 1.9e-8 / 6.8e-8 m, the limit >= 911 times it)."""
    ns = (1, 2, 4, 8, 16)
    g_ref = solve_static(D, LoadCase(), RodsOptions(holes="tied", steps_per_spacing=16)).tip_position_m
    g = np.linalg.norm(_vp_tips(LoadCase(), (4, 8, 16)) - g_ref, axis=1)
    assert g[2] < 1e-7 and 1.8 < math.log2(g[0] / g[1]) < 2.3 and 1.8 < math.log2(g[1] / g[2]) < 2.3
    limits = []
    for T in (10.0, 20.0, 30.0):
        load = LoadCase(tensions_n={"1-1": T})
        ref = solve_static(D, load, RodsOptions(holes="tied", steps_per_spacing=16)).tip_position_m
        tips = _vp_tips(load, ns)
        dist = np.linalg.norm(tips - ref, axis=1)
        steps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
        assert np.all(np.diff(dist[:4]) < 0)  # n = 1, 2, 4, 8 approach the reference
        orders = np.log2(steps[:-1] / steps[1:])
        assert np.all(orders[1:] > 1.9) and np.all(orders[1:] < 2.1)  # the VP converges (order 2)
        rich, rich_before = (4 * tips[-1] - tips[-2]) / 3, (4 * tips[-2] - tips[-3]) / 3
        limit = np.linalg.norm(rich - ref)
        assert limit > 100 * np.linalg.norm(rich - rich_before)  # ... but not to the reference
        limits.append(limit)
    assert 3.0e-6 < limits[0] < 4.0e-6 and 1.9e-5 < limits[1] < 2.3e-5 and 5.6e-5 < limits[2] < 6.6e-5


@pytest.mark.slow
def test_vp_converges_to_a_limit_near_the_tied_reference():
    """VP (exact contact solve, regularisation 0, continuum-consistent lumping: geometry masses
    and inertia, tributary wire) with n = 1, 2, 4, 8, 16, 32 subsegments against the tied
    reference on the rod 1-1 cases with gravity.

    Finding (measured): gravity only, the VP converges to the reference at order 2 (distance
    0.0141, 0.0035, 0.00087, 0.00021, 0.000046 mm for n = 1..16: the 0.3 mm offset of the
    default Table-1 lumping is gone).  Under tension the VP converges in itself at order 2
    (successive changes 0.20, 0.050, 0.012, 0.0031, 0.00077 mm at 10 N) and its distance to
    the tied reference falls monotonically up to n = 8 (at 30 N: 2.50, 0.577, 0.114, 0.040
    mm), but its limit (Richardson of 16 and 32) stays 0.0035 / 0.021 / 0.062 mm from the
    reference at 10 / 20 / 30 N, growing faster than T^2: the VP's rod length
    L (1 - beta x_j) (Eq. (42)) is exact only to first order in kappa r_h, while the exact tied
    rods follow their own offset paths (the segment-1 curvature deviates from the continuum
    formula by -9.8e-4 relative at 30 N, see test_tied_no_gravity_segment1_arc).  The plateau is
    the VP's kinematic model, 0.07 % of the 90 mm tip deflection at 30 N."""
    from vp_model import Friction, Lumping
    from vp_model import solve_static as vp_solve

    fr = Friction(mu=0, contact_regularization=0.0)
    lump = Lumping(mass="geometry", inertia="geometry", wire="tributary")
    ns = (1, 2, 4, 8, 16, 32)
    g_ref = solve_static(D, LoadCase(), RodsOptions(holes="tied", steps_per_spacing=16)).tip_position_m
    g = [
        np.linalg.norm(
            vp_solve(D, LoadCase(), contact="paper", subsegments=n, friction=fr, lumping=lump).tip_position_m - g_ref
        )
        for n in (4, 8, 16)
    ]
    assert g[2] < 1e-7 and 1.8 < math.log2(g[0] / g[1]) < 2.3 and 1.8 < math.log2(g[1] / g[2]) < 2.3
    limits = []
    for T in (10.0, 20.0, 30.0):
        load = LoadCase(tensions_n={"1-1": T})
        ref = solve_static(D, load, RodsOptions(holes="tied", steps_per_spacing=16)).tip_position_m
        runs = [vp_solve(D, load, contact="paper", subsegments=n, friction=fr, lumping=lump) for n in ns]
        assert all(r.converged for r in runs)
        tips = np.array([r.tip_position_m for r in runs])
        dist = np.linalg.norm(tips - ref, axis=1)
        steps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
        assert np.all(np.diff(dist[:4]) < 0)  # n = 1, 2, 4, 8 approach the reference
        orders = np.log2(steps[:-1] / steps[1:])
        assert np.all(orders[1:] > 1.9) and np.all(orders[1:] < 2.1)  # the VP converges (order 2)
        limit = np.linalg.norm((4 * tips[-1] - tips[-2]) / 3 - ref)
        assert limit > 5 * abs(steps[-1]) / 3  # ... but not to the reference
        limits.append(limit)
    assert 3.0e-6 < limits[0] < 4.0e-6 and 1.9e-5 < limits[1] < 2.3e-5 and 5.6e-5 < limits[2] < 6.6e-5


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"holes": "glued"}, "holes"),
        ({"tol": -1.0}, "tol"),
        ({"tension_at": "motor"}, "tension_at"),
        ({"mu": -0.2}, "mu"),
        ({"mu": float("nan")}, "mu"),
        ({"steps_per_spacing": 0}, "steps_per_spacing"),
        ({"method": "fem"}, "method"),
        ({"continuation_steps": ()}, "continuation_steps"),
        ({"elements_per_spacing": 1}, "elements_per_spacing"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"planar": "yes"}, "planar"),
    ],
)
def test_bad_options(kw, field):
    """Bad options raise InputError (a ValueError) naming the field and its allowed range."""
    from vp_model.results import InputError

    with pytest.raises(InputError, match=field) as e:
        RodsOptions(**kw)
    assert e.value.field == field and "must be" in str(e.value)


def test_zero_stiffness_rod_rejected():
    from vp_model.design import Material, Wire

    with pytest.raises(ValueError, match="diameter_m"):
        Wire(diameter_m=0.0, material=D.segments[0].rod.material)
    soft = dataclasses.replace(D.segments[0].rod.material)
    object.__setattr__(soft, "youngs_modulus_pa", 0.0)  # bypass the design's own check
    wire = Wire(diameter_m=1.04e-3, material=soft)
    bad = D.replace(segments=(dataclasses.replace(D.segments[0], rod=wire),) + D.segments[1:])
    with pytest.raises(ValueError, match="rod.bending_stiffness_n_m2"):
        solve_static(bad, LoadCase())
    assert isinstance(Material, type)


def test_planar_forced_on_spatial_case_rejected():
    with pytest.raises(ValueError, match="planar"):
        solve_static(D, LoadCase(tensions_n={"1-2": 5.0}), RodsOptions(planar=True))


def test_not_converged_is_reported_and_raises():
    from vp_model.results import ConvergenceError

    o = RodsOptions(max_iterations=1, continuation_steps=(1,))
    r = solve_static(D, LoadCase(tensions_n={"2-2": 30.0}), o)
    assert not r.converged and "iterations" in r.message and "residual" in r.message
    with pytest.raises(ConvergenceError) as e:
        solve_static(D, LoadCase(tensions_n={"2-2": 30.0}), dataclasses.replace(o, raise_on_failure=True))
    assert e.value.iterations >= 1 and e.value.residual > 0


@pytest.mark.parametrize(
    "tensions, o", [({"1-1": 30.0}, {}), ({"2-2": 15.0}, {"method": "energy"}), ({"1-2": 20.0}, {})]
)
def test_rendering_data(tensions, o):
    """details["backbones_m"]: a base-frame polyline per backbone (core from the clamp to the tip,
    each rod from the base plate to its end disk, several points per span) passing through
    every hole point disk centre + R @ hole_local_m, with R = details["disk_rotations"] (columns
    disk x, y, normal: orthonormal, the normal along the core tangent)."""
    same = (tensions, o) == (dict(OUT_OF_PLANE.tensions_n), {})
    r = _out_of_plane() if same else solve_static(D, LoadCase(tensions_n=tensions), RodsOptions(**o))
    assert r.converged
    R = np.asarray(r.details["disk_rotations"])
    assert R.shape == (D.n_disks, 3, 3)
    assert np.max(np.abs(np.einsum("kji,kjl->kil", R, R) - np.eye(3))) < 1e-12
    lines = r.details["backbones_m"]
    core = lines["core"]
    assert np.allclose(core[0], 0.0) and np.linalg.norm(core[-1] - r.tip_position_m) < 1e-12
    assert set(lines) == {"core"} | {rod.name for rod in D.rods}
    for rod in D.rods:
        line = lines[rod.name]
        assert line.shape[1] == 3 and len(line) >= 4 * rod.termination_disk + 1
        assert np.linalg.norm(line[0] - np.array(rod.hole_local_m)) < 1e-12  # starts at the plate
        holes = r.disk_positions_m[: rod.termination_disk] + R[: rod.termination_disk] @ np.array(rod.hole_local_m)
        gap = np.min(np.linalg.norm(line[None, :, :] - holes[:, None, :], axis=2), axis=1)
        assert np.max(gap) < 1e-9
        assert r.contact_forces_n[rod.name].shape == (rod.termination_disk, 3)

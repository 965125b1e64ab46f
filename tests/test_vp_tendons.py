"""The VP model with tendons and tip loads (issue 23): :mod:`vp_model.tendons` in statics, dynamics, modes.

Checks that could fail: the tendon's frame wrenches are exactly -T dL/dq (its path length's
derivative, by the complex step); the compiled spatial kernel equals the numpy path; a single
segment with one tendon bends to the discrete closed form (every span alike) and tends to the
continuum arc T r / (E I) with the predicted O(h^2) deviation; symmetry and superposition on the
Rao et al. (2021) robot; the tip force converges to the linear cantilever at O(h^2) and a tip
moment gives exactly M / (E I); bad input is refused at every entry point; a tendon step conserves
energy to the integrator's own balance and the modes about a tendon-loaded rest state are stable.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from vp_model import InputError, LoadCase, TensionInput, VPOptions, backend, simulate, solve_modes, solve_static
from vp_model.design import ABS, Disk, RobotDesign, Segment, Tendon
from vp_model.loads import elastic_forces
from vp_model.model import cached_model
from vp_model.shipped import rao2021
from vp_model.statics.literal import solve_static_literal
from vp_model.tendons import tendon_forces, tendon_layout, tendon_lengths

PAPER = VPOptions(contact="paper", tol=1e-12)
H = 1e-20  # complex step
RAO = rao2021()
EI = RAO.segments[0].core.bending_stiffness_n_m2
HAVE_NUMBA = backend.numba_importable()[0]


def one_segment(angle: float = math.pi / 2, r: float = 0.01, n: int = 10, h: float = 0.02) -> RobotDesign:
    """One segment of the benchmark robot (NiTi core, massless disks) with one tendon."""
    s0 = RAO.segments[0]
    seg = Segment(n_disks=n, disk_spacing_m=h, core=s0.core, rod=s0.rod, disk=s0.disk, n_rods=0)
    return RobotDesign(segments=(seg,), name="one segment", tendons=(Tendon("1-1", 1, angle, r),))


def small_robot(angle: float = 0.0) -> RobotDesign:
    """Four ABS disks on the benchmark's core, one tendon at 6 mm: a fast dynamic system."""
    s0 = RAO.segments[0]
    disk = Disk(diameter_m=0.02, thickness_m=0.003, material=ABS)
    seg = Segment(n_disks=4, disk_spacing_m=0.02, core=s0.core, rod=s0.rod, disk=disk, n_rods=0)
    return RobotDesign(segments=(seg,), name="small tendon robot", tendons=(Tendon("1-1", 1, angle, 0.006),))


def no_g(**kw) -> LoadCase:
    return LoadCase(gravity_m_s2=0.0, **kw)


def helical() -> RobotDesign:
    """One segment with a helical tendon (eyelets turning 30 degrees per disk) and a straight one."""
    s0 = RAO.segments[0]
    seg = Segment(n_disks=6, disk_spacing_m=0.02, core=s0.core, rod=s0.rod, disk=s0.disk, n_rods=0)
    holes = tuple((0.008 * math.cos(k * math.pi / 6), 0.008 * math.sin(k * math.pi / 6)) for k in range(6))
    tendons = (Tendon("1-1", 1, holes_m=holes), Tendon("1-2", 1, 2.0, 0.01, termination_disk=4))
    return RobotDesign(segments=(seg,), name="helical", tendons=tendons)


# --- (1) the wrench route is the virtual work of the path length -----------------------------------------
@pytest.mark.parametrize("which", ["rao2021", "helical"])
def test_tendon_and_tip_wrenches_are_the_gradients_of_their_potentials(which):
    design = RAO if which == "rao2021" else helical()
    model = cached_model(design, 2)
    S = model.n_frames
    q = np.random.default_rng(3).normal(size=(S, 2)) * 2.0  # 1/m: a general spatial pose
    ten = {"1-1": 4.0, "2-3": 1.5} if which == "rao2021" else {"1-1": 4.0, "1-2": 1.5}
    load = no_g(tensions_n=ten, tip_force_n=(0.2, -0.1, 0.3)).bind(design)
    from vp_model.contact import Friction

    Q = model.generalised_forces(q, load, Friction(), planar=False) - elastic_forces(model.frames, q)
    lanes = q[None] + 1j * H * np.eye(2 * S).reshape(2 * S, S, 2)
    kin = model.kinematics(lanes)
    dL = np.imag(tendon_lengths(tendon_layout(model.frames), kin)) / H  # (2S, K)
    dtip = np.imag(kin.p[:, -1, :]) / H @ load.tip_force_n  # d(F . p_tip)/dq
    Q_pot = (-dL @ load.tendon_tensions + dtip).reshape(S, 2)
    assert np.max(np.abs(Q - Q_pot)) <= 1e-12 * np.max(np.abs(Q_pot))


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not importable")
@pytest.mark.parametrize("which", ["rao2021", "helical"])
def test_compiled_static_kernel_equals_the_numpy_path_with_tendons_tip_and_friction(which):
    design = RAO if which == "rao2021" else helical()
    ten = {"1-2": 5.0, "2-1": 2.0} if which == "rao2021" else {"1-1": 3.0, "1-2": 1.0}
    load = no_g(tensions_n=ten, tip_force_n=(0.1, 0.0, -0.2), tip_moment_n_m=(0.0, 0.01, 0.003))
    opts = VPOptions(contact="paper", tendon_mu=0.3, torsion=False)  # the model the kernels implement
    a = solve_static(design, load, opts, backend="numpy")
    b = solve_static(design, load, opts, backend="numba")
    assert a.converged and b.converged
    assert b.backend["ran"] == "numba" and a.backend["ran"] == "numpy"
    assert np.max(np.abs(a.disk_positions_m - b.disk_positions_m)) < 1e-12
    ta, tb = a.details["tendons"]["tendons"]["1-2"], b.details["tendons"]["tendons"]["1-2"]
    assert (
        ta["end_tension_n"] == pytest.approx(tb["end_tension_n"], rel=1e-12)
        and tb["end_tension_n"] < 0.999 * ta["tension_n"]
    )


def test_eyelet_friction_follows_the_capstan_law():
    """End tension T exp(-mu sum theta) from the solved geometry; friction bends less; the tendon's
    forces on the disks sum to the pull of its first segment (-T u_1, static balance of the string)."""
    T, mu = 3.0, 0.2
    free = solve_static(RAO, no_g(tensions_n={"1-1": T}), PAPER)
    fric = solve_static(RAO, no_g(tensions_n={"1-1": T}), PAPER, tendon_mu=mu)
    model = cached_model(RAO, 1)
    kin = model.kinematics(fric.curvatures_per_m)
    F, Ts, X = tendon_forces(tendon_layout(model.frames), kin, 0, T, mu)
    u = np.diff(X, axis=0)
    u /= np.linalg.norm(u, axis=1)[:, None]
    wrap = np.arccos(np.clip(np.sum(u[:-1] * u[1:], axis=1), -1, 1)).sum()
    end = fric.details["tendons"]["tendons"]["1-1"]["end_tension_n"]
    assert end == pytest.approx(T * math.exp(-mu * wrap), rel=1e-6)  # theta smoothed below 1e-8 rad
    assert end < T and free.details["tendons"]["tendons"]["1-1"]["end_tension_n"] == T
    assert np.allclose(F.sum(0), -T * u[0], atol=1e-12)
    assert 0 < fric.tip_position_m[1] < free.tip_position_m[1]


# --- (2) one segment, one tendon: the closed forms ----------------------------------------------------------
def _discrete_curvature(T: float, r: float, h: float) -> float:
    """The VP's exact equilibrium of one span (every span alike): E I k h = -T dC/dk with C(k) =
    2 (1/k - r) sin(k h / 2) the chord between the span's two eyelets."""

    def g(k):
        return EI * k * h + T * (-2 / k**2 * math.sin(k * h / 2) + (1 / k - r) * h * math.cos(k * h / 2))

    k0 = T * r / EI
    return brentq(g, 0.5 * k0, 2.0 * k0, xtol=1e-15, rtol=1e-15)


@pytest.mark.parametrize("T", [0.05, 0.3, 1.5])
def test_single_segment_bends_towards_the_tendon_to_the_closed_form(T):
    r, h, angle = 0.01, 0.02, math.radians(40.0)
    res = solve_static(one_segment(angle, r, 10, h), no_g(tensions_n={"1-1": T}), PAPER)
    assert res.converged
    q = res.curvatures_per_m
    k = np.hypot(q[:, 0], q[:, 1])
    k_exact = _discrete_curvature(T, r, h)
    assert np.max(np.abs(k / k_exact - 1)) < 1e-9  # constant curvature: the discrete closed form
    direction = q / k[:, None]
    assert np.allclose(direction, [math.cos(angle), math.sin(angle)], atol=1e-10)  # towards the tendon
    # the continuum arc T r / (E I): deviation k0 h^2 / (12 r) - (k0 h)^2 / 8 + O(k0^2 h^4 / r^2)
    k0 = T * r / EI
    dev = k.mean() / k0 - 1
    pred = k0 * h * h / (12 * r) - (k0 * h) ** 2 / 8
    assert abs(dev - pred) <= 0.02 * abs(pred) + (k0 * h * h / r) ** 2


def test_single_segment_tends_to_the_continuum_arc_at_second_order_in_the_spacing():
    T, r = 1.0, 0.01
    k0 = T * r / EI
    dev = []
    for n, h in ((5, 0.04), (10, 0.02), (20, 0.01)):  # the same 0.2 m segment, finer disks
        res = solve_static(one_segment(0.0, r, n, h), no_g(tensions_n={"1-1": T}), PAPER)
        dev.append(res.curvatures_per_m[:, 0].mean() / k0 - 1)
    ratios = np.array(dev[:-1]) / np.array(dev[1:])
    assert np.all((ratios > 3.8) & (ratios < 4.2)), ratios


# --- (3) symmetry and superposition on the benchmark robot --------------------------------------------------
def test_tendon_11_bends_the_rao2021_robot_in_the_yz_plane():
    res = solve_static(RAO, no_g(tensions_n={"1-1": 4.0}), PAPER)
    p = res.disk_positions_m
    assert res.converged and not res.details["planar"]
    assert np.max(np.abs(p[:, 0])) <= 1e-13 * np.max(np.abs(p[:, 1]))
    assert p[-1, 1] > 0.1  # towards +y, tendon 1-1's side (m)
    assert np.max(np.abs(res.curvatures_per_m[10:])) < 1e-12  # segment 2 carries no moment: straight


def test_three_tendons_cancel_and_two_superpose_at_small_load():
    straight = solve_static(RAO, no_g(tensions_n={"1-1": 2.0, "1-2": 2.0, "1-3": 2.0}), PAPER)
    assert np.allclose(straight.tip_position_m, [0.0, 0.0, RAO.length_m], atol=1e-12)
    errs = []
    for T in (0.02, 0.04):
        u2 = solve_static(RAO, no_g(tensions_n={"1-2": T}), PAPER).tip_position_m
        u3 = solve_static(RAO, no_g(tensions_n={"1-3": T}), PAPER).tip_position_m
        both = solve_static(RAO, no_g(tensions_n={"1-2": T, "1-3": T}), PAPER).tip_position_m
        tip0 = np.array([0.0, 0.0, RAO.length_m])
        lin = (u2 - tip0) + (u3 - tip0)
        assert abs(both[0]) < 1e-14 and both[1] < 0  # the pair pulls towards -y (-30 and 210 degrees)
        errs.append(np.linalg.norm(both - tip0 - lin) / np.linalg.norm(both - tip0))
    assert errs[0] < 0.02 and 1.6 < errs[1] / errs[0] < 2.4, errs  # quadratic nonlinearity


# --- (4) tip loads --------------------------------------------------------------------------------------
def test_tip_force_converges_to_the_linear_cantilever():
    P = 1e-4  # N: P L^2 / E I = 1.6e-3, the elastica's correction ~1e-6 relative
    lin = P * RAO.length_m**3 / (3 * EI)
    errs = []
    for n in (1, 2, 4):
        res = solve_static(RAO, no_g(tip_force_n=(P, 0.0, 0.0)), PAPER, subsegments=n)
        assert res.converged and res.tip_position_m[1] == 0.0
        errs.append(res.tip_position_m[0] / lin - 1)
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), (errs, ratios)
    assert abs(errs[-1]) < 5e-5


def test_tip_moment_gives_the_exact_constant_curvature():
    M = 2e-3  # N m: 0.079 rad over the robot
    res = solve_static(RAO, no_g(tip_moment_n_m=(-M, 0.0, 0.0)), PAPER)
    q = res.curvatures_per_m
    assert np.allclose(q[:, 0], 0.0, atol=1e-14) and np.allclose(q[:, 1], M / EI, rtol=1e-10)


# --- (5) bad input, at every entry point ------------------------------------------------------------------
ENTRY_POINTS = {
    "static paper": lambda d, ld, **kw: solve_static(d, ld, VPOptions(contact="paper", **kw)),
    "static coupled": lambda d, ld, **kw: solve_static(d, ld, VPOptions(contact="coupled", **kw)),
    "modes paper": lambda d, ld, **kw: solve_modes(d, ld, 2, VPOptions(contact="paper", **kw)),
    "modes coupled": lambda d, ld, **kw: solve_modes(d, ld, 2, VPOptions(contact="coupled", **kw)),
    "simulate paper": lambda d, ld, **kw: simulate(d, ld, 0.004, options=VPOptions(contact="paper", **kw)),
    "simulate coupled": lambda d, ld, **kw: simulate(d, ld, 0.004, options=VPOptions(contact="coupled", **kw)),
}


@pytest.mark.parametrize("entry", list(ENTRY_POINTS))
def test_pushing_or_unknown_tendons_are_refused_at_every_entry_point(entry):
    fn = ENTRY_POINTS[entry]
    d = small_robot(math.pi / 2)
    with pytest.raises(InputError, match="only pull") as e:
        fn(d, no_g(tensions_n={"1-1": -1.0}))
    assert e.value.field == "tensions_n"
    with pytest.raises(InputError, match="unknown rod") as e:
        fn(d, no_g(tensions_n={"1-4": 1.0}))
    assert e.value.field == "tensions_n"
    with pytest.raises(InputError) as e:  # tendon 1-1 at 90 degrees leaves the x-z plane
        fn(d, no_g(tensions_n={"1-1": 1.0}), planar=True)
    assert e.value.field == "planar"


def test_other_bad_tendon_inputs_are_refused():
    d = small_robot()
    with pytest.raises(InputError) as e:
        VPOptions(tendon_mu=-0.1)
    assert e.value.field == "tendon_mu"
    with pytest.raises(InputError, match="only pull"):
        simulate(d, no_g(), 0.004, tension=TensionInput.step({"1-1": -1.0}))
    with pytest.raises(InputError, match="vp-literal"):  # the literal transcription has no tendons
        solve_static_literal(d, no_g(tensions_n={"1-1": 1.0}))
    with pytest.raises(InputError, match="vp-literal"):
        solve_static_literal(d, no_g(tip_force_n=(0.1, 0.0, 0.0)))


# --- every entry point includes them ------------------------------------------------------------------------
def test_every_entry_point_includes_the_tendons_and_the_tip_load():
    """Static, modes and dynamics, paper and coupled contact (no rods: the same model), on a spatial load."""
    d = small_robot(math.pi / 2)
    load = no_g(tensions_n={"1-1": 1.0}, tip_force_n=(0.05, 0.0, 0.0))
    ref = solve_static(d, load, PAPER)
    assert ref.converged and ref.tip_position_m[0] > 1e-4 and ref.tip_position_m[1] > 1e-3
    for contact in ("paper", "coupled"):
        st = ENTRY_POINTS[f"static {contact}"](d, load)
        assert st.converged and np.allclose(st.tip_position_m, ref.tip_position_m, atol=1e-10), contact
        md = ENTRY_POINTS[f"modes {contact}"](d, load)
        assert md.stable
        q_eq = np.stack([md.details["beta_eq"], md.details["gamma_eq"]], -1)
        assert np.allclose(q_eq, ref.curvatures_per_m, atol=1e-8), contact  # the loaded rest state
        run = ENTRY_POINTS[f"simulate {contact}"](d, load)
        assert run.success and run.tension_work_j[-1] > 0  # the tendon and the tip force did work
        assert run.disk_positions_m[-1, -1, 1] > 1e-4  # moving towards the tendon
        for r in (st, md, run):
            if r.backend["requested"] == "auto" and HAVE_NUMBA and r.backend["ran"] == "numpy":
                note = r.details["backend_note"]  # the numpy path, said: the tendons' or the twist's
                assert "tendon" in note or "torsion" in note, note


def test_the_rao2021_robot_without_rods_solves_with_the_coupled_contact():
    load = no_g(tensions_n={"1-1": 4.0, "2-2": 1.0})
    a = solve_static(RAO, load, VPOptions(contact="coupled"))
    b = solve_static(RAO, load, VPOptions(contact="paper"))
    assert a.converged and a.contact_forces_n == {} and a.details["tendons"]["tendons"]["1-1"]["pull_in_m"] > 0
    assert np.allclose(a.disk_positions_m, b.disk_positions_m, atol=1e-10)


# --- (6) dynamics and modes -------------------------------------------------------------------------------
def test_tendon_step_conserves_energy_and_its_modes_are_stable():
    d = small_robot()  # tendon in the x-z plane: the planar general chain
    T = 1.0
    run = simulate(d, no_g(tensions_n={"1-1": T}), 0.05, options=VPOptions(contact="paper"))
    assert run.success and run.planar
    last = run.details["energy_control"]["runs"][-1]
    assert last["balance_relative_steps"] < 1e-3  # the scheme's own balance (energy_tol), with the tendon's work
    model = cached_model(d, 1)
    lay = tendon_layout(model.frames)
    L = tendon_lengths(lay, model.kinematics(run.q))[:, 0]
    assert run.tension_work_j == pytest.approx(T * (L[0] - L), abs=1e-12)  # W = T x drawn-in length
    assert np.max(run.kinetic_j) > 0.1 * run.tension_work_j.max()  # it moved: the balance is not trivial
    modes = solve_modes(d, no_g(tensions_n={"1-1": T}), 4, VPOptions(contact="paper"))
    assert modes.stable and np.all(np.isfinite(modes.frequencies_hz)) and modes.frequencies_hz[0] > 1.0
    assert modes.details["stiffness_asymmetry"] < 1e-9  # frictionless tendon: conservative, symmetric K


def test_a_tendon_step_later_in_the_run_waits_for_its_time():
    d = small_robot()
    run = simulate(
        d, no_g(), 0.02, options=VPOptions(contact="paper"), tension=TensionInput.step({"1-1": 1.0}, t_start_s=0.01)
    )
    before = run.t < 0.01 - 1e-12
    assert run.success and np.max(np.abs(run.q[before])) == 0.0
    assert np.max(np.abs(run.q[~before])) > 0.0 and run.tension_work_j[-1] > 0

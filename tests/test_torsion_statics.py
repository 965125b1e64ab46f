"""The VP statics with the core's twist (issue 22): both contact models, rods and tendons.

Checks that could fail: a tip moment about the axis twists a straight robot by exactly
M sum(L / G J) with the paper contact (whose rods carry no twist stiffness), and by less with the
coupled contact, whose rods resist it by bending (the ratio tends to 1 as the rods go soft); a
core made 1e6 times stiffer in torsion gives the torsion-free answer; a planar load does not
twist; mirror loads give mirror answers and opposite twists; the complex-step Jacobians equal
central differences of the residuals on the torsion path; a rod-free tendon robot bent out of
plane twists alike with both contacts; and the coupled VP converges to the rods reference (a
robot that twists) where the torsion-free VP stays ~2 mm off.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from vp_model import InputError, LoadCase, VPOptions, backend, prototype, solve_static
from vp_model.coupled import coupled_system
from vp_model.design import RobotDesign
from vp_model.model import cached_model
from vp_model.shipped import rao2021
from vp_model.statics.twist import swing_twist_angle

DESIGN = prototype()
SMALL = RobotDesign(segments=(DESIGN.segments[0],), name="prototype segment 1")  # 4 disks, 3 rods
PAPER = VPOptions(contact="paper", backend="numpy")
COUPLED = VPOptions(contact="coupled", backend="numpy")
MZ = 0.01  # N m
TWIST = LoadCase(gravity_m_s2=0.0, tip_moment_n_m=(0.0, 0.0, MZ))
CASE_21 = LoadCase(tensions_n={"2-1": 30.0})  # rod 2-1 30 N with gravity (-x): spatial
HAVE_NUMBA = backend.numba_importable()[0]


def with_wire(design: RobotDesign, part: str, **material) -> RobotDesign:
    """``design`` with the material of every segment's ``part`` ("core" or "rod") changed."""
    segs = []
    for s in design.segments:
        w = getattr(s, part)
        segs.append(
            dataclasses.replace(
                s, **{part: dataclasses.replace(w, material=dataclasses.replace(w.material, **material))}
            )
        )
    return dataclasses.replace(design, segments=tuple(segs))


def bare_core_twist(design: RobotDesign, n: int) -> float:
    fr = cached_model(design, n).frames
    return MZ * float(np.sum(fr.lengths_m / fr.core_gj))


@functools.cache
def solved(which: str, tensions: tuple = (("2-1", 30.0),), g: float = 9.81, n: int = 1, torsion=None):
    opts = dataclasses.replace(PAPER if which == "paper" else COUPLED, subsegments=n, torsion=torsion)
    r = solve_static(DESIGN, LoadCase(tensions_n=dict(tensions), gravity_m_s2=g), opts)
    assert r.converged, r.message
    return r


# --- closed forms ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2])
def test_paper_contact_twists_a_straight_robot_by_the_closed_form(n):
    r = solve_static(DESIGN, TWIST, dataclasses.replace(PAPER, subsegments=n))
    exact = bare_core_twist(DESIGN, n)  # 0.2587 rad
    assert r.converged and r.details["torsion"] and r.dofs == 3 * 8 * n
    assert r.details["tip_twist_rad"] == pytest.approx(exact, rel=1e-12)
    assert r.details["tip_swing_twist_rad"] == pytest.approx(exact, rel=1e-12)  # straight: the same angle
    assert np.allclose(r.details["twist_per_m"], MZ / cached_model(DESIGN, n).frames.core_gj, rtol=1e-12)
    assert np.abs(r.curvatures_per_m).max() < 1e-12 and r.curvatures_per_m.shape == (8 * n, 2)
    assert np.abs(r.tip_position_m - [0, 0, 0.24]).max() < 1e-15


def test_coupled_rods_resist_the_twist_and_stop_when_they_go_soft():
    """The disks' rotation moves the holes tangentially and the rods bend to follow them (the rods
    carry no twist themselves): measured 1.600 times the bare core's stiffness at n = 1, 1.579 at
    n = 2; rods 1e6 times softer: 1 + 1.3e-6."""
    exact = bare_core_twist(DESIGN, 1)
    r = solve_static(DESIGN, TWIST, COUPLED)
    soft = solve_static(with_wire(DESIGN, "rod", youngs_modulus_pa=210e3), TWIST, COUPLED)
    assert r.converged and soft.converged and r.details["torsion"]
    ratio, ratio_soft = exact / r.details["tip_twist_rad"], exact / soft.details["tip_twist_rad"]
    assert 1.55 < ratio < 1.65
    assert 0 < ratio_soft - 1 < 1e-5
    assert np.abs(r.tip_position_m - [0, 0, 0.24]).max() < 1e-15


def test_a_core_stiff_in_torsion_gives_the_torsion_free_answer():
    """G J x 1e6: the twist falls 1e6 times and the tip moves to the torsion-free one (measured: the
    torsion's tip change 0.074 % -> 7.8e-10 relative (paper contact), 0.87 % -> 2.4e-8 (coupled))."""
    G = DESIGN.segments[0].core.material.shear_modulus_pa
    stiff = with_wire(DESIGN, "core", given_shear_modulus_pa=1e6 * G)
    for opts in (PAPER, COUPLED):
        on = solve_static(stiff, CASE_21, opts)
        off = solve_static(stiff, CASE_21, dataclasses.replace(opts, torsion=False))
        normal = solved(opts.contact)
        assert on.converged and off.converged and not off.details["torsion"]
        tip = np.linalg.norm(off.tip_position_m)
        effect = np.linalg.norm(normal.tip_position_m - off.tip_position_m) / tip
        assert effect > 5e-4  # the twist matters at the actual G J
        assert np.linalg.norm(on.tip_position_m - off.tip_position_m) / tip < 1e-5 * effect
        assert abs(on.details["tip_twist_rad"]) < 1e-5 * abs(normal.details["tip_twist_rad"])


# --- planar loads and symmetry ---------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["paper", "coupled"])
def test_a_planar_load_does_not_twist(which):
    """Rod 1-1 (hole on +x) with gravity along -x: the planar answer is the same with torsion on or
    off, and the spatial solve with torsion finds no twist and the planar tip."""
    opts = PAPER if which == "paper" else COUPLED
    load = LoadCase(tensions_n={"1-1": 10.0})
    on, off = solve_static(DESIGN, load, opts), solve_static(DESIGN, load, opts, torsion=False)
    spatial = solve_static(DESIGN, load, opts, planar=False)
    assert on.details["planar"] and not on.details["torsion"] and on.dofs == off.dofs
    assert np.array_equal(on.disk_positions_m, off.disk_positions_m)
    assert not spatial.details["planar"] and spatial.details["torsion"]
    assert np.abs(spatial.details["twist_per_m"]).max() < 1e-10
    assert np.abs(spatial.disk_positions_m - on.disk_positions_m).max() < 1e-10


@pytest.mark.parametrize("which", ["paper", "coupled"])
def test_mirror_rods_give_mirror_tips_and_opposite_twists(which):
    """Rods 2-1 (hole y > 0) and 2-3 (its mirror image about the x-z plane), gravity along -x."""
    a = solved(which, (("2-1", 20.0),))
    b = solved(which, (("2-3", 20.0),))
    mirror = np.diag([1.0, -1.0, 1.0])
    assert np.abs(b.disk_positions_m - a.disk_positions_m @ mirror).max() < 1e-10
    assert np.abs(a.details["twist_per_m"] + b.details["twist_per_m"]).max() < 1e-10
    assert abs(a.details["tip_twist_rad"]) > 1e-4  # a twist there is (measured 4.8e-4 / 1.8e-2 rad)


# --- Jacobians -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("contacts", [False, True])
def test_paper_residual_complex_step_derivative_equals_central_differences(contacts):
    """The Newton Jacobian of the torsion path (complex step, 3 S lanes) at a twisted, bent state
    with rod tensions, gravity and a tip load.  With the contact forces the least squares' Tikhonov
    weight is frozen in the complex step (its real part): measured 1.36e-5 relative with the twist,
    1.37e-5 without; without contact forces (the two-step start) exact to the differences' error."""
    model = cached_model(DESIGN, 1)
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.normal(size=8) * 2.0, rng.normal(size=8) * 2.0, rng.normal(size=8) * 0.5])
    load = LoadCase(tensions_n={"2-1": 10.0, "1-2": 5.0}, tip_moment_n_m=(0.0, 0.003, 0.01)).bind(DESIGN)

    def Q(x):
        X = x.reshape(x.shape[:-1] + (8, 3))
        return model.generalised_forces(X, load, PAPER.friction, planar=False, contacts=contacts).reshape(-1, 24)

    h, d = 1e-20, 1e-6
    x = q.ravel()
    J = np.imag(Q(x[None, :] + 1j * h * np.eye(24))).T / h
    Jfd = (Q(x[None, :] + d * np.eye(24)) - Q(x[None, :] - d * np.eye(24))).T / (2 * d)
    assert np.abs(J[:, 2::3]).max() > 0.5 * float(np.min(model.frames.lengths_m * model.frames.core_gj))  # L G J
    assert np.abs(J - Jfd).max() < (3e-5 if contacts else 1e-8) * np.abs(J).max()  # measured 1.4e-5, 1.7e-9


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_coupled_kkt_jacobian_equals_central_differences_with_twist(holes):
    """The coupled Jacobian's structure (colouring, multiplier columns by transposition, core rows
    by the Hessian's symmetry) holds with the twist columns, at a twisted, tensioned state
    (measured: 4e-10 of the largest entry, 7e-10 of each row's)."""
    opts = dataclasses.replace(COUPLED, holes=holes)
    sysm = coupled_system(SMALL, opts, False)
    assert sysm.torsion and sysm.nq == 3 and sysm.n_core == 12
    load = LoadCase(tensions_n={"1-2": 8.0}, tip_moment_n_m=(0.0, 0.0, 0.02))
    r = solve_static(SMALL, load, opts)
    assert r.converged and abs(r.details["tip_twist_rad"]) > 1e-2
    from vp_model.coupled.statics import initial_guess
    from vp_model.tendons import external_loads

    bound = load.bind(SMALL)
    T, g, ext = sysm.backbone_tensions(bound.tensions), bound.gravity, external_loads(bound)
    q = np.column_stack([r.curvatures_per_m, r.details["twist_per_m"]])
    x = initial_guess(sysm, q, T, g, ext) + 1e-4 * np.random.default_rng(5).normal(size=sysm.n)
    _, J = sysm.residual_and_jacobian(x, T, g, None, ext)
    d = 1e-6 * np.maximum(1.0, np.abs(x))
    E = np.diag(d)
    Jfd = (
        np.real(sysm.residual(x[None, :] + E, T, g, ext=ext)) - np.real(sysm.residual(x[None, :] - E, T, g, ext=ext))
    ).T / (2 * d[None, :])
    scale = np.abs(J).max(axis=1, keepdims=True)
    assert np.abs(J[:, sysm.core_idx[:, 2]]).max() > 1e-4  # the twist columns are there
    assert np.all(np.abs(J - Jfd) <= 1e-8 * scale)


# --- tendons (no rods) -----------------------------------------------------------------------------------
def test_a_tendon_robot_bent_out_of_plane_twists_alike_with_both_contacts():
    """Rao et al.'s robot (no rods: the coupled system is the core alone) with tendon 1-1 (y side)
    under gravity along -x: measured twist 0.0382 rad, tip 2.8 mm from the torsion-free one."""
    design = rao2021(gravity_masses=True)
    load = LoadCase(tensions_n={"1-1": 2.0})
    a = solve_static(design, load, PAPER)
    b = solve_static(design, load, COUPLED)
    off = solve_static(design, load, PAPER, torsion=False)
    assert a.converged and b.converged and a.details["torsion"] and b.details["torsion"]
    assert np.abs(a.disk_positions_m - b.disk_positions_m).max() < 1e-10
    assert np.abs(a.details["twist_per_m"] - b.details["twist_per_m"]).max() < 1e-8
    assert 0.03 < a.details["tip_twist_rad"] < 0.05
    assert np.linalg.norm(a.tip_position_m - off.tip_position_m) > 1e-3


# --- inputs, bookkeeping ---------------------------------------------------------------------------------
def test_start_coordinates_with_or_without_twist_and_bad_ones_refused():
    r = solved("paper")
    q2 = r.curvatures_per_m
    q3 = np.column_stack([q2, r.details["twist_per_m"]])
    a = solve_static(DESIGN, CASE_21, PAPER, q0=q3, two_step=False)
    b = solve_static(DESIGN, CASE_21, PAPER, q0=q2, two_step=False)
    assert a.converged and b.converged and a.iterations <= 1 < b.iterations
    assert np.abs(a.disk_positions_m - r.disk_positions_m).max() < 1e-9
    assert np.abs(b.disk_positions_m - r.disk_positions_m).max() < 1e-9
    with pytest.raises(InputError, match="q0"):
        solve_static(DESIGN, CASE_21, PAPER, q0=np.zeros((8, 4)))


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not importable")
def test_the_numpy_path_of_a_torsion_solve_is_recorded():
    r = solve_static(SMALL, LoadCase(tensions_n={"1-2": 5.0}), VPOptions(contact="paper"))
    assert r.converged and r.details["torsion"] and r.backend["ran"] == "numpy"
    assert "torsion" in r.backend["reason"], r.backend
    # the coupled contact's twist is compiled (vp_model.kernels.coupled_spatial) where numba is
    r = solve_static(SMALL, LoadCase(tensions_n={"1-2": 5.0}), VPOptions(contact="coupled"))
    assert r.converged and r.details["torsion"]
    assert r.backend["ran"] == backend.resolve("auto"), r.backend


def test_swing_twist_angle_of_frames():
    c, s = np.cos(0.3), np.sin(0.3)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    Ry = np.array([[np.cos(0.7), 0, np.sin(0.7)], [0, 1, 0], [-np.sin(0.7), 0, np.cos(0.7)]])
    assert swing_twist_angle(Rz) == pytest.approx(0.3, rel=1e-14)
    assert swing_twist_angle(Ry) == pytest.approx(0.0, abs=1e-15)  # a swing has no twist
    assert swing_twist_angle(Ry @ Rz) == pytest.approx(0.3, rel=1e-14)  # R = R_swing Rz(psi)


# --- against the rods reference (a robot that twists) ----------------------------------------------------
@functools.cache
def reference_tip() -> tuple[np.ndarray, float]:
    from fea_reference.rods import RodsOptions
    from fea_reference.rods import solve_static as rods_static

    ref = rods_static(DESIGN, CASE_21, RodsOptions(holes="free"))
    assert ref.converged
    return np.asarray(ref.tip_position_m), float(np.sum(ref.details["core_twist_per_span_rad"]))


@pytest.mark.slow
def test_coupled_vp_with_twist_is_nearer_the_rods_reference_at_n1():
    """Measured (rod 2-1 30 N, gravity, tributary lumping): tip 0.94 mm from the reference with the
    twist, 2.16 mm without; twist 0.0241 rad against the reference's 0.0242."""
    tip, twist = reference_tip()
    on, off = solved("coupled"), solved("coupled", torsion=False)
    e_on, e_off = (np.linalg.norm(r.tip_position_m - tip) for r in (on, off))
    assert e_on < 1.2e-3 and e_off > 1.8e-3
    assert on.details["tip_twist_rad"] == pytest.approx(twist, rel=0.02)


@pytest.mark.slow
def test_coupled_vp_with_twist_converges_to_the_rods_reference():
    """Measured tip errors 0.94, 0.31, 0.08 mm at n = 1, 2, 4 (0.66, 0.21, 0.06 % of the 142.6 mm
    deflection); torsion-free 2.16, 1.97, 1.95 mm."""
    tip, twist = reference_tip()
    defl = np.linalg.norm(tip - [0, 0, 0.24])
    errs = [np.linalg.norm(solved("coupled", n=n).tip_position_m - tip) for n in (1, 2, 4)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.01 * defl and errs[2] < 0.2e-3
    off = np.linalg.norm(solved("coupled", n=4, torsion=False).tip_position_m - tip)
    assert off > 10 * errs[2]
    assert solved("coupled", n=4).details["tip_twist_rad"] == pytest.approx(twist, rel=0.02)

"""The VP's dynamics and modes with the core's twist (issue 22): 3 coordinates per subsegment.

Closed forms and exact identities on small designs (numpy backend): the straight robot's torsional
modes are those of the discrete chain of springs G J / L_m and polar inertias I_zz; a stiff core
(G J x 1e6) gives back the torsion-free bending modes; the equations of motion conserve energy
(pointwise d E / dt = 0 by the complex step, and a free vibration at the scheme's second order);
planar runs carry no twist; and about rod 1-1's 30 N pose the coupled contact's lowest mode meets
the rods reference only with the twist.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

import vp_model.backend
from vp_model import LoadCase, VPOptions
from vp_model.design import RobotDesign, Segment, prototype
from vp_model.dynamics.kinematics import local_bias
from vp_model.dynamics.modes import linearise, max_modes, solve_modes
from vp_model.dynamics.simulation import simulate
from vp_model.dynamics.system import VPDynamics
from vp_model.dynamics.twist_bias import local_bias_twist
from vp_model.kinematics import chain_kinematics
from vp_model.loads import elastic_energy, gravity_energy
from vp_model.model import cached_model
from vp_model.results import InputError
from vp_model.statics.solve import solve_static
from vp_model.twist_kinematics import local_kinematics_twist

PROTO = prototype()
NUMPY = {"backend": "numpy"}
OBLIQUE = (-1.0, 0.5, 0.2)  # gravity out of every symmetry plane: a spatial pose


def small(n_disks: int = 4, gj_factor: float = 1.0, n_rods: int = 3) -> RobotDesign:
    """One uniform segment of the prototype's disks, wire and rods (equal 30 mm spacings)."""
    s0 = PROTO.segments[0]
    core = s0.core
    if gj_factor != 1.0:
        m = core.material
        core = dataclasses.replace(
            core, material=dataclasses.replace(m, given_shear_modulus_pa=gj_factor * m.shear_modulus_pa)
        )
    seg = Segment(n_disks=n_disks, disk_spacing_m=0.03, core=core, rod=s0.rod, disk=s0.disk, n_rods=n_rods)
    return RobotDesign(segments=(seg,), name=f"uniform, {n_disks} disks")


# --- the second-order kinematics -------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e-3, 4.0, 60.0])
def test_twist_bias_terms_are_exact_path_derivatives(scale):
    """u_hat = d/dt (dp_loc . q-dot), w_hat = d/dt (omega_loc) along q + t q-dot, by the complex step
    of the analytic partials; at tau = tau-dot = 0 the torsion-free terms."""
    rng = np.random.default_rng(3)
    L = np.array([0.03, 0.02, 0.025])
    q, qd = rng.normal(size=(3, 3)) * scale, rng.normal(size=(3, 3)) * scale
    u, w = local_bias_twist(q, qd, L)
    h = 1e-30
    _, _, dp, wl = local_kinematics_twist(q + 1j * h * qd, L)
    np.testing.assert_allclose(u, np.einsum("mai,ma->mi", dp, qd).imag / h, rtol=0, atol=1e-12 * np.abs(u).max())
    np.testing.assert_allclose(w, np.einsum("mai,ma->mi", wl, qd).imag / h, rtol=0, atol=1e-12 * np.abs(w).max())
    q[:, 2] = qd[:, 2] = 0.0
    for a, b in zip(local_bias(q[:, :2], qd[:, :2], L), local_bias(q, qd, L)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-13 * max(np.abs(a).max(), 1e-300))


# --- modes ---------------------------------------------------------------------------------------


def _torsion_chain_hz(fr) -> np.ndarray:
    """The discrete chain: springs k_m = G J / L_m between frames (frame 0 on the clamp), polar
    inertias I_zz at the frames; K phi = omega^2 diag(I_zz) phi in the frames' absolute twist angles."""
    S = fr.n_frames
    k = fr.core_gj / fr.lengths_m
    K = np.zeros((S, S))
    for m in range(S):
        K[m, m] += k[m]
        if m > 0:
            K[m - 1, m - 1] += k[m]
            K[m, m - 1] -= k[m]
            K[m - 1, m] -= k[m]
    w2 = scipy.linalg.eigh(K, np.diag(fr.inertia_kg_m2[:, 2]), eigvals_only=True)
    return np.sqrt(w2) / (2 * np.pi)


@pytest.mark.parametrize("subsegments", [1, 2])
def test_straight_torsional_modes_are_the_discrete_chain(subsegments):
    """No gravity, no tension: the twist decouples from bending; the VP's torsional modes are the
    chain's to round-off (measured 3e-15 / 1.4e-14), the disks rotate without translating.  (The
    continuum shaft with the same polar inertia spread evenly: f1 = 70.0 Hz at n = 1 against the
    chain's 62.9 Hz, the lumping at the frames.)"""
    d = small(4)
    opts = VPOptions(contact="paper", subsegments=subsegments, **NUMPY)
    fr = cached_model(d, subsegments, opts.lumping).frames
    S = fr.n_frames
    assert max_modes(d, opts) == 3 * S
    r = solve_modes(d, LoadCase(gravity_m_s2=0.0), 3 * S, opts)
    tor = [i for i, lab in enumerate(r.labels) if lab == "torsion"]
    assert len(tor) == S and r.dofs == 3 * S
    np.testing.assert_allclose(r.frequencies_hz[tor], _torsion_chain_hz(fr), rtol=1e-10)
    rot = r.details["mode_rotations_rad"][tor]
    assert np.max(np.abs(r.mode_shapes[tor])) < 1e-12 and np.allclose(np.max(np.abs(rot), axis=(1, 2)), 1.0)
    assert np.max(np.abs(rot[..., :2])) < 1e-12  # about z only
    assert r.details["twist_shapes"].shape == (3 * S, S)


def test_a_stiff_core_gives_back_the_torsion_free_bending_modes():
    """About a spatial bent pose (rod 1-2 at 5 N, oblique gravity, coupled contact): with the twist
    f1..f4 differ from the torsion-free model's (f1 by 1.3e-3, the third mode by 47 %: it is the twist
    mode at 83.6 Hz); with G J x 1e6 they tend to them (measured 1.8e-8)."""
    load = LoadCase({"1-2": 5.0}, gravity_direction=OBLIQUE)
    opts = VPOptions(contact="coupled", **NUMPY)
    off = solve_modes(small(4), load, 4, dataclasses.replace(opts, torsion=False)).frequencies_hz
    on = solve_modes(small(4), load, 4, opts).frequencies_hz
    stiff = solve_modes(small(4, gj_factor=1e6), load, 4, opts)
    assert abs(on[0] / off[0] - 1) > 1e-3
    assert np.max(np.abs(stiff.frequencies_hz / off - 1)) < 1e-6
    assert stiff.dofs == 12 and np.max(np.abs(stiff.details["tau_eq"])) < 1e-7  # rad/m: the twist frozen


@pytest.mark.parametrize("contact", ["coupled", "paper"])
def test_the_rest_states_twist_by_newton_is_the_statics(contact):
    """Given the bending curvatures only, the modes' Newton in 3 S coordinates finds the twist the
    statics solves for (measured 4e-13 coupled, 3e-10 paper, relative)."""
    load = LoadCase({"1-2": 5.0}, gravity_direction=OBLIQUE)
    opts = VPOptions(contact=contact, **NUMPY)
    st = solve_static(small(4), load, opts)
    tau = np.asarray(st.details["twist_per_m"])
    assert np.max(np.abs(tau)) > 1e-4  # the pose twists
    lin = linearise(
        small(4), load, q_eq=st.curvatures_per_m, torsion=True, coupled=opts if contact == "coupled" else None, **NUMPY
    )
    assert "Newton iteration" in lin.static_message and lin.K.shape == (12, 12)
    assert np.max(np.abs(lin.q_eq[:, 2] - tau)) < 1e-8 * np.max(np.abs(tau))
    assert np.max(np.abs(lin.q_eq[:, :2] - st.curvatures_per_m)) < 1e-8


def test_coupled_modes_with_the_twist_meet_the_rods_reference_at_rod11_30N():
    """The issue's case: about rod 1-1's 30 N pose the lowest mode is out of plane and coupled with
    the twist; the torsion-free VP puts it 7.5 % too high (measured 9.483 Hz against the rods
    reference's 8.824 Hz), with the twist 0.07 % low (8.818 Hz); the first torsional mode 43.40 Hz
    against 43.24 Hz."""
    from fea_reference.rods import solve_modes as rods_modes

    load = LoadCase({"1-1": 30.0})
    ref = rods_modes(PROTO, load, 3)
    on = solve_modes(PROTO, load, 4, VPOptions(**NUMPY))
    off = solve_modes(PROTO, load, 4, VPOptions(torsion=False, **NUMPY))
    assert ref.labels[0] == "bending-y" and on.labels[0] == "bending-y"
    assert abs(on.frequencies_hz[0] / ref.frequencies_hz[0] - 1) < 0.01
    (y,) = [i for i, lab in enumerate(off.labels[:2]) if lab == "bending-y"]  # out of plane, torsion-free
    assert off.frequencies_hz[y] / ref.frequencies_hz[0] - 1 > 0.05
    (t,) = [i for i, lab in enumerate(on.labels) if lab == "torsion"]
    assert on.frequencies_hz[t] == pytest.approx(ref.frequencies_hz[2], rel=0.01) and ref.labels[2] == "torsion"


# --- dynamics --------------------------------------------------------------------------------


def test_the_equations_of_motion_conserve_energy_pointwise():
    """d/dt (T + U_el + U_grav) = grad E . X-dot = 0 at random spatial states with twist (no tension,
    no friction): M_wgt, the bias and gyroscopic terms, the twist's G J and gravity are one Lagrangian
    system.  grad E . X-dot by one complex step, against its largest term (measured <= 3e-16).  No rods:
    the paper's lumped rod law (Eqs. (26)-(28)) is not exactly the gradient of its energy (5e-5 apart at
    these curvatures), the core's bending and twist are."""
    d = small(3, n_rods=0)
    model = cached_model(d, 1, VPOptions().lumping)
    fr = model.frames
    g = 9.81 * np.array(OBLIQUE) / np.linalg.norm(OBLIQUE)
    sysd = VPDynamics(model, np.zeros(fr.n_rods), g, torsion=True, backend="numpy")
    assert sysd.n == 9 and sysd.kernel is None and "torsion" in sysd.kernel_note

    def energy(X):
        x, xd = X[:9], X[9:]
        q = sysd.full_q(x)
        p = chain_kinematics(q, fr.lengths_m).p
        return sysd.kinetic_energy(x, xd) + elastic_energy(fr, q) + gravity_energy(fr, p, g)

    rng = np.random.default_rng(11)
    h = 1e-30
    for scale in (0.1, 5.0, 30.0):  # curvatures and twist rates (1/m, rad/m)
        X = np.concatenate([rng.normal(size=9) * scale, rng.normal(size=9) * 100.0])
        f = sysd.rhs(0.0, X)
        rate = np.imag(energy(X + 1j * h * f)) / h
        parts = [abs(np.imag(energy(X + 1j * h * np.where(np.arange(18) == k, f, 0.0))) / h) for k in range(18)]
        assert abs(rate) < 1e-13 * max(parts)


def test_a_spatial_free_vibration_conserves_energy_at_second_order(tmp_path):
    """Released bent and twisted under oblique gravity (no tension, no friction, no rods: an exactly
    conservative model): Newmark's energy balance falls as h^2 (measured 3.4e-3 at h = 0.2 ms, 7.6e-4
    at 0.1 ms: order 2.18); the twist series is in the result and its files."""
    q0 = np.array([[3.0, -2.0, 8.0], [-2.0, 4.0, -6.0], [1.0, 1.0, 5.0]])  # (beta, gamma, tau) 1/m, rad/m
    load = LoadCase({}, gravity_direction=OBLIQUE)
    d = small(3, n_rods=0)
    run = lambda h: simulate(d, load, 0.02, q0=q0, contact="paper", first_step=h, dt_out=1e-3, **NUMPY)  # noqa: E731
    a, b = run(2e-4), run(1e-4)
    ea, eb = a.energy_balance_relative, b.energy_balance_relative
    assert ea < 1e-2 and 1.8 < np.log2(ea / eb) < 2.5
    assert b.q.shape == (21, 3, 2) and b.twist_per_m.shape == (21, 3) and b.twist_rate_per_m_s.shape == (21, 3)
    np.testing.assert_allclose(b.twist_per_m[0], q0[:, 2])
    assert b.details["torsion"].startswith("on") and b.states == 18
    b.save_csv(tmp_path / "r.csv")
    head = (tmp_path / "r.csv").read_text().splitlines()[0].split(",")
    assert "tau_3_per_m" in head and "tau_dot_1_per_m_s" in head and len(head) == 1 + 4 * 3 + 2 * 3 + 3 * 3 + 6
    assert "twist_per_m" in b.arrays()


@pytest.mark.slow
def test_the_coupled_contact_with_the_twist_conserves_energy_at_second_order():
    """The coupled contact's condensed rods resist the twist by bending: stiff, fast modes (released
    twisted, the largest kinetic energy is 0.05 J at h = 0.1 ms and 0.19 J at 0.05 ms over the first
    5 ms: not resolved at the coarser step).  Its energy bookkeeping (the core's bending and twist,
    the rods' own bending) still closes at the scheme's order: max |balance| 3.6e-4 J -> 9.5e-5 J
    (measured, order 1.9)."""
    q0 = np.array([[3.0, -2.0, 8.0], [-2.0, 4.0, -6.0], [1.0, 1.0, 5.0]])
    load = LoadCase({}, gravity_direction=OBLIQUE)
    run = lambda h: simulate(small(3), load, 0.005, q0=q0, first_step=h, dt_out=5e-4, **NUMPY)  # noqa: E731
    a, b = run(1e-4), run(5e-5)
    ea, eb = (float(np.max(np.abs(r.energy_balance_j))) for r in (a, b))
    assert a.details["contact"] == "coupled" and a.twist_per_m is not None
    assert eb < 2e-4 and 1.5 < np.log2(ea / eb) < 2.6


def test_planar_runs_are_unchanged_with_torsion_on():
    """A load in the x-z plane: planar runs carry no twist coordinate whatever ``torsion`` says."""
    load = LoadCase({"1-1": 10.0})
    kw = dict(contact="paper", method="newmark", first_step=1e-3, dt_out=1e-3, **NUMPY)
    on, off = simulate(PROTO, load, 0.01, **kw), simulate(PROTO, load, 0.01, torsion=False, **kw)
    assert on.planar and on.twist_per_m is None and on.details["torsion"] == "off" and on.states == 16
    np.testing.assert_array_equal(on.disk_positions_m, off.disk_positions_m)
    m_on = solve_modes(PROTO, load, 3, VPOptions(contact="paper", planar=True, **NUMPY))
    m_off = solve_modes(PROTO, load, 3, VPOptions(contact="paper", planar=True, torsion=False, **NUMPY))
    np.testing.assert_array_equal(m_on.frequencies_hz, m_off.frequencies_hz)
    assert m_on.dofs == 8 and m_on.details["torsion"] == "off"


def test_a_twist_needs_torsion():
    with pytest.raises(InputError) as exc:
        simulate(small(3), LoadCase(), 0.01, q0=np.zeros((3, 3)), torsion=False, contact="paper", **NUMPY)
    assert exc.value.field == "q0"


@pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")
def test_numba_requested_runs_the_twist_on_numpy_and_says_so():
    load = LoadCase({"1-2": 5.0}, gravity_direction=OBLIQUE)
    m = solve_modes(small(3), load, 2, VPOptions(contact="paper", backend="numba"))
    assert m.backend["requested"] == "numba" and m.backend["ran"] == "numpy" and "torsion" in m.backend["reason"]
    r = simulate(small(3), load, 0.002, contact="paper", backend="numba", first_step=1e-3, energy=False)
    assert r.backend["ran"] == "numpy" and "twist" in r.backend["reason"] and "torsion" in r.details["rhs_path"]

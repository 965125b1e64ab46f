"""The torsion kinematics (three coordinates per subsegment): exact reductions and derivatives."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vp_model.kinematics import (
    as_coordinates,
    chain_kinematics,
    frame_velocities,
    generalised_forces,
    local_kinematics,
    partial_velocity_matrices,
)
from vp_model.twist_kinematics import local_kinematics_twist, twist_series

H = 1e-30
RNG = np.random.default_rng(7)
L = np.array([0.03, 0.03, 0.02, 0.025])


def _q(scale=15.0, twist=20.0, S=4):
    q = RNG.normal(size=(S, 3)) * scale
    q[:, 2] = RNG.normal(size=S) * twist
    return q


@pytest.mark.parametrize("scale", [1e-4, 3.0, 40.0])
def test_zero_twist_is_the_torsion_free_model(scale):
    q2 = RNG.normal(size=(4, 2)) * scale
    q3 = np.concatenate([q2, np.zeros((4, 1))], -1)
    a = local_kinematics(q2, L)
    b = local_kinematics_twist(q3, L)
    for x, y in zip(a[:2], b[:2]):
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-14)
    for x, y in zip(a[2:], b[2:]):  # the beta, gamma rows of the partials
        np.testing.assert_allclose(y[..., :2, :], x, rtol=0, atol=1e-14)


def test_pure_twist_is_a_rotation_about_the_axis():
    tau = 12.0
    p, R, _, w = local_kinematics_twist(np.array([[0.0, 0.0, tau]]), L[:1])
    c, s = np.cos(tau * L[0]), np.sin(tau * L[0])
    np.testing.assert_allclose(R[0], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(p[0], [0, 0, L[0]], atol=1e-16)
    np.testing.assert_allclose(w[0, 2], [0, 0, L[0]], atol=1e-16)  # d omega / d tau = L e3


@pytest.mark.parametrize("scale", [1e-3, 10.0, 60.0])
def test_helical_arc_solves_the_rod_ode(scale):
    """p' = R e3, R' = R [u]x with u = (-gamma, beta, tau) constant: the arc is that rod's exact piece."""
    q = np.array([[0.7, -0.4, 1.1]]) * scale
    u = np.array([-q[0, 1], q[0, 0], q[0, 2]])

    def rhs(_s, y):
        R = y[3:].reshape(3, 3)
        ux = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        return np.concatenate([R[:, 2], (R @ ux).ravel()])

    sol = solve_ivp(rhs, (0, L[0]), np.concatenate([np.zeros(3), np.eye(3).ravel()]), rtol=1e-12, atol=1e-14)
    p, R, _, _ = local_kinematics_twist(q, L[:1])
    np.testing.assert_allclose(p[0], sol.y[:3, -1], atol=1e-11)
    np.testing.assert_allclose(R[0], sol.y[3:, -1].reshape(3, 3), atol=1e-10)


@pytest.mark.parametrize("scale", [1e-3, 8.0, 50.0])
def test_partials_are_complex_step_derivatives(scale):
    q = _q(scale, scale)
    p, R, dp, w = local_kinematics_twist(q, L)
    for c in range(3):
        dq = np.zeros_like(q, dtype=complex)
        dq[:, c] = 1j * H
        pc, Rc, _, _ = local_kinematics_twist(q + dq, L)
        np.testing.assert_allclose(dp[:, c], pc.imag / H, rtol=1e-12, atol=1e-15)
        dR = Rc.imag / H
        Om = dR @ np.swapaxes(R, -1, -2)  # [omega]x = dR R^T (parent frame)
        om = np.stack([Om[:, 2, 1], Om[:, 0, 2], Om[:, 1, 0]], -1)
        np.testing.assert_allclose(w[:, c], om, rtol=1e-11, atol=1e-15)
        np.testing.assert_allclose(Om + np.swapaxes(Om, -1, -2), 0, atol=1e-13)


def test_series_matches_closed_forms_across_the_switch():
    w = np.array([0.0999999, 0.1000001])
    a, b = twist_series(w[:1]), twist_series(w[1:])
    for x, y in zip(a, b):
        assert abs(x[0] - y[0]) < 1e-6  # continuous across the series/closed-form switch


def test_chain_partials_and_gravity_forces():
    q = _q(10.0, 25.0)
    kin = chain_kinematics(q, L)
    assert kin.Omega.shape == (4, 3, 3)
    np.testing.assert_allclose(kin.R @ np.swapaxes(kin.R, -1, -2), np.broadcast_to(np.eye(3), (4, 3, 3)), atol=1e-14)
    V, W = partial_velocity_matrices(kin)
    assert V.shape == (4, 3, 12)
    m = np.array([1.0, 2.0, 0.5, 3.0])
    g = np.array([-9.81, 1.3, 0.4])
    Q = generalised_forces(kin, m[:, None] * g, np.zeros((4, 3)))
    for k in range(12):
        dq = np.zeros(12, dtype=complex)
        dq[k] = 1j * H
        kc = chain_kinematics(q.ravel() + dq, L)
        np.testing.assert_allclose(V[..., k], kc.p.imag / H, rtol=1e-11, atol=1e-16)
        dV = np.sum(m[:, None] * g * kc.p.imag / H)  # d (sum m g . p) / d q_k
        assert abs(Q.ravel()[k] - dV) <= 1e-11 * np.abs(Q).max()
    qd = RNG.normal(size=(4, 3))
    v, om = frame_velocities(kin, qd)
    np.testing.assert_allclose(v, np.einsum("sik,k->si", V, qd.ravel()), atol=1e-14)
    np.testing.assert_allclose(om, np.einsum("sik,k->si", W, qd.ravel()), atol=1e-14)


def test_flat_and_shaped_coordinates():
    assert as_coordinates(np.zeros(12), 4).shape == (4, 3)
    assert as_coordinates(np.zeros(8), 4).shape == (4, 2)
    assert as_coordinates(np.zeros((5, 12)), 4).shape == (5, 4, 3)
    with pytest.raises(ValueError, match="subsegments"):
        as_coordinates(np.zeros(10), 4)

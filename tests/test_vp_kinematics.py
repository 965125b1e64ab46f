"""Kinematics, Eqs. (6)-(19): orthonormality, tangent, k -> 0 limits, rates vs finite differences."""

import numpy as np
import pytest

from vp_model.kinematics import (
    chain_kinematics,
    chain_kinematics_planar,
    frame_accelerations,
    frame_velocities,
    generalised_forces,
    local_kinematics,
    partial_velocity_matrices,
    series_functions,
)

L0 = 0.03


def rotz(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def roty(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


@pytest.fixture
def rng():
    return np.random.default_rng(42)


def test_rotation_orthonormal_and_equal_to_eq10(rng):
    q = rng.normal(size=(8, 2)) * 5
    kin = chain_kinematics(q, np.full(8, L0))
    I = np.einsum("sji,sjk->sik", kin.R, kin.R)
    assert np.abs(I - np.eye(3)).max() < 1e-14
    assert np.allclose(np.linalg.det(kin.R), 1.0, atol=1e-14)
    for (b, g), Rl in zip(q, kin.R_loc):  # Eq. (10) as corrected: Rz(phi) Ry(theta) Rz(-phi)
        k, phi = np.hypot(b, g), np.arctan2(g, b)
        assert np.abs(rotz(phi) @ roty(k * L0) @ rotz(-phi) - Rl).max() < 1e-15


def test_tangent_is_dp_ds_of_eq9(rng):
    q = rng.normal(size=(8, 2)) * 5
    h = 1e-6
    dp = (local_kinematics(q, np.full(8, L0 + h))[0] - local_kinematics(q, np.full(8, L0 - h))[0]) / (2 * h)
    _, R_loc, _, _ = local_kinematics(q, np.full(8, L0))
    assert np.abs(dp - R_loc[..., :, 2]).max() < 1e-9


def test_eq9_matches_phi_theta_form(rng):
    b, g = 3.0, -4.0
    p, _, _, _ = local_kinematics(np.array([[b, g]]), np.array([L0]))
    k, phi = 5.0, np.arctan2(g, b)
    ref = [np.cos(phi) * (1 - np.cos(k * L0)) / k, np.sin(phi) * (1 - np.cos(k * L0)) / k, np.sin(k * L0) / k]
    assert np.abs(p[0] - ref).max() < 1e-16


def test_straight_is_a_regular_point():
    """k -> 0: exact limits, no offset; derivatives at k = 0 equal those of a tiny curvature."""
    kin0 = chain_kinematics(np.zeros((8, 2)), np.full(8, L0))
    assert np.allclose(kin0.p[-1], [0, 0, 8 * L0], atol=1e-16)
    assert np.all(np.isfinite(kin0.Omega)) and np.all(np.isfinite(kin0.P))
    eps = 1e-7
    kin_e = chain_kinematics(np.full((8, 2), eps), np.full(8, L0))
    assert np.abs(kin_e.P - kin0.P).max() < 1e-8
    # series/closed-form switch is continuous
    C, S, A, B, dS, dA = series_functions(np.array([0.1 - 1e-12, 0.1 + 1e-12]))
    for f in (C, S, A, B, dS, dA):
        assert abs(f[1] - f[0]) < 1e-12 * max(1.0, abs(f[0]))


def test_partial_velocities_vs_finite_differences(rng):
    S = 8
    q = rng.normal(size=(S, 2)) * 4
    L = np.full(S, L0)
    kin = chain_kinematics(q, L)
    V, W = partial_velocity_matrices(kin)
    h = 1e-7
    for k in range(2 * S):
        dq = np.zeros(2 * S)
        dq[k] = h
        kp = chain_kinematics(q.ravel() + dq, L)
        km = chain_kinematics(q.ravel() - dq, L)
        dp = (kp.p - km.p) / (2 * h)
        dR = (kp.R - km.R) / (2 * h)
        Om = np.einsum("sij,skj->sik", dR, kin.R)
        om = np.stack([Om[:, 2, 1], Om[:, 0, 2], Om[:, 1, 0]], -1)
        assert np.abs(dp - V[:, :, k]).max() < 1e-8
        assert np.abs(om - W[:, :, k]).max() < 1e-7


def test_velocities_and_accelerations_along_trajectory(rng):
    """Eqs. (16)-(19) recursion against finite differences of Eq. (15) along a smooth path."""
    S = 8
    L = np.full(S, L0)
    c = rng.normal(size=(3, S, 2)) * 3
    qf = lambda t: c[0] + c[1] * np.sin(2 * t) + c[2] * t**2
    qd = lambda t: 2 * c[1] * np.cos(2 * t) + 2 * c[2] * t
    qdd = lambda t: -4 * c[1] * np.sin(2 * t) + 2 * c[2]
    t, h = 0.7, 1e-5
    v, om, a, al = frame_accelerations(qf(t), qd(t), qdd(t), L)
    P = lambda t: chain_kinematics(qf(t), L).p
    R = lambda t: chain_kinematics(qf(t), L).R
    vf = (P(t + h) - P(t - h)) / (2 * h)
    Rd = (R(t + h) - R(t - h)) / (2 * h)
    Wm = np.einsum("sij,skj->sik", Rd, R(t))
    wf = np.stack([Wm[:, 2, 1], Wm[:, 0, 2], Wm[:, 1, 0]], -1)
    acc = lambda t: frame_accelerations(qf(t), qd(t), qdd(t), L)
    af = (acc(t + h)[0] - acc(t - h)[0]) / (2 * h)
    alf = (acc(t + h)[1] - acc(t - h)[1]) / (2 * h)
    scale_v, scale_a = np.abs(v).max(), np.abs(a).max()
    assert np.abs(v - vf).max() < 1e-8 * scale_v
    assert np.abs(om - wf).max() < 1e-8 * np.abs(om).max()
    assert np.abs(a - af).max() < 1e-7 * scale_a
    assert np.abs(al - alf).max() < 1e-7 * np.abs(al).max()
    # the partial-velocity route gives the same velocities (Eq. (2))
    v2, w2 = frame_velocities(chain_kinematics(qf(t), L), qd(t))
    assert np.abs(v2 - v).max() < 1e-15 + 1e-12 * scale_v
    assert np.abs(w2 - om).max() < 1e-12 * np.abs(om).max()


def test_paper_eq12_drops_twist_component(rng):
    """Eq. (12) omega = t x t-dot misses -phi-dot (1 - cos theta) t of R_loc's true rate."""
    q = np.array([[3.0, 2.0]])
    qd = np.array([[-1.0, 4.0]])
    L = np.array([L0])
    h = 1e-7
    t = lambda qq: local_kinematics(qq, L)[1][0, :, 2]
    tdot = (t(q + h * qd) - t(q - h * qd)) / (2 * h)
    w_paper = np.cross(t(q), tdot)
    w_exact = np.einsum("ai,a->i", local_kinematics(q, L)[3][0], qd[0])
    b, g = q[0]
    phidot = (b * qd[0, 1] - g * qd[0, 0]) / (b * b + g * g)
    twist = -phidot * (1 - np.cos(np.hypot(b, g) * L0)) * t(q)
    assert np.abs(w_exact - (w_paper + twist)).max() < 1e-8


def test_planar_chain_equals_spatial(rng):
    q = np.zeros((4, 8, 2), dtype=complex)
    q[..., 0] = rng.normal(size=(4, 8)) * 5 + 1e-30j * rng.normal(size=(4, 8))
    q[0, 3, 0] = 0.0
    a, b = chain_kinematics(q, np.full(8, L0)), chain_kinematics_planar(q, np.full(8, L0))
    for f in ("p", "R", "Omega", "P"):
        assert np.abs(getattr(a, f) - getattr(b, f)).max() < 1e-15


def test_generalised_forces_suffix_sums_equal_double_loop(rng):
    q = rng.normal(size=(8, 2)) * 3
    kin = chain_kinematics(q, np.full(8, L0))
    F, M = rng.normal(size=(8, 3)), rng.normal(size=(8, 3))
    V, W = partial_velocity_matrices(kin)
    Q = generalised_forces(kin, F, M).ravel()
    Qd = np.einsum("si,sik->k", F, V) + np.einsum("si,sik->k", M, W)
    assert np.abs(Q - Qd).max() < 1e-14


def test_complex_step_is_exact_derivative(rng):
    q = rng.normal(size=(8, 2)) * 3
    V, _ = partial_velocity_matrices(chain_kinematics(q, np.full(8, L0)))
    qc = q.astype(complex)
    qc[2, 1] += 1e-30j
    dp = chain_kinematics(qc, np.full(8, L0)).p.imag / 1e-30
    assert np.abs(dp - V[:, :, 5]).max() < 1e-16

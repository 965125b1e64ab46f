"""Each stage of the planar kernels against its numpy twin (same inputs, equal to round-off).

Stages: :mod:`vp_model.kernels.chain_planar` (series, chain, partials G, M_wgt, bias forces,
assembly), :mod:`vp_model.kernels.elastic_planar`, :mod:`vp_model.kernels.contact_planar`
(geometry, least squares, affine map, sliding sign, one rod's loads), the shared
:mod:`vp_model.kernels.linalg` and :mod:`vp_model.kernels.friction`, and the integrator steps
of :mod:`vp_model.kernels.rk45_loop`, :mod:`~vp_model.kernels.radau_loop`,
:mod:`~vp_model.kernels.newmark_loop` against scipy's.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import Friction, Lumping, cached_model, prototype
from vp_model.contact import actuation_loads, affine_contact_map, friction_fixed_point, ls_operator, sat
from vp_model.dynamics.kinematics import series_derivatives
from vp_model.dynamics.planar import PlanarDynamics
from vp_model.kinematics import (
    chain_kinematics_planar,
    frame_accelerations,
    frame_positions_planar,
    partial_velocity_matrices,
)
from vp_model.loads import elastic_forces, sliding_displacements
from vp_model.series import taylor

NUMBA, WHY = vp_model.backend.numba_importable()
pytestmark = pytest.mark.skipif(not NUMBA, reason=WHY or "numba unavailable")
if NUMBA:
    from vp_model.kernels import chain_planar as CP
    from vp_model.kernels import contact_planar as KC
    from vp_model.kernels import friction as KF
    from vp_model.kernels import linalg
    from vp_model.kernels import newmark_loop as NL
    from vp_model.kernels import radau_loop as RL
    from vp_model.kernels import rk45_loop as RK
    from vp_model.kernels.elastic_planar import elastic_planar
    from vp_model.kernels.planar import _MAT

G0 = np.array([0.0, 0.0, -9.81])
RTOL = 1e-12


def _frames(sub=1):
    return cached_model(prototype(), sub, Lumping()).frames


def _close(got, ref, rtol=RTOL):
    got, ref = np.asarray(got), np.asarray(ref)
    assert got.shape == ref.shape
    scale = max(np.max(np.abs(ref)), 1e-300)
    assert np.max(np.abs(got - ref)) <= rtol * scale, np.max(np.abs(got - ref)) / scale


def _q(beta):
    q = np.zeros(beta.shape + (2,), dtype=beta.dtype)
    q[..., 0] = beta
    return q


def _chain(beta, L):
    W = np.empty((CP.CHAIN_ROWS, L.size), dtype=beta.dtype)
    CP.chain_planar(beta, L, _MAT, True, W)
    G = np.empty((2 * L.size, L.size), dtype=beta.dtype)
    CP.partials_planar(W, L, G)
    return W, G


# ---- chain ------------------------------------------------------------------------------------
@pytest.mark.parametrize("second", [True, False])
def test_series_equals_taylor_and_closed_forms(second):
    rng = np.random.default_rng(0)
    for w in list(rng.uniform(-0.99, 0.99, 6)) + [0.0, 1.5, 4.0, 0.3 + 1e-20j, 2.0 + 1e-20j]:
        got = np.array(CP.series_planar(w, _MAT, second))
        if abs(w) < 1:
            ref = taylor(np.asarray(w), _MAT)
        else:
            d = series_derivatives(np.asarray(w))
            ref = np.array([d[1], d[4], d[7]])
        if not second:
            ref = np.array([ref[0], ref[1], 0.0])
        _close(got, ref)
        if np.iscomplexobj(w):
            _close(got.imag, ref.imag)


@pytest.mark.parametrize("sub", [1, 3])
def test_chain_positions_and_partials(sub):
    L = np.ascontiguousarray(_frames(sub).lengths_m)
    rng = np.random.default_rng(sub)
    for scale in (0.0, 0.5, 6.0):
        beta = rng.normal(size=L.size) * scale
        W, G = _chain(beta, L)
        _close(W[1], np.cumsum(beta * L))
        mu = np.cumsum(beta * L) - 0.5 * beta * L
        _close(W[5], np.sin(mu))
        _close(W[6], np.cos(mu))
        p = frame_positions_planar(_q(beta), L)
        _close(W[7], p[:, 0])
        _close(W[8], p[:, 2])
        V, _ = partial_velocity_matrices(chain_kinematics_planar(_q(beta), L))
        _close(G, np.concatenate([V[:, 0, 0::2], V[:, 2, 0::2]]), 1e-11)
        assert np.all(np.triu(G[: L.size], 1) == 0) and np.all(np.triu(G[L.size :], 1) == 0)


def test_mass_matrix_equals_planar_dynamics():
    fr = _frames(2)
    L = np.ascontiguousarray(fr.lengths_m)
    pd = PlanarDynamics(fr, G0, Friction())
    Iyy = np.ascontiguousarray(fr.inertia_kg_m2[:, 1])
    rng = np.random.default_rng(4)
    for beta in (rng.normal(size=L.size) * 4, rng.normal(size=L.size) + 1e-20j * rng.normal(size=L.size)):
        W, G = _chain(beta, L)
        M = np.empty((L.size, L.size), dtype=beta.dtype)
        CP.mass_matrix_planar(G, L, fr.mass_kg, Iyy, M)
        ref = pd.terms(beta)[0]
        _close(M, ref)
        _close(M.imag, ref.imag)


def test_bias_forces_equal_frame_accelerations():
    fr = _frames(2)
    L = np.ascontiguousarray(fr.lengths_m)
    m = fr.mass_kg
    g2 = np.concatenate([m * G0[0], m * G0[2]])
    rng = np.random.default_rng(5)
    beta, bd = rng.normal(size=L.size) * 3, rng.normal(size=L.size) * 2
    W, _ = _chain(beta, L)
    F = np.empty(2 * L.size)
    CP.bias_forces_planar(W, bd, L, m, g2, F)
    _, _, a, _ = frame_accelerations(_q(beta), _q(bd), np.zeros((L.size, 2)), L)
    _close(F, g2 - np.concatenate([m * a[:, 0], m * a[:, 2]]), 1e-10)


def test_assembly_equals_numpy():
    S = 6
    rng = np.random.default_rng(6)
    L = rng.uniform(0.01, 0.04, S)
    Q, My, F = rng.normal(size=S), rng.normal(size=S), rng.normal(size=2 * S)
    G = np.concatenate([np.tril(rng.normal(size=(S, S))), np.tril(rng.normal(size=(S, S)))])
    out = np.empty(S)
    CP.assemble_planar(Q, My, F, G, L, out)
    Tm = np.tril(np.ones((S, S))) * L[None, :]
    _close(out, Q + My @ Tm + F @ G)


# ---- elastic ----------------------------------------------------------------------------------
def test_elastic_equals_loads_elastic_forces():
    fr = _frames(2)
    L = np.ascontiguousarray(fr.lengths_m)
    holes = np.ascontiguousarray(fr.holes_m)
    rng = np.random.default_rng(7)
    for beta in (rng.normal(size=L.size) * 5, rng.normal(size=L.size) + 1e-20j * rng.normal(size=L.size)):
        Q = np.empty_like(beta)
        assert not elastic_planar(beta, L, holes, fr.core_ej, fr.rod_ej, Q)
        ref = elastic_forces(fr, _q(beta))[:, 0]
        _close(Q, ref)
        _close(Q.imag, ref.imag)
    beta = rng.normal(size=L.size)
    beta[1] = 1.01 / np.max(holes[:, 0])  # a rod's 1 - k delta < 0 in subsegment 1
    Q = np.empty(L.size)
    assert elastic_planar(beta, L, holes, fr.core_ej, fr.rod_ej, Q)
    ref = elastic_forces(fr, _q(beta))[:, 0]
    assert np.array_equal(np.isnan(Q), np.isnan(ref)) and np.isnan(Q).sum() == 1
    _close(Q[~np.isnan(Q)], ref[~np.isnan(ref)])


# ---- contact ----------------------------------------------------------------------------------
def _rod_case(fr, beta, j):
    L = np.ascontiguousarray(fr.lengths_m)
    W, _ = _chain(beta, L)
    contact = np.ascontiguousarray(fr.contact_frames(j), dtype=np.int64)
    nc, end, hx = contact.size, int(fr.rod_end_frames[j]), float(fr.holes_m[j, 0])
    V = np.zeros((KC.ROD_ROWS, nc + 1), dtype=beta.dtype)
    KC.rod_geometry(W[1], W[7], W[8], hx, contact, nc, end, V)
    return L, W, contact, nc, end, hx, V


def _planar_columns(fr, beta, j):
    """A (3, nc), c_n (3,), c_c (nc, 3) of vp_model.contact.actuation_loads in the planar rows."""
    kin = chain_kinematics_planar(_q(beta), fr.lengths_m)
    c = fr.contact_frames(j)
    n = int(fr.rod_end_frames[j])
    r_loc = np.array([fr.holes_m[j, 0], fr.holes_m[j, 1], 0.0])
    Rc = kin.R[c]
    fhat, zc = Rc[:, :, 0], Rc[:, :, 2]
    p_rod = kin.p[c] + np.einsum("cij,j->ci", Rc, r_loc) - r_loc
    p_n = kin.p[n] + kin.R[n] @ r_loc - r_loc
    zn = kin.R[n][:, 2]
    A = np.stack([fhat[:, 0], fhat[:, 2], np.cross(p_rod, fhat)[:, 1]])
    c_n = np.array([zn[0], zn[2], np.cross(p_n, zn)[1]])
    c_c = np.stack([zc[:, 0], zc[:, 2], np.cross(p_rod, zc)[:, 1]], -1)
    return A, c_n, c_c


def _rods_with_contacts(fr):
    return [j for j in range(fr.n_rods) if fr.contact_frames(j).size and abs(fr.holes_m[j, 1]) < 1e-12]


@pytest.mark.parametrize("reg", [1e-3, 1e-2])
def test_geometry_least_squares_and_affine_map(reg):
    fr = _frames(2)
    rng = np.random.default_rng(8)
    beta = rng.normal(size=fr.n_frames) * 3
    for j in _rods_with_contacts(fr):
        L, W, contact, nc, end, hx, V = _rod_case(fr, beta, j)
        A, c_n, c_c = _planar_columns(fr, beta, j)
        _close(np.stack([V[1, :nc], -V[0, :nc], V[3, :nc]]), A)
        _close(V[:3, nc], c_n)
        _close(V[:3, :nc].T, c_c)
        K, B = np.empty((3 + nc, 3 + nc)), np.empty((3 + nc, 3))
        assert KC.ls_operator_planar(V, nc, reg, K, B)
        X = ls_operator(A, reg)  # LAPACK's pivots and sums: round-off times the condition number
        _close(B[3:], X, 1e-10)
        T = 17.0
        H = np.empty((nc, nc))
        KC.affine_map_planar(B, V, nc, T, True, H)
        fT, H_ref = affine_contact_map(B[3:], c_n, c_c, T * np.array([0.0, 1.0, 0.0]), T)
        _close(V[4, :nc], fT)
        _close(V[5, :nc], fT)
        _close(H, H_ref)


@pytest.mark.parametrize("scale", [0.0, 2e-4, 0.05])
def test_sliding_sign_equals_sat_of_sliding_displacements(scale):
    fr = _frames(3)
    L = np.ascontiguousarray(fr.lengths_m)
    rng = np.random.default_rng(9)
    for x in (rng.normal(size=L.size) * 0.3, rng.normal(size=L.size) * 1e-3 + 1e-20j * rng.normal(size=L.size)):
        for j in _rods_with_contacts(fr):
            contact = np.ascontiguousarray(fr.contact_frames(j), dtype=np.int64)
            musig = np.empty(contact.size, dtype=x.dtype)
            KC.sliding_sign(
                x, L, float(fr.holes_m[j, 0]), contact, contact.size, int(fr.rod_end_frames[j]), 0.22, scale, musig
            )
            ref = 0.22 * sat(sliding_displacements(fr, _q(x), j, contact), scale)
            _close(musig, ref)
            _close(musig.imag, np.imag(ref))


@pytest.mark.parametrize("mu,iterations", [(0.0, 6), (0.22, 1), (0.22, 6)])
@pytest.mark.parametrize("dynamic", [False, True])
def test_rod_loads_equal_actuation_loads(mu, iterations, dynamic):
    fr = _frames(2)
    S = fr.n_frames
    fric = Friction(mu=mu, iterations=iterations, static_sign_scale_m=1e-4)
    rng = np.random.default_rng(10 + iterations)
    beta, bd = rng.normal(size=S) * 3, rng.normal(size=S) * 0.1
    kin = chain_kinematics_planar(_q(beta), fr.lengths_m)
    for j in [k for k in range(fr.n_rods) if abs(fr.holes_m[k, 1]) < 1e-12]:
        L, W, contact, nc, end, hx, V = _rod_case(fr, beta, j)
        T = np.zeros(fr.n_rods)
        T[j] = 12.0
        F = np.zeros(2 * S)
        My = np.zeros(S)
        hist = np.zeros((iterations + 1, max(nc, 1)))
        xs, sc = (bd, fric.d_sat_m_s) if dynamic else (beta, fric.static_sign_scale_m)
        Tend, n_done, ok = KC.rod_loads(
            T[j],
            hx,
            nc,
            end,
            contact,
            W[1],
            W[7],
            W[8],
            xs,
            L,
            mu,
            sc,
            iterations,
            max(fric.contact_regularization, 1e-12),
            V,
            hist,
            F,
            My,
        )
        assert ok
        Fr, Mr, info = actuation_loads(
            fr, kin, _q(beta), T, fric, planar=True, qdot=_q(bd) if dynamic else None, record=True
        )
        _close(F, np.concatenate([Fr[:, 0], Fr[:, 2]]))
        _close(My, Mr[:, 1])
        rc = info.rods[0]
        assert Tend == pytest.approx(rc.T_end_n, rel=1e-12)
        if nc:
            assert n_done == rc.iterations
            _close(hist[:n_done, :nc], rc.history_n)
            _close(V[5, :nc], rc.magnitudes_n)
            assert KC.equilibrium_residual(V, nc, T[j], Tend) == pytest.approx(
                rc.equilibrium_residual, rel=1e-6, abs=1e-12
            )


# ---- shared linalg and friction stages --------------------------------------------------------
def test_gauss_and_lu_equal_numpy_solve():
    rng = np.random.default_rng(11)
    for n in (1, 3, 8):
        K = rng.normal(size=(n, n)) + n * np.eye(n)
        B = rng.normal(size=(n, 2))
        X = B.copy()
        assert linalg.gauss_solve(K.copy(), X)
        _close(X, np.linalg.solve(K, B))
        Kc = K + 1e-20j * rng.normal(size=(n, n))
        Xc = B.astype(complex)
        assert linalg.gauss_solve(Kc.copy(), Xc)
        ref = np.linalg.solve(Kc, B)
        _close(Xc, ref)
        _close(Xc.imag, ref.imag)
        LU, piv, out = K.copy(), np.empty(n, dtype=np.int64), np.empty(n)
        assert linalg.lu_factor(LU, piv)
        linalg.lu_solve(LU, piv, B[:, 0], out)
        _close(out, np.linalg.solve(K, B[:, 0]))
    assert not linalg.gauss_solve(np.zeros((2, 2)), np.ones((2, 1)))
    assert not linalg.lu_factor(np.zeros((2, 2)), np.empty(2, dtype=np.int64))


def test_sat_sign_and_friction_iterate_equal_contact():
    for d in (-2.0, -0.5, 0.0, 0.3, 3.0, 0.2 + 1e-20j):
        for scale in (0.0, 1.0):
            got = KF.sat_sign(d, scale)
            ref = sat(np.array([d]), scale)[0]
            assert got == pytest.approx(ref, abs=1e-15) and np.imag(got) == pytest.approx(np.imag(ref), abs=1e-36)
    rng = np.random.default_rng(12)
    nc = 4
    fT, H = rng.normal(size=nc) * 5, rng.normal(size=(nc, nc)) * 0.1
    musig = 0.22 * np.tanh(rng.normal(size=nc))
    for n_iter in (1, 2, 6):
        f, ffr, hist = fT.copy(), np.zeros(nc), np.zeros((n_iter, nc))
        n_done = KF.friction_iterate(fT, H, musig, n_iter, f, ffr, hist)
        hist_ref = []
        rule = Friction(mu=0.22, iterations=n_iter)
        f_ref, ffr_ref, it, _ = friction_fixed_point(fT, lambda x: fT + H @ x, musig, rule, hist_ref)
        _close(f, f_ref)
        assert max(n_done, 1) == it
        _close(ffr, ffr_ref if ffr_ref is not None else np.zeros(nc))
        if it > 1:
            _close(hist[1:it], np.array(hist_ref[1:]))


# ---- integrator steps against scipy's -----------------------------------------------------------
def _system():
    from vp_model.kernels.planar import PlanarKernel

    fr = _frames(1)
    k = PlanarKernel(fr, G0, Friction(mu=0.22))
    T = np.zeros(fr.n_rods)
    T[np.flatnonzero(k.in_plane)[0]] = 10.0
    return k, T


def test_rk_stages_and_norm_equal_scipy():
    from scipy.integrate import RK45
    from scipy.integrate._ivp.common import norm
    from scipy.integrate._ivp.rk import rk_step

    k, T = _system()
    rng = np.random.default_rng(13)
    n = 2 * k.S
    y = np.concatenate([rng.normal(size=k.S) * 0.5, rng.normal(size=k.S) * 0.1])
    f = k.rhs(y, T)
    h = 1e-4
    ns = RK45.B.size
    K, ytmp, y_new, err, scale = np.empty((ns + 1, n)), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    atol = np.full(n, 1e-6)
    en = RK.rk_stages(y, f, h, RK45.A, RK45.B, RK45.E, 1e-3, atol, T, k.args, K, ytmp, y_new, err, scale)
    Kr = np.empty((ns + 1, n))
    y_ref, f_ref = rk_step(lambda t, x: k.rhs(x, T), 0.0, y, f, h, RK45.A, RK45.B, RK45.C, Kr)
    _close(y_new, y_ref)
    _close(K, Kr)
    sc = atol + np.maximum(np.abs(y), np.abs(y_ref)) * 1e-3
    assert en == pytest.approx(norm(Kr.T @ RK45.E * h / sc), rel=1e-12)
    assert RK.rms_norm(err, scale) == pytest.approx(norm(err / scale), rel=1e-14)


def test_radau_stages_equal_scipy():
    from scipy.integrate._ivp import radau as R
    from scipy.linalg import lu_factor, lu_solve

    for args in ((1e-3, 2e-3, 0.5, 0.8), (1e-3, -1.0, 0.5, -1.0), (1e-3, 2e-3, 0.0, 0.8)):
        got = RL.radau_factor(*args)
        ref = R.predict_factor(*[None if a < 0 else np.float64(a) for a in args])
        assert got == pytest.approx(ref, rel=1e-14)
    k, T = _system()
    n = 2 * k.S
    rng = np.random.default_rng(14)
    y = np.concatenate([rng.normal(size=k.S) * 0.3, rng.normal(size=k.S) * 0.1])
    J = k.jac(y, T)
    h = 2e-4
    LUr, LUc = np.empty((n, n)), np.empty((n, n), dtype=complex)
    pr, pc = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    RL.collocation_matrices(J, h, R.MU_REAL, R.MU_COMPLEX, LUr, pr, LUc, pc)
    Z0 = np.zeros((3, n))
    scale = 1e-6 + np.abs(y) * 1e-3
    Z = np.empty((3, n))
    counters = np.zeros(6)
    conv, n_it, rate = RL.collocation_solve(
        y,
        h,
        Z0,
        scale,
        1e-2,
        R.MU_REAL,
        complex(R.MU_COMPLEX),
        R.T,
        R.TI,
        LUr,
        pr,
        LUc,
        pc,
        T,
        k.args,
        Z,
        np.empty((12, n)),
        np.empty(n, complex),
        np.empty(n, complex),
        counters,
    )
    I = np.eye(n)
    ref = R.solve_collocation_system(
        lambda t, x: k.rhs(x, T),
        0.0,
        y,
        h,
        Z0,
        scale,
        1e-2,
        lu_factor(R.MU_REAL / h * I - J),
        lu_factor(R.MU_COMPLEX / h * I - J),
        lambda LU, b: lu_solve(LU, b),
    )
    assert conv == ref[0] and n_it == ref[1]
    _close(Z, ref[2], 1e-10)
    assert counters[0] == 3 * n_it


def test_newmark_iteration_matrix_equals_numpy():
    k, T = _system()
    n = 2 * k.S
    nq = k.S
    rng = np.random.default_rng(15)
    y = np.concatenate([rng.normal(size=nq) * 0.3, rng.normal(size=nq) * 0.1])
    J = k.jac(y, T)
    c, beta, gamma, h = 1.0, 0.25, 0.5, 1e-4
    LU, piv = np.empty((nq, nq)), np.empty(nq, dtype=np.int64)
    assert NL.iteration_matrix(J, c, beta, gamma, h, LU, piv)
    r = rng.normal(size=nq)
    out = np.empty(nq)
    linalg.lu_solve(LU, piv, r, out)
    Mi = np.eye(nq) - c * (beta * h * h * J[nq:, :nq] + gamma * h * J[nq:, nq:])
    _close(out, np.linalg.solve(Mi, r))
    # one converged Newton solve: a = f(q_base + kq a, v_base + kv a)[nq:]
    a = np.zeros(nq)
    q_base, v_base = y[:nq].copy(), y[nq:].copy()
    kq, kv = c * beta * h * h, c * gamma * h
    counters = np.zeros(7)
    tol = 1e-10 * np.max(np.abs(k.rhs(y, T)[nq:]))
    ok, it, rate, res = NL.newton_solve(
        q_base, v_base, kq, kv, a, LU, piv, T, k.args, tol, 20, np.empty(n), np.empty(nq), np.empty(nq), counters
    )
    assert ok and counters[3] == it
    f = k.rhs(np.concatenate([q_base + kq * a, v_base + kv * a]), T)
    _close(a, f[nq:], 1e-8)

"""Each spatial kernel stage (vp_model.kernels.*_spatial) against its numpy twin, to round-off.

Stages: the chain (series functions, local kinematics, frame recursion, suffix sums of
Eq. (4), mass matrix of Eq. (57)), the second-order terms (series derivatives, local bias,
frame velocities, bias accelerations of Eq. (54), inertial wrenches of Eq. (55)), the
elastic law of Eqs. (23)-(29) and the paper contact (directions, 6-row least squares, affine
map, sign rule, one rod's wrenches), real and complex (the complex step).
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import Friction, Lumping, cached_model, loads, prototype
from vp_model import contact as cnt
from vp_model import kinematics as kin
from vp_model.dynamics import kinematics as dkin

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

if vp_model.backend.numba_importable()[0]:
    from vp_model.kernels import bias_spatial as bs
    from vp_model.kernels import chain_spatial as cs
    from vp_model.kernels import contact_spatial as ct
    from vp_model.kernels import elastic_spatial as es
    from vp_model.kernels.spatial import _MAT_B, _MAT_K

TOL = 1e-13


def _close(a, b, tol=TOL, what="", scale=None):
    """max |a - b| <= tol max |b| (or tol ``scale``, the size of the terms of a cancelling difference)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.max(np.abs(b)) if scale is None else scale, 1e-300)
    assert np.max(np.abs(a - b)) <= tol * scale, (what, np.max(np.abs(a - b)) / scale)


def _frames(sub=1):
    return cached_model(prototype(), sub, Lumping()).frames


def _states(S, rng, complex_=False):
    """q (2 S,) across the series ranges: |w| < 0.1, 0.1 <= |w| < 1, |w| >= 1, with straight subsegments."""
    out = []
    for scale in (0.3, 3.0, 12.0, 35.0):
        x = np.clip(rng.normal(size=2 * S) * scale, -55, 55)
        if scale == 3.0:
            x[2:4] = 0.0
        if complex_:
            x = x + 1e-7j * rng.normal(size=x.size)
        out.append(x)
    return out


@pytest.mark.parametrize("complex_", [False, True])
def test_series_functions(complex_):
    w = np.concatenate([np.linspace(0, 0.099, 7), [0.1, 0.5, 0.999, 1.0, 3.0, 40.0]])
    if complex_:
        w = w + 1e-9j
    ref = np.array(kin.series_functions(w)).T
    got = np.array([cs.series_kinematics(v, _MAT_K) for v in w])
    _close(got, ref, what="kinematics")
    ref = np.array(dkin.series_derivatives(w)).T
    got = np.array([bs.series_bias(v, _MAT_B) for v in w])
    _close(got.real, ref.real, what="bias")
    if complex_:
        _close(got.imag, ref.imag, 1e-12, "bias imag")


@pytest.mark.parametrize("complex_", [False, True])
def test_local_frame_and_chain(complex_):
    fr = _frames(2)
    L = fr.lengths_m
    S = L.size
    dt = complex if complex_ else float
    for x in _states(S, np.random.default_rng(1), complex_):
        k = kin.chain_kinematics(x.reshape(S, 2), L)
        Rl, dpl, wll = np.empty((3, 3), dt), np.empty((2, 3), dt), np.empty((2, 3), dt)
        for m in range(S):
            pl = cs.local_frame(x[2 * m], x[2 * m + 1], L[m], _MAT_K, Rl, dpl, wll)
            _close(np.array(pl), k.p_loc[m])
            _close(Rl, k.R_loc[m])
            _close(dpl, k.dp_loc[m])
            _close(wll, k.w_loc[m])
        p, Rf, Rp = np.empty((S, 3), dt), np.empty((S, 3, 3), dt), np.empty((S, 3, 3), dt)
        Om, Pp = np.empty((S, 2, 3), dt), np.empty((S, 2, 3), dt)
        cs.chain(x, L, _MAT_K, p, Rf, Rp, Om, Pp)
        for a, b in ((p, k.p), (Rf, k.R), (Rp, k.R_parent), (Om, k.Omega), (Pp, k.P)):
            _close(a, b)


def _chain(x, L):
    S = L.size
    dt = x.dtype
    p, Rf, Rp = np.empty((S, 3), dt), np.empty((S, 3, 3), dt), np.empty((S, 3, 3), dt)
    Om, Pp = np.empty((S, 2, 3), dt), np.empty((S, 2, 3), dt)
    cs.chain(x, L, _MAT_K, p, Rf, Rp, Om, Pp)
    return p, Rf, Rp, Om, Pp


@pytest.mark.parametrize("complex_", [False, True])
def test_generalised_forces_and_mass_matrix(complex_):
    fr = _frames(2)
    L = fr.lengths_m
    S = L.size
    rng = np.random.default_rng(2)
    for x in _states(S, rng, complex_):
        k = kin.chain_kinematics(x.reshape(S, 2), L)
        p, Rf, _, Om, Pp = _chain(x, L)
        F, M = rng.normal(size=(S, 3)).astype(x.dtype), (rng.normal(size=(S, 3)) * 0.01).astype(x.dtype)
        Q = np.empty(2 * S, x.dtype)
        cs.generalised_forces(p, Om, Pp, F, M, Q)
        _close(Q, kin.generalised_forces(k, F, M).ravel())
        V, W = kin.partial_velocity_matrices(k)
        Wl = np.einsum("sji,sjk->sik", k.R, W)
        ref = np.einsum("s,sik,sil->kl", fr.mass_kg, V, V) + np.einsum("si,sik,sil->kl", fr.inertia_kg_m2, Wl, Wl)
        Mk = np.empty((2 * S, 2 * S), x.dtype)
        cs.mass_matrix(p, Rf, Om, Pp, fr.mass_kg, fr.inertia_kg_m2, Mk)
        _close(Mk, ref)


@pytest.mark.parametrize("complex_", [False, True])
def test_velocities_bias_accelerations_and_inertial_wrenches(complex_):
    fr = _frames(2)
    L = fr.lengths_m
    S = L.size
    g = np.array([1.0, -2.0, -9.0])
    rng = np.random.default_rng(3)
    for x in _states(S, rng, complex_):
        xd = (rng.normal(size=2 * S) * 2.0).astype(x.dtype)
        q, qd = x.reshape(S, 2), xd.reshape(S, 2)
        k = kin.chain_kinematics(q, L)
        uh_ref, wh_ref = dkin.local_bias(q, qd, L)
        uh, wh = np.empty(3, x.dtype), np.empty(3, x.dtype)
        for m in range(S):
            bs.local_bias(x[2 * m], x[2 * m + 1], xd[2 * m], xd[2 * m + 1], L[m], _MAT_B, uh, wh)
            _close(uh, uh_ref[m], 1e-12)
            _close(wh, wh_ref[m], 1e-12)
        p, Rf, Rp, Om, Pp = _chain(x, L)
        wm, um, om, v, al, acc = (np.empty((S, 3), x.dtype) for _ in range(6))
        bs.frame_velocities(xd, p, Om, Pp, wm, um, om, v)
        v_ref, om_ref = kin.frame_velocities(k, qd)
        _close(v, v_ref)
        _close(om, om_ref)
        bs.bias_accelerations(x, xd, L, _MAT_B, p, Rp, wm, um, om, v, al, acc)
        v2, om2, a_ref, al_ref = dkin.chain_bias_accelerations(k, qd, L)
        _close(acc, a_ref, 1e-12)
        _close(al, al_ref, 1e-12)
        # Eq. (55) as VPDynamics._terms_general: F = m g - m a, M = R (-(I alpha_l + omega_l x I omega_l))
        m, I = fr.mass_kg, fr.inertia_kg_m2
        oml = np.einsum("sji,sj->si", k.R, om_ref)
        all_ = np.einsum("sji,sj->si", k.R, al_ref)
        M_ref = np.einsum("sij,sj->si", k.R, -(I * all_ + np.cross(oml, I * oml)))
        F_ref = m[:, None] * g - m[:, None] * a_ref
        F, Mt = np.empty((S, 3), x.dtype), np.empty((S, 3), x.dtype)
        bs.inertial_wrenches(Rf, om, al, acc, m, I, m[:, None] * g[None, :], F, Mt)
        _close(F, F_ref, 1e-12)
        _close(Mt, M_ref, 1e-12)


def test_elastic_forces_and_their_nan():
    fr = _frames(2)
    S = fr.n_frames
    rng = np.random.default_rng(4)
    for x in _states(S, rng) + _states(S, rng, True):
        Q = np.zeros(2 * S, x.dtype)
        es.add_elastic_forces(x, fr.lengths_m, fr.holes_m, fr.core_ej, fr.rod_ej, Q)
        ref = loads.elastic_forces(fr, x.reshape(S, 2)).ravel()
        assert np.array_equal(np.isnan(Q), np.isnan(ref))
        ok = ~np.isnan(ref)
        _close(Q[ok], ref[ok])
    x = np.zeros(2 * S)
    x[0] = 1.5 / np.abs(fr.holes_m[:, 0]).max()  # a rod's 1 - k delta <= 0
    Q = np.zeros(2 * S)
    es.add_elastic_forces(x, fr.lengths_m, fr.holes_m, fr.core_ej, fr.rod_ej, Q)
    assert np.isnan(Q[:2]).all() and not np.isnan(Q[2:]).any()


def _rod_setup(x, fr, j):
    """The numpy twin's contact quantities of rod j (as vp_model.contact.actuation_loads)."""
    S = fr.n_frames
    q = x.reshape(S, 2)
    k = kin.chain_kinematics(q, fr.lengths_m)
    n = int(fr.rod_end_frames[j])
    contact = fr.contact_frames(j)
    r_loc = np.array([fr.holes_m[j, 0], fr.holes_m[j, 1], 0.0])
    zn = k.R[n, :, 2]
    p_rod_n = k.p[n] + k.R[n] @ r_loc - r_loc
    fhat = cnt._contact_directions(k, q, contact, False)
    Rc = k.R[contact]
    zc = Rc[:, :, 2]
    p_rod = k.p[contact] + np.einsum("cij,j->ci", Rc, r_loc) - r_loc
    A = np.concatenate([fhat, cnt.cross(p_rod, fhat)], -1).T
    c_n = np.concatenate([zn, cnt.cross(p_rod_n, zn)])
    c_c = np.concatenate([zc, cnt.cross(p_rod, zc)], -1)
    return q, n, contact, fhat, A, c_n, c_c


@pytest.mark.parametrize("complex_", [False, True])
def test_contact_rows_least_squares_and_affine_map(complex_):
    fr = _frames(2)
    S = fr.n_frames
    rng = np.random.default_rng(5)
    reg = 1e-3
    for x in _states(S, rng, complex_):
        p, Rf, _, _, _ = _chain(x, fr.lengths_m)
        for j in range(fr.n_rods):
            q, n, contact, fhat, A, c_n, c_c = _rod_setup(x, fr, j)
            nc = contact.size
            if nc == 0:
                continue
            hx, hy = fr.holes_m[j]
            for a, c in enumerate(contact):
                _close(np.array(ct.contact_direction(Rf, c, x[2 * (c + 1)], x[2 * (c + 1) + 1])), fhat[a])
            cn = np.empty(6, x.dtype)
            zn, rn = ct.end_geometry(Rf, n, hx, hy)
            ct.end_row(p, n, hx, hy, zn, rn, cn)
            _close(cn, c_n)
            Am, cc, rcv = np.empty((6, nc), x.dtype), np.empty((nc, 6), x.dtype), np.empty((nc, 3), x.dtype)
            fro2 = ct.contact_rows(x, hx, hy, contact, p, Rf, Am, cc, rcv)
            _close(Am, A)
            _close(cc, c_c)
            assert abs(fro2 - np.sum(A.real**2)) <= 1e-13 * fro2
            ok, Bm = ct.ls_operator(Am, fro2, reg)
            assert ok
            X = cnt.ls_operator(A, reg)
            _close(Bm[6:], X, 1e-11, "ls_operator")  # elimination vs LAPACK: round-off x cond
            T = 12.0
            fT_ref, H_ref = cnt.affine_contact_map(Bm[6:], c_n, c_c, np.array([0, 0, T, 0, 0, 0.0]), T)
            fT, gn = np.empty(nc, x.dtype), np.empty(nc, x.dtype)
            ct.affine_map(Bm, cn, T, fT, gn)
            # f_T = X (T c_n - b_T0): summed in another order, round-off relative to its terms
            _close(fT, fT_ref, scale=np.max(np.abs(Bm[6:]) @ (np.abs(T * c_n) + T)))
            # H = X c_c^T - (X c_n) 1^T cancels: round-off relative to its terms
            _close(ct.friction_matrix(Bm, cc, gn), H_ref, scale=np.max(np.abs(Bm[6:] @ c_c.T)))


@pytest.mark.parametrize("scale", [0.0, 2e-4, 0.05])
def test_sliding_sign(scale):
    fr = _frames(2)
    S = fr.n_frames
    rng = np.random.default_rng(6)
    for x in _states(S, rng) + [np.zeros(2 * S)]:
        x = x * 1e-3
        for j in range(fr.n_rods):
            contact = fr.contact_frames(j)
            ref = cnt.sat(loads.sliding_displacements(fr, x.reshape(S, 2), j, contact), scale)
            got = [
                ct.sliding_sign(x, fr.lengths_m, c, int(fr.rod_end_frames[j]), *fr.holes_m[j], scale) for c in contact
            ]
            _close(got, ref)


@pytest.mark.parametrize("mu,iterations", [(0.0, 6), (0.22, 1), (0.22, 6)])
@pytest.mark.parametrize("rates", [False, True])
def test_rod_loads_equal_actuation_loads(mu, iterations, rates):
    """One rod's wrenches and contact solution: the static sign rule (rates=False) on q and the
    dynamic one on q-dot, as vp_model.contact.actuation_loads."""
    fr = _frames(1)
    S = fr.n_frames
    fric = Friction(mu=mu, iterations=iterations)
    scale = fric.d_sat_m_s if rates else fric.static_sign_scale_m
    rng = np.random.default_rng(7)
    for x in _states(S, rng)[:3]:
        xd = rng.normal(size=2 * S) * 0.3
        p, Rf, _, _, _ = _chain(x, fr.lengths_m)
        k = kin.chain_kinematics(x.reshape(S, 2), fr.lengths_m)
        for j in range(fr.n_rods):
            T = np.zeros(fr.n_rods)
            T[j] = 15.0
            F_ref, M_ref, info = cnt.actuation_loads(
                fr,
                k,
                x.reshape(S, 2),
                T,
                fric,
                planar=False,
                qdot=xd.reshape(S, 2) if rates else None,
                record=not rates,
            )
            F, Mt = np.zeros((S, 3)), np.zeros((S, 3))
            contact = np.asarray(fr.contact_frames(j), dtype=np.int64)
            hist = np.zeros((iterations, contact.size))
            ok, Tend, n_done, f, ffr = ct.rod_loads(
                15.0,
                *fr.holes_m[j],
                int(fr.rod_end_frames[j]),
                contact,
                contact.size,
                x,
                xd if rates else x,
                scale,
                fr.lengths_m,
                p,
                Rf,
                mu,
                iterations,
                fric.contact_regularization,
                F,
                Mt,
                hist,
            )[:5]
            assert ok
            _close(F, F_ref, 1e-12)
            _close(Mt, M_ref, 1e-12)
            if info is not None and contact.size:
                rc = info.rods[0]
                _close(f, rc.magnitudes_n, 1e-12)
                _close(Tend, rc.T_end_n, 1e-12)
                assert n_done == rc.iterations
                _close(hist[:n_done], rc.history_n, 1e-12)

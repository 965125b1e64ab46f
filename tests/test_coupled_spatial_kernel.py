"""The compiled spatial coupled residual (vp_model.kernels.coupled_spatial) equals its numpy twins.

Each stage (twist series, arc locals, chain, suffix forces) against its numpy twin, then the
whole residual, the Jacobian, the record and the Newton step against
:class:`vp_model.coupled.system.CoupledSystem`'s numpy path, all at round-off (1e-12 of the
largest magnitude; real lanes and complex-step lanes, both parts), and the solved equilibria
of the spatial paper cases (tied and free holes, with the core's twist) on both paths.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, Lumping, VPOptions, prototype, solve_static
from vp_model.coupled import coupled_system
from vp_model.coupled.chain import arc_chain
from vp_model.kinematics import chain_kinematics, generalised_forces, local_kinematics
from vp_model.twist_kinematics import local_kinematics_twist, twist_series

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
G = np.array([-1.0, 2.0, -9.81])


def _close(got, ref, rel=1e-12):
    got, ref = np.asarray(got), np.asarray(ref)
    for part in (np.real, np.imag):
        scale = max(float(np.max(np.abs(part(ref)), initial=0.0)), 1e-300)
        assert np.max(np.abs(part(got) - part(ref)), initial=0.0) <= rel * scale


def _systems(holes, torsion, m=None):
    opts = dict(contact="coupled", holes=holes, torsion=torsion, rod_subsegments=m)
    s = coupled_system(DESIGN, VPOptions(backend="numba", **opts), False)
    s_np = coupled_system(DESIGN, VPOptions(backend="numpy", **opts), False)
    return s, s_np


def _state(s, seed=3):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=s.n) * 0.5
    ell = s.len_idx[s.len_idx >= 0]
    x[ell] = 0.03 + 0.01 * rng.random(ell.size)
    return x, 30 * rng.random(s.R), rng.random((s.R, s.e_max)), rng


@pytest.mark.parametrize("w", [0.0, 1e-4, 0.05, 0.0999, 0.1, 0.7, 4.0, 0.03 + 1e-20j, 2.0 + 1e-20j])
def test_twist_series_matches_numpy(w):
    from vp_model.kernels import twist_arc as ta

    _close(np.array(ta.twist_series(complex(w), ta.SERIES, ta.SERIES_LIMIT)), np.array(twist_series(w)), 1e-14)


@pytest.mark.parametrize("scale", [1e-3, 3.0, 20.0])
def test_arc_locals_match_numpy_core_and_rod(scale):
    from vp_model.kernels import coupled_spatial_stages as st
    from vp_model.kernels import twist_arc as ta

    rng = np.random.default_rng(5)
    S = 6
    L = 0.02 + 0.03 * rng.random(S)
    q = rng.normal(size=(S, 3)) * scale + 1j * 1e-20 * rng.normal(size=(S, 3))
    x = q.ravel()
    idx = np.full((S, 4), -1, dtype=np.int64)
    idx[:, :3] = np.arange(3 * S).reshape(S, 3)
    out = [np.zeros((S, 3), complex)] + [np.zeros((S, 3, 3), complex) for _ in range(3)]
    st.arc_locals(x, idx, L, 1, False, ta.SERIES, ta.SERIES_LIMIT, 0, S, *out)
    for got, ref in zip(out, local_kinematics_twist(q, L)):
        _close(got, ref)
    # a rod's arcs: (beta, gamma) and the arc length x[3] / m; the third row is d/dh
    xr = np.concatenate([q[:, :2].ravel(), [0.05 + 0j]])
    idx = np.full((S, 4), -1, dtype=np.int64)
    idx[:, :2] = np.arange(2 * S).reshape(S, 2)
    idx[:, 3] = 2 * S
    st.arc_locals(xr, idx, np.zeros(S), 2, True, ta.SERIES, ta.SERIES_LIMIT, 0, S, *out)
    h = np.full(S, 0.025)
    p_loc, R_loc, dp, wl = local_kinematics(q[:, :2], h)
    _close(out[0], p_loc)
    _close(out[1], R_loc)
    _close(out[2][:, :2], dp)
    _close(out[3][:, :2], wl)
    _close(out[2][:, 2], R_loc[:, :, 2])
    _close(out[3][:, 2], np.stack([-q[:, 1], q[:, 0], 0 * q[:, 0]], -1))


def test_chain_and_suffix_forces_match_numpy():
    from vp_model.kernels import coupled_spatial_stages as st
    from vp_model.kernels import twist_arc as ta

    rng = np.random.default_rng(7)
    S = 7
    L = 0.02 + 0.03 * rng.random(S)
    q = rng.normal(size=(S, 3)) * 4 + 1j * 1e-20 * rng.normal(size=(S, 3))
    idx = np.full((S, 4), -1, dtype=np.int64)
    idx[:, :3] = np.arange(3 * S).reshape(S, 3)
    loc = [np.zeros((S, 3), complex)] + [np.zeros((S, 3, 3), complex) for _ in range(3)]
    st.arc_locals(q.ravel(), idx, L, 1, False, ta.SERIES, ta.SERIES_LIMIT, 0, S, *loc)
    ch = [np.zeros((S, 3), complex)] + [np.zeros((S, 3, 3), complex) for _ in range(3)]
    eye = np.broadcast_to(np.eye(3, dtype=complex), (2, 3, 3)).copy()
    st.chain_run(eye, np.zeros((2, 3), complex), 0, 0, S, *loc, 3, *ch)
    kin = chain_kinematics(q, L)
    for got, ref in zip(ch, (kin.p, kin.R, kin.Omega, kin.P)):
        _close(got, ref)
    F = rng.normal(size=(S, 3)) + 0j
    M = rng.normal(size=(S, 3)) * 0.1 + 1j * 1e-20 * rng.normal(size=(S, 3))
    Q = np.zeros((S, 3), complex)
    st.suffix_forces(S, ch[0], F, M, ch[2], ch[3], 3, Q)
    _close(Q, generalised_forces(kin, F, M))
    # a rod chain from a hole point, arc lengths free: vp_model.coupled.chain.arc_chain
    b, g, h = q[:, 0].real, q[:, 1].real, L
    ref = arc_chain(b, g, h, np.array([0.004, -0.003, 0.0]))
    xr = np.concatenate([np.stack([b, g], -1).ravel(), h])
    idx = np.full((S, 4), -1, dtype=np.int64)
    idx[:, :2] = np.arange(2 * S).reshape(S, 2)
    idx[:, 3] = 2 * S + np.arange(S)
    st.arc_locals(xr.astype(complex), idx, np.zeros(S), 1, True, ta.SERIES, ta.SERIES_LIMIT, 0, S, *loc)
    p0 = np.zeros((2, 3), complex)
    p0[1] = [0.004, -0.003, 0.0]
    st.chain_run(eye, p0, 1, 0, S, *loc, 3, *ch)
    for got, ref_ in zip(ch, (ref.p, ref.R, ref.Omega, ref.P)):
        _close(got, ref_)


@pytest.mark.parametrize("holes", ["tied", "free"])
@pytest.mark.parametrize("torsion", [True, False])
@pytest.mark.parametrize("friction", [False, True])
def test_residual_and_jacobian_match_numpy(holes, torsion, friction):
    s, s_np = _systems(holes, torsion)
    k = s.kernel()
    assert k is not None and hasattr(k, "residual_and_jacobian")
    x, T, phi, rng = _state(s)
    phi = phi if friction else None
    _close(s.residual(x[None], T, G, phi), s_np.residual(x[None], T, G, phi))
    X = x[None] + 1j * 1e-20 * rng.normal(size=(3, s.n))
    _close(s.residual(X, T, G, phi), s_np.residual(X, T, G, phi))
    r, J = s.residual_and_jacobian(x, T, G, phi)
    r0, J0 = s_np.residual_and_jacobian(x, T, G, phi)
    _close(r, r0)
    _close(J, J0)
    # and the Jacobian is the residual's derivative (central differences, a few columns)
    for col in (0, s.n_core - 1, s.n_core + 3, s.len_idx[0, 0]):
        e = np.zeros(s.n)
        e[col] = 1e-7
        fd = (s.residual(x + e, T, G, phi)[0] - s.residual(x - e, T, G, phi)[0]) / 2e-7
        assert np.max(np.abs(fd - J[:, col])) <= 1e-5 * max(np.max(np.abs(J[:, col])), 1.0)


def test_rod_subsegments_and_record_and_step():
    s, s_np = _systems("tied", True, m=3)
    x, T, phi, _ = _state(s, seed=9)
    r, J = s.residual_and_jacobian(x, T, G, phi)
    r0, J0 = s_np.residual_and_jacobian(x, T, G, phi)
    _close(r, r0)
    _close(J, J0)
    res, rec = s.residual(x[None], T, G, phi, record=True)
    res0, rec0 = s_np.residual(x[None], T, G, phi, record=True)
    _close(res, res0)
    _close(rec["kin"].p, rec0["kin"].p)
    _close(rec["kin"].R, rec0["kin"].R)
    valid = (s.pt_idx[..., 0] >= 0)[None, :, :, None]
    for key in ("p_hole", "p_rod", "t_rod", "couple"):
        _close(np.where(valid, rec[key], 0), np.where(valid, rec0[key], 0))
    for key in ("dx", "dy", "dz", "q", "beta", "gamma", "ell", "mu", "nu", "F_on_rod"):
        _close(rec[key], rec0[key])
    J = J + np.diag(np.where(np.arange(s.n) >= s.n_primal, 0.0, 1e3))  # a regular KKT matrix
    dx, dx0 = s.newton_step(J, r), s.newton_step_numpy(J, r)
    for d in (dx, dx0):  # both solve J dx = -r (to the conditioning's round-off)
        assert np.max(np.abs(J @ d + r)) <= 1e-9 * np.max(np.abs(r))
    _close(dx, dx0, 1e-8)


LUMP = Lumping(mass="geometry", inertia="geometry", wire="tributary")
CASES = [{"2-1": 10.0}, {"1-2": 30.0}, {"1-2": 25.0, "2-1": 10.0}]


@pytest.mark.parametrize("tensions", CASES)
@pytest.mark.parametrize("holes", ["tied", "free"])
def test_solved_equilibria_match_numpy(tensions, holes):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    out = {}
    for be in ("numba", "numpy"):
        out[be] = solve_static(DESIGN, load, VPOptions(contact="coupled", holes=holes, lumping=LUMP, backend=be))
    a, b = out["numba"], out["numpy"]
    assert a.converged and b.converged
    assert a.backend["ran"] == "numba" and b.backend["ran"] == "numpy"
    assert a.details["torsion"] and a.iterations == b.iterations
    assert np.max(np.abs(a.disk_positions_m - b.disk_positions_m)) <= 1e-12
    assert np.max(np.abs(np.asarray(a.details["twist_per_m"]) - b.details["twist_per_m"])) <= 1e-9
    for name in a.contact_forces_n:
        assert np.max(np.abs(a.contact_forces_n[name] - b.contact_forces_n[name])) <= 1e-8


@pytest.mark.parametrize("n, m", [(1, 1), (7, 3), (40, 25)])
def test_gauss_solve_matches_lapack(n, m):
    from vp_model.kernels.coupled_spatial_step import gauss_solve

    rng = np.random.default_rng(n)
    A = rng.normal(size=(n, n))
    if n > 1:
        A[0, 0] = 0.0  # a zero leading entry: the row exchange is needed
    B = rng.normal(size=(n, m))
    W = np.ascontiguousarray(np.concatenate([A, B], 1))
    assert gauss_solve(W, n, m)
    X = np.linalg.solve(A, B)
    assert np.max(np.abs(W[:, n:] - X)) <= 1e-11 * np.linalg.cond(A) * np.max(np.abs(X))
    assert np.max(np.abs(A @ W[:, n:] - B)) <= 1e-12 * np.max(np.abs(A)) * np.max(np.abs(W[:, n:])) * n


def test_gauss_solve_and_the_step_report_a_singular_matrix():
    from vp_model.kernels.coupled_spatial_step import gauss_solve

    A = np.array([[1.0, 2.0, 0.5], [2.0, 4.0, 1.0], [0.0, 1.0, 3.0]])  # rows 0, 1 dependent
    assert not gauss_solve(np.ascontiguousarray(np.concatenate([A, np.ones((3, 1))], 1)), 3, 1)
    s, _ = _systems("free", True)
    k = s.kernel()
    with pytest.raises(np.linalg.LinAlgError):
        k.newton_step(np.zeros((s.n, s.n)), np.ones(s.n))

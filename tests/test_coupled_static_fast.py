"""The coupled statics' faster compiled path against the previous path and against numpy twins.

Held to round-off (or to the bit where the arithmetic is the same): the lane stages with their
angles' cosines and sines passed in (:mod:`vp_model.kernels.coupled_lanes`) against the stages
of :mod:`vp_model.kernels.coupled_stages`; the compiled start (the planar Jacobian's ``want_j`` 2
and the spatial kernel's ``mode`` 3) against numpy's least squares on the full Jacobian; the tied rods' KKT
step (:func:`vp_model.kernels.coupled_newton.block_step` with ``square``) against a dense solve; the Newton loop's
Jacobian count; the whole static solve (planar and spatial, tied and free, with friction)
against the previous path (``fast_planar(False)``: every field of the result) and the numpy
backend; the vectorised disk-overlap check against its loop.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, Lumping, VPOptions, prototype, solve_static
from vp_model.coupled import statics as cst
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LUMP = Lumping(mass="geometry", inertia="geometry", wire="tributary")


def _opts(holes, backend="numba", mu=0.0, m=None):
    fric = Friction(mu=mu, tol=1e-10) if mu else Friction()
    return VPOptions(contact="coupled", holes=holes, lumping=LUMP, backend=backend, friction=fric, rod_subsegments=m)


def _cplx(rng, *shape, eps=1e-20):
    return rng.normal(size=shape) + 1j * eps * rng.normal(size=shape)


def test_cos_sin_equals_numba_complex_trig():
    import numba

    from vp_model.kernels.coupled_lanes import cos_sin

    @numba.njit(cache=False)
    def ref(z):
        return np.cos(z), np.sin(z)

    rng = np.random.default_rng(0)
    for z in list(_cplx(rng, 50)) + [0.3 + 0j, -2.0 - 0j, 1.0 + 1e-3j, 5.0 - 2.0j]:
        c, s = cos_sin(z)
        rc, rs = ref(z)
        assert (c, s) == (rc, rs)  # the same bits (the complex step and beyond)


def test_lane_stages_equal_the_stages():
    from vp_model.kernels import coupled_lanes as cl
    from vp_model.kernels.coupled_jacobian import place_chain, place_chain_from
    from vp_model.kernels.coupled_stages import hole_compatibility, multiplier_wrenches

    s = cst.coupled_system(DESIGN, _opts("tied"), True)
    from vp_model.kernels.coupled_fast import fast_for

    k = fast_for(s)
    Lc, mass, kstiff, df, rx, ei, end, m, curv, lenx, ptx, ptz, tan0 = k.args[:13]
    rng = np.random.default_rng(1)
    S, A = s.S, s.A_max
    for j in range(s.R):
        e = int(end[j])
        loc = _cplx(rng, 7, A) * 0.01
        base = np.zeros((9, A), complex)
        place_chain(loc, e * m, rx[j], base)
        for a0 in (0, 1, e * m - 1):
            out, ref = np.zeros((9, A), complex), np.zeros((9, A), complex)
            cl.chain_from(loc, a0, e * m, rx[j], base, out)
            place_chain_from(loc, a0, e * m, rx[j], base, ref)
            assert np.array_equal(out, ref)
        core = _cplx(rng, 7, S) * 0.1
        rod = _cplx(rng, 9, A) * 0.1
        x = _cplx(rng, s.n)
        ctr = np.array([[cl.cos_sin(z)[0] for z in core[2]], [cl.cos_sin(z)[1] for z in core[2]]])
        rtr = np.zeros((2, e), complex)
        o, o_ref = np.zeros(s.n, complex), np.zeros(s.n, complex)
        rw, rw_ref = np.zeros((3, A), complex), np.zeros((3, A), complex)
        cw = _cplx(rng, 3, S)
        cw_ref = cw.copy()
        cl.station_rows(o, x, j, e, m, df, rx[j], core, ctr, rod, rtr, ptx, ptz, tan0, 0, True, rw, cw, True, True)
        hole_compatibility(o_ref, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0)
        multiplier_wrenches(x, j, e, m, df, rx[j], core, rod, ptx, ptz, tan0, rw_ref, cw_ref)
        assert np.array_equal(o, o_ref)
        assert np.array_equal(rw[:, : e * m], rw_ref[:, : e * m]) and np.array_equal(cw, cw_ref)
        # from station k0 on (a rod lane): the earlier rows left as they were, the rest the same
        k0 = e // 2
        o2 = np.full(s.n, 7.0 + 0j)
        cl.station_rows(o2, x, j, e, m, df, rx[j], core, ctr, rod, rtr, ptx, ptz, tan0, k0, True, rw, cw, False, False)
        rows_late = [r_ for k in range(k0, e) for r_ in (ptx[j, k], ptz[j, k], tan0[j, k]) if r_ >= 0]
        rows_early = [r_ for k in range(k0) for r_ in (ptx[j, k], ptz[j, k], tan0[j, k]) if r_ >= 0]
        assert np.array_equal(o2[rows_late], o_ref[rows_late]) and np.all(o2[rows_early] == 7.0)


@pytest.mark.parametrize("holes,m", [("tied", None), ("free", None), ("tied", 3)])
def test_jacobian_equals_numpy_system(holes, m):
    from vp_model.kernels.coupled_fast import fast_for

    s = cst.coupled_system(DESIGN, _opts(holes, m=m), True)
    sn = cst.coupled_system(DESIGN, _opts(holes, "numpy", m=m), True)
    rng = np.random.default_rng(2)
    x = rng.normal(size=s.n) * 0.5
    x[: s.n_core] *= 4.0
    x[s.len_idx[s.len_idx >= 0]] = 0.01 * (1 + 0.05 * rng.normal(size=int(np.sum(s.len_idx >= 0))))
    T, g, phi = rng.uniform(0, 30, s.R), np.array([-1.0, 0.0, -9.81]), rng.normal(size=(s.R, s.e_max))
    r0, J0 = sn.residual_and_jacobian(x, T, g, phi)
    r, J = fast_for(s).residual_and_jacobian(x, T, g, phi)
    assert np.max(np.abs(r - r0)) <= 1e-12 * np.max(np.abs(r0))
    assert np.max(np.abs(J - J0)) <= 1e-11 * np.max(np.abs(J0))


@pytest.mark.parametrize("planar", [True, False])
@pytest.mark.parametrize("holes", ["tied", "free"])
def test_start_multipliers_match_numpy_lstsq(planar, holes):
    s = cst.coupled_system(DESIGN, _opts(holes), planar)
    rng = np.random.default_rng(4)
    T, g = rng.uniform(0, 30, s.R), np.array([0.0, 0.0, -9.81])
    q = np.zeros((s.S, 2))
    q[:, 0] = rng.normal(size=s.S) * 3
    if not planar:
        q[:, 1] = rng.normal(size=s.S) * 3
    new = cst.initial_guess(s, q, T, g)
    old = cst.fast_planar(False)
    try:
        ref = cst.initial_guess(s, q, T, g)  # numpy's lstsq on the full Jacobian
    finally:
        cst.fast_planar(old)
    # free holes: the normal equations square G's condition number, ~4e-8 of numpy's lstsq (SVD)
    # here; tied holes: G is square, solved as G^T lam = -r (measured 7.6e-13 / 4.1e-12)
    assert np.max(np.abs(new - ref)) <= (1e-10 if holes == "tied" else 1e-6) * np.max(np.abs(ref))
    assert np.array_equal(new[: s.n_primal], ref[: s.n_primal])  # the primal unknowns untouched
    # and each rod's least-squares optimality G (r_rows + G^T lam) = 0 (the full numpy Jacobian)
    sn = cst.coupled_system(DESIGN, _opts(holes, "numpy"), planar)
    r, J = sn.residual_and_jacobian(new, T, g)
    for cols, mult in zip(s.rod_cols, s.rod_rows_c):
        G = J[np.ix_(mult, cols)]
        assert np.max(np.abs(G @ r[cols])) <= 1e-9 * np.max(np.abs(G)) * np.max(np.abs(J[cols][:, : s.n_primal]))


def test_spatial_mode3_equals_full_jacobian_entries():
    s = cst.coupled_system(DESIGN, _opts("tied"), False)
    k = s.kernel()
    from vp_model.kernels.coupled_spatial import spatial_kernel

    rng = np.random.default_rng(6)
    x = cst.concentric_rods(s, rng.normal(size=(s.S, 2)))
    T, g = rng.uniform(0, 20, s.R), np.array([0.0, 0.0, -9.81])
    r1, J1 = k.residual_and_jacobian(x, T, g)
    Z = x.astype(complex).reshape(1, -1)
    out = np.zeros_like(Z)
    J3 = np.full((s.n, s.n), np.nan)
    spatial_kernel(3, Z, out, J3, *k.lanes, k.n_primal, T, g, k._nophi, False, *k.args, *k._rec)
    assert np.array_equal(out[0].real, r1)
    for cols, mult in zip(s.rod_cols, s.rod_rows_c):
        assert np.array_equal(J3[np.ix_(mult, cols)], J1[np.ix_(mult, cols)])


@pytest.mark.parametrize("holes,m", [("tied", None), ("free", None), ("tied", 3)])
def test_kkt_step_matches_dense_solve(holes, m):
    from vp_model.kernels.coupled_fast import fast_for

    s = cst.coupled_system(DESIGN, _opts(holes, m=m), True)
    k = fast_for(s)
    rng = np.random.default_rng(7)
    x = cst.initial_guess(s, rng.normal(size=(s.S, 2)) * [3, 0], rng.uniform(0, 30, s.R), np.zeros(3))
    r, J = k.residual_and_jacobian(x, rng.uniform(0, 30, s.R), np.array([0.0, 0.0, -9.81]))
    dx = k.kkt_step(J, r)
    ref = np.linalg.solve(J, -r)
    assert np.max(np.abs(dx - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert np.max(np.abs(dx - k.step(J, r)[0])) <= 1e-9 * np.max(np.abs(ref))


def test_newton_forms_the_jacobian_only_where_a_step_follows(monkeypatch):
    from vp_model.kernels.coupled_fast import PlanarCoupledFast

    calls = {"J": 0, "r": 0}
    orig = PlanarCoupledFast.residual_and_jacobian

    def counted(self, x, tensions, gravity, phi=None, jacobian=True):
        calls["J" if jacobian else "r"] += 1
        return orig(self, x, tensions, gravity, phi, jacobian)

    monkeypatch.setattr(PlanarCoupledFast, "residual_and_jacobian", counted)
    from vp_model.kernels import coupled_fast

    for chords, expect in ((False, {"J": 2, "r": 1}), (True, {"J": 1, "r": 2})):
        monkeypatch.setitem(coupled_fast.CHORDS, "on", chords)
        calls.update(J=0, r=0)
        res = solve_static(DESIGN, LoadCase(tensions_n={"2-2": 30.0}, gravity_m_s2=9.81), _opts("tied"))
        assert res.converged and res.iterations == 2  # from the tied start (vp_model.coupled.start)
        # without chords: a Jacobian at the start and the first iterate, the last a residual; with
        # them the first iterate's residual alone, its step a chord step on the start's Jacobian
        assert calls == expect, chords


def _compare(ref, new, path=""):
    """Every field of two results' dictionaries: the same keys, types, lengths, strings, and
    numbers equal to round-off (relative 1e-9 of the quantity's scale at the top of the path)."""
    if isinstance(ref, dict):
        assert set(ref) == set(new), path
        for k in ref:
            if k not in ("wall_time_s", "kernels"):
                _compare(ref[k], new[k], f"{path}/{k}")
    elif isinstance(ref, (list, tuple)):
        assert len(ref) == len(new), path
        a = np.asarray(ref, dtype=object)
        if a.size and all(isinstance(v, (float, int)) for v in a.ravel()) and not isinstance(ref[0], bool):
            fa, fb = np.asarray(ref, dtype=float), np.asarray(new, dtype=float)
            assert np.allclose(fa, fb, rtol=1e-9, atol=1e-9 * max(np.max(np.abs(fa)), 1e-12) + 1e-15), path
        else:
            for i, (u, v) in enumerate(zip(ref, new)):
                _compare(u, v, f"{path}[{i}]")
    elif isinstance(ref, float):
        if "residual" in path:  # the converged residual: at the round-off floor, below tol
            assert new <= 1e-9 and ref <= 1e-9, path
        else:
            assert new == pytest.approx(ref, rel=1e-9, abs=1e-12), path
    else:
        assert type(ref) is type(new) and ref == new, path


@pytest.mark.parametrize(
    "tensions,holes,mu",
    [({"2-2": 30.0}, "tied", 0.0), ({"1-1": 25.0, "2-2": 15.0}, "free", 0.0), ({"1-1": 30.0}, "tied", 0.22),
     ({"1-2": 30.0}, "tied", 0.0), ({"1-2": 25.0, "2-1": 10.0}, "free", 0.0), ({"2-1": 10.0}, "free", 0.22)],
)  # fmt: skip
def test_static_solve_equals_previous_path(tensions, holes, mu):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    o = _opts(holes, mu=mu)
    old = cst.fast_planar(False)
    try:
        ref = solve_static(DESIGN, load, o)
    finally:
        cst.fast_planar(old)
    new = solve_static(DESIGN, load, o)
    assert ref.converged and new.converged and new.iterations == ref.iterations
    assert np.max(np.abs(new.disk_positions_m - ref.disk_positions_m)) <= 1e-12  # m
    _compare(ref.to_dict(), new.to_dict())
    assert new.backend["ran"] == "numba"


@pytest.mark.parametrize("tensions,holes", [({"2-2": 30.0}, "tied"), ({"1-2": 30.0}, "free")])
def test_static_solve_matches_numpy_backend(tensions, holes):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    new = solve_static(DESIGN, load, _opts(holes))
    ref = solve_static(DESIGN, load, _opts(holes, "numpy"))
    assert ref.converged and new.converged
    # within the Newton tolerance (1e-9 1/m of equivalent curvature: ~tol L^2 of position)
    assert np.max(np.abs(new.disk_positions_m - ref.disk_positions_m)) <= 1e-10


def test_overlap_check_equals_its_loop():
    from vp_model.model import cached_model
    from vp_model.statics import checks

    fr = cached_model(DESIGN, 1, LUMP).frames
    design = fr.design
    rng = np.random.default_rng(8)
    for scale in (1.0, 30.0, 80.0):
        q = rng.normal(size=(fr.n_frames, 2)) * scale
        err, warns = checks.curvature_checks(fr, q)
        # the previous loop over the pairs of consecutive disks
        L = fr.lengths_m
        disks = [design.segments[s].disk for s in design.disk_segment]
        ks = np.linalg.norm(q * L[:, None], axis=1) / L
        bad = []
        for i in range(design.n_disks - 1):
            a, b = disks[i], disks[i + 1]
            if a is None or b is None:
                continue
            L0, k = float(L[i + 1]), float(ks[i + 1])
            R, t = max(a.radius_m, b.radius_m), 0.5 * (a.thickness_m + b.thickness_m)
            if k * R > 1.0 - t / L0:
                bad.append((i + 1, k * R, 1.0 - t / L0))
        overlap = [w for w in warns if "overlap at their rims" in w]
        if bad:
            d, kr, lim = max(bad, key=lambda x: x[1])
            assert overlap == [
                f"disks {d} and {d + 1} overlap at their rims (k R = {kr:.3f} > 1 - t / L0 = {lim:.3f}; {len(bad)} "
                "pair(s) of consecutive disks): disk-disk contact is not modelled, so this pose is not reachable"
            ]
        else:
            assert overlap == []
    assert any("overlap" in w for w in checks.curvature_checks(fr, np.full((fr.n_frames, 2), 80.0))[1])


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_spatial_square_step_matches_dense_solve(holes):
    s = cst.coupled_system(DESIGN, _opts(holes), False)
    k = s.kernel()
    rng = np.random.default_rng(9)
    x = cst.initial_guess(s, rng.normal(size=(s.S, 2)), rng.uniform(0, 20, s.R), np.zeros(3))
    r, J = k.residual_and_jacobian(x, rng.uniform(0, 20, s.R), np.array([0.0, 0.0, -9.81]))
    dx = k.newton_step(J, r, square=True)
    ref = np.linalg.solve(J, -r)
    assert np.max(np.abs(dx - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert np.max(np.abs(dx - k.newton_step(J, r))) <= 1e-9 * np.max(np.abs(ref))

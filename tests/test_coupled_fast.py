"""The compiled planar Newton of the coupled contact (vp_model.kernels.coupled_fast) against the
previous path (CoupledSystem.residual_and_jacobian, newton_kkt in Python, the recorded residual).

Held to round-off: the residual and the exact Jacobian (against the numpy system's own complex
step) on random states with and without friction forces, tied and free holes, 1 and 3 rod
subsegments; the block-arrow step against a dense solve; the compiled least-squares start
against numpy's; the whole static solve (tied, free, with friction) against the previous path.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, Lumping, VPOptions, prototype, solve_static
from vp_model.coupled import statics as cst
from vp_model.coupled.statics import coupled_system
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LUMP = Lumping(mass="geometry", inertia="geometry", wire="tributary")


def _systems(holes, m):
    o = VPOptions(contact="coupled", holes=holes, lumping=LUMP, backend="numba", rod_subsegments=m)
    on = VPOptions(contact="coupled", holes=holes, lumping=LUMP, backend="numpy", rod_subsegments=m)
    return coupled_system(DESIGN, o, True), coupled_system(DESIGN, on, True)


def _state(s, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=s.n) * 0.5
    x[: s.n_core] *= 4.0  # core curvatures (1/m)
    x[s.len_idx[s.len_idx >= 0]] = 0.01 * (1 + 0.05 * rng.normal(size=int(np.sum(s.len_idx >= 0))))
    T = rng.uniform(0, 30, s.R)
    phi = rng.normal(size=(s.R, s.e_max))
    return x, T, phi


@pytest.mark.parametrize("holes,m", [("tied", None), ("free", None), ("free", 3), ("tied", 3)])
@pytest.mark.parametrize("friction", [False, True])
def test_residual_and_jacobian_match_numpy(holes, m, friction):
    from vp_model.kernels.coupled_fast import fast_for

    s, sn = _systems(holes, m)
    k = fast_for(s)
    g = np.array([-1.0, 0.0, -9.81])
    for seed in range(2):
        x, T, phi = _state(s, seed)
        ph = phi if friction else None
        r0, J0 = sn.residual_and_jacobian(x, T, g, ph)
        r, J = k.residual_and_jacobian(x, T, g, ph)
        assert np.max(np.abs(r - r0)) <= 1e-12 * np.max(np.abs(r0))
        assert np.max(np.abs(J - J0)) <= 1e-11 * np.max(np.abs(J0))
        # and against a central finite difference of the residual (an independent check)
        c = s.n_core + 1
        d = 1e-6
        xp, xm = x.copy(), x.copy()
        xp[c] += d
        xm[c] -= d
        fd = (k.residual(xp, T, g, ph) - k.residual(xm, T, g, ph)) / (2 * d)
        assert np.max(np.abs(fd - J[:, c])) <= 1e-6 * max(np.max(np.abs(J[:, c])), 1.0)


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_block_step_matches_dense_solve(holes):
    from vp_model.kernels.coupled_fast import fast_for

    s, _ = _systems(holes, None)
    k = fast_for(s)
    x, T, _ = _state(s, 3)
    r, J = k.residual_and_jacobian(x, T, np.zeros(3))
    dx, Kinv = k.step(J, r, kinv=True)
    ref = np.linalg.solve(J, -r)
    assert np.max(np.abs(dx - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert np.allclose(Kinv, np.linalg.inv(s.rod_blocks(J)), rtol=1e-9, atol=1e-9 * np.abs(Kinv).max())


def test_multipliers_match_lstsq():
    s, sn = _systems("free", None)
    x, T, _ = _state(s, 4)
    g = np.array([0.0, 0.0, -9.81])
    x[s.n_primal :] = 0.0
    old = cst.fast_planar(True)
    try:
        fast = cst.initial_guess(s, x[: s.n_core].reshape(s.S, 1).repeat(2, 1) * [1, 0], T, g)
        cst.fast_planar(False)
        ref = cst.initial_guess(s, x[: s.n_core].reshape(s.S, 1).repeat(2, 1) * [1, 0], T, g)
    finally:
        cst.fast_planar(old)
    assert np.max(np.abs(fast - ref)) <= 1e-8 * np.max(np.abs(ref))


@pytest.mark.parametrize(
    "holes,tensions,mu",
    [("tied", {"1-1": 30.0}, 0.0), ("free", {"2-2": 30.0}, 0.0), ("free", {"1-1": 25.0, "2-2": 15.0}, 0.22),
     ("tied", {"1-1": 30.0}, 0.22)],
)  # fmt: skip
def test_static_solve_matches_previous_path(holes, tensions, mu):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    fric = Friction(mu=mu, tol=1e-10) if mu else Friction()
    o = VPOptions(contact="coupled", holes=holes, lumping=LUMP, backend="numba", friction=fric)
    old = cst.fast_planar(False)
    try:
        ref = solve_static(DESIGN, load, o)
        cst.fast_planar(True)
        new = solve_static(DESIGN, load, o)
    finally:
        cst.fast_planar(old)
    assert ref.converged and new.converged
    assert new.iterations == ref.iterations
    scale = np.max(np.abs(ref.disk_positions_m))
    assert np.max(np.abs(new.disk_positions_m - ref.disk_positions_m)) <= 1e-10 * scale
    assert np.max(np.abs(new.curvatures_per_m - ref.curvatures_per_m)) <= 1e-10 * np.max(np.abs(ref.curvatures_per_m))
    for name, f in ref.contact_forces_n.items():
        assert np.max(np.abs(new.contact_forces_n[name] - f)) <= 1e-9 * max(np.max(np.abs(f)), 1e-12)
    for name, rd in ref.details["rods"].items():
        nd = new.details["rods"][name]
        assert abs(nd["end_tension_n"] - rd["end_tension_n"]) <= 1e-9 * max(abs(rd["end_tension_n"]), 1.0)
        assert np.allclose(nd["sliding_displacement_m"], rd["sliding_displacement_m"], rtol=1e-8, atol=1e-13)


def test_core_frames_match_numpy_chain():
    from vp_model.kernels.coupled_fast import core_frames
    from vp_model.kinematics import chain_kinematics_planar

    s, _ = _systems("free", None)
    rng = np.random.default_rng(5)
    b = rng.normal(size=s.S) * 5
    x, z, th = core_frames(b, s.frames.lengths_m)
    q = np.zeros((1, s.S, 2))
    q[0, :, 0] = b
    kin = chain_kinematics_planar(q, s.frames.lengths_m)
    assert np.allclose(x, kin.p[0, :, 0], rtol=0, atol=1e-15)
    assert np.allclose(z, kin.p[0, :, 2], rtol=0, atol=1e-15)
    assert np.allclose(np.cos(th), kin.R[0, :, 0, 0], rtol=0, atol=1e-14)

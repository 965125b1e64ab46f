"""The compiled planar residual of the coupled contact equals its numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate, solve_static
from vp_model.coupled import coupled_system

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()


def _systems(**kw):
    """(compiled, numpy) coupled systems of the prototype for the same options, planar."""
    return tuple(
        coupled_system(DESIGN, VPOptions(contact="coupled", backend=b, **kw), True) for b in ("numba", "numpy")
    )


def _random_state(s, rng, lanes=3):
    X = rng.normal(size=(lanes, s.n)) * 0.5
    ell = s.len_idx[s.len_idx >= 0]
    X[:, ell] = 0.03 + 0.01 * rng.random(size=(lanes, ell.size))  # span lengths near the spacing (m)
    return X


@pytest.mark.parametrize("holes", ["tied", "free"])
@pytest.mark.parametrize("m", [None, 3])
@pytest.mark.parametrize("friction", [False, True])
def test_residual_equals_numpy_on_random_states(holes, m, friction):
    s, s_np = _systems(holes=holes, rod_subsegments=m)
    assert s.kernel() is not None and s_np.kernel() is None
    rng = np.random.default_rng(7)
    X = _random_state(s, rng)
    T = 30 * rng.random(s.R)
    g = np.array([-1.0, 0.0, -9.81])
    phi = rng.random((s.R, s.e_max)) if friction else None
    ref = s_np.residual(X, T, g, phi)
    got = s.residual(X, T, g, phi)
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
    # complex-step lanes: the imaginary parts (the Jacobian's columns) agree as well
    Xc = X + 1j * 1e-20 * rng.normal(size=X.shape)
    ref_c = s_np.residual(Xc, T, g, phi)
    got_c = s.residual(Xc, T, g, phi)
    assert np.max(np.abs(got_c.imag - ref_c.imag)) <= 1e-12 * np.max(np.abs(ref_c.imag))


def test_jacobian_with_the_kernel_matches_central_differences():
    s, _ = _systems(holes="free")
    rng = np.random.default_rng(3)
    x = _random_state(s, rng, 1)[0] * 0.2
    x[s.len_idx[s.len_idx >= 0]] = 0.03
    T = np.array([10.0] + [0.0] * (s.R - 1))
    g = np.array([0.0, 0.0, -9.81])
    r, J = s.residual_and_jacobian(x, T, g)
    h = 1e-7
    for k in rng.choice(s.n, 12, replace=False):
        e = np.zeros(s.n)
        e[k] = h
        fd = (s.residual(x + e, T, g)[0] - s.residual(x - e, T, g)[0]) / (2 * h)
        assert np.allclose(J[:, k], fd, rtol=1e-5, atol=1e-6 * np.abs(J).max())


def test_chord_iterations_equal_numpy_path():
    """The compiled chord loop of the condensed rods (coupled dynamics) against its numpy loop."""
    from vp_model.coupled.dynamics import CondensedRods
    from vp_model.coupled.statics import initial_guess, tendon_start

    s, s_np = _systems(holes="free")
    T = s.backbone_tensions(LoadCase(tensions_n={"1-1": 10.0}).tension_vector(DESIGN))
    q = tendon_start(s.frames, LoadCase(tensions_n={"1-1": 10.0}).tension_vector(DESIGN), True)
    out = []
    for sysm in (s, s_np):
        rods = CondensedRods(sysm)
        x = initial_guess(sysm, q, T, np.zeros(3))
        _, J = sysm.residual_and_jacobian(x, T, np.zeros(3))
        rods._set_blocks(J, x[sysm.core_rows], T.tobytes(), x)
        out.append(rods._chord(x, x[sysm.core_rows], T))
    (x1, r1, ok1), (x2, r2, ok2) = out
    assert ok1 == ok2
    assert np.max(np.abs(x1 - x2)) <= 1e-12 * np.max(np.abs(x2))
    assert np.max(np.abs(r1 - r2) / s.row_scale) <= 1e-9


@pytest.mark.parametrize("tensions", [{"1-1": 30.0}, {"2-2": 30.0}, {"1-1": 25.0, "2-2": 15.0}])
def test_static_answer_equals_numpy_path(tensions):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    ref = solve_static(DESIGN, load, VPOptions(contact="coupled", holes="free", backend="numpy"))
    got = solve_static(DESIGN, load, VPOptions(contact="coupled", holes="free", backend="numba"))
    assert ref.converged and got.converged
    assert ref.backend["ran"] == "numpy" and got.backend["ran"] == "numba"
    assert np.max(np.abs(got.disk_positions_m - ref.disk_positions_m)) < 1e-10


def test_dynamics_with_kernels_equal_numpy_path():
    load = LoadCase(tensions_n={"1-1": 10.0})

    def run(backend):
        o = VPOptions(contact="coupled", holes="tied", backend=backend)
        # 10 ms, 20 steps (the numpy path costs 1/4 of 30 ms's): measured 9e-14 m apart (1.9e-13 over 30 ms)
        return simulate(DESIGN, load, 0.01, options=o, method="newmark")

    from vp_model.coupled.newmark import monolithic

    ref = run("numpy")
    monolithic(False)  # the nested path's compiled kernels (the monolithic step: tests/test_coupled_monolithic.py)
    try:
        got = run("numba")
    finally:
        monolithic(True)
    assert "compiled" in got.details["rhs_path"] and "numpy" in ref.details["rhs_path"]
    assert np.max(np.abs(got.disk_positions_m - ref.disk_positions_m)) < 1e-9

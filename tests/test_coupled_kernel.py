"""The compiled planar residual of the coupled contact equals its numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

from vp_model import LoadCase, VPOptions, prototype, simulate, solve_static
from vp_model.kernels import planar as kernels
from vp_model.coupled import coupled_system

pytestmark = pytest.mark.skipif(not kernels.available(), reason="numba unavailable")

DESIGN = prototype()


def _numpy(fn):
    keep = kernels.ENABLED
    kernels.ENABLED = False
    try:
        return fn()
    finally:
        kernels.ENABLED = keep


def _random_state(s, rng, lanes=3):
    X = rng.normal(size=(lanes, s.n)) * 0.5
    ell = s.len_idx[s.len_idx >= 0]
    X[:, ell] = 0.03 + 0.01 * rng.random(size=(lanes, ell.size))     # span lengths near the spacing (m)
    return X


@pytest.mark.parametrize("holes", ["tied", "free"])
@pytest.mark.parametrize("m", [None, 3])
@pytest.mark.parametrize("friction", [False, True])
def test_residual_equals_numpy_on_random_states(holes, m, friction):
    s = coupled_system(DESIGN, VPOptions(contact="coupled", holes=holes, rod_subsegments=m), True)
    assert s.kernel() is not None
    rng = np.random.default_rng(7)
    X = _random_state(s, rng)
    T = 30 * rng.random(s.R)
    g = np.array([-1.0, 0.0, -9.81])
    phi = rng.random((s.R, s.e_max)) if friction else None
    ref = _numpy(lambda: s.residual(X, T, g, phi))
    got = s.residual(X, T, g, phi)
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
    # complex-step lanes: the imaginary parts (the Jacobian's columns) agree as well
    Xc = X + 1j * 1e-20 * rng.normal(size=X.shape)
    ref_c = _numpy(lambda: s.residual(Xc, T, g, phi))
    got_c = s.residual(Xc, T, g, phi)
    assert np.max(np.abs(got_c.imag - ref_c.imag)) <= 1e-12 * np.max(np.abs(ref_c.imag))


def test_jacobian_with_the_kernel_matches_central_differences():
    s = coupled_system(DESIGN, VPOptions(contact="coupled", holes="free"), True)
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


@pytest.mark.parametrize("tensions", [{"1-1": 30.0}, {"2-2": 30.0}, {"1-1": 25.0, "2-2": 15.0}])
def test_static_answer_equals_numpy_path(tensions):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    o = VPOptions(contact="coupled", holes="free")
    ref = _numpy(lambda: solve_static(DESIGN, load, o))
    got = solve_static(DESIGN, load, o)
    assert ref.converged and got.converged
    assert np.max(np.abs(got.disk_positions_m - ref.disk_positions_m)) < 1e-10


def test_dynamics_with_kernels_equal_numpy_path():
    load = LoadCase(tensions_n={"1-1": 10.0})
    o = VPOptions(contact="coupled", holes="tied")
    run = lambda: simulate(DESIGN, load, 0.03, options=o, method="newmark")  # noqa: E731
    ref = _numpy(run)
    got = run()
    assert "compiled" in got.details["rhs_path"] and "numpy" in ref.details["rhs_path"]
    assert np.max(np.abs(got.disk_positions_m - ref.disk_positions_m)) < 1e-9

"""Compiled spatial VP right-hand side (vp_model.kernels.spatial) against the numpy reference path."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vp_model.backend
from vp_model import Friction, Lumping, cached_model, prototype
from vp_model.dynamics.system import VPDynamics

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

if vp_model.backend.numba_importable()[0]:
    from vp_model.kernels import spatial as ksp

G = np.array([0.0, 0.0, -9.81])


def _model(sub):
    return cached_model(prototype(), sub, Lumping())


def _state(rng, n, qscale, qdscale, straight=()):
    q = np.clip(rng.normal(size=n) * qscale, -55.0, 55.0)  # every rod's 1 - k delta > 0
    for m in straight:  # a straight subsegment: contact direction from k < KMIN
        q[2 * m : 2 * m + 2] = 0.0
    return np.concatenate([q, rng.normal(size=n) * qdscale])


@pytest.mark.parametrize("sub", [1, 2])
@pytest.mark.parametrize("mu,iterations", [(0.0, 6), (0.22, 1), (0.22, 6)])
def test_rhs_equals_reference(sub, mu, iterations):
    model = _model(sub)
    fr = model.frames
    fric = Friction(mu=mu, iterations=iterations)
    k = ksp.SpatialKernel(fr, G, fric)
    rng = np.random.default_rng(sub * 5 + iterations)
    S, R = fr.n_frames, fr.n_rods
    n = 2 * S
    for trial in range(8):
        T = np.zeros(R)
        T[rng.choice(R, size=trial % 4, replace=False)] = rng.uniform(1, 30)  # any rod, off-plane holes too
        # |w| < 0.1 (series), 0.1 <= |w| < 1 and |w| >= 1 (closed forms) for k L ~ 0.03 q
        X = _state(
            rng,
            n,
            (1.0, 1.0, 0.3, 1.0, 12.0, 35.0, 35.0, 12.0)[trial],
            (0.3, 30.0)[trial % 2],  # sat inside and beyond d_sat
            straight=(1, S - 1) if trial == 2 else (),
        )
        if trial == 5:  # |w| >= 1 on subsegment 0, bent about x (holes' |y| <= 0.011 m: 1 - k delta > 0)
            X[0:2] = (0.0, 1.05 / fr.lengths_m[0])
        ref = VPDynamics(model, T, G, fric, planar=False, backend="numpy", check_mass=False)
        a = ref.rhs(0.0, X)
        b = k.rhs(X, T)
        M, V = ref.terms(X[:n], X[n:])
        # the kernel's accelerations solve the reference's M_wgt a = V_wgt to 1e-12 (backward
        # error, independent of cond(M)); forward: LAPACK and the kernel's elimination differ by
        # round-off times cond(M_wgt) (~1e4 with one subsegment, ~7e4 with two)
        assert np.max(np.abs(M @ b[n:] - V)) <= 1e-12 * np.max(np.abs(M) @ np.abs(b[n:]) + np.abs(V)), trial
        np.testing.assert_array_equal(b[:n], a[:n])
        cond = np.linalg.cond(M)
        assert np.max(np.abs(b - a)) <= 1e-12 * max(1.0, cond / 1e4) * np.max(np.abs(a)), trial
        # a complex-step lane
        Xc = X + 1e-20j * rng.normal(size=X.size)
        ac = ref.rhs_batch(0.0, Xc[None])[0]
        bc = k.rhs(Xc, T)
        assert np.max(np.abs(bc.real - ac.real)) <= 1e-12 * max(1.0, cond / 1e4) * np.max(np.abs(ac.real))
        assert np.max(np.abs(bc.imag - ac.imag)) <= 1e-10 * np.max(np.abs(ac.imag))


@pytest.mark.parametrize("mu", [0.0, 0.22])
def test_jacobian_equals_reference_and_finite_differences(mu):
    model = _model(1)
    fr = model.frames
    fric = Friction(mu=mu)
    k = ksp.SpatialKernel(fr, G, fric)
    rng = np.random.default_rng(9)
    T = np.zeros(fr.n_rods)
    T[[0, 4]] = (10.0, 20.0)
    T[1] = 5.0  # a hole off the x-z plane
    ref = VPDynamics(model, T, G, fric, planar=False, backend="numpy", check_mass=False)
    X = _state(rng, 2 * fr.n_frames, 1.0, 0.5)
    J = k.jac(X, T)
    Jr = ref.jac(0.0, X)
    assert np.max(np.abs(J - Jr)) <= 1e-10 * np.max(np.abs(Jr))
    h = 1e-6
    Jfd = np.stack([(k.rhs(X + h * e, T) - k.rhs(X - h * e, T)) / (2 * h) for e in np.eye(X.size)], 1)
    assert np.max(np.abs(J - Jfd)) <= 1e-5 * np.max(np.abs(J))


def test_for_dynamics_factory():
    fr = _model(1).frames
    k, note = ksp.for_dynamics(fr, G, Friction(), planar=False, fast=False, custom=False)
    assert isinstance(k, ksp.SpatialKernel) and note is None
    assert k.supports(np.ones(fr.n_rods))
    assert not ksp.SpatialKernel(fr, G, Friction(mu=0.2, tol=1e-8)).supports(np.ones(fr.n_rods))
    assert ksp.for_dynamics(fr, G, Friction(), planar=True, fast=False, custom=False)[0] is None
    assert ksp.for_dynamics(fr, G, Friction(), planar=False, fast=False, custom=False, backend="numpy") == (None, None)
    assert ksp.for_dynamics(fr, G, Friction(), planar=False, fast=False, custom=True) == (None, None)
    # VPDynamics asks the backend rule: numpy never builds the kernel, numba does
    model = _model(1)
    assert VPDynamics(model, np.zeros(fr.n_rods), G, backend="numpy").kernel is None
    assert isinstance(VPDynamics(model, np.zeros(fr.n_rods), G, backend="numba").kernel, ksp.SpatialKernel)


@pytest.mark.slow  # a full cold compile of this kernel family (~30-60 s); the fast check is in test_backend.py
def test_cold_cache_compile_leaves_usable_cache(tmp_path):
    """A cold cache compiles the kernels (numba's dispatcher statistics say so), a second
    process loads them: vp_model.kernels.jit.status, not timings."""
    code = textwrap.dedent("""
        import json
        import numpy as np
        from vp_model import Friction, Lumping, cached_model, prototype
        from vp_model.kernels import jit, spatial as ksp
        fr = cached_model(prototype(), 1, Lumping()).frames
        ksp.SpatialKernel(fr, np.array([0, 0, -9.81]), Friction(mu=0.2))
        print(json.dumps(jit.status(["spatial.rhs", "spatial.jac"])))
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nbcache"))
    run = lambda: json.loads(
        subprocess.run(
            [sys.executable, "-c", code],
            env=env,
            capture_output=True,
            text=True,  # noqa: E731
            check=True,
        ).stdout.splitlines()[-1]
    )
    assert run() == {"spatial.rhs": "compiled", "spatial.jac": "compiled"}
    files = [f for _, _, fs in os.walk(tmp_path / "nbcache") for f in fs]
    assert any(f.startswith("spatial.rhs-") and f.endswith(".nbi") for f in files)
    assert any(f.startswith("spatial.jac-") and f.endswith(".nbc") for f in files)
    assert run() == {"spatial.rhs": "loaded", "spatial.jac": "loaded"}


@pytest.mark.parametrize(
    "sub,lumping,mu", [(1, Lumping(), 0.22), (2, Lumping(mass="table1", inertia="geometry", wire="paper"), 0.0)]
)
def test_forcing_jacobian_equals_the_numpy_lanes_and_finite_differences(sub, lumping, mu):
    """M_wgt and dV_wgt/dX of the kernel (the linearisation's K and C) equal the numpy path's
    complex-step lanes to 1e-12 on a random state, and central differences of V_wgt to 1e-6
    (also with the paper's massless intermediate frames, where M_wgt is singular)."""
    from vp_model.newton import complex_step_jacobian, complex_step_lanes

    model = cached_model(prototype(), sub, lumping)
    T = np.zeros(model.frames.n_rods)
    T[0] = 10.0
    s = VPDynamics(model, T, G, Friction(mu=mu), planar=False, backend="numpy", check_mass=False)
    k = ksp.SpatialKernel(model.frames, G, Friction(mu=mu))
    rng = np.random.default_rng(7)
    X = _state(rng, s.n, 3.0, 2.0)
    n = s.n
    M, D = k.forcing_jacobian(X, T)
    x, xd = X[:n], X[n:]
    Kq = complex_step_jacobian(s.forcing(complex_step_lanes(x), np.broadcast_to(xd, (n, n))))
    Kd = complex_step_jacobian(s.forcing(np.broadcast_to(x, (n, n)), complex_step_lanes(xd)))
    scale = np.max(np.abs(Kq))
    assert np.max(np.abs(M - s.mass_matrix(x))) <= 1e-12 * np.max(np.abs(M))
    assert np.max(np.abs(D[:, :n] - Kq)) <= 1e-12 * scale
    assert np.max(np.abs(D[:, n:] - Kd)) <= 1e-12 * max(np.max(np.abs(Kd)), 1e-300)
    h = 1e-6
    for j in rng.choice(2 * n, 4, replace=False):
        e = np.zeros(2 * n)
        e[j] = h
        fd = (s.forcing((X + e)[:n], (X + e)[n:]) - s.forcing((X - e)[:n], (X - e)[n:])) / (2 * h)
        assert np.max(np.abs(D[:, j] - fd)) <= 1e-6 * scale
    _, D0 = k.forcing_jacobian(X, T, rates=False)
    assert np.array_equal(D0[:, :n], D[:, :n]) and not np.any(D0[:, n:])


def test_linearise_takes_the_kernel_and_equals_the_numpy_path(monkeypatch):
    """vp_model.dynamics.modes.linearise: K, C, M from the kernel equal the numpy path's (1e-12), with
    friction (C from the sat rule) and without (C exactly zero on both paths)."""
    from vp_model import LoadCase
    from vp_model.dynamics.modes import linearise

    calls = []
    fj = ksp.SpatialKernel.forcing_jacobian
    monkeypatch.setattr(ksp.SpatialKernel, "forcing_jacobian", lambda self, *a: calls.append(1) or fj(self, *a))
    for load, mu in ((LoadCase(), 0.0), (LoadCase(tensions_n={"1-1": 10.0}), 0.22)):
        n0 = len(calls)
        a = linearise(prototype(), load, subsegments=2, friction=Friction(mu=mu), backend="numba")
        assert len(calls) == n0 + 1  # the kernel's Jacobian ran
        b = linearise(prototype(), load, subsegments=2, friction=Friction(mu=mu), backend="numpy")
        assert len(calls) == n0 + 1
        for u, v in ((a.K, b.K), (a.M, b.M), (a.C, b.C)):
            assert np.max(np.abs(u - v)) <= 1e-12 * max(np.max(np.abs(v)), 1e-300)
        assert (np.any(a.C) and np.any(b.C)) == (mu > 0)

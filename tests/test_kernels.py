"""Compiled VP kernels (vp_model.kernels.planar) against the numpy reference path."""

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
from vp_model.dynamics.planar import PlanarDynamics
from vp_model.dynamics.system import VPDynamics

NUMBA, WHY = vp_model.backend.numba_importable()
pytestmark = pytest.mark.skipif(not NUMBA, reason=WHY or "numba unavailable")
if NUMBA:
    from vp_model.kernels import planar as kernels

G = np.array([0.0, 0.0, -9.81])


def _frames(sub, wire="tributary"):
    return cached_model(prototype(), sub, Lumping(wire=wire)).frames


@pytest.mark.parametrize("sub", [1, 2, 3])
@pytest.mark.parametrize("mu", [0.0, 0.22])
@pytest.mark.parametrize("iterations", [1, 6])
def test_planar_terms_equal_reference(sub, mu, iterations):
    fr = _frames(sub)
    fric = Friction(mu=mu, iterations=iterations)
    pd, k = PlanarDynamics(fr, G, fric), kernels.PlanarKernel(fr, G, fric)
    rng = np.random.default_rng(sub * 7 + iterations)
    S, R = fr.n_frames, fr.holes_m.shape[0]
    for _ in range(6):
        b = rng.normal(size=S) * 6.0
        bd = rng.normal(size=S) * rng.choice([1e-3, 0.3, 3.0])  # sat inside and beyond d_sat
        T = np.zeros(R)
        rods = np.flatnonzero(k.in_plane)  # the closed form's rods
        T[rng.choice(rods, size=rng.integers(0, 3), replace=False)] = rng.uniform(1, 30)
        assert k.supports(T)
        M0, Q0 = pd.terms(b, bd, T)
        M1, Q1 = k.terms(b, bd, T)
        assert np.max(np.abs(M1 - M0)) <= 1e-12 * np.max(np.abs(M0))
        assert np.max(np.abs(Q1 - Q0)) <= 1e-12 * np.max(np.abs(Q0))
    # |w| >= 1 (closed-form series functions): the mass matrix; the elastic law is NaN there in both
    bb = b.copy()
    bb[0] = 4.6 / fr.lengths_m[0]
    M0, Q0 = pd.terms(bb, bd, np.zeros(R))
    M1, Q1 = k.terms(bb, bd, np.zeros(R))
    assert np.max(np.abs(M1 - M0)) <= 1e-12 * np.max(np.abs(M0))
    assert np.array_equal(np.isnan(Q0), np.isnan(Q1))


def test_complex_lanes_equal_reference():
    fr = _frames(1)
    fric = Friction(mu=0.22)
    pd, k = PlanarDynamics(fr, G, fric), kernels.PlanarKernel(fr, G, fric)
    rng = np.random.default_rng(3)
    S, R = fr.n_frames, fr.holes_m.shape[0]
    b = rng.normal(size=S) + 1e-7j * rng.normal(size=S)
    bd = rng.normal(size=S) * 0.01 + 1e-7j * rng.normal(size=S)
    T = np.zeros(R)
    T[np.flatnonzero(k.in_plane)[0]] = 10.0
    M0, Q0 = pd.terms(b[None], bd[None], T)
    M1, Q1 = k.terms(b, bd, T)
    np.testing.assert_allclose(M1, M0[0], rtol=1e-12, atol=1e-12 * np.abs(M0).max())
    np.testing.assert_allclose(Q1, Q0[0], rtol=1e-12, atol=1e-12 * np.abs(Q0).max())


@pytest.mark.parametrize("mu", [0.0, 0.22])
def test_rhs_and_jac(mu):
    model = cached_model(prototype(), 1, Lumping())
    fr = model.frames
    T = np.zeros(fr.holes_m.shape[0])
    fast = VPDynamics(model, T, G, Friction(mu=mu), planar=True, backend="numba")
    ref = VPDynamics(model, T, G, Friction(mu=mu), planar=True, backend="numpy")
    assert fast.kernel is not None and ref.kernel is None
    T[np.flatnonzero(fast.kernel.in_plane)[0]] = 10.0
    assert fast.kernel.supports(T)
    rng = np.random.default_rng(5)
    n = fast.n
    for _ in range(5):
        X = np.concatenate([rng.normal(size=n) * 3, rng.normal(size=n) * 0.5])
        a, b = fast.rhs(0.0, X), ref.rhs(0.0, X)
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
        J, Jr = fast.jac(0.0, X), ref.jac(0.0, X)
        assert np.max(np.abs(J - Jr)) <= 1e-10 * np.max(np.abs(Jr))
        # against central finite differences
        h = 1e-6
        Jfd = np.stack([(fast.rhs(0.0, X + h * e) - fast.rhs(0.0, X - h * e)) / (2 * h) for e in np.eye(2 * n)], 1)
        assert np.max(np.abs(J - Jfd)) <= 1e-5 * np.max(np.abs(J))


def test_unsupported_falls_back_to_numpy():
    model = cached_model(prototype(), 1, Lumping())
    T = np.zeros(model.frames.holes_m.shape[0])
    T[0] = 10.0
    T[-1] = 5.0
    tolmode = VPDynamics(model, T, G, Friction(mu=0.2, tol=1e-8), planar=True, backend="numba")
    assert not tolmode.kernel.supports(T)
    X = np.zeros(2 * tolmode.n) + 0.01
    ref = VPDynamics(model, T, G, Friction(mu=0.2, tol=1e-8), planar=True, backend="numpy")
    np.testing.assert_array_equal(tolmode.rhs(0.0, X), ref.rhs(0.0, X))


@pytest.mark.slow  # a full cold compile of this kernel family (~30-60 s); the fast check is in test_backend.py
def test_cold_cache_compile_leaves_usable_cache(tmp_path):
    """A fresh NUMBA_CACHE_DIR: the first process compiles every kernel the planar family runs, the
    second loads the ones it runs from the cache (numba's dispatcher statistics, not timings)."""
    code = textwrap.dedent("""
        import json, numpy as np
        from vp_model import Friction, Lumping, cached_model, prototype
        from vp_model.kernels import jit
        from vp_model.kernels.planar import PlanarKernel
        fr = cached_model(prototype(), 1, Lumping()).frames
        PlanarKernel(fr, np.array([0, 0, -9.81]), Friction(mu=0.2))
        print(json.dumps(jit.status()))
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nbcache"))
    run = lambda: json.loads(
        subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        ).stdout.splitlines()[-1]
    )
    first = run()
    files = [f for _, _, fs in os.walk(tmp_path / "nbcache") for f in fs]
    assert any(f.endswith(".nbi") for f in files) and any(f.endswith(".nbc") for f in files)
    second = run()
    assert first and set(first.values()) == {"compiled"}, first
    # the second process loads the drivers' kernels (their helpers are linked into them, so they
    # never run as kernels of their own there): every kernel it ran came from the cache
    assert {"planar._planar_rhs", "planar._planar_jac"} <= set(second) <= set(first), second
    assert set(second.values()) == {"loaded"}, second

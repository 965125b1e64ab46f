"""Compiled static kernel (vp_model.kernels.static) against the numpy reference path."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vp_model.backend
from vp_model import Friction, LoadCase, Lumping, VPOptions, cached_model, prototype, solve_static

from validation.cases import get_case

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

if vp_model.backend.numba_importable()[0]:
    from vp_model.kernels import static as ks

G = np.array([0.0, 0.0, -9.81])
DESIGN = prototype()


def _model(sub):
    return cached_model(DESIGN, sub, Lumping())


def _load(T, g=G, fr=None):
    names = DESIGN.rod_names
    gn = float(np.linalg.norm(g))
    return LoadCase(
        tensions_n={n: float(t) for n, t in zip(names, T) if t},
        gravity_m_s2=gn,
        gravity_direction=tuple(g / gn) if gn else (0.0, 0.0, -1.0),
    )


def _numpy_residual(model, beta, load, fric, contacts):
    q = np.zeros(beta.shape + (2,), dtype=beta.dtype)
    q[..., 0] = beta
    return model.generalised_forces(q, load, fric, planar=True, contacts=contacts)[..., 0]


@pytest.mark.parametrize("sub", [1, 2])
@pytest.mark.parametrize("mu,iterations", [(0.0, 6), (0.22, 1), (0.22, 6)])
@pytest.mark.parametrize("sign_scale", [0.0, 2e-4])
def test_residual_equals_reference(sub, mu, iterations, sign_scale):
    model = _model(sub)
    fr = model.frames
    fric = Friction(mu=mu, iterations=iterations, static_sign_scale_m=sign_scale)
    k = ks.static_kernel(fr, fric)
    rng = np.random.default_rng(sub * 11 + iterations + int(sign_scale > 0))
    S, R = fr.n_frames, fr.n_rods
    rods = np.flatnonzero(k.in_plane)
    for trial in range(8):
        beta = rng.normal(size=S) * rng.choice([0.05, 0.3, 1.0])  # sign rule inside and beyond its scale
        if trial == 0:
            beta[S // 2 :] = 0.0  # zero sliding: sgn 0
        T = np.zeros(R)
        T[rng.choice(rods, size=rng.integers(0, 3), replace=False)] = rng.uniform(1, 30)
        g = G if trial % 2 else np.array([3.0, 0.0, -9.0])
        load = _load(T, g)
        g2 = k.g2(load.gravity_vector_m_s2)
        for contacts in (False, True):
            ref = _numpy_residual(model, beta, load, fric, contacts)
            got = k.residual(beta, T, g2, contacts)
            assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref)), (trial, contacts)
            # complex lanes (the complex step): real and imaginary parts
            bc = beta + 1e-7j * rng.normal(size=S)
            ref_c = _numpy_residual(model, bc, load, fric, contacts)
            got_c = k.residual(bc, T, g2, contacts)
            assert np.max(np.abs(got_c.real - ref_c.real)) <= 1e-12 * np.max(np.abs(ref_c.real))
            assert np.max(np.abs(got_c.imag - ref_c.imag)) <= 1e-10 * np.max(np.abs(ref_c.imag))


def test_residual_branches_closed_form_and_nan():
    model = _model(1)
    fr = model.frames
    fric = Friction(mu=0.22)
    k = ks.static_kernel(fr, fric)
    S, R = fr.n_frames, fr.n_rods
    T = np.zeros(R)
    T[np.flatnonzero(k.in_plane)[0]] = 10.0
    load = _load(T)
    g2 = k.g2(load.gravity_vector_m_s2)
    beta = np.full(S, 0.5)
    beta[1] = 2.2 / fr.lengths_m[1]  # |w| = (theta/2)^2 >= 1: closed-form series functions
    assert np.max(np.abs(beta * fr.holes_m[:, :1].T.max())) < 1
    ref = _numpy_residual(model, beta, load, fric, True)
    got = k.residual(beta, T, g2)
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
    beta[3] = 1.5 / np.abs(fr.holes_m[:, 0]).max()  # a rod's 1 - k delta <= 0: NaN as the numpy path
    ref = _numpy_residual(model, beta, load, fric, True)
    got = k.residual(beta, T, g2)
    assert np.array_equal(np.isnan(ref), np.isnan(got)) and np.isnan(got).any()


@pytest.mark.parametrize("sub", [1, 2])
@pytest.mark.parametrize("mu", [0.0, 0.22])
def test_jacobian_equals_complex_step_reference_and_finite_differences(sub, mu):
    model = _model(sub)
    fr = model.frames
    fric = Friction(mu=mu)
    k = ks.static_kernel(fr, fric)
    S, R = fr.n_frames, fr.n_rods
    rng = np.random.default_rng(40 + sub)
    T = np.zeros(R)
    T[np.flatnonzero(k.in_plane)[:2]] = (20.0, 8.0)
    load = _load(T)
    g2 = k.g2(load.gravity_vector_m_s2)
    for _ in range(3):
        beta = rng.normal(size=S) * 0.8
        J, r = k.jacobian(beta, T, g2)
        np.testing.assert_allclose(r, k.residual(beta, T, g2), rtol=0, atol=1e-13 * np.abs(r).max())
        lanes = beta[None, :] + 1e-30j * np.eye(S)
        Jref = np.imag(_numpy_residual(model, lanes, load, fric, True)).T / 1e-30
        assert np.max(np.abs(J - Jref)) <= 1e-10 * np.max(np.abs(Jref))
        h = 1e-6
        Jfd = np.stack(
            [(k.residual(beta + h * e, T, g2) - k.residual(beta - h * e, T, g2)) / (2 * h) for e in np.eye(S)], 1
        )
        assert np.max(np.abs(J - Jfd)) <= 1e-5 * np.max(np.abs(J))  # central differences: O(h^2)


def _numpy_residual_spatial(model, x, load, fric, contacts):
    S = model.frames.n_frames
    q = x.reshape(x.shape[:-1] + (S, 2))
    Q = model.generalised_forces(q, load, fric, planar=False, contacts=contacts)
    return Q.reshape(x.shape)


@pytest.mark.parametrize("sub", [1, 2])
@pytest.mark.parametrize("mu,iterations", [(0.0, 6), (0.22, 1), (0.22, 6)])
@pytest.mark.parametrize("sign_scale", [0.0, 2e-4])
def test_spatial_residual_equals_reference(sub, mu, iterations, sign_scale):
    model = _model(sub)
    fr = model.frames
    fric = Friction(mu=mu, iterations=iterations, static_sign_scale_m=sign_scale)
    k = ks.static_kernel(fr, fric, spatial=True)
    rng = np.random.default_rng(sub * 13 + iterations + int(sign_scale > 0))
    S, R = fr.n_frames, fr.n_rods
    for trial in range(8):
        # |w| < 0.1 (series) and above (closed forms); a straight subsegment (contact direction rule)
        x = np.clip(rng.normal(size=2 * S) * (0.05, 1.0, 12.0, 30.0)[trial % 4], -55, 55)
        if trial == 1:
            x[2:4] = 0.0
            x[2 * S - 4 :] = 0.0
        T = np.zeros(R)
        T[rng.choice(R, size=trial % 4, replace=False)] = rng.uniform(1, 30)  # any rod, off-plane holes
        g = G if trial % 2 else np.array([3.0, -4.0, -8.0])
        load = _load(T, g)
        g3 = k.g2(load.gravity_vector_m_s2)
        for contacts in (False, True):
            ref = _numpy_residual_spatial(model, x, load, fric, contacts)
            got = k.residual(x, T, g3, contacts)
            assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref)), (trial, contacts)
        J, r = k.jacobian(x, T, g3)
        lanes = x[None, :] + 1e-30j * np.eye(2 * S)
        Jref = np.imag(_numpy_residual_spatial(model, lanes, load, fric, True)).T / 1e-30
        assert np.max(np.abs(J - Jref)) <= 1e-10 * np.max(np.abs(Jref)), trial


def test_spatial_jacobian_equals_finite_differences():
    model = _model(1)
    fr = model.frames
    k = ks.static_kernel(fr, Friction(mu=0.22), spatial=True)
    T = np.zeros(fr.n_rods)
    T[[1, 3]] = (12.0, 6.0)
    g3 = k.g2(G)
    x = np.random.default_rng(2).normal(size=2 * fr.n_frames) * 0.8
    J, _ = k.jacobian(x, T, g3)
    h = 1e-6
    Jfd = np.stack([(k.residual(x + h * e, T, g3) - k.residual(x - h * e, T, g3)) / (2 * h) for e in np.eye(x.size)], 1)
    assert np.max(np.abs(J - Jfd)) <= 1e-5 * np.max(np.abs(J))


SPATIAL_CASES = [
    ({"1-2": 10.0}, 0.22, (0.0, 0.0, -1.0), 1),
    ({"1-2": 20.0, "2-1": 5.0}, 0.0, (-1.0, 0.0, 0.0), 1),
    ({"1-3": 15.0}, 0.22, (0.3, -0.5, -1.0), 1),
    ({"2-3": 10.0}, 0.22, (-1.0, 0.0, 0.0), 2),
    ({"1-1": 10.0}, 0.22, (-1.0, 0.0, 0.0), 1),
]


@pytest.mark.parametrize("tensions,mu,gdir,sub", SPATIAL_CASES)
def test_spatial_solve_static_equals_numpy_path(tensions, mu, gdir, sub):
    load = LoadCase(tensions_n=tensions, gravity_direction=gdir)
    # torsion=False: the model the compiled kernels implement (a torsion solve runs on numpy)
    opts = VPOptions(contact="paper", friction=Friction(mu=mu), subsegments=sub, planar=False, torsion=False)
    n0 = ks.SOLVES
    ref = solve_static(DESIGN, load, opts, backend="numpy")
    assert ks.SOLVES == n0 and ref.backend["ran"] == "numpy"
    got = solve_static(DESIGN, load, opts, backend="numba")
    assert ks.SOLVES > n0 and got.backend["ran"] == "numba"
    _assert_same(ref, got)


CASES = [
    ("zero-actuation", 0.0, 1),
    ("rod11-10N", 0.0, 1),
    ("rod11-10N", 0.22, 1),
    ("rod11-30N", 0.22, 1),
    ("rod22-10N", 0.22, 1),
    ("rod22-30N", 0.22, 1),
    ("rod22-10N", 0.0, 1),
    ("rod11-25N-rod22-10N", 0.22, 1),
    ("rod11-30N", 0.22, 2),
    ("rod22-10N", 0.22, 3),
]


@pytest.mark.parametrize("name,mu,sub", CASES)
def test_solve_static_equals_numpy_path(name, mu, sub):
    load = get_case(name).load
    opts = VPOptions(contact="paper", friction=Friction(mu=mu), subsegments=sub)
    ref = solve_static(DESIGN, load, opts, backend="numpy")
    n0 = ks.SOLVES
    got = solve_static(DESIGN, load, opts, backend="numba")
    assert ks.SOLVES > n0  # the kernel ran
    _assert_same(ref, got)


def _assert_same(ref, got):
    assert ref.converged and got.converged
    assert np.max(np.abs(got.disk_positions_m - ref.disk_positions_m)) <= 1e-10
    assert np.max(np.abs(got.curvatures_per_m - ref.curvatures_per_m)) <= 1e-8
    assert got.iterations == ref.iterations and got.message == ref.message
    assert [s["iterations"] for s in got.details["steps"]] == [s["iterations"] for s in ref.details["steps"]]
    cr, cg = ref.details["contact_forces"], got.details["contact_forces"]
    assert cr.keys() == cg.keys()
    for rod in cr:
        for key, v in cr[rod].items():
            a, b = np.asarray(v, dtype=float), np.asarray(cg[rod][key], dtype=float)
            assert a.shape == b.shape, (rod, key)
            assert np.allclose(a, b, rtol=1e-7, atol=1e-7 * max(1.0, np.abs(a).max(initial=0))), (rod, key)
    for rod in ref.contact_forces_n:
        np.testing.assert_allclose(got.contact_forces_n[rod], ref.contact_forces_n[rod], rtol=0, atol=1e-6)


def test_outside_the_closed_form_uses_numpy():
    load = get_case("rod11-10N").load
    for opts in (
        VPOptions(contact="paper", friction=Friction(mu=0.22, tol=1e-10)),
        VPOptions(contact="paper", contact_method="iterative"),
        VPOptions(contact="paper", friction=Friction(mu=0.22, tol=1e-10), planar=False, torsion=False),
    ):
        n0 = ks.SOLVES
        res = solve_static(DESIGN, load, opts, backend="numba")
        assert ks.SOLVES == n0
        assert res.backend["requested"] == "numba" and res.backend["ran"] == "numpy"
        assert "kernel" in res.backend["reason"]  # why this numba run took the numpy path


def _run(code, env):
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True, check=True
    ).stdout.splitlines()


@pytest.mark.slow  # a full cold compile of this kernel family (~30-60 s); the fast check is in test_backend.py
def test_cold_cache_compile_leaves_usable_cache(tmp_path):
    """A cold cache compiles the static kernels (numba's dispatcher statistics), a second process
    loads them (vp_model.kernels.jit.status, not timings); the cache files carry the stage modules' names."""
    code = """
        import json
        from vp_model import Friction, Lumping, cached_model, prototype
        from vp_model.kernels import jit, static as ks
        fr = cached_model(prototype(), 1, Lumping()).frames
        ks.StaticKernel(fr, Friction(mu=0.2))
        ks.StaticKernel(fr, Friction(mu=0.2), spatial=True)
        print(json.dumps(jit.status(["static_newton.newton", "static_spatial.residual_spatial"])))
    """
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nbcache"))
    names = ("static_newton.newton", "static_spatial.residual_spatial")
    assert json.loads(_run(code, env)[-1]) == dict.fromkeys(names, "compiled")
    files = [f for _, _, fs in os.walk(tmp_path / "nbcache") for f in fs]
    assert any(f.endswith(".nbi") for f in files) and any(f.endswith(".nbc") for f in files)
    assert any(f.startswith("static_newton.newton-") for f in files)
    assert any(f.startswith("static_spatial.residual_spatial-") for f in files)
    assert json.loads(_run(code, env)[-1]) == dict.fromkeys(names, "loaded")

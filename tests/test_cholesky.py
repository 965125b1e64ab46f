"""The shift-invert modal solve by sparse Cholesky (CHOLMOD) and its SuperLU fallback."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from fea_reference.eigen import cholmod_available, lowest_modes_factorised
from fea_reference.solid import SolidOptions, elasticity_matrices, solve_modes
from meshes.params import MeshParams
from vp_model.design import bare_wire
from vp_model.results import InputError

needs_cholmod = pytest.mark.skipif(not cholmod_available(), reason="kvxopt (CHOLMOD) not installed")


@pytest.fixture(scope="module")
def cube():
    """A clamped elastic block (a small, well-conditioned solid), P1 tetrahedra."""
    from skfem import MeshTet1

    m = MeshTet1.init_tensor(np.linspace(0, 1, 6), np.linspace(0, 1, 6), np.linspace(0, 3, 13))
    ne = m.t.shape[1]
    K, M = elasticity_matrices(m, 1, np.full(ne, 1.0), np.full(ne, 0.3), np.full(ne, 1.0))
    clamp = np.nonzero(m.p[2] < 1e-12)[0]
    fixed = (3 * clamp[:, None] + np.arange(3)).ravel()
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    return K[free][:, free].tocsc(), M[free][:, free].tocsc()


@needs_cholmod
def test_cholesky_gives_the_superlu_frequencies(cube):
    K, M = cube
    fs, vs, info_s = lowest_modes_factorised(K, M, 6, sigma=-1e-3, factor="superlu")
    fc, vc, info_c = lowest_modes_factorised(K, M, 6, sigma=-1e-3, factor="cholmod")
    assert info_s["factor"] == "superlu" and info_c["factor"] == "cholmod"
    assert "factor_fallback" not in info_c
    assert np.allclose(fc, fs, rtol=1e-9, atol=0)
    assert np.allclose(vc.T @ (M @ vc), np.eye(6), atol=1e-8)
    # "auto" is the Cholesky when it is there, and the fixed start vector makes it repeatable
    fa, _, info_a = lowest_modes_factorised(K, M, 6, sigma=-1e-3, factor="auto")
    assert info_a["factor"] == "cholmod" and np.array_equal(fa, fc)


def test_fallback_to_superlu_when_cholmod_is_missing(cube, monkeypatch):
    K, M = cube
    monkeypatch.setitem(sys.modules, "kvxopt", None)  # import kvxopt -> ImportError
    assert not cholmod_available()
    f, _, info = lowest_modes_factorised(K, M, 4, sigma=-1e-3, factor="auto")
    assert info["factor"] == "superlu" and "kvxopt" in info["factor_fallback"]
    ref, _, _ = lowest_modes_factorised(K, M, 4, sigma=-1e-3, factor="superlu")
    assert np.array_equal(f, ref)


@needs_cholmod
def test_fallback_to_superlu_when_the_shifted_matrix_is_not_spd(cube):
    K, M = cube
    f0, _, _ = lowest_modes_factorised(K, M, 3, sigma=-1e-3, factor="superlu")
    lam = (2 * np.pi * f0) ** 2
    sigma = 0.5 * (lam[0] + lam[1])  # between the two lowest: K - sigma M is indefinite
    f, _, info = lowest_modes_factorised(K, M, 3, sigma=sigma, factor="cholmod")
    assert info["factor"] == "superlu" and "not positive definite" in info["factor_fallback"]
    ref, _, _ = lowest_modes_factorised(K, M, 3, sigma=sigma, factor="superlu")
    assert np.array_equal(f, ref)


def test_unknown_factor_is_refused(cube):
    K, M = cube
    with pytest.raises(InputError, match="factor"):
        lowest_modes_factorised(K, M, 2, sigma=-1e-3, factor="lu")


@needs_cholmod
def test_solid_modes_say_which_factorisation_ran():
    d = bare_wire()
    mesh = MeshParams(element_length_m=12e-3, circumferential=4, disk_size_m=6e-3)
    ch = solve_modes(d, None, 2, SolidOptions(mesh=mesh, use_cache=False, eigensolver="cholesky"))
    lu = solve_modes(d, None, 2, SolidOptions(mesh=mesh, use_cache=False, eigensolver="superlu"))
    auto = solve_modes(d, None, 2, SolidOptions(mesh=mesh, use_cache=False))
    assert ch.details["eigen_factor"] == "cholmod" and lu.details["eigen_factor"] == "superlu"
    assert auto.details["eigen_factor"] == "cholmod" and auto.details["eigensolver"] == "shift-invert"
    # the slender wire's K has a condition number ~1e12: the two factorisations agree to round-off times that
    assert np.allclose(ch.frequencies_hz, lu.frequencies_hz, rtol=1e-6)

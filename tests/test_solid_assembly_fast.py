"""The batched elasticity assembly (fea_reference.solid_elements.elasticity_matrices) against the
previous implementation (elasticity_matrices_reference): K and M equal to round-off, exactly
symmetric, the same sparsity pattern up to entries that are round-off of an exact zero."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from fea_reference.solid_elements import elasticity_matrices, elasticity_matrices_reference, node_pair_pattern
from vp_model.results import InputError

RTOL = 1e-13


def _rel(A, B) -> float:
    return float(abs(A - B).max() / abs(B).max())


def _pattern(A) -> sp.csr_matrix:
    P = sp.csr_matrix(A, copy=True)
    P.sort_indices()
    P.data[:] = 1.0
    return P


def _check(m, order, lam, mu, rho, chunk_ref, chunks=(None, 7)):
    K0, M0 = elasticity_matrices_reference(m, order, lam, mu, rho, chunk=chunk_ref)
    scale = abs(K0).max()
    for chunk in chunks:
        K, M = elasticity_matrices(m, order, lam, mu, rho, chunk=chunk)
        assert K.shape == K0.shape and M.shape == M0.shape
        assert _rel(K, K0) <= RTOL and _rel(M, M0) <= RTOL
        assert abs(K - K.T).max() == 0.0 and abs(M - M.T).max() == 0.0  # exactly symmetric
        # M: identical pattern; K: entries present in one only are round-off of an exact zero
        assert (_pattern(M) != _pattern(M0)).nnz == 0
        only = abs(_pattern(K) - _pattern(K0))  # 1 where an entry is stored in one matrix only
        for A in (K0, K):
            assert abs(A).multiply(only).max() <= RTOL * scale
    return K, M, K0, M0


def test_p1_two_materials_match_reference_with_identical_pattern():
    from skfem import MeshTet1

    m = MeshTet1.init_tensor(*(np.linspace(0, 1, 5),) * 3)
    ne = m.t.shape[1]
    # two subdomains (x below / above 0.5) three orders of magnitude apart, plus a random scatter
    x = m.p[0, m.t].mean(axis=0)
    rng = np.random.default_rng(3)
    stiff = np.where(x < 0.5, 1.0, 1e3)
    lam, mu, rho = (stiff * rng.uniform(1, 2, ne) for _ in range(3))
    K, M, K0, M0 = _check(m, 1, lam, mu, rho, chunk_ref=50)
    assert np.array_equal(K.indptr, K0.indptr) and np.array_equal(K.indices, K0.indices)
    assert K.nnz < 9 * node_pair_pattern(m.t, m.nvertices).n_pairs  # exact zeros dropped, as the reference


def test_p2_curved_two_materials_match_reference():
    from skfem import MeshTet2

    m = MeshTet2.init_ball(1)  # curved P2 geometry (isoparametric mapping)
    ne = m.t.shape[1]
    rng = np.random.default_rng(1)
    stiff = np.where(m.p[0, m.t].mean(axis=0) < 0, 1.0, 1e3)  # two subdomains
    lam, mu, rho = (stiff * rng.uniform(1, 3, ne) for _ in range(3))
    K, _, K0, _ = _check(m, 2, lam, mu, rho, chunk_ref=5, chunks=(None, 5, 1))
    assert K.nnz == K0.nnz


def test_prototype_materials_match_reference():
    """A coarse P1 prototype mesh: the core (smeared rods, E varying along z) and eight disks."""
    from fea_reference.solid_assembly import element_materials
    from meshes.params import MeshParams
    from meshes.structured import build_structured
    from vp_model.design import prototype

    d = prototype()
    p = MeshParams(order=1, rods="smeared", circumferential=4, element_length_m=4e-2, disk_size_m=4e-2)
    sm = build_structured(d, p)
    mats = element_materials(sm, d, "smeared")
    assert len(np.unique(mats["E"])) >= 3 and len(sm.subdomains) >= 3
    E, nu, rho = mats["E"], mats["nu"], mats["rho"]
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    _check(sm.mesh, 1, lam, mu, rho, chunk_ref=20_000, chunks=(None,))


def test_rigid_modes_and_mass():
    """Rigid translations and rotations are in K's null space; M integrates the total mass."""
    from skfem import MeshTet2

    m = MeshTet2.init_ball(1)
    ne = m.t.shape[1]
    rng = np.random.default_rng(5)
    rho = rng.uniform(1, 3, ne)
    K, M = elasticity_matrices(m, 2, rng.uniform(1, 3, ne), rng.uniform(1, 3, ne), rho)
    x = m.doflocs
    modes = []
    for a in range(3):
        t = np.zeros((x.shape[1], 3))
        t[:, a] = 1
        modes.append(t.ravel())
    for a, b in ((0, 1), (1, 2), (2, 0)):
        r = np.zeros((x.shape[1], 3))
        r[:, a], r[:, b] = -x[b], x[a]
        modes.append(r.ravel())
    B = np.array(modes).T
    assert abs(K @ B).max() <= 1e-12 * abs(K).max()
    from skfem import Basis, ElementTetP2

    vol = Basis(m, ElementTetP2()).dx  # (ne, nq)
    mass = float((vol.sum(axis=1) * rho).sum())
    assert modes[0] @ (M @ modes[0]) == pytest.approx(mass, rel=1e-13)


def test_node_pair_pattern_matches_scipy():
    from skfem import MeshTet1

    m = MeshTet1.init_ball(1)
    nn, t = m.nvertices, m.t
    pat = node_pair_pattern(t, nn)
    r = np.repeat(t.T, 4, axis=1).ravel()
    c = np.tile(t.T, (1, 4)).ravel()
    P = sp.csr_matrix((np.ones(r.size), (r, c)), shape=(nn, nn))
    P.sum_duplicates()
    P.sort_indices()
    assert np.array_equal(pat.indptr, P.indptr) and np.array_equal(pat.indices, P.indices)
    rows = np.repeat(np.arange(nn), np.diff(pat.indptr))
    assert np.array_equal(rows[pat.position], r) and np.array_equal(pat.indices[pat.position], c)


@pytest.mark.parametrize(
    ("kw", "field"),
    [({"order": 3}, "order"), ({"chunk": 0}, "chunk"), ({"lam": np.ones(3)}, "lam"), ({"rho": None}, "rho")],
)
def test_bad_input_is_named(kw, field):
    from skfem import MeshTet1

    m = MeshTet1.init_tensor(*(np.linspace(0, 1, 3),) * 3)
    ne = m.t.shape[1]
    args = {"order": 1, "lam": np.ones(ne), "mu": np.ones(ne), "rho": np.ones(ne), "chunk": None} | kw
    if args["rho"] is None:
        args["rho"] = np.full(ne, np.nan)
    with pytest.raises(InputError) as exc:
        elasticity_matrices(m, args["order"], args["lam"], args["mu"], args["rho"], chunk=args["chunk"])
    assert exc.value.field == field

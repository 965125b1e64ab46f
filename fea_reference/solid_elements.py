"""Element matrices of isotropic 3D elasticity on P1/P2 tetrahedra (the solid model's kernel).

Used by :mod:`fea_reference.solid`.  :func:`elasticity_matrices` (the default) forms all three
terms of an element's stiffness from one batched product ``T = G dx G^T`` of scikit-fem's scalar
basis gradients and adds 3x3 node-pair blocks into a precomputed block pattern with
``np.bincount`` (:func:`node_pair_pattern`); :func:`elasticity_matrices_reference` is the
previous implementation (three einsums, COO->CSR of every element's 3n x 3n entries per chunk),
kept so the tests and ``python -m validation.bench solid_assembly`` can hold the two together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from vp_model.results import InputError

__all__ = [
    "ASSEMBLY_CHUNK",
    "CHUNK_BYTES",
    "NodePairPattern",
    "elasticity_matrices",
    "elasticity_matrices_reference",
    "node_pair_pattern",
]


#: Elements per assembly chunk of :func:`elasticity_matrices_reference` and
#: :mod:`fea_reference.solid_prestress` (bounds the memory of the element-matrix arrays).
ASSEMBLY_CHUNK = 20_000

#: Bytes of one chunk's element-block array in :func:`elasticity_matrices` when ``chunk`` is
#: None (2222 P2 or 13888 P1 elements): arrays this size are reused by the allocator from chunk
#: to chunk instead of being mapped afresh, which on a virtual machine costs more than the
#: arithmetic (measured: 20000 P2 elements per chunk ran 2-3x slower than 2000).
CHUNK_BYTES = 16_000_000


@dataclass(frozen=True)
class NodePairPattern:
    """The CSR pattern of the node pairs (I, J) that share an element, and where each element's
    pairs sit in it.

    ``indptr`` (n_nodes + 1,) and ``indices`` (n_pairs,) are a canonical CSR pattern (sorted
    columns); ``position`` (n_elements * n_loc**2,) is, for element e and local nodes i, j (in
    that order, C layout), the index of the pair (dofs[i, e], dofs[j, e]) in ``indices``.
    """

    indptr: np.ndarray
    indices: np.ndarray
    position: np.ndarray

    @property
    def n_pairs(self) -> int:
        return int(self.indices.size)


def node_pair_pattern(element_dofs: np.ndarray, n_nodes: int) -> NodePairPattern:
    """:class:`NodePairPattern` of ``element_dofs`` (n_loc, n_elements) scalar node numbers.

    One stable argsort of the pair keys ``I * n_nodes + J`` (faster than ``np.unique`` with
    ``return_inverse``, which sorts with quicksort), then the first of each run of equal keys.
    """
    dt = np.asarray(element_dofs, dtype=np.int64).T  # (ne, nloc)
    key = (dt[:, :, None] * n_nodes + dt[:, None, :]).ravel()
    order = np.argsort(key, kind="stable")
    sk = key[order]
    first = np.empty(sk.size, dtype=bool)
    first[:1] = True
    np.not_equal(sk[1:], sk[:-1], out=first[1:])
    position = np.empty(sk.size, dtype=np.intp)
    position[order] = np.cumsum(first) - 1
    uniq = sk[first]
    rows = uniq // n_nodes
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n_nodes), out=indptr[1:])
    itype = np.int32 if 9 * uniq.size < np.iinfo(np.int32).max else np.int64
    return NodePairPattern(indptr.astype(itype), (uniq - rows * n_nodes).astype(itype), position)


def _checked(mesh, order, lam, mu, rho, chunk) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if order not in (1, 2):
        raise InputError(f"order must be 1 or 2, got {order!r}", field="order")
    if not (isinstance(chunk, (int, np.integer)) and chunk >= 1):
        raise InputError(f"chunk must be an integer >= 1 (elements), got {chunk!r}", field="chunk")
    ne = mesh.t.shape[1]
    out = []
    for name, x in (("lam", lam), ("mu", mu), ("rho", rho)):
        x = np.asarray(x, dtype=float)
        if x.shape != (ne,) or not np.all(np.isfinite(x)):
            raise InputError(f"{name} must hold one finite value per element ({ne}), got shape {x.shape}", field=name)
        out.append(x)
    return out[0], out[1], out[2]


def elasticity_matrices(
    mesh, order: int, lam: np.ndarray, mu: np.ndarray, rho: np.ndarray, chunk: int | None = None
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """K (N/m) and M (kg) of isotropic elasticity with element-wise Lame parameters ``lam``,
    ``mu`` (Pa) and density ``rho`` (kg/m^3), node-interleaved DOFs ``3 * node + component``.

    The forms are those of :func:`elasticity_matrices_reference` (same quadrature, the default
    order 2 * degree, and scikit-fem's mapping, curved P2 geometry included).  Per element,
    ``T[ia, jb] = int d_a phi_i d_b phi_j`` is one batched matmul of the gradients (rows i, a)
    with themselves weighted by dx, symmetrised; as lambda and mu are constant on an element,
    ``K_e[ia, jb] = lam T[ia, jb] + mu T[ib, ja] + mu delta_ab sum_c T[ic, jc]``.  The 3x3
    blocks ``K_e[i., j.]`` are summed into the node-pair block pattern (:func:`node_pair_pattern`;
    n_loc**2 pairs per element instead of 9 n_loc**2 COO entries), giving a BSR matrix
    converted to CSR; ``M_e[i, j] = rho int phi_i phi_j`` goes into the same scalar pattern
    and M is its Kronecker product with I_3.  K and M are exactly symmetric; entries that sum
    to exactly 0 are dropped, as the reference's CSR additions drop them.  Chunks of ``chunk``
    elements (None: :data:`CHUNK_BYTES` of 3x3 blocks, 7.2 kB per P2 element) bound the
    memory.  The mapping's inverse Jacobian is formed once per chunk (scikit-fem's ``Basis``
    forms it once per basis function).
    """
    from skfem import ElementTetP1, ElementTetP2
    from skfem.assembly import Dofs
    from skfem.quadrature import get_quadrature

    nloc = 10 if order == 2 else 4
    if chunk is None:
        chunk = max(1, CHUNK_BYTES // (72 * nloc * nloc))
    lam, mu, rho = _checked(mesh, order, lam, mu, rho, chunk)
    elem = ElementTetP2() if order == 2 else ElementTetP1()
    ne = mesh.t.shape[1]
    nn = mesh.doflocs.shape[1] if order == 2 else mesh.nvertices
    pattern = node_pair_pattern(Dofs(mesh, elem).element_dofs, nn)
    nb = pattern.n_pairs
    X, W = get_quadrature(elem.refdom, 2 * elem.maxdeg)
    nq = W.size
    mapping = mesh.mapping()
    ref = [elem.lbasis(X, i) for i in range(nloc)]
    dphi = np.array([d for _, d in ref])  # (nloc, 3, nq): reference gradients
    phi = np.array([np.broadcast_to(v, (nq,)) for v, _ in ref])  # (nloc, nq)
    phiphi = (phi[:, None, :] * phi[None, :, :]).reshape(nloc * nloc, nq)
    kdata = np.zeros(9 * nb)  # the BSR blocks (nb, 3, 3), flat
    mdata = np.zeros(nb)
    block_offset = (3 * np.arange(3))[:, None, None] + np.arange(3)  # (a, 1, b): 3 a + b
    nsq = nloc * nloc
    for lo in range(0, ne, chunk):
        hi = min(lo + chunk, ne)
        n = hi - lo
        tind = np.arange(lo, hi)
        invDF = mapping.invDF(X, tind)  # (3, 3, n, nq)
        dx = np.abs(mapping.detDF(X, tind)) * W  # (n, nq)
        # global gradients d_a phi_i = sum_c invDF[c, a] dphi_i[c] (skfem's ElementH1.gbasis)
        A = np.einsum("caeq,icq->eiaq", invDF, dphi).reshape(n, 3 * nloc, nq)
        T = np.matmul(A * dx[:, None, :], A.transpose(0, 2, 1))
        T = T + T.transpose(0, 2, 1)
        T *= 0.5
        T5 = T.reshape(n, nloc, 3, nloc, 3)  # (e, i, a, j, b)
        Kb = T * lam[lo:hi, None, None]  # K_e in the same layout (e, i, a, j, b)
        Kb5 = Kb.reshape(n, nloc, 3, nloc, 3)
        Kb5 += T5.transpose(0, 1, 4, 3, 2) * mu[lo:hi, None, None, None, None]  # mu T[ib, ja]
        tr = np.einsum("eicjc->eij", T5) * mu[lo:hi, None, None]
        for a in range(3):
            Kb5[:, :, a, :, a] += tr
        # entry (e, i, a, j, b) goes to entry (a, b) of block pos[e, i, j]: one bincount for all
        pos = pattern.position[lo * nsq : hi * nsq]
        where = 9 * pos.reshape(n, nloc, 1, nloc, 1) + block_offset
        kdata += np.bincount(where.ravel(), weights=Kb.ravel(), minlength=9 * nb)
        Me = (dx * rho[lo:hi, None]) @ phiphi.T  # (n, nloc * nloc)
        Me = Me.reshape(n, nloc, nloc)
        Me = 0.5 * (Me + Me.transpose(0, 2, 1))
        mdata += np.bincount(pos, weights=Me.ravel(), minlength=nb)
        del invDF, A, T, T5, Kb, Kb5, where, Me
    K = sp.bsr_matrix((kdata.reshape(nb, 3, 3), pattern.indices, pattern.indptr), shape=(3 * nn, 3 * nn)).tocsr()
    K.eliminate_zeros()
    Ms = sp.csr_matrix((mdata, pattern.indices, pattern.indptr), shape=(nn, nn))
    Ms.eliminate_zeros()
    M = sp.kron(Ms, sp.identity(3, format="csr"), format="csr")
    return K, M


def elasticity_matrices_reference(
    mesh, order: int, lam: np.ndarray, mu: np.ndarray, rho: np.ndarray, chunk: int = ASSEMBLY_CHUNK
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """The previous implementation of :func:`elasticity_matrices` (same results to round-off).

    K and M of isotropic elasticity with element-wise lambda, mu, rho (node-interleaved DOFs).

    Element matrices are formed with numpy from scikit-fem's scalar P1/P2 basis gradients
    (curved P2 geometry included):  for test ``phi_i e_a`` and trial ``phi_j e_b``,
    ``K = int lambda d_a phi_i d_b phi_j + mu (delta_ab grad phi_i . grad phi_j + d_b phi_i d_a phi_j)``,
    ``M = int rho phi_i phi_j delta_ab``.  Equivalent to assembling
    ``ElementVector(ElementTetP2())`` with ``skfem.models.elasticity`` (checked by a test)
    but several times faster, in chunks of ``chunk`` elements.
    """
    from skfem import Basis, BilinearForm, ElementTetP1, ElementTetP2, asm

    elem = ElementTetP2() if order == 2 else ElementTetP1()
    nloc = 10 if order == 2 else 4
    ne = mesh.t.shape[1]
    nn = mesh.doflocs.shape[1] if order == 2 else mesh.nvertices
    ndof = 3 * nn
    K = sp.csr_matrix((ndof, ndof))
    Ms = sp.csr_matrix((nn, nn))
    eye = np.eye(3)

    @BilinearForm
    def scalar_mass(u, v, w):
        return w.rho * u * v

    for lo in range(0, ne, chunk):
        idx = np.arange(lo, min(lo + chunk, ne))
        b = Basis(mesh, elem, elements=idx)
        G = np.array([b.basis[i][0].grad for i in range(nloc)])  # (nloc, 3, nel, nq)
        dx = b.dx
        ldx = lam[idx, None] * dx
        mdx = mu[idx, None] * dx
        Ke = np.einsum("iaeq,jbeq,eq->eiajb", G, G, ldx, optimize=True)
        Ke += np.einsum("ibeq,jaeq,eq->eiajb", G, G, mdx, optimize=True)
        Kd = np.einsum("iceq,jceq,eq->eij", G, G, mdx, optimize=True)
        Ke += Kd[:, :, None, :, None] * eye[None, None, :, None, :]
        dofs = b.element_dofs  # (nloc, len(idx)): the chunk's elements
        gd = (3 * dofs.T[:, :, None] + np.arange(3)[None, None, :]).reshape(len(idx), 3 * nloc)
        rows = np.repeat(gd, 3 * nloc, axis=1).ravel()
        cols = np.tile(gd, (1, 3 * nloc)).ravel()
        K = K + sp.coo_matrix((Ke.reshape(-1), (rows, cols)), shape=(ndof, ndof)).tocsr()
        del G, Ke, Kd
        r = np.repeat(rho[idx, None], dx.shape[1], axis=1)
        Ms = Ms + asm(scalar_mass, b, rho=r).tocsr()
    M = sp.kron(Ms, sp.identity(3, format="csr"), format="csr")
    return K.tocsr(), M

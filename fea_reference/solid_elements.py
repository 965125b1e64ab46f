"""Element matrices of isotropic 3D elasticity on P1/P2 tetrahedra (the solid model's kernel).

Used by :mod:`fea_reference.solid`; a numpy einsum over scikit-fem's scalar basis
gradients, several times faster than assembling ``ElementVector`` forms.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["elasticity_matrices", "ASSEMBLY_CHUNK"]


#: Elements per assembly chunk (bounds the memory of the element-matrix arrays).
ASSEMBLY_CHUNK = 20_000


def elasticity_matrices(
    mesh, order: int, lam: np.ndarray, mu: np.ndarray, rho: np.ndarray, chunk: int = ASSEMBLY_CHUNK
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """K and M of isotropic elasticity with element-wise lambda, mu, rho (node-interleaved DOFs).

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

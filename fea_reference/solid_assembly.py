"""The solid model's system: materials per element, K and M of a mesh, the clamp and the sampling DOFs.

:func:`assemble` builds a :class:`SolidSystem` from a mesh of :mod:`meshes` and the design:
each subdomain's material (:func:`element_materials`; with ``rods="smeared"`` the core scaled
by :func:`smeared_factors`), isotropic Hooke's law and consistent mass on P1/P2 tetrahedra
(:func:`~fea_reference.solid_elements.elasticity_matrices`), the clamped DOFs on the
``clamp`` boundary, and the nodes that sample each disk's centre and rim.  Inside
:func:`reuse_assembly` the solves of :mod:`fea_reference.solid` share one assembly of a mesh
(:func:`assemble_once`).  The model itself (Hooke's law, the rod representations) is
described in :mod:`fea_reference.solid`.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from meshes.geometry import robot_solids, segment_bounds, segment_index
from vp_model.design import RobotDesign
from vp_model.results import InputError

from .eigen import rigid_body_modes
from .solid_elements import elasticity_matrices

__all__ = ["SolidSystem", "assemble", "assemble_once", "element_materials", "reuse_assembly", "smeared_factors"]


def smeared_factors(design: RobotDesign, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scale factors of the core's E and rho at axial positions ``z`` for ``smeared`` rods.

    A rod runs beside the core from the clamp to its terminating disk's centre
    ``s_term``; at z < s_term it adds ``E_r J_r`` to the bending stiffness and ``rho_r A_r``
    to the mass per length.  Returns ``(E factor, rho factor, rods passing)`` per z.
    """
    z = np.asarray(z, dtype=float)
    s = design.disk_arc_lengths_m
    fe = np.ones_like(z)
    fr = np.ones_like(z)
    count = np.zeros(z.shape, dtype=int)
    seg_z = segment_index(segment_bounds(design), z)
    for k, seg in enumerate(design.segments):
        core = seg.core
        sel = seg_z == k
        for r in design.rods:
            passing = sel & (z < s[r.termination_disk - 1])
            fe[passing] += r.wire.bending_stiffness_n_m2 / core.bending_stiffness_n_m2
            fr[passing] += r.wire.line_density_kg_m / core.line_density_kg_m
            count[passing] += 1
    return fe, fr, count


def element_materials(sm, design: RobotDesign, rods: str) -> dict[str, np.ndarray]:
    """Per-element E (Pa), nu (-), rho (kg/m^3) and the smeared factors.

    Each subdomain's material comes from its :class:`~meshes.geometry.MeshSolid`
    (``sm.solids``, or derived from ``design`` for a mesh read without them); a solid of
    several pieces along z (the core across segments) takes the piece at each element's
    centroid.  With ``rods="smeared"`` the core is scaled by :func:`smeared_factors`.
    """
    parts = sm.solids or robot_solids(design, rods).parts()
    names = sm.element_names()
    ne = sm.n_elements
    E, nu, rho = np.zeros(ne), np.zeros(ne), np.zeros(ne)
    zc = sm.mesh.p[2, sm.mesh.t].mean(axis=0)
    fe = np.ones(ne)
    fr = np.ones(ne)
    for name in np.unique(names):
        part = parts.get(name)
        if part is None:
            raise InputError(f"mesh subdomain {name!r} is none of the design's solids ({', '.join(parts)})", field="sm")
        sel = names == name
        piece = part.piece_at(zc)
        for k, mat in enumerate(part.materials):
            m = sel & (piece == k)
            E[m], nu[m], rho[m] = mat.youngs_modulus_pa, mat.poisson_ratio, mat.density_kg_m3
        if part.kind == "core" and rods == "smeared":
            a, b, _ = smeared_factors(design, zc[sel])
            fe[sel], fr[sel] = a, b
    return {"E": E * fe, "nu": nu, "rho": rho * fr, "E_factor": fe, "rho_factor": fr}


@dataclass
class SolidSystem:
    """Assembled K, M with the clamp and the sampling DOFs.

    DOF numbering: node-interleaved, ``3 * node + component``, nodes in the order of
    ``mesh.doflocs`` (vertices, then for P2 the edge nodes).
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    #: Node locations (3, n_nodes).
    nodes: np.ndarray
    #: Constrained (clamped) DOFs.
    fixed: np.ndarray
    #: Unconstrained DOFs.
    free: np.ndarray
    #: DOFs (n_disks, 3) of the node at each disk centre.
    centre_dofs: np.ndarray
    #: DOFs (n_disks, 3) of a node off the axis at each disk (to measure rotation about z).
    rim_dofs: np.ndarray
    #: x coordinate of those off-axis nodes (m).
    rim_x: np.ndarray
    materials: dict
    info: dict = field(default_factory=dict)

    @property
    def dofs(self) -> int:
        return int(len(self.free))

    def gravity_load(self, g: np.ndarray) -> np.ndarray:
        """Nodal body force of a uniform acceleration ``g`` (m/s^2): M times the constant field."""
        gv = np.tile(np.asarray(g, dtype=float), self.nodes.shape[1])
        return self.M @ gv

    def field_on_nodes(self, u: np.ndarray) -> np.ndarray:
        """A DOF vector as (n_nodes, 3) on the mesh nodes."""
        return np.asarray(u).reshape(-1, 3)

    def near_null_space(self, dofs: np.ndarray | None = None) -> np.ndarray:
        """Rigid-body modes (n_dofs, 6), restricted to ``dofs`` if given (for pyamg)."""
        B = rigid_body_modes(self.nodes)
        return B if dofs is None else B[dofs]


def _nearest_node(locs: np.ndarray, point: np.ndarray) -> tuple[int, float]:
    d = np.linalg.norm(locs - point[:, None], axis=0)
    j = int(np.argmin(d))
    return j, float(d[j])


def _core_factor_range(sm, factor: np.ndarray) -> list[float]:
    """[min, max] of the smeared E factor over the core's elements (1 = plain core)."""
    idx = sm.subdomains.get("core")
    if idx is None or len(idx) == 0:
        return [1.0, 1.0]
    return [float(factor[idx].min()), float(factor[idx].max())]


def assemble(sm, design: RobotDesign, rods: str = "smeared") -> SolidSystem:
    """K, M of the solid mesh ``sm`` with the design's materials (see the module docstring)."""
    from skfem import ElementTetP1, ElementTetP2
    from skfem.assembly import Dofs

    if "clamp" not in sm.boundaries or len(sm.boundaries["clamp"]) == 0:
        raise ValueError("the mesh has no 'clamp' boundary")
    t0 = time.perf_counter()
    mats = element_materials(sm, design, rods)
    E, nu, rho = mats["E"], mats["nu"], mats["rho"]
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    K, M = elasticity_matrices(sm.mesh, sm.order, lam, mu, rho)
    nodes = sm.mesh.doflocs if sm.order == 2 else sm.mesh.p[:, : sm.mesh.nvertices]
    scalar = Dofs(sm.mesh, ElementTetP2() if sm.order == 2 else ElementTetP1())
    clamp_nodes = np.unique(scalar.get_facet_dofs(sm.boundaries["clamp"]).flatten())
    fixed = (3 * clamp_nodes[:, None] + np.arange(3)).ravel()
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    centres = np.column_stack([np.zeros(design.n_disks), np.zeros(design.n_disks), design.disk_arc_lengths_m])
    cd, rd, rx, dist = [], [], [], []
    for i, c in enumerate(centres):
        seg = design.segments[design.disk_segment[i]]
        r_rim = seg.disk.radius_m if seg.disk is not None else seg.core.diameter_m / 2
        j, dd = _nearest_node(nodes, c)
        k, _ = _nearest_node(nodes, c + np.array([r_rim, 0.0, 0.0]))
        cd.append(3 * j + np.arange(3))
        rd.append(3 * k + np.arange(3))
        rx.append(nodes[0, k])
        dist.append(dd)
    info = {
        "assembly_time_s": time.perf_counter() - t0,
        "sample_distance_m": float(max(dist)),
        "E_factor_range": _core_factor_range(sm, mats["E_factor"]),
    }
    return SolidSystem(K, M, nodes, fixed, free, np.array(cd), np.array(rd), np.array(rx), mats, info)


#: the assembly memo of :func:`reuse_assembly` (None: off)
_REUSE: dict | None = None


@contextlib.contextmanager
def reuse_assembly():
    """Within the block, :func:`solve_static` and :func:`solve_modes` on the same mesh and design
    share one :func:`assemble` (K, M): a gravity solve and the modes of one mesh then assemble
    once (8 s of a 293k-dof P2 mesh).  The memo holds the last system only and is dropped at the
    end of the block.  Results say ``details["assembly_reused"]``; ``assembly_time_s`` stays
    the time of the one assembly."""
    global _REUSE
    outer = _REUSE
    _REUSE = {} if outer is None else outer
    try:
        yield
    finally:
        if outer is None:
            _REUSE = None


def assemble_once(sm, design: RobotDesign, rods: str) -> tuple[SolidSystem, bool]:
    """(system, reused?): :func:`assemble`, or the memo's system inside :func:`reuse_assembly`."""
    if _REUSE is None:
        return assemble(sm, design, rods), False
    path = sm.info.get("path")
    key = (path if path else id(sm), sm.n_nodes, sm.n_elements, sm.order, repr(design), rods)
    hit = _REUSE.get(key)
    if hit is not None:
        return hit, True
    system = assemble(sm, design, rods)
    _REUSE.clear()
    _REUSE[key] = system
    return system, False

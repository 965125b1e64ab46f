"""Reading and writing robot meshes (meshio), and exporting results to VTU/XDMF.

:class:`SolidMesh` is what the solid model consumes: a scikit-fem mesh (``MeshTet1`` or
``MeshTet2`` with curved quadratic nodes) plus its named subdomains (element indices)
and named boundaries (facet indices).

skfem's own meshio reader does not map quadratic facets (``triangle6``) to boundary
tags (``BOUNDARY_TYPE_MAPPING`` marks them TODO), so a quadratic gmsh mesh loaded
through it loses the ``clamp``.  :func:`read_msh` does the mapping itself: the three
corner nodes of every tagged ``triangle``/``triangle6`` are matched to the mesh facets.
It also drops nodes no volume element uses (an unused node would be a zero row of K).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vp_model.results import InputError

__all__ = ["SolidMesh", "read_msh", "write_msh", "export_vtu", "atomic_output", "copy_atomic"]

_VOLUME_TYPES = {"tetra": 1, "tetra10": 2}
_FACET_TYPES = {"triangle": 1, "triangle6": 2}


@dataclass
class SolidMesh:
    """A tetrahedral robot mesh with named subdomains and boundaries."""

    #: ``skfem.MeshTet1`` or ``skfem.MeshTet2``.
    mesh: object
    #: physical-group name -> element indices.
    subdomains: dict[str, np.ndarray]
    #: physical-group name -> facet indices (``mesh.facets`` columns).
    boundaries: dict[str, np.ndarray]
    #: Geometric and interpolation order, 1 or 2.
    order: int
    #: Free-form provenance: route, parameters, cache key, path.
    info: dict = field(default_factory=dict)
    #: Subdomain name -> :class:`meshes.geometry.MeshSolid` (kind, z-bounds, materials), as the
    #: geometry made them; empty for a mesh read from a file without its design.
    solids: dict = field(default_factory=dict)

    @property
    def n_elements(self) -> int:
        return int(self.mesh.t.shape[1])

    @property
    def n_nodes(self) -> int:
        """Mesh nodes (vertices, plus edge nodes if quadratic)."""
        return int(self.mesh.doflocs.shape[1])

    def element_names(self) -> np.ndarray:
        """The subdomain name of every element (object array); unnamed elements are ''."""
        out = np.full(self.n_elements, "", dtype=object)
        for name, idx in self.subdomains.items():
            out[idx] = name
        return out


# --- atomic output (the suite's pattern: validation.execution.cache.atomic_write_json) ----------


def _file_mode() -> int:
    """The mode a plain ``open(path, "w")`` would give a new file (0o666 less the umask)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_output(path: str | Path):
    """Write a file whole or not at all: yields the name of a fresh temporary file in the same
    folder (``tempfile.mkstemp``: an unpredictable name created with ``O_EXCL``, so nothing
    planted there, a symbolic link included, is written through), moved onto ``path`` with
    :func:`os.replace` when the block ends without an error (which replaces a symbolic link at
    ``path`` instead of following it) and removed otherwise.  The file gets the mode a plain
    ``open`` would give it (the umask's)."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    # the real suffix last: writers that pick the format by it (gmsh) see the right one
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=path.suffix or ".tmp")
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def copy_atomic(src: str | Path, dst: str | Path) -> Path:
    """Copy ``src`` onto ``dst`` through :func:`atomic_output`."""
    with atomic_output(dst) as tmp:
        shutil.copyfile(src, tmp)
    return Path(dst)


def _facet_index(mesh, tri_vertices: np.ndarray) -> np.ndarray:
    """Indices into ``mesh.facets`` of the triangles given by vertex ids (k, 3); -1 if absent."""
    f = np.sort(mesh.facets, axis=0).T
    q = np.sort(tri_vertices, axis=1)
    n = int(mesh.p.shape[1]) + 1
    fk = (f[:, 0].astype(np.int64) * n + f[:, 1]) * n + f[:, 2]
    qk = (q[:, 0].astype(np.int64) * n + q[:, 1]) * n + q[:, 2]
    order = np.argsort(fk)
    pos = np.searchsorted(fk[order], qk)
    pos = np.clip(pos, 0, len(fk) - 1)
    hit = fk[order][pos] == qk
    return np.where(hit, order[pos], -1)


def read_msh(path: str | Path) -> SolidMesh:
    """Load a gmsh ``.msh`` (linear or quadratic tetrahedra) keeping every physical group.

    Volume groups become ``subdomains`` and surface groups ``boundaries``, by their
    gmsh names.  Raises ``ValueError`` if the file has no tetrahedra, mixes orders,
    or a tagged surface triangle is not a facet of the volume mesh.
    """
    import meshio
    from skfem import MeshTet1, MeshTet2

    path = Path(path)
    m = meshio.read(path)
    names = {int(v[0]): (str(k), int(v[1])) for k, v in m.field_data.items()}
    phys = m.cell_data.get("gmsh:physical")
    vol_types = {b.type for b in m.cells if b.type in _VOLUME_TYPES}
    if len(vol_types) != 1:
        raise ValueError(f"{path}: need tetrahedra of one order, found cell types {sorted({b.type for b in m.cells})}")
    vtype = vol_types.pop()
    order = _VOLUME_TYPES[vtype]
    vols, vtags, facs, ftags = [], [], [], []
    for k, block in enumerate(m.cells):
        tags = np.asarray(phys[k]) if phys is not None else np.zeros(len(block.data), int)
        if block.type == vtype:
            vols.append(block.data)
            vtags.append(tags)
        elif block.type in _FACET_TYPES:
            facs.append(block.data[:, :3])
            ftags.append(tags)
    t = np.vstack(vols)
    vtag = np.concatenate(vtags)
    used = np.unique(t)
    remap = np.full(len(m.points), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    p = m.points[used].T
    t = remap[t]
    if order == 1:
        mesh = MeshTet1(np.ascontiguousarray(p), np.ascontiguousarray(t.T))
        vert_of_file = np.arange(len(used))
    else:
        mesh = MeshTet2(np.ascontiguousarray(p), np.ascontiguousarray(t.T))
        # skfem renumbers vertices first (sorted unique corner ids); map file ids the same way
        corners = np.unique(t[:, :4])
        vert_of_file = np.full(len(used), -1, dtype=np.int64)
        vert_of_file[corners] = np.arange(len(corners))
        _check_edge_nodes(mesh, path)
        mesh, n_straightened = straighten_folded(mesh)
    subdomains: dict[str, np.ndarray] = {}
    for tag in np.unique(vtag):
        name = names.get(int(tag), (f"volume_{int(tag)}", 3))[0]
        subdomains[name] = np.nonzero(vtag == tag)[0].astype(np.int64)
    boundaries: dict[str, np.ndarray] = {}
    if facs:
        fv = vert_of_file[remap[np.vstack(facs)]]
        ftag = np.concatenate(ftags)
        if np.any(fv < 0):
            raise ValueError(f"{path}: tagged surface triangles use nodes outside the volume mesh")
        fidx = _facet_index(mesh, fv)
        if np.any(fidx < 0):
            raise ValueError(
                f"{path}: {int(np.sum(fidx < 0))} tagged surface triangles are not "
                "facets of the volume mesh (non-conformal groups?)"
            )
        for tag in np.unique(ftag):
            name = names.get(int(tag), (f"surface_{int(tag)}", 2))[0]
            boundaries[name] = np.unique(fidx[ftag == tag]).astype(np.int64)
    mesh = mesh.with_subdomains(subdomains)
    if boundaries:
        mesh = mesh.with_boundaries(boundaries)
    info = {"path": str(path)}
    if order == 2:
        info["straightened_edges"] = n_straightened
    return SolidMesh(mesh, subdomains, boundaries, order, info)


def _jacobian_range(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Min and max of det(dF) per element over its quadrature points and corners."""
    from skfem.quadrature import get_quadrature

    X, _ = get_quadrature(mesh.refdom, 4)
    X = np.hstack([X, np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])])
    mp = mesh._mapping()
    J = mp.J
    dF = [[J(i, j, X) for j in range(3)] for i in range(3)]
    det = (
        dF[0][0] * (dF[1][1] * dF[2][2] - dF[1][2] * dF[2][1])
        - dF[0][1] * (dF[1][0] * dF[2][2] - dF[1][2] * dF[2][0])
        + dF[0][2] * (dF[1][0] * dF[2][1] - dF[1][1] * dF[2][0])
    )
    return det.min(axis=1), det.max(axis=1)


def straighten_folded(mesh, max_passes: int = 5):
    """Move the edge nodes of folded curved P2 elements back to their edge midpoints.

    A curved element whose Jacobian determinant changes sign (or vanishes) inside it is
    folded; with straight edges it is the valid linear tetrahedron.  Neighbours that
    share a straightened edge are re-checked, up to ``max_passes``.  Returns the mesh
    and the number of straightened edges (0: the mesh was valid as curved).
    """
    from dataclasses import replace

    nv = mesh.nvertices
    doflocs = mesh.doflocs.copy()
    t2e = mesh.t2e
    total = 0
    for _ in range(max_passes):
        lo, hi = _jacobian_range(mesh)
        bad = np.nonzero((lo * hi <= 0) | (np.abs(lo) < 1e-3 * np.abs(hi)))[0]
        if len(bad) == 0:
            break
        edges = np.unique(t2e[:, bad])
        e = mesh.edges[:, edges]
        doflocs[:, nv + edges] = 0.5 * (mesh.p[:, e[0]] + mesh.p[:, e[1]])
        total += len(edges)
        mesh = replace(mesh, doflocs=doflocs.copy())
    else:
        raise ValueError("could not untangle folded quadratic elements")
    return mesh, int(total)


def _check_edge_nodes(mesh, path) -> None:
    """Every quadratic edge node lies near its edge's midpoint (catches node-order mix-ups)."""
    nv = mesh.nvertices
    e = mesh.edges
    mid = 0.5 * (mesh.p[:, e[0]] + mesh.p[:, e[1]])
    length = np.linalg.norm(mesh.p[:, e[0]] - mesh.p[:, e[1]], axis=0)
    off = np.linalg.norm(mesh.doflocs[:, nv : nv + e.shape[1]] - mid, axis=0)
    # a node-order mix-up puts most edge nodes at another edge's midpoint (>= L/2 away);
    # (gmsh's high-order optimisation may curve a few edges of coarse meshes strongly)
    if np.median(off / length) > 0.1:
        raise ValueError(f"{path}: quadratic edge nodes far from their edges: wrong node order?")


def write_msh(sm: SolidMesh, path: str | Path) -> Path:
    """Write ``sm`` as gmsh MSH 2.2 through meshio, with named physical groups.

    Written through :func:`atomic_output` (an unpredictable temporary file in the same folder,
    then :func:`os.replace`): never half a file, never through a planted symbolic link.
    """
    import meshio

    path = Path(path)
    mesh = sm.mesh
    quad = sm.order == 2
    t = mesh.dofs.element_dofs if quad else mesh.t
    field_data = {}
    vol_tags = np.zeros(mesh.t.shape[1], dtype=np.int64)
    tag = 0
    for tag, (name, idx) in enumerate(sm.subdomains.items(), start=1):
        vol_tags[idx] = tag
        field_data[name] = np.array([tag, 3])
    if np.any(vol_tags == 0):
        raise ValueError("every element must belong to a named subdomain before writing")
    cells = [("tetra10" if quad else "tetra", t.T.astype(np.int64))]
    phys = [vol_tags]
    for k, (name, fidx) in enumerate(sm.boundaries.items(), start=tag + 1):
        field_data[name] = np.array([k, 2])
        if quad:
            tri = _triangle6(mesh, np.asarray(fidx))
        else:
            tri = mesh.facets[:, fidx].T
        cells.append(("triangle6" if quad else "triangle", tri.astype(np.int64)))
        phys.append(np.full(len(fidx), k, dtype=np.int64))
    out = meshio.Mesh(
        mesh.doflocs.T, cells, cell_data={"gmsh:physical": phys, "gmsh:geometrical": phys}, field_data=field_data
    )
    with atomic_output(path) as tmp:
        meshio.write(tmp, out, file_format="gmsh22", binary=True)
    return path


def _triangle6(mesh, fidx: np.ndarray) -> np.ndarray:
    """Quadratic facets (k, 6) in meshio/VTK order: corners a b c, then edges ab, bc, ca."""
    nv = mesh.nvertices
    f = mesh.facets[:, fidx]
    e = np.sort(mesh.edges, axis=0)
    n = nv + 1
    ek = e[0].astype(np.int64) * n + e[1]
    order = np.argsort(ek)

    def edge_node(a, b):
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        pos = order[np.searchsorted(ek[order], lo.astype(np.int64) * n + hi)]
        return nv + pos

    return np.column_stack([f[0], f[1], f[2], edge_node(f[0], f[1]), edge_node(f[1], f[2]), edge_node(f[2], f[0])])


def export_vtu(path: str | Path, sm: SolidMesh, point_data: dict | None = None, cell_data: dict | None = None) -> Path:
    """Write the mesh and fields for ParaView (VTU or XDMF by the suffix).

    ``point_data`` arrays are per mesh node (``sm.n_nodes`` rows, e.g. displacements
    (n, 3) or mode shapes); ``cell_data`` arrays per element.  A ``subdomain`` cell field
    (the index into ``subdomain_names`` in the file's field data order) is always added.
    """
    import meshio

    path = Path(path)
    mesh = sm.mesh
    quad = sm.order == 2
    t = mesh.dofs.element_dofs if quad else mesh.t
    sub = np.zeros(sm.n_elements, dtype=np.int64)
    for k, idx in enumerate(sm.subdomains.values()):
        sub[idx] = k
    cd = {"subdomain": [sub]}
    for k, v in (cell_data or {}).items():
        cd[k] = [np.asarray(v)]
    out = meshio.Mesh(
        mesh.doflocs.T,
        [("tetra10" if quad else "tetra", t.T.astype(np.int64))],
        point_data={k: np.asarray(v) for k, v in (point_data or {}).items()},
        cell_data=cd,
    )
    if path.suffix not in (".vtu", ".xdmf"):
        raise InputError(f"export: expected a .vtu or .xdmf file, got {str(path)!r}", field="export")
    if path.suffix == ".xdmf":  # its heavy data sits in a sibling .h5 named after the file
        # written in a fresh folder beside it (the .xdmf names its .h5 by base name), then moved
        tmpdir = tempfile.mkdtemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.")
        try:
            meshio.write(os.path.join(tmpdir, path.name), out)
            for name in sorted(os.listdir(tmpdir), key=lambda n: n.endswith(".xdmf")):  # the .xdmf last
                os.chmod(os.path.join(tmpdir, name), _file_mode())
                os.replace(os.path.join(tmpdir, name), path.parent / name)
        finally:
            shutil.rmtree(tmpdir, ignore_errors=True)
        return path
    with atomic_output(path) as tmp:
        meshio.write(tmp, out, file_format="vtu")
    return path

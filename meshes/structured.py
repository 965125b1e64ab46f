"""The structured route: a triangulated cross-section extruded along z, prisms split into tets.

A slender wire wants elements long along its axis and fine around it.  gmsh meshes the
robot's cross-section once (every wire circle with exactly ``circumferential``
segments, the disk circles at ``disk_size_m``); that triangulation is extruded through
z-layers placed at every disk face, wire end and rod end (``element_length_m`` along
the wires, ``disk_layers`` through a disk).  In each layer a triangle is active if a
solid occupies it there (core, rod, disk annulus; routing holes stay empty).  Each
prism is split into three tetrahedra by the sorted-vertex rule (the diagonal of every
quadrilateral face starts at its lowest-numbered vertex), which makes neighbouring
prisms conformal.

For ``order=2`` the mid-edge nodes of every edge lying on a circle (circumferential
and diagonal edges of cylinder faces, on the outside or on an interface) are moved
radially onto the true circle: a straight-sided 16-gon would lose about 5 % of the
wire's second moment of area.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from vp_model.design import RobotDesign
from vp_model.results import InputError

from .geometry import CORE_NAME, RobotSolids, robot_solids
from .io import SolidMesh
from .params import MeshParams

__all__ = ["cross_section", "z_planes", "build_structured"]

_REL = 1e-9


def cross_section(
    solids: RobotSolids, params: MeshParams, timeout_s: float | None = None, verbose: bool = False
) -> dict:
    """gmsh triangulation of the cross-section: points (n, 2), triangles (m, 3), circle edges."""
    from ._gmsh import run_gmsh_job

    n = params.circumferential
    circles = [[c.x, c.y, c.radius, n] for c in solids.circles()]
    outer = sorted({d.radius for d in solids.disks})
    with tempfile.TemporaryDirectory(prefix="vpfea-xs-") as tmp:
        out = str(Path(tmp) / "xs.npz")
        run_gmsh_job(
            "cross_section",
            {"circles": circles, "outer_radii": outer, "disk_size": params.disk_size_m, "out": out},
            timeout_s=timeout_s,
            verbose=verbose,
        )
        with np.load(out) as data:
            xs = {k: data[k] for k in data.files}
    xs["circles"] = solids.circles()
    return xs


def z_planes(solids: RobotSolids, params: MeshParams) -> np.ndarray:
    """Sorted z of the node planes: breakpoints at every solid's ends, then subdivided."""
    breaks = {0.0, solids.core_length_m}
    layers_in_disk = params.disk_layers
    if params.order == 1 and layers_in_disk % 2:
        layers_in_disk += 1  # P1 needs a node plane at each disk centre (the sampling point)
    for d in solids.disks:
        breaks.update((d.z0, d.z1))
    for r in solids.rods:
        breaks.update((r.z0, r.z1))
    scale = max(solids.z_max, 1e-3)
    zs = np.unique(np.round(np.array(sorted(breaks)) / (scale * _REL)) * (scale * _REL))
    zs = zs[zs >= 0]
    out = [zs[0]]
    for a, b in zip(zs[:-1], zs[1:]):
        mid = 0.5 * (a + b)
        in_disk = any(d.z0 - 1e-12 <= mid <= d.z1 + 1e-12 for d in solids.disks)
        if in_disk and any(abs((d.z1 - d.z0) - (b - a)) < scale * 1e-9 for d in solids.disks):
            k = layers_in_disk
        else:
            k = max(1, math.ceil((b - a) / params.element_length_m - 1e-9))
        out.extend(a + (b - a) * np.arange(1, k + 1) / k)
    return np.asarray(out)


def _classify_triangles(xs: dict, solids: RobotSolids) -> tuple[np.ndarray, np.ndarray]:
    """For each 2D triangle: (circle index or -1, ring index or -1) of its region."""
    pts, tri = xs["points"], xs["triangles"]
    cen = pts[tri].mean(axis=1)
    circ = np.full(len(tri), -1)
    for k, c in enumerate(xs["circles"]):
        inside = np.hypot(cen[:, 0] - c.x, cen[:, 1] - c.y) < c.radius
        circ[inside & (circ < 0)] = k
    radii = np.asarray(xs["outer_radii"]) if len(xs.get("outer_radii", [])) else np.zeros(0)
    ring = np.full(len(tri), -1)
    if len(radii):
        r = np.hypot(cen[:, 0], cen[:, 1])
        ring = np.searchsorted(np.sort(radii), r)  # index of the smallest radius >= r
    ring[circ >= 0] = -1
    return circ, ring


def build_structured(
    design: RobotDesign, params: MeshParams, timeout_s: float | None = None, verbose: bool = False
) -> SolidMesh:
    """The structured tetrahedral mesh of ``design`` (see the module docstring)."""
    from skfem import MeshTet1

    if params.route != "structured":
        raise InputError(f"build_structured needs route='structured', got {params.route!r}", field="route")
    solids = robot_solids(design, params.rods)
    xs = cross_section(solids, params, timeout_s=timeout_s, verbose=verbose)
    pts2, tri = xs["points"], np.sort(xs["triangles"], axis=1)  # sorted: the split rule
    circ, ring = _classify_triangles(xs, solids)
    circles = xs["circles"]
    core_k = circles.index(solids.core)
    rod_of_circle = {circles.index(r.circle): r for r in solids.rods}
    radii_sorted = np.sort(np.asarray(xs["outer_radii"])) if solids.disks else np.zeros(0)
    zs = z_planes(solids, params)
    nv2 = len(pts2)
    names = solids.names()
    name_id = {n: i for i, n in enumerate(names)}
    tets, labels = [], []
    for layer, (za, zb) in enumerate(zip(zs[:-1], zs[1:])):
        zm = 0.5 * (za + zb)
        lab = np.full(len(tri), -1)
        if zm < solids.core_length_m:
            lab[circ == core_k] = name_id[CORE_NAME]
        for k, r in rod_of_circle.items():
            if r.z0 <= zm < r.z1:
                lab[circ == k] = name_id[r.name]
        for d in solids.disks:
            if d.z0 <= zm < d.z1:
                covered = (ring >= 0) & (radii_sorted[np.clip(ring, 0, len(radii_sorted) - 1)] <= d.radius + 1e-12)
                lab[covered] = name_id[d.name]
                # circles that are neither the core, nor a rod present here, nor one of this
                # disk's own holes are disk material (e.g. the holes of rods ended earlier)
                for k, c in enumerate(circles):
                    if k == core_k or c in d.holes:
                        continue
                    if k in rod_of_circle and rod_of_circle[k].z0 <= zm < rod_of_circle[k].z1:
                        continue
                    if math.hypot(c.x, c.y) + c.radius <= d.radius + 1e-12:
                        lab[circ == k] = name_id[d.name]
        act = np.nonzero(lab >= 0)[0]
        if len(act) == 0:
            continue
        a, b, c = (tri[act, i] + layer * nv2 for i in range(3))
        A, B, C = a + nv2, b + nv2, c + nv2
        tets.extend([np.column_stack([a, b, c, C]), np.column_stack([a, b, B, C]), np.column_stack([a, A, B, C])])
        labels.extend([lab[act]] * 3)
    if not tets:
        raise InputError("the design has no solid to mesh")
    t = np.vstack(tets)
    lab = np.concatenate(labels)
    used = np.unique(t)
    remap = np.full(len(zs) * nv2, -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    plane, v2 = np.divmod(used, nv2)
    p = np.vstack([pts2[v2, 0], pts2[v2, 1], zs[plane]])
    t = remap[t]
    # orient every tetrahedron positively (swap two vertices where the volume is negative)
    x = p[:, t]
    vol = np.einsum(
        "ij,ij->j", np.cross((x[:, :, 1] - x[:, :, 0]).T, (x[:, :, 2] - x[:, :, 0]).T).T, x[:, :, 3] - x[:, :, 0]
    )
    neg = vol < 0
    t[neg, 1], t[neg, 2] = t[neg, 2].copy(), t[neg, 1].copy()
    if np.any(np.abs(vol) <= 1e-30):
        raise ValueError("degenerate tetrahedra in the structured mesh")
    mesh = MeshTet1(np.ascontiguousarray(p), np.ascontiguousarray(t.T))
    if params.order == 2:
        mesh = _curved_p2(mesh, v2, xs)
    subdomains = {n: np.nonzero(lab == i)[0] for n, i in name_id.items() if np.any(lab == i)}
    missing = [n for n in names if n not in subdomains]
    if missing:
        raise InputError(
            f"solids without elements: {missing} (refine the mesh: element_length_m, disk_size_m)",
            field="element_length_m",
        )
    clamp = mesh.facets_satisfying(lambda xx: np.abs(xx[2]) < 1e-12 * max(solids.z_max, 1.0), boundaries_only=True)
    boundaries = {"clamp": np.asarray(clamp, dtype=np.int64)}
    mesh = mesh.with_subdomains(subdomains).with_boundaries(boundaries)
    return SolidMesh(
        mesh,
        subdomains,
        boundaries,
        params.order,
        {
            "route": "structured",
            "z_planes": int(len(zs)),
            "cross_section_triangles": int(len(tri)),
            "cross_section_points": int(nv2),
        },
        solids=solids.parts(),
    )


def _curved_p2(mesh1, vertex_2d: np.ndarray, xs: dict):
    """MeshTet2 of ``mesh1`` with the mid-edge nodes of circle edges on the true circles."""
    from dataclasses import replace

    from skfem import MeshTet2

    m2 = MeshTet2.from_mesh(mesh1)
    nv = mesh1.p.shape[1]
    e = m2.edges
    e2 = np.sort(vertex_2d[e], axis=0)  # 2D vertex ids of each 3D edge
    n2 = int(vertex_2d.max()) + 1
    key3 = e2[0].astype(np.int64) * n2 + e2[1]
    doflocs = m2.doflocs.copy()
    assert np.allclose(doflocs[:, nv : nv + e.shape[1]], 0.5 * (mesh1.p[:, e[0]] + mesh1.p[:, e[1]]))
    groups = [(c.x, c.y, c.radius, xs[f"edges_{k}"]) for k, c in enumerate(xs["circles"])]
    for k, R in enumerate(xs.get("outer_radii", [])):
        groups.append((0.0, 0.0, float(R), xs[f"outer_edges_{k}"]))
    moved = np.zeros(e.shape[1], dtype=bool)
    for cx, cy, r, edges in groups:
        ed = np.sort(edges, axis=1)
        k2 = ed[:, 0].astype(np.int64) * n2 + ed[:, 1]
        on = np.isin(key3, k2) & (e2[0] != e2[1])
        cols = nv + np.nonzero(on)[0]
        d = doflocs[:2, cols] - np.array([[cx], [cy]])
        doflocs[:2, cols] = np.array([[cx], [cy]]) + r * d / np.linalg.norm(d, axis=0)
        moved |= on
    return replace(m2, doflocs=doflocs)

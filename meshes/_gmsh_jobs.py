"""gmsh jobs, run only inside the child process of :mod:`meshes._gmsh` (``gmsh`` passed in).

Each job takes ``(gmsh, payload)`` with a JSON payload, writes its output file and
returns a JSON-able summary.  An empty mesh is an error, never a silent result.
"""

from __future__ import annotations

import math

import numpy as np

TOL = 1e-9


def _curve_of_circle(gmsh, x: float, y: float, r: float, z: float = 0.0) -> int:
    """The tag of the closed curve that is the circle (x, y, r) in the plane z."""
    eps = 1e-7 + 1e-6 * r
    found = gmsh.model.getEntitiesInBoundingBox(
        x - r - eps, y - r - eps, z - eps, x + r + eps, y + r + eps, z + eps, dim=1
    )
    for _, tag in found:
        xmin, ymin, _, xmax, ymax, _ = gmsh.model.getBoundingBox(1, tag)
        if (
            abs(xmin - (x - r)) < eps
            and abs(xmax - (x + r)) < eps
            and abs(ymin - (y - r)) < eps
            and abs(ymax - (y + r)) < eps
        ):
            return tag
    raise RuntimeError(f"circle ({x}, {y}, r={r}) not found after fragment")


def cross_section(gmsh, payload: dict) -> dict:
    """Triangulate the cross-section: concentric disk circles, wire and hole circles, centre point.

    payload: ``circles`` [[x, y, r, n_segments]], ``outer_radii`` [R], ``disk_size``,
    ``out`` (npz path).  Output arrays: ``points`` (n, 2), ``triangles`` (m, 3) and, per
    circle k, ``edges_k`` (e, 2) vertex pairs of the segments on that circle.
    """
    occ = gmsh.model.occ
    gmsh.model.add("cross_section")
    circles = payload["circles"]
    outer = sorted(payload["outer_radii"], reverse=True)
    tools = []
    for x, y, r, _ in circles:
        tools.append((2, occ.addDisk(x, y, 0.0, r, r)))
    for R in outer:
        tools.append((2, occ.addDisk(0.0, 0.0, 0.0, R, R)))
    centre = occ.addPoint(0.0, 0.0, 0.0)
    occ.fragment(tools[:1], tools[1:] + [(0, centre)])
    occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", float(payload["disk_size"]))
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    tags = []
    for x, y, r, n in circles:
        c = _curve_of_circle(gmsh, x, y, r)
        gmsh.model.mesh.setTransfiniteCurve(c, int(n) + 1)
        pts = gmsh.model.getBoundary([(1, c)], combined=False, oriented=False)
        gmsh.model.mesh.setSize(pts, 2 * math.pi * r / n)
        tags.append(c)
    outer_tags = []
    for R in outer:
        c = _curve_of_circle(gmsh, 0.0, 0.0, R)
        pts = gmsh.model.getBoundary([(1, c)], combined=False, oriented=False)
        gmsh.model.mesh.setSize(pts, min(float(payload["disk_size"]), 2 * math.pi * R / 8))
        outer_tags.append(c)
    # size field: fine at the small circles, growing linearly (slope 1) to disk_size
    h_min = min(2 * math.pi * r / n for _, _, r, n in circles)
    h_max = float(payload["disk_size"])
    dist = gmsh.model.mesh.field.add("Distance")
    gmsh.model.mesh.field.setNumbers(dist, "CurvesList", tags)
    gmsh.model.mesh.field.setNumber(dist, "Sampling", 100)
    thr = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(thr, "InField", dist)
    gmsh.model.mesh.field.setNumber(thr, "SizeMin", h_min)
    gmsh.model.mesh.field.setNumber(thr, "SizeMax", max(h_max, h_min))
    gmsh.model.mesh.field.setNumber(thr, "DistMin", 0.0)
    gmsh.model.mesh.field.setNumber(thr, "DistMax", max(h_max - h_min, 0.0) + 1e-12)
    gmsh.model.mesh.field.setAsBackgroundMesh(thr)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.model.mesh.generate(2)
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    if len(node_tags) == 0:
        raise RuntimeError("gmsh produced no nodes for the cross-section")
    coords = coords.reshape(-1, 3)
    index = np.full(int(node_tags.max()) + 1, -1, dtype=np.int64)
    index[node_tags.astype(np.int64)] = np.arange(len(node_tags))
    tris = []
    for _, s in gmsh.model.getEntities(2):
        et, _, en = gmsh.model.mesh.getElements(2, s)
        for t, nodes in zip(et, en):
            if t != 2:
                raise RuntimeError(f"unexpected 2D element type {t} in the cross-section")
            tris.append(index[nodes.astype(np.int64)].reshape(-1, 3))
    if not tris:
        raise RuntimeError("gmsh produced no triangles for the cross-section")
    out = {"points": coords[:, :2], "triangles": np.vstack(tris)}
    for k, c in enumerate(tags):
        et, _, en = gmsh.model.mesh.getElements(1, c)
        out[f"edges_{k}"] = index[en[0].astype(np.int64)].reshape(-1, 2)
        if len(out[f"edges_{k}"]) != int(circles[k][3]):
            raise RuntimeError(f"circle {k} has {len(out[f'edges_{k}'])} segments, asked for {circles[k][3]}")
    for k, c in enumerate(outer_tags):
        et, _, en = gmsh.model.mesh.getElements(1, c)
        out[f"outer_edges_{k}"] = index[en[0].astype(np.int64)].reshape(-1, 2)
    out["outer_radii"] = np.asarray(outer, dtype=float)
    np.savez(payload["out"], **out)
    return {"points": int(len(coords)), "triangles": int(len(out["triangles"]))}


def free(gmsh, payload: dict) -> dict:
    """Free tetrahedra of the robot's solids (OCC, fragmented, named physical groups).

    payload: ``core`` [r, length], ``disks`` [[name, z0, z1, R, [[x, y, r], ...holes]]],
    ``rods`` [[name, x, y, r, z0, z1]], ``wire_size``, ``disk_size``, ``order``,
    ``circumferential``, ``centres`` [[x, y, z]], ``out`` (.msh path).
    """
    occ = gmsh.model.occ
    gmsh.model.add("robot")
    r_core, length = payload["core"]
    core = occ.addCylinder(0, 0, 0, 0, 0, length, r_core)
    owners: dict[tuple[int, int], str] = {}
    pieces = [(3, core)]
    names = ["core"]
    for name, z0, z1, R, holes in payload["disks"]:
        d = occ.addCylinder(0, 0, z0, 0, 0, z1 - z0, R)
        cutters = [(3, occ.addCylinder(0, 0, z0, 0, 0, z1 - z0, r_core))]
        for x, y, r in holes:
            cutters.append((3, occ.addCylinder(x, y, z0, 0, 0, z1 - z0, r)))
        for _, x, y, r, _, _ in payload["rods"]:
            cutters.append((3, occ.addCylinder(x, y, z0, 0, 0, z1 - z0, r)))
        res, _ = occ.cut([(3, d)], cutters)
        if len(res) != 1:
            raise RuntimeError(f"cutting {name} gave {len(res)} volumes")
        pieces.append(res[0])
        names.append(name)
    for name, x, y, r, z0, z1 in payload["rods"]:
        pieces.append((3, occ.addCylinder(x, y, z0, 0, 0, z1 - z0, r)))
        names.append(name)
    if len(pieces) > 1:
        out, out_map = occ.fragment(pieces[:1], pieces[1:])
    else:
        out_map = [[pieces[0]]]
    occ.synchronize()
    for name, children in zip(names, out_map):
        for dt in children:
            if dt in owners and owners[dt] != name:
                raise RuntimeError(f"volume {dt} shared by {owners[dt]} and {name}: solids overlap")
            owners[dt] = name
    # embed the disk centres (sampling points) as mesh nodes
    for x, y, z in payload["centres"]:
        p = occ.addPoint(x, y, z)
        occ.synchronize()
        host = None
        for _, s in gmsh.model.getEntities(2):
            cp = gmsh.model.getClosestPoint(2, s, [x, y, z])[0]
            if np.linalg.norm(np.asarray(cp) - [x, y, z]) < 1e-9 and gmsh.model.getType(2, s) == "Plane":
                host = (2, s)
                break
        if host is None:
            for _, v in gmsh.model.getEntities(3):
                if gmsh.model.isInside(3, v, [x, y, z]):
                    host = (3, v)
                    break
        if host is not None:
            gmsh.model.mesh.embed(0, [p], host[0], host[1])
        else:
            occ.remove([(0, p)])
            occ.synchronize()
    by_name: dict[str, list[int]] = {}
    for dt, name in owners.items():
        by_name.setdefault(name, []).append(dt[1])
    for k, name in enumerate(names, start=1):
        if name not in by_name:
            raise RuntimeError(f"solid {name} vanished in the fragment")
        gmsh.model.addPhysicalGroup(3, sorted(by_name[name]), tag=k, name=name)
    eps = 1e-6  # OCC bounding boxes carry a tolerance of about 1e-7
    big = 10.0 * (length + 1.0)
    clamp = [s for _, s in gmsh.model.getEntitiesInBoundingBox(-big, -big, -eps, big, big, eps, dim=2)]
    if not clamp:
        raise RuntimeError("no surface at z = 0 for the clamp")
    gmsh.model.addPhysicalGroup(2, clamp, tag=len(names) + 1, name="clamp")
    # sizes: wire_size at the wires' lateral surfaces, growing (slope 1) to disk_size away
    # from them; gmsh's curvature sizing puts `circumferential` elements around circles
    wire_size = float(payload["wire_size"])
    disk_size = float(payload["disk_size"])
    disk_names = {d[0] for d in payload["disks"]}
    wire_faces = []
    for dt, name in owners.items():
        if name not in disk_names:
            for bd, bt in gmsh.model.getBoundary([dt], combined=False, oriented=False):
                if gmsh.model.getType(bd, bt) == "Cylinder":
                    wire_faces.append(bt)
    dist = gmsh.model.mesh.field.add("Distance")
    gmsh.model.mesh.field.setNumbers(dist, "SurfacesList", sorted(set(wire_faces)))
    thr = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(thr, "InField", dist)
    gmsh.model.mesh.field.setNumber(thr, "SizeMin", wire_size)
    gmsh.model.mesh.field.setNumber(thr, "SizeMax", max(disk_size, wire_size))
    gmsh.model.mesh.field.setNumber(thr, "DistMin", 0.0)
    gmsh.model.mesh.field.setNumber(thr, "DistMax", max(disk_size - wire_size, 0.0) + 1e-12)
    gmsh.model.mesh.field.setAsBackgroundMesh(thr)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", int(payload["circumferential"]))
    gmsh.option.setNumber("Mesh.MeshSizeMax", max(disk_size, wire_size))
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)
    gmsh.option.setNumber("Mesh.ElementOrder", 1)
    gmsh.model.mesh.generate(3)
    et, etags, _ = gmsh.model.mesh.getElements(3)
    n_el = int(sum(len(t) for t in etags))
    if n_el == 0:
        raise RuntimeError("gmsh produced no tetrahedra")
    curved = False
    n_folded = 0
    if int(payload["order"]) == 2:
        # curved quadratic elements (mid-edge nodes on the true geometry).  gmsh's high-order
        # optimiser can abort the whole process, so it is not used: folded elements are
        # counted here and straightened locally by meshes.io.read_msh.
        gmsh.option.setNumber("Mesh.SecondOrderLinear", 0)
        gmsh.model.mesh.setOrder(2)
        _, tags3, _ = gmsh.model.mesh.getElements(3)
        q = gmsh.model.mesh.getElementQualities(np.concatenate(tags3).astype(np.uint64), "minSJ")
        n_folded = int(np.sum(np.asarray(q) <= 0))
        curved = True
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.SaveAll", 0)
    gmsh.write(payload["out"])
    n_nodes = len(gmsh.model.mesh.getNodes()[0])
    return {"elements": n_el, "nodes": int(n_nodes), "curved": curved, "folded_curved_elements": n_folded}

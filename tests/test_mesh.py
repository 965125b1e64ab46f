"""Meshes of the robot: named groups, curved P2 geometry, quadratic-mesh loading, cache, gmsh errors."""

from __future__ import annotations

import math
import os
from pathlib import Path

import meshio
import numpy as np
import pytest

from meshes import MeshingError
from meshes._gmsh import run_gmsh_job
from meshes.cache import cache_key, get_mesh
from meshes.geometry import robot_solids
from meshes.io import export_vtu, read_msh, write_msh
from meshes.params import MeshParams
from meshes.structured import build_structured
from vp_model.design import bare_wire, disk_rigid_bodies, prototype
from vp_model.results import InputError

COARSE = dict(circumferential=8, element_length_m=8e-3, disk_size_m=8e-3)


def _volumes(sm, idx):
    from skfem import Basis, ElementTetP1, Functional

    b = Basis(sm.mesh, ElementTetP1(), elements=idx)
    return Functional(lambda w: 1.0 + 0 * w.x[0]).assemble(b)


def _second_moment(sm, idx):
    """int x^2 dV over the elements ``idx`` (= I L for a straight wire)."""
    from skfem import Basis, ElementTetP1, Functional

    b = Basis(sm.mesh, ElementTetP1(), elements=idx)
    return Functional(lambda w: w.x[0] ** 2).assemble(b)


# --- parameters ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"order": 3}, "order"),
        ({"circumferential": 0}, "circumferential"),
        ({"rods": "sliding"}, "rods"),
        ({"rods": "nonsense"}, "rods"),
        ({"element_length_m": 0.0}, "element_length_m"),
        ({"disk_size_m": -1.0}, "disk_size_m"),
        ({"disk_layers": 0}, "disk_layers"),
        ({"route": "magic"}, "route"),
    ],
)
def test_bad_mesh_params_name_the_field(kw, field):
    """The library names its own field (MeshParams.<field>), never a command-line flag."""
    with pytest.raises(InputError, match=rf"MeshParams\.{field}") as exc:
        MeshParams(**kw)
    assert exc.value.field == field
    assert "--" not in str(exc.value)
    assert isinstance(exc.value, ValueError)


# --- structured route -------------------------------------------------------------------------


@pytest.mark.parametrize("rods", ["smeared", "bonded"])
def test_structured_prototype_has_every_named_solid_and_the_clamp(rods):
    d = prototype()
    sm = build_structured(d, MeshParams(rods=rods, **COARSE))
    expected = {"core"} | {f"disk_{k}" for k in range(1, 9)}
    if rods == "bonded":
        expected |= {"rod_" + r.name.replace("-", "_") for r in d.rods}
    assert set(sm.subdomains) == expected
    # every element belongs to exactly one group
    counts = np.zeros(sm.n_elements, int)
    for idx in sm.subdomains.values():
        counts[idx] += 1
    assert np.all(counts == 1)
    # the clamp: boundary facets at z = 0 covering the wires' base faces
    clamp = sm.boundaries["clamp"]
    zf = sm.mesh.p[2, sm.mesh.facets[:, clamp]]
    assert np.all(np.abs(zf) < 1e-12)
    n_wires = 1 + (len(d.rods) if rods == "bonded" else 0)
    assert len(clamp) >= n_wires * 8  # at least the fan of each wire's section
    # disk volumes equal the geometry (bore and routing holes removed), curved P2 geometry
    mass, _ = disk_rigid_bodies(d)
    rho = d.segments[0].disk.material.density_kg_m3
    for k in (1, 5, 8):
        vol = _volumes(sm, sm.subdomains[f"disk_{k}"])
        if rods == "smeared":  # bonded: the rods fill their holes instead
            assert vol == pytest.approx(mass[k - 1] / rho, rel=2e-3)


@pytest.mark.parametrize("rods", ["smeared", "bonded"])
def test_the_mesh_carries_each_solids_kind_bounds_and_material(rods):
    """MeshSolid records come with the mesh: no name parsing, no trip back to the design."""
    d = prototype()
    sm = build_structured(d, MeshParams(rods=rods, **COARSE))
    assert set(sm.solids) == set(sm.subdomains)
    core = sm.solids["core"]
    assert core.kind == "core" and core.z0 == 0.0 and core.z1 == d.length_m
    assert len(core.materials) == d.n_segments and len(core.bounds_m) == d.n_segments + 1
    assert core.materials == tuple(seg.core.material for seg in d.segments)
    s = d.disk_arc_lengths_m
    assert core.bounds_m[-1] == pytest.approx(s[-1])
    for k in range(1, d.n_disks + 1):
        disk = sm.solids[f"disk_{k}"]
        seg = d.segments[d.disk_segment[k - 1]]
        assert disk.kind == "disk" and disk.disk == k and disk.segment == d.disk_segment[k - 1]
        assert disk.material == seg.disk.material
        assert 0.5 * (disk.z0 + disk.z1) == pytest.approx(s[k - 1])
    rods_ = [p for p in sm.solids.values() if p.kind == "rod"]
    assert len(rods_) == (len(d.rods) if rods == "bonded" else 0)
    for part in rods_:
        r = d.rod(part.rod)
        assert part.material == r.wire.material and part.z0 == 0.0
        assert part.segment == d.disk_segment[r.termination_disk - 1]
    # a cached mesh (read back from its file) carries the same records
    cached = get_mesh(d, MeshParams(rods=rods, **COARSE), use_cache=False)
    assert cached.solids == sm.solids


def test_quadratic_nodes_lie_on_the_true_circle():
    """A straight-sided 8-gon loses 10 % of the area and ~19 % of I (P1: the polygon's exactly); the
    curved P2 mesh neither."""
    d = bare_wire(length_m=0.02)
    r = d.segments[0].core.diameter_m / 2
    L = d.length_m
    p2 = build_structured(d, MeshParams(order=2, circumferential=8, element_length_m=5e-3))
    p1 = build_structured(d, MeshParams(order=1, circumferential=8, element_length_m=5e-3))
    I_true = math.pi * r**4 / 4
    # curved P2 geometry integrates x^2 with the quadratic map; P1 sees the polygon
    from skfem import Basis, ElementTetP2, Functional

    b2 = Basis(p2.mesh, ElementTetP2())
    vol2 = Functional(lambda w: 1.0 + 0 * w.x[0]).assemble(b2)
    I2 = Functional(lambda w: w.x[0] ** 2).assemble(b2) / L
    vol1 = _volumes(p1, np.arange(p1.n_elements))
    I1 = _second_moment(p1, np.arange(p1.n_elements)) / L
    assert vol2 == pytest.approx(math.pi * r**2 * L, rel=2e-3)  # measured -7.8e-4
    assert I2 == pytest.approx(I_true, rel=5e-3)  # measured -1.6e-3
    # P1 integrates the inscribed 8-gon exactly: area n r^2 sin(a) / 2, I = n r^4 sin(a) (2 + cos a) / 24
    a = 2 * math.pi / 8
    assert vol1 == pytest.approx(8 * r**2 * math.sin(a) / 2 * L, rel=1e-12)  # 0.900 of the circle's
    assert I1 == pytest.approx(8 * r**4 * math.sin(a) * (2 + math.cos(a)) / 24, rel=1e-12)  # 0.812 of it
    # radial distance of every boundary node (vertices and edge nodes) is r
    nodes = p2.mesh.doflocs
    rad = np.hypot(nodes[0], nodes[1])
    on = rad > 0.9 * r
    assert np.allclose(rad[on], r, rtol=1e-12)


# --- loading quadratic gmsh meshes --------------------------------------------------------------


def test_roundtrip_of_a_quadratic_structured_mesh_keeps_groups_and_clamp(tmp_path):
    sm = build_structured(prototype(), MeshParams(rods="bonded", **COARSE))
    path = write_msh(sm, tmp_path / "robot.msh")
    back = read_msh(path)
    assert back.order == 2
    assert {k: len(v) for k, v in back.subdomains.items()} == {k: len(v) for k, v in sm.subdomains.items()}
    assert len(back.boundaries["clamp"]) == len(sm.boundaries["clamp"])
    assert np.all(np.abs(back.mesh.p[2, back.mesh.facets[:, back.boundaries["clamp"]]]) < 1e-12)
    # the curved nodes survive the file
    assert np.allclose(np.sort(np.hypot(*back.mesh.doflocs[:2]))[-50:], np.sort(np.hypot(*sm.mesh.doflocs[:2]))[-50:])
    # the geometric clamp (all boundary facets at z = 0) equals the tagged one
    geo = back.mesh.facets_satisfying(lambda x: np.abs(x[2]) < 1e-12, boundaries_only=True)
    assert set(geo.tolist()) == set(back.boundaries["clamp"].tolist())


def _short_prototype():
    """Both segments of the prototype with one disk each: core, two disks, six rods (three ending
    at each disk), a quarter of the length."""
    import dataclasses

    from vp_model.design import RobotDesign

    return RobotDesign(
        segments=tuple(dataclasses.replace(seg, n_disks=1) for seg in prototype().segments),
        name="prototype, one disk per segment",
    )


@pytest.mark.parametrize(
    "make_design",
    [pytest.param(prototype, id="prototype", marks=pytest.mark.slow), pytest.param(_short_prototype, id="1+1 disks")],
)
def test_loading_a_quadratic_gmsh_mesh_keeps_every_subdomain_and_the_clamp(tmp_path, make_design):
    """A real gmsh (OCC, fragment) second-order mesh: skfem's reader would drop the triangle6 clamp.
    Default run on the two-segment prototype with one disk per segment (every kind of solid and both
    rod terminations, a quarter of the gmsh work); the full prototype is the slow case."""
    d = make_design()
    params = MeshParams(route="free", rods="bonded", circumferential=4, element_length_m=3e-3, disk_size_m=8e-3)
    sm = get_mesh(d, params, cache_dir_override=tmp_path)
    raw = meshio.read(sm.info["path"])
    assert "tetra10" in raw.cells_dict and "triangle6" in raw.cells_dict
    disks = {f"disk_{k}" for k in range(1, d.n_disks + 1)}
    expected = {"core"} | disks | {"rod_" + r.name.replace("-", "_") for r in d.rods}
    assert set(sm.subdomains) == expected
    assert sm.order == 2
    clamp = sm.boundaries["clamp"]
    assert len(clamp) > 0
    assert np.all(np.abs(sm.mesh.p[2, sm.mesh.facets[:, clamp]]) < 1e-9)
    geo = sm.mesh.facets_satisfying(lambda x: np.abs(x[2]) < 1e-9, boundaries_only=True)
    assert set(geo.tolist()) == set(clamp.tolist())
    # seven wires end on the clamp: core + six rods, each of area pi r^2 (curved triangles)
    solids = robot_solids(d, "bonded")
    assert len(solids.rods) == 6
    # the disk centres are mesh nodes (embedded points), so sampling is exact
    nodes = sm.mesh.doflocs
    for c in solids.disk_centres_m:
        assert np.min(np.linalg.norm(nodes - c[:, None], axis=0)) < 1e-9


# --- cache ----------------------------------------------------------------------------------


def test_cache_hits_keys_and_atomic_files(tmp_path, monkeypatch):
    d = bare_wire(length_m=0.05)
    p = MeshParams(circumferential=8, element_length_m=5e-3)
    a = get_mesh(d, p, cache_dir_override=tmp_path)
    b = get_mesh(d, p, cache_dir_override=tmp_path)
    assert a.info["cached"] is False and b.info["cached"] is True
    assert a.info["path"] == b.info["path"]
    assert np.array_equal(a.mesh.t, b.mesh.t)
    assert cache_key(d, p) != cache_key(d, p.replace(circumferential=12))
    assert cache_key(d, p) != cache_key(bare_wire(length_m=0.06), p)
    files = sorted(x.name for x in (tmp_path / "meshes").iterdir())
    key = cache_key(d, p)
    assert files == [f"{key}.msh", f"{key}.msh.sha256"]  # the mesh and its checksum; no temporary left behind
    monkeypatch.setenv("VPFEA_CACHE", str(tmp_path / "env"))
    c = get_mesh(d, p)
    assert c.info["path"].startswith(str(tmp_path / "env"))


def test_meshes_are_keyed_by_geometry_and_remembered_in_the_process(tmp_path, monkeypatch):
    """A change of materials (E, rho, nu) keeps the mesh: one key, one file, read once per
    process; each design still gets its own materials in ``solids``; a change of geometry or of
    the file on disk reads again."""
    from dataclasses import replace

    from meshes import cache as mc

    d = bare_wire(length_m=0.05)
    seg = d.segments[0]
    stiff = replace(
        d, segments=(replace(seg, core=replace(seg.core, material=replace(seg.core.material, youngs_modulus_pa=3e11))),)
    )
    p = MeshParams(circumferential=8, element_length_m=5e-3)
    assert cache_key(d, p) == cache_key(stiff, p) != cache_key(bare_wire(length_m=0.06), p)
    assert d.fingerprint() != stiff.fingerprint()  # the design caches still tell them apart
    monkeypatch.setattr(mc, "_MEMO", {})
    reads = []
    real = mc.read_msh
    monkeypatch.setattr(mc, "read_msh", lambda path: reads.append(path) or real(path))
    a = get_mesh(d, p, cache_dir_override=tmp_path)
    b = get_mesh(stiff, p, cache_dir_override=tmp_path)
    assert len(reads) == 1 and b.info["memo"] and b.info["path"] == a.info["path"]
    assert b.mesh is a.mesh and b.info is not a.info
    assert a.solids["core"].material.youngs_modulus_pa == seg.core.material.youngs_modulus_pa
    assert b.solids["core"].material.youngs_modulus_pa == 3e11
    path = Path(a.info["path"])
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))  # the file changed
    c = get_mesh(d, p, cache_dir_override=tmp_path)
    assert len(reads) == 2 and "memo" not in c.info


# --- gmsh failures ----------------------------------------------------------------------------


def test_gmsh_errors_surface_as_exceptions():
    with pytest.raises(MeshingError, match="radius"):
        run_gmsh_job(
            "cross_section",
            {"circles": [[0, 0, -1.0, 8]], "outer_radii": [], "disk_size": 1.0, "out": "/nonexistent/x.npz"},
        )
    with pytest.raises(MeshingError, match="unknown gmsh job"):
        run_gmsh_job("no_such_job", {})


def test_gmsh_time_limit_is_enforced():
    d = prototype()
    s = robot_solids(d, "smeared")
    payload = {
        "core": [s.core.radius, s.core_length_m],
        "disks": [],
        "rods": [],
        "wire_size": 1e-5,
        "disk_size": 1e-5,
        "order": 1,
        "circumferential": 64,
        "centres": [],
        "out": "/tmp/never.msh",
    }
    # 1 s: a trivial job's child takes about 0.7 s from start to reply, so this one is killed while
    # meshing (it would mesh for hours); the parent's limit is the same at any value
    with pytest.raises(MeshingError, match="time limit of 1 s"):
        run_gmsh_job("free", payload, timeout_s=1.0)


# --- export ---------------------------------------------------------------------------------


def test_export_vtu_roundtrip(tmp_path):
    sm = build_structured(bare_wire(length_m=0.05), MeshParams(element_length_m=5e-3))
    u = np.random.default_rng(0).standard_normal((sm.n_nodes, 3))
    path = export_vtu(tmp_path / "u.vtu", sm, point_data={"u": u}, cell_data={"E": np.ones(sm.n_elements)})
    back = meshio.read(path)
    assert back.points.shape[0] == sm.n_nodes
    assert np.allclose(back.point_data["u"], u)
    assert "tetra10" in back.cells_dict
    with pytest.raises(InputError, match="export") as exc:
        export_vtu(tmp_path / "u.txt", sm)
    assert exc.value.field == "export"


def test_gmsh_worker_does_not_import_from_the_working_directory(tmp_path, monkeypatch):
    """A planted gmsh.py (and numpy.py, json.py) in the working directory must not run: the
    worker is isolated and its path has no working directory."""
    marker = tmp_path / "planted-code-ran"
    for name in ("gmsh", "numpy", "json", "runpy"):
        (tmp_path / f"{name}.py").write_text(f"open({str(marker)!r}, 'a').write({name!r})\\nraise SystemExit(3)\\n")
    monkeypatch.chdir(tmp_path)
    out = run_gmsh_job(
        "cross_section",
        {"circles": [[0.0, 0.0, 1e-3, 8]], "outer_radii": [3e-3], "disk_size": 1e-3, "out": str(tmp_path / "cs.npz")},
    )
    assert not marker.exists(), marker.read_text()
    assert (tmp_path / "cs.npz").exists() and out is not None


def test_damaged_or_unusable_mesh_cache_is_named_and_recomputed(tmp_path):
    """A cached mesh overwritten with random bytes, or a truncated one, is named in a warning and
    rebuilt to the same mesh; a cache folder that cannot be created falls back to no cache."""
    from meshes.cache import MeshCacheWarning

    d = bare_wire(length_m=0.06, stations=2)
    p = MeshParams(circumferential=6, element_length_m=0.01, order=1)
    a = get_mesh(d, p, cache_dir_override=tmp_path)
    path = Path(a.info["path"])
    for damage in (bytes(range(256)) * 4, path.read_bytes()[: path.stat().st_size // 2]):
        path.write_bytes(damage)
        with pytest.warns(MeshCacheWarning, match=str(path.name)):
            b = get_mesh(d, p, cache_dir_override=tmp_path)
        assert b.info["cached"] is False and np.array_equal(a.mesh.t, b.mesh.t)
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.warns(MeshCacheWarning, match="not usable"):
        c = get_mesh(d, p, cache_dir_override=blocker)
    assert c.info["cached"] is False and c.info["path"] is None and np.array_equal(a.mesh.t, c.mesh.t)

"""The VP model's contract: options, result fields, one contact kernel, one spectrum, no import circle."""

from __future__ import annotations

import ast
import dataclasses
import pathlib

import numpy as np
import pytest

import vp_model
from vp_model import (
    Friction,
    LoadCase,
    Lumping,
    VPDynamics,
    VPOptions,
    cached_model,
    fft_peak,
    prototype,
    simulate,
    solve_modes,
    solve_static,
    vp_modes,
)
from vp_model.contact import affine_contact_map, friction_fixed_point, ls_operator
from vp_model.dynamics.simulation import INTEGRATORS, METHODS

from validation.cases import PAPER_MU_ESTIMATE

DESIGN = prototype()
ROD11 = LoadCase(tensions_n={"1-1": 10.0})


def test_options_and_keyword_styles_give_the_same_answer():
    fr = Friction(mu=PAPER_MU_ESTIMATE)
    a = solve_static(DESIGN, ROD11, contact="paper", friction=fr, subsegments=2, lumping=Lumping(wire="tributary"))
    opts = VPOptions(contact="paper", friction=fr, subsegments=2, lumping=Lumping(wire="tributary"))
    b = solve_static(DESIGN, ROD11, opts)
    c = solve_static(
        DESIGN, ROD11, VPOptions(contact="paper", subsegments=2, lumping=Lumping(wire="tributary")), friction=fr
    )
    assert np.array_equal(a.disk_positions_m, b.disk_positions_m)
    assert np.array_equal(a.disk_positions_m, c.disk_positions_m)
    m1 = vp_modes(DESIGN, LoadCase(), 4, contact="paper", planar=True)
    m2 = solve_modes(DESIGN, LoadCase(), 4, VPOptions(contact="paper", planar=True))
    assert np.array_equal(m1.frequencies_hz, m2.frequencies_hz)
    # modes: planar None reads as both bending planes (3 S with the twist, the default; 2 S without)
    assert solve_modes(DESIGN, None, 2, contact="paper").dofs == 24
    assert solve_modes(DESIGN, None, 2, contact="paper", torsion=False).dofs == 16
    with pytest.raises(TypeError, match="VPOptions fields"):
        solve_static(DESIGN, ROD11, contact="paper", frcition=fr)
    with pytest.raises(ValueError, match="contact_method"):
        VPOptions(contact="paper", contact_method="lsq")
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.tol = 1.0


def test_simulate_takes_options_and_keywords_alike():
    kw = dict(t_end_s=0.01, method="newmark", start="equilibrium", energy=False)
    fr = Friction(mu=PAPER_MU_ESTIMATE)
    a = simulate(DESIGN, ROD11, contact="paper", friction=fr, **kw)
    b = simulate(DESIGN, ROD11, options=VPOptions(contact="paper", friction=fr), **kw)
    assert np.array_equal(a.q, b.q)
    assert METHODS == tuple(INTEGRATORS) and "newmark" in METHODS and INTEGRATORS["newmark"].implicit


def test_static_result_fields_curvatures_and_contact_forces():
    fr = Friction(mu=PAPER_MU_ESTIMATE)
    r = solve_static(DESIGN, ROD11, contact="paper", friction=fr)
    assert r.curvatures_per_m.shape == (8, 2)
    cf = r.contact_forces_n
    assert set(cf) == set(DESIGN.rod_names)
    assert cf["1-1"].shape == (4, 3) and cf["2-2"].shape == (8, 3) and not np.any(cf["2-2"])
    info = r.details["contact_forces"]["1-1"]
    f = cf["1-1"]
    # contacts: force of the disk on the rod, normal magnitude plus friction along the rod
    kin = cached_model(DESIGN).kinematics(r.curvatures_per_m)
    z = kin.R[:3, :, 2]
    fric = np.einsum("ci,ci->c", f[:3], z)
    assert np.allclose(fric, info["friction_forces_n"], rtol=1e-12, atol=1e-12)
    normal = f[:3] - fric[:, None] * z
    assert np.allclose(np.linalg.norm(normal, axis=1), np.abs(info["contact_forces_n"]), rtol=1e-12)
    # end disk: its reaction T_end z_n pulls the rod towards the tip
    assert np.allclose(f[3], info["T_end_n"] * kin.R[3, :, 2], rtol=1e-12)
    # the rod's force balance with the base pull -T z0, up to the (regularised) least-squares residual
    imbalance = np.linalg.norm(f.sum(0) - 10.0 * np.array([0, 0, 1.0]))
    assert 0 < imbalance <= info["equilibrium_residual"] * (1 + 1e-9) + 1e-12
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.curvatures_per_m = None


def test_one_lane_operator_equals_the_kernel():
    """The LAPACK one-lane assembly in dynamics_planar is the kernel's ls_operator."""
    model = cached_model(DESIGN, 1, Lumping())
    sysd = VPDynamics(model, ROD11.tension_vector(DESIGN), ROD11.gravity_vector_m_s2, Friction(mu=0.3), planar=True)
    rod = sysd.pd._rod(DESIGN.rod_names.index("1-1"))
    rng = np.random.default_rng(4)
    for reg in (1e-3, 1e-12):
        th = rng.normal(size=rod.nc)  # columns [cos, -sin, la]: unit in-plane normals
        c, s, la = np.cos(th), np.sin(th), 0.02 * rng.normal(size=rod.nc)
        X1 = sysd.pd._operator_1(rod, c, s, la, reg)
        X = ls_operator(np.stack([c, -s, la]), reg)
        assert np.max(np.abs(X1 - X)) < 1e-12 * np.max(np.abs(X))


def test_friction_fixed_point_is_the_iteration_it_replaces():
    """f <- f_T + H (mu sigma |f|) equals re-solving the rod least squares with the friction rhs."""
    rng = np.random.default_rng(8)
    A = rng.normal(size=(3, 4))
    c_n, c_c, b_T0, T = rng.normal(size=3), rng.normal(size=(4, 3)), np.array([0.0, 5.0, 0.0]), 5.0
    X = ls_operator(A, 1e-3)
    fT, H = affine_contact_map(X, c_n, c_c, b_T0, T)
    musig = 0.2 * np.sign(rng.normal(size=4))
    fr = Friction(mu=0.2, iterations=7)
    hist = []
    f, ffr, it, ok = friction_fixed_point(fT, lambda x: fT + H @ x, musig, fr, hist)
    # the explicit loop of Sec. 6.2: b(T_end, f_fr), f = -X b
    g = -X @ (b_T0 - T * c_n)
    for _ in range(6):
        ff = musig * np.abs(g)
        g = -X @ (b_T0 - (T - ff.sum()) * c_n - c_c.T @ ff)
    assert it == 7 and ok and len(hist) == 7
    assert np.allclose(f, g, rtol=1e-13, atol=1e-13) and np.allclose(ffr, musig * np.abs(hist[-2]))
    # tolerance mode converges to the fixed point f = fT + H mu sigma |f|
    f2, ffr2, it2, ok2 = friction_fixed_point(fT, lambda x: fT + H @ x, musig, Friction(mu=0.2, tol=1e-14))
    assert ok2 and np.allclose(f2, fT + H @ (musig * np.abs(f2)), rtol=1e-12, atol=1e-12)


def test_fft_peak_endpoint_rules():
    """'closed' drops the closing sample (the VP rule), 'open' keeps all (validation.metrics' rule)."""
    from validation import metrics

    dt = 1e-3
    t = np.arange(0, 2.56 + dt / 2, dt)
    y = 0.3 * np.cos(2 * np.pi * 8.8357 * t) + 0.05 * np.sin(2 * np.pi * 30.1 * t) + 1.0
    closed = fft_peak(t, y)
    assert closed.n_samples == 2560 and closed.bin_hz == pytest.approx(1 / 2.56)
    op = fft_peak(t, y, endpoint="open")
    assert op.n_samples == 2561
    for kw in ({}, {"f_min_hz": 20.0}, {"detrend": False}):
        f, df = metrics.fft_peak(t, y, **kw)
        pk = fft_peak(t, y, endpoint="open", **kw)
        assert (pk.frequency_hz, pk.bin_hz) == (f, df)
    with pytest.raises(ValueError, match="endpoint"):
        fft_peak(t, y, endpoint="half")


def _type_checking_nodes(tree) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` (annotations only, not imported at run time)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def _imports(path: pathlib.Path, module: str, is_pkg: bool, package: str = "vp_model") -> set[str]:
    """vp_model modules (dotted, e.g. ``dynamics.system``) imported anywhere in a module
    (function-local imports included, ``if TYPE_CHECKING:`` blocks excluded)."""
    tree = ast.parse(path.read_text())
    skip = _type_checking_nodes(tree)
    here = module.split(".") if is_pkg else module.split(".")[:-1]
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        names = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names = [mod] + [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for n in names:
            if n.startswith(package + "."):
                out.add(n[len(package) + 1 :])
    return out


def import_graph() -> dict[str, set[str]]:
    """Every module of vp_model (subpackages included) -> the vp_model modules it imports."""
    root = pathlib.Path(vp_model.__file__).parent
    mods = {}
    for p in root.rglob("*.py"):
        rel = p.relative_to(root).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        if parts:
            mods[".".join(parts)] = p
    graph = {}
    for m, p in mods.items():
        deps = _imports(p, "vp_model." + m, p.name == "__init__.py")
        # "from .kernels import jit" names the package and the module: keep the modules that exist
        graph[m] = {d for d in deps if d in mods and d != m and not m.startswith(d + ".")}
    return graph


def test_no_import_circle_in_vp_model():
    graph = import_graph()
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for d in graph[m]:
            if state.get(d) == 1:
                raise AssertionError("import circle: " + " -> ".join(path + [m, d]))
            if d not in state:
                visit(d, path + [m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])


def test_no_module_over_450_lines():
    """The renovation's rule: small modules named for what they do (docs/ARCHITECTURE.md)."""
    root = pathlib.Path(vp_model.__file__).parent.parent
    long = {}
    for pkg in ("vp_model", "fea_reference", "meshes", "validation"):
        for p in (root / pkg).rglob("*.py"):
            n = p.read_text().count("\n")
            if n > 450:
                long[str(p.relative_to(root))] = n
    assert not long, f"modules over 450 lines: {long}"

"""3D elasticity model: closed forms, locking, convergence order, tip mass, rods, solvers.

The wire is the prototype's real core (d = 1.04 mm, L = 240 mm, L/d = 231): slender
enough that Euler-Bernoulli is the right limit (Timoshenko's shear correction of f2 is
about (beta_2 r_g / L)^2 (1 + E/(kappa G)) / 2 ~ 1e-5 here), so no stubby-wire 3D effects
contaminate the 1 % checks, and still cheap with the structured mesh (36 k dofs).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fea_reference.solid import SolidOptions, elasticity_matrices, solve_modes, solve_static
from meshes.params import MeshParams
from meshes.structured import build_structured
from vp_model.design import (
    STEEL_A228,
    Disk,
    Material,
    RobotDesign,
    Segment,
    Wire,
    bare_wire,
    disk_rigid_bodies,
    prototype,
)
from vp_model.design_io import load_design, save_design
from vp_model.loadcase import LoadCase
from vp_model.results import InputError

BETA_L = (1.8751040687, 4.6940911330)


def _uncached(mesh: MeshParams) -> SolidOptions:
    return SolidOptions(mesh=mesh, use_cache=False)


def _eb(design, beta_l):
    w = design.segments[0].core
    L = design.length_m
    return beta_l**2 / (2 * math.pi) * math.sqrt(w.bending_stiffness_n_m2 / (w.line_density_kg_m * L**4))


@pytest.fixture(scope="module")
def toml_wire(tmp_path_factory):
    path = tmp_path_factory.mktemp("robot") / "wire.toml"
    save_design(bare_wire(), path)
    d = load_design(path)
    assert not d.has_disks and d.n_segments == 1 and d.segments[0].n_rods == 0
    return d


def test_element_matrices_match_skfem_vector_assembly():
    from skfem import Basis, BilinearForm, ElementTetP2, ElementVector, MeshTet2, asm
    from skfem.helpers import ddot, dot, sym_grad, trace

    m = MeshTet2.init_ball(1)
    rng = np.random.default_rng(1)
    ne = m.t.shape[1]
    lam, mu, rho = (rng.uniform(1, 3, ne) for _ in range(3))
    K, M = elasticity_matrices(m, 2, lam, mu, rho, chunk=5)
    vb = Basis(m, ElementVector(ElementTetP2()))
    nq = vb.X.shape[-1]

    @BilinearForm
    def a(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return 2 * w.mu * ddot(eu, ev) + w.lam * trace(eu) * trace(ev)

    @BilinearForm
    def mm(u, v, w):
        return w.rho * dot(u, v)

    rep = lambda x: np.repeat(x[:, None], nq, axis=1)  # noqa: E731
    nodes = np.hstack([vb.nodal_dofs, vb.edge_dofs])
    perm = np.zeros(vb.N, int)
    for c in range(3):
        perm[3 * np.arange(nodes.shape[1]) + c] = nodes[c]
    K2 = asm(a, vb, lam=rep(lam), mu=rep(mu))[perm][:, perm]
    M2 = asm(mm, vb, rho=rep(rho))[perm][:, perm]
    assert abs(K - K2).max() < 1e-12 * abs(K2).max()
    assert abs(M - M2).max() < 1e-12 * abs(M2).max()


#: The 1 mm mesh of the wire: four modes and the gravity sag within 1 % of Euler-Bernoulli need it
#: (measured +3.4e-3 on f1..f4 and -6.8e-3 on the sag; at 2 mm f2 is already +1.1 % off).
WIRE_1MM = MeshParams(order=2, circumferential=8, element_length_m=1e-3)


@pytest.fixture(scope="module")
def wire_1mm(toml_wire):
    """Modes (4) and gravity sag of the wire on :data:`WIRE_1MM`, one mesh and one assembly, shared by
    the Euler-Bernoulli and convergence tests (reuse_assembly changes nothing: tested below)."""
    import fea_reference.solid_assembly as S

    sm = build_structured(toml_wire, WIRE_1MM)
    with S.reuse_assembly():
        modes = solve_modes(toml_wire, None, 4, _uncached(WIRE_1MM), sm=sm)
        static = solve_static(toml_wire, LoadCase(), _uncached(WIRE_1MM), sm=sm)
    return modes, static


def test_bare_wire_p2_matches_euler_bernoulli(toml_wire, wire_1mm):
    modes, static = wire_1mm
    f = modes.frequencies_hz
    # two degenerate pairs: first and second bending mode in x and y
    assert modes.labels == ("bending-x", "bending-y", "bending-x", "bending-y")
    for k, bl in ((0, BETA_L[0]), (1, BETA_L[0]), (2, BETA_L[1]), (3, BETA_L[1])):
        assert f[k] == pytest.approx(_eb(toml_wire, bl), rel=1e-2)
    w = toml_wire.segments[0].core
    L = toml_wire.length_m
    q = w.line_density_kg_m * 9.81
    assert static.details["tip_sag_m"] == pytest.approx(q * L**4 / (8 * w.bending_stiffness_n_m2), rel=1e-2)
    assert static.tip_position_m[0] < 0  # gravity along -x
    for r in (modes, static):
        assert r.dofs > 0 and r.details["peak_memory_mb"] > 0 and r.details["elements"] > 0


def test_p1_locks_p2_does_not_on_the_same_coarse_mesh(toml_wire):
    f_ref = _eb(toml_wire, BETA_L[0])
    err = {}
    for order in (1, 2):
        p = MeshParams(order=order, circumferential=8, element_length_m=4e-3, disk_layers=2)
        err[order] = abs(solve_modes(toml_wire, None, 1, _uncached(p)).frequencies_hz[0] / f_ref - 1)
    # "several times": P1 tetrahedra lock in bending (and see the polygon), P2 do not
    assert err[1] > 10 * err[2]
    assert err[1] > 0.5  # P1 more than 50 % too stiff here


def test_f1_converges_with_the_fitted_order_and_extrapolates_to_euler_bernoulli(toml_wire, wire_1mm):
    hs = np.array([4e-3, 2e-3, 1e-3])
    # the 1 mm f1 is the shared 4-mode solve's (eigsh gives the 1-mode solve's f1 to the last bit: measured)
    assert WIRE_1MM == MeshParams(circumferential=8, element_length_m=hs[2])
    f = np.array(
        [
            solve_modes(
                toml_wire, None, 1, _uncached(MeshParams(circumferential=8, element_length_m=h))
            ).frequencies_hz[0]
            for h in hs[:2]
        ]
        + [wire_1mm[0].frequencies_hz[0]]
    )
    order = math.log((f[0] - f[1]) / (f[1] - f[2])) / math.log(2.0)
    f_rich = f[2] - (f[1] - f[2]) / (2**order - 1)
    fit = np.polyfit(np.log(hs[:2]), np.log(f[:2] - f_rich), 1)[0]
    print(
        f"f1 = {f} Hz, fitted order {order:.3f} (log-log slope {fit:.3f}), "
        f"Richardson f1 = {f_rich:.5f} Hz, Euler-Bernoulli {_eb(toml_wire, BETA_L[0]):.5f} Hz"
    )
    # P2 tetrahedra of split prisms: a linearly varying moment needs u_z ~ x z^2, which P2
    # lacks; the parasitic energy scales with (h / d)^2, so the stiffening error is O(h^2)
    assert 1.6 < order < 2.4
    assert np.all(np.diff(f) < 0)  # monotone from above (a stiffening error)
    assert f_rich == pytest.approx(_eb(toml_wire, BETA_L[0]), rel=2e-3)


def _tip_disk_design(length=0.12):
    stiff = Material(
        "rigid-ish steel",
        10 * STEEL_A228.youngs_modulus_pa,
        7850.0,
        0.3,
        "test: 10x steel so that the disk is nearly rigid",
    )
    wire = Wire(1.04e-3, STEEL_A228)
    disk = Disk(diameter_m=30e-3, thickness_m=1e-3, material=stiff)
    return RobotDesign(
        segments=(Segment(n_disks=1, disk_spacing_m=length, core=wire, rod=wire, disk=disk, n_rods=0),),
        name="wire with tip disk",
    )


def test_wire_with_tip_disk_matches_tip_mass_and_rotary_inertia_equation():
    d = _tip_disk_design()
    w = d.segments[0].core
    L = d.length_m
    mass, inertia = disk_rigid_bodies(d)
    m = mass[0] / (w.line_density_kg_m * L)
    j = inertia[0, 0] / (w.line_density_kg_m * L**3)

    def eq(l):
        c, s, ch, sh = math.cos(l), math.sin(l), math.cosh(l), math.sinh(l)
        return 1 + c * ch + m * l * (c * sh - s * ch) - j * l**3 * (c * sh + s * ch) + m * j * l**4 * (1 - c * ch)

    grid = np.linspace(1e-3, BETA_L[0], 400)
    vals = [eq(x) for x in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    l1 = brentq(eq, grid[k], grid[k + 1])
    f_ref = l1**2 / (2 * math.pi) * math.sqrt(w.bending_stiffness_n_m2 / (w.line_density_kg_m * L**4))
    p = MeshParams(circumferential=8, element_length_m=1e-3, disk_size_m=6e-3)
    res = solve_modes(d, None, 2, _uncached(p))
    assert m > 5 and j > 0.02  # the tip body dominates: a meaningful check
    print(
        f"tip disk: m = {m:.3f}, j = {j:.4f}, beta L = {l1:.5f}, closed form {f_ref:.5f} Hz, "
        f"solid {res.frequencies_hz[0]:.5f} Hz"
    )
    assert res.frequencies_hz[0] == pytest.approx(f_ref, rel=2e-2)


def _short_prototype(n_disks: int = 1) -> RobotDesign:
    """The prototype with ``n_disks`` per segment: both segments, six rods beside the core in the
    first and three in the second, the same wires, disks and spacing, a quarter of the mesh."""
    return RobotDesign(
        segments=tuple(dataclasses.replace(seg, n_disks=n_disks) for seg in prototype().segments),
        name=f"prototype, {n_disks} disk(s) per segment",
    )


@pytest.mark.parametrize(
    "design",
    [pytest.param(prototype, id="prototype", marks=pytest.mark.slow), pytest.param(_short_prototype, id="1+1 disks")],
)
def test_prototype_smeared_mass_and_factors(design):
    """The smeared model's mass and core factors; default run on the two-segment prototype with one
    disk per segment (mass off by +1.0e-3 there, -6.5e-4 on the full prototype: tolerance 3e-3)."""
    d = design()
    sm = solve_modes(
        d, None, 2, _uncached(MeshParams(rods="smeared", circumferential=8, element_length_m=6e-3, disk_size_m=8e-3))
    )
    assert sm.labels[0] == "bending-x"
    # the smeared model carries the mass of core + rods (to their terminating disks) + disks
    core = d.segments[0].core
    s = d.disk_arc_lengths_m
    m_rods = sum(r.wire.line_density_kg_m * s[r.termination_disk - 1] for r in d.rods)
    m_disks = disk_rigid_bodies(d)[0].sum()
    expected = core.line_density_kg_m * d.length_m + m_rods + m_disks
    assert sm.details["total_mass_kg"] == pytest.approx(expected, rel=3e-3)
    # six rods beside the core in segment 1, three in segment 2 (same wire): E x 7 and x 4
    assert sm.details["E_factor_range"] == pytest.approx([4.0, 7.0])


def test_bonded_rods_stiffen_far_beyond_smeared():
    """Two disks, three rods: bonded (composite action through the disks) >> smeared."""
    base = prototype().segments[0]
    d = RobotDesign(
        segments=(
            dataclasses.replace(base, n_disks=2, published_disk_mass_kg=None, published_radial_inertia_kg_m2=None),
        ),
        name="2 disks",
    )
    # 10 mm along the wires: ratio 2.73 (2.82 with 4 mm), a fifth less work
    coarse = dict(circumferential=8, element_length_m=10e-3, disk_size_m=8e-3)
    sm = solve_modes(d, None, 1, _uncached(MeshParams(rods="smeared", **coarse)))
    bo = solve_modes(d, None, 1, _uncached(MeshParams(rods="bonded", **coarse)))
    assert bo.details["elements"] > sm.details["elements"]
    assert bo.frequencies_hz[0] > 2 * sm.frequencies_hz[0]


def test_solid_rejects_tensions_and_bad_options():
    """Library errors name the library's fields (the CLI names its flags: tests/test_mesh.py)."""
    d = bare_wire(length_m=0.05)
    with pytest.raises(InputError, match="gravity only") as exc:
        solve_static(d, LoadCase(tensions_n={"1-1": 5.0}), SolidOptions(use_cache=False))
    assert exc.value.field == "load"
    with pytest.raises(InputError, match="eigensolver") as exc:
        SolidOptions(eigensolver="arpack")
    assert exc.value.field == "eigensolver" and "--" not in str(exc.value)
    with pytest.raises(InputError, match="rods") as exc:
        SolidOptions(mesh=MeshParams(rods="free"))
    assert exc.value.field == "rods" and "--" not in str(exc.value)
    with pytest.raises(InputError, match="n_modes") as exc:
        solve_modes(d, None, 0, SolidOptions(use_cache=False))
    assert exc.value.field == "n_modes"


def test_contract_signature_and_the_deprecated_forms_agree():
    """solve_modes(design, load, n_modes, options); the old (design, n_modes, params, **kw) still works."""
    import inspect

    assert list(inspect.signature(solve_modes).parameters)[:4] == ["design", "load", "n_modes", "options"]
    assert list(inspect.signature(solve_static).parameters)[:3] == ["design", "load", "options"]
    d = bare_wire(length_m=0.05)
    p = MeshParams(circumferential=8, element_length_m=5e-3)
    sm = build_structured(d, p)
    new = solve_modes(d, LoadCase(), 2, SolidOptions(mesh=p, eigensolver="shift-invert", use_cache=False), sm=sm)
    old = solve_modes(d, 2, p, eigensolver="shift-invert", use_cache=False, sm=sm)
    assert new.frequencies_hz == pytest.approx(old.frequencies_hz, rel=1e-9)
    assert new.labels == old.labels
    st_new = solve_static(d, None, SolidOptions(mesh=p), sm=sm)
    st_old = solve_static(d, None, p, use_cache=False, sm=sm)
    assert np.allclose(st_new.disk_positions_m, st_old.disk_positions_m, rtol=0, atol=1e-15)
    with pytest.raises(TypeError, match="multiple values"):
        solve_modes(d, 2, p, n_modes=3)


def test_lobpcg_amg_agrees_with_shift_invert_on_a_compact_solid():
    """LOBPCG + smoothed-aggregation AMG vs shift-invert on a clamped elastic cube.

    (On the slender wire LOBPCG + SA-AMG stalls -- bending modes are near-null modes the
    aggregation does not know -- which is why "auto" factorises; the benchmark measures it.)
    """
    from skfem import MeshTet1

    from fea_reference.eigen import lowest_modes_factorised, lowest_modes_lobpcg, rigid_body_modes

    m = MeshTet1.init_tensor(*(np.linspace(0, 1, 7),) * 3)
    ne = m.t.shape[1]
    K, M = elasticity_matrices(m, 1, np.full(ne, 1.0), np.full(ne, 1.0), np.full(ne, 1.0))
    clamp = np.nonzero(m.p[2] < 1e-12)[0]
    fixed = (3 * clamp[:, None] + np.arange(3)).ravel()
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    Kf, Mf = K[free][:, free], M[free][:, free]
    fa, _, _ = lowest_modes_factorised(Kf, Mf, 4, sigma=-1e-3)
    fb, vb, info = lowest_modes_lobpcg(Kf, Mf, 4, near_null=rigid_body_modes(m.p)[free], tol=1e-8)
    assert np.allclose(fa, fb, rtol=1e-7)
    assert info["iterations"] < 200
    assert np.allclose(vb.T @ (Mf @ vb), np.eye(4), atol=1e-8)


@pytest.mark.slow
def test_free_comsol_like_mesh_is_close_to_structured():
    """Free P2 tetrahedra (gmsh OCC) and the structured route agree on the prototype's f1."""
    d = prototype()
    free = solve_modes(
        d, None, 2, _uncached(MeshParams(route="free", circumferential=6, element_length_m=1.5e-3, disk_size_m=4e-3))
    )
    struct = solve_modes(
        d, None, 2, _uncached(MeshParams(circumferential=12, element_length_m=1.5e-3, disk_size_m=4e-3))
    )
    assert free.frequencies_hz[0] == pytest.approx(struct.frequencies_hz[0], rel=2e-2)


def test_static_cholesky_equals_superlu_and_reused_assembly_changes_nothing(toml_wire, monkeypatch):
    """The gravity solve by CHOLMOD equals the SuperLU one to 1e-5 (K of a slender wire has a
    condition number ~1e12, so two backward-stable solves differ by ~1e-6 relative, and
    iterative refinement does not bring them closer: measured 2.2e-6 on this 4 mm mesh, 1.2e-6 on
    2 mm) and satisfies the backward-error check; a
    static solve and the modes inside reuse_assembly() assemble once and give the same numbers."""
    import fea_reference.solid_assembly as S
    from fea_reference.eigen import cholmod_available

    p = MeshParams(order=2, circumferential=6, element_length_m=4e-3)
    opts = _uncached(p)
    sm = build_structured(toml_wire, p)
    st = solve_static(toml_wire, LoadCase(), opts, sm=sm)
    assert st.converged and st.details["solver"] == ("cholmod" if cholmod_available() else "superlu")
    with monkeypatch.context() as m:
        m.setattr("fea_reference.eigen.cholmod_factor", lambda A: (_ for _ in ()).throw(ImportError("off")))
        lu = solve_static(toml_wire, LoadCase(), opts, sm=sm)
    assert lu.details["solver"] == "superlu"
    sag = st.details["tip_sag_m"]
    assert abs(sag - lu.details["tip_sag_m"]) <= 1e-5 * abs(sag)
    calls = []
    real = S.assemble
    monkeypatch.setattr(S, "assemble", lambda *a, **k: calls.append(1) or real(*a, **k))
    with S.reuse_assembly():
        st2 = solve_static(toml_wire, LoadCase(), opts, sm=sm)
        md2 = solve_modes(toml_wire, None, 2, opts, sm=sm)
    md = solve_modes(toml_wire, None, 2, opts, sm=sm)
    assert len(calls) == 2  # one inside the block, one after it
    assert (st2.details["assembly_reused"], md2.details["assembly_reused"], md.details["assembly_reused"]) == (
        False,
        True,
        False,
    )
    assert st2.details["tip_sag_m"] == sag
    assert np.array_equal(md2.frequencies_hz, md.frequencies_hz)
    assert S._REUSE is None

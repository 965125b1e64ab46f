"""Gravity prestress of the solid model: the initial-stress matrix K_sigma and the modes of (K + K_sigma, M).

Checks: K_sigma against scikit-fem's own vector-form assembly, its symmetry and null space
(rigid translations), the exact quadratic form of a uniform uniaxial stress; no gravity changes
nothing; and the closed form of a vertical cantilevered wire under its own weight (hanging in
tension, standing in compression): the first-order change of omega_1^2 is the beam Rayleigh
quotient int N (w')^2 dz / int rho A w^2 dz with N = rho A g (L - z) and w the first
Euler-Bernoulli cantilever mode, of opposite sign for the two directions.  The prototype's f1
with and without prestress (horizontal, gravity along -x) is the slow study.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from scipy.integrate import quad

from fea_reference.solid import SolidOptions, reuse_assembly, solve_modes, solve_static
from fea_reference.solid_assembly import assemble
from fea_reference.solid_prestress import initial_stress_matrix, lame_parameters, system_initial_stress
from meshes.params import MeshParams
from meshes.structured import build_structured
from vp_model.design import bare_wire, prototype
from vp_model.loadcase import LoadCase
from vp_model.results import InputError

#: beta_1 L of the clamped-free Euler-Bernoulli beam
BETA1_L = 1.8751040687
#: the vertical wire: the prototype's core, 240 mm; 8 elements around it
WIRE_LENGTH_M = 0.24
HANGING = (0.0, 0.0, 1.0)  # the wire runs along +z from the clamp at z = 0: gravity pulls it taut
STANDING = (0.0, 0.0, -1.0)  # gravity towards the clamp: self-weight compression (Greenhill)


def _options(mesh: MeshParams, prestress: bool) -> SolidOptions:
    return SolidOptions(mesh=mesh, use_cache=False, prestress=prestress, eigensolver="shift-invert")


def _cantilever_rayleigh_coefficient(length_m: float) -> float:
    """d(omega_1^2)/dg (1/m) of a uniform cantilever under its own weight along its axis (hanging):
    int_0^L (L - z) w'(z)^2 dz / int_0^L w(z)^2 dz with the first clamped-free mode w."""
    b = BETA1_L
    s = (math.cosh(b) + math.cos(b)) / (math.sinh(b) + math.sin(b))

    def w(x):
        return math.cosh(b * x) - math.cos(b * x) - s * (math.sinh(b * x) - math.sin(b * x))

    def dw(x):  # dw/dx, x = z / L
        return b * (math.sinh(b * x) + math.sin(b * x) - s * (math.cosh(b * x) - math.cos(b * x)))

    num = quad(lambda x: (1 - x) * dw(x) ** 2, 0, 1)[0]
    den = quad(lambda x: w(x) ** 2, 0, 1)[0]
    return num / den / length_m


def _wire_system(length_m: float = 0.05, h: float = 5e-3):
    d = bare_wire(length_m=length_m)
    sm = build_structured(d, MeshParams(circumferential=8, element_length_m=h))
    return d, sm, assemble(sm, d, "smeared")


@pytest.fixture(scope="module")
def vertical_wire_meshes():
    """The vertical wire and ``mesh(h)``: its structured mesh (8 elements around, ``h`` m along) as
    (MeshParams, SolidMesh), built once per module; the zero-gravity test and the Rayleigh-quotient
    test share the 8 mm one."""
    d = bare_wire(length_m=WIRE_LENGTH_M)
    built = {}

    def mesh(h: float):
        if h not in built:
            p = MeshParams(circumferential=8, element_length_m=h)
            built[h] = (p, build_structured(d, p))
        return built[h]

    return d, mesh


def _gravity_displacement(system, g) -> np.ndarray:
    f = system.gravity_load(np.asarray(g, dtype=float))
    u = np.zeros(system.K.shape[0])
    u[system.free] = spla.spsolve(system.K[system.free][:, system.free].tocsc(), f[system.free])
    return u


def test_initial_stress_matrix_matches_skfem_vector_form():
    """The einsum kernel equals scikit-fem's ElementVector assembly of int sigma0 : (grad v)^T grad u
    (curved P2 geometry, random element-wise lambda, mu, random u0)."""
    from skfem import Basis, BilinearForm, ElementTetP2, ElementVector, MeshTet2, asm
    from skfem.helpers import ddot, eye, grad, mul, sym_grad, trace

    m = MeshTet2.init_ball(1)
    rng = np.random.default_rng(2)
    ne = m.t.shape[1]
    lam, mu = rng.uniform(1, 3, ne), rng.uniform(1, 3, ne)
    vb = Basis(m, ElementVector(ElementTetP2()))
    nodes = np.hstack([vb.nodal_dofs, vb.edge_dofs])
    perm = np.zeros(vb.N, int)
    for c in range(3):
        perm[3 * np.arange(nodes.shape[1]) + c] = nodes[c]
    u = rng.standard_normal(vb.N)  # node-interleaved, as SolidSystem
    u_sk = np.zeros(vb.N)
    u_sk[perm] = u
    Ks = initial_stress_matrix(m, 2, lam, mu, u, chunk=7)
    nq = vb.X.shape[-1]

    @BilinearForm
    def ks(a, v, w):
        e = sym_grad(w.u0)
        s = 2 * w.mu * e + w.lam * eye(trace(e), 3)
        return ddot(mul(grad(a), s), grad(v))

    rep = lambda x: np.repeat(x[:, None], nq, axis=1)  # noqa: E731
    K2 = asm(ks, vb, u0=vb.interpolate(u_sk), lam=rep(lam), mu=rep(mu))[perm][:, perm]
    assert abs(Ks - K2).max() < 1e-12 * abs(K2).max()


@pytest.mark.parametrize("order", [1, 2])
def test_uniform_uniaxial_stress_has_the_exact_quadratic_form(order):
    """u0 = s/E (-nu x, -nu y, z) is sigma0 = s e_z e_z exactly (P1 and P2 hold linear fields), so for
    v = (z, 0, 0) and v = (0, 0, z) the form v^T K_sigma v is s * volume, for v = (x, 0, 0) zero."""
    from skfem import MeshTet1, MeshTet2

    m = MeshTet1.init_tensor(*(np.linspace(0, 1, 4),) * 3)
    if order == 2:
        m = MeshTet2.from_mesh(m)
    x, y, z = m.doflocs if order == 2 else m.p
    ne = m.t.shape[1]
    E, nu, s = 3.0, 0.3, 0.7
    lam, mu = lame_parameters(np.full(ne, E), np.full(ne, nu))
    u0 = np.column_stack([-nu * s / E * x, -nu * s / E * y, s / E * z]).ravel()
    Ks = initial_stress_matrix(m, order, lam, mu, u0)
    zero = np.zeros_like(z)
    for v, expect in (((z, zero, zero), s), ((zero, zero, z), s), ((x, zero, zero), 0.0)):
        vv = np.column_stack(v).ravel()
        assert vv @ (Ks @ vv) == pytest.approx(expect, rel=1e-12, abs=1e-12)


def test_gravity_k_sigma_is_symmetric_and_annihilates_translations():
    """K_sigma of the bending gravity deflection of a wire (gravity along -x): symmetric, rigid
    translations in its null space, not zero; u = 0 gives exactly zero."""
    d, sm, system = _wire_system()
    u = _gravity_displacement(system, LoadCase().gravity_vector_m_s2)
    gp = system_initial_stress(sm, system, u, chunk=500)
    Ks = gp.K_sigma
    scale = abs(Ks).max()
    assert scale > 0 and gp.norm_ratio > 0
    assert abs(Ks - Ks.T).max() <= 1e-12 * scale
    n = system.nodes.shape[1]
    for c in range(3):
        t = np.zeros(3 * n)
        t[c::3] = 1.0
        assert np.abs(Ks @ t).max() <= 1e-10 * scale
    zero = system_initial_stress(sm, system, np.zeros_like(u)).K_sigma
    assert zero.nnz == 0 or abs(zero).max() == 0.0


def test_zero_gravity_prestress_gives_the_unstressed_modes(vertical_wire_meshes):
    d, mesh = vertical_wire_meshes
    p, sm = mesh(8e-3)
    with reuse_assembly():
        off = solve_modes(d, LoadCase(gravity_m_s2=0), 2, _options(p, False), sm=sm)
        on = solve_modes(d, LoadCase(gravity_m_s2=0), 2, _options(p, True), sm=sm)
    assert np.array_equal(on.frequencies_hz, off.frequencies_hz)
    assert off.details["prestress"] is False and on.details["prestress"] is False
    assert "no gravity" in on.details["prestress_note"]


def test_prestress_option_is_validated():
    with pytest.raises(InputError, match="prestress") as exc:
        SolidOptions(prestress="yes")
    assert exc.value.field == "prestress"
    with pytest.raises(InputError) as exc:
        initial_stress_matrix(None, 3, np.ones(1), np.ones(1), np.zeros(3))
    assert exc.value.field == "order"


def test_vertical_wire_self_weight_matches_the_beam_rayleigh_quotient(vertical_wire_meshes):
    """Hanging (tension) raises, standing (compression) lowers omega_1^2 by the same first-order
    amount: (w^2(+g) - w^2(-g)) / 2g equals the Rayleigh coefficient of a cantilever under its own
    weight, on two meshes (the coarser one already converged to 1e-3).  The static state is the
    one of solve_static (same tip displacement), rho g L^2 / (2 E) axially."""
    d, mesh = vertical_wire_meshes
    wire = d.segments[0].core
    g = 9.81
    coeff = _cantilever_rayleigh_coefficient(WIRE_LENGTH_M)
    ratios = []
    for h in (8e-3, 4e-3):
        p, sm = mesh(h)
        with reuse_assembly():
            w2 = {}
            for name, load, pre in (
                ("0", LoadCase(gravity_m_s2=0), False),
                ("hang", LoadCase(gravity_m_s2=g, gravity_direction=HANGING), True),
                ("stand", LoadCase(gravity_m_s2=g, gravity_direction=STANDING), True),
            ):
                r = solve_modes(d, load, 1, _options(p, pre), sm=sm)
                w2[name] = (2 * math.pi * r.frequencies_hz[0]) ** 2
                if name == "hang":
                    st = solve_static(d, load, SolidOptions(mesh=p, use_cache=False), sm=sm)
                    assert r.details["prestress"] is True
                    assert r.details["prestress_tip_sag_m"] == st.details["tip_sag_m"]
                    rho, E = wire.material.density_kg_m3, wire.material.youngs_modulus_pa
                    assert st.details["tip_sag_m"] == pytest.approx(rho * g * WIRE_LENGTH_M**2 / (2 * E), rel=1e-2)
        first = (w2["hang"] - w2["stand"]) / 2
        second = (w2["hang"] + w2["stand"]) / 2 - w2["0"]
        print(f"h = {h * 1e3:g} mm: omega^2 {w2}, first-order/g {first / g:.5f} 1/m, beam {coeff:.5f} 1/m")
        assert w2["hang"] > w2["0"] > w2["stand"]
        assert first / w2["0"] > 5e-3  # a measurable shift (q / q_Greenhill ~ 1 %)
        assert abs(second) < 1e-2 * first  # first order in g
        ratios.append(first / g / coeff)
    assert ratios == pytest.approx([1.0, 1.0], abs=5e-3)
    assert abs(ratios[0] - ratios[1]) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize(
    "mesh",
    [
        MeshParams(route="free", order=2, circumferential=4, element_length_m=3e-3, disk_size_m=6e-3),
        MeshParams(),
    ],
    ids=["comsol-like", "default"],
)
def test_prototype_horizontal_prestress_is_tiny(mesh):
    """The prototype, horizontal, gravity along -x (Sec. 6.5): the bending stress of a horizontal
    cantilever is odd across the section, so K_sigma moves f1 only at second order (measured about
    -5e-5 relative on both meshes); the vertical robot moves by +-0.9 %."""
    d = prototype()
    with reuse_assembly():
        off = solve_modes(d, LoadCase(), 2, SolidOptions(mesh=mesh))
        on = solve_modes(d, LoadCase(), 2, SolidOptions(mesh=mesh, prestress=True))
        st = solve_static(d, LoadCase(), SolidOptions(mesh=mesh))
    rel = on.frequencies_hz / off.frequencies_hz - 1
    print(
        f"{mesh}: f (no prestress) {off.frequencies_hz} Hz, with {on.frequencies_hz} Hz, relative {rel}, "
        f"||K_sigma||/||K|| {on.details['prestress_norm_ratio']:.3g}, tip sag {on.details['prestress_tip_sag_m']:.5g} m"
    )
    assert on.details["prestress"] is True
    assert on.details["prestress_tip_sag_m"] == pytest.approx(st.details["tip_sag_m"], rel=1e-12)
    assert np.all(np.abs(rel) < 1e-3)

"""Straight 3D frame elements along z: sections, element matrices, line assembly.

A frame node carries six degrees of freedom in the order ``(u_x, u_y, u_z, th_x, th_y,
th_z)`` (translations in m, small rotations in rad, right-handed about the base axes).
Every beam of the robot is straight and parallel to z in the reference configuration,
so element and global axes coincide and no rotation of element matrices is needed.
The two bending planes and their slopes are

* x-z plane: deflection ``u_x``, slope ``du_x/dz = +th_y`` (a rotation about +y turns
  the z axis towards +x);
* y-z plane: deflection ``u_y``, slope ``du_y/dz = -th_x``.

Two independent assemblies are provided and checked against each other in the tests:

* :func:`assemble_line` with ``backend="skfem"`` (Euler-Bernoulli only): scikit-fem's
  :class:`~skfem.element.ElementLineHermite` (cubic Hermite, H^2-conforming) for both
  bending planes and :class:`~skfem.element.ElementLineP1` for axial stretch and torsion,
  on a :class:`~skfem.mesh.MeshLine1`, with per-element section coefficients;
* ``backend="native"``: closed 12 x 12 element matrices from the interdependent
  interpolation element (IIE) of Friedman & Kosmatka (Comput. Struct. 47, 1993), which
  is the Timoshenko beam with exact stiffness and reduces to the Hermite cubic when the
  shear parameter ``Phi = 12 EI / (kappa G A L^2)`` is zero.

Mass: ``consistent`` integrates the shape functions (translational line density and the
section's rotary inertia ``rho I``, Rayleigh's correction); ``lumped`` is diagonal:
half the element's translational mass at each node, the Hinton-Rock-Zienkiewicz (HRZ)
share ``rho A L^3 / 78`` plus nodal-quadrature ``rho I L / 2`` for each bending
rotation, ``rho J_p L / 2`` for twist.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, fields

import numpy as np
import scipy.sparse as sp

__all__ = [
    "FrameSection",
    "circular_section",
    "timoshenko_shear_coefficient_circle",
    "bending_plane_matrices",
    "frame_element_matrices",
    "frame_element_lumped_mass",
    "assemble_line",
    "DOFS_PER_NODE",
    "BEAM_TYPES",
    "MASS_MODELS",
]

#: Degrees of freedom per frame node (3 translations + 3 rotations).
DOFS_PER_NODE = 6
#: Beam theories offered.
BEAM_TYPES = ("euler", "timoshenko")
#: Mass models offered.
MASS_MODELS = ("consistent", "lumped")

# 4-point Gauss-Legendre rule on [0, 1]: exact for the degree-6 products of cubics.
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


def timoshenko_shear_coefficient_circle(poisson_ratio: float) -> float:
    """Shear coefficient kappa = 6 (1 + nu) / (7 + 6 nu) of a solid circle (Cowper 1966)."""
    return 6.0 * (1.0 + poisson_ratio) / (7.0 + 6.0 * poisson_ratio)


@dataclass(frozen=True)
class FrameSection:
    """Stiffness and inertia resultants of a beam cross-section (per unit length).

    Resultants rather than material and geometry so that a "smeared" section (core plus
    rods) is just a sum (:meth:`__add__`).  Bending is isotropic (same ``EI`` in both
    planes), as for the round wires of the robot.
    """

    #: Axial stiffness E A (N).
    axial_stiffness_n: float
    #: Bending stiffness E I about either lateral axis (N m^2).
    bending_stiffness_n_m2: float
    #: Torsional stiffness G J (N m^2).
    torsional_stiffness_n_m2: float
    #: Shear stiffness kappa G A (N), used by the Timoshenko element only.
    shear_stiffness_n: float
    #: Line density rho A (kg/m).
    line_density_kg_m: float
    #: Rotary inertia per length of a bending rotation, rho I (kg m).
    rotary_inertia_kg_m: float
    #: Mass moment of inertia per length about the beam axis, rho J_p (+ offsets) (kg m).
    polar_inertia_kg_m: float

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v)):
                raise ValueError(f"FrameSection.{f.name} must be a finite number, got {v!r}")
            if f.name in ("rotary_inertia_kg_m",):
                if v < 0:
                    raise ValueError(f"FrameSection.{f.name} must be >= 0, got {v!r}")
            elif v <= 0:
                raise ValueError(f"FrameSection.{f.name} must be > 0, got {v!r}")

    def __add__(self, other: FrameSection) -> FrameSection:
        return FrameSection(**{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(self)})

    def scaled(self, **factors: float) -> FrameSection:
        """A copy with the named resultants multiplied by the given factors."""
        kw = {f.name: getattr(self, f.name) * factors.pop(f.name, 1.0) for f in fields(self)}
        if factors:
            raise ValueError(f"FrameSection.scaled: unknown resultant(s) {sorted(factors)}")
        return FrameSection(**kw)


def circular_section(
    youngs_modulus_pa: float,
    shear_modulus_pa: float,
    density_kg_m3: float,
    diameter_m: float,
    shear_coefficient: float | None = None,
    poisson_ratio: float | None = None,
) -> FrameSection:
    """The :class:`FrameSection` of a solid round wire.

    ``shear_coefficient`` defaults to Cowper's value for a circle with
    ``poisson_ratio`` (or with nu = E / 2G - 1 when that is not given).
    """
    for name, v in (
        ("youngs_modulus_pa", youngs_modulus_pa),
        ("shear_modulus_pa", shear_modulus_pa),
        ("density_kg_m3", density_kg_m3),
        ("diameter_m", diameter_m),
    ):
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
            raise ValueError(f"circular_section: {name} must be a finite number > 0, got {v!r}")
    if poisson_ratio is None:
        poisson_ratio = youngs_modulus_pa / (2.0 * shear_modulus_pa) - 1.0
    if shear_coefficient is None:
        shear_coefficient = timoshenko_shear_coefficient_circle(poisson_ratio)
    if not (math.isfinite(shear_coefficient) and shear_coefficient > 0):
        raise ValueError(f"circular_section: shear_coefficient must be > 0, got {shear_coefficient!r}")
    area = math.pi * diameter_m**2 / 4.0
    inertia = math.pi * diameter_m**4 / 64.0
    polar = 2.0 * inertia
    return FrameSection(
        axial_stiffness_n=youngs_modulus_pa * area,
        bending_stiffness_n_m2=youngs_modulus_pa * inertia,
        torsional_stiffness_n_m2=shear_modulus_pa * polar,
        shear_stiffness_n=shear_coefficient * shear_modulus_pa * area,
        line_density_kg_m=density_kg_m3 * area,
        rotary_inertia_kg_m=density_kg_m3 * inertia,
        polar_inertia_kg_m=density_kg_m3 * polar,
    )


# --- element matrices ---------------------------------------------------------------------


def _iie_shape_functions(xi: float, L: float, phi: float) -> tuple[np.ndarray, ...]:
    """IIE shape functions of deflection w and section rotation psi, and their z-derivatives.

    Dofs ``(w1, psi1, w2, psi2)``; for ``phi = 0`` these are the Hermite cubics with
    ``psi = w'``.  Friedman & Kosmatka (1993), Eqs. (16)-(17).
    """
    c = 1.0 / (1.0 + phi)
    Nw = c * np.array(
        [
            2 * xi**3 - 3 * xi**2 - phi * xi + 1 + phi,
            L * (xi**3 - (2 + phi / 2) * xi**2 + (1 + phi / 2) * xi),
            -(2 * xi**3 - 3 * xi**2 - phi * xi),
            L * (xi**3 - (1 - phi / 2) * xi**2 - (phi / 2) * xi),
        ]
    )
    dNw = (
        c
        / L
        * np.array(
            [
                6 * xi**2 - 6 * xi - phi,
                L * (3 * xi**2 - (4 + phi) * xi + 1 + phi / 2),
                -(6 * xi**2 - 6 * xi - phi),
                L * (3 * xi**2 - (2 - phi) * xi - phi / 2),
            ]
        )
    )
    Np = c * np.array(
        [
            6.0 / L * (xi**2 - xi),
            3 * xi**2 - (4 + phi) * xi + 1 + phi,
            -6.0 / L * (xi**2 - xi),
            3 * xi**2 - (2 - phi) * xi,
        ]
    )
    dNp = (
        c
        / L
        * np.array(
            [
                6.0 / L * (2 * xi - 1),
                6 * xi - (4 + phi),
                -6.0 / L * (2 * xi - 1),
                6 * xi - (2 - phi),
            ]
        )
    )
    return Nw, dNw, Np, dNp


def bending_plane_matrices(
    length_m: float, section: FrameSection, beam: str = "euler", rotary_inertia: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """4 x 4 stiffness and consistent mass of one bending plane, dofs (w1, psi1, w2, psi2).

    ``beam="euler"`` is the Hermite cubic (``Phi = 0``), ``"timoshenko"`` the IIE with
    ``Phi = 12 EI / (kappa G A L^2)``.  Integrated with 4-point Gauss (exact).
    """
    if not (math.isfinite(length_m) and length_m > 0):
        raise ValueError(f"element length must be > 0 (m), got {length_m!r}")
    EI, kGA = section.bending_stiffness_n_m2, section.shear_stiffness_n
    rhoA = section.line_density_kg_m
    rhoI = section.rotary_inertia_kg_m if rotary_inertia else 0.0
    if beam == "euler":
        phi = 0.0
    elif beam == "timoshenko":
        phi = 12.0 * EI / (kGA * length_m**2)
    else:
        raise ValueError(f"beam must be one of {BEAM_TYPES}, got {beam!r}")
    K = np.zeros((4, 4))
    M = np.zeros((4, 4))
    for x, w in zip(_GAUSS_X, _GAUSS_W):
        Nw, dNw, Np, dNp = _iie_shape_functions(x, length_m, phi)
        gam = dNw - Np  # shear strain w' - psi (identically 0 for phi = 0)
        K += w * length_m * (EI * np.outer(dNp, dNp) + (kGA * np.outer(gam, gam) if phi else 0.0))
        M += w * length_m * (rhoA * np.outer(Nw, Nw) + rhoI * np.outer(Np, Np))
    return K, M


# local index of (w1, psi1, w2, psi2) in the 12 frame dofs, and the sign of psi
_PLANE_XZ = (np.array([0, 4, 6, 10]), np.array([1.0, 1.0, 1.0, 1.0]))  # u_x, th_y
_PLANE_YZ = (np.array([1, 3, 7, 9]), np.array([1.0, -1.0, 1.0, -1.0]))  # u_y, -th_x
_AXIAL = np.array([2, 8])
_TWIST = np.array([5, 11])


def frame_element_matrices(
    length_m: float, section: FrameSection, beam: str = "euler", rotary_inertia: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """12 x 12 stiffness and consistent mass of a straight frame element along z."""
    Kb, Mb = bending_plane_matrices(length_m, section, beam, rotary_inertia)
    K = np.zeros((12, 12))
    M = np.zeros((12, 12))
    for idx, sgn in (_PLANE_XZ, _PLANE_YZ):
        S = np.outer(sgn, sgn)
        K[np.ix_(idx, idx)] += S * Kb
        M[np.ix_(idx, idx)] += S * Mb
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]]) / length_m
    bar_m = np.array([[2.0, 1.0], [1.0, 2.0]]) * length_m / 6.0
    K[np.ix_(_AXIAL, _AXIAL)] += section.axial_stiffness_n * bar
    M[np.ix_(_AXIAL, _AXIAL)] += section.line_density_kg_m * bar_m
    K[np.ix_(_TWIST, _TWIST)] += section.torsional_stiffness_n_m2 * bar
    M[np.ix_(_TWIST, _TWIST)] += section.polar_inertia_kg_m * bar_m
    return K, M


def frame_element_lumped_mass(length_m: float, section: FrameSection, rotary_inertia: bool = True) -> np.ndarray:
    """The 12 diagonal entries of the lumped (HRZ) mass of a frame element (see module doc)."""
    L = length_m
    m = section.line_density_kg_m * L
    rot = m * L**2 / 78.0 + (section.rotary_inertia_kg_m * L / 2.0 if rotary_inertia else 0.0)
    node = np.array([m / 2, m / 2, m / 2, rot, rot, section.polar_inertia_kg_m * L / 2.0])
    return np.concatenate([node, node])


# --- assembly of one straight line of elements ----------------------------------------------


def _check_line(z: np.ndarray, sections) -> np.ndarray:
    z = np.asarray(z, dtype=float)
    if z.ndim != 1 or z.size < 2:
        raise ValueError(f"a beam line needs at least 2 nodes (1 element), got {z.size}")
    h = np.diff(z)
    if np.any(~np.isfinite(h)) or np.any(h <= 0):
        raise ValueError("beam node coordinates z must be finite and strictly increasing")
    if len(sections) != h.size:
        raise ValueError(f"need one FrameSection per element: {h.size} elements, {len(sections)} sections")
    return h


def assemble_line(
    z: np.ndarray,
    sections,
    beam: str = "euler",
    mass: str = "consistent",
    backend: str = "skfem",
    rotary_inertia: bool = True,
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Stiffness and mass (6 dofs per node, node-major) of a straight beam along z.

    ``z`` holds the node coordinates (m), ``sections`` one :class:`FrameSection` per
    element.  ``backend="skfem"`` assembles with scikit-fem (Euler-Bernoulli only);
    ``"native"`` scatters :func:`frame_element_matrices`.  Lumped mass is always diagonal
    (:func:`frame_element_lumped_mass`) whatever the backend.
    """
    h = _check_line(z, sections)
    if beam not in BEAM_TYPES:
        raise ValueError(f"beam must be one of {BEAM_TYPES}, got {beam!r}")
    if mass not in MASS_MODELS:
        raise ValueError(f"mass must be one of {MASS_MODELS}, got {mass!r}")
    if backend == "skfem":
        if beam != "euler":
            raise ValueError(
                "backend='skfem' assembles the Euler-Bernoulli beam only; use backend='native' for beam='timoshenko'"
            )
        K, Mc = _assemble_line_skfem_kept(np.asarray(z, float), sections, rotary_inertia)
    elif backend == "native":
        K, Mc = _assemble_line_native(h, sections, beam, rotary_inertia)
    else:
        raise ValueError(f"backend must be 'skfem' or 'native', got {backend!r}")
    if mass == "consistent":
        return K, Mc
    n = DOFS_PER_NODE * (h.size + 1)
    diag = np.zeros(n)
    for e, (L, sec) in enumerate(zip(h, sections)):
        diag[6 * e : 6 * e + 12] += frame_element_lumped_mass(L, sec, rotary_inertia)
    return K, sp.diags(diag).tocsr()


def _assemble_line_native(h, sections, beam, rotary_inertia):
    n_el = h.size
    rows, cols, kv, mv = [], [], [], []
    loc = np.arange(12)
    for e in range(n_el):
        Ke, Me = frame_element_matrices(h[e], sections[e], beam, rotary_inertia)
        g = 6 * e + loc
        rr, cc = np.meshgrid(g, g, indexing="ij")
        rows.append(rr.ravel())
        cols.append(cc.ravel())
        kv.append(Ke.ravel())
        mv.append(Me.ravel())
    n = 6 * (n_el + 1)
    r, c = np.concatenate(rows), np.concatenate(cols)
    K = sp.coo_matrix((np.concatenate(kv), (r, c)), shape=(n, n)).tocsr()
    M = sp.coo_matrix((np.concatenate(mv), (r, c)), shape=(n, n)).tocsr()
    return K, M


#: the last scikit-fem line assemblies, (z bytes, sections, rotary_inertia) -> (K, M): a study
#: builds the same lines again and again (the quick report: 246 assemblies of 15 distinct lines,
#: 2.6 s CPU); each call returns copies, so a caller may change its matrices
_KEPT: OrderedDict = OrderedDict()
_KEPT_MAX = 64


def _assemble_line_skfem_kept(z, sections, rotary_inertia):
    """:func:`_assemble_line_skfem` through :data:`_KEPT` (copies of the kept matrices)."""
    key = (np.ascontiguousarray(z).tobytes(), tuple(sections), bool(rotary_inertia))
    got = _KEPT.get(key)
    if got is None:
        got = _KEPT[key] = _assemble_line_skfem(z, sections, rotary_inertia)
        while len(_KEPT) > _KEPT_MAX:
            _KEPT.popitem(last=False)
    else:
        _KEPT.move_to_end(key)
    return got[0].copy(), got[1].copy()


def _assemble_line_skfem(z, sections, rotary_inertia):
    """Euler-Bernoulli line assembled with scikit-fem (Hermite bending, P1 axial/torsion)."""
    from skfem import Basis, BilinearForm, ElementLineHermite, ElementLineP1, MeshLine1, asm
    from skfem.helpers import dd, ddot, dot, grad

    nn = z.size
    mesh = MeshLine1(np.ascontiguousarray(z[None, :]), np.vstack([np.arange(nn - 1), np.arange(1, nn)]))
    herm = Basis(mesh, ElementLineHermite(), intorder=6)
    lin = Basis(mesh, ElementLineP1(), intorder=2)

    def coeff(basis, name):
        vals = np.array([getattr(s, name) for s in sections])
        return vals[:, None] * np.ones((1, basis.X.shape[-1]))

    @BilinearForm
    def bending_stiffness(u, v, w):
        return w.EI * ddot(dd(u), dd(v))

    @BilinearForm
    def bending_mass(u, v, w):
        return w.rhoA * u * v + w.rhoI * dot(grad(u), grad(v))

    @BilinearForm
    def bar_stiffness(u, v, w):
        return w.k * dot(grad(u), grad(v))

    @BilinearForm
    def bar_mass(u, v, w):
        return w.m * u * v

    rhoI = coeff(herm, "rotary_inertia_kg_m") * (1.0 if rotary_inertia else 0.0)
    Kb = asm(bending_stiffness, herm, EI=coeff(herm, "bending_stiffness_n_m2"))
    Mb = asm(bending_mass, herm, rhoA=coeff(herm, "line_density_kg_m"), rhoI=rhoI)
    Ka = asm(bar_stiffness, lin, k=coeff(lin, "axial_stiffness_n"))
    Ma = asm(bar_mass, lin, m=coeff(lin, "line_density_kg_m"))
    Kt = asm(bar_stiffness, lin, k=coeff(lin, "torsional_stiffness_n_m2"))
    Mt = asm(bar_mass, lin, m=coeff(lin, "polar_inertia_kg_m"))

    nodes = np.arange(nn)
    n = DOFS_PER_NODE * nn
    # scikit-fem dof -> frame dof maps (P = prolongation, n x n_skfem) with slope signs
    herm_w, herm_s = herm.nodal_dofs[0], herm.nodal_dofs[1]

    def prolong(targets, sources, signs, n_src):
        return sp.coo_matrix((signs, (targets, sources)), shape=(n, n_src)).tocsr()

    ones = np.ones(nn)
    P_xz = prolong(
        np.concatenate([6 * nodes + 0, 6 * nodes + 4]),
        np.concatenate([herm_w, herm_s]),
        np.concatenate([ones, ones]),
        herm.N,
    )
    P_yz = prolong(
        np.concatenate([6 * nodes + 1, 6 * nodes + 3]),
        np.concatenate([herm_w, herm_s]),
        np.concatenate([ones, -ones]),
        herm.N,
    )
    P_ax = prolong(6 * nodes + 2, lin.nodal_dofs[0], ones, lin.N)
    P_tw = prolong(6 * nodes + 5, lin.nodal_dofs[0], ones, lin.N)
    K = P_xz @ Kb @ P_xz.T + P_yz @ Kb @ P_yz.T + P_ax @ Ka @ P_ax.T + P_tw @ Kt @ P_tw.T
    M = P_xz @ Mb @ P_xz.T + P_yz @ Mb @ P_yz.T + P_ax @ Ma @ P_ax.T + P_tw @ Mt @ P_tw.T
    return K.tocsr(), M.tocsr()

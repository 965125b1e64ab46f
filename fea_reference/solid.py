"""3D linear elasticity of the robot in scikit-fem: static gravity deflection and modes.

The mesh (:mod:`meshes`) comes from the one design, and with it the
:class:`~meshes.geometry.MeshSolid` of every subdomain: the core (its wire's material
per segment, by the element's z), each disk and each rod solid with its material.  Vector P1 or
P2 tetrahedra (``ElementVector(ElementTetP1/ElementTetP2)``; the P2 geometry is curved,
so the wires are true circles); isotropic Hooke's law

    sigma = lambda tr(eps) I + 2 mu eps,   lambda = E nu / ((1 + nu)(1 - 2 nu)),  mu = E / (2 (1 + nu)),

consistent mass ``rho u . v``, gravity body force ``rho g`` (``LoadCase.gravity_vector_m_s2``)
and a clamp (all displacements zero) on the ``clamp`` boundary: the wires' faces at z = 0.

Rod representations (``rods``):

* ``smeared`` -- no rod solids; the core's Young's modulus and density are scaled where
  rods run beside it (rods with termination point beyond the element's centroid z) so
  that its bending stiffness and its mass per length equal the core's plus the rods'
  (each rod bending about its own axis): the 3D counterpart of the VP assumption.  The
  scaling also stiffens the core axially and in torsion by the same factor (those modes
  are far above the bending ones; reported, not hidden).
* ``bonded`` -- the rods are steel solids fused to every disk they pass and clamped at
  z = 0 (the upper bound: full composite action).

Nonzero rod tensions are rejected: the solid model takes gravity only.

The element matrices are in :mod:`fea_reference.solid_elements`.  This module (options,
materials, assembly, the two solves; about 470 lines) stays one piece: every part reads the
same :class:`SolidSystem`, and the two solves share their mesh, assembly and details code.

Contract (as every model of the suite): ``solve_static(design, load, options)`` and
``solve_modes(design, load, n_modes, options)`` with ``options`` a :class:`SolidOptions`.
"""

from __future__ import annotations

import contextlib
import math
import resource
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from meshes.geometry import robot_solids, segment_bounds, segment_index
from meshes.params import MeshParams
from vp_model.design import RobotDesign
from vp_model.loadcase import LoadCase
from vp_model.results import (InputError, ModalResult, StaticResult, align_degenerate_modes, degenerate_clusters,
                              label_mode, normalise_shape)

from ._contract import modes_call, small_deflection_warnings
from .eigen import lowest_modes_factorised, lowest_modes_lobpcg, rigid_body_modes
from .solid_elements import ASSEMBLY_CHUNK, elasticity_matrices  # noqa: F401  (re-exported)

__all__ = ["SolidOptions", "SolidSystem", "assemble", "element_materials", "solve_static", "solve_modes",
           "smeared_factors", "peak_memory_mb", "elasticity_matrices", "EIGENSOLVERS", "DIRECT_DOF_LIMIT",
           "DEFAULT_SIGMA", "DEGENERATE_GAP"]

#: Eigen-solver choices: "auto" = shift-invert up to DIRECT_DOF_LIMIT dofs, LOBPCG above;
#: "shift-invert" factorises K - sigma M by sparse Cholesky (CHOLMOD) when it is
#: importable and the matrix is SPD, else by SuperLU; "cholesky" asks for CHOLMOD (same
#: fallback, recorded); "superlu" forces SuperLU.  ``details["factorisation"]["factor"]``
#: says which factorisation ran.
EIGENSOLVERS = ("auto", "shift-invert", "cholesky", "superlu", "lobpcg")
#: eigensolver -> the factorisation passed to :func:`~fea_reference.eigen.lowest_modes_factorised`
_FACTOR_OF = {"shift-invert": "auto", "cholesky": "cholmod", "superlu": "superlu"}
#: Largest system (free dofs) factorised directly by default (SuperLU; memory grows fast).
DIRECT_DOF_LIMIT = 400_000
#: Explicit shift of the shift-invert Lanczos (rad^2/s^2): -(2 pi * 0.1 Hz)^2, below every
#: mode of a clamped robot, so K - sigma M stays positive definite.
DEFAULT_SIGMA = -(2 * math.pi * 0.1) ** 2
#: Relative frequency gap below which two modes count as a degenerate pair (the two
#: bending planes of a nearly axisymmetric robot).
DEGENERATE_GAP = 1e-3


@dataclass(frozen=True)
class SolidOptions:
    """Discretisation and solver choices of the solid model."""

    #: How to mesh the robot (resolution, order, route, rod representation).
    mesh: MeshParams = field(default_factory=MeshParams)
    #: Eigen-solver, one of :data:`EIGENSOLVERS`.
    eigensolver: str = "auto"
    #: Shift of the shift-invert Lanczos (rad^2/s^2); ``None`` = :data:`DEFAULT_SIGMA`.
    sigma: float | None = None
    #: Relative residual tolerance of LOBPCG.
    lobpcg_tol: float = 1e-8
    #: Read and write the mesh cache (:mod:`meshes.cache`).
    use_cache: bool = True
    #: Cache folder; ``None`` = ``$VPFEA_CACHE`` or ``~/.cache/vpfea``.
    cache_dir: str | None = None
    #: Write the displacement / mode shapes and the materials to this VTU or XDMF file.
    export: str | None = None
    #: Echo gmsh's messages.
    verbose: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.mesh, MeshParams):
            raise InputError(f"SolidOptions.mesh must be a MeshParams, got {type(self.mesh).__name__}",
                             field="mesh")
        if self.eigensolver not in EIGENSOLVERS:
            raise InputError(f"SolidOptions.eigensolver must be one of {', '.join(EIGENSOLVERS)}, "
                             f"got {self.eigensolver!r}", field="eigensolver")
        if self.sigma is not None and not (isinstance(self.sigma, (int, float)) and math.isfinite(self.sigma)):
            raise InputError(f"SolidOptions.sigma must be a finite number (rad^2/s^2) or None, got {self.sigma!r}",
                             field="sigma")
        if not (isinstance(self.lobpcg_tol, (int, float)) and self.lobpcg_tol > 0):
            raise InputError(f"SolidOptions.lobpcg_tol must be > 0, got {self.lobpcg_tol!r}", field="lobpcg_tol")

    @property
    def rods(self) -> str:
        """The rod representation (``mesh.rods``): "smeared" or "bonded"."""
        return self.mesh.rods


#: Keyword arguments of the solvers before :class:`SolidOptions` (deprecated; still accepted).
_LEGACY_KEYWORDS = ("use_cache", "cache_dir", "export", "verbose", "eigensolver", "sigma", "lobpcg_tol")


def _options(options, legacy: dict) -> SolidOptions:
    """A :class:`SolidOptions` from ``options`` (``None``, a SolidOptions or a bare MeshParams)
    with the deprecated keyword arguments ``legacy`` applied on top."""
    bad = sorted(set(legacy) - set(_LEGACY_KEYWORDS))
    if bad:
        raise TypeError(f"unexpected keyword argument(s) {', '.join(bad)}")
    if options is None:
        options = SolidOptions()
    elif isinstance(options, MeshParams):
        options = SolidOptions(mesh=options)
    elif not isinstance(options, SolidOptions):
        raise InputError(f"options must be a SolidOptions (or a MeshParams), got {type(options).__name__}",
                         field="options")
    return replace(options, **legacy) if legacy else options


def peak_memory_mb() -> float:
    """Peak resident memory of this process so far (MB, from getrusage ru_maxrss)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _check_load(load: LoadCase | None) -> None:
    if load is None:
        return
    nonzero = {k: v for k, v in load.tensions_n.items() if v != 0}
    if nonzero:
        raise InputError(
            f"the solid model takes gravity only; nonzero rod tensions {nonzero} are not supported "
            "(the VP model takes rod tensions)", field="load")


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
            raise InputError(f"mesh subdomain {name!r} is none of the design's solids "
                             f"({', '.join(parts)})", field="sm")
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
    nodes = sm.mesh.doflocs if sm.order == 2 else sm.mesh.p[:, :sm.mesh.nvertices]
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


def _assemble_once(sm, design: RobotDesign, rods: str) -> tuple[SolidSystem, bool]:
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


def _total_mass(system: SolidSystem) -> float:
    ones = np.tile([1.0, 0.0, 0.0], system.nodes.shape[1])
    return float(ones @ (system.M @ ones))


def _get_mesh(design, params, sm, use_cache, cache_dir, verbose):
    from meshes.cache import get_mesh

    if sm is not None:
        return sm, 0.0
    t0 = time.perf_counter()
    sm = get_mesh(design, params, use_cache=use_cache, cache_dir_override=cache_dir, verbose=verbose)
    return sm, time.perf_counter() - t0


def _linear_solve(A: sp.csr_matrix, b: np.ndarray, near_null: np.ndarray | None) -> tuple[np.ndarray, str, int]:
    """K u = f for the clamped (symmetric positive definite) stiffness: sparse Cholesky
    (CHOLMOD, :func:`fea_reference.eigen.cholmod_factor`) when kvxopt imports, else SuperLU up
    to DIRECT_DOF_LIMIT unknowns, else AMG-preconditioned CG.  At 293k dofs (1.5 mm P2 mesh)
    CHOLMOD takes about 7 s against SuperLU's 32 s."""
    from .eigen import NotPositiveDefinite, cholmod_factor

    try:
        solve, _ = cholmod_factor(A)
        return solve(b), "cholmod", 1
    except (ImportError, NotPositiveDefinite):
        pass
    if A.shape[0] <= DIRECT_DOF_LIMIT:
        return spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A").solve(b), "superlu", 1
    import pyamg

    ml = pyamg.smoothed_aggregation_solver(A, B=near_null, max_coarse=2000)
    res: list[float] = []
    x = ml.solve(b, tol=1e-12, accel="cg", maxiter=2000, residuals=res)
    return x, "pyamg-sa-cg", len(res)


def _common_details(sm, params_dict, rods, system, mesh_time, t_solve, solver, reused=False) -> dict:
    return {
        "elements": sm.n_elements,
        "nodes": sm.n_nodes,
        "order": sm.order,
        "rods": rods,
        "route": sm.info.get("route"),
        "mesh_params": params_dict,
        "mesh_cached": sm.info.get("cached"),
        "mesh_path": sm.info.get("path"),
        "mesh_time_s": mesh_time,
        "assembly_time_s": system.info["assembly_time_s"],
        "assembly_reused": reused,
        "solve_time_s": t_solve,
        "solver": solver,
        "peak_memory_mb": peak_memory_mb(),
        "peak_memory_note": "process peak resident set size (getrusage ru_maxrss)",
        "total_mass_kg": _total_mass(system),
        "sample_distance_m": system.info["sample_distance_m"],
        "E_factor_range": system.info["E_factor_range"],
    }


def solve_static(design: RobotDesign, load: LoadCase | None = None, options: SolidOptions | None = None, *,
                 sm=None, **legacy) -> StaticResult:
    """Static gravity deflection; disk-centre positions in the base frame.

    ``options`` is a :class:`SolidOptions` (default: its defaults; a bare
    :class:`~meshes.params.MeshParams` is taken as ``SolidOptions(mesh=...)``); ``sm`` a
    prebuilt mesh (then ``options.mesh`` only documents it).  ``options.export`` writes
    a VTU/XDMF with the displacement and the materials.  The keyword arguments
    ``use_cache``, ``cache_dir``, ``export``, ``verbose`` are the deprecated spelling of
    the :class:`SolidOptions` fields (still accepted, applied on top of ``options``).
    """
    opts = _options(options, legacy)
    params = opts.mesh
    t_all = time.perf_counter()
    load = LoadCase() if load is None else load
    _check_load(load)
    export = opts.export
    sm, mesh_time = _get_mesh(design, params, sm, opts.use_cache, opts.cache_dir, opts.verbose)
    system, reused = _assemble_once(sm, design, params.rods)
    t0 = time.perf_counter()
    f = system.gravity_load(load.gravity_vector_m_s2)
    Kff = system.K[system.free][:, system.free]
    uf, solver, iters = _linear_solve(Kff, f[system.free], system.near_null_space(system.free))
    u = np.zeros(system.K.shape[0])
    u[system.free] = uf
    # normwise backward error ||K u - f|| / (||K|| ||u|| + ||f||): K of a slender wire has a
    # condition number ~1e12, so the plain relative residual floors at ~1e-5 in round-off
    ff = f[system.free]
    k_norm = float(spla.norm(Kff, 1))
    resid = float(np.linalg.norm(Kff @ uf - ff, 1) / max(k_norm * np.linalg.norm(uf, 1) + np.linalg.norm(ff, 1), 1e-300))
    t_solve = time.perf_counter() - t0
    centres = np.column_stack([np.zeros(design.n_disks), np.zeros(design.n_disks), design.disk_arc_lengths_m])
    disp = u[system.centre_dofs]
    details = _common_details(sm, params.to_dict(), params.rods, system, mesh_time, t_solve, solver, reused)
    details.update({
        "residual_unit": "normwise backward error ||K u - f||_1 / (||K||_1 ||u||_1 + ||f||_1)",
        "disk_displacements_m": disp,
        "tip_sag_m": float(disp[-1] @ np.asarray(load.gravity_direction)) if load.gravity_m_s2 else 0.0,
        "gravity_m_s2": load.gravity_vector_m_s2,
    })
    if export:
        from meshes.io import export_vtu

        export_vtu(export, sm, point_data={"displacement_m": system.field_on_nodes(u)},
                   cell_data={k: system.materials[k] for k in ("E", "nu", "rho")})
        details["export"] = str(export)
    wall = time.perf_counter() - t_all
    details["warnings"] = small_deflection_warnings(design, disp, "the solid model")
    return StaticResult(model="solid", converged=bool(resid < 1e-12), disk_positions_m=centres + disp,
                        dofs=system.dofs, wall_time_s=wall, iterations=iters, residual=resid,
                        message="; ".join([f"3D linear elasticity, P{sm.order} tetrahedra, rods {params.rods}"]
                                          + details["warnings"]),
                        details=details)


@modes_call(legacy_positional=("n_modes", "options"))
def solve_modes(design: RobotDesign, load: LoadCase | None = None, n_modes: int = 6,
                options: SolidOptions | None = None, *, sm=None, **legacy) -> ModalResult:
    """The ``n_modes`` lowest natural frequencies and mode shapes at the disk centres.

    ``options`` as for :func:`solve_static`; ``options.eigensolver``: "shift-invert"
    (eigsh, explicit ``options.sigma`` rad^2/s^2, default :data:`DEFAULT_SIGMA`; K - sigma M
    factorised by sparse Cholesky, or SuperLU when CHOLMOD is missing or the matrix is not
    SPD; "cholesky" / "superlu" choose the factorisation, see :data:`EIGENSOLVERS`),
    "lobpcg" (pyamg-preconditioned LOBPCG to ``options.lobpcg_tol``) or "auto"
    (shift-invert up to :data:`DIRECT_DOF_LIMIT` dofs).  Degenerate pairs (closer than
    :data:`DEGENERATE_GAP`) are rotated so that the first moves the tip along x only;
    labels and normalisation are :func:`vp_model.results.label_mode` and
    :func:`vp_model.results.normalise_shape`.

    Deprecated, still accepted: the order ``solve_modes(design, n_modes, params)`` (an
    integer second argument) and the keyword arguments ``eigensolver``, ``sigma``,
    ``lobpcg_tol``, ``use_cache``, ``cache_dir``, ``export``, ``verbose``.
    """
    if not isinstance(n_modes, (int, np.integer)) or isinstance(n_modes, bool) or n_modes < 1:
        raise InputError(f"n_modes must be an integer >= 1, got {n_modes!r}", field="n_modes")
    opts = _options(options, legacy)
    params = opts.mesh
    eigensolver, sigma, export = opts.eigensolver, opts.sigma, opts.export
    _check_load(load)
    t_all = time.perf_counter()
    sm, mesh_time = _get_mesh(design, params, sm, opts.use_cache, opts.cache_dir, opts.verbose)
    system, reused = _assemble_once(sm, design, params.rods)
    t0 = time.perf_counter()
    Kff = system.K[system.free][:, system.free]
    Mff = system.M[system.free][:, system.free]
    solver = eigensolver
    if solver == "auto":
        solver = "shift-invert" if system.dofs <= DIRECT_DOF_LIMIT else "lobpcg"
    extra: dict = {}
    if solver in _FACTOR_OF:
        sig = DEFAULT_SIGMA if sigma is None else float(sigma)
        freqs, vecs, lu_info = lowest_modes_factorised(Kff, Mff, int(n_modes), sigma=sig,
                                                       factor=_FACTOR_OF[solver])
        extra["sigma_rad2_s2"] = sig
        extra["factorisation"] = lu_info
        extra["eigen_factor"] = lu_info["factor"]
        solver = "shift-invert"
    else:
        freqs, vecs, info = lowest_modes_lobpcg(Kff, Mff, int(n_modes), near_null=system.near_null_space(system.free),
                                                tol=opts.lobpcg_tol)
        extra["lobpcg"] = info
    t_solve = time.perf_counter() - t0
    full = np.zeros((system.K.shape[0], vecs.shape[1]))
    full[system.free] = vecs
    # canonical basis of each degenerate pair: the first mode moves the tip along x only
    tip_x = sp.csr_matrix(([1.0], ([0], [system.centre_dofs[-1][0]])), shape=(1, full.shape[0]))
    pairs = [(k, j) for k, j in degenerate_clusters(freqs, DEGENERATE_GAP, max_size=2) if np.any(tip_x @ full[:, k:j])]
    full = align_degenerate_modes(freqs, full, tip_x, rtol=DEGENERATE_GAP, max_size=2)
    n_rotated = len(pairs)
    shapes, labels = [], []
    r_rim = float(np.mean(system.rim_x))
    for k in range(vecs.shape[1]):
        disp = full[system.centre_dofs, k]
        rot_z = (full[system.rim_dofs[:, 1], k] - disp[:, 1]) / system.rim_x
        rot = np.column_stack([np.zeros_like(rot_z), np.zeros_like(rot_z), rot_z])
        labels.append(label_mode(disp, rot, radius_m=r_rim))
        shapes.append(normalise_shape(disp))
    details = _common_details(sm, params.to_dict(), params.rods, system, mesh_time, t_solve, solver, reused)
    details.update(extra)
    details["eigensolver"] = solver
    details["aligned_degenerate_pairs"] = n_rotated
    if export:
        from meshes.io import export_vtu

        pdata = {f"mode_{k + 1}_{freqs[k]:.4g}Hz": system.field_on_nodes(full[:, k]) for k in range(len(freqs))}
        export_vtu(export, sm, point_data=pdata, cell_data={k: system.materials[k] for k in ("E", "nu", "rho")})
        details["export"] = str(export)
    return ModalResult(model="solid", frequencies_hz=np.asarray(freqs), mode_shapes=np.array(shapes),
                       dofs=system.dofs, wall_time_s=time.perf_counter() - t_all, labels=tuple(labels),
                       details=details)

"""``solve_modes`` and ``simulate`` of the rods reference: its dynamics on the director model.

The director model (:mod:`.director`) discretises the same rods as the statics with
``RodsOptions.dyn_elements_per_spacing`` elements per disk spacing (second order), adds the
inertia of the disks, the core and the rods (with their sliding), and is linearised about
its own static equilibrium (:mod:`.linearise`) or integrated in time (:mod:`.transient`).

The actuator (``RodsOptions.rod_control``): ``"force"`` (default) keeps each rod's tension T
a dead load of the actuator behind the base guide, so a rod slides freely in and out at
constant T; ``"displacement"`` holds each rod's length in front of the plate at its
equilibrium value (a position-controlled actuator), so its tension varies.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from vp_model.design import RobotDesign
from vp_model.loadcase import BoundLoad, LoadCase, bind
from vp_model.results import (
    ConvergenceError,
    InputError,
    ModalResult,
    align_degenerate_modes,
    mode_labels,
    normalise_shape,
)

from .director import DirectorRods
from .layout import build_layout
from .linearise import frame_rotation, mass_matrix, modes_about
from .options import RodsOptions
from .solve import _planar_decision

__all__ = ["equilibrium", "solve_modes"]

#: relative size of an imaginary part (or a negative real part) of an eigenvalue, against the
#: largest |eigenvalue| found, above which it is not round-off
EIG_TOL = 1e-7


def _check(design, o):
    if not isinstance(design, RobotDesign):
        raise InputError(f"design must be a RobotDesign, got {type(design).__name__}", field="design")
    o = RodsOptions() if o is None else o
    if not isinstance(o, RodsOptions):
        raise InputError(f"options must be a RodsOptions, got {type(o).__name__}", field="options")
    if o.mu > 0:
        raise InputError(
            f"RodsOptions.mu = {o.mu}: the rods reference's modes and transients are frictionless "
            "(a linearisation has no Coulomb friction; the transient does not model stick-slip); use mu = 0",
            field="mu",
        )
    if o.tension_at != "actuator":
        raise InputError(
            "RodsOptions.tension_at='plate' is a statics reading only; the dynamics take T at the actuator",
            field="tension_at",
        )
    return o


def equilibrium(design: RobotDesign, load: BoundLoad, o: RodsOptions, *, tensions: bool = True):
    """(director model, state v, info) at the static equilibrium of the director model.

    ``tensions=False``: the zero-tension equilibrium under the load's gravity (the start of the
    paper's actuated runs).  Raises :class:`ConvergenceError` (iterations, residual) if Newton
    fails: a frequency about a non-equilibrium is meaningless.
    """
    if not tensions:
        load = load.without_tensions()
    lay = build_layout(design, load, False)
    tied = o.holes == "tied"
    N = o.dyn_elements_per_spacing
    model = DirectorRods(lay, tied=tied, n_el=N, actuator_mass_kg=o.actuator_mass_kg)
    v, ok, iters, res, msg, attempts = model.solve(o.tol, o.max_iterations, o.continuation_steps)
    if not ok:
        raise ConvergenceError(f"rods reference (director model) static start: {msg}", iterations=iters, residual=res)
    info = {"iterations": iters, "residual": res, "message": msg}
    if o.rod_control == "displacement":
        held = model.rod_lengths(v)
        dm = DirectorRods(
            lay, tied=tied, n_el=N, rod_control="displacement", actuator_mass_kg=o.actuator_mass_kg, held_lengths_m=held
        )
        v2 = np.zeros(dm.n)
        v2[: model.n] = v
        for r, m in dm.length_mult.items():
            v2[m] = lay.tension[r]
        model, v = dm, v2
        res2 = float(np.max(np.abs(model.residual(v) * model.row_scale)))
        if res2 > 100 * o.tol:
            raise ConvergenceError(
                f"rods reference: the held-length state is not in equilibrium (residual {res2:.3e} m)",
                iterations=iters,
                residual=res2,
            )
    return model, v, info


def _m_orthonormal_clusters(freqs, X, M):
    """Eigenvectors scaled to unit modal mass, and each repeated-frequency cluster made
    M-orthonormal (an Arnoldi basis of a degenerate pair is not), so that aligning a cluster
    (:func:`~vp_model.results.align_degenerate_modes`) rotates an orthonormal pair."""
    from vp_model.results import degenerate_clusters

    X = np.array(X, dtype=float)
    npr = M.shape[0]
    for k in range(X.shape[1]):
        m = float(X[:npr, k] @ (M @ X[:npr, k]))
        if m > 0:
            X[:, k] /= np.sqrt(m)
    for k, j in degenerate_clusters(freqs, 1e-6):
        V = X[:, k:j]
        G = V[:npr].T @ (M @ V[:npr])
        w, U = np.linalg.eigh(G)
        if np.all(w > 0):
            X[:, k:j] = V @ (U / np.sqrt(w)) @ U.T
    return X


def _spatial_view(model, v) -> dict:
    """How to read disk displacements / rotations and the static tip from a director-model vector."""
    st = model.stations
    D0 = v[model.D0[st]]
    sel = sp.csr_matrix((np.ones(st.size), (np.arange(st.size), model.P0[st, 0])), shape=(st.size, model.n))
    return {
        "disp": lambda x: x[model.P0[st]],
        "rot": lambda x: frame_rotation(D0, x[model.D0[st]]),
        "x_selector": sel,
        "tip": v[model.P0[st[-1]]],
    }


def _planar_system(design, load, o):
    """(model, v, info, M, view) of the planar path: the energy method and its own mass."""
    from .energy_planar import PlanarEnergy
    from .planar_dynamics import planar_mass_matrix

    if o.rod_control != "force":
        raise InputError(
            "RodsOptions.planar=True supports rod_control='force' only; use planar=None (the spatial model)",
            field="rod_control",
        )
    lay = build_layout(design, load, True)
    pe = PlanarEnergy(lay, tied=o.holes == "tied", actuator=True, n_el=o.dyn_elements_per_spacing)
    v, ok, iters, res, msg, _ = pe.solve(o.tol, o.max_iterations, o.continuation_steps)
    if not ok:
        raise ConvergenceError(
            f"rods reference (planar energy method) static start: {msg}", iterations=iters, residual=res
        )
    M = planar_mass_matrix(pe, v, design, o.actuator_mass_kg)
    st = np.arange(1, lay.n_disks + 1) * pe.N
    X, Z, TH = pe.X[0][st], pe.Z[0][st], pe.TH[0][st]

    def disp(x):
        out = np.zeros((st.size, 3))
        out[:, 0], out[:, 2] = x[X], x[Z]
        return out

    def rot(x):
        out = np.zeros((st.size, 3))
        out[:, 1] = x[TH]
        return out

    sel = sp.csr_matrix((np.ones(st.size), (np.arange(st.size), X)), shape=(st.size, pe.n))
    tip = np.array([v[X[-1]], 0.0, v[Z[-1]]])
    info = {"iterations": iters, "residual": res, "message": msg}
    return pe, v, info, M, {"disp": disp, "rot": rot, "x_selector": sel, "tip": tip}


def solve_modes(
    design: RobotDesign,
    load: LoadCase | BoundLoad | None = None,
    n_modes: int = 6,
    options: RodsOptions | None = None,
) -> ModalResult:
    """Natural modes of the rods reference about its static equilibrium under ``load``.

    The equilibrium is the director model's (tensions and gravity of ``load``); the stiffness
    is the Hessian of the Lagrangian there (elastic, gravity, the tensions' dead load and the
    constraints' prestress), the mass that of the disks, core and rods including the rods'
    axial sliding (:mod:`.director`).  ``details["stable"]`` is False when any eigenvalue is
    negative (divergence) or complex (flutter); those modes are listed in
    ``details["unstable_modes"]`` with their growth rate (1/s) and are not given as
    frequencies (their ``frequencies_hz`` entries are NaN).

    ``options.planar=True`` on a planar case: the in-plane modes only, from the independent
    planar energy method with its own mass (:mod:`.planar_dynamics`); otherwise (default) the
    spatial director model, all modes (about a bent pose the lowest is often out of plane).
    """
    t0 = time.perf_counter()
    o = _check(design, options)
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise InputError(f"n_modes must be an integer >= 1, got {n_modes!r}", field="n_modes")
    load = bind(load, design)
    planar = o.planar is True and _planar_decision(design, load, o)
    # the degrees of freedom, before any solve: unknowns minus constraints of the model to be built
    if planar:
        from .energy_planar import PlanarEnergy

        probe = PlanarEnergy(
            build_layout(design, load, True), tied=o.holes == "tied", actuator=True, n_el=o.dyn_elements_per_spacing
        )
    else:
        probe = DirectorRods(build_layout(design, load, False), tied=o.holes == "tied", n_el=o.dyn_elements_per_spacing)
    n_dof = 2 * probe.n_primal - probe.n - (len(design.rods) if o.rod_control == "displacement" else 0)
    if n_modes > n_dof - 2:
        raise InputError(
            f"n_modes = {n_modes}: the {'planar' if planar else 'director'} model at "
            f"{o.dyn_elements_per_spacing} elements per spacing has {n_dof} degrees of freedom; "
            f"ask for at most {n_dof - 2} (or raise dyn_elements_per_spacing)",
            field="n_modes",
        )
    if planar:
        model, v, info, M, view = _planar_system(design, load, o)
    else:
        model, v, info = equilibrium(design, load, o)
        M = mass_matrix(model, v, design)
        view = _spatial_view(model, v)
    n_dof = model.n_primal - model.n + model.n_primal  # primal unknowns minus constraints
    lam, vec = modes_about(model, v, M, n_modes + 2)
    lam, vec = lam[:n_modes], vec[:, :n_modes]
    scale = float(np.max(np.abs(lam)))
    unstable = []
    freqs = np.full(n_modes, np.nan)
    for k, ev in enumerate(lam):
        if abs(ev.imag) > EIG_TOL * scale:
            kind, growth = "flutter (complex pair)", float(np.abs(np.sqrt(complex(ev)).imag))
        elif ev.real < -EIG_TOL * scale:
            kind, growth = "divergence (negative stiffness)", float(np.sqrt(-ev.real))
        else:
            freqs[k] = np.sqrt(max(ev.real, 0.0)) / (2 * np.pi)
            continue
        unstable.append(
            {
                "mode": k + 1,
                "kind": kind,
                "eigenvalue_rad2_s2": [float(ev.real), float(ev.imag)],
                "growth_rate_per_s": growth,
            }
        )
    X = np.real(vec * np.exp(-1j * np.angle(vec[np.argmax(np.abs(vec), axis=0), np.arange(vec.shape[1])])))
    # canonical basis for repeated (bending pair) frequencies: the most x content at the disks first
    fkey = np.where(np.isfinite(freqs), freqs, -1.0)
    X = _m_orthonormal_clusters(fkey, X, M)
    X = align_degenerate_modes(fkey, X, view["x_selector"])
    shapes, rots = [], []
    for k in range(n_modes):
        disp, rot = view["disp"](X[:, k]), view["rot"](X[:, k])
        s = float(np.linalg.norm(disp, axis=1).max())
        shapes.append(normalise_shape(disp) if s > 0 else disp)
        rots.append(rot / s if s > 0 else rot)
    radius = max((seg.disk.radius_m if seg.disk is not None else seg.core.diameter_m / 2) for seg in design.segments)
    labels = mode_labels(np.array(shapes), np.array(rots), radius_m=radius)
    details = {
        "stable": not unstable,
        "unstable_modes": unstable,
        "eigenvalues_rad2_s2": [[float(e.real), float(e.imag)] for e in lam],
        "holes": o.holes,
        "rod_control": o.rod_control,
        "tension_reading": "dead load of the actuator behind the base guide"
        if o.rod_control == "force"
        else "rod length in front of the plate held (position-controlled actuator)",
        "elements_per_spacing": o.dyn_elements_per_spacing,
        "path": "planar" if planar else "spatial",
        "modes_found": "in-plane (x-z) modes only" if planar else "all",
        "static_tip_m": view["tip"].tolist(),
        "static_start": info,
        "mode_rotations_rad": np.array(rots),
        "classification_radius_m": radius,
        "eigensolver": "ARPACK shift-invert on the bordered (KKT) pencil, SuperLU",
        "formulation": "planar energy method with its own mass (fea_reference.rods.planar_dynamics)"
        if planar
        else "director model of the multi-backbone rods (fea_reference.rods.director)",
    }
    return ModalResult(
        model="rods",
        frequencies_hz=freqs,
        mode_shapes=np.array(shapes),
        dofs=int(n_dof),
        wall_time_s=time.perf_counter() - t0,
        labels=labels,
        details=details,
        stable=not unstable,
        unstable_modes=tuple(unstable),
    )

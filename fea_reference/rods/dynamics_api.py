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
    """
    t0 = time.perf_counter()
    o = _check(design, options)
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise InputError(f"n_modes must be an integer >= 1, got {n_modes!r}", field="n_modes")
    load = bind(load, design)
    model, v, info = equilibrium(design, load, o)
    M = mass_matrix(model, v, design)
    n_dof = model.n_primal - model.n + model.n_primal  # primal unknowns minus constraints
    if n_modes > n_dof - 2:
        raise InputError(
            f"n_modes = {n_modes}: the director model at {o.dyn_elements_per_spacing} elements per spacing "
            f"has {n_dof} degrees of freedom; ask for at most {n_dof - 2} (or raise dyn_elements_per_spacing)",
            field="n_modes",
        )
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
    st = model.stations
    # canonical basis for repeated (bending pair) frequencies: the most x content at the disks first
    import scipy.sparse as sp

    sel = sp.csr_matrix((np.ones(st.size), (np.arange(st.size), model.P0[st, 0])), shape=(st.size, model.n))
    X = align_degenerate_modes(np.where(np.isfinite(freqs), freqs, -1.0), X, sel)
    D0 = v[model.D0[st]]
    shapes, rots = [], []
    for k in range(n_modes):
        disp = X[model.P0[st], k]
        rot = frame_rotation(D0, X[model.D0[st], k])
        s = float(np.linalg.norm(disp, axis=1).max())
        shapes.append(normalise_shape(disp) if s > 0 else disp)
        rots.append(rot / s if s > 0 else rot)
    radius = max((seg.disk.radius_m if seg.disk is not None else seg.core.diameter_m / 2) for seg in design.segments)
    labels = mode_labels(np.array(shapes), np.array(rots), radius_m=radius)
    static = model.state(v)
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
        "path": "spatial",
        "static_tip_m": static["disk_p"][-1].tolist(),
        "static_start": info,
        "mode_rotations_rad": np.array(rots),
        "classification_radius_m": radius,
        "eigensolver": "ARPACK shift-invert on the bordered (KKT) pencil, SuperLU",
        "model": "director model of the multi-backbone rods (fea_reference.rods.director)",
    }
    return ModalResult(
        model="rods",
        frequencies_hz=freqs,
        mode_shapes=np.array(shapes),
        dofs=int(n_dof),
        wall_time_s=time.perf_counter() - t0,
        labels=labels,
        details=details,
    )

"""The linearisation's result and its coupled-contact route (:mod:`vp_model.dynamics.modes`).

:class:`Linearisation` holds M, C, K of the free unknowns about the rest state (Eq. (53)
linearised: M q-ddot + C q-dot + K q = 0) and the disks' partial velocities for the mode
shapes; :func:`linearise_coupled` is the coupled contact's linearisation (massless quasi-static
rods condensed onto the core, :mod:`vp_model.coupled.dynamics`), with the core's twist when
``torsion`` (the rest state's twist from the coupled statics, then Newton in 3 S coordinates:
:func:`vp_model.dynamics.modes_twist.settle`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..kinematics import as_coordinates, chain_kinematics, partial_velocity_matrices
from ..loadcase import BoundLoad
from ..model import cached_model
from ..newton import complex_step_jacobian, complex_step_lanes
from ..options import VPOptions
from ..results import ConvergenceError, InputError
from ..statics.solve import solve_static

__all__ = ["Linearisation", "linearise_coupled", "rest_coordinates", "assemble"]


@dataclass(frozen=True, eq=False)
class Linearisation:
    """M, C, K (n x n) of the free unknowns about the rest state ``q_eq`` (S, 2) ((S, 3) with torsion)."""

    q_eq: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    planar: bool
    #: Disk partial velocities (n_disks, 3, n): disk displacement per unit coordinate.
    V_disks: np.ndarray
    #: max |K - K^T| / max |K|.
    asymmetry: float
    static_message: str = ""
    #: Disk partial angular velocities (n_disks, 3, n) (rotation per unit coordinate), base frame.
    W_disks: np.ndarray | None = None
    #: Does q carry the twist tau (3 S coordinates)?
    torsion: bool = False
    #: Anything to say about the linearisation (e.g. a torsion fallback), one sentence each.
    notes: tuple = ()
    #: Disk partial angular velocities (n_disks, 3, n) (rotation per unit coordinate), base frame.
    W_disks: np.ndarray | None = None
    #: Does q carry the twist tau (3 S coordinates)?
    torsion: bool = False
    #: Anything to say about the linearisation (e.g. a torsion fallback), one sentence each.
    notes: tuple = ()


def rest_coordinates(q_eq, S: int, torsion: bool) -> np.ndarray:
    """A given or solved rest state as (S, 2), or (S, 3) with torsion (zero twist when not given)."""
    try:
        q = as_coordinates(np.asarray(q_eq, dtype=float), S)
    except ValueError as exc:
        raise InputError(f"q_eq: {exc}", field="q_eq") from None
    if q.shape[-1] == 3 and not torsion:
        raise InputError("q_eq (S, 3) carries a twist but this linearisation is torsion-free (S, 2)", field="q_eq")
    if torsion and q.shape[-1] == 2:
        q = np.concatenate([q, np.zeros((S, 1))], -1)
    return np.array(q.reshape(S, -1))


def assemble(fr, q_eq, M, C, K, planar: bool, msg: str, torsion: bool, notes=()) -> Linearisation:
    """The :class:`Linearisation` with the disks' partial velocities at ``q_eq``."""
    V, W = partial_velocity_matrices(chain_kinematics(q_eq, fr.lengths_m))
    Vd, Wd = V[fr.disk_frames], W[fr.disk_frames]
    if planar:
        Vd, Wd = Vd[..., 0::2], Wd[..., 0::2]
    asym = float(np.max(np.abs(K - K.T)) / max(np.max(np.abs(K)), 1e-300))
    return Linearisation(
        q_eq=q_eq, M=M, C=C, K=K, planar=planar, V_disks=Vd, asymmetry=asym, static_message=msg, W_disks=Wd,
        torsion=torsion, notes=tuple(notes),
    )  # fmt: skip


def linearise_coupled(
    design, load: BoundLoad, opts: VPOptions, planar: bool, q_eq, external=None, torsion: bool = False
) -> Linearisation:
    from ..coupled.dynamics import coupled_dynamics
    from .modes_twist import rest_state, settle

    torsion = bool(torsion) and not planar
    opts = replace(opts, planar=planar, torsion=torsion)
    rest = replace(opts, friction=replace(opts.friction, mu=0.0))  # rest state: friction off (Eq. (45))
    model = cached_model(design, opts.subsegments, opts.lumping)
    fr = model.frames
    msg = "given"
    if q_eq is None:
        st = solve_static(design, load, rest)
        if not st.converged:
            raise ConvergenceError(f"rest state for the linearisation: {st.message}", st.iterations, st.residual)
        q_eq, msg = rest_state(st, fr.n_frames, torsion)
    q_eq = rest_coordinates(q_eq, fr.n_frames, torsion)
    sysd = coupled_dynamics(design, opts, model, load.tensions, load.gravity, planar, True, False, external)
    x = sysd.free(q_eq)
    n = x.size

    def matrices(x):
        K = -complex_step_jacobian(sysd.forcing(complex_step_lanes(x), np.zeros((n, n))))
        C = -complex_step_jacobian(sysd.forcing(np.broadcast_to(x, (n, n)), complex_step_lanes(np.zeros(n))))
        return K, C, sysd.mass_matrix(x)

    if torsion:
        x, (K, C, M), settled = settle(sysd, x, matrices)
        q_eq, msg = sysd.full_q(x), f"{msg}; {settled}"
    else:
        K, C, M = matrices(x)
    return assemble(fr, q_eq, M, C, K, planar, msg, torsion)

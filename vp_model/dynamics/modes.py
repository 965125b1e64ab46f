"""Natural frequencies of the VP model: linearisation and the paper's FFT route (Sec. 6.5).

Linearisation
-------------
About a rest state q_e of the dynamic model (V_wgt(q_e, 0) = 0)::

    M q-ddot + C q-dot + K q = 0,   K = -dV_wgt/dq,  C = -dV_wgt/dq-dot,  M = M_wgt(q_e)

with K and C exact by the complex step (every term is analytic, see :mod:`vp_model.dynamics.simulation`).
The velocity terms of V_wgt are quadratic in q-dot, so they add nothing to K or C; C comes
only from friction inside its saturation band (Eq. (45): sat(d-dot/d_sat) = d-dot/d_sat,
a viscous damper).  Undamped natural frequencies solve K phi = omega^2 M phi
(:func:`scipy.linalg.eigh` on the symmetric part of K; the asymmetry is reported); the
damped eigenvalues of the state matrix give damping ratios.

Rest state: Eq. (45) makes friction vanish at zero sliding velocity, so the dynamic model
comes to rest at the static equilibrium *without* friction (contact forces kept).  That is
the state linearised about; the static model's equilibrium with the sign rule sgn(d) is not
an equilibrium of the dynamic model when mu > 0.

Mode shapes are disk displacements per unit modal coordinate, u_d = V_d phi (V_d the
partial linear velocities of the disk frames), normalised to unit maximum displacement.

FFT route (Sec. 6.5)
--------------------
:func:`fft_peak` and :class:`FFTPeak` (the FFT of a simulated free response) live in
:mod:`vp_model.dynamics.spectrum` and are importable from here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from .. import backend as _backend
from ..contact import Friction
from ..design import RobotDesign
from ..kinematics import chain_kinematics, partial_velocity_matrices
from ..loadcase import BoundLoad, LoadCase, bind
from ..lumping import Lumping
from ..model import cached_model
from ..newton import complex_step_jacobian, complex_step_lanes
from ..options import VPOptions
from ..results import ConvergenceError, InputError, ModalResult, mode_labels, normalise_shape
from ..statics.solve import solve_static
from .spectrum import FFTPeak, fft_peak
from .system import VPDynamics

__all__ = ["Linearisation", "linearise", "solve_modes", "vp_modes", "FFTPeak", "fft_peak", "mode_labels"]
#: Share of a mode's squared disk displacement in one direction to call it bending in it.
#: Relative asymmetry of K up to which the symmetric eigensolver is used.
_SYMMETRY_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Linearisation:
    """M, C, K (n x n) of the free unknowns about the rest state ``q_eq`` (S, 2)."""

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


def linearise(
    design: RobotDesign,
    load: BoundLoad | LoadCase | None = None,
    *,
    subsegments: int = 1,
    lumping: Lumping | None = None,
    friction: Friction | None = None,
    planar: bool = False,
    q_eq=None,
    coupled: VPOptions | None = None,
    backend: str = "auto",
) -> Linearisation:
    """Linearise the dynamic model about its rest state for ``load`` (see the module text).

    ``planar=False`` (default) keeps both bending planes (2 S unknowns), so in- and
    out-of-plane modes are found; ``q_eq`` (S, 2) overrides the equilibrium solve.
    ``coupled``: the options of the coupled contact (``contact="coupled"``): rest state from its
    statics, massless quasi-static rods condensed onto the core (:mod:`vp_model.coupled.dynamics`).
    ``backend``: :mod:`vp_model.backend` (``coupled`` carries its own).
    """
    load = bind(load, design)  # a no-op on the bound load of solve_modes
    if coupled is not None:
        return _linearise_coupled(design, load, coupled, planar, q_eq)
    lumping = lumping or Lumping()
    friction = friction or Friction()
    model = cached_model(design, subsegments, lumping)
    fr = model.frames
    msg = "given"
    if q_eq is None:
        st = solve_static(
            design,
            load,
            contact="paper",
            subsegments=subsegments,
            lumping=lumping,
            friction=replace(friction, mu=0.0),
            planar=None if not planar else True,
            backend=backend,
        )
        if not st.converged:
            raise ConvergenceError(f"rest state for the linearisation: {st.message}", st.iterations, st.residual)
        q_eq = np.array(st.curvatures_per_m, dtype=float)
        msg = st.message
    q_eq = np.asarray(q_eq, dtype=float).reshape(fr.n_frames, 2)
    # no mass check: a singular M_wgt (massless frames) is handled by vp_modes
    sysd = VPDynamics(model, load.tensions, load.gravity, friction, planar=planar, check_mass=False, backend=backend)
    x = sysd.free(q_eq)
    n = x.size
    T = load.tensions
    # q-dot enters V_wgt quadratically (bias accelerations, gyroscopic moments) except through
    # friction, so at q-dot = 0 the damping C is exactly zero without friction or tension
    rates = bool(friction.mu > 0 and np.any(T))
    if sysd.kernel is not None and hasattr(sysd.kernel, "forcing_jacobian") and sysd.kernel.supports(T):
        # the compiled spatial terms: one complex lane per unknown, no solve by M (equal to the
        # numpy path below to 1e-13; at 16 subsegments about 3 s instead of 11-18 s)
        M, dV = sysd.kernel.forcing_jacobian(np.concatenate([x, np.zeros(n)]), T, rates)
        K, C = -dV[:, :n], -dV[:, n:]
    else:
        K = -complex_step_jacobian(sysd.forcing(complex_step_lanes(x), np.zeros((n, n))))
        C = (
            -complex_step_jacobian(sysd.forcing(np.broadcast_to(x, (n, n)), complex_step_lanes(np.zeros(n))))
            if rates
            else np.zeros((n, n))
        )
        M = sysd.mass_matrix(x)
    kin = chain_kinematics(q_eq, fr.lengths_m)
    V, _ = partial_velocity_matrices(kin)
    Vd = V[fr.disk_frames]
    if planar:
        Vd = Vd[..., 0::2]
    asym = float(np.max(np.abs(K - K.T)) / max(np.max(np.abs(K)), 1e-300))
    return Linearisation(q_eq=q_eq, M=M, C=C, K=K, planar=planar, V_disks=Vd, asymmetry=asym, static_message=msg)


def _linearise_coupled(design, load: BoundLoad, opts: VPOptions, planar: bool, q_eq) -> Linearisation:
    from ..coupled.dynamics import coupled_dynamics

    opts = replace(opts, planar=planar)
    rest = replace(opts, friction=replace(opts.friction, mu=0.0))  # rest state: friction off (Eq. (45))
    model = cached_model(design, opts.subsegments, opts.lumping)
    fr = model.frames
    msg = "given"
    if q_eq is None:
        st = solve_static(design, load, rest)
        if not st.converged:
            raise ConvergenceError(f"rest state for the linearisation: {st.message}", st.iterations, st.residual)
        q_eq = np.array(st.curvatures_per_m, dtype=float)
        msg = st.message
    q_eq = np.asarray(q_eq, dtype=float).reshape(fr.n_frames, 2)
    sysd = coupled_dynamics(design, opts, model, load.tensions, load.gravity, planar, check_mass=False)
    x = sysd.free(q_eq)
    n = x.size
    K = -complex_step_jacobian(sysd.forcing(complex_step_lanes(x), np.zeros((n, n))))
    C = -complex_step_jacobian(sysd.forcing(np.broadcast_to(x, (n, n)), complex_step_lanes(np.zeros(n))))
    M = sysd.mass_matrix(x)
    V, _ = partial_velocity_matrices(chain_kinematics(q_eq, fr.lengths_m))
    Vd = V[fr.disk_frames]
    if planar:
        Vd = Vd[..., 0::2]
    asym = float(np.max(np.abs(K - K.T)) / max(np.max(np.abs(K)), 1e-300))
    return Linearisation(q_eq=q_eq, M=M, C=C, K=K, planar=planar, V_disks=Vd, asymmetry=asym, static_message=msg)


def _positive_definite(M: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(0.5 * (M + M.T))
    except np.linalg.LinAlgError:
        return False
    w = np.linalg.eigvalsh(0.5 * (M + M.T))
    return bool(w[0] > 1e-10 * w[-1])


def solve_modes(
    design: RobotDesign, load: LoadCase | None = None, n_modes: int = 6, options: VPOptions | None = None, **overrides
) -> ModalResult:
    """Lowest ``n_modes`` natural frequencies (Hz) and disk mode shapes of the VP model.

    ``options`` (:class:`VPOptions`; the fields as keywords override it): subsegments,
    lumping, friction (its damping inside the saturation band is reported), planar (``None``
    and ``False``: both bending planes).  Massless frames (``wire="paper"`` with subsegments
    > 1: M_wgt singular) are handled by solving M x = K x / omega^2 and dropping the
    infinite-frequency directions; tensioned loads (K asymmetric) by the general eigensolver.
    """
    opts = VPOptions.resolve(options, **overrides)
    return _modes(design, bind(load, design), n_modes, opts)


def vp_modes(
    design: RobotDesign,
    load: LoadCase | None = None,
    n_modes: int = 6,
    *,
    subsegments: int = 1,
    lumping: Lumping | None = None,
    friction: Friction | None = None,
    planar: bool = False,
    **fields,
) -> ModalResult:
    """:func:`solve_modes` with the model options as keywords (the original call style); ``fields``:
    any other :class:`VPOptions` field (``contact="paper"``), defaults as ``VPOptions()``."""
    opts = VPOptions.resolve(
        None, subsegments=subsegments, lumping=lumping, friction=friction, planar=bool(planar), **fields
    )
    return _modes(design, bind(load, design), n_modes, opts)


def _modes(design: RobotDesign, load: BoundLoad, n_modes: int, opts: VPOptions) -> ModalResult:
    t0 = time.perf_counter()
    if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
        raise InputError(f"n_modes must be an integer >= 1, got {n_modes!r}", field="n_modes")
    planar = opts.modes_planar()
    subsegments = opts.subsegments
    lin = linearise(
        design,
        load,
        subsegments=subsegments,
        lumping=opts.lumping,
        friction=opts.friction,
        planar=planar,
        coupled=opts if opts.contact == "coupled" else None,
        backend=opts.backend,
    )
    n = lin.M.shape[0]
    k = min(int(n_modes), n)
    mass_pd = _positive_definite(lin.M)
    if lin.asymmetry <= _SYMMETRY_TOL and mass_pd:
        w2, phi = scipy.linalg.eigh(0.5 * (lin.K + lin.K.T), lin.M)
        solver = "scipy.linalg.eigh (K symmetric)"
    elif lin.asymmetry <= _SYMMETRY_TOL:
        # massless intermediate frames (wire="paper" with subsegments > 1): M is singular, so
        # solve M x = (1/omega^2) K x (K positive definite at a stable equilibrium); the
        # massless directions have 1/omega^2 = 0 (infinite frequency) and are dropped
        Ks = 0.5 * (lin.K + lin.K.T)
        inv_w2, phi = scipy.linalg.eigh(0.5 * (lin.M + lin.M.T), Ks)
        order = np.argsort(-inv_w2)
        inv_w2, phi = inv_w2[order], phi[:, order]
        keep = inv_w2 > 1e-12 * inv_w2[0]
        k = min(k, int(np.count_nonzero(keep)))
        w2 = 1.0 / inv_w2[:k]
        phi = phi[:, :k]
        solver = (
            "scipy.linalg.eigh(M, K) (M singular: massless frames; "
            f"{n - int(np.count_nonzero(keep))} infinite-frequency modes dropped)"
        )
    else:
        # tensioned rods: the contact forces are not derivable from a potential and K is
        # not symmetric; solve the general problem and keep the real parts
        lam, vec = scipy.linalg.eig(lin.K, lin.M)
        order = np.argsort(np.real(lam))
        w2, phi = np.real(lam[order]), np.real(vec[:, order])
        solver = f"scipy.linalg.eig (K asymmetric, {lin.asymmetry:.2e}; real parts)"
    w2, phi = w2[:k], phi[:, :k]
    freqs = np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi)
    shapes = np.einsum("dcn,nm->mdc", lin.V_disks, phi)
    for m in range(k):
        shapes[m] = normalise_shape(shapes[m], by="component")
    # damped eigenvalues of the state matrix (friction inside the saturation band)
    lam = None
    if np.any(lin.C) and mass_pd:
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(lin.M, lin.K), -np.linalg.solve(lin.M, lin.C)]])
        lam = np.linalg.eigvals(A)
    damping = []
    if lam is not None:
        lam = lam[np.imag(lam) > 0]
        lam = lam[np.argsort(np.abs(lam))][:k]
        damping = [
            {"frequency_hz": float(np.abs(z) / (2 * np.pi)), "damping_ratio": float(-np.real(z) / np.abs(z))}
            for z in lam
        ]
    wall = time.perf_counter() - t0
    fr = opts.lumping
    details = {
        "subsegments": subsegments,
        "lumping": fr.describe(),
        "planar": planar,
        "rest_state": "static equilibrium with friction off (the dynamic model's rest state, Eq. (45))",
        "rest_state_solve": lin.static_message,
        "beta_eq": lin.q_eq[:, 0],
        "gamma_eq": lin.q_eq[:, 1],
        "stiffness_asymmetry": lin.asymmetry,
        "omega2_rad2_s2": w2,
        "damped_modes": damping,
        "load_case": load.label(),
        "method": f"linearisation: K = -dV_wgt/dq (complex step), M = M_wgt, {solver}",
        "contact": opts.contact,
    }
    return ModalResult(
        model="vp",
        frequencies_hz=freqs,
        mode_shapes=shapes,
        dofs=n,
        wall_time_s=wall,
        labels=mode_labels(shapes),
        details=details,
        backend=_backend.record(opts.backend, _backend.resolve(opts.backend)),
    )

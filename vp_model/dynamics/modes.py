"""Natural frequencies of the VP model: linearisation and the paper's FFT route (Sec. 6.5).

Linearisation
-------------
About a rest state q_e of the dynamic model (V_wgt(q_e, 0) = 0)::

    M q-ddot + C q-dot + K q = 0,   K = -dV_wgt/dq,  C = -dV_wgt/dq-dot,  M = M_wgt(q_e)

with K and C exact by the complex step (every term is analytic, see :mod:`vp_model.dynamics.simulation`).
The velocity terms of V_wgt are quadratic in q-dot, so they add nothing to K or C; C comes
only from friction inside its saturation band (Eq. (45): sat(d-dot/d_sat) = d-dot/d_sat,
a viscous damper).  Undamped natural frequencies solve K phi = omega^2 M phi (symmetric K:
:func:`scipy.linalg.eigh`; the paper contact under tension is not derived from a potential, its
K is asymmetric: the general eigensolver, complex eigenvalues kept); the damped eigenvalues of
the state matrix give damping ratios.

Stability (``ModalResult.stable``, ``unstable_modes``): every finite eigenvalue omega^2 is
classified by the rods reference's rule (:func:`classify_spectrum`): complex (flutter, growth
|Im sqrt(omega^2)|) or negative (divergence, growth sqrt(-omega^2)), and with friction a damped
eigenvalue with Re s > 0 (negative damping); those modes' frequencies are NaN, never the real
part.  Example: the paper contact about rod 2-1 at 5-30 N with gravity has complex pairs
(growth 400-1350 1/s); the coupled contact there is stable.

Rest state: Eq. (45) makes friction vanish at zero sliding velocity, so the dynamic model
comes to rest at the static equilibrium *without* friction (contact forces kept).  That is
the state linearised about; the static model's equilibrium with the sign rule sgn(d) is not
an equilibrium of the dynamic model when mu > 0.

Mode shapes are disk displacements per unit modal coordinate, u_d = V_d phi (V_d the
partial linear velocities of the disk frames), normalised to unit maximum displacement.

Torsion (``VPOptions.torsion``, default on for the spatial modes: :meth:`VPOptions.torsion_for`):
3 S coordinates (beta, gamma, tau), the rest state's twist from the statics or by Newton in 3 S,
the disk rotations and twist shapes in ``details`` (:mod:`vp_model.dynamics.modes_twist`); the
numpy path (the compiled kernels have no twist), for both contacts (the coupled contact's
condensed rods resist the core's twist by bending: :mod:`vp_model.coupled.dynamics`).

FFT route (Sec. 6.5)
--------------------
:func:`fft_peak` and :class:`FFTPeak` (the FFT of a simulated free response) live in
:mod:`vp_model.dynamics.spectrum` and are importable from here.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import scipy.linalg

from .. import backend as _backend
from ..contact import Friction
from ..design import RobotDesign
from ..loadcase import BoundLoad, LoadCase, bind
from ..lumping import Lumping
from ..model import cached_model
from ..newton import complex_step_jacobian, complex_step_lanes
from ..options import VPOptions
from ..results import ConvergenceError, InputError, ModalResult, align_degenerate_modes, mode_labels, normalise_shape
from ..statics.solve import solve_static
from ..tendon_loads import ExternalDrive, modal_backend, planar_known
from .linearisation import Linearisation, assemble, linearise_coupled, rest_coordinates
from .modes_twist import classification_radius, disk_rotations, rest_state, settle
from .spectrum import FFTPeak, fft_peak
from .stability import DIVERGENCE, EIG_TOL, FLUTTER, NEGATIVE_DAMPING, classify_spectrum  # noqa: F401 (re-exported)
from .stability import damped_eigenvalues as _damped
from .stability import negative_damping as _negative_damping
from .stability import positive_definite as _positive_definite
from .system import VPDynamics

__all__ = ["Linearisation", "linearise", "solve_modes", "vp_modes", "max_modes", "classify_spectrum"]
__all__ += ["EIG_TOL", "FFTPeak", "fft_peak", "mode_labels"]
#: Relative asymmetry of K up to which the symmetric eigensolver is used.
_SYMMETRY_TOL = 1e-9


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
    tendon_mu: float = 0.0,
    torsion: bool = False,
) -> Linearisation:
    """Linearise the dynamic model about its rest state for ``load`` (see the module text).

    ``planar=False`` (default) keeps both bending planes (2 S unknowns), so in- and
    out-of-plane modes are found; ``q_eq`` (S, 2) overrides the equilibrium solve.
    ``coupled``: the options of the coupled contact (``contact="coupled"``): rest state from its
    statics, massless quasi-static rods condensed onto the core (:mod:`vp_model.coupled.dynamics`).
    ``backend``: :mod:`vp_model.backend` (``coupled`` carries its own).  Tendons and tip loads
    (:mod:`vp_model.tendons`, eyelet friction ``tendon_mu``) are constant loads of the rest state
    and of the linearised dynamics (their stiffness -T d^2L/dq^2 in K).  ``torsion`` (spatial
    only): 3 S coordinates with the twist (:mod:`vp_model.dynamics.modes_twist`); ``q_eq`` may then
    be (S, 3), or (S, 2) with zero twist before the rest state's Newton.
    """
    load = bind(load, design)  # a no-op on the bound load of solve_modes
    external = ExternalDrive.active_of(load, tendon_mu)
    torsion = bool(torsion) and not planar
    if coupled is not None:
        return linearise_coupled(design, load, coupled, planar, q_eq, external, torsion)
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
            tendon_mu=tendon_mu,
            torsion=torsion,
        )
        if not st.converged:
            raise ConvergenceError(f"rest state for the linearisation: {st.message}", st.iterations, st.residual)
        q_eq, msg = rest_state(st, fr.n_frames, torsion)
    q_eq = rest_coordinates(q_eq, fr.n_frames, torsion)
    # no mass check: a singular M_wgt (massless frames) is handled by vp_modes
    kw = {"planar": planar, "check_mass": False, "backend": backend, "external": external, "torsion": torsion}
    sysd = VPDynamics(model, load.tensions, load.gravity, friction, **kw)
    x = sysd.free(q_eq)
    n = x.size
    T = load.tensions
    # q-dot enters V_wgt quadratically (bias accelerations, gyroscopic moments) except through
    # friction, so at q-dot = 0 the damping C is exactly zero without friction or tension
    rates = bool(friction.mu > 0 and np.any(T))

    def matrices(x):
        if sysd.kernel is not None and hasattr(sysd.kernel, "forcing_jacobian") and sysd.kernel.supports(T):
            # the compiled spatial terms: one complex lane per unknown, no solve by M (equal to the
            # numpy path below to 1e-13; at 16 subsegments about 3 s instead of 11-18 s)
            M, dV = sysd.kernel.forcing_jacobian(np.concatenate([x, np.zeros(n)]), T, rates)
            return -dV[:, :n], -dV[:, n:], M
        K = -complex_step_jacobian(sysd.forcing(complex_step_lanes(x), np.zeros((n, n))))
        C = (
            -complex_step_jacobian(sysd.forcing(np.broadcast_to(x, (n, n)), complex_step_lanes(np.zeros(n))))
            if rates
            else np.zeros((n, n))
        )
        return K, C, sysd.mass_matrix(x)

    if torsion:  # the rest state in 3 S coordinates (the statics' twist, or Newton from zero)
        x, (K, C, M), settled = settle(sysd, x, matrices)
        q_eq, msg = sysd.full_q(x), f"{msg}; {settled}"
    else:
        K, C, M = matrices(x)
    return assemble(fr, q_eq, M, C, K, planar, msg, torsion)


#: Massless directions (M_wgt singular): omega^2 above this multiple of the lowest |omega^2| is
#: an infinite-frequency direction and dropped.
_INFINITE = 1e12


def max_modes(design: RobotDesign, opts: VPOptions) -> int:
    """The most modes the VP can give for ``opts`` (before any solve): its unknowns (S planar, 2 S
    spatial, 3 S with torsion), at most the rows of M_wgt the frames with mass or inertia contribute
    (massless frames, ``wire="paper"`` with subsegments > 1, add infinite-frequency directions, not
    modes)."""
    fr = cached_model(design, opts.subsegments, opts.lumping).frames
    planar = opts.modes_planar()
    m, inertia = np.asarray(fr.mass_kg) > 0, np.asarray(fr.inertia_kg_m2) > 0
    rows = int(np.sum(m)) * (2 if planar else 3) + int(np.sum(inertia[:, 1] if planar else inertia))
    per = 1 if planar else (3 if opts.torsion_for(planar) else 2)
    return min(fr.n_frames * per, rows)


def _spectrum(lin: Linearisation):
    """(omega^2 (m,) complex sorted by real part, vectors (n, m), solver text, mass_pd): every finite
    eigenvalue of K phi = omega^2 M phi."""
    n = lin.M.shape[0]
    mass_pd = _positive_definite(lin.M)
    sym = lin.asymmetry <= _SYMMETRY_TOL
    Ks, Ms = 0.5 * (lin.K + lin.K.T), 0.5 * (lin.M + lin.M.T)
    if mass_pd:
        if sym:
            lam, vec = scipy.linalg.eigh(Ks, lin.M)
            solver = "scipy.linalg.eigh (K symmetric)"
        else:  # tensioned rods, paper contact: not derived from a potential, K asymmetric
            lam, vec = scipy.linalg.eig(lin.K, lin.M)
            solver = f"scipy.linalg.eig (K asymmetric, {lin.asymmetry:.2e}; complex eigenvalues kept)"
    else:
        # massless frames (wire="paper", subsegments > 1): M singular; solve M x = (1/omega^2) K x
        # and drop the infinite-frequency directions (1/omega^2 = 0)
        try:
            if not sym:
                raise np.linalg.LinAlgError
            mu, vec = scipy.linalg.eigh(Ms, Ks)  # needs K positive definite (a stable pose)
            solver = "scipy.linalg.eigh(M, K) (M singular: massless frames"
        except np.linalg.LinAlgError:
            mu, vec = scipy.linalg.eig(Ms if sym else lin.M, Ks if sym else lin.K)
            solver = "scipy.linalg.eig(M, K) (M singular: massless frames"
        mu = np.asarray(mu, dtype=complex)
        fin = np.isfinite(mu)  # mu infinite: a zero-stiffness direction, omega^2 = 0
        keep = ~fin | (np.abs(mu) > np.max(np.abs(mu[fin]), initial=0.0) / _INFINITE)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam, vec = np.where(fin, 1.0 / mu, 0.0)[keep], vec[:, keep]
        solver += f"; {n - int(np.count_nonzero(keep))} infinite-frequency modes dropped)"
    lam = np.asarray(lam, dtype=complex)
    quantum = 1e-11 * max(float(np.max(np.abs(lam), initial=0.0)), 1e-300)  # a conjugate pair: -Im first
    order = np.lexsort((lam.imag, np.round(lam.real / quantum)))
    return lam[order], vec[:, order], solver, mass_pd


def solve_modes(
    design: RobotDesign, load: LoadCase | None = None, n_modes: int = 6, options: VPOptions | None = None, **overrides
) -> ModalResult:
    """Lowest ``n_modes`` natural frequencies (Hz) and disk mode shapes of the VP model.

    ``options`` (:class:`VPOptions`; the fields as keywords override it): subsegments,
    lumping, friction (its damping inside the saturation band is reported), planar (``None``
    and ``False``: both bending planes).  Massless frames (``wire="paper"`` with subsegments
    > 1: M_wgt singular) are handled by solving M x = K x / omega^2 and dropping the
    infinite-frequency directions; tensioned loads (K asymmetric) by the general eigensolver.
    ``n_modes`` above :func:`max_modes` is refused (:class:`InputError`, field ``n_modes``) before
    any solve.  An unstable linearisation: ``stable`` False, the modes in ``unstable_modes``
    (their frequencies NaN) and a warning (see the module text).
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
    if isinstance(n_modes, bool) or not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
        raise InputError(f"n_modes must be an integer >= 1, got {n_modes!r}", field="n_modes")
    fr = cached_model(design, opts.subsegments, opts.lumping).frames
    planar = opts.modes_planar(fr, load.tensions, load.gravity)  # planar=True on an out-of-plane load: refused
    if planar:
        planar = opts.planar_for(fr, load.tensions, load.gravity, known=planar_known(True, fr, load, True))
    top = max_modes(design, opts)
    if n_modes > top:
        raise InputError(
            f"n_modes = {n_modes}: the VP model ({'planar' if planar else 'spatial'}, subsegments = "
            f"{opts.subsegments}) has at most {top} modes; ask for 1 ... {top} (or raise subsegments)",
            field="n_modes",
        )
    subsegments, coupled = opts.subsegments, (opts if opts.contact == "coupled" else None)
    kw = {"lumping": opts.lumping, "friction": opts.friction, "planar": planar, "backend": opts.backend}
    kw["tendon_mu"] = opts.tendon_mu
    kw["torsion"] = opts.torsion_for(planar)
    lin = linearise(design, load, subsegments=subsegments, coupled=coupled, **kw)
    n = lin.M.shape[0]
    lam, vec, solver, mass_pd = _spectrum(lin)
    k = int(n_modes)
    if lam.size < k:
        raise InputError(
            f"n_modes = {n_modes}: the VP model has {lam.size} finite-frequency modes here (massless "
            f"frames: {n - lam.size} infinite-frequency directions dropped); ask for at most {lam.size}",
            field="n_modes",
        )
    unstable = classify_spectrum(lam, k)
    warnings, damping = [], []
    if np.any(lin.C) and mass_pd:  # friction inside its saturation band: damped eigenvalues
        s_d = _damped(lin)
        unstable = sorted(unstable + _negative_damping(s_d, lam, unstable), key=lambda u: u["mode"])
        s_d = s_d[np.imag(s_d) > 0]
        damping = [
            {"frequency_hz": float(np.abs(z) / (2 * np.pi)), "damping_ratio": float(-np.real(z) / np.abs(z))}
            for z in s_d[np.argsort(np.abs(s_d))][:k]
        ]
    elif np.any(lin.C):
        warnings.append(
            "friction damping not analysed (M_wgt singular: massless frames; use wire='tributary'): "
            "`stable` refers to the undamped linearisation only"
        )
    bad = {u["mode"] - 1 for u in unstable}
    w2c = lam[:k]
    freqs = np.array([np.nan if m in bad else np.sqrt(max(w2c[m].real, 0.0)) / (2 * np.pi) for m in range(k)])
    w2 = np.array([np.nan if abs(z.imag) > 0 and m in bad else z.real for m, z in enumerate(w2c)])
    phi = vec[:, :k]
    if np.iscomplexobj(phi):  # rotate each vector to its largest entry real, keep the real part
        big = phi[np.argmax(np.abs(phi), axis=0), np.arange(k)]
        phi = np.real(phi * np.exp(-1j * np.angle(big)))
    extra = {}
    if lin.torsion:  # disk rotations and twist shapes (vp_model.dynamics.modes_twist)
        radius = classification_radius(design)
        # a repeated pair (bending of a straight robot): the most disk x first, as the rods reference
        phi = align_degenerate_modes(np.where(np.isfinite(freqs), freqs, -1.0), phi, lin.V_disks[:, 0, :])
        shapes, rots, tw = disk_rotations(lin.V_disks, lin.W_disks, phi, radius, fr.n_frames)
        labels = mode_labels(shapes, rots, radius_m=radius)
        extra = {"mode_rotations_rad": rots, "twist_shapes": tw, "classification_radius_m": radius}
        extra["tau_eq"] = lin.q_eq[:, 2]
    else:
        shapes = np.einsum("dcn,nm->mdc", lin.V_disks, phi)
        for m in range(k):
            shapes[m] = normalise_shape(shapes[m], by="component")
        labels = mode_labels(shapes)
    warnings += list(lin.notes)
    if unstable:
        beyond = [u["mode"] for u in unstable if u["mode"] > k]
        worst = max(unstable, key=lambda u: u["growth_rate_per_s"])
        kinds = ", ".join(sorted({u["kind"] for u in unstable}))
        warnings.append(
            f"UNSTABLE linearisation: {len(unstable)} unstable mode(s) ({kinds}); fastest growth "
            f"{worst['growth_rate_per_s']:.4g} 1/s (mode {worst['mode']}); their frequencies are NaN"
            + (f"; modes {beyond} lie beyond the {k} asked" if beyond else "")
        )
    if np.any(load.tensions < 0) and not lin.torsion:
        warnings.append(
            "rods pushed (negative tensions): the torsion-free VP (torsion=False) has no twist unknowns, so a "
            "torsional divergence of the pushed rods (the rods reference finds one with all six rods at -20 N; "
            "the VP with its twist does too) cannot appear; "
            "`stable` covers the bending modes only"
        )
    wall = time.perf_counter() - t0
    details = {
        "subsegments": subsegments,
        "lumping": opts.lumping.describe(),
        "planar": planar,
        "rest_state": "static equilibrium with friction off (the dynamic model's rest state, Eq. (45))",
        "rest_state_solve": lin.static_message,
        "beta_eq": lin.q_eq[:, 0],
        "gamma_eq": lin.q_eq[:, 1],
        "stiffness_asymmetry": lin.asymmetry,
        "omega2_rad2_s2": w2,
        "eigenvalues_rad2_s2": [[float(z.real), float(z.imag)] for z in lam],
        "stable": not unstable,
        "unstable_modes": unstable,
        "stability_rule": f"unstable: |Im omega^2| or -Re omega^2 above {EIG_TOL:g} of the largest |omega^2| of "
        "the lowest max(k, n_modes) modes, over every finite eigenvalue; with friction, Re s > 0 of the damped "
        "eigenvalues",
        "damped_modes": damping,
        "load_case": load.label(),
        "method": f"linearisation: K = -dV_wgt/dq (complex step), M = M_wgt, {solver}",
        "contact": opts.contact,
        "torsion": "on: (beta, gamma, tau) per subsegment" if lin.torsion else "off",
        **extra,
    }
    ran, why = modal_backend(load, opts, details)  # tendon or tip loads: numpy (vp_model.tendon_loads)
    kernels = None
    if lin.torsion and ran == "numba":
        ran, why, kernels = _twist_backend(opts, planar, fr.n_rods, details)
    return ModalResult(
        model="vp",
        frequencies_hz=freqs,
        mode_shapes=shapes,
        dofs=n,
        wall_time_s=wall,
        labels=labels,
        details=details,
        backend=_backend.record(opts.backend, ran, why, kernels),
        stable=not unstable,
        unstable_modes=tuple(unstable),
        warnings=tuple(warnings),
    )


#: the compiled kernels of the coupled contact's spatial statics and condensed rods
_COUPLED_SPATIAL_KERNELS = ("coupled_spatial.spatial_kernel", "coupled_spatial_step.block_step")


def _twist_backend(opts, planar: bool, n_rods: int, details: dict):
    """(ran, why, kernels) of modes with the core's twist on the numba backend: the twist dynamics
    terms (M_wgt, V_wgt of Eqs. (53)-(57)) are numpy; the coupled contact's statics and condensed
    rods run compiled (:mod:`vp_model.kernels.coupled_spatial`), the paper contact's not.  Which
    part ran where is ``details["backend_parts"]``."""
    twist = "numpy (the compiled dynamics kernels have no twist coordinate)"
    if opts.contact == "coupled" and not planar and n_rods > 0:
        parts = {
            "coupled contact (rest-state statics, condensed rods: residual, Jacobian, Newton step)": "numba "
            "(vp_model.kernels.coupled_spatial)",
            "core twist dynamics terms (M_wgt, V_wgt, Eqs. (53)-(57))": twist,
        }
        why = "partly compiled: the coupled contact's statics and rods compiled, the twist dynamics terms numpy"
        details["backend_parts"] = parts
        details["backend_note"] = why
        return "numba", why, list(_COUPLED_SPATIAL_KERNELS)
    why = "torsion: numpy path (the compiled kernels have no twist coordinate)"
    details["backend_parts"] = {"paper contact statics and twist dynamics terms": twist}
    details["backend_note"] = why
    return "numpy", why, None

"""Natural frequencies of the VP model: linearisation and the paper's FFT route (Sec. 6.5).

Linearisation
-------------
About a rest state q_e of the dynamic model (V_wgt(q_e, 0) = 0)::

    M q-ddot + C q-dot + K q = 0,   K = -dV_wgt/dq,  C = -dV_wgt/dq-dot,  M = M_wgt(q_e)

with K and C exact by the complex step (every term is analytic, see :mod:`vp_model.dynamics`).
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
The paper took the FFT of the disks' x displacement of the simulated free response; the
frequency resolution is one bin, 1/T for a record of length T (2.56 s: 0.390625 Hz, and both
published frequencies sit on that grid).  :func:`fft_peak` reports the peak bin with its
+-half-bin uncertainty and, separately, a refined peak by parabolic interpolation of the
log-magnitude over the three bins around it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from .contact import Friction
from .design import RobotDesign
from .loadcase import LoadCase
from .lumping import Lumping
from .results import ConvergenceError, ModalResult

__all__ = ["Linearisation", "linearise", "vp_modes", "FFTPeak", "fft_peak", "mode_labels"]

_H = 1e-30
#: Share of a mode's squared disk displacement in one direction to call it bending in it.
_LABEL_SHARE = 0.9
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


def linearise(design: RobotDesign, load: LoadCase | None = None, *, subsegments: int = 1,
              lumping: Lumping | None = None, friction: Friction | None = None,
              planar: bool = False, q_eq=None) -> Linearisation:
    """Linearise the dynamic model about its rest state for ``load`` (see the module text).

    ``planar=False`` (default) keeps both bending planes (2 S unknowns), so in- and
    out-of-plane modes are found; ``q_eq`` (S, 2) overrides the equilibrium solve.
    """
    from .dynamics import VPDynamics
    from .kinematics import chain_kinematics, partial_velocity_matrices
    from .statics import cached_model, solve_static

    load = load or LoadCase()
    lumping = lumping or Lumping()
    friction = friction or Friction()
    model = cached_model(design, subsegments, lumping)
    fr = model.frames
    msg = "given"
    if q_eq is None:
        st = solve_static(design, load, subsegments=subsegments, lumping=lumping,
                          friction=replace(friction, mu=0.0), planar=None if not planar else True)
        if not st.converged:
            raise ConvergenceError(f"rest state for the linearisation: {st.message}", st.iterations, st.residual)
        q_eq = np.stack([st.details["beta"], st.details["gamma"]], -1)
        msg = st.message
    q_eq = np.asarray(q_eq, dtype=float).reshape(fr.n_frames, 2)
    # no mass check: a singular M_wgt (massless frames) is handled by vp_modes
    sysd = VPDynamics(model, load.tension_vector(design), load.gravity_vector_m_s2, friction, planar=planar,
                      check_mass=False)
    x = sysd.free(q_eq)
    n = x.size
    E = (1j * _H) * np.eye(n)
    zero = np.zeros(n)
    K = -np.imag(sysd.forcing(x[None, :] + E, np.broadcast_to(zero, (n, n)))).T / _H
    C = -np.imag(sysd.forcing(np.broadcast_to(x, (n, n)), E)).T / _H
    M = sysd.mass_matrix(x)
    kin = chain_kinematics(q_eq, fr.lengths_m)
    V, _ = partial_velocity_matrices(kin)
    Vd = V[fr.disk_frames]
    if planar:
        Vd = Vd[..., 0::2]
    asym = float(np.max(np.abs(K - K.T)) / max(np.max(np.abs(K)), 1e-300))
    return Linearisation(q_eq=q_eq, M=M, C=C, K=K, planar=planar, V_disks=Vd, asymmetry=asym,
                         static_message=msg)


def mode_labels(shapes: np.ndarray) -> tuple[str, ...]:
    """'bending-x' / 'bending-y' when >= 90 % of sum |u_d|^2 is in x / y, else 'mixed'."""
    out = []
    for u in shapes:
        e = np.sum(u * u, axis=0)
        tot = max(e.sum(), 1e-300)
        if e[0] >= _LABEL_SHARE * tot:
            out.append("bending-x")
        elif e[1] >= _LABEL_SHARE * tot:
            out.append("bending-y")
        elif e[2] >= _LABEL_SHARE * tot:
            out.append("axial")
        else:
            out.append("mixed")
    return tuple(out)


def _positive_definite(M: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(0.5 * (M + M.T))
    except np.linalg.LinAlgError:
        return False
    w = np.linalg.eigvalsh(0.5 * (M + M.T))
    return bool(w[0] > 1e-10 * w[-1])


def vp_modes(design: RobotDesign, load: LoadCase | None = None, n_modes: int = 6, *, subsegments: int = 1,
             lumping: Lumping | None = None, friction: Friction | None = None,
             planar: bool = False) -> ModalResult:
    """Lowest ``n_modes`` natural frequencies (Hz) and disk mode shapes of the VP model."""
    t0 = time.perf_counter()
    if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
        raise ValueError(f"n_modes must be an integer >= 1, got {n_modes!r}")
    lin = linearise(design, load, subsegments=subsegments, lumping=lumping, friction=friction, planar=planar)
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
        solver = ("scipy.linalg.eigh(M, K) (M singular: massless frames; "
                  f"{n - int(np.count_nonzero(keep))} infinite-frequency modes dropped)")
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
        big = np.max(np.abs(shapes[m]))
        i = np.unravel_index(np.argmax(np.abs(shapes[m])), shapes[m].shape)
        shapes[m] /= big * np.sign(shapes[m][i])
    # damped eigenvalues of the state matrix (friction inside the saturation band)
    lam = None
    if np.any(lin.C) and mass_pd:
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(lin.M, lin.K), -np.linalg.solve(lin.M, lin.C)]])
        lam = np.linalg.eigvals(A)
    damping = []
    if lam is not None:
        lam = lam[np.imag(lam) > 0]
        lam = lam[np.argsort(np.abs(lam))][:k]
        damping = [{"frequency_hz": float(np.abs(z) / (2 * np.pi)), "damping_ratio": float(-np.real(z) / np.abs(z))}
                   for z in lam]
    wall = time.perf_counter() - t0
    fr = lumping or Lumping()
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
        "load_case": (load or LoadCase()).label(),
        "method": f"linearisation: K = -dV_wgt/dq (complex step), M = M_wgt, {solver}",
    }
    return ModalResult(model="vp", frequencies_hz=freqs, mode_shapes=shapes, dofs=n, wall_time_s=wall,
                       labels=mode_labels(shapes), details=details)


@dataclass(frozen=True)
class FFTPeak:
    """Peak of a one-sided amplitude spectrum (Hz)."""

    #: Frequency of the peak bin, k / T.
    frequency_hz: float
    #: Bin width 1 / T.
    bin_hz: float
    #: Half a bin: the peak's uncertainty from the grid alone.
    uncertainty_hz: float
    #: Parabolic interpolation of log|X| over the three bins at the peak (a separate estimate).
    refined_hz: float
    record_s: float
    n_samples: int
    #: Peak bin index and amplitude (signal units).
    bin_index: int
    amplitude: float

    def to_dict(self) -> dict:
        return {"fft_peak_hz": self.frequency_hz, "fft_bin_hz": self.bin_hz,
                "fft_uncertainty_hz": self.uncertainty_hz, "fft_refined_hz": self.refined_hz,
                "fft_record_s": self.record_s, "fft_samples": self.n_samples}


def fft_peak(t: np.ndarray, y: np.ndarray, *, f_min_hz: float = 0.0, window: str | None = None) -> FFTPeak:
    """FFT peak of a uniformly sampled signal ``y(t)`` with its bin width (Sec. 6.5's route).

    The samples are taken to span the closed interval [t_0, t_0 + T]; the last one closes it
    and is dropped, leaving N samples on [t_0, t_0 + T) with T = N dt (2561 samples at 1 ms
    on [0, 2.56] s: N = 2560, bins of 0.390625 Hz).  The mean is removed;
    ``window="hann"`` applies a Hann window (only the refined estimate changes materially);
    bins below ``f_min_hz`` (and DC) are skipped.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 5 or t.shape != y.shape:
        raise ValueError("fft_peak needs matching t and y with at least 5 samples")
    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-6, atol=0):
        raise ValueError("fft_peak needs uniformly spaced samples")
    dt = float(dt[0])
    N = t.size - 1
    y = y[:N] - np.mean(y[:N])
    if window == "hann":
        y = y * np.hanning(N)
    elif window is not None:
        raise ValueError(f"window must be None or 'hann', got {window!r}")
    T = N * dt
    spec = np.abs(np.fft.rfft(y)) * 2.0 / N
    f = np.arange(spec.size) / T
    ok = (f > 0) & (f >= f_min_hz)
    k = int(np.flatnonzero(ok)[np.argmax(spec[ok])])
    refined = f[k]
    if 0 < k < spec.size - 1 and spec[k - 1] > 0 and spec[k + 1] > 0:
        a, b, c = np.log(spec[k - 1]), np.log(spec[k]), np.log(spec[k + 1])
        den = a - 2 * b + c
        if den < 0:
            refined = (k + 0.5 * (a - c) / den) / T
    return FFTPeak(frequency_hz=float(f[k]), bin_hz=1.0 / T, uncertainty_hz=0.5 / T, refined_hz=float(refined),
                   record_s=T, n_samples=N, bin_index=k, amplitude=float(spec[k]))

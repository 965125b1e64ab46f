"""Release transient of a linear FE model: the step response of K, M to a load f (Sec. 6.5).

The mathematics behind :mod:`fea_reference.release` (moved here from that module, which keeps
the robot-level result :class:`~fea_reference.release.ReleaseResult` and the two model adapters
:func:`~fea_reference.release.solid_release` and :func:`~fea_reference.release.beam_release`;
every name below is importable from :mod:`fea_reference.release` too).

Both FE models are linear (K u'' ... K u = f, no geometric stiffness), so the release is the
step response of K, M to the gravity load ``f`` from rest at u = 0 (:func:`release_response`):

* ``method="modal"``: exact superposition of the ``n_modes`` lowest modes phi_k (M-orthonormal,
  omega_k) with the static (mode-acceleration) correction, so that the motion oscillates
  about the exact static deflection u_s = K^-1 f::

      u(t) = u_s - sum_k phi_k (phi_k^T f / omega_k^2) h_k(t),

  h_k = cos(omega_k t) undamped; with Rayleigh damping C = alpha M + beta K (proportional,
  zeta_k = alpha / (2 omega_k) + beta omega_k / 2) h_k is the damped free response
  e^{-zeta w t} (cos w_d t + zeta / sqrt(1 - zeta^2) sin w_d t), w_d = w sqrt(1 - zeta^2)
  (critical and overdamped modes take their own closed forms).  The modes left out respond
  quasi-statically (their share of u_s, no oscillation).
* ``method="generalized-alpha"``: the same modal equations q'' + 2 zeta w q' + w^2 q = phi^T f
  integrated by the Chung-Hulbert (1993) generalised-alpha method at the fixed step ``dt_s``
  (plus the same static correction).  On a linear system with proportional damping the
  integrator applied to the full FE system decouples into exactly these modal recursions, so
  this is what a generalised-alpha transient of the FE model gives, and the difference to
  ``"modal"`` is the integrator's period error at the paper's step.  COMSOL's default time
  stepper for structural transients is generalised-alpha; its spectral radius at infinity
  (``rho_inf``, COMSOL's "amplification for high frequency") is *assumed* to be 0.75, and the
  step is taken equal to the 1 ms sampling (COMSOL may choose its own steps; the paper states
  neither).  ``details["discrete_frequency_hz"]`` gives each mode's frequency under the
  recursion (from its amplification matrix), ``details["period_error"]`` its period error.

Names: :class:`ReleaseOptions` (record, truncation, integrator, damping), :func:`release_response`
(generic, on reduced sparse K, M) returning a :class:`ReleaseResponse` with its
:class:`ReleaseModes`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from vp_model.dynamics.newmark_scheme import alpha_parameters
from vp_model.results import InputError

from .eigen import factor_matrix, lowest_modes_factorised, shifted_matrix

__all__ = [
    "ReleaseOptions",
    "ReleaseModes",
    "ReleaseResponse",
    "release_response",
    "METHODS",
    "DENSE_DOF_LIMIT",
]

#: Time-response methods of :func:`release_response`.
METHODS = ("modal", "generalized-alpha")
#: Systems up to this many dofs are solved by a dense eigendecomposition (all modes available).
DENSE_DOF_LIMIT = 200
#: Relative tolerance on record_s / dt_s being a whole number of steps.
_STEP_TOL = 1e-9
#: |zeta - 1| below which a mode takes the critically damped closed form.
_CRITICAL_BAND = 1e-10


def _finite(v) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class ReleaseOptions:
    """Record, modal truncation, time integrator and damping of a release transient (SI units)."""

    #: Record length T (s); the paper's 2.56 s (FFT bins of 1/T = 0.390625 Hz).
    record_s: float = 2.56
    #: Sampling step (s), also the generalised-alpha step; record_s / dt_s must be whole.
    dt_s: float = 1e-3
    #: Modes kept in the superposition (>= 1; the rest respond quasi-statically).
    n_modes: int = 12
    #: "modal" (exact) or "generalized-alpha" (Chung-Hulbert at step dt_s), see the module text.
    method: str = "modal"
    #: Generalised-alpha spectral radius at infinity in [0, 1]; 0.75 assumed as COMSOL's default
    #: (1 = trapezoidal rule, no numerical dissipation).
    rho_inf: float = 0.75
    #: Rayleigh mass coefficient alpha (1/s) of C = alpha M + beta K.
    rayleigh_alpha_per_s: float = 0.0
    #: Rayleigh stiffness coefficient beta (s).
    rayleigh_beta_s: float = 0.0

    def __post_init__(self) -> None:
        if not (_finite(self.record_s) and self.record_s > 0):
            raise InputError(
                f"ReleaseOptions.record_s must be a finite time > 0 (s), got {self.record_s!r}", "record_s"
            )
        if not (_finite(self.dt_s) and 0 < self.dt_s <= self.record_s / 4):
            raise InputError(
                f"ReleaseOptions.dt_s must be a finite step in (0, record_s / 4] (s), got {self.dt_s!r}", "dt_s"
            )
        steps = self.record_s / self.dt_s
        if abs(steps - round(steps)) > _STEP_TOL * steps:
            raise InputError(
                f"ReleaseOptions.dt_s must divide record_s = {self.record_s!r} s into whole steps, got {self.dt_s!r}",
                "dt_s",
            )
        n = self.n_modes
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
            raise InputError(f"ReleaseOptions.n_modes must be an integer >= 1, got {n!r}", "n_modes")
        if self.method not in METHODS:
            raise InputError(
                f"ReleaseOptions.method must be one of {', '.join(METHODS)}, got {self.method!r}", "method"
            )
        if not (_finite(self.rho_inf) and 0.0 <= self.rho_inf <= 1.0):
            raise InputError(f"ReleaseOptions.rho_inf must be a number in [0, 1], got {self.rho_inf!r}", "rho_inf")
        for name in ("rayleigh_alpha_per_s", "rayleigh_beta_s"):
            v = getattr(self, name)
            if not (_finite(v) and v >= 0):
                raise InputError(f"ReleaseOptions.{name} must be a finite number >= 0, got {v!r}", name)

    @property
    def n_samples(self) -> int:
        """Samples on the closed record [0, record_s] (2561 for the paper's 2.56 s at 1 ms)."""
        return int(round(self.record_s / self.dt_s)) + 1

    def times_s(self) -> np.ndarray:
        return np.arange(self.n_samples) * float(self.dt_s)

    @property
    def damped(self) -> bool:
        return self.rayleigh_alpha_per_s > 0 or self.rayleigh_beta_s > 0

    def damping_text(self) -> str:
        if not self.damped:
            return "undamped"
        return (
            f"Rayleigh C = alpha M + beta K, alpha = {self.rayleigh_alpha_per_s:g} 1/s, "
            f"beta = {self.rayleigh_beta_s:g} s (zeta_k = alpha/(2 w_k) + beta w_k/2)"
        )


@dataclass(frozen=True, eq=False)
class ReleaseModes:
    """The modal content of a release: modes kept, their loads, coordinates and the static part."""

    #: Natural frequencies (Hz) and damping ratios of the modes kept, ascending, (n_modes,).
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    #: Modal loads phi_k^T f (N m^0.5 kg^-0.5 for M-orthonormal phi) and static coordinates
    #: phi_k^T f / omega_k^2.
    modal_load: np.ndarray
    static_modal: np.ndarray
    #: Mode shapes at the samples, sample shape + (n_modes,).
    shapes_at_samples: np.ndarray
    #: Exact static deflection u_s = K^-1 f at the samples (the centre of the motion).
    static_at_samples: np.ndarray
    #: Modal coordinates q_k(t) and rates (n_t, n_modes); u = u_s + Phi (q - q_static).
    modal_t: np.ndarray
    modal_rate: np.ndarray
    #: Solver record: eigensolver, factorisation, times, integrator constants.
    info: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class ReleaseResponse:
    """:func:`release_response`'s answer; unpacks as ``t_s, samples, modes``."""

    #: Sample times (s), (n_t,).
    t_s: np.ndarray
    #: Displacements at the samples (m), (n_t,) + sample shape.
    samples: np.ndarray
    modes: ReleaseModes

    def __iter__(self):
        return iter((self.t_s, self.samples, self.modes))


# --- the core: step response of K, M to f ---------------------------------------------------


def _sampler(sample_dofs, n: int):
    """(apply, shape): ``apply(V)`` the rows of V (n, ...) at the samples, ``shape`` the sample shape."""
    if sp.issparse(sample_dofs):
        S = sp.csr_matrix(sample_dofs)
        if S.shape[1] != n:
            raise InputError(f"sample_dofs: a sampling matrix needs {n} columns, got {S.shape[1]}", "sample_dofs")
        return (lambda V: S @ V), (S.shape[0],)
    idx = np.asarray(sample_dofs)
    if idx.size == 0 or not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0 or idx.max() >= n:
        raise InputError(
            f"sample_dofs must be integer dof indices in [0, {n}) (any shape) or a sparse (m, {n}) matrix",
            "sample_dofs",
        )
    flat = idx.ravel()
    return (lambda V: np.asarray(V)[flat]), idx.shape


def _factor(A: sp.spmatrix) -> tuple:
    """(solve, name): sparse Cholesky (CHOLMOD) of the SPD ``A``, else SuperLU."""
    solve, info = factor_matrix(A, "auto")
    return solve, info["factor"]


def _modes(K, M, n_modes: int, sigma: float | None) -> tuple[np.ndarray, np.ndarray, dict, tuple | None]:
    """The ``n_modes`` lowest (omega^2, M-orthonormal phi) of K phi = omega^2 M phi, their
    info, and the factorisation ``(solve, info, K - A)`` of A = K - sigma M that shift-invert
    made (``None`` for the dense path)."""
    n = K.shape[0]
    if n > DENSE_DOF_LIMIT and n_modes >= n - 1:
        raise InputError(f"n_modes = {n_modes} must be < dofs - 1 = {n - 1} above {DENSE_DOF_LIMIT} dofs", "n_modes")
    # dense eigh only where Arnoldi cannot (n_modes >= dofs - 1, tiny systems): its absolute error
    # eps ||K|| is a relative error eps lambda_max / lambda_min on the lowest modes, 2e-7 measured on the
    # beam without rods (cond ~1e11); shift-invert resolves the lowest modes to their own precision
    if n_modes >= n - 1 and n <= DENSE_DOF_LIMIT:
        from scipy.linalg import eigh

        lam, vecs = eigh(K.toarray(), M.toarray(), subset_by_index=[0, n_modes - 1])
        info = {"eigensolver": "scipy.linalg.eigh (dense)"}
        factored = None
    else:
        if sigma is None:  # the scaled negative shift of lowest_modes_shift_invert
            dk = np.abs(K.diagonal()).mean()
            dm = np.abs(M.diagonal()).mean() or 1.0
            sigma = -1e-6 * dk / dm
        A = shifted_matrix(K, M, float(sigma))
        solve, finfo = factor_matrix(A, "auto")
        factored = (solve, finfo, (sp.csc_matrix(K) - A).tocsr())  # and K - A exactly (see _static)
        del A
        freqs, vecs, info = lowest_modes_factorised(K, M, n_modes, sigma=float(sigma), factored=(solve, finfo))
        lam = (2 * math.pi * freqs) ** 2
        info = dict(info, eigensolver="eigsh shift-invert", sigma_rad2_s2=float(sigma))
    vecs = vecs / np.sqrt(np.einsum("ij,ij->j", vecs, M @ vecs))
    if np.any(lam <= 0):
        raise InputError("K must be positive definite (restrained): a zero or negative eigenvalue was found", "K")
    return np.asarray(lam, float), vecs, info, factored


#: the static solve on the shifted factor: at most this many fixed-point steps, to a relative
#: change of REFINE_TOL; each contracts the error by |sigma| / (lambda_1 - sigma), and a first
#: contraction above REFINE_RATE (a shift far from the spectrum's bottom) factorises K instead
REFINE_STEPS = 8
REFINE_TOL = 1e-13
REFINE_RATE = 1e-2


def _static(K, f: np.ndarray, sigma: float | None, factored: tuple | None) -> tuple[np.ndarray, str]:
    """(u, how): K u = f.  With the shift-invert factor ``factored`` = (solve, info, K - A) of
    A = K - sigma M (:func:`_modes`): the fixed point u = A^-1 (f - (K - A) u) from u = A^-1 f,
    so that one factorisation serves the modes and the static solve.  K - A is formed from A as
    the factor holds it (:func:`~fea_reference.eigen.shifted_matrix`), exactly: sigma M itself would differ from
    it where rounding lost sigma M's entries against K's stiff ones, and the fixed point would
    carry that (7e-7 of u in the lowest modes, measured on the solid).  The iteration is not
    written on the residual f - K u either: that is round-off of K's stiff entries (steel rods on
    ABS disks: 2e-4 of |f|), while the error left by the shift lies in the lowest modes, where
    each step contracts it by |sigma| / (lambda_1 - sigma).  Else (no factor, a contraction
    slower than :data:`REFINE_RATE`, no convergence in :data:`REFINE_STEPS`) a factorisation of K."""
    if factored is not None and sigma is not None:
        solve, finfo, D = factored
        u = solve(f)
        prev = None
        for k in range(1, REFINE_STEPS + 1):
            u_new = solve(f - D @ u)
            du = float(np.linalg.norm(u_new - u))
            nu = max(float(np.linalg.norm(u_new)), 1e-300)
            u = u_new
            if du <= REFINE_TOL * nu:
                return u, f"{finfo.get('factor', '?')} of K - sigma M, {k} fixed-point steps"
            if k == 2 and prev is not None and du > REFINE_RATE * prev:
                break
            prev = du
    solve, name = _factor(K)
    return solve(f), name


def _free_response(w: np.ndarray, zeta: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h_k(t) and h_k'(t) (n_t, n_modes): free response of q'' + 2 zeta w q' + w^2 q = 0 from q = 1, q' = 0."""
    h = np.empty((t.size, w.size))
    dh = np.empty_like(h)
    for k, (wk, z) in enumerate(zip(w, zeta)):
        if z == 0:
            h[:, k], dh[:, k] = np.cos(wk * t), -wk * np.sin(wk * t)
        elif z < 1 - _CRITICAL_BAND:
            r = math.sqrt(1 - z * z)
            wd, e = wk * r, np.exp(-z * wk * t)
            h[:, k] = e * (np.cos(wd * t) + z / r * np.sin(wd * t))
            dh[:, k] = -e * (wk / r) * np.sin(wd * t)
        elif z <= 1 + _CRITICAL_BAND:
            e = np.exp(-wk * t)
            h[:, k], dh[:, k] = e * (1 + wk * t), -(wk**2) * t * e
        else:
            r = math.sqrt(z * z - 1)
            s1, s2 = -wk * (z - r), -wk * (z + r)
            e1, e2 = np.exp(s1 * t), np.exp(s2 * t)
            h[:, k] = (s2 * e1 - s1 * e2) / (s2 - s1)
            dh[:, k] = s1 * s2 * (e1 - e2) / (s2 - s1)
    return h, dh


def _alpha_step_matrix(w: np.ndarray, zeta: np.ndarray, h: float, rho_inf: float) -> np.ndarray:
    """Per mode, the Chung-Hulbert update (d, v, a)_{n+1} = A (d, v, a)_n + b p, as (n_modes, 3, 4)
    (the last column is b, the response to a unit modal load)."""
    am, af, g, b = alpha_parameters(rho_inf)
    c, k = 2 * zeta * w, w * w
    den = (1 - am) + c * (1 - af) * g * h + k * (1 - af) * b * h * h
    # a_{n+1} = (p - am a - c[(1-af)(v + h(1-g) a) + af v] - k[(1-af)(d + h v + h^2 (1/2-b) a) + af d]) / den
    ad = -k / den
    av = -(c + k * (1 - af) * h) / den
    aa = -(am + c * (1 - af) * h * (1 - g) + k * (1 - af) * h * h * (0.5 - b)) / den
    ap = 1.0 / den
    S = np.zeros((w.size, 3, 4))
    S[:, 2] = np.stack([ad, av, aa, ap], axis=1)
    S[:, 0] = np.array([1.0, h, h * h * (0.5 - b), 0.0]) + b * h * h * S[:, 2]
    S[:, 1] = np.array([0.0, 1.0, h * (1 - g), 0.0]) + g * h * S[:, 2]
    return S


def _generalized_alpha(w, zeta, p, n_t: int, h: float, rho_inf: float) -> tuple[np.ndarray, np.ndarray, dict]:
    """q(t), q'(t) (n_t, n_modes) of q'' + 2 zeta w q' + w^2 q = p (step at t = 0, from rest)."""
    S = _alpha_step_matrix(w, zeta, h, rho_inf)
    A, bp = S[:, :, :3], S[:, :, 3] * p[:, None]
    x = np.zeros((w.size, 3))
    x[:, 2] = p  # a_0 from the balance at t = 0 with the load applied: a_0 = p
    q = np.empty((n_t, w.size))
    dq = np.empty_like(q)
    q[0], dq[0] = x[:, 0], x[:, 1]
    for n in range(1, n_t):
        x = np.einsum("kij,kj->ki", A, x) + bp
        q[n], dq[n] = x[:, 0], x[:, 1]
    # the recursion's own frequency and damping per mode: the principal (complex) root of A
    lam = np.linalg.eigvals(A)
    root = lam[np.arange(w.size), np.argmax(np.abs(lam.imag), axis=1)]
    omega_h = np.abs(np.angle(root)) / h
    am, af, g, b = alpha_parameters(rho_inf)
    info = {
        "integrator": "Chung-Hulbert generalized-alpha, fixed step",
        "step_s": h,
        "rho_inf": rho_inf,
        "alpha_m": am,
        "alpha_f": af,
        "gamma": g,
        "beta": b,
        "discrete_frequency_hz": omega_h / (2 * math.pi),
        "period_error": w * np.sqrt(np.clip(1 - zeta**2, 0, None)) / np.where(omega_h > 0, omega_h, np.nan) - 1,
        "spectral_radius_per_step": np.abs(root),
    }
    return q, dq, info


def release_response(K, M, f, sample_dofs, options: ReleaseOptions | None = None, *, sigma: float | None = None):
    """Step response of K u'' + C u' + K u = f from rest at u = 0 (the release), at the samples.

    ``K``, ``M``: the reduced (restrained) sparse stiffness and mass, SPD, (n, n); ``f`` the
    load (n,) applied as a step at t = 0; ``sample_dofs`` the dofs recorded (integer indices,
    any shape) or a sparse (m, n) matrix mapping the unknowns to outputs (e.g. the rows of a
    master-slave reduction); ``sigma`` (rad^2/s^2) the shift of the shift-invert Lanczos
    (``None``: a small negative shift scaled to the problem).  Systems of at most
    :data:`DENSE_DOF_LIMIT` dofs are diagonalised densely when Arnoldi cannot (n_modes >= dofs - 1).
    Methods, damping: the module text.
    Returns a :class:`ReleaseResponse` (``t_s, samples, modes = ...``).
    """
    o = ReleaseOptions() if options is None else options
    if not isinstance(o, ReleaseOptions):
        raise InputError(f"options must be a ReleaseOptions, got {type(o).__name__}", "options")
    K, M = sp.csc_matrix(K), sp.csc_matrix(M)
    n = K.shape[0]
    if K.shape != (n, n) or M.shape != (n, n):
        raise InputError(f"K and M must be square and of one size, got {K.shape} and {M.shape}", "K")
    f = np.asarray(f, dtype=float).ravel()
    if f.size != n or not np.all(np.isfinite(f)):
        raise InputError(f"f must be a finite load of {n} entries, got {f.size}", "f")
    if o.n_modes > n:
        raise InputError(f"ReleaseOptions.n_modes = {o.n_modes} exceeds the system's {n} dofs", "n_modes")
    sample, shape = _sampler(sample_dofs, n)

    t0 = time.perf_counter()
    lam, phi, info, factored = _modes(K, M, int(o.n_modes), sigma)
    t1 = time.perf_counter()
    u_s, factor = _static(K, f, info.get("sigma_rad2_s2"), factored)
    del factored
    t2 = time.perf_counter()
    w = np.sqrt(lam)
    zeta = o.rayleigh_alpha_per_s / (2 * w) + o.rayleigh_beta_s * w / 2
    p = phi.T @ f
    q_s = p / lam
    t = o.times_s()
    if o.method == "modal":
        hk, dhk = _free_response(w, zeta, t)
        q, dq = q_s * (1 - hk), -q_s * dhk
        info["integrator"] = "exact modal superposition"
    else:
        q, dq, ga = _generalized_alpha(w, zeta, p, t.size, float(o.dt_s), float(o.rho_inf))
        info.update(ga)
    phi_s = np.asarray(sample(phi)).reshape(shape + (phi.shape[1],))
    us_s = np.asarray(sample(u_s)).reshape(shape)
    samples = us_s[None] + np.tensordot(q - q_s, phi_s, axes=([1], [-1]))
    t3 = time.perf_counter()
    info.update(
        {
            "static_factor": factor,
            "static_residual": float(np.linalg.norm(K @ u_s - f) / max(np.linalg.norm(f), 1e-300)),
            "static_correction": "mode acceleration: u = u_s + Phi (q - q_static)",
            # u(0) = u_s - Phi q_static: the static share of the modes left out
            "truncation_offset_at_t0_max_m": float(np.max(np.abs(samples[0]))),
            "eigen_time_s": t1 - t0,
            "static_time_s": t2 - t1,
            "response_time_s": t3 - t2,
        }
    )
    modes = ReleaseModes(
        frequencies_hz=w / (2 * math.pi),
        damping_ratios=zeta,
        modal_load=p,
        static_modal=q_s,
        shapes_at_samples=phi_s,
        static_at_samples=us_s,
        modal_t=q,
        modal_rate=dq,
        info=info,
    )
    return ReleaseResponse(t_s=t, samples=samples, modes=modes)

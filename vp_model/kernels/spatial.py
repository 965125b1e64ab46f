"""Compiled (numba) spatial right-hand side of the VP dynamics, Eq. (58), and its Jacobians.

The general (two bending planes) right-hand side of :class:`vp_model.dynamics.system.VPDynamics`
(``_terms_general`` + ``rhs_batch``) costs ~0.7-1 ms per call in numpy on the prototype's
8 frames (16 unknowns): call overhead.  :func:`terms` is the same computation as one
compiled call, composed of the spatial stages (generic over float64 / complex128):

* the chain and the mass matrix M_wgt of Eq. (57) (:mod:`vp_model.kernels.chain_spatial`);
* the frame velocities, the bias accelerations of Eq. (54), the gyroscopic moments of
  Eq. (55) and gravity (:mod:`vp_model.kernels.bias_spatial`);
* every tensioned rod's paper contact with the dynamic friction rule sat(d-dot / d_sat)
  (:mod:`vp_model.kernels.contact_spatial`, as :func:`vp_model.contact.actuation_loads` with
  q-dot);
* the generalised forces of Eq. (4) and the elastic forces of Eqs. (23)-(29)
  (:mod:`vp_model.kernels.elastic_spatial`).

:func:`rhs` solves M_wgt q-ddot = V_wgt (Eq. (58); :func:`vp_model.kernels.linalg.gauss_solve`),
:func:`jac` is its complex-step Jacobian (2 n lanes X + i h e_k in a compiled loop) and
:func:`forcing_jac` the linearisation's dV_wgt/dX (:func:`vp_model.dynamics.modes.linearise`).

Not compiled (numpy path): tolerance-mode friction (``Friction.tol``), the planar general
chain (``planar=True, fast_planar=False``; the planar kernel of :mod:`vp_model.kernels.planar`
serves planar runs) and subclasses with their own terms (:mod:`vp_model.coupled`).

Wiring: :func:`for_dynamics` returns (kernel or None, note) for a ``VPDynamics``; its
``rhs``/``jac`` dispatch to ``self.kernel`` when ``kernel.supports(T)``.  Tested against the
numpy path in ``tests/test_kernels_spatial.py``, stage by stage in
``tests/test_kernel_stages_spatial.py``.
"""

from __future__ import annotations

import time

import numpy as np

from ..newton import COMPLEX_STEP
from ..series import TERMS, TERMS_SMALL, taylor_matrix
from .bias_spatial import bias_accelerations, frame_velocities, inertial_wrenches
from .chain_spatial import chain, generalised_forces, mass_matrix
from .contact_spatial import rod_loads
from .elastic_spatial import add_elastic_forces
from .jit import njit
from .layout import frame_parameters, rod_layout, rod_tables
from .linalg import gauss_solve

__all__ = ["SpatialKernel", "for_dynamics", "compile_seconds", "terms", "rhs", "jac", "forcing_jac"]

_COMPILE_S: dict = {}
#: C, S, A, B, dS, dA (kinematics, |w| < 0.1)
_MAT_K = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1)], TERMS_SMALL)
#: C, S, A, B, S', A', B', S'', A'' (bias accelerations, |w| < 1)
_MAT_B = taylor_matrix([(0, 0), (1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (3, 1), (1, 2), (2, 2)], TERMS)


def compile_seconds() -> dict:
    """Wall seconds of the first call of each spatial kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


@njit
def terms(X, T, P, I):
    """(M_wgt (2 S, 2 S), V_wgt (2 S, 1)) of Eq. (57) at the state X = [q.ravel(), q-dot.ravel()]
    (real or complex); packed parameters P, I as :class:`SpatialKernel`.  V_wgt is NaN if a
    contact least squares is singular."""
    S = I[0]
    R = I[1]
    nm = I[2]
    n_iter = I[3]
    ntk = I[4]
    ntb = I[5]
    L, holes, core_ej, rod_ej, o = frame_parameters(P, S, R)
    mass = P[o : o + S]
    o += S
    Iloc = P[o : o + 3 * S].reshape((S, 3))
    o += 3 * S
    Fg = P[o : o + 3 * S].reshape((S, 3))
    o += 3 * S
    matk = P[o : o + 6 * ntk].reshape((ntk, 6))
    o += 6 * ntk
    matb = P[o : o + 9 * ntb].reshape((ntb, 9))
    o += 9 * ntb
    mu = P[o]
    d_sat = P[o + 1]
    reg = P[o + 2]
    rod_end, rod_nc, rod_contact = rod_tables(I, R, nm)

    dt = X.dtype
    n = 2 * S
    qd = X[n:]
    Rf = np.empty((S, 3, 3), dtype=dt)
    Rp = np.empty((S, 3, 3), dtype=dt)
    p = np.empty((S, 3), dtype=dt)
    Om = np.empty((S, 2, 3), dtype=dt)
    Pp = np.empty((S, 2, 3), dtype=dt)
    chain(X, L, matk, p, Rf, Rp, Om, Pp)
    M = np.empty((n, n), dtype=dt)
    mass_matrix(p, Rf, Om, Pp, mass, Iloc, M)
    W = np.empty((8, S, 3), dtype=dt)  # wm, um, omega, v, alpha, a, F, Mt
    frame_velocities(qd, p, Om, Pp, W[0], W[1], W[2], W[3])
    bias_accelerations(X, qd, L, matb, p, Rp, W[0], W[1], W[2], W[3], W[4], W[5])
    F = W[6]
    Mt = W[7]
    inertial_wrenches(Rf, W[2], W[4], W[5], mass, Iloc, Fg, F, Mt)
    Qv = np.empty(n, dtype=dt)
    no_hist = np.empty((0, nm))  # no friction history recorded
    for j in range(R):
        if T[j] == 0.0:
            continue
        ok = rod_loads(
            T[j],
            holes[j, 0],
            holes[j, 1],
            rod_end[j],
            rod_contact[j],
            rod_nc[j],
            X,
            qd,
            d_sat,
            L,
            p,
            Rf,
            mu,
            n_iter,
            reg,
            F,
            Mt,
            no_hist,
        )[0]
        if not ok:
            for i in range(n):
                Qv[i] = X[0] * 0.0 + np.nan
            return M, Qv.reshape((n, 1))
    generalised_forces(p, Om, Pp, F, Mt, Qv)
    add_elastic_forces(X, L, holes, core_ej, rod_ej, Qv)
    return M, Qv.reshape((n, 1))


@njit
def rhs(X, T, P, I):
    """X-dot (4 S,) at the state X = [q.ravel(), q-dot.ravel()] (real or complex): M a = V solved."""
    M, Q = terms(X, T, P, I)
    ok = gauss_solve(M, Q)
    n = M.shape[0]
    out = np.empty(2 * n, dtype=X.dtype)
    for i in range(n):
        out[i] = X[n + i]
        out[n + i] = Q[i, 0] if ok else Q[i, 0] * 0.0 + np.nan
    return out


@njit
def forcing_jac(X, T, P, I, h, lanes):
    """(M_wgt (n, n) at the real state X, dV_wgt/dX (n, 2 n)) by the complex step over the
    first ``lanes`` of the 2 n lanes X + i h e_k (columns beyond are zero): the linearisation's
    K = -dV/dq and C = -dV/dq-dot (vp_model.dynamics.modes), with no solve by M (which a lumping with
    massless frames leaves singular)."""
    nn = X.shape[0]
    n = nn // 2
    M0, _ = terms(X, T, P, I)
    D = np.zeros((n, nn))
    Xc = np.empty(nn, dtype=np.complex128)
    for k in range(min(lanes, nn)):
        for i in range(nn):
            Xc[i] = X[i]
        Xc[k] = X[k] + 1j * h
        _, Q = terms(Xc, T, P, I)
        for i in range(n):
            D[i, k] = Q[i, 0].imag / h
    return M0, D


@njit
def jac(X, T, P, I, h):
    """d X-dot / d X (4 S, 4 S) by the complex step: column k = Im rhs(X + i h e_k) / h."""
    nn = X.shape[0]
    J = np.empty((nn, nn))
    Xc = np.empty(nn, dtype=np.complex128)
    for k in range(nn):
        for i in range(nn):
            Xc[i] = X[i]
        Xc[k] = X[k] + 1j * h
        f = rhs(Xc, T, P, I)
        for i in range(nn):
            J[i, k] = f[i].imag / h
    return J


def pack(frames, gravity, friction):
    """(P, I) of :class:`SpatialKernel` (see there) for ``frames``, ``gravity`` (3,) m/s^2 and ``friction``."""
    L, holes, ends, contacts, nc, cmat = rod_layout(frames)
    S, R, ncmax = L.size, holes.shape[0], cmat.shape[1]
    m = np.asarray(frames.mass_kg, dtype=float)
    g = np.asarray(gravity, dtype=float)
    P = np.concatenate(
        [
            L,
            holes.ravel(),
            np.asarray(frames.core_ej, dtype=float),
            np.asarray(frames.rod_ej, dtype=float).ravel(),
            m,
            np.asarray(frames.inertia_kg_m2, dtype=float).ravel(),
            (m[:, None] * g[None, :]).ravel(),
            _MAT_K.ravel(),
            _MAT_B.ravel(),
            [float(friction.mu), float(friction.d_sat_m_s), float(max(friction.contact_regularization, 1e-12))],
        ]
    )
    I = np.concatenate(
        [
            np.array([S, R, ncmax, int(friction.iterations), _MAT_K.shape[0], _MAT_B.shape[0]], dtype=np.int64),
            ends,
            nc,
            cmat.ravel(),
        ]
    ).astype(np.int64)
    return P, I


class SpatialKernel:
    """The compiled spatial right-hand side of one :class:`vp_model.dynamics.system.VPDynamics`.

    ``frames``, ``gravity`` (3,) and ``friction`` as ``VPDynamics``; the state is X = [q.ravel(),
    q-dot.ravel()] (4 S,) as ``VPDynamics(planar=False)``.  Parameters packed once (:func:`pack`):
    P = [L, holes, E_c J_c, E_r J_r, m, I_loc, m g, series coefficients, mu, d_sat, reg],
    I = [S, R, max contacts, friction iterations, series terms (2), end frames, contact
    counts, contact frames].
    """

    def __init__(self, frames, gravity, friction):
        self.closed = friction.tol is None
        self.S = int(np.asarray(frames.lengths_m).size)
        self.R = int(np.asarray(frames.holes_m).shape[0])
        self.P, self.I = pack(frames, gravity, friction)
        self._rhs = rhs
        self._jac = jac
        self._warm()

    def _warm(self) -> None:
        if "spatial_rhs" in _COMPILE_S:
            return
        X = np.zeros(4 * self.S)
        T = np.zeros(self.R)
        t0 = time.perf_counter()
        self._rhs(X, T, self.P, self.I)
        t1 = time.perf_counter()
        self._jac(X, T, self.P, self.I, COMPLEX_STEP)
        t2 = time.perf_counter()
        _COMPILE_S["spatial_rhs"] = t1 - t0
        _COMPILE_S["spatial_jac"] = t2 - t1

    def supports(self, tensions) -> bool:
        """Inside the closed form: no tension, or fixed-iteration friction."""
        return bool(self.closed or not np.any(np.asarray(tensions) != 0))

    def rhs(self, X, tensions) -> np.ndarray:
        """X-dot (4 S,) for one state (real, or complex for a complex-step lane)."""
        X = np.asarray(X)
        dt = np.complex128 if np.iscomplexobj(X) else np.float64
        return self._rhs(np.ascontiguousarray(X, dtype=dt), np.asarray(tensions, dtype=float), self.P, self.I)

    def jac(self, X, tensions) -> np.ndarray:
        """d X-dot / d X (4 S, 4 S) by the complex step inside the kernel."""
        return self._jac(
            np.ascontiguousarray(X, dtype=float), np.asarray(tensions, dtype=float), self.P, self.I, COMPLEX_STEP
        )

    def forcing_jacobian(self, X, tensions, rates: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(M_wgt (2 S, 2 S), dV_wgt / dX (2 S, 4 S)) at the real state X, by the complex step
        inside the kernel (:func:`vp_model.dynamics.modes.linearise`: K = -dV/dq, C = -dV/dq-dot);
        ``rates=False`` leaves the q-dot columns zero (not computed)."""
        X = np.ascontiguousarray(X, dtype=float)
        lanes = X.size if rates else X.size // 2
        return forcing_jac(X, np.asarray(tensions, dtype=float), self.P, self.I, COMPLEX_STEP, lanes)


def for_dynamics(frames, gravity, friction, *, planar: bool, fast: bool, custom: bool, backend: str = "numba"):
    """(kernel or None, note or None) for a ``VPDynamics`` on the general (spatial) chain.

    The hook in ``VPDynamics.__init__`` (the general-chain branch on the numba backend)::

        self.kernel, self.kernel_note = kernels_spatial.for_dynamics(fr, self.gravity, self.friction,
            planar=self.planar, fast=self.fast, custom=custom, backend=self.backend)
    """
    if custom or fast:
        return None, None
    if planar:
        return None, "planar general chain (fast_planar=False): numpy path"
    if backend == "numpy":
        return None, None
    return SpatialKernel(frames, gravity, friction), None

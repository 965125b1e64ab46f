"""Compiled (numba) kernels of the VP dynamics: the planar right-hand side and its Jacobian.

The planar right-hand side of Eq. (58) for the paper's dynamic cases (8 unknowns) costs
~45 numpy calls of ~1 us each on 8-element arrays in :mod:`vp_model.dynamics.planar`: call
overhead, not arithmetic.  :func:`_planar_rhs` is the same computation as one compiled
function of scalar loops over the shared stages (generic over float64 / complex128):

* the planar chain in chord form (:mod:`vp_model.kernels.chain_planar`): series functions,
  frames, partials G, M_wgt = G^T diag(m) G + T^T diag(I_yy) T (Eq. (57)), the bias
  accelerations and gravity;
* the elastic forces of Eqs. (23)-(29) (:mod:`vp_model.kernels.elastic_planar`; NaN everywhere
  when a rod's 1 - k delta <= 0 anywhere, as :class:`~vp_model.dynamics.planar.PlanarDynamics`);
* every tensioned rod's contact least squares and the fixed-iteration friction rule of Sec.
  6.2 with sat(d-dot / d_sat) (:mod:`vp_model.kernels.contact_planar`, Eqs. (31)-(50));
* M_wgt a = V_wgt by Gaussian elimination (:func:`vp_model.kernels.linalg.gauss_solve`,
  pivots on real parts, so the complex step follows the real run's branch).

:func:`_planar_jac` is the complex-step Jacobian inside the kernel: the 2 n lanes
X + i h e_k, exact to round-off.  The integrator loops around them are
:mod:`vp_model.kernels.newmark_loop`, :mod:`~vp_model.kernels.rk45_loop` and
:mod:`~vp_model.kernels.radau_loop`.

The model's constants travel as one tuple ``P`` (:attr:`PlanarKernel.args`): lengths L (S,),
masses (S,), I_yy (S,), gravity forces [m g_x; m g_z] (2 S,), holes (R, 2), E_c J_c (S,),
E_r J_r (S, R), end frames (R,), contact counts (R,), contact frames (R, nc_max), mu,
friction iterations, d_sat (m/s), contact regularisation, series coefficients (TERMS, 3).

The numpy path (:mod:`vp_model.dynamics.planar`) is the reference these kernels are tested
against (``tests/test_kernels.py``, stage by stage ``tests/test_kernel_stages_planar.py``).
Compiled code is cached on disk (:mod:`vp_model.kernels.jit`, ``NUMBA_CACHE_DIR`` to move
it): the first process compiles (measured by :func:`compile_seconds`), later ones load.
Whether it is used at all is :mod:`vp_model.backend`'s decision.

Not compiled here (numpy path): the general spatial chain, tolerance-mode friction
(``Friction.tol``) and rods with holes off the x-z plane.
"""

from __future__ import annotations

import time

import numpy as np

from ..newton import COMPLEX_STEP
from ..series import TERMS, taylor_matrix
from .chain_planar import (
    CHAIN_ROWS,
    assemble_planar,
    bias_forces_planar,
    chain_planar,
    mass_matrix_planar,
    partials_planar,
)
from .contact_planar import ROD_ROWS, rod_loads
from .elastic_planar import elastic_planar
from .jit import njit
from .layout import rod_layout
from .linalg import gauss_solve

__all__ = ["PlanarKernel", "compile_seconds"]

_COMPILE_S: dict = {}

#: (TERMS, 3) power-series coefficients in w of S = c_1, S', S'' (as vp_model.dynamics.planar)
_MAT = taylor_matrix([(1, 0), (1, 1), (1, 2)], TERMS)


def compile_seconds() -> dict:
    """Wall seconds of the first call of each kernel in this process (compile or cache load)."""
    return dict(_COMPILE_S)


@njit(inline="always")
def _planar_terms(beta, bd, T, P, want_q):
    """(M_wgt (S, S), V_wgt (S,)) of the planar chain at (beta, beta-dot), tensions ``T`` (R,);
    ``want_q`` False returns V_wgt uninitialised (M only)."""
    L, mass, Iyy, g2, holes, core_ej, rod_ej, rod_end, rod_nc, rod_contact, mu, n_iter, d_sat, reg, mat = P
    S = beta.shape[0]
    zero = beta[0] * 0.0
    W = np.empty((CHAIN_ROWS, S), dtype=beta.dtype)
    second = S >= 0  # True, typed boolean (a literal compiles one more specialisation)
    chain_planar(beta, L, mat, second, W)
    G = np.empty((2 * S, S), dtype=beta.dtype)
    partials_planar(W, L, G)
    M = np.empty((S, S), dtype=beta.dtype)
    mass_matrix_planar(G, L, mass, Iyy, M)
    Q = np.empty_like(beta)
    if not want_q:
        return M, Q
    F = np.empty(2 * S, dtype=beta.dtype)
    bias_forces_planar(W, bd, L, mass, g2, F)
    Qe = np.empty_like(beta)
    if elastic_planar(beta, L, holes, core_ej, rod_ej, Qe):
        for i in range(S):  # as PlanarDynamics: NaN everywhere
            Qe[i] = zero + np.nan
    My = np.zeros(S, dtype=beta.dtype)
    V = np.empty((ROD_ROWS, rod_contact.shape[1] + 1), dtype=beta.dtype)
    no_hist = np.empty((0, 1))
    for j in range(T.shape[0]):
        if T[j] == 0.0:
            continue
        _, _, ok = rod_loads(
            T[j],
            holes[j, 0],
            rod_nc[j],
            rod_end[j],
            rod_contact[j],
            W[1],
            W[7],
            W[8],
            bd,
            L,
            mu,
            d_sat,
            n_iter,
            reg,
            V,
            no_hist,
            F,
            My,
        )
        if not ok:
            for i in range(S):
                Q[i] = zero + np.nan
            return M, Q
    assemble_planar(Qe, My, F, G, L, Q)
    return M, Q


@njit
def _planar_rhs(X, T, P):
    """X-dot = [beta-dot; M_wgt^-1 V_wgt] (2 S,) of Eq. (58) at X = [beta; beta-dot]."""
    S = X.shape[0] // 2
    beta = X[:S].copy()
    bd = X[S:].copy()
    M, Q = _planar_terms(beta, bd, T, P, True)
    B = np.empty((S, 1), dtype=X.dtype)
    for i in range(S):
        B[i, 0] = Q[i]
    if not gauss_solve(M, B):
        for i in range(S):
            B[i, 0] = X[0] * 0.0 + np.nan
    out = np.empty(2 * S, dtype=X.dtype)
    for i in range(S):
        out[i] = bd[i]
        out[S + i] = B[i, 0]
    return out


@njit
def _planar_jac(X, T, P, h):
    """d X-dot / d X (2 S, 2 S) by the complex step: column k = Im rhs(X + i h e_k) / h."""
    n = X.shape[0]
    J = np.empty((n, n))
    Xc = np.empty(n, dtype=np.complex128)
    for k in range(n):
        for i in range(n):
            Xc[i] = X[i]
        Xc[k] = X[k] + 1j * h
        f = _planar_rhs(Xc, T, P)
        for i in range(n):
            J[i, k] = f[i].imag / h
    return J


class PlanarKernel:
    """The compiled planar right-hand side of one :class:`vp_model.dynamics.system.VPDynamics`.

    ``frames``, ``gravity`` (3,) and ``friction`` as :class:`~vp_model.dynamics.planar.PlanarDynamics`;
    :meth:`supports` says whether a tension vector is inside the kernel's closed form.
    :attr:`args` is the constants tuple ``P`` of the kernels (module text).
    """

    def __init__(self, frames, gravity, friction):
        L, holes, ends, _, nc, cmat = rod_layout(frames)
        S = L.size
        m = np.ascontiguousarray(frames.mass_kg, dtype=float)
        g = np.asarray(gravity, dtype=float)
        scale = max(np.abs(holes).max(initial=0), 1e-30)
        self.in_plane = np.abs(holes[:, 1]) <= 1e-12 * scale
        self.closed = friction.tol is None
        self._supported: dict = {}
        self.args = (
            L,
            m,
            np.ascontiguousarray(np.asarray(frames.inertia_kg_m2, dtype=float)[:, 1]),
            np.concatenate([m * g[0], m * g[2]]),
            np.ascontiguousarray(holes),
            np.ascontiguousarray(frames.core_ej, dtype=float),
            np.ascontiguousarray(frames.rod_ej, dtype=float),
            ends,
            nc,
            cmat,
            float(friction.mu),
            int(friction.iterations),
            float(friction.d_sat_m_s),
            float(max(friction.contact_regularization, 1e-12)),
            _MAT,
        )
        self.S = S
        self._warm()

    def _warm(self) -> None:
        """First calls (compile, or load from the on-disk cache), timed once per process."""
        if "planar_rhs" in _COMPILE_S:
            return
        X = np.zeros(2 * self.S)
        T = np.zeros(self.args[4].shape[0])
        t0 = time.perf_counter()
        _planar_rhs(X, T, self.args)
        t1 = time.perf_counter()
        _planar_jac(X, T, self.args, COMPLEX_STEP)
        t2 = time.perf_counter()
        _COMPILE_S["planar_rhs"] = t1 - t0
        _COMPILE_S["planar_jac"] = t2 - t1

    def supports(self, tensions) -> bool:
        """Every tensioned rod inside the closed form (fixed-iteration friction, hole in the x-z plane)?"""
        T = np.asarray(tensions, dtype=float)
        key = T.tobytes()
        ok = self._supported.get(key)
        if ok is None:
            nz = T != 0
            ok = bool(not nz.any() or (self.closed and np.all(self.in_plane[nz])))
            if len(self._supported) < 4096:
                self._supported[key] = ok
        return ok

    def rhs(self, X, tensions) -> np.ndarray:
        """X-dot (2 S,) for one real state."""
        return _planar_rhs(X, tensions, self.args)

    def jac(self, X, tensions) -> np.ndarray:
        """d X-dot / d X (2 S, 2 S) by the complex step inside the kernel."""
        return _planar_jac(np.ascontiguousarray(X, dtype=float), tensions, self.args, COMPLEX_STEP)

    def terms(self, beta, beta_dot, tensions):
        """(M_wgt, V_wgt) for one state (real or complex), for the tests."""
        dt = np.result_type(beta, beta_dot, float)
        return _planar_terms(
            np.ascontiguousarray(beta, dtype=dt),
            np.ascontiguousarray(beta_dot, dtype=dt),
            np.asarray(tensions, dtype=float),
            self.args,
            True,
        )

"""Second-order local kinematics with torsion: the bias terms of Eqs. (54)-(56) for (beta, gamma, tau).

The arc of :mod:`vp_model.twist_kinematics` is written with its rotation vector rho = L (-gamma,
beta, tau) (linear in q), theta^2 = w = rho . rho::

    p_loc     = L (S e3 + A rho x e3 + B rho_3 rho)
    omega_loc = J_l(rho) rho-dot = d + A rho x d + B rho x (rho x d),   d = rho-dot

Along the path q(t) = q + t q-dot (q-ddot = 0, so rho-ddot = 0) with w' = 2 rho . d and
w'' = 2 d . d, every series function f(w) has f' = f_w w' and f'' = f_ww w'^2 + f_w w''::

    u_hat = p_loc'' = L [S'' e3 + A'' rho x e3 + 2 A' d x e3
                         + B'' rho_3 rho + 2 B' (d_3 rho + rho_3 d) + 2 B d_3 d]
    w_hat = omega_loc' = A' rho x d + B' rho x (rho x d) + B d x (rho x d)

in the parent frame, as :func:`vp_model.dynamics.kinematics.local_bias` (which it equals at
tau = tau-dot = 0).  The w-derivatives of C, S, A, B = c_0 .. c_3 (:mod:`vp_model.series`) come
from d c_k / dw = (c_{k-1} - k c_k) / (2 w) and d^2 c_k / dw^2 = (c_{k-1}' - (k + 2) c_k') / (2 w),
by their Taylor series for |w| < 1 (the closed forms cancel there); everything is analytic in
(q, q-dot), so the complex step through it is exact.
"""

from __future__ import annotations

import numpy as np

from ..series import TERMS, closed_forms, taylor, taylor_matrix

__all__ = ["twist_series_derivatives", "local_bias_twist"]

_SERIES_LIMIT = 1.0
#: Columns: S, A, B, S', A', B', S'', A'', B'' (d/dw) as power series in w.
_MAT = taylor_matrix([(1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (3, 1), (1, 2), (2, 2), (3, 2)], TERMS)


def twist_series_derivatives(w):
    """S, A, B and their first and second w-derivatives (nine arrays), complex-safe, exact at 0."""
    w = np.asarray(w)
    small = np.abs(w) < _SERIES_LIMIT
    series = tuple(np.moveaxis(taylor(np.where(small, w, 0.0), _MAT), -1, 0))
    if np.all(small):
        return series
    _, *closed = closed_forms(np.where(small, 1.0, w))  # S ... B'' (the series' columns)
    return tuple(np.where(small, s, c) for s, c in zip(series, closed))


def _cross(a, b):
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def local_bias_twist(q: np.ndarray, qd: np.ndarray, lengths: np.ndarray):
    """u_hat = d^2 p_loc/dt^2 and w_hat = d omega_loc/dt with q-ddot = 0, (..., S, 3) each (m/s^2, rad/s^2).

    ``q``, ``qd`` (..., S, 3): (beta, gamma, tau) (1/m, 1/m, rad/m) and their rates; ``lengths``
    (S,) m.  Parent-frame components (see the module text)."""
    L = np.asarray(lengths, dtype=float)
    rho = np.stack([-q[..., 1] * L, q[..., 0] * L, q[..., 2] * L], -1)
    d = np.stack([-qd[..., 1] * L, qd[..., 0] * L, qd[..., 2] * L], -1)
    w = np.sum(rho * rho, -1)
    S, A, B, S1, A1, B1, S2, A2, B2 = twist_series_derivatives(w)
    w1 = 2 * np.sum(rho * d, -1)
    w2 = 2 * np.sum(d * d, -1)

    def rates(f1, f2):  # (f', f'') along the path
        return f1 * w1, f2 * w1 * w1 + f1 * w2

    _, s2 = rates(S1, S2)
    a1, a2 = rates(A1, A2)
    b1, b2 = rates(B1, B2)
    e3 = np.zeros(np.broadcast_shapes(rho.shape, d.shape), dtype=np.result_type(rho, d))
    e3[..., 2] = 1.0
    r3, d3 = rho[..., 2:3], d[..., 2:3]
    x = lambda f: f[..., None]  # noqa: E731
    u_hat = L[..., None] * (
        x(s2) * e3
        + x(a2) * _cross(rho, e3)
        + 2 * x(a1) * _cross(d, e3)
        + x(b2) * r3 * rho
        + 2 * x(b1) * (d3 * rho + r3 * d)
        + 2 * x(B) * d3 * d
    )
    rxd = _cross(rho, d)
    w_hat = x(a1) * rxd + x(b1) * _cross(rho, rxd) + x(B) * _cross(d, rxd)
    return u_hat, w_hat

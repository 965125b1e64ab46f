"""The series functions of the arc kinematics, c_k(w) = sum_j (-1)^j w^j / (2 j + k)!.

With w = theta^2 (theta = k L the arc's bending angle): c_0 = cos theta, c_1 = sin theta /
theta, c_2 = (1 - cos theta) / theta^2, c_3 = (theta - sin theta) / theta^3 (C, S, A, B of
:mod:`vp_model.kinematics`).  Near w = 0 they are evaluated by their Taylor series, one power
table times one coefficient matrix; this module builds every such matrix
(:func:`taylor_matrix`) and evaluates it (:func:`taylor`).

Truncation, one rule per validity range (the truncation error is below the first dropped
term, |w|^n / (2 n)!, relative to c_k(0) = 1/k!):

* |w| < 0.1 (the kinematics of statics and dynamics, closed forms above it):
  :data:`TERMS_SMALL` = 8 terms, error < 0.1^8 / 16! ~ 5e-22;
* |w| < 1 (the second-order terms of the dynamics, whose closed forms lose accuracy to
  cancellation for small w): :data:`TERMS` = 14 terms, error < 1 / 28! ~ 3e-30.
"""

from __future__ import annotations

from math import factorial

import numpy as np

__all__ = ["TERMS", "TERMS_SMALL", "taylor_matrix", "taylor"]

#: Terms for |w| < 1.
TERMS = 14
#: Terms for |w| < 0.1.
TERMS_SMALL = 8


def _coefficients(k: int, nterms: int) -> np.ndarray:
    j = np.arange(nterms)
    return (-1.0) ** j / np.array([factorial(2 * i + k) for i in j], dtype=float)


def taylor_matrix(columns, nterms: int = TERMS) -> np.ndarray:
    """(nterms, len(columns)): power-series coefficients in w of d^d c_k / dw^d per (k, d)."""
    out = np.zeros((nterms, len(columns)))
    for col, (k, d) in enumerate(columns):
        c = _coefficients(k, nterms)[d:]
        for i in range(d):
            c = c * np.arange(d - i, nterms - i)
        out[: nterms - d, col] = c
    return out


def taylor(w, matrix: np.ndarray) -> np.ndarray:
    """The series of :func:`taylor_matrix` at w: shape w.shape + (columns,) (complex-safe)."""
    return (np.asarray(w)[..., None] ** np.arange(matrix.shape[0])) @ matrix


def closed_forms(wl):
    """C, S, A, B and S', A', B', S'', A'', B'' (d/dw) in closed form at w = ``wl`` (nonzero).

    From c_0 = cos theta, c_1 = sin theta / theta, c_{k+2} = (1/k! - c_k) / w and the derivative rule
    d c_k / dw = (c_{k-1} - k c_k) / (2 w); cancellation makes them inaccurate for small w, where
    the series of :func:`taylor_matrix` are used instead (the callers switch by their own limit)."""
    th = np.sqrt(wl)
    C = np.cos(th)
    S = np.sin(th) / th
    A = (1 - C) / wl
    B = (1 - S) / wl
    S1 = (C - S) / (2 * wl)
    A1 = (S - 2 * A) / (2 * wl)
    B1 = (A - 3 * B) / (2 * wl)
    S2 = (-S / 2 - 3 * S1) / (2 * wl)
    A2 = (S1 - 4 * A1) / (2 * wl)
    B2 = (A1 - 5 * B1) / (2 * wl)
    return C, S, A, B, S1, A1, B1, S2, A2, B2

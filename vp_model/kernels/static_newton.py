"""The Newton stage of the static kernels: complex-step Jacobian and Newton's method, compiled.

* :func:`evaluate` -- the static residual of the kernel's kind (planar
  :func:`vp_model.kernels.static_planar._residual`, spatial
  :func:`vp_model.kernels.static_spatial.residual_spatial`);
* :func:`lanes` -- the complex-step Jacobian dQ/dx (lanes x + i h e_k, exact to round-off),
  the derivative the numpy path takes (:func:`vp_model.newton.complex_step_lanes`);
* :func:`norm` -- max |r| / scale (inf when not finite), the convergence measure (1/m);
* :func:`newton` -- :func:`vp_model.newton.newton_solve` transcribed: the same convergence
  test, step cap, backtracking line search and round-off floor, Gaussian elimination with
  partial pivoting (:func:`vp_model.kernels.linalg.gauss_solve`) in place of LAPACK, so that
  a Newton attempt costs one Python call.  It is also the one entry point for the Jacobian
  (``max_iterations`` 0): numba optimises the linked residuals once per entry point.  The
  stages above are inlined into it (``inline="always"``): each compiled function of its own
  would re-optimise the linked residuals once more on a cold compile.

Packed parameters P, I, the gravity vector and the record as
:class:`vp_model.kernels.static.StaticKernel`.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit
from .linalg import gauss_solve
from .static_planar import _residual
from .static_spatial import residual_spatial

__all__ = ["evaluate", "lanes", "norm", "newton"]


@njit(inline="always")
def evaluate(x, T, g2, P, I, contacts, record, rec):
    """The residual of the kernel's kind: I[0] = 0 planar, 1 spatial (complex128 x)."""
    if I[0] == 1:
        return residual_spatial(x, T, g2, P, I, contacts, record, rec)
    return _residual(x, T, g2, P, I, contacts, record, rec)


@njit(inline="always")
def lanes(x, h, T, g2, P, I, contacts, rec, J, r):
    """Complex-step lanes at x: J[:, k] = Im Q(x + i h e_k) / h, r = Re Q(x + i h e_0)."""
    n = x.shape[0]
    off = I.shape[0] < 0  # False, typed boolean: a literal False would compile one more specialisation
    Xc = np.empty(n, dtype=np.complex128)
    for k in range(n):
        for i in range(n):
            Xc[i] = x[i]
        Xc[k] = x[k] + 1j * h
        f = evaluate(Xc, T, g2, P, I, contacts, off, rec)
        for i in range(n):
            J[i, k] = f[i].imag / h
        if k == 0:
            for i in range(n):
                r[i] = f[i].real


@njit(inline="always")
def norm(r, scale):
    """max |r| / scale, inf when not finite (as newton_solve's norm)."""
    v = 0.0
    for i in range(r.shape[0]):
        a = abs(r[i])
        if a != a:
            return math.inf
        if a > v:
            v = a
    v = v / scale
    return v if math.isfinite(v) else math.inf


@njit(inline="always")
def _step(J, r, max_step, Kc, dx):
    """The Newton step dx = -J^-1 r (n, 1), scaled down to max |dx| <= max_step; False if singular."""
    n = r.shape[0]
    for i in range(n):
        dx[i, 0] = -r[i]
        for k in range(n):
            Kc[i, k] = J[i, k]
    if not gauss_solve(Kc, dx):
        return False
    big = 0.0
    for i in range(n):
        a = abs(dx[i, 0])
        if a != a:
            big = a
            break
        if a > big:
            big = a
    if big > max_step:
        fac = max_step / big
        for i in range(n):
            dx[i, 0] *= fac
    return True


@njit(inline="always")
def _backtrack(x, dx, res, nt, scale, T, g2, P, I, contacts, rec, x_try, rt):
    """Halve t from 1 until |r(x + t dx)| <= (1 - 1e-4 t) |r(x)| or t < 1e-6 (newton_solve's
    line search); ``nt`` the norm at t = 1.  Returns (t, norm at x_try = x + t dx); ``rt`` the
    residual there when t < 1."""
    n = x.shape[0]
    off = I.shape[0] < 0
    Xc = np.empty(n, dtype=np.complex128)
    t = 1.0
    while not nt <= (1 - 1e-4 * t) * res and t >= 1e-6:
        t *= 0.5
        for i in range(n):
            x_try[i] = x[i] + t * dx[i, 0]
            Xc[i] = x_try[i]
        rr = evaluate(Xc, T, g2, P, I, contacts, off, rec)
        for i in range(n):
            rt[i] = rr[i].real
        nt = norm(rt, scale)
    return t, nt


@njit
def newton(x0, T, g2, P, I, contacts, ctrl, max_iterations, rec, Jout):
    """:func:`vp_model.newton.newton_solve` transcribed; returns (x, status, iterations, residual).

    ctrl = [scale, tol, max_step, floor, h].  status: 0 converged, 1 converged to the round-off
    floor, 2 singular Jacobian, 3 line search failed, 4 no convergence in ``max_iterations``.
    The final x is recorded into ``rec`` (the residual with ``record``); ``Jout`` (n + 1, n)
    receives the last Jacobian formed and the final residual (with ``max_iterations`` 0: those at
    x0).  The Jacobian's lanes are evaluated only where a Newton step is taken: after a step the
    residual alone decides convergence (same iterates, one Jacobian fewer per solve).
    """
    off = I.shape[0] < 0  # False and not off True, typed boolean (no literal specialisations)
    scale = ctrl[0]
    tol = ctrl[1]
    max_step = ctrl[2]
    floor = ctrl[3]
    h = ctrl[4]
    n = x0.shape[0]
    x = x0.copy()
    J = np.empty((n, n))
    r = np.empty(n)
    rt = np.empty(n)
    Kc = np.empty((n, n))
    dx = np.empty((n, 1))
    x_try = np.empty(n)
    lanes(x, h, T, g2, P, I, contacts, rec, J, r)
    res = math.inf
    status = 4
    iters = max_iterations
    fresh = True  # J is the Jacobian at x
    Xc = np.empty(n, dtype=np.complex128)
    for it in range(max_iterations + 1):
        res = norm(r, scale)
        if res <= tol:
            status = 0
            iters = it
            break
        if it == max_iterations:
            break
        if not fresh:  # the Jacobian only where a step is taken (none at the converged point)
            lanes(x, h, T, g2, P, I, contacts, rec, J, r)
            fresh = True
        if not _step(J, r, max_step, Kc, dx):
            status = 2
            iters = it
            break
        for i in range(n):
            x_try[i] = x[i] + dx[i, 0]
            Xc[i] = x_try[i]
        rr = evaluate(Xc, T, g2, P, I, contacts, off, rec)  # the residual at the full step
        for i in range(n):
            rt[i] = rr[i].real
        t, nt = _backtrack(x, dx, res, norm(rt, scale), scale, T, g2, P, I, contacts, rec, x_try, rt)
        if t < 1e-6 and not nt < res:
            if res <= floor * tol:
                status = 1
                iters = it
            else:
                status = 3
                iters = it + 1
            break
        for i in range(n):
            x[i] = x_try[i]
            r[i] = rt[i]
        fresh = False
    for i in range(n):
        Xc[i] = x[i]
        Jout[n, i] = r[i]
        for k in range(n):
            Jout[i, k] = J[i, k]
    evaluate(Xc, T, g2, P, I, contacts, not off, rec)
    return x, status, iters, res

"""The coupled statics' Newton on the KKT system (:mod:`vp_model.coupled.statics`): the loop and
which compiled path runs it.

:func:`newton_kkt`: damped Newton on the KKT residual with its exact Jacobian (block solve,
backtracking on the scaled residual).  Planar systems without tendons on the ``numba`` backend
run :class:`vp_model.kernels.coupled_fast.PlanarCoupledFast`'s loop; spatial ones
:func:`_newton_spatial` on the compiled spatial kernel (the same iterates as the loop in Python
below, the Jacobian only where another step follows); :func:`fast_planar` (False) restores
the previous path for both (Newton in Python on :meth:`CoupledSystem.residual_and_jacobian`,
the Jacobian at every full step, the numpy least-squares start, the recorded residual for the
result) for the benchmark and the tests.
"""

from __future__ import annotations

import math

import numpy as np

from ..newton import CHORDS, chord_converges, chord_plausible
from .result import FAST_RECORD
from .system import CoupledSystem

__all__ = ["fast_planar", "newton_kkt"]

#: use the compiled planar Newton (:mod:`vp_model.kernels.coupled_fast`) where it applies;
#: False keeps the previous path (Newton in Python on :meth:`CoupledSystem.residual_and_jacobian`)
#: for the benchmark and the tests (:func:`fast_planar`)
_FAST = {"planar": True}


def fast_planar(enabled: bool | None = None) -> bool:
    """Whether the compiled statics' fast path is used (set it with ``enabled``); the previous
    value.  On: the planar Newton of :class:`~vp_model.kernels.coupled_fast.PlanarCoupledFast`,
    the spatial :func:`_newton_spatial`, the compatibility-rows-only start and the result read
    off x; off: the previous path for both (the benchmark's and the tests' reference)."""
    old = _FAST["planar"]
    if enabled is not None:
        _FAST["planar"] = FAST_RECORD["on"] = bool(enabled)
    return old


def _norm(r, scale) -> float:
    """max |r_i| / scale_i, inf if not finite: :meth:`CoupledSystem.scaled_norm`'s value (the
    ufuncs and the array method called directly, a few microseconds less per call)."""
    v = float(np.divide(np.abs(r), scale).max()) if r.size else 0.0
    return v if math.isfinite(v) else np.inf


def _fast(sysm: CoupledSystem, ext=None):
    """The compiled planar Newton of ``sysm`` or None (numpy backend, spatial, tendons or tip loads)."""
    if not _FAST["planar"] or ext is not None or not sysm.planar or sysm.R == 0 or sysm.backend != "numba":
        return None
    from ..kernels.coupled_fast import fast_for

    return fast_for(sysm)


def _fast_spatial(sysm: CoupledSystem, ext=None):
    """The compiled spatial kernel of ``sysm`` for the statics' faster start and Newton loop, or
    None (the previous path: :func:`fast_planar` off; planar, numpy backend, tendons or tip loads)."""
    if not _FAST["planar"] or (ext is not None and ext.active) or sysm.planar or sysm.R == 0:
        return None
    if sysm.backend != "numba":
        return None
    k = sysm.kernel()
    return k if hasattr(k, "start_multipliers") else None


def newton_kkt(
    sysm: CoupledSystem,
    x0,
    tensions,
    gravity,
    phi=None,
    *,
    tol: float,
    max_iterations: int,
    max_halvings: int = 30,
    rJ=None,
    ext=None,
    chords: bool = False,
):
    """Damped Newton on the KKT residual; (x, converged, iterations, residual, message).
    ``rJ``: residual and Jacobian at ``x0`` if already known; ``ext`` the tendons and tip load
    (:class:`vp_model.tendons.ExternalLoads`); ``chords``: chord steps where they apply (the
    compiled planar loop, :meth:`vp_model.kernels.coupled_fast.PlanarCoupledFast.newton`).
    Planar systems without tendons on the ``numba`` backend: the whole loop compiled
    (:mod:`vp_model.kernels.coupled_newton`, same steps)."""
    k = _fast(sysm, ext if ext is not None and ext.active else None)
    if k is not None:
        return k.newton(
            x0, tensions, gravity, phi, tol=tol, max_iterations=max_iterations, max_halvings=max_halvings, rJ=rJ,
            chords=chords,
        )  # fmt: skip
    if _fast_spatial(sysm, ext) is not None:
        return _newton_spatial(sysm, x0, tensions, gravity, phi, tol, max_iterations, max_halvings, rJ, chords)
    x = np.array(x0, dtype=float)
    r, J = sysm.residual_and_jacobian(x, tensions, gravity, phi, ext) if rJ is None else rJ
    res = sysm.scaled_norm(r)
    for it in range(max_iterations + 1):
        if res <= tol:
            return x, True, it, res, "converged"
        if it == max_iterations:
            break
        try:
            dx = sysm.newton_step(J, r)
        except np.linalg.LinAlgError:
            return x, False, it, res, f"singular KKT matrix at iteration {it}"
        if not np.all(np.isfinite(dx)):
            return x, False, it, res, f"singular KKT matrix at iteration {it}"
        t = 1.0
        for _ in range(max_halvings):
            xt = x + t * dx
            if t == 1.0:
                rt, Jt = sysm.residual_and_jacobian(xt, tensions, gravity, phi, ext)
            else:
                rt, Jt = np.real(sysm.residual(xt[None, :], tensions, gravity, phi, ext=ext)[0]), None
            rest = sysm.scaled_norm(rt)
            if rest < (1 - 1e-4 * t) * res or (rest < res and t < 1e-3):
                break
            t *= 0.5
        else:
            if res <= 100 * tol:
                return x, True, it, res, f"converged to the round-off floor (residual {res:.3e} 1/m)"
            return x, False, it, res, f"line search failed (residual {res:.3e} 1/m)"
        x, r, res = xt, rt, rest
        J = Jt if Jt is not None else sysm.residual_and_jacobian(x, tensions, gravity, phi, ext)[1]
    return x, False, max_iterations, res, f"no convergence in {max_iterations} iterations (residual {res:.3e} 1/m)"


def _newton_spatial(
    sysm: CoupledSystem, x0, tensions, gravity, phi, tol, max_iterations, max_halvings, rJ, chords=False
):
    """:func:`newton_kkt` on the compiled spatial kernel: the same iterates, the Jacobian only
    where another step follows (the quadratic-convergence estimate res (res / res_prev)^2 <= tol,
    or res^2 <= tol for the first step, marks a step as likely the last: its trial point takes the
    residual alone, and the Jacobian follows only if it did not converge); ``chords`` the chord
    steps of :meth:`vp_model.kernels.coupled_fast.PlanarCoupledFast._loop` (their switch
    :data:`vp_model.newton.CHORDS` too)."""
    chords = bool(chords) and CHORDS["on"]
    x = np.array(x0, dtype=float)
    from .blocks import COMPILED_STEP_MAX_BLOCK

    k = sysm.kernel() if sysm.blk.shape[1] <= COMPILED_STEP_MAX_BLOCK else None  # else numpy's batched solve
    kr = sysm.kernel()  # the compiled residual and Jacobian (as sysm's, without its dispatch)
    tensions = np.ascontiguousarray(tensions, dtype=float)
    gravity = np.ascontiguousarray(gravity, dtype=float)
    scale = sysm.row_scale
    r, J = kr.residual_and_jacobian(x, tensions, gravity, phi) if rJ is None else rJ
    res, prev = _norm(r, scale), np.inf
    stale = False  # J is the previous point's: the step is a chord step
    for it in range(max_iterations + 1):
        if res <= tol:
            return x, True, it, res, "converged"
        if it == max_iterations:
            break
        try:  # the tied rods' KKT blocks by their compatibility rows (the same dx to round-off)
            dx = k.newton_step(J, r, square=True) if k is not None else sysm.newton_step(J, r)
        except np.linalg.LinAlgError:
            return x, False, it, res, f"singular KKT matrix at iteration {it}"
        if not np.isfinite(dx).all():
            return x, False, it, res, f"singular KKT matrix at iteration {it}"
        more = it + 1 < max_iterations
        final = res * (res / prev) ** 2 <= tol if prev < np.inf else res * res <= tol
        chord = chords and more and not (final or stale) and chord_plausible(res, prev, tol)
        t = 1.0
        for _ in range(max_halvings):
            xt = x + t * dx
            if t == 1.0 and more and not (final or chord):
                rt, Jt = kr.residual_and_jacobian(xt, tensions, gravity, phi)
            else:
                rt, Jt = kr.residual(xt[None, :], tensions, gravity, phi)[0], None
            rest = _norm(rt, scale)
            if rest < (1 - 1e-4 * t) * res or (rest < res and t < 1e-3):
                break
            t *= 0.5
        else:
            if res <= 100 * tol:
                return x, True, it, res, f"converged to the round-off floor (residual {res:.3e} 1/m)"
            return x, False, it, res, f"line search failed (residual {res:.3e} 1/m)"
        x, r, prev, res = xt, rt, res, rest
        if res > tol and more:
            stale = chord and t == 1.0 and chord_converges(res, prev, tol)  # else a fresh Jacobian
            if not stale:
                J = Jt if Jt is not None else kr.residual_and_jacobian(x, tensions, gravity, phi)[1]
    return x, False, max_iterations, res, f"no convergence in {max_iterations} iterations (residual {res:.3e} 1/m)"

"""Sliding friction of the rods at the disk holes, Eqs. (41), (45)-(48): the law and its iteration.

:class:`Friction` holds the friction settings (mu, the contact/friction iteration rule of Secs.
4.4-4.5 and 6.2, the saturation velocity d_sat of Eq. (45), the static sign rule of Eq. (46),
the regularisation of the contact least squares).  :func:`sat` is the direction rule sigma:
sat(d-dot / d_sat) in dynamics (Eq. (45)), sgn(d) of the sliding displacement in statics
(Eq. (46)).  :func:`friction_fixed_point` is the iteration: starting from a constant axial
force (T_end = T_base, no friction), alternate the contact solve and the friction update
f_fr,c = mu |f_c| sigma_c (T_end = T_base - sum f_fr,c, Eq. (41); the rod's equilibrium
Eqs. (47)-(48) with friction), a fixed number of times (6 in the paper) or to a tolerance.

Used by the paper's contact (:func:`vp_model.contact.actuation_loads`), the fast planar
dynamics (:mod:`vp_model.dynamics.planar`) and, for its settings, the coupled contact; all of
its names are importable from :mod:`vp_model.contact` as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .results import InputError

__all__ = ["Friction", "sat", "friction_fixed_point", "MAX_FRICTION_ITERATIONS", "REGULARIZATION_WARN"]


@dataclass(frozen=True)
class Friction:
    """Sliding friction and the contact/friction iteration (Secs. 4.5, 6.2)."""

    #: Coefficient of sliding friction mu (-); Table 1's value was lost.
    mu: float = 0.0
    #: Fixed number of contact/friction iterations (Sec. 6.2: 6); used when ``tol`` is None.  A
    #: fixed count has no tolerance of its own: the VP statics measure how far it stopped from the
    #: friction fixed point (``details["friction"]["fixed_point"]``, the tip distance in mm) and
    #: warn beyond 0.001 mm (one iteration leaves friction out altogether: 14 mm on rod 2-2 30 N,
    #: mu 0.22; the paper's 6 stay within 2e-5 mm there).
    iterations: int = 6
    #: Iterate until the relative change of the contact magnitudes is below ``tol``.
    tol: float | None = None
    #: Cap on iterations in tolerance mode.
    max_iterations: int = 200
    #: Saturation velocity of Eq. (45) (m/s).
    d_sat_m_s: float = 0.05
    #: Static direction rule: sgn(d) (0) or sat(d / scale) with this scale (m).
    static_sign_scale_m: float = 0.0
    #: Relative Tikhonov weight of the contact least squares (see
    #: :func:`vp_model.contact_least_squares._min_norm_solve`); 0 gives the minimum-norm
    #: solution (floored at 1e-12 to stay solvable; ill-posed near equal consecutive curvatures).
    contact_regularization: float = 1e-3

    def __post_init__(self) -> None:
        _real("mu", self.mu, "(-)", lo=0.0)
        _count("iterations", self.iterations)
        if self.tol is not None:
            _real("tol", self.tol, "(relative change of the contact magnitudes)", lo=0.0, lo_open=True, hi=1.0)
        _count("max_iterations", self.max_iterations)
        _real("d_sat_m_s", self.d_sat_m_s, "(m/s)", lo=0.0, lo_open=True)
        _real("static_sign_scale_m", self.static_sign_scale_m, "(m)", lo=0.0)
        _real("contact_regularization", self.contact_regularization, "(relative Tikhonov weight)", lo=0.0)


#: Largest ``Friction.iterations`` / ``Friction.max_iterations`` (each iteration is a contact solve).
MAX_FRICTION_ITERATIONS = 10_000
#: ``Friction.contact_regularization`` above this moves the paper contact's tips by millimetres
#: (measured, rod 2-2 30 N: 1e-3 -> 1e-2 moves the tip 8.6 mm, 1e-1 bends it the other way):
#: the statics accept it with a warning in ``result.warnings``.
REGULARIZATION_WARN = 1e-2


def _real(name: str, v, unit: str, *, lo: float, lo_open: bool = False, hi: float | None = None) -> None:
    ok = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    ok = ok and math.isfinite(v) and (v > lo if lo_open else v >= lo) and (hi is None or v < hi)
    if not ok:
        rng = f"{'>' if lo_open else '>='} {lo:g}" + (f" and < {hi:g}" if hi is not None else "")
        raise InputError(f"Friction.{name} must be a finite number {rng} {unit}, got {v!r}", field=name)


def _count(name: str, v) -> None:
    ok = isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
    if not (ok and 1 <= v <= MAX_FRICTION_ITERATIONS):
        raise InputError(
            f"Friction.{name} must be an integer in [1, {MAX_FRICTION_ITERATIONS}] (contact/friction "
            f"iterations), got {v!r}",
            field=name,
        )


def sat(x, scale: float):
    """sat(x/scale) of Eq. (45); sgn(x) for scale 0.  Complex-safe (decides on the real part)."""
    if scale != 0 and not np.iscomplexobj(x):
        return np.minimum(np.maximum(x / scale, -1.0), 1.0)  # the same numbers, fewer calls
    xr = np.real(x)
    if scale == 0:
        return np.sign(xr)
    return np.where(np.abs(xr) <= scale, x / scale, np.sign(xr))


def _cabs(x):
    """|x| that is analytic for complex-step (sign decided on the real part)."""
    return x * np.sign(np.real(x))


def friction_fixed_point(f0, step, musig, friction: Friction, history: list | None = None):
    """The contact/friction iteration of Secs. 4.4-4.5 and 6.2: f <- step(mu sigma |f|).

    ``f0`` (..., nc): the contact magnitudes without friction (T_end = T_base); ``step(f_fr)``
    the magnitudes for friction magnitudes f_fr (``lambda ffr: fT + H @ ffr`` for the affine
    map of :func:`vp_model.contact_least_squares.affine_contact_map`); ``musig`` (..., nc) =
    mu sigma.  Runs ``friction.iterations`` solves, or (``friction.tol``) until the largest
    change of the magnitudes is below tol times the largest magnitude (at most
    ``friction.max_iterations``).
    ``history`` (a list) receives the magnitudes after every solve.

    Returns (f, f_fr, iterations, converged); f_fr is the friction that produced f, ``None``
    when no friction acted (mu = 0 or a single solve).
    """
    tol = friction.tol
    max_it = friction.iterations if tol is None else friction.max_iterations
    mu = friction.mu
    f = f0
    ffr = None
    converged = True
    change = scale = 0.0
    real = not np.iscomplexobj(f0)
    it = 1
    for it in range(1, max_it + 1):
        f_new = f0 if ffr is None else step(ffr)
        if tol is not None:
            change = np.max(np.abs(np.real(f_new - (f if it > 1 else 0.0))))
            scale = max(np.max(np.abs(np.real(f_new))), 1e-300)
        f = f_new
        if history is not None:
            history.append(f)
        if mu == 0:
            break
        if it == max_it:
            if tol is not None:
                converged = bool(change <= tol * scale)
            break
        if tol is not None and change <= tol * scale and it > 1:
            break
        ffr = musig * (np.abs(f) if real else _cabs(f))
    return f, ffr, it, converged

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

__all__ = ["Friction", "sat", "friction_fixed_point"]


@dataclass(frozen=True)
class Friction:
    """Sliding friction and the contact/friction iteration (Secs. 4.5, 6.2)."""

    #: Coefficient of sliding friction mu (-); Table 1's value was lost.
    mu: float = 0.0
    #: Fixed number of contact/friction iterations (Sec. 6.2: 6); used when ``tol`` is None.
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
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise ValueError(f"Friction.mu must be >= 0, got {self.mu!r}")
        if not isinstance(self.iterations, (int, np.integer)) or self.iterations < 1:
            raise ValueError(f"Friction.iterations must be an integer >= 1, got {self.iterations!r}")
        if self.tol is not None and not (self.tol > 0):
            raise ValueError(f"Friction.tol must be > 0, got {self.tol!r}")
        if not (self.d_sat_m_s > 0):
            raise ValueError(f"Friction.d_sat_m_s must be > 0 (m/s), got {self.d_sat_m_s!r}")
        if not (math.isfinite(self.contact_regularization) and self.contact_regularization >= 0):
            raise ValueError(f"Friction.contact_regularization must be >= 0, got {self.contact_regularization!r}")
        if not (self.static_sign_scale_m >= 0):
            raise ValueError(f"Friction.static_sign_scale_m must be >= 0 (m), got {self.static_sign_scale_m!r}")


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

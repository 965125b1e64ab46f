"""Energy bookkeeping of :func:`vp_model.dynamics.simulation.simulate` (Secs. 4.5, 5).

Kinetic + elastic + gravitational energy at the output samples; the dissipated friction work
int sum_c f_fr,c d-dot_c dt (Eqs. (45)-(46)) and the work of the rod tensions
int sum_j T_j d-dot_base,j dt, integrated by the trapezoid rule on the output samples (so their
accuracy follows the output rate, ``dt_out``).  SI units: J, W, s.
"""

from __future__ import annotations

import numpy as np

from ..loads import elastic_energy, gravity_energy

__all__ = ["cumtrapz", "energies"]


def cumtrapz(t, y):
    """Cumulative trapezoid integral of ``y`` over ``t`` (0 at t[0])."""
    out = np.zeros_like(t)
    if t.size > 1:
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def energies(system, model, t_out, x, xd, q, p, g, tfun, tmax, friction):
    """Kinetic, elastic, gravitational energy (J) and the friction and tension works (J) at ``t_out``.

    ``system`` the dynamic system (:class:`~vp_model.dynamics.system.VPDynamics` or the coupled
    one), ``x``, ``xd`` its free states and rates per sample, ``q`` (N, S, 2) and ``p`` (N, S, 3)
    the coordinates and frame positions, ``g`` (3,) m/s^2, ``tfun`` T(t) (N) in Eq. (51) order,
    ``tmax`` the largest |T| per rod, ``friction`` the contact/friction rule.
    """
    fr = model.frames
    N = t_out.size
    kinetic = system.kinetic_energy(x, xd)
    elastic = elastic_energy(fr, q)
    grav = gravity_energy(fr, p, g)
    Pf = np.zeros(N)
    Tk = np.array([tfun(tk) for tk in t_out])
    Pt = np.sum(system.base_sliding_rates(xd) * Tk, -1)
    # friction power: batched over samples sharing the same tensions (one call for steps)
    if friction.mu > 0 and np.any(tmax):
        groups: dict = {}
        for k in range(N):
            groups.setdefault(Tk[k].tobytes(), []).append(k)
        for idx in groups.values():
            idx = np.array(idx)
            Tv = Tk[idx[0]]
            if not np.any(Tv):
                continue
            keep_t, keep_r = system.tension, getattr(system, "rod_tension", None)
            system.tension = lambda t, Tv=Tv: Tv
            if keep_r is not None:  # the coupled contact's rods carry the tensions
                system.rod_tension = system.tension
            try:
                Pf[idx] = system.friction_power(0.0, x[idx], xd[idx])
            finally:
                system.tension = keep_t
                if keep_r is not None:
                    system.rod_tension = keep_r
    return kinetic, elastic, grav, cumtrapz(t_out, Pf), cumtrapz(t_out, Pt)

"""The friction stage of the kernels: the sign rule and the contact/friction fixed point, defined once.

Sec. 6.2 of the paper: the Coulomb friction on a rod at a contact opposes its sliding,
f_fr = mu sgn(d) |f_n| (Eq. (45)), with the normal forces f_n themselves depending on the
friction forces through the rod's equilibrium (Eqs. (32)-(34)); the paper iterates a fixed
number of times.  Regularised sign: sat(d / scale) (linear inside |d| <= scale), the
static rule on sliding displacements d (Eq. (46); scale 0 = sgn(d)) and the dynamic one on
sliding rates d-dot with scale d_sat (m/s).  Generic over float64 / complex128 (the
complex step differentiates through the saturated branch exactly).
"""

from __future__ import annotations

from .jit import njit

__all__ = ["sat_sign", "friction_iterate"]


@njit(inline="always")
def sat_sign(d, scale):
    """sat(d / scale): d / scale for |Re d| <= scale, else sgn(Re d); ``scale == 0``: sgn(Re d) (0 at 0)."""
    zero = d * 0.0
    if scale == 0.0:
        if d.real > 0:
            return zero + 1.0
        if d.real < 0:
            return zero - 1.0
        return zero
    if abs(d.real) <= scale:
        return d / scale
    if d.real > 0:
        return zero + 1.0
    return zero - 1.0


@njit(inline="always")
def friction_iterate(fT, H, musig, n_iter, f, ffr, hist):
    """The fixed-iteration contact/friction rule of Sec. 6.2 (:func:`vp_model.contact.friction_fixed_point`).

    f = f_T + H f_fr with f_fr = musig |f| (musig = mu sat(...) per contact), ``n_iter``
    evaluations of f starting from f_fr = 0 (so ``n_iter == 1`` is the frictionless
    solution).  ``f`` (in: f_T) and ``ffr`` (in: zeros) are updated in place; ``hist``
    (n_iter, nc) receives f after every evaluation when it has rows (else nothing is
    recorded).  Returns the number of evaluations made.
    """
    nc = fT.shape[0]
    rec = hist.shape[0] > 0
    has_fr = False
    n_done = 0
    for it in range(1, n_iter + 1):
        if has_fr:
            for a in range(nc):
                s = fT[a]
                for b in range(nc):
                    s = s + H[a, b] * ffr[b]
                f[a] = s
            if rec:
                for a in range(nc):
                    hist[it - 1, a] = f[a].real
            n_done = it
        if it == n_iter:
            break
        for a in range(nc):
            fa = f[a]
            if fa.real < 0:
                fa = -fa
            elif fa.real == 0:
                fa = fa * 0.0
            ffr[a] = musig[a] * fa
        has_fr = True
    return n_done

"""Coulomb friction at the holes (shared by the shooting paths and the energy method).

At a hole c of rod j the friction force on the rod acts along the rod, phi d3, with

    phi = mu |f_n| tanh(d_c / eps),   d_c = sum_{m > c} (L_m - l_m),

d_c the rod's displacement at disk c toward the base (Eq. (46); positive for a rod being
pulled in), f_n the normal contact force, eps = ``RodsOptions.friction_regularization_m``.
For |d_c| >> eps this is Coulomb sliding friction opposing the sliding, mu |f_n| sgn(d_c)
(the static rule sgn(d-dot) = sgn(d) of a monotone load path from rest): the axial force
drops by phi across the hole (n+ . d3 = n- . d3 - phi), i.e. decreases from the actuator
toward the end disk.  Within |d_c| ~ eps (a hole where the rod barely slides, such as the
passive segment-2 rods) the tanh is a stiff regularised stick: exact Coulomb sticking is
statically indeterminate for inextensible rods (several stuck rods and the core in parallel
share the axial load in any proportion), so a regularisation is needed to pick one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["displacements", "friction_force"]


def displacements(lay, ell):
    """d_c (..., nd, nr) at every disk c = 1..nd (0 where the rod has no hole) from span lengths
    ``ell`` (..., nd, nr) (span k ends at disk k + 1)."""
    nd = lay.n_disks
    k = np.arange(nd)[:, None]
    per = np.where(k < lay.term[None, :], lay.spans_m[:, None] - ell, 0.0)
    suffix = np.flip(np.cumsum(np.flip(per, axis=-2), axis=-2), axis=-2)  # sum over m >= k
    d = np.concatenate([suffix[..., 1:, :], 0.0 * suffix[..., :1, :]], axis=-2)
    return np.where(lay.hole_mask().T, d, 0.0)


def friction_force(prob, ell, fn_abs):
    """phi (B, nd, nr): the axial friction force on the rod at each hole (0 without friction)."""
    d = displacements(prob.lay, ell)
    return np.where(prob.lay.hole_mask().T, prob.mu * fn_abs * np.tanh(d / prob.fric_eps), 0.0)

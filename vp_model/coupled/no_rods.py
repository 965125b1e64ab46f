"""The coupled system of a design without rods (a tendon-driven robot): the core alone.

:class:`vp_model.coupled.system.CoupledSystem` with R = 0 has only the core's unknowns q; its
residual is the VP's with the core's own stiffness, -L E_c J_c q + Q(gravity, tendons, tip load)
(Eq. (4); :mod:`vp_model.tendons`; with ``torsion`` the twist rows -L G_c J_c tau too: a tendon
robot bent out of plane twists), and the record carries empty rod arrays.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..kinematics import chain_kinematics, chain_kinematics_planar, generalised_forces

__all__ = ["core_only_residual"]


def core_only_residual(sysm, X, q, gravity, record: bool, lanes, ext):
    """R(X) (B, n) of a system without rods (and with ``record`` the record of
    :meth:`~vp_model.coupled.system.CoupledSystem.residual`, its rod arrays empty)."""
    fr = sysm.frames
    if lanes is not None:
        cl, cmap, _, _ = lanes
        q = q[cl]
    kin = chain_kinematics_planar(q, fr.lengths_m) if sysm.planar else chain_kinematics(q, fr.lengths_m)
    if lanes is not None:
        kin = dataclasses.replace(kin, **{f.name: getattr(kin, f.name)[cmap] for f in dataclasses.fields(kin)})
        q = q[cmap]
    B = q.shape[0]
    dtype = np.result_type(X, float)
    Fc = np.zeros((B, sysm.S, 3), dtype=dtype) + sysm.mass[None, :, None] * np.asarray(gravity)[None, None, :]
    Mc = np.zeros((B, sysm.S, 3), dtype=dtype)
    if ext is not None:
        ext.wrenches(fr, kin, Fc, Mc)
    Qc = -sysm.core_stiff_q[None] * q + generalised_forces(kin, Fc, Mc)
    res = np.ascontiguousarray(Qc[..., : sysm.nq].reshape(B, sysm.n))
    if not record:
        return res
    z = np.zeros((B, 0, 0, 3), dtype=dtype)
    R_d = kin.R[:, fr.disk_frames[:0]]
    empty = np.zeros((B, 0, 0))
    extra = {"kin": kin, "chain": None, "p_hole": z, "p_rod": z, "t_rod": z, "F_on_rod": z, "couple": z, "mu": z}
    extra.update(dz=R_d[..., :, 2], dx=R_d[..., :, 0], dy=R_d[..., :, 1], q=q, beta=empty, gamma=empty, ell=empty)
    extra["nu"] = np.zeros((B, 0, 0, 2))
    return res, extra

"""The result of a coupled static solve: contact forces, rods, tendons, checks (:mod:`vp_model.coupled.statics`)."""

from __future__ import annotations

import numpy as np

from .. import backend
from ..model import cached_model
from ..results import ConvergenceError, StaticResult
from ..statics import checks, twist
from ..tendons import has_external, tendon_details
from .system import CoupledSystem

__all__ = ["assemble_result", "planar_record", "sliding_displacements"]


#: read the planar result off x (:func:`planar_record`); False: the recorded residual (the
#: previous path, :func:`vp_model.coupled.statics.fast_planar`)
FAST_RECORD = {"on": True}


class _PlanarKin:
    """The core frames' positions ``p`` (1, S, 3) (m) and orientations ``R`` (1, S, 3, 3) of a
    planar chain (rotations about y by the cumulative angle)."""

    def __init__(self, x, z, th):
        S = x.size
        self.p = np.zeros((1, S, 3))
        self.p[0, :, 0] = x
        self.p[0, :, 2] = z
        c, s_ = np.cos(th), np.sin(th)
        R = np.zeros((1, S, 3, 3))
        R[0, :, 0, 0] = c
        R[0, :, 0, 2] = s_
        R[0, :, 1, 1] = 1.0
        R[0, :, 2, 0] = -s_
        R[0, :, 2, 2] = c
        self.R = R


def planar_record(sysm: CoupledSystem, x):
    """What :func:`assemble_result` reads of :meth:`CoupledSystem.residual`'s ``record`` (kin,
    q, beta, gamma, ell, mu, nu, F_on_rod, dz, t_rod), without the residual: the core chain by the
    compiled stage :func:`vp_model.kernels.coupled_stages.core_chain` (the twin of
    :func:`vp_model.kinematics.chain_kinematics_planar`), the rest read off x.  None where it
    does not apply (spatial, numpy backend, no rods)."""
    if not (FAST_RECORD["on"] and sysm.planar and sysm.backend == "numba" and sysm.R > 0):
        return None
    from ..kernels.coupled_fast import core_frames

    X = np.asarray(x, dtype=float)[None, :]
    q, beta, gamma, ell, mu, nu = sysm.unpack(X)
    kin = _PlanarKin(*core_frames(X[0, : sysm.S], sysm.frames.lengths_m))
    dz = kin.R[:, sysm.frames.disk_frames[: sysm.e_max]][..., :, 2]
    h = ell[..., sysm.arc_span] / sysm.m
    th = np.cumsum(beta * h, -1)[..., sysm.a_end]  # the rods' angles at the stations
    t_rod = np.stack([np.sin(th), np.zeros_like(th), np.cos(th)], -1)
    return {
        "kin": kin, "q": q, "beta": beta, "gamma": gamma, "ell": ell, "mu": mu, "nu": nu, "F_on_rod": mu, "dz": dz,
        "t_rod": t_rod,
    }  # fmt: skip


def sliding_displacements(sysm: CoupledSystem, ell: np.ndarray) -> np.ndarray:
    """d (R, e): rod displacement toward the base at every disk passed (Eq. (46)), from the
    span lengths ``ell`` (R, e) (0 where the rod has no hole)."""
    L = sysm.spacings[: sysm.e_max]
    present = sysm.len_idx >= 0
    per = np.where(present, L[None, :] - ell, 0.0)
    suffix = np.flip(np.cumsum(np.flip(per, -1), -1), -1)  # sum over spans m >= k
    d = np.zeros_like(per)
    d[:, :-1] = suffix[:, 1:]  # spans beyond disk k (k 1-based)
    holes = np.arange(1, sysm.e_max + 1)[None, :] < sysm.end_disk[:, None]
    return np.where(holes, d, 0.0)


def assemble_result(
    design, load, opts, sysm: CoupledSystem, x, tensions, g, phi, ok, total, res, msg, steps, fric_info, wall, planar
) -> StaticResult:
    """The :class:`~vp_model.results.StaticResult` of a coupled solve at its final unknowns ``x``."""
    fr = sysm.frames
    external = has_external(load)
    rec = None if external else planar_record(sysm, x)
    if rec is None:
        _, rec = sysm.residual(x[None, :], tensions, g, phi, record=True)
    kin = rec["kin"]
    q = np.real(rec["q"][0])  # (S, 2), with the twist (S, 3)
    disk_p = np.real(kin.p[0, fr.disk_frames])
    F_on_rod = np.real(rec["F_on_rod"][0])  # (R, e, 3)
    mu = np.real(rec["mu"][0])
    nu = np.real(rec["nu"][0])
    ell = np.real(rec["ell"][0])
    contact = {}
    rods = {}
    d = sliding_displacements(sysm, ell)
    for j, names in enumerate(sysm.names):
        e = int(sysm.end_disk[j])
        c = float(sysm.count[j])
        A = e * sysm.m
        curv = np.stack([np.real(rec["beta"][0, j, :A]), np.real(rec["gamma"][0, j, :A])], -1)
        nominal = float(np.sum(sysm.spacings[:e]))
        for _i, name in zip(sysm.groups[j], names):
            contact[name] = F_on_rod[j, :e] / c  # planar: forces in the x-z plane, alike per rod
            rods[name] = {
                "end_disk": e,
                "tension_n": float(tensions[j] / c),
                "curvatures_per_m": curv.tolist(),
                "span_lengths_m": ell[j, :e].tolist(),
                "pull_in_m": nominal - float(np.sum(ell[j, :e])),
                "sliding_displacement_m": d[j, : e - 1].tolist(),
                "point_multipliers_n": (mu[j, :e] / c).tolist(),
                "couple_multipliers_n_m": (nu[j, :e] / c).tolist(),
                "end_tension_n": float(np.dot(mu[j, e - 1], np.real(rec["dz"][0, e - 1])) / c),
                "friction_n": ((phi[j, :e] / c).tolist() if phi is not None else [0.0] * e),
                "merged_with": [n for n in names if n != name],
            }
    contact = {r.name: contact[r.name] for r in design.rods}
    rods = {r.name: rods[r.name] for r in design.rods}
    details = {
        "planar": bool(planar),
        "contact": "coupled",
        "holes": opts.holes,
        "rod_subsegments": sysm.m,
        "residual_unit": "1/m (equivalent curvature: curvature rows / min L E_c J_c, length rows x L0^2, "
        "positions / L0^2, slopes / L0)",
        "unknowns": {"core": sysm.n_core, "rods": sysm.n_primal - sysm.n_core, "multipliers": sysm.n - sysm.n_primal},
        "rods": rods,
        "friction": fric_info,
        "steps": steps,
        "load_case": load.label(),
        "tensions_n": dict(load.tensions_n),
        "gravity_m_s2": load.gravity_m_s2,
    }
    bad, warns = checks.answer_checks(
        fr, q[:, :2], newton_ok=ok, residual=res, tol=opts.tol, gravity=g, subsegments=sysm.frames.subsegments
    )
    if bad is not None:
        ok, msg = False, f"VP coupled static solve left the model: {bad}"
        if opts.raise_on_failure:
            raise ConvergenceError(msg, total, res)
    warns += checks.regularization_warnings(opts.friction, "coupled") if np.any(tensions) else []
    warns += checks.pushing_rods(design, load.tensions, {n: r["friction_n"] for n, r in rods.items()}, details)
    if external or design.tendons:
        model = cached_model(design, opts.subsegments, opts.lumping)
        details["tendons"] = tendon_details(model, load, q, planar, opts.tendon_mu)
    details.update(twist.twist_details(q, fr.lengths_m, np.real(kin.R[0, -1]), sysm.torsion))
    details.update(fr.describe())
    # (as sysm.kernel() is not None, planar or spatial, without building the kernel: the statics do not need it)
    compiled = sysm.backend != "numpy" and sysm.R > 0 and not external
    why_numpy = (
        ""
        if compiled or sysm.backend == "numpy"
        else (
            "tendon or tip loads: numpy path (the compiled coupled residual has no tendon terms)"
            if external
            else (twist.NUMPY_NOTE + "; " if sysm.torsion else "")
            + "the compiled coupled residual covers planar systems only"
        )
    )
    if external and why_numpy:
        details["backend_note"] = why_numpy
    return StaticResult(
        model="vp",
        converged=bool(ok),
        disk_positions_m=disk_p,
        dofs=int(sysm.n),
        wall_time_s=wall,
        iterations=int(total),
        residual=float(res),
        message=msg,
        curvatures_per_m=q[:, :2].copy(),
        contact_forces_n=contact,
        details=details,
        backend=backend.record(opts.backend, "numba" if compiled else "numpy", why_numpy),
        warnings=tuple(warns),
    )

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
    maps = sysm.__dict__.get("_slide_maps")
    if maps is None:  # once per system: the nominal spacings, the spans and holes present
        L = sysm.spacings[: sysm.e_max]
        present = sysm.len_idx >= 0
        holes = np.arange(1, sysm.e_max + 1)[None, :] < sysm.end_disk[:, None]
        sysm._slide_maps = maps = (L, present, holes)
    L, present, holes = maps
    per = np.where(present, L[None, :] - ell, 0.0)
    suffix = per[:, ::-1].cumsum(-1)[:, ::-1]  # sum over spans m >= k
    d = np.zeros_like(per)
    d[:, :-1] = suffix[:, 1:]  # spans beyond disk k (k 1-based)
    return np.where(holes, d, 0.0)


def _pieces_record(sysm: CoupledSystem, x, tensions, g, phi, external):
    """(q, disk positions, mu, nu, ell, beta, gamma, dz, tip rotation) of the recorded residual
    (the previous path; :func:`planar_record` where it applies)."""
    rec = None if external else planar_record(sysm, x)
    if rec is None:
        _, rec = sysm.residual(x[None, :], tensions, g, phi, record=True)
    kin = rec["kin"]
    return (
        np.real(rec["q"][0]), np.real(kin.p[0, sysm.frames.disk_frames]), np.real(rec["mu"][0]),
        np.real(rec["nu"][0]), np.real(rec["ell"][0]), np.real(rec["beta"][0]), np.real(rec["gamma"][0]),
        np.real(rec["dz"][0]), np.real(kin.R[0, -1]),
    )  # fmt: skip


_CORE_FRAMES: list = []


def _core_frames():
    """:func:`vp_model.kernels.coupled_fast.core_frames`, imported once (the kernels' module
    imports numba: not at this module's import)."""
    if not _CORE_FRAMES:
        from ..kernels.coupled_fast import core_frames

        _CORE_FRAMES.append(core_frames)
    return _CORE_FRAMES[0]


def _pieces_fast(sysm: CoupledSystem, x, tensions, g):
    """:func:`_pieces_record` read off x with the core frames alone (planar:
    :func:`vp_model.kernels.coupled_fast.core_frames`, as :func:`planar_record`; spatial: the
    kernel's recorded lane, :meth:`~vp_model.kernels.coupled_spatial.SpatialCoupledKernel.core_frames`),
    or None where it does not apply (numpy backend, no rods, tendons or tip loads)."""
    if not (FAST_RECORD["on"] and sysm.backend == "numba" and sysm.R > 0):
        return None
    X = np.asarray(x, dtype=float)[None, :]
    q, beta, gamma, ell, mu, nu = (a[0] for a in sysm.unpack(X))
    fr = sysm.frames
    df = fr.disk_frames
    if sysm.planar:
        xs, zs, th = _core_frames()(X[0, : sysm.S], fr.lengths_m)
        disk_p = np.zeros((df.size, 3))
        disk_p[:, 0] = xs[df]
        disk_p[:, 2] = zs[df]
        te = th[df[: sysm.e_max]]
        dz = np.zeros((te.size, 3))
        dz[:, 0] = np.sin(te)
        dz[:, 2] = np.cos(te)
        c, s_ = np.cos(th[-1]), np.sin(th[-1])
        R_tip = np.array([[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]])
    else:
        k = sysm.kernel()
        if not hasattr(k, "core_frames"):
            return None
        kp, kR = k.core_frames(X[0], tensions, g)
        disk_p = kp[df]
        dz = kR[df[: sysm.e_max]][..., :, 2]
        R_tip = kR[-1]
    return q, disk_p, mu, nu, ell, beta, gamma, dz, R_tip


def _rod_groups(sysm: CoupledSystem) -> tuple:
    """Per backbone j (once per system): (j, end disk, count, arcs, nominal length (m), names)."""
    g = sysm.__dict__.get("_result_groups")
    if g is None:
        g = tuple(
            (j, int(sysm.end_disk[j]), float(sysm.count[j]), int(sysm.end_disk[j]) * sysm.m,
             float(np.sum(sysm.spacings[: int(sysm.end_disk[j])])), names)
            for j, names in enumerate(sysm.names)
        )  # fmt: skip
        sysm._result_groups = g
    return g


def _rod_counts(sysm: CoupledSystem) -> np.ndarray:
    """(R,) the rods merged into each backbone, as floats (once per system)."""
    c = sysm.__dict__.get("_result_counts")
    if c is None:
        c = sysm._result_counts = np.array([float(v) for v in sysm.count], dtype=float).reshape(sysm.R)
    return c


def assemble_result(
    design, load, opts, sysm: CoupledSystem, x, tensions, g, phi, ok, total, res, msg, steps, fric_info, wall, planar
) -> StaticResult:
    """The :class:`~vp_model.results.StaticResult` of a coupled solve at its final unknowns ``x``."""
    fr = sysm.frames
    external = has_external(load)
    pieces = None if external else _pieces_fast(sysm, x, tensions, g)
    if pieces is None:
        pieces = _pieces_record(sysm, x, tensions, g, phi, external)
    q, disk_p, F_on_rod, nu, ell, beta, gamma, dz, R_tip = pieces  # F_on_rod: the multipliers mu
    mu = F_on_rod
    contact = {}
    rods = {}
    d = sliding_displacements(sysm, ell)
    # every rod's numbers as lists at once (a few numpy calls, not a few per rod), sliced per rod
    counts = _rod_counts(sysm)
    curv_l = np.stack([beta, gamma], -1).tolist()  # (R, A, 2)
    ell_l, d_l = ell.tolist(), d.tolist()
    point_l = (mu / counts[:, None, None]).tolist()
    couple_l = (nu / counts[:, None, None]).tolist()
    fric_l = (phi / counts[:, None]).tolist() if phi is not None else None
    tension_l = (np.asarray(tensions, dtype=float) / counts).tolist()
    for j, e, c, A, nominal, names in _rod_groups(sysm):
        curv = curv_l[j][:A]
        spans = ell_l[j][:e]
        pull_in = nominal - float(ell[j, :e].sum())
        slide = d_l[j][: e - 1]
        point = point_l[j][:e]
        couple = couple_l[j][:e]
        end_t = float(np.dot(mu[j, e - 1], dz[e - 1]) / c)
        fric = fric_l[j][:e] if fric_l is not None else None
        for name in names:
            contact[name] = F_on_rod[j, :e] / c  # planar: forces in the x-z plane, alike per rod
            rods[name] = {
                "end_disk": e,
                "tension_n": tension_l[j],
                "curvatures_per_m": [list(v) for v in curv],
                "span_lengths_m": list(spans),
                "pull_in_m": pull_in,
                "sliding_displacement_m": list(slide),
                "point_multipliers_n": [list(v) for v in point],
                "couple_multipliers_n_m": [list(v) for v in couple],
                "end_tension_n": end_t,
                "friction_n": (list(fric) if fric is not None else [0.0] * e),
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
    details.update(twist.twist_details(q, fr.lengths_m, R_tip, sysm.torsion))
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

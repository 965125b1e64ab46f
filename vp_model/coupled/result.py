"""The result of a coupled static solve: contact forces, rods, tendons, checks (:mod:`vp_model.coupled.statics`)."""

from __future__ import annotations

import functools
import math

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
#: the lean result assembly (:func:`assemble_result`); False: the previous code
#: (:func:`vp_model.coupled.result_reference.assemble_result_reference`)
LEAN = {"on": True}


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


def _planar_disks(xs, zs, th, df, e_max: int):
    """(disk centres (D, 3) m, the first ``e_max`` disks' axes (e_max, 3)) of a planar core from
    its frames' x, z (m) and angles th (rad); ``df`` the disks' frames."""
    disk_p = np.zeros((df.size, 3))
    disk_p[:, 0] = xs[df]
    disk_p[:, 2] = zs[df]
    te = th[df[:e_max]]
    dz = np.zeros((te.size, 3))
    dz[:, 0] = np.sin(te)
    dz[:, 2] = np.cos(te)
    return disk_p, dz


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
        disk_p, dz = _planar_disks(xs, zs, th, df, sysm.e_max)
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


def _unpack_lean(sysm: CoupledSystem, x):
    """:meth:`CoupledSystem.unpack` of one real x (lane 0 without the lane axis): q (S, 2|3),
    beta, gamma (R, A), ell (R, e), mu (R, e, 3), nu (R, e, 2), in one gather (the same entries:
    views of it, the missing ones the appended zero)."""
    lay = sysm.__dict__.get("_lean_unpack")
    if lay is None:  # once per system: every index in one array, the pieces' shapes
        parts = (sysm.curv_idx[..., 0], sysm.curv_idx[..., 1], sysm.len_idx, sysm.pt_idx, sysm.tan_idx)
        idx = np.concatenate([np.where(p < 0, sysm.n, p).ravel() for p in parts])
        ends = np.cumsum([p.size for p in parts]).tolist()
        cuts = [(a, b, p.shape) for a, b, p in zip([0] + ends[:-1], ends, parts)]
        sysm._lean_unpack = lay = (idx, cuts, sysm.core_idx, 3 if sysm.torsion else 2)
    idx, cuts, core_idx, nqo = lay
    xe = np.empty(sysm.n + 1)
    xe[:-1] = x
    xe[-1] = 0.0
    flat = xe[idx]
    beta, gamma, ell, mu, nu = (flat[a:b].reshape(sh) for a, b, sh in cuts)
    q = np.zeros((sysm.S, nqo))
    q[:, : sysm.nq] = xe[core_idx]
    return q, beta, gamma, ell, mu, nu


def _pieces_lean(sysm: CoupledSystem, x, tensions, g):
    """:func:`_pieces_fast` (the same values) with the planar tip's swing twist (rad) in place of
    its rotation (the only use of it: :func:`vp_model.statics.twist.swing_twist_angle` of a
    rotation about y is 0, nan for a nan angle; spatial: the swing of the kernel's tip frame) and a
    single gather for the unknowns; None where :func:`_pieces_fast` is None."""
    if not (FAST_RECORD["on"] and sysm.backend == "numba" and sysm.R > 0):
        return None
    x = np.asarray(x, dtype=float)
    df = sysm.frames.disk_frames
    if not sysm.planar:
        k = sysm.kernel()
        if not hasattr(k, "core_frames"):
            return None
        kp, kR = k.core_frames(x, tensions, g)
        q, beta, gamma, ell, mu, nu = _unpack_lean(sysm, x)
        dz = kR[df[: sysm.e_max]][..., :, 2]
        return q, kp[df], mu, nu, ell, beta, gamma, dz, twist.swing_twist_angle(np.real(kR[-1]))
    q, beta, gamma, ell, mu, nu = _unpack_lean(sysm, x)
    xs, zs, th = _core_frames()(x[: sysm.S], sysm.frames.lengths_m)
    disk_p, dz = _planar_disks(xs, zs, th, df, sysm.e_max)
    c = float(np.cos(th[-1]))
    cc = 1.0 + c + 1.0 + c  # swing_twist_angle's 1 + tr R of [[c, 0, s], [0, 1, 0], [-s, 0, c]]; its s is 0
    swing = 0.0 if cc <= 0.0 else float(2.0 * math.atan2(0.0, cc))
    return q, disk_p, mu, nu, ell, beta, gamma, dz, swing


def assemble_result(
    design, load, opts, sysm: CoupledSystem, x, tensions, g, phi, ok, total, res, msg, steps, fric_info, wall, planar,
    external=None,
) -> StaticResult:  # fmt: skip
    """The :class:`~vp_model.results.StaticResult` of a coupled solve at its final unknowns ``x``
    (``external``: :func:`~vp_model.tendons.has_external` of the load if known).  The same result
    as :func:`~vp_model.coupled.result_reference.assemble_result_reference` (the previous code, which
    :func:`~vp_model.coupled.statics.solve_static_coupled` calls with ``LEAN["on"] = False``) with
    fewer small numpy calls: the unknowns in one gather, the rods' lists built once, the
    per-frames parts of the checks and ``details`` memoised."""
    fr = sysm.frames
    if external is None:
        external = has_external(load)
    pieces = None if external else _pieces_lean(sysm, x, tensions, g)
    if pieces is None:
        p = _pieces_record(sysm, x, tensions, g, phi, external)
        pieces = p[:8] + (twist.swing_twist_angle(np.real(p[8])),)
    q, disk_p, mu, nu, ell, beta, gamma, dz, swing = pieces  # mu: the multipliers, the forces on the rods
    d = sliding_displacements(sysm, ell)
    counts = _rod_counts(sysm)
    c3 = counts[:, None, None]
    P = mu / c3
    point_l, couple_l = P.tolist(), (nu / c3).tolist()
    beta_l, gamma_l, ell_l, d_l = beta.tolist(), gamma.tolist(), ell.tolist(), d.tolist()
    fric_l = (phi / counts[:, None]).tolist() if phi is not None else None
    tension_l = (np.asarray(tensions, dtype=float) / counts).tolist()
    contact, rods = {}, {}
    for j, e, c, A, nominal, names in _rod_groups(sysm):
        pull_in = nominal - float(ell[j, :e].sum())
        end_t = float(np.dot(mu[j, e - 1], dz[e - 1]) / c)
        curv = [[b, g_] for b, g_ in zip(beta_l[j][:A], gamma_l[j][:A])]
        spans, slide = ell_l[j][:e], d_l[j][: e - 1]
        point, couple = point_l[j][:e], couple_l[j][:e]
        fric = fric_l[j][:e] if fric_l is not None else [0.0] * e
        first = True
        for name in names:
            contact[name] = P[j, :e].copy()  # = mu / c, alike per merged rod (each its own array)
            if not first:  # a merged rod: its own lists
                curv = [list(v) for v in curv]
                spans, slide, fric = list(spans), list(slide), list(fric)
                point, couple = [list(v) for v in point], [list(v) for v in couple]
            first = False
            rods[name] = {
                "end_disk": e,
                "tension_n": tension_l[j],
                "curvatures_per_m": curv,
                "span_lengths_m": spans,
                "pull_in_m": pull_in,
                "sliding_displacement_m": slide,
                "point_multipliers_n": point,
                "couple_multipliers_n_m": couple,
                "end_tension_n": end_t,
                "friction_n": fric,
                "merged_with": [n for n in names if n != name],
            }
    order = _rod_order(design)
    contact = {n: contact[n] for n in order}
    rods = {n: rods[n] for n in order}
    u = _unknowns(sysm)
    details = {
        "planar": bool(planar),
        "contact": "coupled",
        "holes": opts.holes,
        "rod_subsegments": sysm.m,
        "residual_unit": _RESIDUAL_UNIT,
        "unknowns": {"core": u[0], "rods": u[1], "multipliers": u[2]},
        "rods": rods,
        "friction": fric_info,
        "steps": steps,
        "load_case": load.label(),
        "tensions_n": dict(load.tensions_n),
        "gravity_m_s2": load.gravity_m_s2,
    }
    bad, warns = checks.answer_checks_lean(fr, q, newton_ok=ok, residual=res, tol=opts.tol, gravity=g)
    if bad is not None:
        ok, msg = False, f"VP coupled static solve left the model: {bad}"
        if opts.raise_on_failure:
            raise ConvergenceError(msg, total, res)
    if np.asarray(tensions).any():
        warns += checks.regularization_warnings(opts.friction, "coupled")
    if (np.asarray(load.tensions) < 0).any():  # pushing_rods warns of pushing rods only
        warns += checks.pushing_rods(design, load.tensions, {n: r["friction_n"] for n, r in rods.items()}, details)
    if external or design.tendons:
        model = cached_model(design, opts.subsegments, opts.lumping)
        details["tendons"] = tendon_details(model, load, q, planar, opts.tendon_mu)
    details.update(twist.twist_entries(q, fr.lengths_m, swing, sysm.torsion))
    details.update(_describe(fr))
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


_RESIDUAL_UNIT = (
    "1/m (equivalent curvature: curvature rows / min L E_c J_c, length rows x L0^2, positions / L0^2, slopes / L0)"
)


def _rod_order(design) -> tuple:
    """The design's rod names in order (memoised on the design's identity, kept alive)."""
    hit = _ORDER.get(id(design))
    if hit is not None and hit[0] is design:
        return hit[1]
    if len(_ORDER) > 64:
        _ORDER.clear()
    out = tuple(r.name for r in design.rods)
    _ORDER[id(design)] = (design, out)
    return out


_ORDER: dict = {}


def _unknowns(sysm: CoupledSystem) -> tuple:
    """(core, rods, multipliers) unknown counts of a system (once per system)."""
    u = sysm.__dict__.get("_lean_unknowns")
    if u is None:
        u = sysm._lean_unknowns = (sysm.n_core, sysm.n_primal - sysm.n_core, sysm.n - sysm.n_primal)
    return u


@functools.lru_cache(maxsize=64)
def _describe_lists(fr) -> dict:
    """``fr.describe()`` once per frames (identity-hashed); :func:`_describe` copies it."""
    return fr.describe()


def _describe(fr) -> dict:
    """``fr.describe()``: a new dict with new lists each call (the memoised one copied)."""
    out = dict(_describe_lists(fr))
    out["lumping"] = dict(out["lumping"])
    for k in ("disk_masses_kg", "disk_inertia_kg_m2", "frame_masses_kg"):
        out[k] = list(out[k])
    return out


def clear_caches() -> None:
    """Empty this module's memos (the tests' fresh computation)."""
    _ORDER.clear()
    _describe_lists.cache_clear()

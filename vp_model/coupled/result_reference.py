"""The previous :func:`vp_model.coupled.result.assemble_result` (kept verbatim: the tests hold the
lean assembly to it and ``python -m validation.bench coupled`` can time both; selected by
``vp_model.coupled.result.LEAN["on"] = False``)."""

from __future__ import annotations

import numpy as np

from .. import backend
from ..model import cached_model
from ..results import ConvergenceError, StaticResult
from ..statics import checks, twist
from ..tendons import has_external, tendon_details
from .result import _pieces_fast, _pieces_record, _rod_counts, _rod_groups, sliding_displacements
from .system import CoupledSystem

__all__ = ["assemble_result_reference"]


def assemble_result_reference(
    design, load, opts, sysm: CoupledSystem, x, tensions, g, phi, ok, total, res, msg, steps, fric_info, wall, planar
) -> StaticResult:
    """The :class:`~vp_model.results.StaticResult` of a coupled solve at its final unknowns ``x``
    (the previous code)."""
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
        backend=backend.record_reference(opts.backend, "numba" if compiled else "numpy", why_numpy),
        warnings=tuple(warns),
    )

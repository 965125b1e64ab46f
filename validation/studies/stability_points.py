"""The grid points of the stability maps: what one point of each map computes.

Each function takes the point's parameters (a dict, the cache key's ``params``) and the
design, and returns a JSON-serialisable dict; a failure the map looks for is data (a row
with ``converged = False`` and the solver's message), not an exception.  The maps, their
grids and verdicts are in :mod:`validation.studies.stability`, which sends these functions
(as :func:`functools.partial` of module-level functions, so a worker process can run them)
through :meth:`validation.studies.Context.grid`.  A point's cache key is the study name, its
parameters and the code fingerprint (:func:`validation.execution.cache.point_key`), not
where these functions live.
"""

from __future__ import annotations

import math

import numpy as np

from validation.cases import STATIC_CASES
from validation.registry import get_model


def tip_mm(res) -> list[float]:
    """The last disk's centre (mm): the tip every map compares."""
    return (np.asarray(res.disk_positions_m)[-1] * 1e3).tolist()


# --- straight starts --------------------------------------------------------------------------


def straight_point(p: dict, design) -> dict:
    from vp_model import cached_model
    from vp_model import solve_static as vp_solve_static
    from vp_model.contact import Friction

    from validation.cases import PAPER_MU_ESTIMATE

    case = STATIC_CASES[p["case"]]
    S = cached_model(design, 1).frames.n_frames
    q0 = np.zeros((S, 2))
    q0[:, 0] = p["beta0"]
    planar = None if p["planar"] == "auto" else False
    try:
        # a VP-specific start (q0) beside the options: the VP's own entry point, not the registry
        r = vp_solve_static(
            design,
            case.load,
            q0=q0,
            planar=planar,
            continuation=False,
            contact="paper",
            friction=Friction(mu=PAPER_MU_ESTIMATE),
        )
    except Exception as exc:  # a crash at k = 0 is the finding this map looks for
        return {"converged": False, "message": f"{type(exc).__name__}: {exc}", "iterations": -1}
    return {
        "converged": r.converged,
        "iterations": r.iterations,
        "residual": r.residual,
        "message": r.message,
        "tip_mm": tip_mm(r),
        "finite": bool(np.all(np.isfinite(r.disk_positions_m))),
    }


# --- tension sweep ----------------------------------------------------------------------------


def tension_point(p: dict, design) -> dict:
    from vp_model.contact import Friction
    from vp_model.loadcase import LoadCase

    from validation.cases import PAPER_MU_ESTIMATE

    r = get_model("vp").solve_static(
        design, LoadCase({p["rod"]: p["tension_n"]}), contact="paper", friction=Friction(mu=PAPER_MU_ESTIMATE)
    )
    beta = np.asarray(r.curvatures_per_m)[:, 0]
    rh = max(s.hole_radius_m for s in design.segments)
    c = r.details["contact_forces"].get(p["rod"], {})
    f = np.asarray(c.get("contact_forces_n", []), float)
    return {
        "converged": r.converged,
        "iterations": r.iterations,
        "residual": r.residual,
        "message": r.message,
        "steps": len(r.details.get("steps", [])),
        "tip_mm": tip_mm(r),
        "max_k_rh": float(np.max(np.abs(beta)) * rh),
        "max_contact_n": float(np.max(np.abs(f))) if f.size else 0.0,
        "T_end_n": c.get("T_end_n"),
        "finite": bool(np.all(np.isfinite(r.disk_positions_m))),
    }


# --- contact regularization and conditioning --------------------------------------------------


def contact_matrix_condition(design, q: np.ndarray, rod: str, subsegments: int = 1) -> float:
    """cond(A) of the planar contact least squares of Eqs. (32)-(34), (59) at coordinates q.

    A[:, c] = [f_hat_c . x, f_hat_c . z, (p_rod,c x f_hat_c) . y] with f_hat_c = R_c x0
    (planar) and p_rod,c = p_c + R_c r - r (Eq. (37)).
    """
    from vp_model import cached_model

    model = cached_model(design, subsegments)
    fr = model.frames
    kin = model.kinematics(np.asarray(q, float))
    j = list(design.rod_names).index(rod)
    r = np.array([fr.holes_m[j, 0], fr.holes_m[j, 1], 0.0])
    cols = []
    for c in fr.contact_frames(j):
        R = kin.R[c]
        fh = R[:, 0]
        pr = kin.p[c] + R @ r - r
        m = np.cross(pr, fh)
        cols.append([fh[0], fh[2], m[1]])
    A = np.array(cols).T
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


def regularization_point(p: dict, design) -> dict:
    from vp_model.contact import Friction
    from vp_model.loadcase import LoadCase

    from validation.cases import PAPER_MU_ESTIMATE

    load = LoadCase({"1-1": p["tension_n"]}, gravity_m_s2=p["gravity"])
    r = get_model("vp").solve_static(
        design, load, contact="paper", friction=Friction(mu=PAPER_MU_ESTIMATE, contact_regularization=p["reg"])
    )
    q = np.asarray(r.curvatures_per_m)
    c = r.details["contact_forces"].get("1-1", {})
    f = np.asarray(c.get("contact_forces_n", []), float)
    return {
        "converged": r.converged,
        "iterations": r.iterations,
        "message": r.message,
        "tip_mm": tip_mm(r),
        "cond_A": contact_matrix_condition(design, q, "1-1"),
        "max_contact_n": float(np.max(np.abs(f))) if f.size else 0.0,
        "equilibrium_residual": c.get("equilibrium_residual"),
    }


# --- solid: P1 vs P2 locking ------------------------------------------------------------------


def solid_point(p: dict, design) -> dict:
    from meshes.params import MeshParams

    from .convergence import bending_x

    mesh = MeshParams(order=p["order"], element_length_m=p["h"], circumferential=p["circ"])
    m = get_model("solid").solve_modes(design, None, 4, mesh=mesh)
    return {"f1_hz": bending_x(m, 1)[0], "dofs": m.dofs, "wall_time_s": m.wall_time_s}


# --- dynamics: explicit vs implicit integrators -----------------------------------------------


def integrator_point(p: dict, design) -> dict:
    from vp_model.contact import Friction

    case = STATIC_CASES["rod11-10N"]
    rec = get_model("vp").simulate(
        design,
        case.load,
        p["t_end"],
        start="equilibrium",
        method=p["method"],
        contact="paper",
        friction=Friction(mu=p["mu"], d_sat_m_s=p["d_sat"]),
        rtol=1e-5,
    )
    return {
        "success": rec.success,
        "nfev": rec.nfev,
        "wall_time_s": rec.wall_time_s,
        "steps": rec.steps,
        "tip_x_end_mm": float(rec.disk_positions_m[-1, -1, 0] * 1e3),
    }


# --- the coupled contact ----------------------------------------------------------------------


def coupled_point(p: dict, design) -> dict:
    from vp_model.contact import Friction
    from vp_model.loadcase import LoadCase

    r = get_model("vp").solve_static(
        design,
        LoadCase({p["rod"]: p["tension_n"]}, gravity_m_s2=p["gravity"]),
        contact="coupled",
        holes=p["holes"],
        friction=Friction(mu=p["mu"]),
    )
    return {
        "converged": r.converged,
        "iterations": r.iterations,
        "residual": r.residual,
        "message": r.message,
        "tip_mm": tip_mm(r),
        "wall_time_s": r.wall_time_s,
    }

"""The sweep's grid point functions: every model and variant of one design, as records.

:func:`design_point` runs the references and the VP variants of one design:

==============  =======================================  ==========================================
output          VP variants                              reference
==============  =======================================  ==========================================
tip sag         VP statics, gravity only, n = 1, 2, 4    rods under gravity (exact, nonlinear); the
                                                         beam FE (sliding rods) beside it
f1              VP modes, n = 1, 2                       beam FE modes
actuated tip    VP paper contact n = 1 (reg 1e-3, the    exact multi-backbone rods (``rods``, free
                suite's former default); VP coupled      holes, frictionless), g = 9.81
                contact, free holes, n = 1, 2, 4
==============  =======================================  ==========================================

:func:`tributary_point` is a second VP grid with the wire's mass lumped by tributary length
(``Lumping.named("tributary")``, the VP's default: gravity statics, f1 and the coupled contact;
the main grid runs the paper's lumping, ``Lumping.paper()``, by name), and
:func:`solid_point` the solid model on a small subset (gravity sag and f1, heavy, serial),
which checks the beam reference itself.

Failures are data: a model that raises, or returns ``converged = False``, is recorded with its
message and its error columns stay empty; nothing is dropped.  Per-solve wall times are kept so
that the speed ratio (reference time / VP time) can be charted; with ``workers > 1`` two points
run at once on a shared machine, so the times carry that noise (the cost table says so).
"""

from __future__ import annotations

import time

import numpy as np

from .protocol import ACTUATED_CASES, REFINE_GAIN, TOL_PCT, _ok, load_cases, tip_error_pct
from .space import PARAMS, build_design, euler_load_n

__all__ = [
    "POINT_VERSION",
    "TRIBUTARY_VERSION",
    "PAPER_REGULARIZATION",
    "design_point",
    "tributary_point",
    "solid_point",
]

#: bump when a point function computes something else (keys the cache with the params)
POINT_VERSION = 2
#: the paper's VP as the actuated study ran it (regularization 1e-3, direct contact solve)
PAPER_REGULARIZATION = 1e-3


def _timed(fn):
    """(result or None, wall time s, error message); numpy's RuntimeWarnings of a solve (overflow
    in a trial step of a continuation, ...) are silenced here -- the converged flag and the
    residual are what count, and a worker's stderr is no place for thousands of them."""
    import warnings

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = fn()
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a failure is data
        return None, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}"
    return r, time.perf_counter() - t0, ""


def _static_rec(r, t, err) -> dict:
    if r is None:
        return {"converged": False, "error": err, "wall_time_s": t}
    tip = np.asarray(r.disk_positions_m)[-1]
    rec = {
        "converged": bool(r.converged),
        "wall_time_s": t,
        "tip_m": tip.tolist(),
        "dofs": int(r.dofs),
        "iterations": int(getattr(r, "iterations", 0) or 0),
    }
    if not r.converged:
        rec["error"] = f"not converged: {r.message}"[:300]
    return rec


def _modes_rec(r, t, err) -> dict:
    if r is None:
        return {"converged": False, "error": err, "wall_time_s": t}
    f = np.asarray(r.frequencies_hz, dtype=float)
    ok = f.size > 0 and bool(np.all(np.isfinite(f))) and f[0] > 0
    rec = {"converged": bool(ok), "wall_time_s": t, "f1_hz": float(f[0]) if f.size else None, "dofs": int(r.dofs)}
    if not ok:
        rec["error"] = f"no positive f1 ({f[:2].tolist()})"
    return rec


def design_point(p: dict) -> dict:
    """Every model and variant of one design (a grid point): records of each solve."""
    from vp_model import Friction, Lumping

    from validation.registry import get_model

    design = build_design({k: p[k] for k in PARAMS})
    ladder = p["ladder"]
    cases = load_cases(design, p["tension_fraction"])
    vp, beam, rods = get_model("vp"), get_model("beam"), get_model("rods")
    # the main grid's VP: the paper's lumping and no torsion, by name (the model the sweep measured
    # before issue 22; tributary_point: the default lumping; validation.sweep.adaptive: today's default)
    lp = Lumping.paper()
    out: dict = {"tensions_n": {k: dict(c.tensions_n) for k, c in cases.items()}, "euler_load_n": euler_load_n(design)}
    g = cases["zero"]
    out["beam_static"] = _static_rec(*_timed(lambda: beam.solve_static(design, g)))
    out["zero|rods"] = _static_rec(*_timed(lambda: rods.solve_static(design, g, holes="free")))
    out["beam_modes"] = _modes_rec(*_timed(lambda: beam.solve_modes(design, g, 2)))
    for n in ladder["sag"]:
        out[f"vp_static_n{n}"] = _static_rec(
            *_timed(lambda: vp.solve_static(design, g, contact="paper", subsegments=n, lumping=lp, torsion=False))
        )
    for n in ladder["f1"]:
        out[f"vp_modes_n{n}"] = _modes_rec(
            *_timed(lambda: vp.solve_modes(design, g, 2, contact="paper", subsegments=n, lumping=lp, torsion=False))
        )
    for c in ACTUATED_CASES:
        ld = cases[c]
        out[f"{c}|rods"] = _static_rec(*_timed(lambda: rods.solve_static(design, ld, holes="free")))
        fr = Friction(mu=0.0, contact_regularization=PAPER_REGULARIZATION)
        out[f"{c}|paper_n1"] = _static_rec(
            *_timed(
                lambda: vp.solve_static(
                    design, ld, contact="paper", subsegments=1, friction=fr, lumping=lp, torsion=False
                )
            )
        )
        prev = None
        for n in ladder["coupled"]:
            rec = _static_rec(
                *_timed(
                    lambda: vp.solve_static(
                        design, ld, subsegments=n, contact="coupled", holes="free", lumping=lp, torsion=False
                    )
                )
            )
            out[f"{c}|coupled_n{n}"] = rec
            e = tip_error_pct(design.length_m, rec, out[f"{c}|rods"])
            if e is not None and e <= p.get("tol_pct", TOL_PCT):
                break  # the smallest level meeting the tolerance: finer ones are not needed
            if e is not None and prev is not None and e > REFINE_GAIN * prev:
                out[f"{c}|coupled_stalled"] = n  # refinement no longer reduces the error
                break
            if e is None and not _ok(out[f"{c}|rods"]):
                break  # no reference: nothing to climb toward
            prev = e
    return out


#: the VP with the wire's mass lumped by tributary length (``Lumping.named("tributary")``, the VP's
#: default) instead of the paper's one spacing per disk: a second grid over the same designs (the
#: sweep's designs publish no Table 1 masses, so both grids' disk masses are the geometry's)
TRIBUTARY_VERSION = 2


def tributary_point(p: dict) -> dict:
    """The VP with tributary wire lumping on one design: gravity statics n = 1, 4, modes
    n = 1 and the coupled contact on the three actuated cases, climbing the coupled ladder as
    :func:`design_point` does against the reference tips the point carries (``ref_tips``: case
    -> the rods tip from the main grid, or None); the row's errors are taken against the main
    grid's references."""
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    design = build_design({k: p[k] for k in PARAMS})
    cases = load_cases(design, p["tension_fraction"])
    vp = get_model("vp")
    lp = Lumping.named("tributary")
    out = {}
    g = cases["zero"]
    for n in (1, 4):
        out[f"vp_static_n{n}"] = _static_rec(
            *_timed(lambda: vp.solve_static(design, g, contact="paper", subsegments=n, lumping=lp, torsion=False))
        )
    out["vp_modes_n1"] = _modes_rec(
        *_timed(lambda: vp.solve_modes(design, g, 2, contact="paper", lumping=lp, torsion=False))
    )
    refs = p.get("ref_tips") or {}
    for c in ACTUATED_CASES:
        ld = cases[c]
        ref = {"converged": True, "tip_m": refs[c]} if refs.get(c) is not None else None
        prev = None
        for n in p.get("ladder", (1,)):
            rec = _static_rec(
                *_timed(
                    lambda: vp.solve_static(
                        design, ld, subsegments=n, contact="coupled", holes="free", lumping=lp, torsion=False
                    )
                )
            )
            out[f"{c}|coupled_n{n}"] = rec
            e = tip_error_pct(design.length_m, rec, ref) if ref else None
            if e is None or e <= p.get("tol_pct", TOL_PCT) or (prev is not None and e > REFINE_GAIN * prev):
                break
            prev = e
    return out


def solid_point(p: dict) -> dict:
    """The solid model's gravity sag and f1 of one design (heavy: run serially)."""
    from validation.registry import get_model

    design = build_design({k: p[k] for k in PARAMS})
    solid = get_model("solid")
    g = load_cases(design, p["tension_fraction"])["zero"]
    return {
        "solid_static": _static_rec(*_timed(lambda: solid.solve_static(design, g))),
        "solid_modes": _modes_rec(*_timed(lambda: solid.solve_modes(design, g, 2))),
    }

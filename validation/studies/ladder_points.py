"""The ladder's grid points (:mod:`validation.studies.ladder`): one static solve of one rung on one
case, timed (module-level functions: a process pool can run them).

Timing (``p["timing"]``): ``"warm"`` = :func:`validation.metrics.warm_timed`, one warm-up call
(numba compilation or cache loading; its time is ``first_call_s``) and the median of up to
:data:`TIMING_REPEATS` further calls, fewer once :data:`TIMING_BUDGET_S` were spent; the warm-up
is made once per rung, kind of load and process (:func:`warm_key`), so the points after it have
``first_call_s`` None; ``"single"``
= one timed call (the slow rungs, seconds per solve: the reference and PyElastica, whose relative
timing noise is small; a first call in the process includes any compilation, which the record's
``timing`` says).  A load the model cannot take (its registry capabilities, or an
:class:`~vp_model.results.InputError` of the model: the constant-curvature model refuses tip loads
and gravity) is a record with ``status`` "not applicable: ...", never a solve.
"""

from __future__ import annotations

import numpy as np

from vp_model.results import InputError

__all__ = [
    "POINT_VERSION",
    "TIMING_REPEATS",
    "QUICK_TIMING_REPEATS",
    "TIMING_BUDGET_S",
    "timed",
    "warm_key",
    "tendon_point",
    "gravity_point",
]

#: version of a point's record (part of its cache key)
POINT_VERSION = 1
#: warm timed calls per solve after the warm-up
TIMING_REPEATS = 3
#: the warm repeats stop once they took this long together (s)
TIMING_BUDGET_S = 0.3
#: warm timed calls per solve in ``--quick`` (a point's ``repeats``: one warm call, no median)
QUICK_TIMING_REPEATS = 1


def warm_key(p: dict, load) -> tuple:
    """The code path of a point, for :func:`~validation.metrics.warm_timed`: the robot (``kind``),
    the rung (model, options) and which loads the case has (tensions, a tip force, gravity), not
    the case itself."""
    tip = any(float(f) != 0.0 for f in (*load.tip_force_n, *load.tip_moment_n_m))
    sig = (bool(load.tensions_n), tip, float(load.gravity_m_s2) != 0.0)
    return ("ladder", p.get("kind"), p["model"], repr(sorted(p.get("options", {}).items())), sig)


def timed(fn, how: str, repeats: int = TIMING_REPEATS, key=None) -> tuple:
    """(result, timing fields): ``how`` "warm" or "single" (module text); ``repeats`` the warm
    timed calls after the warm-up (:data:`TIMING_REPEATS`; the quick run's points say 1).
    ``key`` (:func:`warm_key`): a warm timing makes its warm-up once per code path and process;
    the points after it have ``first_call_s`` None and ``warm_up`` "earlier point"."""
    import multiprocessing

    from validation.metrics import machine_description, median_timed, warm_record

    if how == "warm":
        return warm_record(fn, repeats, TIMING_BUDGET_S, key)
    if how != "single":
        raise ValueError(f"timing must be 'warm' or 'single', got {how!r}")
    r, t, times = median_timed(fn, 1)
    return r, {
        "wall_time_s": t,
        "first_call_s": t,
        "repeats": len(times),
        "timing": how,
        "machine": machine_description(),
        "timed_in": "worker process" if multiprocessing.parent_process() is not None else "main process",
    }


def _solve(p: dict, design, load) -> dict:
    from validation.registry import get_model

    spec = get_model(p["model"])
    try:
        spec.check_load(load, design)
        opts = spec.make_options(**p.get("options", {}))
        r, timing = timed(
            lambda: spec.solve_static(design, load, opts),
            p["timing"],
            p.get("repeats", TIMING_REPEATS),
            warm_key(p, load),
        )
    except InputError as exc:
        return {"status": f"not applicable: {exc}", "converged": False, "message": str(exc)}
    pos = np.asarray(r.disk_positions_m, dtype=float)
    return {
        "converged": bool(r.converged),
        "tip_m": pos[-1].tolist(),
        "disk_positions_m": pos.tolist(),
        "dofs": int(r.dofs or 0),
        "iterations": r.iterations,
        "residual": r.residual,
        "message": r.message,
        **timing,
    }


def tendon_point(p: dict, design) -> dict:
    """A benchmark case (``p["case"]``, :data:`~validation.studies.ladder_cases.BENCHMARK_CASES`) on
    the tendon robot ``design`` with rung ``p["model"]`` and ``p["options"]``."""
    from .ladder_cases import benchmark_load

    return _solve(p, design, benchmark_load(p["case"]))


def gravity_point(p: dict, design) -> dict:
    """A case of :data:`validation.cases.STATIC_CASES` (``p["case"]``, g = 9.81 m/s^2) on the
    rod-driven ``design`` with rung ``p["model"]`` (the beam and PyElastica at zero actuation)."""
    from validation.cases import get_case

    return _solve(p, design, get_case(p["case"]).load)

"""``vpfea warmup``: compile (or load) every numba kernel the commands use, once, ahead of time.

On a fresh install the first ``vpfea static``, ``modes`` or ``dynamic`` pays for numba compiling
its kernels (tens of seconds on a 2-core machine); the compiled code is cached on disk
(``NUMBA_CACHE_DIR``, default ``vp_model/kernels/__pycache__``), so every later process only loads
it.  This command pays that cost up front, step by step, and says for each step how long it took
and which kernels were compiled here or loaded from the cache.  Steps: the VP's planar and spatial
statics with the paper's contact, the default (coupled) contact's planar and spatial statics, its
modes, a short step response of each contact, the rods reference's planar and spatial statics, and a
tendon robot's statics
(:func:`vp_model.shipped.rao2021`).  ``.ci/run`` and the README's install line run it before the
tests, so the test run (every core, pytest-xdist) loads the kernels instead of compiling them once
per worker.
"""

from __future__ import annotations

import argparse
import time

from .common import emit

__all__ = ["add_parser", "run", "STEPS"]


def _rods(design, load):
    """The rods reference's statics (its compiled shooting kernels, :mod:`fea_reference.rods`)."""
    from fea_reference.rods import solve_static

    return solve_static(design, load)


def _steps():
    """(name, callable) of every warm-up step (each a small solve on a shipped design)."""
    import vp_model
    from vp_model.loadcase import LoadCase
    from vp_model.shipped import rao2021

    d = vp_model.prototype()
    rod11 = LoadCase(tensions_n={"1-1": 10.0})
    rod21 = LoadCase(tensions_n={"2-1": 10.0})
    return [
        ("statics, paper contact, planar (rod 1-1 10 N)", lambda: vp_model.solve_static(d, rod11, contact="paper")),
        ("statics, paper contact, spatial (rod 2-1 10 N)", lambda: vp_model.solve_static(d, rod21, contact="paper")),
        ("statics, coupled contact (the default), planar (rod 1-1 10 N)", lambda: vp_model.solve_static(d, rod11)),
        ("statics, coupled contact, spatial (rod 2-1 10 N)", lambda: vp_model.solve_static(d, rod21)),
        ("modes, coupled contact", lambda: vp_model.solve_modes(d, rod11, 4)),
        ("step response, coupled contact (0.02 s)", lambda: vp_model.simulate(d, rod11, 0.02)),
        ("step response, paper contact (0.05 s)", lambda: vp_model.simulate(d, rod11, 0.05, contact="paper")),
        ("statics, rods reference, planar (rod 1-1 10 N)", lambda: _rods(d, rod11)),
        ("statics, rods reference, spatial (rod 2-1 10 N)", lambda: _rods(d, rod21)),
        (
            "statics, tendon robot rao2021 (tendon 1-1 4 N)",
            lambda: vp_model.solve_static(rao2021(), LoadCase(tensions_n={"1-1": 4.0}, gravity_m_s2=0.0)),
        ),
    ]


#: the step names, in order (for the help text and the tests)
STEPS = (
    "statics, paper contact, planar",
    "statics, paper contact, spatial",
    "statics, coupled contact (the default), planar",
    "statics, coupled contact, spatial",
    "modes, coupled contact",
    "step response, coupled contact",
    "step response, paper contact",
    "statics, rods reference, planar",
    "statics, rods reference, spatial",
    "statics, tendon robot rao2021",
)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "warmup",
        help="compile the numba kernels once, ahead of the first command (seconds per step)",
        description="Compile (or load from the on-disk cache) every numba kernel the vpfea commands use, once: "
        "a fresh install's first static/modes/dynamic call otherwise pays for it.  Steps: " + "; ".join(STEPS) + ".",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from vp_model import backend

    ok, why = backend.numba_importable()
    rows = []
    t_all = time.perf_counter()
    if ok:
        from vp_model.kernels import jit

    for name, fn in _steps():
        if not args.json:
            print(f"warmup: {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        res = fn()
        wall = time.perf_counter() - t0
        # the solver records what its own kernels did (result.backend); anything else it ran: jit.status
        kernels = dict((getattr(res, "backend", None) or {}).get("kernels", {})) if ok else {}
        if ok:
            kernels.update({k: v for k, v in jit.status().items() if k not in kernels})
        fresh = {k: v for k, v in kernels.items() if v in ("compiled", "loaded")}
        rows.append(
            {
                "step": name,
                "wall_time_s": wall,
                "compiled": sorted(k for k, v in fresh.items() if v == "compiled"),
                "loaded": sorted(k for k, v in fresh.items() if v == "loaded"),
                "success": bool(getattr(res, "converged", getattr(res, "success", True))),
            }
        )
    total = time.perf_counter() - t_all
    payload = {
        "numba": ok,
        "numba_reason": why,
        "steps": rows,
        "wall_time_s": total,
        "kernels_compiled": sum(len(r["compiled"]) for r in rows),
        "kernels_loaded": sum(len(r["loaded"]) for r in rows),
    }
    lines = [f"vpfea warmup: {'numba kernels' if ok else 'numba unavailable (' + why + '): nothing to compile'}"]
    for r in rows:
        lines.append(
            f"  {r['wall_time_s']:7.2f} s  {r['step']}: {len(r['compiled'])} compiled, {len(r['loaded'])} loaded"
            + ("" if r["success"] else "  (the solve did not converge)")
        )
    lines.append(
        f"  {total:7.2f} s  in all; {payload['kernels_compiled']} kernels compiled, "
        f"{payload['kernels_loaded']} loaded from the cache; later processes load them"
    )
    emit(args, payload, "\n".join(lines))
    return 0 if all(r["success"] for r in rows) else 1

"""``vpfea warmup``: compile (or load) every numba kernel the commands use, once, ahead of time.

On a fresh install the first ``vpfea static``, ``modes`` or ``dynamic`` pays for numba compiling
its kernels (tens of seconds on a 2-core machine); the compiled code is cached on disk
(``NUMBA_CACHE_DIR``, default ``vp_model/kernels/__pycache__``), so every later process only loads
it.  This command pays that cost up front, step by step, and says for each step how long it took
and which kernels were compiled here or loaded from the cache.  Steps: the VP's planar and spatial
statics with the paper's contact, the default (coupled) contact's planar and spatial statics, its
modes, a short step response of each contact (and of the coupled contact out of the plane), the
rods reference's planar and spatial statics, and a tendon robot's statics
(:func:`vp_model.shipped.rao2021`).  ``.ci/run`` and the README's install line run it before the
tests, so the test run (every core, pytest-xdist) loads the kernels instead of compiling them
once per worker.

Numba compiles in one thread per process, so the steps run in two lanes (:data:`LANES`: the paper
contact's kernels and the rods reference's, the coupled contact's), each in its own ``spawn``
process, on as many cores as ``--jobs`` allows (default: every core, at most one process per
lane); a lane's steps run in order, so a later step loads what an earlier one compiled.  The lanes
share few kernels (those both compile are counted as ``duplicates``); ``--jobs 1`` runs every step
in this process, one after the other (the previous behaviour).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from .common import emit

__all__ = ["add_parser", "run", "STEPS", "LANES"]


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
        ("step response, coupled contact, spatial (rod 2-1 10 N, 0.005 s)", lambda: vp_model.simulate(d, rod21, 0.005)),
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
    "step response, coupled contact, spatial",
)

#: the steps (indices into :data:`STEPS`) of each lane, in the order a lane runs them: the paper
#: contact's and the rods reference's; the coupled contact's.  They compile disjoint kernels but for
#: three of the paper's planar chain (balanced by their cold CPU seconds: about 80 and 65 s on a
#: loaded 2-core machine)
LANES = ((0, 1, 6, 9, 7, 8), (2, 3, 4, 5, 10))


def add_parser(sub) -> None:
    p = sub.add_parser(
        "warmup",
        help="compile the numba kernels once, ahead of the first command (seconds per step)",
        description="Compile (or load from the on-disk cache) every numba kernel the vpfea commands use, once: "
        "a fresh install's first static/modes/dynamic call otherwise pays for it.  Steps: " + "; ".join(STEPS) + ".",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else")
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        help=f"processes compiling at once, 1 to {len(LANES)} (one per lane of steps; default: the machine's "
        "cores, at most one per lane); 1 runs every step in this process",
    )
    p.set_defaults(handler=run)


def _run_steps(indices, quiet: bool, numba_ok: bool) -> list[dict]:
    """Run the steps ``indices`` of :func:`_steps` in this process, in order: one row each (its
    wall and CPU seconds, the kernels it compiled and loaded, whether its solve succeeded)."""
    steps = _steps()
    if numba_ok:
        from vp_model.kernels import jit
    rows = []
    for i in indices:
        name, fn = steps[i]
        if not quiet:
            print(f"warmup: {name} ...", file=sys.stderr, flush=True)
        t0, c0 = time.perf_counter(), time.process_time()
        res = fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        # the solver records what its own kernels did (result.backend); anything else it ran: jit.status
        kernels = dict((getattr(res, "backend", None) or {}).get("kernels", {})) if numba_ok else {}
        if numba_ok:
            kernels.update({k: v for k, v in jit.status().items() if k not in kernels})
        fresh = {k: v for k, v in kernels.items() if v in ("compiled", "loaded")}
        rows.append(
            {
                "step": name,
                "index": i,
                "wall_time_s": wall,
                "cpu_time_s": cpu,
                "process": os.getpid(),
                "compiled": sorted(k for k, v in fresh.items() if v == "compiled"),
                "loaded": sorted(k for k, v in fresh.items() if v == "loaded"),
                "success": bool(getattr(res, "converged", getattr(res, "success", True))),
            }
        )
    return rows


def _lane_worker(indices, quiet: bool) -> list[dict]:
    """A lane in a fresh (``spawn``) process: its steps in order, one BLAS thread."""
    from vp_model.blas_threads import set_threads

    set_threads(1)
    return _run_steps(indices, quiet, True)


def _run_lanes(lanes, jobs: int, quiet: bool) -> list[dict]:
    """Every lane in a pool of ``jobs`` fresh (``spawn``) processes, a lane's steps in order in one
    of them: the rows of every step, in step order."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(_lane_worker, lane, quiet) for lane in lanes]
        return sorted((r for f in futures for r in f.result()), key=lambda r: r["index"])


def _jobs(args, ok: bool, n_steps: int) -> int:
    """The processes to use: ``--jobs`` (checked by :func:`run` first), else the cores, at most
    one per lane; 1 when numba is unavailable (nothing to compile) or only a subset of steps runs."""
    jobs = getattr(args, "jobs", None)
    if not ok or n_steps != len(STEPS):
        return 1
    return min(len(LANES), os.cpu_count() or 1) if jobs is None else jobs


def run(args: argparse.Namespace) -> int:
    from vp_model import backend
    from vp_model.results import InputError

    jobs = getattr(args, "jobs", None)
    if jobs is not None and not 1 <= jobs <= len(LANES):
        raise InputError(f"--jobs must be 1 to {len(LANES)} (processes compiling at once), got {jobs}")
    ok, why = backend.numba_importable()
    quiet = bool(getattr(args, "json", False))
    n_steps = len(_steps())
    jobs = _jobs(args, ok, n_steps)
    t_all = time.perf_counter()
    if jobs == 1:
        rows = _run_steps(range(n_steps), quiet, ok)
    else:
        rows = _run_lanes(LANES, jobs, quiet)
    total = time.perf_counter() - t_all
    compiled = [k for r in rows for k in r["compiled"]]
    payload = {
        "numba": ok,
        "numba_reason": why,
        "jobs": jobs,
        "steps": rows,
        "wall_time_s": total,
        "cpu_time_s": sum(r["cpu_time_s"] for r in rows),
        "kernels_compiled": len(set(compiled)),
        "kernels_loaded": len({k for r in rows for k in r["loaded"]} - set(compiled)),
        # compiled in more than one process (each lane its own): the lanes' overlap
        "duplicates": sorted({k for k in compiled if compiled.count(k) > 1}),
    }
    lines = [
        f"vpfea warmup: {'numba kernels' if ok else 'numba unavailable (' + why + '): nothing to compile'}"
        + (f", {jobs} processes" if jobs > 1 else "")
    ]
    for r in rows:
        lines.append(
            f"  {r['wall_time_s']:7.2f} s  {r['step']}: {len(r['compiled'])} compiled, {len(r['loaded'])} loaded"
            + ("" if r["success"] else "  (the solve did not converge)")
        )
    dup = f" ({len(payload['duplicates'])} compiled by both processes)" if payload["duplicates"] else ""
    lines.append(
        f"  {total:7.2f} s  in all; {payload['kernels_compiled']} kernels compiled{dup}, "
        f"{payload['kernels_loaded']} loaded from the cache; later processes load them"
    )
    emit(args, payload, "\n".join(lines))
    return 0 if all(r["success"] for r in rows) else 1

"""Benchmark of the error-estimated refinement (``--tol``) against single-level solves, side by side.

``python -m validation.bench refinement [--repeat N] [--tol 1%]`` prints, per case of the paper's
robot with gravity (planar and one spatial), the median wall time of one static solve at 1, 2 and 4
subsegments and of :func:`vp_model.refinement.solve_static_refined` (the level it chose, the
estimate), for the default (coupled) contact and the paper's contact, measured in one run on the
compiled path (numba where importable).  Issue 22's target: a ``--tol 1%`` solve on the paper's
robot under 20 ms compiled (the default contact).  The spatial case carries the core's twist: the
numpy path (no compiled kernel has the twist).
"""

from __future__ import annotations

import argparse
import platform

import numpy as np

from validation.metrics import median_timed

CASES = (
    ("zero-actuation", {}),
    ("rod11-10N", {"1-1": 10.0}),
    ("rod11-30N", {"1-1": 30.0}),
    ("rod22-30N", {"2-2": 30.0}),
    ("rod11-25N-rod22-15N", {"1-1": 25.0, "2-2": 15.0}),
    ("rod21-30N (spatial)", {"2-1": 30.0}),
)


def main(argv: list[str] | None = None) -> int:
    from vp_model import LoadCase, VPOptions, prototype, solve_static
    from vp_model.refinement import solve_static_refined

    ap = argparse.ArgumentParser(prog="python -m validation.bench refinement")
    ap.add_argument("--repeat", type=int, default=15, help="timed repetitions per path (median)")
    ap.add_argument("--tol", default="1%", help="the refinement's tolerance (default 1%%)")
    args = ap.parse_args(argv)
    design = prototype()
    print(
        f"--tol refinement benchmark on {platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, numpy {np.__version__}; prototype, gravity 9.81, mu 0; medians of "
        f"{args.repeat} warm calls (ms)"
    )
    print(
        f"{'case':22s} {'contact':8s} {'n=1':>7s} {'n=2':>7s} {'n=4':>7s} {'--tol':>7s} {'level':>5s} "
        f"{'estimate %':>10s} {'tol/n=1':>7s}"
    )
    for name, ten in CASES:
        load = LoadCase(tensions_n=ten)
        for contact in ("coupled", "paper"):
            budget = 2.0 if "spatial" in name else None
            t = {}
            for n in (1, 2, 4):
                opts = VPOptions(contact=contact, subsegments=n)
                solve_static(design, load, opts)  # warm-up (compilation, caches)
                _, t[n], _ = median_timed(lambda o=opts: solve_static(design, load, o), args.repeat, budget)
            opts = VPOptions(contact=contact)
            solve_static_refined(design, load, opts, tol=args.tol)
            r, tt, _ = median_timed(lambda: solve_static_refined(design, load, opts, tol=args.tol), args.repeat, budget)
            print(
                f"{name:22s} {contact:8s} {t[1] * 1e3:7.2f} {t[2] * 1e3:7.2f} {t[4] * 1e3:7.2f} {tt * 1e3:7.2f} "
                f"{r.estimate.level:5d} {r.estimate.estimate_pct:10.3g} {tt / t[1]:7.2f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the VP statics: optimised path against the paper-literal transcription.

``python -m validation.bench statics [--repeat N] [--literal-repeat M]`` prints, for the
zero-actuation case and rods 1-1 / 2-2 at 30 N with friction, the median solve time of
both paths measured side by side in one run, their ratio, Newton iterations / function
evaluations, and the largest disk-position difference between the two answers.
"""

from __future__ import annotations

import argparse
import platform

import numpy as np

from validation.metrics import median_timed


def _median_time(fn, repeat: int):
    out, median, _ = median_timed(fn, repeat)
    return median, out


def main(argv: list[str] | None = None) -> int:
    from vp_model import Friction, VPOptions, prototype, solve_static
    from vp_model.literal import solve_static_literal

    from validation.cases import PAPER_MU_ESTIMATE, get_case

    ap = argparse.ArgumentParser(prog="python -m validation.bench statics")
    ap.add_argument("--repeat", type=int, default=50, help="timed repetitions of the optimised path")
    ap.add_argument("--literal-repeat", type=int, default=3, help="timed repetitions of the literal path")
    ap.add_argument("--mu", type=float, default=PAPER_MU_ESTIMATE, help="friction coefficient")
    args = ap.parse_args(argv)

    design = prototype()
    cases = [("zero-actuation", 0.0), ("rod11-30N", args.mu), ("rod22-30N", args.mu)]
    print(f"VP statics benchmark on {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'case':16s} {'mu':>4s} {'optimised ms':>13s} {'iters':>5s} {'literal ms':>11s} "
          f"{'nfev':>5s} {'speed-up':>8s} {'max |dp| (m)':>13s}")
    for name, mu in cases:
        load = get_case(name).load
        fr = Friction(mu=mu)
        opts = VPOptions(friction=fr)
        solve_static(design, load, opts)  # warm the model cache
        t_opt, r_opt = _median_time(lambda: solve_static(design, load, opts), args.repeat)
        t_lit, r_lit = _median_time(lambda: solve_static_literal(design, load, friction=fr), args.literal_repeat)
        diff = float(np.max(np.abs(r_opt.disk_positions_m - r_lit.disk_positions_m)))
        flag = "" if (r_opt.converged and r_lit.converged) else "  (not converged!)"
        print(f"{name:16s} {mu:4.2f} {t_opt * 1e3:13.3f} {r_opt.iterations:5d} {t_lit * 1e3:11.1f} "
              f"{r_lit.iterations:5d} {t_lit / t_opt:7.0f}x {diff:13.2e}{flag}")
    return 0

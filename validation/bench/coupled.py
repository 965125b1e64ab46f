"""Benchmark of the coupled VP contact against the paper's contact and the literal path.

``python -m validation.bench coupled [--repeat N] [--literal-repeat M] [--dynamics]`` prints,
per case (planar and spatial, frictionless, gravity 9.81), the median static solve time of
the coupled contact (tied and free holes), of today's paper contact (``contact_method="direct"``)
and of the paper-literal transcription (:mod:`vp_model.literal`), measured side by side in
one run, with Newton iterations and unknowns.  ``--dynamics``: the 2.56 s rod 1-1 10 N run
with the coupled contact and its real-time factor (wall / simulated time).
"""

from __future__ import annotations

import argparse
import platform

import numpy as np

from validation.metrics import median_timed

CASES = (("rod11-30N", {"1-1": 30.0}, "planar"), ("rod22-30N", {"2-2": 30.0}, "planar"),
         ("rod11-25N-rod22-15N", {"1-1": 25.0, "2-2": 15.0}, "planar"),
         ("rod21-10N", {"2-1": 10.0}, "spatial"), ("rod12-30N", {"1-2": 30.0}, "spatial"),
         ("rod12-25N-rod21-10N", {"1-2": 25.0, "2-1": 10.0}, "spatial"))


def main(argv: list[str] | None = None) -> int:
    from vp_model import LoadCase, Lumping, VPOptions, prototype, solve_static
    from vp_model.literal import solve_static_literal

    ap = argparse.ArgumentParser(prog="python -m validation.bench coupled")
    ap.add_argument("--repeat", type=int, default=20, help="timed repetitions of the coupled and paper paths")
    ap.add_argument("--literal-repeat", type=int, default=1, help="timed repetitions of the literal path")
    ap.add_argument("--no-literal", action="store_true", help="skip the (slow) literal path")
    ap.add_argument("--dynamics", action="store_true", help="also time the 2.56 s rod 1-1 10 N simulation")
    args = ap.parse_args(argv)

    design = prototype()
    lump = Lumping(mass="geometry", inertia="geometry", wire="tributary")
    print(f"coupled VP contact benchmark on {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}; gravity 9.81, mu 0, 1 subsegment")
    print(f"{'case':22s} {'path':8s} {'tied ms':>8s} {'it':>3s} {'free ms':>8s} {'it':>3s} {'n':>4s} "
          f"{'paper ms':>9s} {'it':>3s} {'literal ms':>11s}")
    for name, ten, kind in CASES:
        load = LoadCase(tensions_n=ten, gravity_m_s2=9.81)
        row = []
        for holes in ("tied", "free"):
            o = VPOptions(contact="coupled", holes=holes, lumping=lump)
            solve_static(design, load, o)     # warm the caches
            r, t, _ = median_timed(lambda: solve_static(design, load, o), args.repeat)
            row.append((t, r))
        op = VPOptions(lumping=lump, contact_method="direct")
        solve_static(design, load, op)
        rp, tp, _ = median_timed(lambda: solve_static(design, load, op), args.repeat)
        if args.no_literal:
            lit = "-"
        else:
            rl, tl, _ = median_timed(lambda: solve_static_literal(design, load, lumping=lump), args.literal_repeat)
            lit = f"{tl * 1e3:11.0f}"
        flag = "" if all(r.converged for _, r in row) else "  (coupled not converged!)"
        print(f"{name:22s} {kind:8s} {row[0][0] * 1e3:8.1f} {row[0][1].iterations:3d} {row[1][0] * 1e3:8.1f} "
              f"{row[1][1].iterations:3d} {row[1][1].dofs:4d} {tp * 1e3:9.1f} {rp.iterations:3d} {lit:>11s}{flag}",
              flush=True)
    if args.dynamics:
        import time

        from vp_model import simulate
        o = VPOptions(contact="coupled", holes="tied")
        t0 = time.perf_counter()
        res = simulate(design, LoadCase(tensions_n={"1-1": 10.0}), 2.56, options=o, method="newmark")
        wall = time.perf_counter() - t0
        print(f"dynamics rod 1-1 10 N, 2.56 s, coupled tied: wall {wall:.2f} s, real-time factor "
              f"{wall / 2.56:.2f} (<= 1: real time), tip {np.round(res.disk_positions_m[-1, -1] * 1e3, 2)} mm")
    return 0

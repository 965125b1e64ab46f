"""Benchmark of the spatial coupled contact's dynamics: the monolithic step beside the nested path.

``python -m validation.bench coupled_spatial_dynamics [--t-end S] [--nested-t-end S] [--repeat N]
[--friction-t-end S] [--cases free:0,tied:0,free:0.22,tied:0.22]`` times, side by side in one process, the rod 2-1
10 N step out of the plane (prototype, gravity 9.81, ``VPOptions(contact="coupled")``, torsion
on as by default, ``simulate(..., method="newmark", energy=False)``) per hole model and friction
coefficient:

* the spatial monolithic step (:mod:`vp_model.coupled.newmark_spatial`, ``spatial(True)``) over
  ``--t-end`` (default the paper's 2.56 s; with friction ``--friction-t-end``, default the same;
  friction runs take it with ``spatial(friction=True)``, off by default) and over
  ``--nested-t-end`` (default 0.1 s: the nested
  path takes ~20-30 s CPU per simulated second frictionless, several times that with friction);
* the nested path (``spatial(False)``: the rods solved inside every right-hand side) over
  ``--nested-t-end``;

each row: CPU and wall medians over ``--repeat`` runs (the monolithic; the nested path once
unless ``--nested-repeat``), the real-time factor (simulated s / CPU s), Newton iterations,
Jacobian refreshes, step halvings, nested fallback steps, and the largest difference of the tip
path between the two paths over the common span (NaN unless on the same step grid: the same
step and neither halved).
The machine (platform, cores, load) is printed; on a loaded machine the CPU seconds are the
comparable figure.  OpenBLAS runs one thread (``--blas-threads``).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np


def _machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"{platform.platform()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {load:.1f}; Python {platform.python_version()}, numpy {np.__version__}"
    )


def _timed(fn, repeat: int):
    """(result of the last run, CPU median s, wall median s)."""
    cpu, wall, out = [], [], None
    for _ in range(max(repeat, 1)):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return out, statistics.median(cpu), statistics.median(wall)


def main(argv: list[str] | None = None) -> int:
    from vp_model import Friction, LoadCase, VPOptions, prototype, simulate
    from vp_model.blas_threads import set_threads
    from vp_model.coupled import newmark_spatial as NS

    ap = argparse.ArgumentParser(prog="python -m validation.bench coupled_spatial_dynamics")
    ap.add_argument("--t-end", type=float, default=2.56, help="simulated seconds of the monolithic run (2.56)")
    ap.add_argument("--nested-t-end", type=float, default=0.1, help="simulated seconds of both paths' common run")
    ap.add_argument("--friction-t-end", type=float, default=None, help="the long run's span with friction (--t-end)")
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions of the monolithic runs")
    ap.add_argument("--nested-repeat", type=int, default=1, help="timed repetitions of the nested run")
    ap.add_argument("--cases", default="free:0,tied:0,free:0.22,tied:0.22", help="holes:mu, comma separated")
    ap.add_argument("--blas-threads", type=int, default=1, help="OpenBLAS threads (default 1)")
    args = ap.parse_args(argv)
    set_threads(args.blas_threads)
    design = prototype()
    load = LoadCase(tensions_n={"2-1": 10.0}, gravity_m_s2=9.81)
    cases = [(c.split(":")[0], float(c.split(":")[1])) for c in args.cases.split(",") if c]
    print(f"spatial coupled dynamics, rod 2-1 10 N, prototype; {_machine()}; BLAS {args.blas_threads} thread(s)")

    def run(holes, mu, t_end, mono):
        NS.spatial(mono, friction=mono)
        try:
            o = VPOptions(contact="coupled", holes=holes, friction=Friction(mu=mu))
            return simulate(design, load, t_end, options=o, method="newmark", energy=False)
        finally:
            NS.spatial(True, friction=False)

    head = (
        f"{'holes':5s} {'mu':>4s} {'path':10s} {'sim s':>6s} {'CPU s':>8s} {'wall s':>8s} {'x real':>7s} "
        f"{'newton':>7s} {'refr':>5s} {'halv':>5s} {'fallb':>5s} {'tip diff m':>10s}"
    )
    print(head)
    for holes, mu in cases:
        run(holes, mu, 0.004, True)  # the kernels compiled or loaded, outside the timings
        rows = []
        t_short = min(args.nested_t_end, args.t_end)
        nested, cn, wn = _timed(lambda: run(holes, mu, t_short, False), args.nested_repeat)
        mono_s, cs, ws = _timed(lambda: run(holes, mu, t_short, True), args.repeat)
        rows.append(("nested", t_short, nested, cn, wn))
        rows.append(("monolithic", t_short, mono_s, cs, ws))
        t_long = args.friction_t_end if (mu > 0 and args.friction_t_end is not None) else args.t_end
        if t_long > t_short:
            mono, cm, wm = _timed(lambda: run(holes, mu, t_long, True), args.repeat)
            rows.append(("monolithic", t_long, mono, cm, wm))
        a, b = nested.details["integrator"], mono_s.details["integrator"]  # the same steps: neither halved
        same = a["step_s"] == b["step_s"] and a["step_halvings"] == b["step_halvings"] == 0
        diff = float(np.max(np.abs(nested.tip_path_m - mono_s.tip_path_m))) if same else float("nan")
        for name, te, r, c, w in rows:
            it = r.details["integrator"]
            d = f"{diff:10.2e}" if (name == "monolithic" and te == t_short) else f"{'':10s}"
            print(
                f"{holes:5s} {mu:4.2f} {name:10s} {te:6.2f} {c:8.2f} {w:8.2f} {te / c:7.3f} "
                f"{it['newton_iterations']:7d} {it['jacobian_refreshes']:5d} {it['step_halvings']:5d} "
                f"{it.get('nested_steps', 0):5d} {d}"
            )
        print(f"      nested / monolithic CPU over {t_short:g} s: {cn / cs:.1f}x; same step grid: {same}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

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

and the spatial monolithic step's earlier paths beside the default (``monolithic``: frictionless
grid steps in compiled chunks, :mod:`vp_model.kernels.coupled_newmark_spatial`, and the two-step
retry before a nested fallback, :mod:`vp_model.coupled.newmark_spatial_refresh`): ``mono-py``
(``compiled_loop(False)``: every Newton iteration in Python on the compiled residual) and
``mono-prev`` (the compiled iteration with ``newmark_spatial_refresh.set_fast(False)``: the
previous round's default); with friction all are the Python iteration; interleaved per
repetition over both spans;
each row: CPU and wall medians over ``--repeat`` runs (the monolithic; the nested path once
unless ``--nested-repeat``), the real-time factor (simulated s / CPU s), Newton iterations,
Jacobian refreshes, step halvings, nested fallback steps, retried steps, and the largest
difference of the tip path between the two paths over the common span (NaN unless on the same
step grid: the same step and neither halved).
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


def _interleaved(fns, repeat: int):
    """[(result of the last run, CPU median s, wall median s)] per function, the functions run in
    turn within each repetition (on a loaded machine the paths see the same load)."""
    cpu = [[] for _ in fns]
    wall = [[] for _ in fns]
    out = [None] * len(fns)
    for _ in range(max(repeat, 1)):
        for i, fn in enumerate(fns):
            c0, w0 = time.process_time(), time.perf_counter()
            out[i] = fn()
            cpu[i].append(time.process_time() - c0)
            wall[i].append(time.perf_counter() - w0)
    return [(o, statistics.median(c), statistics.median(w)) for o, c, w in zip(out, cpu, wall)]


def main(argv: list[str] | None = None) -> int:
    from vp_model import Friction, LoadCase, VPOptions, prototype, simulate
    from vp_model.blas_threads import set_threads
    from vp_model.coupled import newmark_spatial as NS
    from vp_model.coupled import newmark_spatial_refresh as NSR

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

    def run(holes, mu, t_end, mono, compiled=True, fast=True):
        NS.spatial(mono, friction=mono)
        NS.compiled_loop(compiled)
        NSR.set_fast(fast)
        try:
            o = VPOptions(contact="coupled", holes=holes, friction=Friction(mu=mu))
            return simulate(design, load, t_end, options=o, method="newmark", energy=False)
        finally:
            NS.spatial(True, friction=False)
            NS.compiled_loop(True)
            NSR.set_fast(True)

    head = (
        f"{'holes':5s} {'mu':>4s} {'path':10s} {'sim s':>6s} {'CPU s':>8s} {'wall s':>8s} {'x real':>7s} "
        f"{'newton':>7s} {'refr':>5s} {'halv':>5s} {'fallb':>5s} {'retry':>5s} {'tip diff m':>10s}"
        "  (tip diff: monolithic against nested, mono-py / mono-prev against monolithic)"
    )
    print(head)
    for holes, mu in cases:
        run(holes, mu, 0.004, True)  # the kernels compiled or loaded, outside the timings
        run(holes, mu, 0.004, True, False)
        run(holes, mu, 0.004, True, fast=False)
        rows = []
        t_short = min(args.nested_t_end, args.t_end)
        nested, cn, wn = _timed(lambda: run(holes, mu, t_short, False), args.nested_repeat)
        (py_s, cy, wy), (prev_s, cp, wp), (mono_s, cs, ws) = _interleaved(
            [lambda: run(holes, mu, t_short, True, False), lambda: run(holes, mu, t_short, True, fast=False),
             lambda: run(holes, mu, t_short, True)], args.repeat,
        )  # fmt: skip
        rows.append(("nested", t_short, nested, cn, wn))
        rows.append(("mono-py", t_short, py_s, cy, wy))
        rows.append(("mono-prev", t_short, prev_s, cp, wp))
        rows.append(("monolithic", t_short, mono_s, cs, ws))
        t_long = args.friction_t_end if (mu > 0 and args.friction_t_end is not None) else args.t_end
        long = None
        if t_long > t_short:
            long = _interleaved(
                [lambda: run(holes, mu, t_long, True, False), lambda: run(holes, mu, t_long, True, fast=False),
                 lambda: run(holes, mu, t_long, True)], args.repeat,
            )  # fmt: skip
            rows.append(("mono-py", t_long) + long[0])
            rows.append(("mono-prev", t_long) + long[1])
            rows.append(("monolithic", t_long) + long[2])
        a, b = nested.details["integrator"], mono_s.details["integrator"]  # the same steps: neither halved
        same = a["step_s"] == b["step_s"] and a["step_halvings"] == b["step_halvings"] == 0
        diff = float(np.max(np.abs(nested.tip_path_m - mono_s.tip_path_m))) if same else float("nan")

        def apart(p, q):  # the tips of the previous and the compiled monolithic path (the same grid)
            if not np.array_equal(p.t, q.t):
                return float("nan")
            return float(np.max(np.abs(p.tip_path_m - q.tip_path_m)))

        pdiff = {("mono-py", t_short): apart(py_s, mono_s), ("mono-prev", t_short): apart(prev_s, mono_s)}
        if long is not None:
            pdiff[("mono-py", t_long)] = apart(long[0][0], long[2][0])
            pdiff[("mono-prev", t_long)] = apart(long[1][0], long[2][0])
        for name, te, r, c, w in rows:
            it = r.details["integrator"]
            d = f"{'':10s}"
            if name == "monolithic" and te == t_short:
                d = f"{diff:10.2e}"
            elif name in ("mono-py", "mono-prev"):
                d = f"{pdiff[(name, te)]:10.2e}"
            print(
                f"{holes:5s} {mu:4.2f} {name:10s} {te:6.2f} {c:8.2f} {w:8.2f} {te / c:7.3f} "
                f"{it['newton_iterations']:7d} {it['jacobian_refreshes']:5d} {it['step_halvings']:5d} "
                f"{it.get('nested_steps', 0):5d} {it.get('retried_steps', 0):5d} {d}"
            )
        print(f"      nested / monolithic CPU over {t_short:g} s: {cn / cs:.1f}x; same step grid: {same}", flush=True)
        if long is not None:
            print(
                f"      python / previous / new monolithic CPU over {t_long:g} s: {long[0][1]:.3f} / "
                f"{long[1][1]:.3f} / {long[2][1]:.3f} s (new {long[1][1] / long[2][1]:.2f}x the previous)",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the rods reference's dynamics: ``python -m validation.bench rods_dynamics [options]``.

Side by side in one run, medians of ``--repeats``: the 2.56 s step responses of the paper's
actuated runs (rod 1-1 and rod 2-2 stepped to 10 N from the zero-tension equilibrium under
gravity) on the planar path and on the spatial director model, the out-of-plane rod 2-1 10 N
step (spatial only), and the modes about rod 2-2 at 30 N at 4 and 8 elements per spacing, with
the VP's (coupled contact, the default) for the ratio.  Prints wall time, real-time factor,
Newton iterations per step, energy balance relative to the tension work, and the machine.

``--compare``: the transient's Newton stepping (:class:`fea_reference.rods.transient.Stepping`)
against the previous path's (:data:`~fea_reference.rods.transient.PREVIOUS_STEPPING`), side by side
in one run, interleaved, on the quick report's step record (rod 1-1 10 N, 2 elements per spacing,
0.32 s, the planar path; 0.1 s of it at the full report's 4 elements) and the spatial rod 2-1 10 N
step: the median wall time per step, Newton iterations per step, factorizations and the largest
disk-position difference between the two.
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np

from validation.bench.all import _median


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.bench rods_dynamics", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--t-end", type=float, default=2.56, help="simulated time per run (s)")
    ap.add_argument("--elements", type=int, default=4, help="director / energy elements per disk spacing")
    ap.add_argument("--dt", type=float, default=1e-3, help="time step (s)")
    ap.add_argument("--no-spatial", action="store_true", help="skip the spatial runs of the planar cases")
    ap.add_argument("--compare", action="store_true", help="the transient's stepping, new against previous only")
    ap.add_argument("--refactor-ratio", type=float, default=None, help="with --compare: the new arm's LU refresh ratio")
    a = ap.parse_args(argv)
    if a.compare:
        return compare(a.repeats, a.refactor_ratio)
    from fea_reference.rods import RodsOptions, simulate, solve_modes
    from vp_model import VPOptions, prototype
    from vp_model import simulate as vp_simulate
    from vp_model import solve_modes as vp_modes
    from vp_model.loadcase import LoadCase

    d = prototype()
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}"
    )
    print(f"rods: {a.elements} elements per spacing, dt {a.dt:g} s, {a.t_end:g} s simulated, median of {a.repeats}")
    head = f"{'run':34s} {'path':8s} {'wall s':>8s} {'x real time':>11s} {'Newton/step':>11s} {'energy bal.':>11s}"
    print(head)
    print("-" * len(head))
    cases = [
        ("rod11-10N", {"1-1": 10.0}, True),
        ("rod22-10N", {"2-2": 10.0}, True),
        ("rod21-10N", {"2-1": 10.0}, False),
    ]
    for name, T, planar in cases:
        load = LoadCase(tensions_n=T)
        paths = (["planar"] if planar else []) + ([] if (planar and a.no_spatial) else ["spatial"])
        for path in paths:
            o = RodsOptions(dyn_elements_per_spacing=a.elements, planar=None if path == "planar" else False)
            wall, r = _median(lambda o=o, load=load: simulate(d, load, a.t_end, o, dt_s=a.dt), a.repeats)
            bal = r.summary()["energy_j"].get("max_abs_balance_relative")
            print(
                f"{'rods ' + name:34s} {r.details['path']:8s} {wall:8.2f} {a.t_end / wall:11.3f} "
                f"{r.newton_iterations / max(r.steps, 1):11.2f} {bal if bal is not None else float('nan'):11.2e}"
            )
        wall, r = _median(lambda load=load: vp_simulate(d, load, a.t_end, options=VPOptions()), a.repeats)
        print(
            f"{'vp (coupled) ' + name:34s} {'planar' if r.planar else 'spatial':8s} {wall:8.2f} {a.t_end / wall:11.3f}"
        )
    load = LoadCase(tensions_n={"2-2": 30.0})
    for n in (4, 8):
        wall, r = _median(lambda n=n: solve_modes(d, load, 6, RodsOptions(dyn_elements_per_spacing=n)), a.repeats)
        print(
            f"{'rods modes rod22-30N, ' + str(n) + '/spacing':34s} {'spatial':8s} {wall:8.3f}  "
            f"f1 {r.frequencies_hz[0]:.4f} Hz"
        )
    wall, r = _median(lambda: vp_modes(d, load, 6, VPOptions()), a.repeats)
    print(f"{'vp (coupled) modes rod22-30N':34s} {'':8s} {wall:8.3f}  f1 {np.nanmin(r.frequencies_hz):.4f} Hz")
    return 0


def compare(repeats: int = 3, refactor_ratio: float | None = None) -> int:
    """The transient's stepping, new (``Stepping()``, or with ``refactor_ratio``) against the previous
    path's, side by side."""
    import time

    from fea_reference.rods import RodsOptions, simulate
    from fea_reference.rods.transient import PREVIOUS_STEPPING, Stepping
    from vp_model import prototype
    from vp_model.loadcase import LoadCase

    d = prototype()
    repeats = max(1, repeats)
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}; median of {repeats}, interleaved"
    )
    new = Stepping() if refactor_ratio is None else Stepping(refactor_ratio=refactor_ratio)
    old = PREVIOUS_STEPPING
    print(f"new: {new}; previous: {old}")
    head = (
        f"{'run':30s} {'path':8s} {'ms/step new':>11s} {'previous':>9s} {'ratio':>6s} {'Newton/step':>13s} "
        f"{'LU new/prev':>11s} {'max |dx| m':>10s}"
    )
    print(head)
    print("-" * len(head))
    cases = [
        ("rod11-10N, 2/spacing, 0.32 s", {"1-1": 10.0}, 2, 0.32),
        ("rod11-10N, 4/spacing, 0.1 s", {"1-1": 10.0}, 4, 0.1),
        ("rod21-10N, 2/spacing, 0.1 s", {"2-1": 10.0}, 2, 0.1),
    ]
    for name, T, el, t_end in cases:
        load, o = LoadCase(tensions_n=T), RodsOptions(dyn_elements_per_spacing=el)
        simulate(d, load, 0.01, o, stepping=new)  # warm-up: compilation, first touch
        walls = {"new": [], "old": []}
        res = {}
        for _ in range(repeats):
            for key, st in (("new", new), ("old", old)):
                t0 = time.perf_counter()
                res[key] = simulate(d, load, t_end, o, stepping=st)
                walls[key].append((time.perf_counter() - t0) / max(res[key].steps, 1))
        rn, ro = res["new"], res["old"]
        dx = float(np.max(np.abs(np.asarray(rn.disk_positions_m) - np.asarray(ro.disk_positions_m))))
        mn, mo = 1e3 * float(np.median(walls["new"])), 1e3 * float(np.median(walls["old"]))
        print(
            f"{name:30s} {rn.details['path']:8s} {mn:11.2f} {mo:9.2f} {mn / mo:6.2f} "
            f"{rn.newton_iterations / rn.steps:6.2f}/{ro.newton_iterations / ro.steps:<6.2f} "
            f"{rn.details['factorizations']:5d}/{ro.details['factorizations']:<5d} {dx:10.2e}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the rods reference: ``python -m validation.bench rods [options]``.

Prints, for every actuated case of the paper (rod 1-1 at 10/20/30 N, rod 2-2 at 5/10/15/30 N,
rod 1-1 25 N with rod 2-2 at 5/10/15 N), with and without gravity, free and tied holes: the
tip (mm), Newton iterations, wall time of the planar path, of the spatial path
(``--spatial``) and their largest disk difference, the adaptive-integrator cross-check's tip
difference (``--crosscheck``), the independent energy method's tip difference
(``--energy``: at 64 elements per spacing and Richardson-extrapolated from 32 and 64, both
against the shooting at 16 steps per spacing, with the fitted order from 16/32/64), and the
VP's default solve time for the ratio.  ``--mu`` solves every case with Coulomb friction;
``--out-of-plane`` adds the spatial cases rod 1-2 20 N, rod 1-2 25 N + rod 2-1 10 N and rod 2-1
10 N with their DOP853 rotation-matrix cross-check.

``--compare`` (issues 25, 26) instead times the fast shooting path (``RodsOptions.fast=True``:
compiled span flows, linearised-flow Jacobian, sparse; compiled spatial algebra and lane inputs,
fixed-order LU, the planar start of in-plane spatial solves; the planar path and the planar
solves from the planar constant-curvature arcs with chord steps; out of plane the turned planar
start where the case is planar in another mirror plane, else the constant-curvature arcs, with
chord steps), the new path without the planar arcs of the planar path and of the planar solve
of in-plane spatial loads (``flat``: :data:`fea_reference.rods.arc_start.PLANAR_PATH_ARC` off),
the fast path as it was after issue 26 (``i26``:
:func:`fea_reference.rods.flow_jacobian.issue26_fast_path`: numpy lane inputs, the straight
guess and plain Newton out of plane and for the planar solves), the fast path before issue 26
(``prev``: :func:`fea_reference.rods.flow_jacobian.previous_fast_path`,
``planar_start=False``) and the previous path (``fast=False``: complex steps through the numpy
integrator) side by side in one process (``--paths``, default all five), interleaved,
``--repeats`` times per case: median wall and CPU ms, the ratios to the new path, iterations
(chord steps and the planar solve of a start included), Jacobians formed (factorisations, the
planar solve's included) and the largest disk differences from the others, planar on every
case, spatial on ``--spatial`` (``some``: the 30 N cases and rod 1-1 25 N + rod 2-2 15 N
forced spatial, plus the out-of-plane cases), then the tension sweeps warm-started
(:func:`fea_reference.rods.sweep.solve_tension_sweep`) against solve by solve.  ``--cold`` times
a first solve in a fresh process with an empty NUMBA_CACHE_DIR (compile) and again with that
cache filled (load).
"""

from __future__ import annotations

import argparse
import math
import platform
import time
import warnings

import numpy as np

CASES = [
    ("rod11-10N", {"1-1": 10.0}),
    ("rod11-20N", {"1-1": 20.0}),
    ("rod11-30N", {"1-1": 30.0}),
    ("rod22-5N", {"2-2": 5.0}),
    ("rod22-10N", {"2-2": 10.0}),
    ("rod22-15N", {"2-2": 15.0}),
    ("rod22-30N", {"2-2": 30.0}),
    ("rod11-25N+22-5N", {"1-1": 25.0, "2-2": 5.0}),
    ("rod11-25N+22-10N", {"1-1": 25.0, "2-2": 10.0}),
    ("rod11-25N+22-15N", {"1-1": 25.0, "2-2": 15.0}),
]
OUT_OF_PLANE = [
    ("rod12-20N", {"1-2": 20.0}),
    ("rod12-25N+21-10N", {"1-2": 25.0, "2-1": 10.0}),
    ("rod21-10N", {"2-1": 10.0}),
]


def _energy_check(d, load, o, ref_tip):
    from fea_reference.rods import solve_static

    tips = np.array(
        [
            solve_static(
                d, load, o.__class__(**{**o.__dict__, "method": "energy", "elements_per_spacing": n})
            ).tip_position_m
            for n in (16, 32, 64)
        ]
    )
    steps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    order = math.log2(steps[0] / steps[1]) if steps[1] > 0 else float("nan")
    rich = (4 * tips[2] - tips[1]) / 3
    return (np.linalg.norm(tips[2] - ref_tip) * 1e3, np.linalg.norm(rich - ref_tip) * 1e3, order)


def _timed(f):
    w, c = time.perf_counter(), time.process_time()
    r = f()
    return r, time.perf_counter() - w, time.process_time() - c


def _jacobians(r) -> int:
    """Jacobians formed by a shooting solve (its attempts' steps and a planar start's solve)."""
    att = r.details["attempts"]
    return sum(s.get("jacobians", 0) for a in att for s in a.get("steps", ())) + sum(
        a.get("planar_jacobians", 0) for a in att
    )


def _compare(args) -> int:
    """New vs the fast path after and before issue 26 vs the previous path, side by side (see the module text)."""
    import dataclasses
    import os
    import statistics as st

    from fea_reference.rods import RodsOptions, solve_static
    from fea_reference.rods.arc_start import PLANAR_PATH_ARC
    from fea_reference.rods.flow_jacobian import issue26_fast_path, previous_fast_path
    from fea_reference.rods.sweep import solve_tension_sweep
    from vp_model import LoadCase, prototype
    from vp_model.blas_threads import set_threads

    set_threads(1)
    d = prototype()

    def i26(load, o):
        with issue26_fast_path():
            return solve_static(d, load, o)

    def prev(load, o):
        with previous_fast_path():
            return solve_static(d, load, dataclasses.replace(o, fast=True, planar_start=False))

    def flat(load, o):  # the new path without the planar arcs of the planar solves
        PLANAR_PATH_ARC[0] = False
        try:
            return solve_static(d, load, o)
        finally:
            PLANAR_PATH_ARC[0] = True

    paths = {
        "new": lambda load, o: solve_static(d, load, o),
        "flat": flat,
        "i26": i26,
        "prev": prev,
        "old": lambda load, o: solve_static(d, load, dataclasses.replace(o, fast=False)),
    }
    unknown = set(args.paths.split(",")) - set(paths)
    if "new" not in args.paths.split(",") or unknown:
        raise SystemExit(f"--paths: a comma list of {', '.join(paths)} with new in it, got {args.paths!r}")
    paths = {k: f for k, f in paths.items() if k in args.paths.split(",")}
    others = tuple(k for k in paths if k != "new")
    for planar in (None, False):  # warm the kernels and the sparsity caches
        for holes in ("free", "tied"):
            for f in paths.values():
                f(LoadCase(tensions_n={"1-1": 1.0}), RodsOptions(holes=holes, planar=planar))
                f(LoadCase(tensions_n={"1-2": 1.0}), RodsOptions(holes=holes, planar=planar))
    print(
        f"rods reference: fast (new) vs fast after issue 26 (i26) vs fast before issue 26 (prev) vs previous "
        f"shooting path (old) on {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}; median of {args.repeats} interleaved "
        f"repeats, tension_at={args.tension_at}, mu={args.mu}; load average {os.getloadavg()[0]:.1f}"
    )
    print(
        f"{'case':18s} {'g':>4s} {'holes':5s} {'path':7s} "
        + " ".join(f"{k + ' ms':>8s}" for k in paths)
        + " "
        + " ".join(f"{k[0] + '/n':>5s}" for k in others)
        + " "
        + " ".join(f"{k + ' cpu':>8s}" for k in paths)
        + f" {'it ' + '/'.join(k[0] for k in paths):>12s} {'jac ' + '/'.join(k[0] for k in paths):>12s} "
        + " ".join(f"{'|dp|' + k:>8s}" for k in others)
    )
    summary: dict = {}
    spatial_some = {"rod11-30N", "rod22-30N", "rod11-25N+22-15N"}
    rows = [(name, tens, (None, False)) for name, tens in CASES]
    if args.spatial != "none":
        rows += [(name, tens, (None,)) for name, tens in OUT_OF_PLANE]
    for name, tens, planars in rows:
        for g in (9.81, 0.0):
            load = LoadCase(tensions_n=tens, gravity_m_s2=g)
            for holes in ("free", "tied"):
                for planar in planars:
                    if planar is False and not (
                        args.spatial == "all" or (args.spatial == "some" and name in spatial_some)
                    ):
                        continue
                    o = RodsOptions(holes=holes, tension_at=args.tension_at, mu=args.mu, planar=planar)
                    runs = {k: [] for k in paths}
                    for _ in range(args.repeats):
                        for k, f in paths.items():
                            runs[k].append(_timed(lambda: f(load, o)))
                    res = {k: runs[k][-1][0] for k in paths}
                    t = {k: st.median(r[1] for r in runs[k]) * 1e3 for k in paths}
                    c = {k: st.median(r[2] for r in runs[k]) * 1e3 for k in paths}
                    path = res["new"].details["path"]
                    kind = "in-plane" if planar is False else "out-of-plane"
                    kind = path if path == "planar" else f"spatial ({kind} load)"
                    summary.setdefault(kind, []).append([t[k] for k in paths] + [c[k] for k in paths])
                    pn = res["new"].disk_positions_m
                    dp = {k: np.max(np.abs(pn - res[k].disk_positions_m)) for k in others}
                    flag = "" if all(r.converged for r in res.values()) else "  NOT CONVERGED"
                    its = "/".join(str(res[k].iterations) for k in paths)
                    jac = "/".join(str(_jacobians(res[k])) for k in paths)
                    print(
                        f"{name:18s} {g:4.2f} {holes:5s} {path:7s} "
                        + " ".join(f"{t[k]:8.1f}" for k in paths)
                        + " "
                        + " ".join(f"{t[k] / t['new']:5.1f}" for k in others)
                        + " "
                        + " ".join(f"{c[k]:8.1f}" for k in paths)
                        + f" {its:>12s} {jac:>12s} "
                        + " ".join(f"{dp[k]:8.1e}" for k in others)
                        + flag,
                        flush=True,
                    )
    for path, v in summary.items():
        m = [st.median(a[i] for a in v) for i in range(2 * len(paths))]
        walls = ", ".join(f"{k} {m[i]:.1f} ms (cpu {m[len(paths) + i]:.1f})" for i, k in enumerate(paths))
        ratios = ", ".join(f"{k}/new {m[i + 1] / m[0]:.1f}" for i, k in enumerate(others))
        print(f"median over the {len(v)} {path} solves: {walls}; {ratios}")
    sweeps = {"rod 1-1 10/20/30 N": [{"1-1": t} for t in (10.0, 20.0, 30.0)]}
    sweeps["rod 2-2 5/10/15/30 N"] = [{"2-2": t} for t in (5.0, 10.0, 15.0, 30.0)]
    sweeps["rod 1-1 25 N + rod 2-2 5/10/15 N"] = [{"1-1": 25.0, "2-2": t} for t in (5.0, 10.0, 15.0)]
    print(
        f"\n{'tension sweep (fast path)':34s} {'path':7s} {'warm ms':>8s} {'cold ms':>8s} "
        f"{'it warm':>8s} {'it cold':>8s}"
    )
    for label, ts in sweeps.items():
        for planar in (None, False):
            o = RodsOptions(tension_at=args.tension_at, mu=args.mu, planar=planar)
            loads = [LoadCase(tensions_n=t) for t in ts]
            w = [_timed(lambda: solve_tension_sweep(d, loads, o)) for _ in range(args.repeats)]
            c = [_timed(lambda: [solve_static(d, ld, o) for ld in loads]) for _ in range(args.repeats)]
            iw, ic = sum(r.iterations for r in w[-1][0]), sum(r.iterations for r in c[-1][0])
            print(
                f"{label:34s} {w[-1][0][0].details['path']:7s} {st.median(t[1] for t in w) * 1e3:8.1f} "
                f"{st.median(t[1] for t in c) * 1e3:8.1f} {iw:8d} {ic:8d}",
                flush=True,
            )
    return 0


_COLD = """
import time, warnings
warnings.simplefilter("ignore")
t = time.perf_counter()
from fea_reference.rods import RodsOptions, solve_static
from vp_model import LoadCase, prototype
d = prototype()
t1 = time.perf_counter()
solve_static(d, LoadCase(tensions_n={"1-1": 30.0}))
t2 = time.perf_counter()
solve_static(d, LoadCase(tensions_n={"1-1": 30.0}), RodsOptions(planar=False))
t3 = time.perf_counter()
solve_static(d, LoadCase(tensions_n={"1-2": 20.0}))
t4 = time.perf_counter()
print(f"import {t1 - t:.2f} s, first planar solve {t2 - t1:.2f} s, first spatial solve {t3 - t2:.2f} s, "
      f"then an out-of-plane solve {t4 - t3:.2f} s")
"""


def _cold() -> int:
    import os
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("empty NUMBA_CACHE_DIR (compile)", "same cache again (load)"):
            out = subprocess.run([sys.executable, "-c", _COLD], env=env, capture_output=True, text=True, check=True)
            print(f"{label}: {out.stdout.strip()}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    from fea_reference.rods import RodsOptions, solve_static
    from vp_model import LoadCase, prototype
    from vp_model import solve_static as vp_solve

    ap = argparse.ArgumentParser(prog="python -m validation.bench rods")
    ap.add_argument(
        "--spatial",
        choices=("all", "some", "none"),
        default="some",
        help="run the spatial path too: on every case, on the 30 N cases, or never",
    )
    ap.add_argument("--crosscheck", action="store_true", help="also run the DOP853 cross-check method")
    ap.add_argument("--energy", action="store_true", help="also run the independent energy method (16/32/64)")
    ap.add_argument("--out-of-plane", action="store_true", help="add the spatial cases with their DOP853 check")
    ap.add_argument("--mu", type=float, default=0.0, help="Coulomb friction at the holes")
    ap.add_argument("--tension-at", choices=("actuator", "plate"), default="actuator")
    ap.add_argument("--compare", action="store_true", help="fast vs previous path side by side (issue 25)")
    ap.add_argument("--repeats", type=int, default=5, help="--compare: interleaved repeats per case")
    ap.add_argument(
        "--paths",
        default="new,flat,i26,prev,old",
        help="--compare: the paths timed (flat: new without the planar arcs; old: ~2 s per spatial solve)",
    )
    ap.add_argument("--cold", action="store_true", help="first solve in a fresh process, empty numba cache")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.cold:
        return _cold()
    if args.compare:
        return _compare(args)
    d = prototype()
    solve_static(d, LoadCase(tensions_n={"1-1": 1.0}))  # warm the sparsity caches
    print(
        f"rods reference benchmark on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}; tension_at={args.tension_at}, mu={args.mu}"
    )
    print(
        f"{'case':18s} {'g':>4s} {'holes':5s} {'tip x mm':>9s} {'tip z mm':>9s} {'it':>3s} {'planar s':>8s} "
        f"{'spatial s':>9s} {'|dp| m':>8s} {'ivp |dtip| mm':>13s} {'E64 mm':>8s} {'Erich mm':>8s} "
        f"{'order':>5s} {'vp s':>6s}"
    )
    for name, tens in CASES:
        for g in (9.81, 0.0):
            load = LoadCase(tensions_n=tens, gravity_m_s2=g)
            t = time.perf_counter()
            vp_solve(d, load, contact="paper")
            t_vp = time.perf_counter() - t
            for holes in ("free", "tied"):
                o = RodsOptions(holes=holes, tension_at=args.tension_at, mu=args.mu)
                r = solve_static(d, load, o)
                sp = dp = "-"
                if args.spatial == "all" or (args.spatial == "some" and "30N" in name and holes == "free"):
                    s = solve_static(
                        d, load, RodsOptions(holes=holes, tension_at=args.tension_at, mu=args.mu, planar=False)
                    )
                    sp = f"{s.wall_time_s:9.2f}"
                    dp = f"{np.max(np.abs(s.disk_positions_m - r.disk_positions_m)):8.1e}"
                cc = "-"
                if args.crosscheck:
                    c = solve_static(
                        d, load, RodsOptions(holes=holes, tension_at=args.tension_at, mu=args.mu, method="ivp")
                    )
                    cc = f"{np.linalg.norm(c.tip_position_m - r.tip_position_m) * 1e3:13.1e}"
                e64 = er = eo = "-"
                if args.energy:
                    ref = solve_static(
                        d, load, RodsOptions(holes=holes, tension_at=args.tension_at, mu=args.mu, steps_per_spacing=16)
                    ).tip_position_m
                    a, b, p = _energy_check(d, load, o, ref)
                    e64, er, eo = f"{a:8.1e}", f"{b:8.1e}", f"{p:5.2f}"
                tip = r.tip_position_m * 1e3
                flag = "" if r.converged else "  NOT CONVERGED"
                print(
                    f"{name:18s} {g:4.2f} {holes:5s} {tip[0]:9.3f} {tip[2]:9.3f} {r.iterations:3d} "
                    f"{r.wall_time_s:8.3f} {sp:>9s} {dp:>8s} {cc:>13s} {e64:>8s} {er:>8s} {eo:>5s} {t_vp:6.3f}{flag}",
                    flush=True,
                )
    if args.out_of_plane:
        print(
            f"\n{'case':18s} {'g':>4s} {'holes':5s} {'tip x mm':>9s} {'tip y mm':>9s} {'tip z mm':>9s} "
            f"{'spatial s':>9s} {'ivp |dtip| mm':>13s}"
        )
        for name, tens in OUT_OF_PLANE:
            for g in (9.81, 0.0):
                load = LoadCase(tensions_n=tens, gravity_m_s2=g)
                for holes in ("free", "tied"):
                    o = RodsOptions(holes=holes, tension_at=args.tension_at, mu=args.mu)
                    s = solve_static(d, load, o)
                    c = solve_static(
                        d, load, RodsOptions(holes=holes, tension_at=args.tension_at, mu=args.mu, method="ivp")
                    )
                    tip = s.tip_position_m * 1e3
                    dc = np.linalg.norm(c.tip_position_m - s.tip_position_m) * 1e3
                    print(
                        f"{name:18s} {g:4.2f} {holes:5s} {tip[0]:9.3f} {tip[1]:9.3f} {tip[2]:9.3f} "
                        f"{s.wall_time_s:9.2f} {dc:13.1e}",
                        flush=True,
                    )
    return 0

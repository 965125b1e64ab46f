"""Every performance figure in one table: ``python -m validation.bench all [--repeats N]``.

Today's path (the numpy reference, ``backend="numpy"``) beside the new one (the compiled
kernels, ``backend="numba"``), medians of ``--repeats`` runs measured alternately in one run, and the
ratio (new speed / old speed).  Rows: the right-hand side per call (planar, spatial), the
2.56 s runs (Newmark, RK45 and Radau at rtol 1e-3) as real-time factors, the VP statics and
the whole-process ``vpfea static --case zero-actuation`` (warm bytecode cache).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np


def _median(fn, repeats):
    out, walls = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.bench all", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2.56)
    a = ap.parse_args(argv)
    from vp_model import Friction, Lumping, VPOptions, cached_model, prototype, simulate, solve_static
    from vp_model.backend import numba_importable
    from vp_model.dynamics.system import VPDynamics

    from validation.cases import PAPER_MU_ESTIMATE, get_case

    design = prototype()
    rows = []  # (figure, unit, old, new, higher_is_better, target)

    numba_ok = numba_importable()[0]
    new_backend = "numba" if numba_ok else "numpy"

    def both(fn):
        """(old, new) medians of ``fn(backend)``, alternating backend "numpy" and "numba"."""
        old, new = [], []
        for _ in range(a.repeats):
            for be, acc in (("numpy", old), (new_backend, new)):
                acc.append(fn(be))
        return statistics.median(old), statistics.median(new)

    t_c0 = time.perf_counter()
    model = cached_model(design, 1, Lumping())
    VPDynamics(model, np.zeros(model.frames.n_rods), np.zeros(3), planar=True, backend=new_backend)
    compile_s = 0.0
    if numba_ok:
        from vp_model.kernels import planar as kernels

        compile_s = sum(kernels.compile_seconds().values())
    rng = np.random.default_rng(0)
    for name, mu in (("zero-actuation", 0.0), ("rod11-10N", PAPER_MU_ESTIMATE)):
        load = get_case(name, dynamic=True).load
        X = np.concatenate([rng.normal(size=8) * 0.5, rng.normal(size=8)])

        def per_call_us(method: str, n: int, backend: str):
            s = VPDynamics(
                model,
                load.tension_vector(design),
                load.gravity_vector_m_s2,
                Friction(mu=mu),
                planar=True,
                backend=backend,
            )
            f = getattr(s, method)
            f(0.0, X)
            t0 = time.perf_counter()
            for _ in range(n):
                f(0.0, X)
            return (time.perf_counter() - t0) / n * 1e6

        o, n_ = both(lambda be: per_call_us("rhs", 3000, be))
        rows.append((f"RHS planar, {name} (VPDynamics.rhs: Python dispatch included)", "us/call", o, n_, False, "<= 5"))
        if numba_ok:  # what the compiled loops (Newmark, RK45, Radau) pay per call
            c = get_case(name, dynamic=True)
            per = []
            for _ in range(a.repeats):
                r = simulate(
                    design,
                    c.load,
                    a.t_end,
                    method="RK45",
                    rtol=1e-3,
                    start=c.start,
                    friction=Friction(mu=mu),
                    contact="paper",
                    energy=False,
                    options=VPOptions(backend="numba"),
                )
                per.append(r.wall_time_s / r.nfev * 1e6)
            rows.append(
                (
                    f"RHS planar, {name}: inside the compiled RK45 loop (run wall / nfev, stage arithmetic "
                    "included; old: VPDynamics.rhs on the numpy path)",
                    "us/call",
                    o,
                    statistics.median(per),
                    False,
                    "<= 5",
                )
            )
        o, n_ = both(lambda be: per_call_us("jac", 300, be))
        rows.append((f"Jacobian planar, {name}", "us/call", o, n_, False, ""))
    from vp_model import backend as _backend

    have_numba = _backend.numba_importable()[0]
    for name, mu in (("zero-actuation", 0.0), ("rod11-10N", PAPER_MU_ESTIMATE)):
        T = get_case(name, dynamic=True).load.tension_vector(design)
        g = np.array([0, 0, -9.81])
        sp = VPDynamics(model, T, g, Friction(mu=mu), planar=False, backend="numpy")
        Xs = np.concatenate([rng.normal(size=sp.n) * 0.5, rng.normal(size=sp.n)])
        sp.rhs(0.0, Xs)
        sk = VPDynamics(model, T, g, Friction(mu=mu), planar=False, backend="numba" if have_numba else "numpy")
        if sk.kernel is not None:  # VPDynamics dispatches to the compiled spatial kernel
            new_fn, label = (lambda: sk.rhs(0.0, Xs)), f"RHS spatial, {name}"
        else:
            new_fn, label = (lambda: sp.rhs(0.0, Xs)), f"RHS spatial, {name} (numpy both: no spatial kernel)"
        new_fn()
        w_old = _median(lambda: [sp.rhs(0.0, Xs) for _ in range(300)], a.repeats)[0] / 300 * 1e6
        w_new = _median(lambda: [new_fn() for _ in range(3000)], a.repeats)[0] / 3000 * 1e6
        rows.append((label, "us/call", w_old, w_new, False, "<= 20"))

    for name, mu in (("zero-actuation", 0.0), ("rod11-10N", PAPER_MU_ESTIMATE)):
        c = get_case(name, dynamic=True)
        fr = Friction(mu=mu)
        for method, target in (("newmark", ">= 100" if mu == 0 else ">= 30"), ("RK45", ">= 2"), ("Radau", ">= 1")):

            def run(backend):
                r = simulate(
                    design,
                    c.load,
                    a.t_end,
                    method=method,
                    rtol=1e-3,
                    start=c.start,
                    friction=fr,
                    contact="paper",
                    energy=False,
                    options=VPOptions(backend=backend),
                )
                return a.t_end / r.wall_time_s

            reps = a.repeats
            o, n_ = both(run) if reps else (0, 0)
            rows.append((f"{method} rtol 1e-3, {name}", "x real time", o, n_, True, target))
            if method in ("RK45", "Radau") and reps and numba_ok:
                # the step loop's own share: solve_ivp around the compiled RHS (old) vs the loop compiled too
                from vp_model.kernels import ivp as kernels_ivp

                keep = kernels_ivp.supported
                ivp_old, ivp_new = [], []
                for _ in range(reps):
                    kernels_ivp.supported = lambda *x: False
                    try:
                        ivp_old.append(run("numba"))
                    finally:
                        kernels_ivp.supported = keep
                    ivp_new.append(run("numba"))
                rows.append(
                    (
                        f"{method} rtol 1e-3, {name}: solve_ivp + compiled RHS -> compiled loop",
                        "x real time",
                        statistics.median(ivp_old),
                        statistics.median(ivp_new),
                        True,
                        target,
                    )
                )

    for name, mu, target in (("zero-actuation", 0.0, "<= 0.2"), ("rod22-30N", PAPER_MU_ESTIMATE, "<= 1")):
        load = get_case(name).load
        opts = {
            old_new: VPOptions(contact="paper", friction=Friction(mu=mu), backend=be)
            for old_new, be in (("old", "numpy"), ("new", "numba" if have_numba else "numpy"))
        }
        for o_ in opts.values():  # warm the model and kernel caches
            solve_static(design, load, o_)
        times = {"old": [], "new": []}
        for _ in range(a.repeats):  # the numpy and compiled paths alternately, side by side
            for key, acc in times.items():
                acc.append(_median(lambda: solve_static(design, load, opts[key]), 30)[0] * 1e3)
        rows.append(
            (
                f"VP statics {name}",
                "ms",
                statistics.median(times["old"]),
                statistics.median(times["new"]),
                False,
                target,
            )
        )

    import os

    def cli(env):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "validation.cli", "static", "--case", "zero-actuation", "--json"],
            check=True,
            capture_output=True,
            env=env,
        )
        return time.perf_counter() - t0

    # warm: the bytecode (.pyc) written by the first run is read by the next ones; with
    # PYTHONDONTWRITEBYTECODE set (as on some CI machines) every run compiles the sources again
    warm = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    nopyc = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    cli(warm)
    w = statistics.median(cli(warm) for _ in range(max(3, a.repeats)))
    rows.append(
        (
            "vpfea static --case zero-actuation, whole process, warm .pyc (old: issue figure)",
            "s",
            1.2,
            w,
            False,
            "< 0.4",
        )
    )
    w = statistics.median(cli(nopyc) for _ in range(max(3, a.repeats)))
    rows.append(("the same, PYTHONDONTWRITEBYTECODE=1 (sources compiled every run)", "s", 1.2, w, False, "< 0.4"))

    if have_numba:
        from vp_model.kernels import spatial as kernels_spatial
        from vp_model.kernels import static as kernels_static

        compile_s += sum(kernels_static.compile_seconds().values()) + sum(kernels_spatial.compile_seconds().values())
    print(
        f"performance figures, medians of {a.repeats} (shared 2-core machine; old = numpy path, new = compiled "
        f"kernels; ratio = new speed / old speed); kernels' first calls this process {compile_s:.2f} s "
        f"(compile or on-disk cache load)"
    )
    print("| figure | unit | old | new | ratio | target |")
    print("|---|---|---|---|---|---|")
    for fig, unit, o, n_, hib, tgt in rows:
        ratio = (n_ / o) if hib else (o / n_)
        print(f"| {fig} | {unit} | {o:.4g} | {n_:.4g} | {ratio:.2f}x | {tgt} |")
    print(f"(total {time.perf_counter() - t_c0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

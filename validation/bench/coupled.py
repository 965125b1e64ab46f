"""Benchmark of the coupled VP contact against the paper's contact and the literal path.

``python -m validation.bench coupled [--repeat N] [--literal-repeat M] [--dynamics]
[--dyn-t-end S] [--no-static]`` prints, per case (planar and spatial, frictionless, gravity
9.81), the median static solve time of the coupled contact (tied and free holes; compiled
residual, and the free-hole solve on the numpy path beside it; the previous path (Newton in
Python on the compiled residual, :func:`vp_model.coupled.statics.fast_planar` off) below it
with the ratio; the tied holes' start against the continuum estimate before it, alternating, below
that), of the paper contact (``contact_method="direct"``) and of the paper-literal
transcription (:mod:`vp_model.statics.literal`), measured side by side in one run, with Newton
iterations and unknowns.  ``--dynamics``: the 2.56 s rod 1-1 10 N Newmark run (gravity 9.81,
energy off) with the coupled contact (tied, free; mu 0 and 0.22): the monolithic step of
:mod:`vp_model.coupled.newmark` (its compiled chunks, the default, and its Python loop) beside the
nested path (``monolithic(False)``) in one run, the compiled chunks' previous path
(:func:`vp_model.coupled.newmark_refresh.set_fast` ``(False)``: the numpy refresh, complex
residual lanes, Python attempts, the nested attempt at every halving level) timed interleaved
with the default, the
paper contact beside them and 0.5 s of the coupled numpy path: CPU and wall seconds (medians),
simulated / CPU seconds, Newton iterations, Jacobian refreshes, the tip x at the end and its
difference from the nested path (on a shared machine the CPU time is the steadier figure).
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np

from validation.metrics import median_timed

CASES = (
    ("rod11-30N", {"1-1": 30.0}, "planar"),
    ("rod22-30N", {"2-2": 30.0}, "planar"),
    ("rod11-25N-rod22-15N", {"1-1": 25.0, "2-2": 15.0}, "planar"),
    ("rod21-10N", {"2-1": 10.0}, "spatial"),
    ("rod12-30N", {"1-2": 30.0}, "spatial"),
    ("rod12-25N-rod21-10N", {"1-2": 25.0, "2-1": 10.0}, "spatial"),
)


def main(argv: list[str] | None = None) -> int:
    from vp_model import LoadCase, Lumping, VPOptions, prototype, solve_static
    from vp_model.coupled.statics import fast_planar
    from vp_model.statics.literal import solve_static_literal

    ap = argparse.ArgumentParser(prog="python -m validation.bench coupled")
    ap.add_argument("--repeat", type=int, default=20, help="timed repetitions of the coupled and paper paths")
    ap.add_argument("--literal-repeat", type=int, default=1, help="timed repetitions of the literal path")
    ap.add_argument("--no-literal", action="store_true", help="skip the (slow) literal path")
    ap.add_argument("--dynamics", action="store_true", help="also time the 2.56 s rod 1-1 10 N simulation")
    ap.add_argument("--dyn-repeat", type=int, default=3, help="timed repetitions of each dynamics run")
    ap.add_argument("--dyn-t-end", type=float, default=2.56, help="simulated seconds of the dynamics runs")
    ap.add_argument("--no-static", action="store_true", help="skip the static table")
    args = ap.parse_args(argv)

    from vp_model import backend

    # the compiled paths (backend numba where numba is importable), the numpy path beside them
    fast = "numba" if backend.numba_importable()[0] else "numpy"
    design = prototype()
    lump = Lumping(mass="geometry", inertia="geometry", wire="tributary")
    print(
        f"coupled VP contact benchmark on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}; gravity 9.81, mu 0, 1 subsegment"
    )
    print(
        f"{'case':22s} {'path':8s} {'tied ms':>8s} {'it':>3s} {'free ms':>8s} {'it':>3s} {'n':>4s} "
        f"{'free numpy':>10s} {'ratio':>6s} {'paper ms':>9s} {'it':>3s} {'literal ms':>11s}"
    )
    for name, ten, kind in () if args.no_static else CASES:
        load = LoadCase(tensions_n=ten, gravity_m_s2=9.81)
        row, prev = [], []
        for holes in ("tied", "free"):
            o = VPOptions(contact="coupled", holes=holes, lumping=lump, backend=fast)
            for on, dest in ((False, prev), (True, row)):  # previous path, then the compiled Newton
                fast_planar(on)
                solve_static(design, load, o)  # warm the caches
                r, t, _ = median_timed(lambda: solve_static(design, load, o), args.repeat)
                dest.append((t, r))
        o = VPOptions(contact="coupled", holes="free", lumping=lump, backend="numpy")  # the numpy path
        _, tn, _ = median_timed(lambda: solve_static(design, load, o), max(1, args.repeat // 4))
        op = VPOptions(contact="paper", lumping=lump, contact_method="direct", backend=fast)
        solve_static(design, load, op)
        rp, tp, _ = median_timed(lambda: solve_static(design, load, op), args.repeat)
        if args.no_literal:
            lit = "-"
        else:
            rl, tl, _ = median_timed(lambda: solve_static_literal(design, load, lumping=lump), args.literal_repeat)
            lit = f"{tl * 1e3:11.0f}"
        flag = "" if all(r.converged for _, r in row) else "  (coupled not converged!)"
        print(
            f"{name:22s} {kind:8s} {row[0][0] * 1e3:8.2f} {row[0][1].iterations:3d} {row[1][0] * 1e3:8.2f} "
            f"{row[1][1].iterations:3d} {row[1][1].dofs:4d} {tn * 1e3:10.1f} {tn / row[1][0]:6.1f} "
            f"{tp * 1e3:9.2f} {rp.iterations:3d} {lit:>11s}{flag}",
            flush=True,
        )
        print(
            f"{'':22s} {'previous':8s} {prev[0][0] * 1e3:8.2f} {'':3s} {prev[1][0] * 1e3:8.2f} {'':3s} {'':4s} "
            f"{'x' + format(prev[0][0] / row[0][0], '.1f') + ' / x' + format(prev[1][0] / row[1][0], '.1f'):>17s}"
            "  (previous path: Newton in Python; ratio previous / compiled, tied / free)",
            flush=True,
        )
        _start_row(design, load, VPOptions(contact="coupled", holes="tied", lumping=lump, backend=fast), args.repeat)
    if args.dynamics:
        _dynamics(design, args.dyn_repeat, args.dyn_t_end)
    return 0


def _start_row(design, load, opts, repeat: int) -> None:
    """The tied holes' start (:func:`vp_model.coupled.start.tied_start`, with its chord steps,
    :meth:`vp_model.kernels.coupled_fast.PlanarCoupledFast.newton`) against the continuum estimate
    before it (``TIED_START`` off: no chord steps), timed alternating in this process: medians,
    Newton iterations, the largest disk-position difference."""
    import time

    from vp_model import solve_static
    from vp_model.coupled.statics import TIED_START

    times, res = {False: [], True: []}, {}
    try:
        for on in (False, True):
            TIED_START["on"] = on
            res[on] = solve_static(design, load, opts)
        for _ in range(repeat):
            for on in (False, True):
                TIED_START["on"] = on
                t0 = time.perf_counter()
                solve_static(design, load, opts)
                times[on].append(time.perf_counter() - t0)
    finally:
        TIED_START["on"] = True
    old, new = (float(np.median(times[k])) for k in (False, True))
    d = float(np.max(np.abs(np.asarray(res[True].disk_positions_m) - np.asarray(res[False].disk_positions_m))))
    print(
        f"{'':22s} {'start':8s} tied: {old * 1e3:.2f} ms ({res[False].iterations} it) from the continuum estimate, "
        f"{new * 1e3:.2f} ms ({res[True].iterations} it) from the tied start, x{old / new:.2f} (alternating); "
        f"disks {d:.1e} m apart",
        flush=True,
    )


def _dynamics(design, repeat: int, t_end: float = 2.56) -> None:
    """The 2.56 s rod 1-1 10 N Newmark run (gravity 9.81, energy=False, the issue's case): the
    coupled contact (tied, free; mu 0 and 0.22) with the monolithic step
    (:mod:`vp_model.coupled.newmark`) beside the nested path (``monolithic(False)``: the rods solved
    inside every right-hand side) in one run, then the paper contact and 0.5 s of the coupled
    numpy path; CPU and wall seconds (medians), simulated / CPU seconds (the real-time factor:
    > 1 is faster than real time), Newton iterations and Jacobian refreshes, the tip x at the end
    and the monolithic path's difference from the nested one."""
    import time

    from vp_model import LoadCase, VPOptions, backend, simulate
    from vp_model.blas_threads import set_threads
    from vp_model.contact import Friction
    from vp_model.coupled.newmark import compiled, monolithic
    from vp_model.coupled.newmark_refresh import set_fast

    set_threads(1)
    fast = "numba" if backend.numba_importable()[0] else "numpy"
    load = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)

    def run(opts, t_end, reps):
        simulate(design, load, 0.01, options=opts, method="newmark", energy=False)  # warm
        walls, cpus = [], []
        for _ in range(reps):
            c0, t0 = time.process_time(), time.perf_counter()
            res = simulate(design, load, t_end, options=opts, method="newmark", energy=False)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        return float(np.median(walls)), float(np.median(cpus)), res

    def interleaved(opts, t_end, reps, apply, keys):
        """Runs under each setting of ``keys`` (``apply(key)`` sets it; the last key is the default,
        set again at the end), each warmed first, then interleaved: {key: (wall, cpu, res)}."""
        times = {k: ([], []) for k in keys}
        res = {}
        try:
            for k in keys:  # warm each (the nested fallback's kernels too)
                apply(k)
                simulate(design, load, 0.01, options=opts, method="newmark", energy=False)
            for _ in range(reps):
                for k in keys:
                    apply(k)
                    c0, t0 = time.process_time(), time.perf_counter()
                    res[k] = simulate(design, load, t_end, options=opts, method="newmark", energy=False)
                    times[k][0].append(time.perf_counter() - t0)
                    times[k][1].append(time.process_time() - c0)
        finally:
            apply(keys[-1])
        return {k: (float(np.median(w)), float(np.median(c)), res[k]) for k, (w, c) in times.items()}

    def run_ab(opts, t_end, reps):
        """The compiled chunks' previous path and the default: {on: (wall, cpu, res)}."""
        return interleaved(opts, t_end, reps, set_fast, (False, True))

    def run_budget(opts, t_end, reps):
        """The frictionless step's Newton budget (:data:`vp_model.coupled.newmark.MAX_NEWTON`,
        ``REFRESH_ITERATIONS``) against the previous 8 / 8: {budget: (wall, cpu, res)}."""
        from vp_model.coupled import newmark as nm

        def apply(b):
            nm.MAX_NEWTON, nm.REFRESH_ITERATIONS = b

        return interleaved(opts, t_end, reps, apply, ((8, 8), (nm.MAX_NEWTON, nm.REFRESH_ITERATIONS)))

    print(
        f"\ndynamics: rod 1-1 10 N, gravity 9.81, trapezoidal Newmark, energy=False, medians of {repeat} "
        f"({platform.machine()}, {os.cpu_count()} cores, BLAS 1 thread)"
    )
    print(
        f"{'path':53s} {'sim s':>5s} {'cpu s':>6s} {'wall s':>6s} {'sim/cpu':>7s} {'newton':>6s} {'jac':>4s} "
        f"{'steps':>5s} {'halv':>4s} {'tip x mm':>9s} {'d tip mm':>9s}"
    )

    def row(name, w, c, res, t, ref=None):
        i = res.details["integrator"]
        tip = res.disk_positions_m[-1, -1, 0] * 1e3
        d = "" if ref is None else f"{tip - ref:9.2e}"
        print(
            f"{name:53s} {t:5.2f} {c:6.3f} {w:6.3f} {t / c:7.2f} {i['newton_iterations']:6d} "
            f"{i['jacobian_refreshes']:4d} {res.steps:5d} {i['step_halvings']:4d} {tip:9.4f} {d:>9s}",
            flush=True,
        )
        return tip

    try:
        for mu in (0.0, 0.22):
            for holes in ("tied", "free"):
                o = VPOptions(contact="coupled", holes=holes, backend=fast, friction=Friction(mu=mu))
                monolithic(False)
                w, c, res = run(o, t_end, repeat)
                ref = row(f"coupled {holes} mu {mu:g}, nested", w, c, res, t_end)
                monolithic(True)
                compiled(False)  # the Python loop
                w2, c2, res2 = run(o, t_end, repeat)
                step = res2.details["integrator"].get("coupled_step")
                row(f"coupled {holes} mu {mu:g}, {step}", w2, c2, res2, t_end, ref)
                compiled(True)
                ab = run_ab(o, t_end, repeat)
                for on, label in ((False, "compiled, previous"), (True, "compiled")):
                    w3, c3, res3 = ab[on]
                    row(f"coupled {holes} mu {mu:g}, {step}, {label}", w3, c3, res3, t_end, ref)
                print(
                    f"{'':53s} x{c / c2:.1f} / x{c / ab[False][1]:.1f} / x{c / ab[True][1]:.1f} CPU (nested / "
                    f"monolithic: Python, compiled previous, compiled); previous / compiled "
                    f"x{ab[False][1] / ab[True][1]:.2f}",
                    flush=True,
                )
                if mu == 0:  # the frictionless step's Newton budget against the previous one
                    bud = run_budget(o, t_end, repeat)
                    (b0, r0), (b1, r1) = bud.items()
                    for b, (w4, c4, res4) in bud.items():
                        row(f"coupled {holes} mu 0, {step}, compiled, budget {b[0]} / {b[1]}", w4, c4, res4, t_end, ref)
                    print(
                        f"{'':53s} budget {b0[0]} / {b0[1]} -> {b1[0]} / {b1[1]}: x{r0[1] / r1[1]:.2f} CPU", flush=True
                    )
    finally:
        monolithic(True)
        compiled(True)  # the defaults
    w, c, res = run(VPOptions(contact="paper", contact_method="direct", backend=fast), t_end, repeat)
    row("paper contact (direct)", w, c, res, t_end)
    w, c, res = run(VPOptions(contact="coupled", holes="tied", backend="numpy"), 0.5, 1)
    row("coupled tied, numpy path (nested)", w, c, res, 0.5)

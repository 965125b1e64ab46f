"""Benchmark of the coupled VP contact against the paper's contact and the literal path.

``python -m validation.bench coupled [--repeat N] [--literal-repeat M] [--dynamics]
[--dyn-t-end S] [--no-static]`` prints, per case (planar and spatial, frictionless, gravity
9.81), the median static solve time of the coupled contact (tied and free holes; compiled
residual, and the free-hole solve on the numpy path beside it; the previous path (Newton in
Python on the compiled residual, :func:`vp_model.coupled.statics.fast_planar` off) below it
with the ratio), of the paper contact (``contact_method="direct"``) and of the paper-literal
transcription (:mod:`vp_model.statics.literal`), measured side by side in one run, with Newton
iterations and unknowns.  ``--dynamics``: the 2.56 s rod 1-1 10 N Newmark run with the coupled
contact (tied, free; mu 0 and 0.22; the compiled kernels, the same with the chord's rod blocks
fixed (before the Broyden update of :func:`vp_model.kernels.coupled_chord.chord_broyden`) and the
previous path side by side),
the paper contact beside it and 0.5 s of the coupled numpy path: wall and CPU seconds and the
real-time factor (wall / simulated time; on a shared machine the CPU time is the steadier
figure).
"""

from __future__ import annotations

import argparse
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
    if args.dynamics:
        _dynamics(design, args.dyn_repeat, args.dyn_t_end)
    return 0


def _dynamics(design, repeat: int, t_end: float = 2.56) -> None:
    """The 2.56 s rod 1-1 10 N Newmark run: coupled contact (tied, free) with the compiled
    kernels, beside the paper contact and the coupled numpy path (0.5 s of it: the numpy path
    is slow); wall and CPU seconds (medians), real-time factor = wall / simulated time."""
    import time

    from vp_model import LoadCase, VPOptions, backend, simulate

    fast = "numba" if backend.numba_importable()[0] else "numpy"
    load = LoadCase(tensions_n={"1-1": 10.0})

    def run(opts, t_end, reps):
        simulate(design, load, 0.01, options=opts, method="newmark", energy=False)  # warm
        walls, cpus = [], []
        for _ in range(reps):
            c0, t0 = time.process_time(), time.perf_counter()
            res = simulate(design, load, t_end, options=opts, method="newmark")
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        return float(np.median(walls)), float(np.median(cpus)), res

    from vp_model.coupled.statics import fast_planar

    fast_planar(True)
    print(f"\ndynamics: rod 1-1 10 N, trapezoidal Newmark, medians of {repeat}")
    print(
        f"{'path':38s} {'sim s':>6s} {'wall s':>7s} {'cpu s':>6s} {'wall/sim':>9s} {'steps':>6s} {'halv':>5s} tip x mm"
    )
    from vp_model.contact import Friction

    rows = []
    for mu in (0.0, 0.22):
        for holes in ("tied", "free"):
            o = VPOptions(contact="coupled", holes=holes, backend=fast, friction=Friction(mu=mu))
            rows += [(f"coupled {holes} mu {mu:g}, previous path", o, t_end, repeat, False)]
            rows += [(f"coupled {holes} mu {mu:g}, fixed rod blocks", o, t_end, repeat, "fixed")]
            rows += [(f"coupled {holes} mu {mu:g}, compiled", o, t_end, repeat, True)]
    o = VPOptions(contact="paper", contact_method="direct", backend=fast)
    rows.append(("paper contact (direct)", o, t_end, repeat, True))
    from vp_model.coupled.condensed_rods import broyden_chord

    for name, o, t_end, reps, on in rows:
        fast_planar(bool(on))  # "fixed": the compiled path with the chord's blocks not updated (before Broyden)
        broyden_chord(on != "fixed")
        w, c, res = run(o, t_end, reps)
        i = res.details["integrator"]
        print(
            f"{name:38s} {t_end:6.2f} {w:7.2f} {c:6.2f} {w / t_end:9.2f} {res.steps:6d} {i['step_halvings']:5d} "
            f"{res.disk_positions_m[-1, -1, 0] * 1e3:8.3f}",
            flush=True,
        )
    fast_planar(True)
    broyden_chord(True)
    w, c, res = run(VPOptions(contact="coupled", holes="tied", backend="numpy"), 0.5, 1)
    print(
        f"{'coupled tied, numpy path':34s} {0.5:6.2f} {w:7.2f} {c:6.2f} {w / 0.5:9.2f} {res.steps:6d} "
        f"{res.details['integrator']['step_halvings']:5d} {res.disk_positions_m[-1, -1, 0] * 1e3:8.3f}"
    )

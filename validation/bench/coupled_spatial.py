"""Benchmark of the compiled spatial coupled contact (with the core's twist) beside its numpy path.

``python -m validation.bench coupled_spatial [--repeat N] [--numpy-repeat M] [--modes 1,4]``
prints, measured side by side in one run (medians), per spatial paper case (tied and free
holes, gravity 9.81, ``VPOptions(contact="coupled")``, torsion on as by default):

* the static solve on the compiled path (:mod:`vp_model.kernels.coupled_spatial`) and on the
  numpy path (``backend="numpy"``), Newton iterations, unknowns, the ratio, and the largest
  difference of the disk positions between the two;
* one residual-and-Jacobian evaluation (straight core, concentric rods) on both paths, and one
  Newton step: the compiled block elimination (:func:`vp_model.kernels.coupled_spatial_step.block_step`)
  beside numpy's batched LAPACK solve (:meth:`vp_model.coupled.blocks.BlockArrow.newton_step_numpy`);
* with ``--modes``: :func:`vp_model.solve_modes` (coupled, rod 2-2 30 N) at the given
  subsegments on both paths;

and the machine (platform, cores, load) and the kernels' first-call seconds in this process
(compile or on-disk cache load; a cold compile: run with ``NUMBA_CACHE_DIR=$(mktemp -d)``), wall
and this process's CPU seconds (on a loaded machine the CPU seconds are the comparable number).
OpenBLAS runs one thread (``--blas-threads``, as the ``vpfea`` command sets it,
:mod:`vp_model.blas_threads`): its spinning threads cost far more than they give on a busy
2-core machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from validation.metrics import median_timed

CASES = (
    ("rod21-10N", {"2-1": 10.0}),
    ("rod12-30N", {"1-2": 30.0}),
    ("rod12-25N-rod21-10N", {"1-2": 25.0, "2-1": 10.0}),
)


def _machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"{platform.platform()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {load:.1f}; Python {platform.python_version()}, numpy {np.__version__}"
    )


def main(argv: list[str] | None = None) -> int:
    from vp_model import LoadCase, Lumping, VPOptions, backend, prototype, solve_static
    from vp_model.coupled.statics import concentric_rods, coupled_system
    from vp_model.loadcase import bind

    ap = argparse.ArgumentParser(prog="python -m validation.bench coupled_spatial")
    ap.add_argument("--repeat", type=int, default=20, help="timed repetitions of the compiled path")
    ap.add_argument("--numpy-repeat", type=int, default=5, help="timed repetitions of the numpy path")
    ap.add_argument("--modes", default="1", help="subsegments of the modes rows, comma separated ('' none)")
    ap.add_argument("--blas-threads", type=int, default=1, help="OpenBLAS threads (default 1)")
    args = ap.parse_args(argv)
    from vp_model.blas_threads import set_threads

    set_threads(args.blas_threads)
    if not backend.numba_importable()[0]:
        print("numba is not importable: nothing compiled to compare")
        return 0
    design = prototype()
    lump = Lumping(mass="geometry", inertia="geometry", wire="tributary")
    t0, c0 = time.perf_counter(), time.process_time()
    from vp_model.kernels import coupled_spatial as ks

    print(f"coupled spatial benchmark on {_machine()}, {args.blas_threads} OpenBLAS thread(s)")
    first: dict = {}
    print(f"{'case':22s} {'holes':5s} {'compiled ms':>11s} {'numpy ms':>9s} {'ratio':>6s} {'it':>3s} {'n':>4s} "
          f"{'J ms':>6s} {'J numpy':>8s} {'ratio':>6s} {'step ms':>7s} {'numpy':>6s} {'max |dp| m':>10s}")  # fmt: skip
    for name, ten in CASES:
        load = LoadCase(tensions_n=ten, gravity_m_s2=9.81)
        for holes in ("tied", "free"):
            o = VPOptions(contact="coupled", holes=holes, lumping=lump, backend="numba")
            on = VPOptions(contact="coupled", holes=holes, lumping=lump, backend="numpy")
            solve_static(design, load, o)  # warm (compile or load)
            if not first:
                first.update(wall=time.perf_counter() - t0, cpu=time.process_time() - c0)
            r, t, _ = median_timed(lambda: solve_static(design, load, o), args.repeat)
            rn, tn, _ = median_timed(lambda: solve_static(design, load, on), args.numpy_repeat)
            s, sn = coupled_system(design, o, False), coupled_system(design, on, False)
            x = concentric_rods(s, np.zeros((s.S, 2)))  # straight core, rods concentric
            bound = bind(load, design)
            tb, g = s.backbone_tensions(bound.tensions), np.asarray(bound.gravity, dtype=float)
            _, tj, _ = median_timed(lambda: s.residual_and_jacobian(x, tb, g), args.repeat)
            _, tjn, _ = median_timed(lambda: sn.residual_and_jacobian(x, tb, g), args.numpy_repeat)
            rr, JJ = s.residual_and_jacobian(x, tb, g)
            _, ts, _ = median_timed(lambda: s.kernel().newton_step(JJ, rr), args.repeat)
            _, tsn, _ = median_timed(lambda: s.newton_step_numpy(JJ, rr), args.repeat)
            dp = float(np.max(np.abs(r.disk_positions_m - rn.disk_positions_m)))
            flag = "" if r.converged and rn.converged and r.backend["ran"] == "numba" else "  (!)"
            print(
                f"{name:22s} {holes:5s} {t * 1e3:11.2f} {tn * 1e3:9.1f} {tn / t:6.1f} {r.iterations:3d} {r.dofs:4d} "
                f"{tj * 1e3:6.2f} {tjn * 1e3:8.2f} {tjn / tj:6.1f} {ts * 1e3:7.2f} {tsn * 1e3:6.2f} {dp:10.1e}{flag}",
                flush=True,
            )
    for ns in [int(v) for v in args.modes.split(",") if v.strip()]:
        _modes(design, ns, max(1, args.repeat // 4), max(1, args.numpy_repeat // 2))
    print(f"\nfirst calls in this process (s, compile or cache load): {ks.compile_seconds()}")
    print(f"first compiled solve (compile or load, solve): wall {first['wall']:.1f} s, CPU {first['cpu']:.1f} s")
    print(f"benchmark wall {time.perf_counter() - t0:.1f} s")
    return 0


def _modes(design, ns: int, reps: int, reps_numpy: int) -> None:
    from vp_model import LoadCase, VPOptions, solve_modes

    load = LoadCase(tensions_n={"2-2": 30.0})
    o, on = VPOptions(subsegments=ns, backend="numba"), VPOptions(subsegments=ns, backend="numpy")
    solve_modes(design, load, 6, o)
    r, t, _ = median_timed(lambda: solve_modes(design, load, 6, o), reps)
    rn, tn, _ = median_timed(lambda: solve_modes(design, load, 6, on), reps_numpy)
    df = float(np.max(np.abs(r.frequencies_hz - rn.frequencies_hz)))
    print(
        f"modes rod22-30N, {ns} subsegment(s): compiled {t * 1e3:.1f} ms, numpy {tn * 1e3:.1f} ms, ratio "
        f"{tn / t:.1f}; f1 {r.frequencies_hz[0]:.4f} Hz, max |df| {df:.1e} Hz",
        flush=True,
    )


if __name__ == "__main__":
    raise SystemExit(main())

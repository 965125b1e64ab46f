"""Benchmark of the VP statics: compiled kernel, numpy reference path and paper-literal transcription.

``python -m validation.bench statics [--repeat N] [--literal-repeat M] [--processes P]`` prints

* for the zero-actuation case, rods 1-1 / 2-2 at 30 N with friction (planar) and rod 1-2 at
  10 N with friction (both bending planes): the median solve time
  of the numpy path (``VPOptions(backend="numpy")``) and of the compiled static kernel
  (``backend="numba"``), measured alternately in one run, their ratio and the issue-13 target, Newton
  iterations, the largest disk-position difference kernel - numpy, and the paper-literal
  transcription's time, function evaluations and distance;
* the static kernel's first-call time in a fresh process (numba import and compile with an
  empty ``NUMBA_CACHE_DIR``: cold; loading that cache: warm);
* the whole-process wall time of ``vpfea static --case zero-actuation`` (default coupled
  contact, and ``--contact-model paper`` with ``VPFEA_BACKEND=numpy``, ``numba`` with a cold
  and a warm kernel cache, and unset = auto).  ``--processes 0`` skips the subprocess timings.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

from validation.metrics import median_timed

TARGETS_MS = {"zero-actuation": 0.2, "rod22-30N": 1.0}


def _median_time(fn, repeat: int):
    out, median, _ = median_timed(fn, repeat)
    return median, out


def _alternate(fns: dict, repeat: int):
    """Medians of the callables in ``fns`` (name -> (setup, fn)), measured in alternating blocks."""
    times = {k: [] for k in fns}
    outs = {}
    block = max(1, repeat // 10)
    done = 0
    while done < repeat:
        n = min(block, repeat - done)
        for k, (setup, fn) in fns.items():
            setup()
            for _ in range(n):
                t0 = time.perf_counter()
                outs[k] = fn()
                times[k].append(time.perf_counter() - t0)
        done += n
    return {k: statistics.median(v) for k, v in times.items()}, outs


_FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from vp_model import Friction, Lumping, cached_model, prototype
from vp_model.kernels import static as ks
fr = cached_model(prototype(), 1, Lumping()).frames
t1 = time.perf_counter()
ks.StaticKernel(fr, Friction(mu=0.22))
t2 = time.perf_counter()
from vp_model.kernels import jit
st = jit.status(["static_newton.newton"])["static_newton.newton"]
print(t2 - t1, sum(ks.compile_seconds().values()), st)
"""


def _first_call(env) -> tuple[float, float, str]:
    """(StaticKernel() seconds, first kernel calls' seconds, "compiled" or "loaded") in a fresh process."""
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    return float(out[0]), float(out[1]), out[2]


def _process(args, env) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "validation.cli", "static", "--case", "zero-actuation", "--json", *args],
        env=env,
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    from vp_model import Friction, VPOptions, backend, prototype, solve_static
    from vp_model.statics.literal import solve_static_literal

    from validation.cases import PAPER_MU_ESTIMATE, get_case

    ap = argparse.ArgumentParser(prog="python -m validation.bench statics")
    ap.add_argument("--repeat", type=int, default=50, help="timed repetitions of the kernel and numpy paths")
    ap.add_argument("--literal-repeat", type=int, default=3, help="timed repetitions of the literal path")
    ap.add_argument(
        "--processes",
        type=int,
        default=3,
        help="repetitions of the warm whole-process timings (0: skip the subprocess timings)",
    )
    ap.add_argument("--mu", type=float, default=PAPER_MU_ESTIMATE, help="friction coefficient")
    args = ap.parse_args(argv)

    from vp_model import LoadCase

    design = prototype()
    cases = [("zero-actuation", 0.0), ("rod11-30N", args.mu), ("rod22-30N", args.mu), ("rod12-10N (spatial)", args.mu)]
    extra = {"rod12-10N (spatial)": LoadCase(tensions_n={"1-2": 10.0}, name="rod 1-2 pulled with 10 N")}
    have_kernel, why_not = backend.numba_importable()
    print(
        f"VP statics benchmark on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}; medians of {args.repeat} "
        f"(numpy/kernel alternating in blocks), literal of {args.literal_repeat}; paper contact, default "
        f"VPOptions (regularisation 1e-3)"
    )
    if not have_kernel:
        print(f"(no compiled kernel: {why_not})")
    print(
        "| case | mu | numpy ms | kernel ms | ratio | target ms | iters | max dp kernel-numpy (m) "
        "| literal ms | nfev | literal/kernel | max dp literal (m) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, mu in cases:
        load = extra[name] if name in extra else get_case(name).load
        fr = Friction(mu=mu)
        opts = VPOptions(contact="paper", friction=fr)

        def run(be, opts=opts, load=load):
            o = replace(opts, backend=be)
            return lambda: solve_static(design, load, o)

        fns = {"numpy": (lambda: None, run("numpy"))}
        if have_kernel:
            fns["kernel"] = (lambda: None, run("numba"))
        for setup, fn in fns.values():  # warm the model and kernel caches
            setup()
            fn()
        med, outs = _alternate(fns, args.repeat)
        t_np, r_np = med["numpy"], outs["numpy"]
        t_k, r_k = med.get("kernel", float("nan")), outs.get("kernel", r_np)
        t_lit, r_lit = _median_time(lambda: solve_static_literal(design, load, friction=fr), args.literal_repeat)
        dk = float(np.max(np.abs(r_k.disk_positions_m - r_np.disk_positions_m)))
        dl = float(np.max(np.abs(r_k.disk_positions_m - r_lit.disk_positions_m)))
        flag = "".join(
            f" ({k} not converged!)"
            for k, r in (("numpy", r_np), ("kernel", r_k), ("literal", r_lit))
            if not r.converged
        )
        tgt = TARGETS_MS.get(name)
        print(
            f"| {name} | {mu:.2f} | {t_np * 1e3:.3f} | {t_k * 1e3:.3f} | {t_np / t_k:.1f}x | "
            f"{f'<= {tgt:g}' if tgt else ''} | {r_k.iterations} | {dk:.1e} | {t_lit * 1e3:.1f} | "
            f"{r_lit.iterations} | {t_lit / t_k:.0f}x | {dl:.1e}{flag} |"
        )

    if args.processes <= 0:
        return 0
    base = {k: v for k, v in os.environ.items() if k not in ("VPFEA_BACKEND", "VPFEA_KERNELS")}
    with tempfile.TemporaryDirectory() as tmp:
        if have_kernel:
            env = dict(base, NUMBA_CACHE_DIR=os.path.join(tmp, "first"))
            cold = _first_call(env)
            warm = _first_call(env)
            print(
                f"static kernel first call in a fresh process (StaticKernel(): numba import + compile or cache "
                f"load): cold cache {cold[0]:.2f} s (kernels {cold[1]:.2f} s, {cold[2]}), warm cache "
                f"{warm[0]:.2f} s (kernels {warm[1]:.2f} s, {warm[2]})"
            )
        print("| vpfea static --case zero-actuation, whole process | s |")
        print("|---|---|")
        cli_cache = os.path.join(tmp, "cli")
        rows = [
            ("default (coupled contact)", [], dict(base, NUMBA_CACHE_DIR=cli_cache), False),
            (
                "--contact-model paper, VPFEA_BACKEND=numpy",
                ["--contact-model", "paper"],
                dict(base, VPFEA_BACKEND="numpy"),
                False,
            ),
        ]
        if have_kernel:
            rows.append(
                (
                    "--contact-model paper, VPFEA_BACKEND=numba",
                    ["--contact-model", "paper"],
                    dict(base, VPFEA_BACKEND="numba", NUMBA_CACHE_DIR=cli_cache),
                    True,
                )
            )
        rows.append(
            (
                "--contact-model paper, VPFEA_BACKEND unset (auto: numba when importable)",
                ["--contact-model", "paper"],
                dict(base, NUMBA_CACHE_DIR=cli_cache),
                False,
            )
        )
        for label, extra, env, cold_too in rows:
            if cold_too:
                print(f"| {label}, cold kernel cache | {_process(extra, env):.2f} |")
            _process(extra, env)
            w = statistics.median(_process(extra, env) for _ in range(args.processes))
            print(f"| {label}{', warm kernel cache' if cold_too else ''} | {w:.2f} |")
    return 0

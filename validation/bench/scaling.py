"""Cost against robot size: ``python -m validation.bench scaling [--repeat N] [--models ...] [--quick] [--json PATH]``.

Scales the prototype (disks per segment 4-64 at 2 segments, segments 1-4 at 4 disks, VP
subsegments per spacing 1-8 on the prototype; :mod:`validation.studies.scaling`), times the
static solve of each model warm (one warm-up call, then the median of ``--repeat`` solves) on
every size, and prints per model the sizes, n (its own number of unknowns), the median time
and, per size axis, the fitted exponent p of t = C n^p with its fit range and what the
model's linear algebra implies.  ``--quick``: disks 4-16, segments 1-2, subsegments 1-4.
The solid runs on a coarse P1 mesh and on disks per segment <= 32 (<= 8 with ``--quick``).
``--chart PNG`` also draws the log-log chart (:mod:`validation.report_scaling`).
``--blas-threads N`` sets the thread count of numpy's and scipy's bundled OpenBLAS
(:func:`vp_model.blas_threads.set_threads`) before timing: on a loaded 2-core machine the
default (one thread per core) makes the coupled contact's batched dense solves much slower.
"""

from __future__ import annotations

import argparse
import json
import os
import platform

import numpy as np


def machine_lines(blas: str = "default") -> list[str]:
    from validation.metrics import machine_description

    return [
        f"machine: {machine_description()}; platform {platform.platform()}; cores {os.cpu_count()}",
        f"python {platform.python_version()}, numpy {np.__version__}; OpenBLAS threads: {blas}",
    ]


def format_rows(rows) -> str:
    head = (
        f"{'model':11s} {'seg':>3s} {'disks/seg':>9s} {'sub':>3s} {'n':>6s} {'median ms':>10s} "
        f"{'first ms':>9s} {'reps':>4s} {'it':>3s} {'path':8s} {'conv':4s}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        it = "" if r.iterations is None else str(r.iterations)
        lines.append(
            f"{r.model:11s} {r.segments:3d} {r.disks_per_segment:9d} {r.subsegments:3d} {r.n:6d} "
            f"{r.median_s * 1e3:10.2f} {r.first_call_s * 1e3:9.1f} {r.repeats:4d} {it:>3s} {r.path[:8]:8s} "
            f"{'yes' if r.converged else 'NO':4s}"
        )
    return "\n".join(lines)


def format_fits(fits) -> str:
    from validation.studies.scaling import LINEAR_ALGEBRA
    from validation.studies.scaling_points import MODEL_LABELS

    head = f"{'model':11s} {'axis':11s} {'p':>6s} {'p top':>6s} {'n range':>13s} {'pts':>3s} {'r2':>5s}"
    lines = [head, "-" * len(head)]
    for f in fits:
        lines.append(
            f"{f.model:11s} {f.axis:11s} {f.p:6.2f} {f.p_top:6.2f} {f'{f.n_min}-{f.n_max}':>13s} {f.points:3d} "
            f"{f.r2:5.2f}"
        )
    lines += [
        "",
        "p: least-squares slope of log t on log n; p top: slope of the two largest sizes.",
        "implied by the linear algebra:",
    ]
    lines += [f"  {MODEL_LABELS[m]}: {LINEAR_ALGEBRA[m]}" for m in dict.fromkeys(f.model for f in fits)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from validation.studies.scaling import compute, fit_table, grid, row_table
    from validation.studies.scaling_points import MODELS

    ap = argparse.ArgumentParser(prog="python -m validation.bench scaling", description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed solves per size after the warm-up (median)")
    ap.add_argument("--models", nargs="+", choices=MODELS, default=list(MODELS))
    ap.add_argument("--quick", action="store_true", help="smaller sizes (disks 4-16, segments 1-2, subsegments 1-4)")
    ap.add_argument("--json", metavar="PATH", help="write the rows, fits and machine as JSON")
    ap.add_argument("--chart", metavar="PNG", help="draw the log-log chart to this file")
    ap.add_argument("--blas-threads", type=int, help="OpenBLAS threads of numpy and scipy (default: as loaded)")
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error("--repeat must be >= 1")
    blas = "default"
    if a.blas_threads is not None:
        if a.blas_threads < 1:
            ap.error("--blas-threads must be >= 1")
        from vp_model.blas_threads import set_threads

        libs = set_threads(a.blas_threads)
        blas = f"{a.blas_threads} ({', '.join(libs) or 'no bundled OpenBLAS found'})"
    pts = grid("quick" if a.quick else "full", a.models, repeats=a.repeat, budget_s=None)
    print("\n".join(machine_lines(blas)))
    print(f"{len(pts)} sizes x models; warm: one warm-up call, then the median of {a.repeat} solves", flush=True)

    def progress(points):
        for p in points:
            print(f"  {p['model']} {p['segments']} x {p['disks_per_segment']} sub {p['subsegments']}", flush=True)
            yield p

    data, errors = compute(pts, progress)
    print()
    print(format_rows(data.rows))
    print()
    print(format_fits(data.fits))
    for e in errors:
        print(f"FAILED: {e}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(
                {
                    "machine": machine_lines(blas),
                    "rows": row_table(data.rows),
                    "fits": fit_table(data.fits),
                    "errors": errors,
                },
                fh,
                indent=1,
            )
        print(f"wrote {a.json}")
    if a.chart:
        from validation import figstyle
        from validation.report_scaling import scaling_chart

        print(f"wrote {figstyle.save(scaling_chart(data), a.chart)}")
    return 1 if errors else 0

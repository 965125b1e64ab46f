"""``vpfea validate``: run the validation studies and write the report."""

from __future__ import annotations

import argparse
import sys

from .common import add_common, check_cache_dir, check_output_dir, emit
from .execution import add_execution_args, make_runner


def add_parser(sub) -> None:
    from validation.studies import STUDIES

    p = sub.add_parser(
        "validate",
        help="run the validation studies, write a report",
        description="Run the cross-validation studies (cached, resumable) and write DIR/report.md, "
        "DIR/report.html, figures (PNG) and tables (CSV/JSON).",
    )
    add_common(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.add_argument("--quick", action="store_true", help="reduced grids, no solid/dynamics points (a few minutes)")
    p.add_argument(
        "--only",
        metavar="STUDY",
        action="append",
        choices=list(STUDIES),
        help=f"run only this study (repeatable; others it needs run from the cache): {', '.join(STUDIES)}",
    )
    p.add_argument(
        "--cache",
        metavar="DIR",
        default=None,
        help="grid-point cache, shared with vpfea select (default $VPFEA_CACHE/validation "
        "or ~/.cache/vpfea/validation)",
    )
    p.add_argument("--no-render", action="store_true", help="skip the pyvista renders")
    add_execution_args(
        p,
        workers_default="default: a process pool on every core for the full run "
        "(measured: 174 s against 212 s serially on 2 cores), 1 with --quick",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    return _run(args)  # the VP's backend is VPOptions.backend's rule (vp_model.backend): no env switch


def _run(args: argparse.Namespace) -> int:
    from validation.report import build_report

    from .common import load_robot, progress_enabled

    progress = None
    if progress_enabled(args):
        from tqdm import tqdm

        def progress(it, total=None, desc=None, leave=True):
            return tqdm(it, total=total, desc=desc, leave=leave, file=sys.stderr)

    check_output_dir(args.out, "--out")
    check_cache_dir(args.cache)
    design = load_robot(args)
    from .execution import default_workers

    default_workers(args, parallel=not args.quick)
    from validation.execution.cache import code_fingerprint, default_cache_dir

    cache = args.cache if args.cache is not None else default_cache_dir()
    with make_runner(args, cache, f"{code_fingerprint()}-{design.fingerprint()}", progress) as runner:
        summary = build_report(
            args.out,
            quick=args.quick,
            only=args.only,
            cache_dir=cache,
            progress=progress,
            render=not args.no_render,
            design=design,
            runner=runner,
        )
        summary["execution"] = {
            "where": runner.describe(),
            "points_lost": runner.total_lost,
            "serial_grids": [{"study": st, "grid": d, "why": why} for st, d, why in runner.serial_grids],
        }
    human = [
        f"report: {summary['report']}",
        f"html:   {summary['report_html']}",
        f"{len(summary['figures'])} figures, {len(summary['tables']) // 2} tables, {summary['wall_time_s']:.1f} s",
    ]
    for name, s in summary["studies"].items():
        human.append(
            f"  {name:13s} {s['wall_time_s']:7.2f} s  computed {s['points_computed']:4d}  "
            f"cached {s['points_cached']:4d}" + (f"  ({len(s['skipped'])} parts skipped)" if s["skipped"] else "")
        )
    human.append(f"grid points ran {summary['execution']['where']}")
    if runner.total_lost:
        human.append(
            f"{runner.total_lost} points never came back (their worker died) and are recorded as "
            f"failures, not cached: rerun to retry them"
        )
    emit(args, summary, "\n".join(human))
    return 0

"""``vpfea validate``: run the validation studies and write the report.

The output directory (``--out DIR``) is *claimed* before any work (:func:`claim_output_dir`,
shared with ``vpfea sweep``): a new or empty directory, or one that holds the marker file
:data:`OUTPUT_MARKER` that a vpfea command leaves in every directory it writes, is used; a
directory with other files in it is refused (exit 2), since the report's files (report.md,
report.html, summary.json, figures/, tables/) would overwrite files of the same name, unless
``--force`` is given.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import CLIError, add_common, check_cache_dir, check_output_dir, emit
from .execution import add_execution_args, make_runner

#: the marker file a vpfea command leaves in an output directory it writes (a directory holding
#: it is vpfea's own: a rerun may overwrite it)
OUTPUT_MARKER = ".vpfea-output"


def add_force_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help=f"write into --out DIR even if it holds files vpfea did not write (no {OUTPUT_MARKER} marker "
        "file); files of the same name are overwritten",
    )


def claim_output_dir(path, flag: str, command: str, force: bool = False) -> Path:
    """Check, before any work, that ``vpfea COMMAND`` may write into the directory ``path``: new,
    empty, or holding :data:`OUTPUT_MARKER` (else :class:`CLIError` naming ``flag`` and a few of
    the files, unless ``force``); create it if needed and leave the marker in it (so an
    interrupted run's directory is reused without ``--force``)."""
    from meshes.io import atomic_output

    p = Path(path)
    if p.is_dir() and not force and not (p / OUTPUT_MARKER).is_file():
        names = sorted(e.name for e in p.iterdir())
        if names:
            shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
            raise CLIError(
                f"{flag} {path}: holds files vpfea did not write ({shown}; no {OUTPUT_MARKER} marker file): "
                f"vpfea {command} would overwrite its own file names there; choose a new or empty "
                "directory, or pass --force"
            )
    check_output_dir(path, flag)
    marker = p / OUTPUT_MARKER
    if marker.is_symlink() or (marker.exists() and not marker.is_file()):
        raise CLIError(f"{flag} {path}: {OUTPUT_MARKER} is not a regular file")
    with atomic_output(marker) as tmp:
        Path(tmp).write_text(
            f"written by vpfea {command}: vpfea may overwrite the files of this directory "
            f"(see vpfea {command} --help)\n"
        )
    return p


def prefetch_default(cores: int | None = None) -> bool:
    """Whether a serial ``vpfea validate`` computes the leaf studies in a second process meanwhile
    (:mod:`validation.execution.study_prefetch`): with three cores or more.  The figure worker already
    keeps a second core busy, and on two cores the three processes are CPU-bound (the quick report's
    CPU time is about twice its wall time either way, and the second process adds about 2 s of it:
    imports, kernel loading).  Measured side by side on the 2-core machine at load 2.5-3, medians of
    three: 42.4 s with it, 44.8 s without, within the runs' spread (36.8-53.0 s)."""
    import os

    return (cores if cores is not None else os.cpu_count() or 1) >= 3


def add_parser(sub) -> None:
    from validation.studies import STUDIES

    p = sub.add_parser(
        "validate",
        help="run the validation studies, write a report",
        description="Run the cross-validation studies (cached, resumable) and write DIR/report.md, "
        "DIR/report.html, figures (PNG) and tables (CSV/JSON).",
    )
    add_common(p)
    p.add_argument(
        "--out",
        metavar="DIR",
        required=True,
        help=f"output directory: new, empty, or written by vpfea before (it holds a {OUTPUT_MARKER} file); "
        "anything else needs --force",
    )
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
        "or ~/.cache/vpfea/validation); the figures of a study drawn before from the same inputs are "
        "kept in DIR/_figures and reused (VPFEA_FIGURE_CACHE=0: every figure drawn)",
    )
    p.add_argument("--no-render", action="store_true", help="skip the pyvista renders")
    add_force_arg(p)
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

    claim_output_dir(args.out, "--out", "validate", getattr(args, "force", False))
    check_cache_dir(args.cache)
    design = load_robot(args)
    from .execution import default_workers

    default_workers(args, parallel=not args.quick)
    from validation.execution.cache import code_fingerprint, default_cache_dir
    from validation.execution.figure_saves import figure_saves

    cache = args.cache if args.cache is not None else default_cache_dir()
    with (
        make_runner(args, cache, f"{code_fingerprint()}-{design.fingerprint()}", progress) as runner,
        figure_saves() as saver,  # PNGs written by a second process, overlapping the next study's solves
    ):
        runner.on_close(saver.flush)  # the report closes the runner before it reads the PNGs
        summary = build_report(
            args.out,
            quick=args.quick,
            only=args.only,
            cache_dir=cache,
            progress=progress,
            render=not args.no_render,
            design=design,
            runner=runner,
            prefetch=prefetch_default(),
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
    if summary.get("prefetched_studies"):
        human.append(f"computed by a second process meanwhile: {', '.join(summary['prefetched_studies'])}")
    if runner.total_lost:
        human.append(
            f"{runner.total_lost} points never came back (their worker died) and are recorded as "
            f"failures, not cached: rerun to retry them"
        )
    emit(args, summary, "\n".join(human))
    return 0

"""``vpfea sweep``: the design sweep, its trust map, charts and rules (issue 14, part 2)."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from .common import CLIError, add_common, check_cache_dir, emit, nonneg_int, positive_int
from .validate import OUTPUT_MARKER, add_force_arg, claim_output_dir

#: the map's file name, in --out and in the cache (where ``vpfea select`` looks by default)
MAP_NAME = "design_sweep_map.json"


def default_map_path(cache=None) -> Path:
    from validation.execution.cache import default_cache_dir

    return Path(cache or default_cache_dir()) / MAP_NAME


def _add_execution(p) -> bool:
    """The shared execution flags (--workers / --scheduler / --executor) when
    ``validation.cli.execution`` exists, else --workers alone."""
    try:
        from .execution import add_execution_args
    except ImportError:
        add_execution_args = None
    if add_execution_args is not None:
        add_execution_args(p, workers_default="default: a process pool on every core (1 with --quick or --cached-only)")
        return True
    p.add_argument(
        "--workers",
        metavar="N",
        type=positive_int,
        default=1,
        help="worker processes for the designs (default 1 = serial)",
    )
    return False


def add_parser(sub) -> None:
    from validation import sweep as ds

    p = sub.add_parser(
        "sweep",
        help="design sweep: where the VP model holds 1 %% (trust map, rules)",
        description="Sample designs around the prototype (Sobol, fixed seed), run the VP variants and "
        "the references on each (cached, resumable), and write the trust map: charts, the "
        "rules table (fitted on 70 %% of the designs, checked on the held-out 30 %%) and "
        f"the map file {MAP_NAME} that vpfea select reads.",
    )
    add_common(p)
    p.add_argument(
        "--out",
        metavar="DIR",
        required=True,
        help=f"output directory: new, empty, or written by vpfea before (it holds a {OUTPUT_MARKER} file); "
        "anything else needs --force",
    )
    p.add_argument(
        "--designs",
        metavar="N",
        type=positive_int,
        default=None,
        help=f"designs to sample (default {ds.DEFAULT_DESIGNS}, quick {ds.default_design_count(True)}); "
        "the Sobol sequence is nested, so a bigger run reuses a smaller one's cached points",
    )
    p.add_argument("--quick", action="store_true", help="a few designs, a short subsegment ladder, no solid model")
    p.add_argument(
        "--solid",
        metavar="K",
        type=nonneg_int,
        default=None,
        help=f"designs that also run the solid model (serially; default {ds.DEFAULT_SOLID}, 0 with --quick)",
    )
    p.add_argument(
        "--cache",
        metavar="DIR",
        default=None,
        help="grid-point cache (default $VPFEA_CACHE/validation or ~/.cache/vpfea/validation); the map "
        f"is also written there as {MAP_NAME} for vpfea select",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the charts")
    add_force_arg(p)
    p.add_argument(
        "--cached-only",
        action="store_true",
        help="compute nothing: build the map, rules and charts from the designs an earlier (interrupted) run finished",
    )
    p.set_defaults(handler=run, _shared_execution=_add_execution(p))


def _atomic_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _json(data) -> str:
    from vp_model.results import to_strict_json

    return json.dumps(to_strict_json(data, "", {}), indent=1, allow_nan=False)


def _csv(rows: list[dict]) -> str:
    import csv
    import io

    cols: list = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols)
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    return buf.getvalue()


def _runner(args, cache, progress):
    if getattr(args, "_shared_execution", False):
        from .execution import make_runner

        return make_runner(args, cache, progress=progress)
    from validation.execution.runner import GridRunner

    return GridRunner(cache, progress=progress, workers=args.workers)


def run(args: argparse.Namespace) -> int:
    return _run(args)  # the VP's backend is VPOptions.backend's rule (vp_model.backend): no env switch


def _run(args: argparse.Namespace) -> int:
    import time

    from validation import sweep as ds
    from validation.execution.cache import default_cache_dir
    from validation.sweep import sweep_map as sm

    from .common import progress_enabled

    if getattr(args, "robot", None):
        raise CLIError(
            "--robot: the sweep samples its own designs around the prototype; use vpfea select --robot "
            "FILE.toml to ask the sweep's map about a design"
        )
    claim_output_dir(args.out, "--out", "sweep", getattr(args, "force", False))
    check_cache_dir(args.cache)
    cache = Path(args.cache) if args.cache else default_cache_dir()
    progress = None
    if progress_enabled(args):
        from tqdm import tqdm

        def progress(it, total=None, desc=None, leave=True):
            return tqdm(it, total=total, desc=desc, leave=leave, file=sys.stderr)

    if getattr(args, "_shared_execution", False):
        from .execution import default_workers

        default_workers(args, parallel=not (args.quick or args.cached_only))
    if not args.cached_only:
        from .limits import check_sweep

        check_sweep(
            args.designs if args.designs is not None else ds.default_design_count(args.quick),
            getattr(args, "workers", 1) or 1,
            remote=bool(getattr(args, "scheduler", None)),
        )
    t0 = time.perf_counter()
    with _runner(args, cache, progress) as runner:
        res = ds.run_sweep(runner, args.designs, quick=args.quick, solid=args.solid, cached_only=args.cached_only)
    out = Path(args.out)
    rows = res.rows
    train, held = ds.split([r["id"] for r in rows if "point_error" not in r])
    rules = sm.fit_rules(rows, train, held)
    summary = sm.summarize(rows)
    workers = getattr(args, "workers", 1) or 1
    meta = {
        "designs_sampled": res.plan.drawn,
        "designs_dropped": len(res.plan.dropped),
        "dropped_by_parameter": res.plan.drop_counts(),
        "quick": args.quick,
        "seed": ds.SEED,
        "wall_time_s": time.perf_counter() - t0,
        "computed": res.computed,
        "loaded": res.loaded,
        "workers": workers,
        "solid_designs": res.solid_ids,
    }
    summary.update(meta)
    tp = summary["time_s"]["time_point_s"]
    if tp.get("n"):
        summary["projection"] = {
            "mean_point_s": tp["mean"],
            "designs_in_10_min_per_worker": 600.0 / tp["mean"],
            "hours_for_1000_designs_per_worker": 1000 * tp["mean"] / 3600,
        }
    the_map = sm.make_map(rows, rules, train, held, res.ladder, meta=meta)
    _atomic_text(out / "sweep_designs.json", _json(rows))
    _atomic_text(out / "sweep_designs.csv", _csv(rows))
    _atomic_text(
        out / "sweep_dropped.json",
        _json([{"id": i, "params": p, "reason": why, "parameter": f} for i, p, why, f in res.plan.dropped]),
    )
    _atomic_text(out / "sweep_rules.json", _json([r.to_dict() for r in rules]))
    _atomic_text(
        out / "sweep_rules.md",
        "# Trust rules of the design sweep\n\n"
        + sm.rules_markdown(rules)
        + f"\nFitted on {len(train)} designs, checked on {len(held)} held-out designs (a fixed "
        "split). Precision: the fraction of the designs inside the region that meet the claim.\n",
    )
    _atomic_text(out / "sweep_summary.json", _json(summary))
    _atomic_text(out / "sweep_summary.md", sm.summary_markdown(summary, rules))
    _atomic_text(out / MAP_NAME, _json(the_map))
    _atomic_text(default_map_path(cache), _json(the_map))
    figures: list[str] = []
    figures_skipped: list[str] = []
    if not args.no_figures and rows:
        import warnings

        from validation.sweep.sweep_plots import write_all

        with warnings.catch_warnings():  # reported below, in the output and the summary, once
            warnings.simplefilter("ignore")
            figures = write_all([r for r in rows if "point_error" not in r], out / "figures", skipped=figures_skipped)
        if figures_skipped:  # a figure that cannot be drawn is reported and skipped, never a failed run
            _atomic_text(
                out / "sweep_summary.md",
                sm.summary_markdown(summary, rules)
                + "\n## Figures not drawn\n\n"
                + "".join(f"- {w}\n" for w in figures_skipped),
            )
    payload = {
        "out": str(out),
        "map": str(out / MAP_NAME),
        "map_in_cache": str(default_map_path(cache)),
        "figures": figures,
        "figures_skipped": figures_skipped,
        "designs": len(rows),
        "computed": res.computed,
        "loaded": res.loaded,
        "wall_time_s": time.perf_counter() - t0,
        "summary": summary,
        "rules": [r.to_dict() for r in rules],
    }
    c = summary["coupled"]

    def f(d):
        return "-" if d["fraction"] is None else f"{d['count']} of {d['of']} ({100 * d['fraction']:.0f} %)"

    human = [
        f"{len(rows)} designs ({res.plan.drawn} sampled, {len(res.plan.dropped)} dropped: "
        f"{res.plan.drop_counts()}), computed {res.computed}, cached {res.loaded}, "
        f"{payload['wall_time_s']:.0f} s",
        f"VP coupled within 1 % (actuated tip, vs rods): n=1 {f(c['n<=1'])}, n<=2 {f(c['n<=2'])}, "
        f"n<=4 {f(c['n<=4'])}; paper contact n=1 {f(summary['paper_n1_ok'])}",
        f"rules: {out / 'sweep_rules.md'}",
        f"map:   {out / MAP_NAME} (and {default_map_path(cache)})",
    ]
    human += [f"figure: {p}" for p in figures]
    human += [f"warning: figure skipped: {w}" for w in figures_skipped]
    emit(args, payload, "\n".join(human))
    return 0

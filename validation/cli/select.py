"""``vpfea select``: the cheapest model and discretisation that meets a tolerance."""

from __future__ import annotations

import argparse

from .common import CLIError, add_common, check_cache_dir, emit, positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("select", help="pick the cheapest model meeting a tolerance",
                       description="From the convergence data (cached; computed on first use), pick the cheapest "
                                   "model and discretisation whose measured error meets --tol.")
    add_common(p)
    p.add_argument("--case", default="zero-actuation",
                   help="load case: zero-actuation or an actuated case of the paper (rod11-30N, rod22-30N, ...; "
                        "default zero-actuation)")
    p.add_argument("--output", choices=["f1", "tip"], default="tip", help="what the scene needs (default tip)")
    p.add_argument("--tol", type=positive_float, required=True, help="tolerance on that output (%%)")
    p.add_argument("--cache", metavar="DIR", default=None,
                   help="grid-point cache shared with vpfea validate (default $VPFEA_CACHE/validation or "
                        "~/.cache/vpfea/validation)")
    p.add_argument("--full", action="store_true", help="use the full convergence grids (default: quick grids)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from validation.studies import Context
    from validation.studies.runner import default_cache_dir
    from validation.studies.selection import select

    from .common import load_robot

    check_cache_dir(args.cache)
    cache = args.cache or default_cache_dir()
    ctx = Context(quick=not args.full, cache_dir=cache, design=load_robot(args))
    conv = ctx.need("convergence")
    act = ctx.need("actuated") if args.case != "zero-actuation" else None
    try:
        s = select(conv, args.case, args.output, args.tol, act)
    except ValueError as exc:
        raise CLIError(f"--case/--output: {exc}") from None
    c = s["choice"]
    if c is None:
        human = f"{s['message']} (case {args.case}, output {args.output})"
    else:
        human = (f"case {args.case}, output {args.output}, tolerance {args.tol:g} %:\n"
                 f"  choose {c['model']} at level {c['level']} ({c['dofs']} dofs)\n"
                 f"  expected error {c['error_pct']:.3g} % against {c['reference']}, cost {c['cost_s'] * 1e3:.2f} ms")
        if s["message"]:
            human += f"\n  {s['message']}"
    emit(args, {k: v for k, v in s.items()}, human)
    return 0 if c is not None else 1

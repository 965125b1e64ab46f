"""``vpfea select``: the cheapest model and discretisation that meets a tolerance.

Static tolerances (``--tol`` on ``--output f1|tip``) are answered from the convergence and actuated
studies (or a sweep map); dynamic ones (``--freq-tol``: the first natural frequency about the case's
equilibrium, ``--step-tol``: the step response's final value and overshoot, both in % against the rods
reference) from the dynamic scene grid of :mod:`validation.studies.selection` (the VP variants: paper
and coupled contact at 1, 2, 4 subsegments; cached), where ``--tol`` then is the static tip error on
the same grid and every tolerance given must hold.

A tendon robot (tendons and no rods, e.g. ``--robot rao2021``) is answered from the model ladder
(:mod:`validation.studies.ladder`, cached; quick rungs unless ``--full``): the cheapest rung whose worst
tip error over the benchmark's cases (``--case all``, the default; ``tendons``: the cases without a tip
load; or one ladder case) meets ``--tol`` against the subsegment Cosserat rod.
"""

from __future__ import annotations

import argparse

from .common import CLIError, add_common, check_cache_dir, emit, positive_float


def add_parser(sub) -> None:
    p = sub.add_parser(
        "select",
        help="pick the cheapest model meeting a tolerance",
        description="From the convergence data (cached; computed on first use), pick the cheapest "
        "model and discretisation whose measured error meets --tol. For a --robot that is "
        "not the prototype (or with --map), answer from the design sweep's map (vpfea "
        "sweep): its rules and nearest designs, saying when the design lies outside the "
        "sweep. For a tendon robot (--robot rao2021), answer from the model ladder: the cheapest "
        "rung within --tol against the subsegment Cosserat rod on the benchmark's load cases.",
    )
    add_common(p)
    p.add_argument(
        "--case",
        default="zero-actuation",
        help="load case: zero-actuation or an actuated case of the paper (rod11-30N, rod22-30N, ...; "
        "default zero-actuation); for a tendon robot (--robot rao2021) the ladder's scope: all (the default), "
        "tendons (the cases without a tip load) or one benchmark case (t11-4N, t11-4N-t22-2N, tip-0.5N, ...)",
    )
    p.add_argument("--output", choices=["f1", "tip"], default="tip", help="what the scene needs (default tip)")
    p.add_argument("--tol", type=positive_float, default=None, help="tolerance on that output (%%)")
    p.add_argument(
        "--freq-tol",
        type=positive_float,
        default=None,
        metavar="PCT",
        help="dynamic: tolerance on the first natural frequency about the case's equilibrium (%%, against the "
        "rods reference); --case one of zero-actuation, rod11-10N, rod22-10N",
    )
    p.add_argument(
        "--step-tol",
        type=positive_float,
        default=None,
        metavar="PCT",
        help="dynamic: tolerance on the step response, final value and overshoot of the tip in %% of the "
        "reference's step (against the rods reference)",
    )
    p.add_argument(
        "--cache",
        metavar="DIR",
        default=None,
        help="grid-point cache shared with vpfea validate (default $VPFEA_CACHE/validation or "
        "~/.cache/vpfea/validation)",
    )
    p.add_argument("--full", action="store_true", help="use the full convergence grids (default: quick grids)")
    p.add_argument(
        "--map",
        metavar="FILE",
        default=None,
        help="a design-sweep map (vpfea sweep's design_sweep_map.json) to answer from: the rules and the "
        "nearest sweep designs, saying when the design lies outside the sweep (extrapolation). Default: "
        "the map in the cache, used for a --robot that is not the prototype",
    )
    from .execution import add_execution_args

    add_execution_args(p)  # where the studies' missing grid points run (as vpfea validate)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from validation.execution.cache import default_cache_dir
    from validation.studies import Context
    from validation.studies.selection import select

    from .common import load_robot

    dynamic = args.freq_tol is not None or args.step_tol is not None
    if args.tol is None and not dynamic:
        raise CLIError("give --tol (static output), --freq-tol or --step-tol (dynamic)")
    if dynamic and args.map:
        raise CLIError(
            "--map answers static tolerances only (--tol); --freq-tol/--step-tol measure the prototype's grid"
        )
    if dynamic and args.tol is not None and args.output != "tip":
        raise CLIError("--output f1 with dynamic tolerances: the frequency's tolerance is --freq-tol")
    check_cache_dir(args.cache)
    cache = args.cache or default_cache_dir()
    design = load_robot(args)
    if design.tendons and not design.rods and not args.map:
        if dynamic:
            raise CLIError(
                "--freq-tol/--step-tol measure the prototype's dynamic grid; for a tendon robot give --tol "
                "(the model ladder's static tip error)"
            )
        return run_ladder(args, cache, design)
    if dynamic:
        return run_dynamic(args, cache, design)
    map_path = _map_to_use(args, cache, design)
    if map_path is not None:
        return run_from_map(args, design, map_path)
    from validation.execution.cache import code_fingerprint

    from .execution import make_runner

    ctx = Context(quick=not args.full, cache_dir=cache, design=design)
    with make_runner(args, cache, f"{code_fingerprint()}-{design.fingerprint()}") as runner:
        ctx._runner = runner  # the studies' missing grid points run where the flags say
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
        human = (
            f"case {args.case}, output {args.output}, tolerance {args.tol:g} %:\n"
            f"  choose {c['model']} at level {c['level']} ({c['dofs']} dofs)\n"
            f"  expected error {c['error_pct']:.3g} % against {c['reference']}, cost {c['cost_s'] * 1e3:.2f} ms"
        )
        if s["message"]:
            human += f"\n  {s['message']}"
    human += _vp_estimate(args, design, s)
    emit(args, {k: v for k, v in s.items()}, human)
    return 0 if c is not None else 1


def _vp_estimate(args: argparse.Namespace, design, s: dict) -> str:
    """The VP level its own error estimate asks for at ``--tol`` % (:mod:`vp_model.refinement`,
    default options), into ``s["vp_estimate"]``; one line for the text (empty for ``--output f1``).
    Not a candidate: the estimate is the discretisation error against the VP's own converged
    limit, not the model's error against a reference, so it is reported beside the choice."""
    if args.output != "tip":
        return ""
    from vp_model.refinement import Tolerance, solve_static_refined

    from validation.cases import get_case

    try:
        r = solve_static_refined(design, get_case(args.case).load, None, Tolerance(pct=args.tol))
    except (KeyError, ValueError) as exc:  # an unknown case, a load the design does not take
        s["vp_estimate"] = {"error": str(exc)}
        return f"\n  VP own estimate: not available ({exc})"
    e = r.estimate
    s["vp_estimate"] = {
        "kind": "estimated (the VP's own Richardson estimate of its discretisation error; not measured "
        "against a reference, the model's error not included)",
        "model": "vp",
        "level": e.level,
        "estimate_pct": e.estimate_pct,
        "estimate_mm": e.estimate_m * 1e3,
        "met": r.met,
        "wall_time_s": e.wall_time_s,
        "message": r.message,
        "command": f"vpfea static --tol {args.tol:g}%",
    }
    verdict = "within" if r.met else "NOT within"
    return (
        f"\n  VP own estimate (discretisation error only, not against a reference): vpfea static --tol "
        f"{args.tol:g}% takes level {e.level} subsegments, estimated {e.estimate_pct:.3g} % ({verdict} the "
        f"tolerance), {e.wall_time_s * 1e3:.1f} ms"
    )


def run_ladder(args: argparse.Namespace, cache, design) -> int:
    """A tendon robot: the cheapest rung of the model ladder within ``--tol`` (module text)."""
    from validation.execution.cache import code_fingerprint
    from validation.studies import Context
    from validation.studies.ladder import tendon_ladder
    from validation.studies.selection import select_ladder

    from .execution import make_runner

    if args.output != "tip":
        raise CLIError(
            f"--output {args.output}: the model ladder of a tendon robot measures the tip only (--output tip)"
        )
    from validation.studies.ladder_cases import BENCHMARK_CASES
    from validation.studies.ladder_table import SCOPES

    scope = "all" if args.case == "zero-actuation" else args.case
    if scope not in SCOPES and scope not in BENCHMARK_CASES:
        raise CLIError(
            f"--case {args.case}: for a tendon robot give one of {', '.join(SCOPES + tuple(BENCHMARK_CASES))}"
        )
    ctx = Context(quick=not args.full, cache_dir=cache, design=design)
    with make_runner(args, cache, f"{code_fingerprint()}-{design.fingerprint()}") as runner:
        ctx._runner = runner  # the ladder's missing points run where the flags say (timed points: serially)
        rows, skipped = tendon_ladder(ctx, design)
    try:
        s = select_ladder(rows, args.tol, scope)
    except ValueError as exc:
        raise CLIError(f"--case: {exc}") from None
    s.update({"robot": design.name, "case": args.case, "output": "tip", "skipped": skipped, "quick": not args.full})
    c = s["choice"]
    lines = [
        f"{design.name}: the model ladder ({'quick rungs; --full for every rung' if not args.full else 'every rung'}), "
        f"{len(s['cases'])} case(s) ({scope}), tolerance {args.tol:g} % on the {s['measure']}, "
        f"against {s['reference']}:"
    ]
    if c is None:
        lines.append(f"  {s['message']}")
    else:
        lines.append(
            f"  choose {c['model']} ({c['level']}; {c['options']}): expected worst error {c['error_pct']:.3g} % "
            f"({c['error_mm']:.3g} mm, {c['error_pct_distance']:.3g} % of the tip's distance from the base), "
            f"median time per solve {c['cost_s'] * 1e3:.3g} ms"
        )
        if s["message"]:
            lines.append(f"  {s['message']}")
    for k in s["candidates"]:
        if k["eligible"]:
            lines.append(f"  {k['level']:32s} worst {k['error_pct']:9.3g} %  median time {k['cost_s'] * 1e3:9.3g} ms")
        else:
            lines.append(f"  {k['level']:32s} not a candidate ({k['why_not']})")
    lines += [f"  not run: {x}" for x in skipped]
    emit(args, s, "\n".join(lines))
    return 0 if c is not None else 1


def run_dynamic(args: argparse.Namespace, cache, design) -> int:
    """``--freq-tol`` / ``--step-tol`` (and ``--tol`` on the tip): the dynamic scene grid."""
    from validation.execution.cache import code_fingerprint
    from validation.studies import Context
    from validation.studies.selection import dynamic_records, select_dynamic

    from . import ComputationFailed
    from .execution import make_runner

    tols = {m: v for m, v in (("freq", args.freq_tol), ("step", args.step_tol), ("tip", args.tol)) if v is not None}
    ctx = Context(quick=not args.full, cache_dir=cache, design=design)
    try:
        with make_runner(args, cache, f"{code_fingerprint()}-{design.fingerprint()}") as runner:
            ctx._runner = runner
            ref, recs = dynamic_records(ctx, args.case)
    except ValueError as exc:
        raise CLIError(f"--case: {exc}") from None
    try:
        s = select_dynamic(ref, recs, design, args.case, tols)
    except RuntimeError as exc:
        raise ComputationFailed(f"case {args.case}: {exc}") from None
    want = ", ".join(f"{m} {v:g} %" for m, v in s["tolerances_pct"].items())
    lines = [f"case {args.case}, dynamic tolerances {want} (record {s['record_s']:g} s), against the rods reference:"]
    c = s["choice"]
    if c is None:
        lines.append(f"  {s['message']}")
    else:
        lines.append(f"  choose {c['level']} ({c['dofs']} dofs), cost {c['cost_s']:.3g} {c['cost_measure']}")
    lines.append(f"  reference f1 {s['reference_f1_hz']:.4f} Hz")
    for k in s["candidates"]:
        flags = f"  [{'; '.join(k['flags'])}]" if k["flags"] else ""
        lines.append(
            f"  {k['level']:26s} f1 {k['freq_error_pct']:8.3g} %  step {k['step_error_pct']:8.3g} %  "
            f"tip {k['tip_error_pct']:8.3g} %  cost {k['cost_s']:.3g}{flags}"
        )
    emit(args, s, "\n".join(lines))
    return 0 if c is not None else 1


def _map_to_use(args: argparse.Namespace, cache, design):
    """The sweep map to answer from: --map, or the cache's map for a design that is not the
    prototype (the prototype keeps the measured answer of the convergence data)."""
    from pathlib import Path

    from vp_model.design import prototype

    from .sweep import default_map_path

    if args.map:
        if not Path(args.map).is_file():
            raise CLIError(f"--map {args.map}: no such file (vpfea sweep writes design_sweep_map.json)")
        return Path(args.map)
    if design.fingerprint() == prototype().fingerprint():
        return None
    p = default_map_path(cache)
    return p if p.is_file() else None


def run_from_map(args: argparse.Namespace, design, path) -> int:
    from validation.cases import get_case
    from validation.sweep.sweep_map import load_map, predict

    try:
        m = load_map(path)
    except (OSError, ValueError) as exc:
        raise CLIError(f"--map {path}: {exc}") from None
    try:
        load = get_case(args.case).load
    except KeyError as exc:
        raise CLIError(f"--case: {exc.args[0]}") from None
    try:
        load.tension_vector(design)
    except ValueError as exc:
        raise CLIError(f"--case {args.case}: {exc}") from None
    if load.tensions_n and args.output != "tip":
        raise CLIError(f"--case/--output: case {args.case!r}: only output 'tip' is available for tension cases")
    try:
        s = predict(m, design, load, args.output, args.tol)
    except ValueError as exc:
        raise CLIError(f"--tol: {exc}") from None
    s.update({"case": args.case, "output": args.output, "map": str(path), "map_designs": len(m["designs"])})
    rec = s["recommendation"]
    s["choice"] = (
        None
        if rec.get("model") is None
        else {"model": rec["model"], "level": rec.get("level"), "source": "sweep map (nearest designs)"}
    )
    lines = [
        f"sweep map {path} ({len(m['designs'])} designs, built at {m['tol_pct']:g} %): case {args.case}, "
        f"output {args.output}, tolerance {s['tol_pct']:g} %"
    ]
    if s["extrapolation"]:
        lines.append("  EXTRAPOLATION: this design lies outside the sweep -- " + "; ".join(s["extrapolation"]))
    else:
        lines.append("  inside the sweep's parameter ranges")
    near = s["nearest_distance"]
    lines.append(
        f"  {'FEW SAMPLES: ' if s['sparse'] else ''}nearest sweep design at distance {near:.3g} in the unit "
        f"cube of the parameters (typical spacing {s['typical_distance']:.3g}), {s['designs_nearby']} within "
        f"twice that"
        if near is not None
        else "  the map holds no designs"
    )
    g = s["groups"]
    lines.append(
        f"  groups: L0/r_h {g['L0/r_h']:.3g}, tau = T/T_E {g['tau']:.3g}, bending of segment 1 "
        f"{g['theta']:.3g} rad, sag/L {g['sag/L']:.3g}, sag/theta {g['sag/theta']:.3g}"
    )
    for r in s["rules"]:
        if r["region"] == "(no region)":
            continue
        prec = "-" if r["held_precision"] is None else f"{100 * r['held_precision']:.0f} %"
        where = "inside" if r["inside"] else "outside"
        lines.append(
            f"  rule ({where}): {r['claim']}: {r['region']} (held-out precision {prec} on {r['held_support']} designs)"
        )
    for n in s["neighbours"]:
        info = ", ".join(
            f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in n.items() if k not in ("id", "distance")
        )
        lines.append(f"  near {n['id']} (distance {n['distance']:.3g}): {info}")
    if rec.get("model"):
        lines.append(
            f"  recommendation: {rec['model']}{(' ' + rec['level']) if rec.get('level') else ''} ({rec['why']})"
        )
    else:
        lines.append(f"  recommendation: none ({rec['why']})")
    lines.append(_vp_estimate(args, design, s).lstrip("\n"))
    if s["extrapolation"] or s["sparse"]:
        lines.append(
            "  the map's answer is an extrapolation: measure it (vpfea static --model rods, or vpfea select "
            "without --map for the prototype's measured data)"
        )
    emit(args, s, "\n".join(lines))
    return 0

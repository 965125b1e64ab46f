"""``vpfea static``: static equilibrium of a load case with any registered model."""

from __future__ import annotations

import argparse
from dataclasses import replace

from .common import (
    CLIError,
    add_common,
    add_force_arg,
    check_overwrite,
    emit,
    load_robot,
    positive_int,
    rodless_contact,
)
from .loads import add_load_args, emit_cases, load_case_from_args
from .models import add_model_args, check_resources, defaults_used, model_adapter, one_off


def add_parser(sub) -> None:
    p = sub.add_parser(
        "static",
        help="static equilibrium for a load case",
        description="Static equilibrium of the robot under rod or tendon tensions, a tip force and moment, "
        "and gravity.",
    )
    add_common(p)
    add_load_args(p)
    add_model_args(p, "static")
    add_force_arg(p, "--export file")
    g = p.add_argument_group("VP error estimate and refinement (--model vp)")
    g.add_argument(
        "--tol",
        metavar="TOL",
        default=None,
        help="refine the VP's subsegments (from --subsegments, doubling) until its estimated tip error "
        "(Richardson over the levels, vp_model.refinement) is within TOL: '0.5%%' of the tip deflection, "
        "'0.2mm' or '2e-4m', or '1%%|0.2mm' (whichever is larger); exit 1 if --max-subsegments is reached first",
    )
    g.add_argument(
        "--max-subsegments",
        type=positive_int,
        default=None,
        metavar="N",
        help="with --tol: the finest level tried (default 16)",
    )
    p.set_defaults(handler=run)


def _refinement_args(args, spec, design, options):
    """The parsed ``--tol`` (or None) and ``--max-subsegments``, checked before any work."""
    if args.tol is None:
        if args.max_subsegments is not None:
            raise CLIError("--max-subsegments applies with --tol (the refinement to a tolerance)")
        return None, None
    if spec.name != "vp":
        raise CLIError(
            f"--tol applies to --model vp only (the VP's own error estimate over its subsegments); --model "
            f"{spec.name} has no refinement to a tolerance"
        )
    from vp_model.refinement import Tolerance
    from vp_model.results import InputError

    from . import limits

    try:
        tol = Tolerance.parse(args.tol)
    except InputError as exc:
        raise CLIError(f"--tol: {exc}") from None
    top = args.max_subsegments if args.max_subsegments is not None else 16
    if top < 2 * options.subsegments:
        raise CLIError(
            f"--max-subsegments {top}: the estimate needs two levels, so it must be >= 2 x --subsegments "
            f"({2 * options.subsegments})"
        )
    if 2 * top * design.n_disks > limits.MAX_VP_UNKNOWNS:
        raise CLIError(
            f"--max-subsegments {top}: {2 * top * design.n_disks:,} VP unknowns (limit {limits.MAX_VP_UNKNOWNS:,})"
        )
    rs = None if options.rod_subsegments is None else options.rod_subsegments * top // options.subsegments
    limits.check_vp_cost("static", design, top, options.contact, rs, flag="--max-subsegments")
    return tol, top


def run(args: argparse.Namespace) -> int:
    if args.list_cases:
        emit_cases(args)
        return 0
    check_overwrite(getattr(args, "export", None), "--export", args.force)
    design = load_robot(args)
    load = load_case_from_args(args, design)
    spec, options = model_adapter(args)
    spec.check_load(load, design)  # tendons or a tip load the model cannot take: refused before any work
    spec, options, notes = rodless_contact(spec, design, options)
    check_resources(spec, options, design)
    tol, top = _refinement_args(args, spec, design, options)
    refined = None
    if tol is None:
        one_off("static", spec, options, design)
        result = spec.solve_static(design, load, options)
    else:
        from vp_model.refinement import solve_static_refined

        refined = solve_static_refined(design, load, options, tol, max_subsegments=top)
        result = refined.result
        options = replace(options, subsegments=refined.estimate.level)  # the level the diagnostics look at
    if notes:
        result = replace(result, warnings=tuple(result.warnings) + tuple(notes))
    tip = result.tip_position_m * 1e3
    human = (
        f"{result.model} static, case {load.label()}: converged={result.converged} "
        f"iterations={result.iterations} residual={result.residual:.3e}\n"
        f"tip position (mm): x={tip[0]:.4f} y={tip[1]:.4f} z={tip[2]:.4f}   "
        f"dofs={result.dofs} wall time={result.wall_time_s * 1e3:.2f} ms"
    )
    if result.message:
        human += f"\n{result.message}"
    if refined is not None:
        e = refined.estimate
        human += (
            f"\nerror estimate (--tol {args.tol}): level {e.level} subsegments "
            f"(levels solved {', '.join(map(str, e.levels))}), "
            f"estimated tip error {e.estimate_m * 1e3:.4g} mm = {e.estimate_pct:.3g} % of the deflection "
            f"(order {e.order:.3g}, {e.order_source}), tolerance {refined.tolerance.describe()} = "
            f"{refined.allowed_m * 1e3:.4g} mm: {'met' if refined.met else 'NOT MET'}; total time "
            f"{e.wall_time_s * 1e3:.2f} ms"
        )
        if not refined.met:
            human += f"\n{refined.message}"
    for w in result.warnings:
        human += f"\nwarning: {w}"
    payload = result.to_dict()
    if refined is not None:
        payload["error_estimate"] = result.details["error_estimate"]
    if spec.name == "vp":
        from validation.diagnostics import negative_stiffness, suspect_branch

        suspect = suspect_branch(result, design, load, options.contact)
        suspect += negative_stiffness(result, design, load, options)
        payload["suspect_branch"] = suspect
        for w in suspect:
            human += f"\nSUSPECT: {w}"
    payload["defaults"] = defaults = defaults_used(spec, args)
    if refined is not None and "subsegments" in defaults:
        defaults["subsegments"]["reason"] = f"the start level of --tol's refinement (it chose {refined.estimate.level})"
    for k, v in defaults.items():
        human += f"\ndefault {k} = {v['value']} ({v['flag']}): {v['reason']}"
    emit(args, payload, human)
    return 0 if result.converged and (refined is None or refined.met) else 1

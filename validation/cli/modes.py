"""``vpfea modes``: natural frequencies and mode shapes with any registered model that has modes."""

from __future__ import annotations

import argparse

from .common import add_common, add_load_args, emit, emit_cases, load_case_from_args, load_robot, positive_int
from .models import add_model_args, check_resources, defaults_used, model_adapter


def add_parser(sub) -> None:
    p = sub.add_parser("modes", help="natural frequencies and mode shapes",
                       description="Natural frequencies (Hz) and mode shapes sampled at the disks.")
    add_common(p)
    add_load_args(p)
    add_model_args(p, "modes")
    p.add_argument("--n-modes", type=positive_int, default=6, help="number of lowest modes (default 6)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.list_cases:
        emit_cases(args)
        return 0
    design = load_robot(args)
    load = load_case_from_args(args, design)
    spec, options = model_adapter(args)
    check_resources(spec, options, design)
    result = spec.solve_modes(design, load, args.n_modes, options)
    lines = [f"{result.model} modes: dofs={result.dofs} wall time={result.wall_time_s:.3f} s"]
    for k, f in enumerate(result.frequencies_hz):
        lab = result.labels[k] if k < len(result.labels) else ""
        lines.append(f"  mode {k + 1}: {f:10.4f} Hz  {lab}")
    payload = result.to_dict()
    payload["defaults"] = defaults = defaults_used(spec, args)
    lines += [f"default {k} = {v['value']} ({v['flag']}): {v['reason']}" for k, v in defaults.items()]
    emit(args, payload, "\n".join(lines))
    return 0

"""``vpfea static``: static equilibrium of a load case with the VP, beam or solid model."""

from __future__ import annotations

import argparse
import importlib

from .common import add_common, add_load_args, emit, load_case_from_args, load_robot

#: --model -> module with add_args(parser) and run_static(args, design, load) -> StaticResult
MODEL_MODULES = {"vp": "validation.cli._vp", "beam": "validation.cli._beam", "solid": "validation.cli._solid"}


def model_module(name: str):
    return importlib.import_module(MODEL_MODULES[name])


def add_model_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", choices=list(MODEL_MODULES), default="vp", help="which model (default vp)")
    parser.add_argument("--rods", choices=["sliding", "bonded", "free", "smeared"], default=None,
                        help="how rods couple to the disks in the FE models (beam default sliding, solid smeared)")
    for name in MODEL_MODULES:
        try:
            mod = model_module(name)
        except ModuleNotFoundError:
            continue
        mod.add_args(parser.add_argument_group(f"{name} model options"))


def add_parser(sub) -> None:
    p = sub.add_parser("static", help="static equilibrium for a load case",
                       description="Static equilibrium of the robot under rod tensions and gravity.")
    add_common(p)
    add_load_args(p)
    add_model_args(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from validation.cases import list_cases

    if args.list_cases:
        print(list_cases())
        return 0
    design = load_robot(args)
    load = load_case_from_args(args, design)
    result = model_module(args.model).run_static(args, design, load)
    tip = result.tip_position_m * 1e3
    human = (f"{result.model} static, case {load.label()}: converged={result.converged} "
             f"iterations={result.iterations} residual={result.residual:.3e}\n"
             f"tip position (mm): x={tip[0]:.4f} y={tip[1]:.4f} z={tip[2]:.4f}   "
             f"dofs={result.dofs} wall time={result.wall_time_s * 1e3:.2f} ms")
    if result.message:
        human += f"\n{result.message}"
    emit(args, result.to_dict(), human)
    return 0 if result.converged else 1

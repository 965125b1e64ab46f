"""``vpfea modes``: natural frequencies and mode shapes with any registered model that has modes.

An unstable equilibrium is never printed as an ordinary frequency: a negative or complex omega^2
of the linearisation (the VP's ``details["omega2_rad2_s2"]``, the rods reference's
``details["eigenvalues_rad2_s2"]``) or the model's ``details["stable"]`` false
(:func:`validation.studies.selection.modal_instability`) makes the JSON say ``"unstable": true``
/ ``"stable": false`` with the negative eigenvalues, the text output and (with ``--json``) stderr
say so in one line, and the exit status 1 (a computation whose answer is not a set of
vibrations), the same for every model.
"""

from __future__ import annotations

import argparse
import sys

from .common import add_common, add_load_args, emit, emit_cases, load_case_from_args, load_robot, positive_int
from .models import add_model_args, check_resources, defaults_used, model_adapter


def add_parser(sub) -> None:
    p = sub.add_parser(
        "modes",
        help="natural frequencies and mode shapes",
        description="Natural frequencies (Hz) and mode shapes sampled at the disks.",
    )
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
    from validation.studies.selection import modal_instability

    unstable, neg = modal_instability(result)
    payload["unstable"] = unstable
    payload["stable"] = not unstable
    if unstable:
        if neg:
            what = (
                f"{len(neg)} negative omega^2 ({', '.join(f'{x:.4g}' for x in neg)} rad^2/s^2): the modes "
                "listed at 0 Hz are divergent directions, not vibrations"
            )
        else:
            what = "complex omega^2 (flutter) or the model's own flag (details 'unstable_modes'): not vibrations"
        warn = f"UNSTABLE equilibrium: {what}"
        lines.append(warn)
        payload["unstable_omega2_rad2_s2"] = neg
        if args.json:  # the text output says it in its lines; a JSON caller learns it on stderr
            print(f"vpfea modes: {warn}", file=sys.stderr)
    payload["defaults"] = defaults = defaults_used(spec, args)
    lines += [f"default {k} = {v['value']} ({v['flag']}): {v['reason']}" for k, v in defaults.items()]
    emit(args, payload, "\n".join(lines))
    return 1 if unstable else 0

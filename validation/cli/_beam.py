"""``--model beam`` for ``vpfea static`` and ``vpfea modes``: flags and handlers.

The registry refuses rod tensions for the beam (it takes gravity only), which ``vpfea``
reports as a usage error.
"""

from __future__ import annotations

import argparse

from .common import CLIError, positive_int


def add_args(group) -> None:
    """Beam flags (``--rods`` is common to the FE models and defined by the caller)."""
    from validation.registry import source_defaults

    d = source_defaults("fea_reference.beam", "BeamOptions")  # no scipy/scikit-fem import for --help
    group.add_argument(
        "--elements-per-spacing",
        type=positive_int,
        default=d.elements_per_spacing,
        metavar="N",
        help=f"beam elements per disk spacing (default {d.elements_per_spacing})",
    )
    group.add_argument(
        "--mass", choices=["consistent", "lumped"], default=d.mass, help=f"beam mass model (default {d.mass})"
    )
    group.add_argument(
        "--beam",
        choices=["euler", "timoshenko"],
        default=d.beam,
        help=f"beam theory (default {d.beam}; euler is assembled by scikit-fem)",
    )
    group.add_argument(
        "--disk-inertia",
        choices=["geometry", "table1"],
        default=d.disk_inertia,
        help="disk radial inertia: from the disk geometry (default) or Table 1's printed "
        "I_xx,lcl (doubtful, ~30x larger)",
    )


def defaults_used(args: argparse.Namespace) -> dict:
    from fea_reference.beam import BeamOptions

    d = BeamOptions()
    if args.elements_per_spacing != d.elements_per_spacing:
        return {}
    return {
        "elements_per_spacing": {
            "value": d.elements_per_spacing,
            "flag": "--elements-per-spacing",
            "reason": "six lowest frequencies and the sag within 5e-6 of the converged beam (Hermite elements)",
        }
    }


def options_from_args(args: argparse.Namespace):
    from fea_reference.beam import BeamOptions

    try:
        return BeamOptions(
            rods=args.rods or "sliding",
            elements_per_spacing=args.elements_per_spacing,
            mass=args.mass,
            beam=args.beam,
            disk_inertia=args.disk_inertia,
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None

"""``--model rods`` for ``vpfea static``: the exact multi-backbone Kirchhoff-rod reference.

Flags: ``--holes free|tied``, ``--tension-at actuator|plate``, ``--mu`` (shared with the VP;
the reference's default is frictionless), ``--rod-method`` and ``--steps-per-spacing``
(shooting) / ``--rod-elements`` (energy method).
"""

from __future__ import annotations

import argparse

from .common import CLIError, positive_int


def add_args(group) -> None:
    from validation.registry import source_defaults

    d = source_defaults("fea_reference.rods.options", "RodsOptions")  # without importing the solver
    HOLE_MODELS, METHODS, TENSION_READINGS = d.HOLE_MODELS, d.METHODS, d.TENSION_READINGS
    group.add_argument(
        "--holes",
        choices=HOLE_MODELS,
        default=None,
        help=f"rods: how a rod passes a disk hole: free slope (default {d.holes}) or tied along "
        "the disk normal (the VP's assumption)",
    )
    group.add_argument(
        "--tension-at",
        choices=TENSION_READINGS,
        default=None,
        help=f"rods: where T acts: the actuator behind the base guide (default {d.tension_at}) or "
        "the rod's axial force just in front of the plate",
    )
    group.add_argument(
        "--mu", type=float, default=None, help="friction coefficient at the holes (rods default 0: frictionless)"
    )
    group.add_argument(
        "--rod-method", choices=METHODS, default=None, help=f"rods: solution method (default {d.method})"
    )
    group.add_argument(
        "--steps-per-spacing",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"rods, shooting: integration steps per disk spacing (default {d.steps_per_spacing})",
    )
    group.add_argument(
        "--rod-elements",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"rods, energy method: elements per disk spacing (default {d.elements_per_spacing})",
    )
    group.add_argument(
        "--friction-regularization",
        type=float,
        default=None,
        metavar="M",
        help=f"rods: sliding displacement (m) of the tanh-regularised Coulomb law (default "
        f"{d.friction_regularization_m:g})",
    )


def defaults_used(args: argparse.Namespace) -> dict:
    out = {}
    if args.holes is None:
        out["holes"] = {
            "value": "free",
            "flag": "--holes",
            "reason": "a 1.04 mm rod in a 1.75 mm by 2 mm hole can tilt about 0.35 rad: its slope is free",
        }
    if args.tension_at is None:
        out["tension_at"] = {
            "value": "actuator",
            "flag": "--tension-at",
            "reason": "T is the actuator force behind the base guide",
        }
    return out


def options_from_args(args: argparse.Namespace):
    from fea_reference.rods import RodsOptions

    kw = {}
    for flag, field in (
        ("holes", "holes"),
        ("tension_at", "tension_at"),
        ("mu", "mu"),
        ("rod_method", "method"),
        ("steps_per_spacing", "steps_per_spacing"),
        ("rod_elements", "elements_per_spacing"),
        ("friction_regularization", "friction_regularization_m"),
    ):
        v = getattr(args, flag, None)
        if v is not None:
            kw[field] = v
    try:
        return RodsOptions(**kw)
    except ValueError as exc:
        raise CLIError(str(exc)) from None

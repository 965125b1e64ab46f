"""``--model vp`` options for ``vpfea static`` / ``vpfea modes`` / ``vpfea dynamic``.

One set of defaults: every flag here defaults to ``None``, "the library's default", and
:func:`options_from_args` fills what the user left out from :class:`vp_model.VPOptions`'s
field defaults (or from the ``--options FILE.toml`` table, :meth:`VPOptions.from_toml`), so
the three commands, ``VPOptions()`` and an empty options file give the same options.
:func:`defaults_used` states, for the JSON ``"defaults"`` block and the text output, every
consequential default left in place with its value and the reason for it.

Flags that name one thing each: ``--contact-solver direct|iterative`` (how the paper contact's
least squares is solved; ``--contact`` is its deprecated spelling) and ``--contact-model
paper|coupled`` (which contact model).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from .common import CLIError, nonneg_float, positive_float, positive_int


class DeprecatedAlias(argparse.Action):
    """A flag kept under its old spelling: works as ``use`` and says so in one line on stderr."""

    def __init__(self, option_strings, dest, use: str = "", **kw):
        self.use = use
        super().__init__(option_strings, dest, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        sys.stderr.write(f"{parser.prog}: warning: {option_string} is deprecated: use {self.use}\n")
        setattr(namespace, self.dest, values)


def _defaults():
    from vp_model.options import VPOptions

    return VPOptions()


def add_args(group) -> None:
    from vp_model.backend import BACKENDS
    from vp_model.lumping import LUMPINGS
    from vp_model.options import CONTACT_METHODS, CONTACT_MODELS, HOLE_MODELS

    d = _defaults()
    fr, lp = d.friction, d.lumping
    group.add_argument(
        "--options",
        metavar="FILE.toml",
        default=None,
        help="VP options from a TOML file ([vp] table of VPOptions fields, [vp.friction] and "
        "[vp.lumping] sub-tables; see VPOptions.from_toml); flags given override it, fields "
        "omitted take the defaults",
    )
    group.add_argument(
        "--subsegments",
        type=positive_int,
        default=None,
        help=f"VP circular arcs per disk spacing (default {d.subsegments}, the paper)",
    )
    group.add_argument(
        "--mu",
        type=nonneg_float,
        default=None,
        help=f"friction coefficient (default {fr.mu:g}: frictionless; the paper's estimate from "
        "Table 2 is 0.22, validation.cases.PAPER_MU_ESTIMATE)",
    )
    group.add_argument(
        "--friction-iterations",
        type=positive_int,
        default=None,
        help=f"fixed contact/friction iterations (default {fr.iterations}, Sec. 6.2)",
    )
    group.add_argument(
        "--friction-tol",
        type=positive_float,
        default=None,
        help="iterate contact/friction to this relative change instead of a fixed count",
    )
    group.add_argument(
        "--contact-solver",
        dest="contact_method",
        choices=list(CONTACT_METHODS),
        default=None,
        help=f"paper contact: how its least squares is solved, closed form or the paper's lsqnonlin "
        f"route (default {d.contact_method})",
    )
    group.add_argument(
        "--contact",
        dest="contact_method",
        choices=list(CONTACT_METHODS),
        default=None,
        action=DeprecatedAlias,
        use="--contact-solver",
        help="deprecated: use --contact-solver",
    )
    group.add_argument(
        "--contact-regularization",
        type=nonneg_float,
        default=None,
        help=f"paper contact: relative Tikhonov weight of the contact least squares (default "
        f"{fr.contact_regularization:g})",
    )
    group.add_argument(
        "--contact-model",
        choices=list(CONTACT_MODELS),
        default=None,
        help=f"VP contact model (default {d.contact}): 'coupled' (rod elasticity in the rod "
        "equilibrium, contact forces as Lagrange multipliers: closest to the exact rods "
        "reference and converging on every case) or 'paper' (Eqs. (32)-(34) with the "
        "regularised least squares: what reproduces the paper's numbers)",
    )
    group.add_argument(
        "--holes",
        choices=list(HOLE_MODELS)[::-1],
        default=None,
        help=f"coupled contact: rod slope free in the holes (default {d.holes}) or tied along the disk "
        "normal (the paper's assumption; the paper contact is always tied)",
    )
    group.add_argument(
        "--rod-subsegments",
        type=positive_int,
        default=None,
        metavar="N",
        help="coupled contact: arcs per disk spacing of every rod (>= 2; default 2 x --subsegments)",
    )
    group.add_argument(
        "--lumping",
        choices=list(LUMPINGS),
        default=None,
        help=f"VP mass lumping preset: tributary (geometry masses, each arc's wire split between its "
        f"frames: converges to the references) or paper (Table 1's masses, one spacing of wire per "
        f"disk: reproduces the paper); --lumped-mass, --inertia, --wire override its fields "
        f"(default {lp.label})",
    )
    group.add_argument(
        "--lumped-mass",
        choices=["table1", "geometry"],
        default=None,
        help=f"VP disk masses: Table 1's or from geometry (default {lp.mass})",
    )
    group.add_argument(
        "--inertia",
        choices=["geometry", "table1"],
        default=None,
        help=f"VP disk inertias: from geometry or Table 1's printed values (default {lp.inertia})",
    )
    group.add_argument(
        "--wire",
        choices=["paper", "tributary"],
        default=None,
        help=f"VP wire mass: L0 per disk as Table 1 (paper) or tributary to every frame (default {lp.wire})",
    )
    group.add_argument(
        "--planar",
        choices=["auto", "yes", "no"],
        default=None,
        help="solve only the in-plane unknowns (default auto: when the load allows it)",
    )
    group.add_argument(
        "--backend",
        choices=list(BACKENDS),
        default=None,
        help=f"VP execution: the compiled kernels (numba), the reference path (numpy) or auto "
        f"(default {d.backend}: numba where importable, numpy for a one-off static or modes of a small model; "
        f"VPFEA_BACKEND overrides auto)",
    )


#: why each default is what it is (the README's defaults table says the same)
REASONS = {
    "contact_model": "the well-posed contact: it converges to the exact rods reference on the paper's cases (0.4-3.7 "
    "% of the tip deflection at --subsegments 1, 0.03-0.34 % at 2) where the paper's contact errs up to ~10 %, and "
    "it converges everywhere (--contact-model paper reproduces the paper's numbers)",
    "holes": "a 1.04 mm rod in a 1.75 mm by 2 mm hole can tilt: its slope is free",
    "contact_regularization": "the paper's contact least squares is singular where consecutive arcs have equal "
    "curvature; this Tikhonov weight makes it solvable but moves 30 N tips by up to ~10 % "
    "of the deflection (see the actuated cross-validation)",
    "mu": "frictionless unless asked: Table 1's mu was lost; the estimate fitted to Table 2's T_2-2 column is "
    "--mu 0.22 (validation.cases.PAPER_MU_ESTIMATE)",
    "subsegments": "the paper's discretisation (one arc per disk spacing)",
    "lumping": "masses from the geometry, each arc's wire split between its frames: it converges to the rods "
    "and beam references with --subsegments (--lumping paper, Table 1's masses with one spacing of wire per "
    "disk, reproduces the paper's numbers and sags 6-7 % more under gravity)",
    "backend": "the compiled kernels where numba is importable and covers the case, else numpy (the same numbers "
    "to round-off); a one-off vpfea static or modes of a small model runs numpy, faster than loading the "
    "kernels (vp_model.backend.ONE_OFF_ARCS); VPFEA_BACKEND overrides auto",
    "tol": "Newton stops at this residual, an equivalent curvature (1/m), with at most max_iterations iterations",
}

#: the flags that set the lumping (a preset, or its fields)
_LUMP_FLAGS = ("lumping", "lumped_mass", "inertia", "wire")
#: ``defaults`` key -> (flag, dotted VPOptions field)
_KEYS = {
    "contact_model": ("--contact-model", "contact"),
    "holes": ("--holes", "holes"),
    "contact_regularization": ("--contact-regularization", "friction.contact_regularization"),
    "mu": ("--mu", "friction.mu"),
    "subsegments": ("--subsegments", "subsegments"),
    "lumping": ("--lumping", "lumping"),
    "backend": ("--backend", "backend"),
    "tol": ("--options", "tol"),
}


def _file_fields(args: argparse.Namespace) -> set:
    """Dotted names of the fields the ``--options`` file sets."""
    path = getattr(args, "options", None)
    if not path:
        return set()
    from vp_model.options import read_toml

    data = _read(path, read_toml)
    out = set()
    for k, v in data.items():
        out.add(k)
        if isinstance(v, dict):
            out.update(f"{k}.{s}" for s in v)
    return out


def _read(path, reader):
    try:
        return reader(path)
    except OSError as exc:
        raise CLIError(f"--options {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        msg = str(exc)
        raise CLIError(msg if msg.startswith(str(path)) else f"--options {path}: {msg}") from None


def defaults_used(args: argparse.Namespace, options=None) -> dict:
    """The consequential defaults the user left in place (no flag, not in ``--options``), with their
    value and the reason.  ``options``: the VPOptions the command runs with (default: rebuilt from
    ``args``)."""
    opts = options if options is not None else options_from_args(args)
    in_file = _file_fields(args)
    given = {
        "contact_model": args.contact_model,
        "holes": args.holes,
        "contact_regularization": args.contact_regularization,
        "mu": args.mu,
        "subsegments": args.subsegments,
        "lumping": next((v for v in (getattr(args, k, None) for k in _LUMP_FLAGS) if v is not None), None),
        "backend": getattr(args, "backend", None),
        "tol": None,
    }
    applies = {"holes": opts.contact == "coupled", "contact_regularization": opts.contact == "paper"}
    out = {}
    for key, (flag, field) in _KEYS.items():
        if given[key] is not None or field in in_file or not applies.get(key, True):
            continue
        value = opts
        for part in field.split("."):
            value = getattr(value, part)
        value = value.label if key == "lumping" else value  # the preset's name
        out[key] = {"value": value, "flag": flag, "reason": REASONS[key]}
    return out


def options_from_args(args: argparse.Namespace):
    """:class:`vp_model.VPOptions` from the flags over the ``--options`` file over the defaults
    (bad values name their flag)."""
    from vp_model.options import VPOptions, read_toml
    from vp_model.results import InputError

    base = (
        VPOptions()
        if not getattr(args, "options", None)
        else _read(args.options, lambda p: VPOptions.from_dict(read_toml(p), str(p)))
    )
    contact = args.contact_model or base.contact
    if contact == "coupled":
        if args.contact_regularization is not None:
            raise CLIError(
                "--contact-regularization applies to --contact-model paper (the coupled contact has no "
                "least squares to regularise)"
            )
        if args.contact_method not in (None, "direct"):
            raise CLIError("--contact-solver iterative applies to --contact-model paper")
    elif args.holes == "free":
        raise CLIError("--holes free needs --contact-model coupled (the paper's contact assumes tied holes)")
    elif args.rod_subsegments is not None:
        raise CLIError("--rod-subsegments applies to --contact-model coupled")
    fric = {
        k: v
        for k, v in (
            ("mu", args.mu),
            ("iterations", args.friction_iterations),
            ("tol", args.friction_tol),
            ("contact_regularization", args.contact_regularization),
        )
        if v is not None
    }
    lump = {
        k: v for k, v in (("mass", args.lumped_mass), ("inertia", args.inertia), ("wire", args.wire)) if v is not None
    }
    over = {
        k: v
        for k, v in (
            ("subsegments", args.subsegments),
            ("contact_method", args.contact_method),
            ("contact", args.contact_model),
            ("holes", args.holes),
            ("rod_subsegments", args.rod_subsegments),
            ("backend", getattr(args, "backend", None)),
        )
        if v is not None
    }
    if args.planar is not None:
        over["planar"] = {"auto": None, "yes": True, "no": False}[args.planar]
    flags = {
        "mu": "--mu",
        "iterations": "--friction-iterations",
        "tol": "--friction-tol",
        "d_sat_m_s": "--d-sat",
        "contact_regularization": "--contact-regularization",
    }
    try:
        if fric:
            try:
                over["friction"] = dataclasses.replace(base.friction, **fric)
            except InputError as exc:
                raise CLIError(f"{flags.get(exc.field, '--options')}: {exc}") from None
        preset = getattr(args, "lumping", None)
        if preset is not None or lump:
            from vp_model.lumping import Lumping

            over["lumping"] = dataclasses.replace(Lumping.named(preset) if preset else base.lumping, **lump)
        return VPOptions.resolve(base, **over)
    except InputError:
        raise
    except ValueError as exc:
        raise CLIError(str(exc)) from None

"""``--model vp`` options and handlers for ``vpfea static`` / ``vpfea modes``."""

from __future__ import annotations

import argparse

from .common import CLIError, nonneg_float, positive_float, positive_int


def add_args(group) -> None:
    group.add_argument("--subsegments", type=positive_int, default=1,
                       help="VP circular arcs per disk spacing (default 1, the paper)")
    group.add_argument("--mu", type=nonneg_float, default=None,
                       help="friction coefficient (default: the estimate from Table 2, see validation.cases)")
    group.add_argument("--friction-iterations", type=positive_int, default=6,
                       help="fixed contact/friction iterations (Sec. 6.2: 6)")
    group.add_argument("--friction-tol", type=positive_float, default=None,
                       help="iterate contact/friction to this relative change instead of a fixed count")
    group.add_argument("--contact", choices=["direct", "iterative"], default="direct",
                       help="contact solve: closed-form least squares or the paper's lsqnonlin route")
    group.add_argument("--contact-regularization", type=nonneg_float, default=None,
                       help="paper contact: relative Tikhonov weight of the contact least squares (default 1e-3)")
    group.add_argument("--contact-model", choices=["paper", "coupled"], default=None,
                       help="VP contact: 'coupled' (rod elasticity in the rod equilibrium, contact forces as Lagrange "
                            "multipliers; the default of vpfea static: closest to the exact rods reference and "
                            "converging on every case) or 'paper' (Eqs. (32)-(34) with the regularised least "
                            "squares; the default of modes and dynamic, and what reproduces the paper's numbers)")
    group.add_argument("--holes", choices=["free", "tied"], default=None,
                       help="coupled contact: rod slope free in the holes (default) or tied along the disk normal "
                            "(the paper's assumption; the paper contact is always tied)")
    group.add_argument("--rod-subsegments", type=positive_int, default=None, metavar="N",
                       help="coupled contact: arcs per disk spacing of every rod (>= 2; default 2 x --subsegments)")
    group.add_argument("--lumped-mass", choices=["table1", "geometry"], default="table1",
                       help="VP disk masses: Table 1's or from geometry (default table1)")
    group.add_argument("--inertia", choices=["geometry", "table1"], default="geometry",
                       help="VP disk inertias: from geometry (default) or Table 1's printed values")
    group.add_argument("--wire", choices=["paper", "tributary"], default="paper",
                       help="VP wire mass: L0 per disk as Table 1 (paper) or tributary to every frame")
    group.add_argument("--planar", choices=["auto", "yes", "no"], default="auto",
                       help="solve only the in-plane unknowns (auto: when the load allows it)")


#: the VP contact each command uses by default (static: the well-posed one; modes and dynamics:
#: the paper's, whose dynamics is 30x faster and which reproduces Figs. 8-12)
DEFAULT_CONTACT = {"static": "coupled", "modes": "paper", "dynamic": "paper"}
PAPER_REGULARIZATION = 1e-3


def contact_model(args: argparse.Namespace) -> str:
    return args.contact_model or DEFAULT_CONTACT.get(getattr(args, "command", ""), "paper")


def defaults_used(args: argparse.Namespace) -> dict:
    """The consequential defaults the user left in place, with their value and the reason."""
    out = {}
    contact = contact_model(args)
    if args.contact_model is None:
        out["contact_model"] = {
            "value": contact, "flag": "--contact-model",
            "reason": ("the well-posed contact: within 1 % of the exact rods reference on the paper's cases "
                       "where the paper's contact errs up to ~10 %, and it converges everywhere"
                       if contact == "coupled" else
                       "the paper's contact (reproduces its numbers; --contact-model coupled is the well-posed "
                       "one, about real time in the dynamics)")}
    if contact == "coupled" and args.holes is None:
        out["holes"] = {"value": "free", "flag": "--holes",
                        "reason": "a 1.04 mm rod in a 1.75 mm by 2 mm hole can tilt: its slope is free"}
    if contact == "paper" and args.contact_regularization is None:
        out["contact_regularization"] = {
            "value": PAPER_REGULARIZATION, "flag": "--contact-regularization",
            "reason": "the paper's contact least squares is singular where consecutive arcs have equal curvature; "
                      "this Tikhonov weight makes it solvable but moves 30 N tips by up to ~10 % of the deflection "
                      "(see the actuated cross-validation)"}
    if args.mu is None:
        from validation.cases import PAPER_MU_ESTIMATE

        out["mu"] = {"value": PAPER_MU_ESTIMATE, "flag": "--mu",
                     "reason": "Table 1's mu was lost; fitted to Table 2's T_2-2 column"}
    if args.subsegments == 1:
        out["subsegments"] = {"value": 1, "flag": "--subsegments", "reason": "the paper's discretisation"}
    return out


def options_from_args(args: argparse.Namespace):
    """:class:`vp_model.VPOptions` from the flags (bad values name their flag)."""
    from vp_model import Friction, Lumping, VPOptions

    from validation.cases import PAPER_MU_ESTIMATE

    mu = PAPER_MU_ESTIMATE if args.mu is None else args.mu
    contact = contact_model(args)
    if contact == "coupled":
        if args.contact_regularization is not None:
            raise CLIError("--contact-regularization applies to --contact-model paper (the coupled contact has no "
                           "least squares to regularise)")
        if args.contact != "direct":
            raise CLIError("--contact iterative applies to --contact-model paper")
    elif args.holes == "free":
        raise CLIError("--holes free needs --contact-model coupled (the paper's contact assumes tied holes)")
    elif args.rod_subsegments is not None:
        raise CLIError("--rod-subsegments applies to --contact-model coupled")
    reg = PAPER_REGULARIZATION if args.contact_regularization is None else args.contact_regularization
    try:
        friction = Friction(mu=mu, iterations=args.friction_iterations, tol=args.friction_tol,
                            contact_regularization=reg)
        lumping = Lumping(mass=args.lumped_mass, inertia=args.inertia, wire=args.wire)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    planar = {"auto": None, "yes": True, "no": False}[args.planar]
    extra = {}
    if contact == "coupled":
        extra = {"contact": "coupled", "holes": args.holes or "free", "rod_subsegments": args.rod_subsegments}
    return VPOptions(subsegments=args.subsegments, friction=friction, lumping=lumping, planar=planar,
                     contact_method=args.contact, **extra)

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
    group.add_argument("--contact-regularization", type=nonneg_float, default=1e-3,
                       help="relative Tikhonov weight of the contact least squares (default 1e-3)")
    group.add_argument("--lumped-mass", choices=["table1", "geometry"], default="table1",
                       help="VP disk masses: Table 1's or from geometry (default table1)")
    group.add_argument("--inertia", choices=["geometry", "table1"], default="geometry",
                       help="VP disk inertias: from geometry (default) or Table 1's printed values")
    group.add_argument("--wire", choices=["paper", "tributary"], default="paper",
                       help="VP wire mass: L0 per disk as Table 1 (paper) or tributary to every frame")
    group.add_argument("--planar", choices=["auto", "yes", "no"], default="auto",
                       help="solve only the in-plane unknowns (auto: when the load allows it)")


def defaults_used(args: argparse.Namespace) -> dict:
    """The consequential defaults the user left in place, with their value and the reason."""
    out = {}
    if args.contact_regularization == 1e-3:
        out["contact_regularization"] = {
            "value": 1e-3, "flag": "--contact-regularization",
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
    try:
        friction = Friction(mu=mu, iterations=args.friction_iterations, tol=args.friction_tol,
                            contact_regularization=args.contact_regularization)
        lumping = Lumping(mass=args.lumped_mass, inertia=args.inertia, wire=args.wire)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    planar = {"auto": None, "yes": True, "no": False}[args.planar]
    return VPOptions(subsegments=args.subsegments, friction=friction, lumping=lumping, planar=planar,
                     contact_method=args.contact)

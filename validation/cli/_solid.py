"""``--model solid`` for ``vpfea static`` and ``vpfea modes``: flags and handlers.

Flags (the common ``--rods``, ``--robot``, ``--json``, ``--case``, ``--tension``,
``--gravity``, ``--n-modes`` are defined by the shared code):

``--mesh-size M`` element length along the wires (m); ``--circumferential N`` elements
around each wire; ``--disk-size M``; ``--disk-layers N``; ``--order 1|2``;
``--structured/--free``; ``--export FILE.vtu``; ``--eigensolver``; ``--no-cache`` and
``--cache-dir DIR`` (default ``$VPFEA_CACHE`` or ``~/.cache/vpfea``).
"""

from __future__ import annotations

import argparse

from .common import CLIError, check_output_dir, check_output_file, int_at_least, positive_float, positive_int

#: Defaults of the solid model's mesh flags (MeshParams' defaults).
SOLID_ROD_DEFAULT = "smeared"


def _order(text: str) -> int:
    if text not in ("1", "2"):
        raise argparse.ArgumentTypeError(f"must be 1 or 2, got {text!r}")
    return int(text)


_circumferential = int_at_least(4, "elements around a wire")


def add_mesh_args(group, with_rods: bool = False) -> None:
    """Mesh flags shared by ``vpfea mesh`` and ``--model solid``."""
    from meshes.params import MeshParams

    d = MeshParams()
    group.add_argument(
        "--mesh-size",
        type=positive_float,
        default=None,
        metavar="M",
        help=f"solid: element length along the wires in m (default {d.element_length_m})",
    )
    group.add_argument(
        "--circumferential",
        type=_circumferential,
        default=None,
        metavar="N",
        help=f"solid: elements around each wire's circumference (default {d.circumferential})",
    )
    group.add_argument(
        "--disk-size",
        type=positive_float,
        default=None,
        metavar="M",
        help=f"solid: element size in the disks in m (default {d.disk_size_m})",
    )
    group.add_argument(
        "--disk-layers",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"solid: element layers through a disk, structured route (default {d.disk_layers})",
    )
    group.add_argument(
        "--order", type=_order, default=None, metavar="1|2", help=f"solid: element order (default {d.order})"
    )
    route = group.add_mutually_exclusive_group()
    route.add_argument(
        "--structured",
        dest="route",
        action="store_const",
        const="structured",
        help="solid: extruded cross-section mesh (default)",
    )
    route.add_argument(
        "--free", dest="route", action="store_const", const="free", help="solid: free tetrahedra of gmsh OCC solids"
    )
    group.add_argument("--no-cache", action="store_true", help="solid: do not read or write the mesh cache")
    group.add_argument(
        "--cache-dir",
        metavar="DIR",
        default=None,
        help="solid: mesh cache folder (default $VPFEA_CACHE or ~/.cache/vpfea)",
    )
    if with_rods:
        group.add_argument(
            "--rods",
            choices=["smeared", "bonded"],
            default=None,
            help="rod solids: smeared (none, core scaled) or bonded (default smeared)",
        )


def add_args(group) -> None:
    add_mesh_args(group)
    group.add_argument(
        "--export",
        metavar="FILE.vtu",
        default=None,
        help="solid: write displacements / mode shapes and materials (VTU or XDMF)",
    )
    group.add_argument(
        "--eigensolver",
        choices=["auto", "shift-invert", "lobpcg"],
        default="auto",
        help="solid: eigen solver (auto: shift-invert up to 400k dofs, LOBPCG+AMG above)",
    )


def mesh_params_from_args(args: argparse.Namespace):
    """MeshParams from the flags; unsupported --rods and bad values name their flag."""
    from meshes.params import MeshParams

    rods = getattr(args, "rods", None) or SOLID_ROD_DEFAULT
    if rods not in ("smeared", "bonded"):
        raise CLIError(f"--rods {rods}: not supported by the solid model; choose smeared or bonded")
    kw = {"rods": rods}
    for flag, key in (
        ("mesh_size", "element_length_m"),
        ("circumferential", "circumferential"),
        ("disk_size", "disk_size_m"),
        ("disk_layers", "disk_layers"),
        ("order", "order"),
        ("route", "route"),
    ):
        v = getattr(args, flag, None)
        if v is not None:
            kw[key] = v
    try:
        return MeshParams(**kw)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def check_mesh_cache_dir(args: argparse.Namespace) -> None:
    """An explicit --cache-dir must be usable (the default cache falls back to none if it is not)."""
    if getattr(args, "cache_dir", None) and not getattr(args, "no_cache", False):
        check_output_dir(args.cache_dir, "--cache-dir")


def defaults_used(args: argparse.Namespace) -> dict:
    from meshes.params import MeshParams

    if any(getattr(args, f, None) is not None for f in ("mesh_size", "circumferential", "disk_size", "order")):
        return {}
    d = MeshParams()
    return {
        "mesh": {
            "value": d.to_dict(),
            "flag": "--mesh-size/--circumferential/--disk-size/--order",
            "reason": "the cheapest mesh tried that puts f1 and the gravity sag within 0.5 % of the "
            "converged solid (about 200k dofs, tens of seconds)",
        }
    }


def options_from_args(args: argparse.Namespace):
    """:class:`fea_reference.solid.SolidOptions` from the flags."""
    from fea_reference.solid import SolidOptions

    check_output_file(args.export, "--export", (".vtu", ".xdmf"))
    check_mesh_cache_dir(args)
    try:
        return SolidOptions(
            mesh=mesh_params_from_args(args),
            eigensolver=args.eigensolver,
            use_cache=not args.no_cache,
            cache_dir=args.cache_dir,
            export=args.export,
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None

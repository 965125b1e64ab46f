"""``vpfea mesh``: write a gmsh mesh (.msh, named physical groups) of the robot.

``--out FILE.msh`` is written atomically (:func:`meshes.io.atomic_output`: an unpredictable
temporary file beside it, then :func:`os.replace`; a symbolic link at ``FILE.msh`` is replaced,
never written through).  An existing ``FILE.msh`` that is not a gmsh mesh is refused unless
``--force``.  The mesh's size is estimated first (:func:`validation.cli.limits.check_solid`,
the guard of ``--model solid``): refused above the limit, announced when it is large.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import CLIError, add_common, check_output_file, emit, load_robot


def add_parser(sub) -> None:
    from ._solid import add_mesh_args

    p = sub.add_parser(
        "mesh",
        help="write a gmsh mesh of the robot",
        description="Mesh the robot (core, disk_k, rod_s_j volumes; clamp face) and "
        "write it as gmsh .msh; the JSON has path, elements, nodes, order.",
    )
    add_common(p)
    add_mesh_args(p, with_rods=True)
    p.add_argument(
        "--out",
        metavar="FILE.msh",
        default=None,
        help="where to write the mesh (default: the cache file); written whole or not at all, replacing an "
        "existing mesh (another existing file needs --force)",
    )
    p.add_argument("--force", action="store_true", help="let --out replace an existing file that is not a gmsh mesh")
    p.set_defaults(handler=run)


def _is_gmsh_file(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(11) == b"$MeshFormat"
    except OSError:
        return False


def check_mesh_out(out, force: bool) -> None:
    """``--out``: a writable .msh path; an existing file that is not a gmsh mesh needs ``force``."""
    check_output_file(out, "--out", (".msh",))
    if out is None:
        return
    p = Path(out)
    if p.exists() and not p.is_symlink() and not force and not _is_gmsh_file(p):
        raise CLIError(f"--out {out}: exists and is not a gmsh mesh; pass --force to replace it")


def run(args: argparse.Namespace) -> int:
    from meshes.cache import get_mesh
    from meshes.io import copy_atomic, write_msh

    from ._solid import check_mesh_cache_dir, mesh_params_from_args
    from .limits import check_solid

    check_mesh_out(args.out, getattr(args, "force", False))
    check_mesh_cache_dir(args)
    design = load_robot(args)
    params = mesh_params_from_args(args)
    check_solid(design, params)  # the guard --model solid has: refused or announced before gmsh runs
    sm = get_mesh(design, params, use_cache=not args.no_cache, cache_dir_override=args.cache_dir)
    path = sm.info.get("path")
    if args.out:
        out = Path(args.out)
        if path:
            copy_atomic(path, out)
        else:
            write_msh(sm, out)
        path = str(out)
    elif path is None:
        raise CLIError("--no-cache needs --out FILE.msh")
    payload = {
        "path": str(path),
        "elements": sm.n_elements,
        "nodes": sm.n_nodes,
        "order": sm.order,
        "route": params.route,
        "rods": params.rods,
        "subdomains": sorted(sm.subdomains),
        "boundaries": sorted(sm.boundaries),
        "cached": sm.info.get("cached"),
        "mesh_params": params.to_dict(),
    }
    emit(
        args,
        payload,
        f"mesh {path}: {sm.n_elements} elements, {sm.n_nodes} nodes, order {sm.order}, "
        f"groups {', '.join(sorted(sm.subdomains) + sorted(sm.boundaries))}",
    )
    return 0

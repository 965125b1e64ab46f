"""``vpfea mesh``: write a gmsh mesh (.msh, named physical groups) of the robot."""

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
    p.add_argument("--out", metavar="FILE.msh", default=None, help="where to write the mesh (default: the cache file)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import shutil

    from meshes.cache import get_mesh
    from meshes.io import write_msh

    from ._solid import check_mesh_cache_dir, mesh_params_from_args

    check_output_file(args.out, "--out", (".msh",))
    check_mesh_cache_dir(args)
    design = load_robot(args)
    params = mesh_params_from_args(args)
    sm = get_mesh(design, params, use_cache=not args.no_cache, cache_dir_override=args.cache_dir)
    path = sm.info.get("path")
    if args.out:
        out = Path(args.out)
        if path:
            tmp = out.with_name(out.name + ".tmp")
            shutil.copyfile(path, tmp)
            tmp.replace(out)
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

"""A cache of generated meshes keyed by the design's fingerprint and the mesh parameters.

Directory: ``cache_dir`` if given, else ``$VPFEA_CACHE``, else ``~/.cache/vpfea``; the
meshes live in its ``meshes/`` subfolder as ``<key>.msh``.  Writes are atomic: a mesh is
written to a temporary file in the same folder and moved into place with
``os.replace``, so a concurrent reader sees either no file or a complete one.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from vp_model.design import RobotDesign

from .io import SolidMesh, read_msh, write_msh
from .params import MeshParams

__all__ = ["cache_dir", "cache_key", "get_mesh", "MESH_FORMAT_VERSION"]

#: Bump when the mesher changes what it writes for the same inputs.
MESH_FORMAT_VERSION = 1


def cache_dir(override: str | Path | None = None) -> Path:
    """The mesh cache folder (created if missing)."""
    base = Path(override) if override else Path(os.environ.get("VPFEA_CACHE") or
                                               Path.home() / ".cache" / "vpfea")
    d = base / "meshes"
    d.mkdir(parents=True, exist_ok=True)
    return d


def cache_key(design: RobotDesign, params: MeshParams) -> str:
    """sha256 of the design fingerprint, the mesh parameters and the format version."""
    blob = f"{design.fingerprint()}|{params.key()}|v{MESH_FORMAT_VERSION}".encode()
    return hashlib.sha256(blob).hexdigest()[:20]


def get_mesh(design: RobotDesign, params: MeshParams, *, use_cache: bool = True,
             cache_dir_override: str | Path | None = None, timeout_s: float | None = None,
             verbose: bool = False) -> SolidMesh:
    """The mesh of ``design`` for ``params``: from the cache, or built, cached and loaded.

    The returned mesh's ``info`` holds ``path``, ``key``, ``cached`` (was it a hit?) and
    ``route``; its ``solids`` the :class:`~meshes.geometry.MeshSolid` of every subdomain
    (derived from the design, not stored in the file: the cache format is unchanged).  With ``use_cache=False`` the mesh is built in memory (structured) or in
    a temporary folder (free) and nothing is stored.
    """
    from .geometry import robot_solids
    from .structured import build_structured

    key = cache_key(design, params)
    info = {"key": key, "route": params.route, "params": params.to_dict()}
    if not use_cache:
        if params.route == "structured":
            sm = build_structured(design, params, timeout_s=timeout_s, verbose=verbose)
            sm.info.update(info, cached=False, path=None)
            return sm
        with tempfile.TemporaryDirectory(prefix="vpfea-mesh-") as tmp:
            path = Path(tmp) / f"{key}.msh"
            summary = _build_free(design, params, path, timeout_s, verbose)
            sm = read_msh(path)
        sm.info.update(info, cached=False, path=None, gmsh=summary)
        sm.solids = robot_solids(design, params.rods).parts()
        return sm
    folder = cache_dir(cache_dir_override)
    path = folder / f"{key}.msh"
    hit = path.is_file()
    extra = {}
    if not hit:
        if params.route == "structured":
            sm = build_structured(design, params, timeout_s=timeout_s, verbose=verbose)
            write_msh(sm, path)
            extra = dict(sm.info)
        else:
            fd, tmpname = tempfile.mkstemp(dir=folder, prefix=f".{key}.", suffix=".msh")
            os.close(fd)
            try:
                extra = {"gmsh": _build_free(design, params, Path(tmpname), timeout_s, verbose)}
                os.replace(tmpname, path)
            finally:
                if os.path.exists(tmpname):
                    os.unlink(tmpname)
    sm = read_msh(path)
    sm.info.update(extra)
    sm.info.update(info, cached=hit, path=str(path))
    sm.solids = robot_solids(design, params.rods).parts()
    return sm


def _build_free(design, params, path, timeout_s, verbose) -> dict:
    from .free import build_free_msh

    return build_free_msh(design, params, path, timeout_s=timeout_s, verbose=verbose)

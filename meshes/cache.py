"""A cache of generated meshes keyed by the design's geometry and the mesh parameters.

The key hashes the design without its materials (:func:`geometry_fingerprint`): a mesh is
geometry only, and the materials reach the solid model through :attr:`SolidMesh.solids`, made
from the design each time a mesh is loaded.  The last :data:`MEMO_SIZE` meshes read are kept in
the process (by path, modification time and size), so a second design with other materials on
the same mesh shares the skfem mesh and what it built (facets, edges).

Directory: ``cache_dir`` if given, else ``$VPFEA_CACHE``, else ``~/.cache/vpfea``; the
meshes live in its ``meshes/`` subfolder as ``<key>.msh``.  Writes are atomic: a mesh is
written to a temporary file in the same folder and moved into place with
``os.replace``, so a concurrent reader sees either no file or a complete one.

Robustness: every cached mesh has a ``<key>.msh.sha256`` beside it, written after the
mesh; a mesh whose checksum is missing or differs, or that meshio cannot read (a broken or
foreign file), is named in a warning and rebuilt.  A cache folder that cannot be created
or written (read-only, a file in the way) is named in a warning and the mesh is built
without caching.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

from vp_model.design import RobotDesign

from .io import SolidMesh, atomic_output, read_msh, write_msh
from .params import MeshParams

__all__ = [
    "cache_dir",
    "cache_key",
    "geometry_fingerprint",
    "get_mesh",
    "MESH_FORMAT_VERSION",
    "MeshCacheWarning",
]


class MeshCacheWarning(UserWarning):
    """The mesh cache could not be used as asked (the mesh is rebuilt or not cached)."""


#: Bump when the mesher changes what it writes for the same inputs.
MESH_FORMAT_VERSION = 1


def cache_dir(override: str | Path | None = None) -> Path:
    """The mesh cache folder (created if missing)."""
    base = Path(override) if override else Path(os.environ.get("VPFEA_CACHE") or Path.home() / ".cache" / "vpfea")
    d = base / "meshes"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _without_materials(x):
    if isinstance(x, dict):
        return {k: _without_materials(v) for k, v in x.items() if k != "material"}
    if isinstance(x, list):
        return [_without_materials(v) for v in x]
    return x


def geometry_fingerprint(design: RobotDesign) -> str:
    """A stable hash of the design without its materials: the mesh is geometry only (the
    materials reach the solid model through :attr:`SolidMesh.solids`, derived from the design
    when the mesh is loaded), so designs that differ in E, rho or nu share one mesh."""
    import json

    from vp_model.design_io import design_to_dict

    blob = json.dumps(_without_materials(design_to_dict(design)), sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def cache_key(design: RobotDesign, params: MeshParams) -> str:
    """sha256 of the design's geometry (:func:`geometry_fingerprint`), the mesh parameters and the
    format version."""
    blob = f"g{geometry_fingerprint(design)}|{params.key()}|v{MESH_FORMAT_VERSION}".encode()
    return hashlib.sha256(blob).hexdigest()[:20]


#: meshes read in this process: path -> ((mtime_ns, size), SolidMesh); the last MEMO_SIZE kept
_MEMO: dict = {}
MEMO_SIZE = 4


def _remembered(path: Path):
    """The mesh read from ``path`` earlier in this process if the file has not changed since."""
    hit = _MEMO.get(str(path))
    if hit is None:
        return None
    try:
        st = path.stat()
    except OSError:
        return None
    return hit[1] if hit[0] == (st.st_mtime_ns, st.st_size) else None


def _remember(path: Path, sm: SolidMesh) -> None:
    st = path.stat()
    _MEMO.pop(str(path), None)
    _MEMO[str(path)] = ((st.st_mtime_ns, st.st_size), sm)
    while len(_MEMO) > MEMO_SIZE:
        _MEMO.pop(next(iter(_MEMO)))


def _copy(sm: SolidMesh, design: RobotDesign, rods: str, info: dict) -> SolidMesh:
    """A :class:`SolidMesh` sharing ``sm``'s mesh, subdomains and boundaries (read-only), with its
    own ``info`` and the solids (materials) of ``design``."""
    from dataclasses import replace

    from .geometry import robot_solids

    out = replace(sm, info=dict(sm.info), solids={})
    out.info.update(info)
    out.solids = robot_solids(design, rods).parts()
    return out


def get_mesh(
    design: RobotDesign,
    params: MeshParams,
    *,
    use_cache: bool = True,
    cache_dir_override: str | Path | None = None,
    timeout_s: float | None = None,
    verbose: bool = False,
) -> SolidMesh:
    """The mesh of ``design`` for ``params``: from the cache, or built, cached and loaded.

    The returned mesh's ``info`` holds ``path``, ``key``, ``cached`` (was it a hit?) and
    ``route``; its ``solids`` the :class:`~meshes.geometry.MeshSolid` of every subdomain
    (derived from the design, not stored in the file: the cache format is unchanged).  With
    ``use_cache=False`` the mesh is built in memory (structured) or in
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
    try:
        folder = cache_dir(cache_dir_override)
        _probe(folder)
    except OSError as exc:
        warnings.warn(
            f"mesh cache {cache_dir_override or os.environ.get('VPFEA_CACHE') or '~/.cache/vpfea'} "
            f"is not usable ({exc.strerror or exc}); meshing without the cache",
            MeshCacheWarning,
            stacklevel=2,
        )
        return get_mesh(design, params, use_cache=False, timeout_s=timeout_s, verbose=verbose)
    path = folder / f"{key}.msh"
    memo = _remembered(path)
    if memo is not None:  # read before in this process (the skfem mesh keeps its facets and edges)
        return _copy(memo, design, params.rods, {**info, "cached": True, "path": str(path), "memo": True})
    hit = _valid(path)
    extra = {}
    if not hit:
        if params.route == "structured":
            sm = build_structured(design, params, timeout_s=timeout_s, verbose=verbose)
            write_msh(sm, path)
            extra = dict(sm.info)
        else:
            with atomic_output(path) as tmpname:
                extra = {"gmsh": _build_free(design, params, Path(tmpname), timeout_s, verbose)}
        _write_checksum(path)
    try:
        sm = read_msh(path)
    except ModuleNotFoundError:  # meshio or scikit-fem not installed: the file is not to blame, keep it
        raise
    except Exception as exc:  # meshio raises ReadError, ValueError, KeyError ... on a foreign file
        if not hit:
            raise
        warnings.warn(
            f"cached mesh {path} could not be read ({type(exc).__name__}: {exc}); rebuilding it",
            MeshCacheWarning,
            stacklevel=2,
        )
        path.unlink(missing_ok=True)
        return get_mesh(
            design, params, use_cache=True, cache_dir_override=cache_dir_override, timeout_s=timeout_s, verbose=verbose
        )
    sm.info.update(extra)
    sm.info.update(info, cached=hit, path=str(path))
    _remember(path, sm)  # the mesh as read: each copy gets its design's solids
    return _copy(sm, design, params.rods, {})


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _write_checksum(path: Path) -> None:
    with atomic_output(path.with_name(path.name + ".sha256")) as tmp:
        Path(tmp).write_text(_sha256(path))


def _valid(path: Path) -> bool:
    """A cached mesh exists and matches its checksum (else it is named and rebuilt)."""
    if not path.is_file():
        return False
    side = path.with_name(path.name + ".sha256")
    try:
        ok = side.read_text().strip() == _sha256(path)
    except OSError:
        ok = False
    if not ok:
        warnings.warn(
            f"cached mesh {path} has no valid checksum (damaged or from an older version); rebuilding it",
            MeshCacheWarning,
            stacklevel=3,
        )
    return ok


def _probe(folder: Path) -> None:
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".probe-")
    os.close(fd)
    os.unlink(tmp)


def _build_free(design, params, path, timeout_s, verbose) -> dict:
    from .free import build_free_msh

    return build_free_msh(design, params, path, timeout_s=timeout_s, verbose=verbose)

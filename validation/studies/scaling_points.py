"""The scaled robots of the cost-against-size study and one timed solve of one model on one.

:func:`scaled_design` grows the prototype (:func:`vp_model.design.prototype`) along two axes:
``disks_per_segment`` disks in every segment, ``segments`` segments.  Every segment keeps the
prototype's length (:data:`SEGMENT_LENGTH_M` = 4 x 30 mm = 0.12 m), so more disks mean a
shorter spacing, L_0 = 0.12 m / disks_per_segment; each disk's thickness shrinks with the
spacing (2 mm x L_0 / 30 mm) so that the disks' mass per unit length, and with it the
gravity load, stays the prototype's; more segments make a longer robot (0.12 m each), every
segment with three rods at the hole angles of Eq. (52).  The prototype's published (Table 1)
disk masses are dropped: the scaled disks are not the printed ones (the default tributary
lumping reads the geometry anyway).

:func:`measure` is the grid point function (a JSON-serialisable dict, picklable): the
static solve of one model on one scaled design, warm (one warm-up call whose time is
``first_call_s``, then the median of repeats, :func:`validation.metrics.warm_timed`), with
the model's own number of unknowns ``n``:

* ``vp-paper``: the VP model with the paper's contact (``VPOptions(contact="paper")``): the
  generalised coordinates (beta per arc planar; beta, gamma, tau per arc spatial);
* ``vp-coupled``: the default coupled contact: the core's and every rod's coordinates, the
  rods' span lengths and the hole multipliers (``details["unknowns"]``);
* ``rods``: the exact multi-backbone rods reference (:mod:`fea_reference.rods`): the
  multiple-shooting unknowns;
* ``beam``: the FE frame (:mod:`fea_reference.beam`): free DOFs after the constraints;
* ``solid``: 3D elasticity (:mod:`fea_reference.solid`) on the coarse P1 mesh
  :data:`SOLID_MESH` (cost only: far from converged); the mesh is built (or read from the
  mesh cache) before the timing, so the time is assembly plus the sparse solve.

Load (:func:`load_case`): rod 1-1 at :data:`TENSION_N` plus gravity 9.81 m/s^2 along -x0 for
the VP and the rods; the beam and the solid take gravity only (they refuse rod tensions:
``fea_reference.beam``/``solid``), a linear solve of the same size either way.
"""

from __future__ import annotations

import dataclasses
import time

from vp_model.design import RobotDesign, prototype
from vp_model.loadcase import LoadCase
from vp_model.results import InputError

__all__ = [
    "MODELS",
    "MODEL_LABELS",
    "SEGMENT_LENGTH_M",
    "TENSION_N",
    "SOLID_MESH_KW",
    "scaled_design",
    "load_case",
    "point",
    "measure",
]

#: the models, in table order
MODELS = ("vp-paper", "vp-coupled", "rods", "beam", "solid")
MODEL_LABELS = {
    "vp-paper": "VP, paper contact",
    "vp-coupled": "VP, coupled contact",
    "rods": "rods reference",
    "beam": "beam FE",
    "solid": "solid FE (P1, coarse)",
}
#: length of every segment (m): the prototype's 4 x 30 mm
SEGMENT_LENGTH_M = 0.12
#: the tension on rod 1-1 (N) of the VP and rods solves
TENSION_N = 10.0
#: the solid's coarse mesh (:class:`meshes.params.MeshParams` keywords): P1, 4 elements around
#: each wire, 6 mm along it, 8 mm in the disks
SOLID_MESH_KW = dict(circumferential=4, element_length_m=6e-3, disk_size_m=8e-3, order=1)
#: the VP options fields of the two VP models
_VP = {"vp-paper": {"contact": "paper"}, "vp-coupled": {}}


def _check_count(name: str, v, lo: int, hi: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        raise InputError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}", field=name)
    return v


def scaled_design(disks_per_segment: int, segments: int) -> RobotDesign:
    """The prototype with ``disks_per_segment`` (1..256) disks in each of ``segments`` (1..6)
    segments of :data:`SEGMENT_LENGTH_M` (module text): spacing 0.12 m / disks_per_segment,
    disk thickness 2 mm x spacing / 30 mm, three rods per segment (Eq. (52) angles)."""
    n = _check_count("disks_per_segment", disks_per_segment, 1, 256)
    s = _check_count("segments", segments, 1, 6)
    base = prototype()
    seg = base.segments[0]
    spacing = SEGMENT_LENGTH_M / n
    disk = dataclasses.replace(seg.disk, thickness_m=seg.disk.thickness_m * spacing / seg.disk_spacing_m)
    new = dataclasses.replace(
        seg,
        n_disks=n,
        disk_spacing_m=spacing,
        disk=disk,
        published_disk_mass_kg=None,
        published_radial_inertia_kg_m2=None,
    )
    return base.replace(
        segments=(new,) * s,
        name=f"scaled prototype: {s} segment(s) x {n} disks",
        provenance=f"validation.studies.scaling_points.scaled_design({n}, {s}) of the prototype",
    )


def load_case(model: str) -> LoadCase:
    """Rod 1-1 at :data:`TENSION_N` N plus gravity (VP, rods); gravity only (beam, solid)."""
    if model in ("beam", "solid"):
        return LoadCase(tensions_n={}, name="gravity")
    return LoadCase(tensions_n={"1-1": TENSION_N}, name=f"rod 1-1 {TENSION_N:g} N + gravity")


def point(model: str, disks_per_segment: int, segments: int, subsegments: int = 1, **timing) -> dict:
    """A grid point: the model, the design's size and the VP's ``subsegments`` (1 for the
    references, which have none), with the timing keywords ``repeats`` and ``budget_s``."""
    if model not in MODELS:
        raise InputError(f"model must be one of {', '.join(MODELS)}, got {model!r}", field="model")
    if model not in _VP and subsegments != 1:
        raise InputError(
            f"subsegments applies to the VP models only, got {subsegments} for {model}", field="subsegments"
        )
    _check_count("subsegments", subsegments, 1, 64)
    return {
        "model": model,
        "disks_per_segment": disks_per_segment,
        "segments": segments,
        "subsegments": subsegments,
        **timing,
    }


def _solver(model: str, design: RobotDesign, sub: int, cache_dir, backend: str = "auto"):
    """(solve(), mesh seconds) of ``model`` on ``design``; ``backend``: the VP's
    (:attr:`vp_model.options.VPOptions.backend`)."""
    load = load_case(model)
    if model in _VP:
        from vp_model import VPOptions, solve_static

        opts = VPOptions(subsegments=sub, backend=backend, **_VP[model])
        return (lambda: solve_static(design, load, opts)), 0.0
    if model == "rods":
        from fea_reference.rods import RodsOptions, solve_static

        return (lambda: solve_static(design, load, RodsOptions())), 0.0
    if model == "beam":
        from fea_reference.beam import BeamOptions, solve_static

        return (lambda: solve_static(design, load, BeamOptions())), 0.0
    from fea_reference.solid import SolidOptions, solve_static
    from meshes.cache import get_mesh
    from meshes.params import MeshParams

    params = MeshParams(**SOLID_MESH_KW)
    t0 = time.perf_counter()
    sm = get_mesh(design, params, use_cache=True, cache_dir_override=cache_dir)
    mesh_s = time.perf_counter() - t0
    opts = SolidOptions(mesh=params, use_cache=True, cache_dir=cache_dir)
    return (lambda: solve_static(design, load, opts, sm=sm)), mesh_s


def _path(model: str, r) -> str:
    d = r.details or {}
    if model in _VP:
        return "planar" if d.get("planar") else "spatial"
    if model == "rods":
        return str(d.get("path", ""))
    if model == "solid":
        return str(d.get("solver", ""))
    return "linear"


def measure(p: dict) -> dict:
    """One timed solve (module text): ``n``, ``median_s``, ``first_call_s``, ``repeats``,
    ``converged``, ``iterations``, ``path``, ``mesh_s`` (solid), ``tip_m``, ``machine``.
    Optional keys of ``p``: ``repeats`` (3), ``budget_s``, ``backend`` (the VP's, "auto"),
    ``cache_dir`` (the solid's mesh cache)."""
    import warnings

    from validation.metrics import machine_description, warm_timed

    model, sub = p["model"], int(p.get("subsegments", 1))
    design = scaled_design(int(p["disks_per_segment"]), int(p["segments"]))
    solve, mesh_s = _solver(model, design, sub, p.get("cache_dir"), p.get("backend", "auto"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r, med, times, first = warm_timed(solve, int(p.get("repeats", 3)), p.get("budget_s"))
    return {
        "n": int(r.dofs),
        "n_disks": design.n_disks,
        "median_s": float(med),
        "times_s": [float(t) for t in times],
        "first_call_s": float(first),
        "repeats": len(times),
        "converged": bool(r.converged),
        "iterations": int(r.iterations) if r.iterations is not None else None,
        "path": _path(model, r),
        "mesh_s": float(mesh_s),
        "tip_m": [float(v) for v in r.tip_position_m],
        "machine": machine_description(),
    }

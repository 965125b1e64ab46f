"""A start for spatial solves whose rods are pulled in one mirror plane of the rod layout.

A load whose tensioned rods all lie in a plane through the core at angle phi from x (one rod,
or rods at phi and phi + pi), on a layout that is mirror-symmetric about that plane (the
prototype's about each rod's plane), with gravity in that plane or none, is exactly the planar
case of the layout turned by -phi about z.  So (``RodsOptions.planar_start``, spatial loads
that :func:`.layout.is_planar_case` does not call planar):

1. the planar problem of the turned design (hole angles alpha - phi) under the turned gravity
   (:mod:`.shooting_planar`, an iteration about 2.5 x cheaper than a spatial one);
2. its solution mapped to the turned spatial unknowns (:func:`.planar_start.to_spatial`) and
   turned back by Q = Rz(phi): every position, rotation vector, force and moment (base
   frame) Q v (a frame R' -> Q R' Q^T, so psi -> Q psi), the guide's (n_x, n_y), (m_x, m_y)
   turned in the plate, the hole forces and couples (components in the rod's d1, d2) by the
   2-D rotation of phi (F = Q F', Q R' e1 = R Q e1 = cos phi d1 + sin phi d2), lengths kept;
3. the spatial Newton on the full load from there (a spatial residual at round-off: it only
   confirms).

With a part of gravity normal to the plane (gravity along -x and rod 1-2 at 120 deg)
``exact=False`` drops it from the planar solve and leaves it to the spatial Newton, but the
constant-curvature arcs of :mod:`.arc_start` are the cheaper start there (measured on the
prototype), so :func:`.api.solve_static` turns exact cases only.  Same equations and
tolerance as the solve from the straight guess (the equilibrium agrees to round-off,
``tests/test_rods_spatial_fast.py``); ``iterations`` counts both solves.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np

from vp_model.loadcase import BoundLoad

__all__ = ["TURNED_START", "rotate_unknowns", "rotated_start", "turned"]

#: [True]: spatial loads pulled in one mirror plane start from the turned planar solution;
#: [False]: from the straight guess, as before (:func:`.flow_jacobian.issue26_fast_path`)
TURNED_START = [True]


def turned(design, load, tol: float = 1e-12, exact: bool = True):
    """(design turned by -phi, its bound load with the turned gravity's in-plane part, phi (rad))
    when the tensioned rods lie in one plane through the core at angle phi and the turned case
    is planar (:func:`.layout.is_planar_case`; ``exact``: gravity in that plane too, else its
    normal part dropped); None otherwise (or with tendons)."""
    from .layout import is_planar_case

    if getattr(design, "tendons", ()):
        return None
    rods = design.rods
    pulled = [r for r, t in zip(rods, load.tensions) if t != 0]
    if not pulled:
        return None
    phi = math.atan2(pulled[0].hole_local_m[1], pulled[0].hole_local_m[0])
    for r in pulled:  # every pulled hole on the line at phi (either side of the core)
        if abs(-math.sin(phi) * r.hole_local_m[0] + math.cos(phi) * r.hole_local_m[1]) > tol * max(
            math.hypot(*r.hole_local_m[:2]), 1e-30
        ):
            return None
    segs, k = [], 0
    for seg in design.segments:
        angles = tuple(rods[k + j].angle_rad - phi for j in range(seg.n_rods))
        segs.append(dataclasses.replace(seg, hole_angles_rad=angles) if seg.n_rods else seg)
        k += seg.n_rods
    d_rot = dataclasses.replace(design, segments=tuple(segs))
    c, s = math.cos(phi), math.sin(phi)
    g = np.asarray(load.gravity, dtype=float)
    g_rot = np.array([c * g[0] + s * g[1], 0.0, g[2]])  # Rz(phi)^T g, its y part dropped
    if exact and abs(-s * g[0] + c * g[1]) > tol * max(float(np.linalg.norm(g)), 1e-30):
        return None  # gravity has a part normal to the plane
    if not is_planar_case(d_rot, load.tensions, g_rot):
        return None
    return d_rot, BoundLoad(d_rot, load.case, load.tensions, g_rot), phi


def rotate_unknowns(unk, x: np.ndarray, phi: float) -> np.ndarray:
    """The spatial unknowns ``x`` (n,) of a solution turned by Rz(phi) about the core's base axis
    (see the module text, step 2)."""
    c, s = math.cos(phi), math.sin(phi)
    Q = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = np.concatenate([np.asarray(x, dtype=float), [0.0]])
    n = unk.n

    def vec(idx):  # rows of 3 indices (..., 3): v -> Q v where present
        idx = np.asarray(idx).reshape(-1, 3)
        idx = idx[idx[:, 0] < n]
        out[idx] = out[idx] @ Q.T

    def pair(idx):  # rows of 2 indices: 2-D rotation by phi
        idx = np.asarray(idx).reshape(-1, 2)
        idx = idx[idx[:, 0] < n]
        out[idx] = out[idx] @ Q[:2, :2].T

    vec(unk.core0.reshape(2, 3))
    for states in (unk.core_state, unk.rod_state):
        vec(np.asarray(states).reshape(-1, 4, 3))
    pair(unk.base.reshape(-1, 2, 2))
    pair(unk.force)
    pair(unk.couple)
    return out[:-1]


def rotated_start(design, load, o, spatial_prob, exact: bool = True):
    """(spatial start x, planar Newton iterations, what was done) from the planar solve of the
    turned case (the module text), or None where it does not apply (an in-plane load: see
    :func:`.planar_start.planar_start`; pulled rods in different planes; ``exact``: gravity with
    a part normal to the rods' plane; options) or the planar solve fails."""
    from .arc_start import planar_start_solve
    from .layout import build_layout, is_planar_case
    from .planar_start import to_spatial
    from .solve import build_problem

    if not (TURNED_START[0] and o.fast and o.planar_start and o.method == "shooting"):
        return None
    if is_planar_case(design, load.tensions, load.gravity):
        return None
    t = turned(design, load, exact=exact)
    if t is None:
        return None
    d_rot, load_rot, phi = t
    _, pp = build_problem(d_rot, load_rot, dataclasses.replace(o, planar=True, mu=0.0), True)
    x, ok, iters, _, msg, _ = planar_start_solve(pp, o)
    if not ok:
        return None
    view = SimpleNamespace(unk=spatial_prob.unk, lay=build_layout(d_rot, load_rot, False))
    if view.lay.names != spatial_prob.lay.names:
        return None
    xs = rotate_unknowns(spatial_prob.unk, to_spatial(pp, x, view), phi)
    return xs, iters, f"planar solve turned by {math.degrees(phi):.1f} deg: {msg}, {iters} iteration(s)"
